"""Where the road is in one vehicle's path frame.

A vehicle sees the pedestrians in its own path frame ``(s, d)``, but the zones are bands
around the road's centreline (``ZoneGeometry.centreline``), which need not be the
vehicle's path: in a two-lane road each lane runs half a road to one side of it. A
controller that reasons about the road (its kerbs, where a walker waits, whether it has
crossed) measures a pedestrian's distance from the centreline, ``d - offset``, not from
its own path. For today's one-lane scene the path is the centreline and ``offset = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from negotiation.actions import vehicle_names
from negotiation.paths import StraightPath
from negotiation.scenarios.base import Scenario
from negotiation.validation import require_finite


@dataclass(frozen=True, slots=True)
class RoadFrame:
    """The road's centreline as one vehicle sees it.

    Attributes:
        offset: ``d`` of the centreline in the vehicle's path frame [m] (``+`` to the
            left of travel).
        mirrored: the centreline runs against the vehicle's direction of travel, so a
            walker crossing towards the centreline's ``+d`` crosses the vehicle's path
            towards ``-d``.

    """

    offset: float = 0.0  # [m]
    mirrored: bool = False

    def __post_init__(self) -> None:
        require_finite("RoadFrame.offset", self.offset, "m")
        if not isinstance(self.mirrored, bool):
            raise ValueError(f"RoadFrame.mirrored must be a bool, got {self.mirrored!r}")

    @classmethod
    def between(cls, path: StraightPath, centreline: StraightPath) -> RoadFrame:
        """The centreline ``centreline`` in the frame of a vehicle on ``path``.

        Raises:
            ValueError: the centreline is not parallel to the path (the controllers'
                road bands run along their path).

        """
        (pc, ps), (cc, cs) = path.direction, centreline.direction
        if abs(pc * cs - ps * cc) > 1e-9:
            raise ValueError(
                f"the road's centreline (heading {centreline.heading!r} rad) must be parallel "
                f"to the vehicle's path (heading {path.heading!r} rad): the controllers "
                "measure the road across their path"
            )
        origin = np.array([centreline.origin], dtype=np.float64)
        offset = float(path.local_coordinates(origin)[0, 1])
        return cls(offset=offset + 0.0, mirrored=pc * cc + ps * cs < 0.0)

    @property
    def is_centred(self) -> bool:
        """The vehicle drives on the centreline: ``d`` is the distance from the road's centre."""
        return self.offset == 0.0

    def lateral(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Offsets ``d`` [m] from the vehicle's path as offsets from the centreline [m].

        Returns ``d`` itself (no copy) when the vehicle drives on the centreline.
        """
        return d if self.is_centred else d - self.offset

    def to_road(self, pedestrians: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(N, 4)`` rows ``(s, d, v_s, v_d)`` with ``d`` measured from the centreline.

        Returns the input itself (no copy) when the vehicle drives on the centreline.
        """
        if self.is_centred:
            return pedestrians
        shifted = np.array(pedestrians, dtype=np.float64)
        shifted[..., 1] -= self.offset
        return shifted

    def to_path(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(..., 2)`` points ``(s, d)`` with ``d`` from the centreline, back on the path."""
        if self.is_centred:
            return points
        shifted = np.array(points, dtype=np.float64)
        shifted[..., 1] += self.offset
        return shifted


def road_of(scenario: Scenario, vehicle: str | None = None) -> RoadFrame:
    """The road in the frame of the vehicle agent ``vehicle`` of ``scenario``.

    ``vehicle`` is an agent name of ``vehicle_names(scenario.n_vehicles)``; it drives the
    path of the same index. ``None``: the scenario's only vehicle.

    Raises:
        ValueError: ``vehicle`` is not one of the scenario's vehicles, or ``None`` while
            the scenario has several.

    """
    names = vehicle_names(scenario.n_vehicles)
    if vehicle is None:
        if len(names) > 1:
            raise ValueError(
                f"scenario {scenario.name!r} has {len(names)} vehicles: name the one whose "
                f"road frame to take, one of {', '.join(names)}"
            )
        vehicle = names[0]
    if vehicle not in names:
        raise ValueError(
            f"scenario {scenario.name!r} has no vehicle {vehicle!r}; its vehicles: "
            f"{', '.join(names)}"
        )
    return RoadFrame.between(scenario.paths[names.index(vehicle)], scenario.zones.centreline)
