"""The fast solver on the shipped corpus of hard closed-loop states (with Ipopt's plan cost)."""

from __future__ import annotations

from pathlib import Path

import pytest

from negotiation.agents.mpc.corpus import CorpusConfig, check, load

CORPUS = Path(__file__).resolve().parents[2] / "data" / "mpc_hard_states.json"


def test_the_corpus_covers_both_kinds_and_scenarios() -> None:
    states = load(CORPUS)
    assert len(states) >= 80
    assert {(s["scenario"], s["kind"]) for s in states} == {
        (scenario, kind) for scenario in ("paper-mixed", "paper-sfm")
        for kind in ("explicit", "implicit")
    }
    assert any(s["inputs"].get("d_min_contingency", [0.0])[0] > 0.0 for s in states)


def test_fast_solver_reaches_ipopts_plan_on_99_percent_of_the_feasible_states() -> None:
    result = check(load(CORPUS))
    assert result.feasible >= 0.9 * result.states
    assert result.share >= 0.99, result.failures
    assert result.worst_gap <= CorpusConfig().cost_tolerance


def test_bad_config_is_rejected() -> None:
    with pytest.raises(ValueError, match="CorpusConfig.every must be an integer >= 1"):
        CorpusConfig(every=0)
