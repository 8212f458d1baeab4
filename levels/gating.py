"""Which level is open in which zone.

The channel between the vehicle and pedestrian ``k`` follows pedestrian ``k``'s
zone. Paper, Sec. III-C: cooperation starts in the safe zone, the strategic
and tactical levels open in the near zone (and stay open on the road), the
operational level is always open (safety only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from negotiation.levels.signals import Level
from negotiation.zones import Zone


def _paper_table() -> dict[Level, frozenset[Zone]]:
    every_zone = frozenset(Zone)
    near_or_road = frozenset({Zone.NEAR, Zone.ROAD})
    return {
        Level.COOPERATION: every_zone,
        Level.STRATEGIC: near_or_road,
        Level.TACTICAL: near_or_road,
        Level.OPERATIONAL: every_zone,
    }


@dataclass(frozen=True, slots=True)
class GatingRule:
    """The zones in which each level is open.

    Attributes:
        open_in: for each level, the zones of the pedestrian in which the
            channel between it and the vehicle carries that level.

    """

    open_in: dict[Level, frozenset[Zone]] = field(default_factory=_paper_table)

    def __post_init__(self) -> None:
        missing = [level.label for level in Level if level not in self.open_in]
        if missing:
            raise ValueError(f"GatingRule.open_in lacks the levels {missing}; give all four")
        if Zone.ROAD not in self.open_in[Level.OPERATIONAL]:
            raise ValueError("the operational level must be open on the road (safety only)")

    def is_open(self, level: Level, zone: Zone) -> bool:
        """Whether ``level`` is open for a pedestrian in ``zone``."""
        return zone in self.open_in[level]

    def open_mask(self, zones: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Open levels per pedestrian channel.

        Args:
            zones: zone code of every pedestrian, shape ``(N,)``.

        Returns:
            ``mask[k, level]`` is True where the level is open, shape ``(N, 4)``.

        """
        mask: NDArray[np.bool_] = self.table[zones].astype(bool)
        return mask

    @property
    def table(self) -> NDArray[np.int8]:
        """Lookup table ``[zone, level] -> open`` (1) or closed (0), shape ``(3, 4)``."""
        table = np.zeros((len(Zone), len(Level)), dtype=np.int8)
        for level, zones in self.open_in.items():
            for zone in zones:
                table[zone, level] = True
        return table


def open_levels(zone: Zone, rule: GatingRule | None = None) -> frozenset[Level]:
    """The levels open for a pedestrian standing in ``zone``."""
    rule = rule or GatingRule()
    return frozenset(level for level in Level if rule.is_open(level, zone))
