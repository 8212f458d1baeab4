"""The fast solver's warm-started closed-loop plans against Ipopt's from cold."""

from __future__ import annotations

import pytest

from negotiation.agents.mpc.audit import audit

# paper-mixed, base seed 1: SFM pedestrians whose contingency branch goes idle after the
# first step (the warm start used to stall there at up to 30x Ipopt's cost: runs 3, 8,
# 12 and 34), and a constant-speed walker (run 0)
RUNS = (0, 3, 8, 12, 34)


def test_explicit_mpc_plans_cost_no_more_than_ipopts_in_closed_loop() -> None:
    result = audit("paper-mixed", "explicit", 1, RUNS)
    assert result.steps >= 100
    assert result.worse == ()


def test_bad_tolerance_is_rejected() -> None:
    with pytest.raises(ValueError, match="cost_tolerance and cost_floor must be >= 0"):
        audit("paper-mixed", "explicit", 1, (0,), cost_tolerance=-1.0)
