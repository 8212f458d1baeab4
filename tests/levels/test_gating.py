import numpy as np
import pytest

from negotiation.levels import GatingRule, Level, open_levels
from negotiation.zones import Zone


def test_paper_table() -> None:
    assert open_levels(Zone.SAFE) == {Level.COOPERATION, Level.OPERATIONAL}
    assert open_levels(Zone.NEAR) == set(Level)
    assert open_levels(Zone.ROAD) == set(Level)


def test_open_mask_follows_each_pedestrian_zone() -> None:
    mask = GatingRule().open_mask(np.array([Zone.SAFE, Zone.NEAR]))
    assert mask[0].tolist() == [True, False, False, True]
    assert mask[1].tolist() == [True, True, True, True]


def test_a_rule_must_name_every_level() -> None:
    with pytest.raises(ValueError, match=r"lacks the levels \['operational'\]"):
        GatingRule(open_in={level: frozenset(Zone) for level in list(Level)[:3]})
