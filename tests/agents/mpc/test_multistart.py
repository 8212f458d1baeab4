"""The yield-or-go multistart strategy without a solver: guesses, selection, staging."""

from __future__ import annotations

import math

import numpy as np
import pytest

from negotiation.agents.mpc.backend import Attempt, Guess
from negotiation.agents.mpc.inputs import SolveInputs
from negotiation.agents.mpc.layout import DecisionLayout, SlackLayout
from negotiation.agents.mpc.multistart import (
    CLOSED,
    DecisionContext,
    Multistart,
    decision_context,
    speed_weighted_violation,
)
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import PedestrianParams, VehicleParams, double_integrator

SPEC = ProblemSpec(MpcParams(), VehicleParams(), PedestrianParams(), dt=0.1)
N = SPEC.horizon_steps


def walker(x: float, y: float, heading: float = 1.0) -> SolveInputs:
    one = np.ones(1)
    return SolveInputs(
        x=np.array([x]), y=np.array([y]), heading=heading * one, v_ref=1.4 * one,
        d_min=SPEC.d_min * one, d_min_contingency=SPEC.d_min * one, predicted=None,
        cv_predicted=None,
    )


def strategy(n_pedestrians: int = 1, fallback: SlackLayout | None = "step") -> Multistart:
    decision = DecisionLayout(N, n_pedestrians, False, 1)
    out = Multistart(SPEC, decision, "linf", fallback)
    out.inputs = walker(0.0, -3.0) if n_pedestrians else SolveInputs.empty()
    return out


def attempt(name: str, u: np.ndarray, cost: float, ok: bool = True, soft: bool = False
            ) -> Attempt:
    return Attempt(name, u.copy(), cost, ok, "Solve_Succeeded", 3, soft)


def travelled(u: np.ndarray, x0: float, v0: float) -> float:
    x, v = x0, v0
    for a in u:
        x, v = double_integrator(x, v, a, SPEC.dt)
    return float(x)


# ------------------------------------------------------------------ context
def test_the_decision_is_open_for_a_walker_ahead_within_reach() -> None:
    ctx = decision_context(SPEC, False, walker(0.0, -3.0), -12.5)
    assert ctx == DecisionContext(True, 0.0, SPEC.d_min)


@pytest.mark.parametrize(
    ("inputs", "x0"),
    [
        (walker(0.0, 3.0), -12.5),  # crossed: beyond d_min on the far side
        (walker(0.0, -3.0), 5.0),  # the vehicle has passed it
        (walker(100.0, -3.0), -12.5),  # out of the horizon's reach
        (SolveInputs.empty(), 0.0),
    ],
)
def test_the_decision_is_closed(inputs: SolveInputs, x0: float) -> None:
    ctx = decision_context(SPEC, False, inputs, x0)
    assert not ctx.open and math.isnan(ctx.x_conflict) and ctx.d_min == 0.0


def test_a_walker_from_plus_y_opens_the_decision_like_its_mirror() -> None:
    assert decision_context(SPEC, False, walker(0.0, 3.0, heading=-1.0), -12.5) == (
        decision_context(SPEC, False, walker(0.0, -3.0), -12.5))


# ------------------------------------------------------------------ guesses
def test_heuristics_respect_the_bounds_and_their_intent() -> None:
    s = strategy()
    rush = s.simulate_inputs(-12.5, 6.0, "rush", math.inf)
    assert rush.max() == SPEC.a_max and rush.min() >= 0.0
    stop = s.simulate_inputs(-12.5, 6.0, "yield", -3.0)
    assert stop.min() >= s.input_floor
    assert travelled(stop, -12.5, 6.0) <= -3.0 + 1e-9  # stands before the stop line
    go = s.simulate_inputs(-12.5, 4.0, "go", math.inf)
    assert go[0] == pytest.approx(2.0)  # (v_ref - v) / 1 s, capped at a_max


def test_the_homotopy_class_is_the_double_integrator_past_the_conflict() -> None:
    s = strategy()
    ctx = DecisionContext(True, 0.0, SPEC.d_min)
    for policy in ("rush", "yield", "go"):
        u = s.simulate_inputs(-12.5, 6.0, policy, -3.0)
        assert s.passes(u, -12.5, 6.0, ctx) == (travelled(u, -12.5, 6.0) > 0.0)


def test_guesses_add_the_opposite_class_only_while_the_decision_is_open() -> None:
    s = strategy()
    assert [g.name for g in s.guesses(-12.5, 6.0, CLOSED)] == ["go"]
    ctx = decision_context(SPEC, False, s.inputs, -12.5)
    names = [g.name for g in s.guesses(-12.5, 6.0, ctx)]
    assert names[0] == "go" and names[1] in ("rush", "yield") and len(names) == 2


def test_a_tracked_plan_of_the_other_class_replaces_the_heuristic() -> None:
    s = strategy()
    ctx = decision_context(SPEC, False, s.inputs, -12.5)
    go = s.simulate_inputs(-12.5, 6.0, "rush", math.inf)
    stop = s.simulate_inputs(-12.5, 6.0, "yield", -3.0)
    s.warm, s.alt = Guess("warm", go), Guess("yield", stop)
    assert [g.name for g in s.guesses(-12.5, 6.0, ctx)] == ["warm", "yield-tracked"]
    s.alt, s.cooldown = None, 2  # no distinct plan last time: wait before retrying
    assert [g.name for g in s.guesses(-12.5, 6.0, ctx)] == ["warm"]
    assert s.cooldown == 1


# ---------------------------------------------------------------- selection
def test_the_warm_plan_wins_within_the_switch_tolerance() -> None:
    s = strategy()
    u = np.zeros(N)
    warm, fresh = attempt("warm", u, 100.0), attempt("yield", u, 99.5)
    assert s.select([warm, fresh], lambda w: 0.0) is warm
    cheaper = attempt("yield", u, 98.0)
    assert s.select([warm, cheaper], lambda w: 0.0) is cheaper
    assert s.select([attempt("warm", u, 1.0, ok=False)], lambda w: 0.0) is None


def test_soft_plans_are_ranked_by_speed_weighted_violation_first() -> None:
    s = strategy()
    close = attempt("go", np.full(N, 1.0), 1.0, soft=True)
    standing = attempt("yield", np.full(N, -1.0), 5.0, soft=True)
    exposure = {id(close.w): 3.0, id(standing.w): 0.5}
    assert s.select([close, standing], lambda w: exposure[id(w)]) is standing


def test_speed_weighted_violation() -> None:
    ped = np.zeros((1, 3, 2))  # standing at the origin
    xs, vs = np.array([-3.0, -2.0, -1.0]), np.array([1.0, 2.0, 0.0])
    # d = 2, 1 at steps 1, 2; d_min 2.5: 2 * 0.5 + 0 * 1.5
    assert speed_weighted_violation([(ped, xs, vs, np.array([2.5]))]) == pytest.approx(1.0)


# ------------------------------------------------------------------ staging
class Stand:
    """A stand-in backend: every attempt returns its guess with a cost of its choosing."""

    def __init__(self, soft_modes: tuple[str, ...] = (), clean_below: float = math.inf) -> None:
        self.calls: list[tuple[str, str]] = []
        self.floors: list[float] = []
        self.soft_modes = soft_modes
        self.clean_below = clean_below  # attempts are soft unless the floor is below this

    def run(self, mode: SlackLayout, guess: Guess) -> Attempt:
        self.calls.append((mode, guess.name))
        soft = mode in self.soft_modes or self.floors[-1] >= self.clean_below
        return Attempt(guess.name, guess.u.copy(), float(np.sum(guess.u**2)), True,
                       "Solve_Succeeded", 1, soft)

    def set_floors(self, floors: np.ndarray) -> None:
        self.floors.append(float(floors.min()))


def test_a_clean_first_attempt_ends_the_solve_under_the_comfort_bound() -> None:
    s, stand = strategy(), Stand()
    chosen, attempts = s.solve(stand.run, lambda w: 0.0, stand.set_floors, -12.5, 6.0, CLOSED)
    assert chosen is not None and chosen.name == "go" and len(attempts) == 1
    assert stand.floors == [SPEC.comfort_bound]


def test_no_clean_plan_tries_the_heuristics_then_full_braking() -> None:
    s = strategy()
    stand = Stand(clean_below=SPEC.comfort_bound)  # clean only once relaxed to a_min
    chosen, attempts = s.solve(stand.run, lambda w: 0.0, stand.set_floors, -12.5, 6.0, CLOSED)
    assert stand.floors == [SPEC.comfort_bound, SPEC.a_min]
    modes = [mode for mode, _ in stand.calls]
    names = [name for _, name in stand.calls]
    assert names[:3] == ["go", "rush", "yield"]  # the first guess, then the other heuristics
    # no per-step-slack fallback under the comfort bound: the relaxed problem holds its plans
    assert "step" not in modes and names[3] == "go" and len(names) == 4
    assert chosen is not None and not chosen.soft  # the relaxed solve's clean plan
    assert len(attempts) == len(stand.calls)


def test_the_soft_fallback_runs_once_relaxed_if_no_plan_is_clean() -> None:
    s = strategy()
    stand = Stand(soft_modes=("linf", "step"))  # nothing is ever clean
    chosen, attempts = s.solve(stand.run, lambda w: 0.0, stand.set_floors, -12.5, 6.0, CLOSED)
    assert stand.floors == [SPEC.comfort_bound, SPEC.a_min]
    comfort = stand.calls[:3]
    relaxed = stand.calls[3:]
    assert [mode for mode, _ in comfort] == ["linf"] * 3
    assert [mode for mode, _ in relaxed][:3] == ["linf"] * 3 and "step" in dict(relaxed)
    assert chosen is not None and chosen.soft and len(attempts) == len(stand.calls)


STEPPED = ProblemSpec(MpcParams(comfort_relaxation=(-4.0, -5.0, -7.0)), VehicleParams(),
                      PedestrianParams(), dt=0.1)


def stepped_strategy() -> Multistart:
    out = Multistart(STEPPED, DecisionLayout(N, 1, False, 1), "linf", "step")
    out.inputs = walker(0.0, -3.0)
    return out


def test_the_relaxation_stops_at_the_first_bound_with_a_clean_plan() -> None:
    s = stepped_strategy()
    stand = Stand(clean_below=-4.5)  # clean from -5 m/s^2 on
    chosen, attempts = s.solve(stand.run, lambda w: 0.0, stand.set_floors, -12.5, 6.0, CLOSED)
    assert stand.floors == [STEPPED.comfort_bound, -4.0, -5.0]
    names = [name for _, name in stand.calls]
    # the stepped stages run the first guess only (no heuristics, no fallback)
    assert names == ["go", "rush", "yield", "go", "go"]
    assert chosen is not None and not chosen.soft and s.input_floor == -5.0
    assert len(attempts) == len(stand.calls)


def test_without_a_clean_stepped_plan_the_full_stage_runs_at_a_min() -> None:
    s = stepped_strategy()
    stand = Stand(soft_modes=("linf", "step"))  # nothing is ever clean
    chosen, _ = s.solve(stand.run, lambda w: 0.0, stand.set_floors, -12.5, 6.0, CLOSED)
    # -7 m/s^2 lies below a_min (-6): skipped
    assert stand.floors == [STEPPED.comfort_bound, -4.0, -5.0, STEPPED.a_min]
    modes = [mode for mode, _ in stand.calls]
    assert [name for _, name in stand.calls][5:8] == ["go", "rush", "yield"]
    assert "step" not in modes[:8] and "step" in modes[8:]  # the fallback only at a_min
    assert chosen is not None and chosen.soft


@pytest.mark.parametrize("bounds", [(-2.0,), (-3.0,), (-4.0, -4.0), (-5.0, -4.0), (-16.0,),
                                    (math.nan,), [-4.0], (True,), ("-4",)])
def test_bad_relaxation_bounds_raise(bounds: object) -> None:
    with pytest.raises(ValueError, match="comfort_relaxation"):
        MpcParams(comfort_relaxation=bounds)


def test_after_a_failed_solve_the_warm_start_is_shifted_not_forgotten() -> None:
    s = strategy()
    u = np.arange(N, dtype=float)
    s.warm = Guess("warm", u)
    s.after_solve(None, [], -12.5, 6.0, CLOSED)
    assert s.warm is not None
    assert s.warm.u.tolist() == [*u[1:].tolist(), u[-1]]
