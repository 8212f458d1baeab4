"""Zones of the shared space: the road, the near zone beside it, the safe zone beyond.

The zone map is one road around its centreline (a ``StraightPath``; today's crossing: the
x-axis). Zones are bands parallel to the road, symmetric about the centreline, so a
pedestrian's zone depends on its distance ``|d|`` from the centreline only. The vehicles'
paths are lanes of that road; the zones do not depend on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from negotiation.paths import StraightPath


class Zone(IntEnum):
    """Where a pedestrian stands relative to the road."""

    ROAD = 0
    NEAR = 1
    SAFE = 2


@dataclass(frozen=True, slots=True)
class ZoneGeometry:
    """The zone map of one road: its centreline, its width and the near zone's depth.

    Attributes:
        road_width: width of the road, centred on the centreline [m].
        near_zone_depth: depth of the near-zone band on each side of the road [m].
        centreline: the road's centre line; ``s`` along it places the crossing, ``d``
            across it decides the zone.

    """

    road_width: float = 3.0  # [m] Varga's public crossing simulator
    near_zone_depth: float = 2.0  # [m] a pedestrian at the paper's 3.5 m starts at its edge
    centreline: StraightPath = field(default_factory=StraightPath)
    # derived once in __post_init__ (read-only): every env step looks the zones up
    _edges: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.road_width) and self.road_width > 0.0):
            raise ValueError(f"road_width must be a finite number > 0 m, got {self.road_width!r}")
        if not (math.isfinite(self.near_zone_depth) and self.near_zone_depth > 0.0):
            raise ValueError(
                "near_zone_depth must be a finite number > 0 m (the near zone may not "
                f"overlap or vanish into the road), got {self.near_zone_depth!r}"
            )
        if not isinstance(self.centreline, StraightPath):
            raise ValueError(
                f"ZoneGeometry.centreline must be a StraightPath, got {self.centreline!r}"
            )
        object.__setattr__(self, "_edges", _bounds(self.road_width, self.near_zone_depth))

    @property
    def road_half_width(self) -> float:
        """Distance from the road centre to the kerb [m]."""
        return 0.5 * self.road_width

    @property
    def near_zone_edge(self) -> float:
        """Distance from the road centre to the outer edge of the near zone [m]."""
        return self.road_half_width + self.near_zone_depth

    def zone_of(self, position: ArrayLike) -> Zone:
        """Zone of one world position ``(x, y)`` [m]; the boundaries belong to the inner zone."""
        point = np.asarray(position, dtype=float).reshape(1, 2)
        y = abs(float(self.centreline.local_coordinates(point)[0, 1]))
        if y <= self.road_half_width:
            return Zone.ROAD
        if y <= self.near_zone_edge:
            return Zone.NEAR
        return Zone.SAFE

    def zones_at(self, positions: NDArray[np.float64]) -> NDArray[np.int64]:
        """Zones of many world positions.

        Args:
            positions: ``(N, 2)`` world positions [m].

        Returns:
            zone codes (``Zone`` values), shape ``(N,)``.

        """
        centreline = self.centreline
        lateral = positions if centreline.is_identity else centreline.local_coordinates(positions)
        return self.zones_of(lateral[:, 1])

    def zones_of(self, y: NDArray[np.float64]) -> NDArray[np.int64]:
        """Zones of many lateral offsets from the centreline.

        Args:
            y: offsets ``d`` from the centreline, shape ``(N,)`` [m].

        Returns:
            zone codes (``Zone`` values), shape ``(N,)``.

        """
        # searchsorted puts a value equal to a bound into the inner zone; the method of an
        # array skips np.searchsorted's conversion of a tuple (half the cost on small input)
        zones: NDArray[np.int64] = self._edges.searchsorted(np.abs(y))
        return zones


def _bounds(road_width: float, near_zone_depth: float) -> NDArray[np.float64]:
    """The outer edges of the road and of the near zone [m] (read-only)."""
    edges = np.array((0.5 * road_width, 0.5 * road_width + near_zone_depth))
    edges.flags.writeable = False
    return edges
