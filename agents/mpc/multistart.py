"""The yield-or-go multistart strategy, plain numpy: guesses, staged attempts, selection.

Warm starting alone can lock the plan into one homotopy class (yield before the
pedestrian, or go first). While the decision is open (a pedestrian has not cleared the
lane, the vehicle has not passed it, the conflict is within reach of the horizon) a
second attempt runs from a plan of the other class: the tracked plan of that class from
the previous step if there is one, else a heuristic (``yield``: constant deceleration to
stop ``yield_margin`` before d_min of the nearest conflict; ``rush``: full acceleration).
If the heuristic converges into the warm plan's class, it is retried only after
``alt_retry_steps`` steps. The lower-cost successful plan wins; a fresh plan replaces the
warm one only if it is cheaper by more than ``switch_tolerance`` (relative). If no
attempt is clean, the remaining heuristics are tried, then the soft fallback (one slack
per step), ranked by speed-weighted violation (standing close to a pedestrian is safer
than passing close).

Comfort bound: every solve first bounds the inputs below by ``a_comfort``; only if no
clean plan exists under it is the bound relaxed and the staged solve repeated: first to
each bound of ``comfort_relaxation`` in turn (the first guesses only: warm, opposite
class, braking branch), then to ``a_min`` (the full stage). The contingency branch's own
inputs may brake fully while its belief weight is below ``contingency_emergency_belief``.

Nothing here calls a solver: :meth:`Multistart.solve` takes the backend's ``run`` and the
problem's ``exposure`` as callables, so the strategy is testable with a stand-in.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from negotiation.agents.mpc.backend import Attempt, Guess
from negotiation.agents.mpc.inputs import SolveInputs
from negotiation.agents.mpc.layout import DecisionLayout, SlackLayout
from negotiation.agents.mpc.solution import FloatArray
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import double_integrator

Run = Callable[[SlackLayout, Guess], Attempt]
"""One attempt of the backend from a guess, with this solve's parameters."""

Exposure = Callable[[FloatArray], float]
"""Speed-weighted d_min violation [m^2/s] of a decision vector, with this solve's inputs."""


@dataclass(frozen=True, slots=True)
class DecisionContext:
    """Is the yield/go decision open, and where is the nearest conflict?"""

    open: bool
    x_conflict: float  # nearest relevant conflict x [m] (nan if none)
    d_min: float  # its d_min [m]


CLOSED = DecisionContext(False, math.nan, 0.0)


def decision_context(
    spec: ProblemSpec, implicit: bool, inputs: SolveInputs, x0: float
) -> DecisionContext:
    """The decision context of a vehicle at ``x0`` [m] among the solve's pedestrians."""
    if inputs.x.shape[0] == 0:
        return CLOSED
    best_x, best_d = math.inf, 0.0
    reach = spec.max_reach_m
    for k in range(inputs.x.shape[0]):
        dmin = float(inputs.d_min[k])
        cands: list[tuple[float, float]] = []  # (x_conflict, min |y| ahead in horizon)
        if not implicit:
            y_h = float(inputs.heading[k] * inputs.y[k])
            walk = float(inputs.v_ref[k]) * spec.horizon_s
            if -(walk + dmin) < y_h < dmin:
                cands.append((float(inputs.x[k]), 0.0))
        else:
            assert inputs.predicted is not None
            pr = inputs.predicted[k]
            j = int(np.argmin(np.abs(pr[:, 1])))
            if abs(pr[j, 1]) < dmin:
                cands.append((float(pr[j, 0]), abs(pr[j, 1])))
        if inputs.cv_predicted is not None:
            cvk = inputs.cv_predicted[k]
            j = int(np.argmin(np.abs(cvk[:, 1])))
            if abs(cvk[j, 1]) < dmin:
                cands.append((float(cvk[j, 0]), abs(cvk[j, 1])))
        for xc, _ in cands:
            if x0 < xc + dmin and xc - x0 < reach + dmin and xc < best_x:
                best_x, best_d = xc, dmin
    if not math.isfinite(best_x):
        return CLOSED
    return DecisionContext(True, best_x, best_d)


def speed_weighted_violation(
    branches: Sequence[tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
) -> float:
    """``sum_i v(i) max(0, d_min - d(i))`` [m^2/s] over branches.

    Args:
        branches: per branch (pedestrian positions ``(K, N+1, 2)`` [m], vehicle positions
            ``(N+1,)`` [m], speeds ``(N+1,)`` [m/s], d_min ``(K,)`` [m]).
    """
    total = 0.0
    for arr, xv, vv, dm in branches:
        d = np.hypot(xv[None, 1:] - arr[:, 1:, 0], arr[:, 1:, 1])
        total += float(np.sum(vv[None, 1:] * np.maximum(dm[:, None] - d, 0.0)))
    return total


class Multistart:
    """Guesses, staged attempts and plan selection, with the warm starts between solves.

    Args:
        spec: the problem's parameters, limits and step.
        decision: the decision vector's layout.
        primary_mode: slack layout of the first attempts (the backend's).
        fallback_mode: slack layout of the soft fallback, None: none.
    """

    def __init__(
        self, spec: ProblemSpec, decision: DecisionLayout, primary_mode: SlackLayout,
        fallback_mode: SlackLayout | None,
    ) -> None:
        self.spec = spec
        self.decision = decision
        self.primary_mode = primary_mode
        self.fallback_mode = fallback_mode
        n = spec.horizon_steps
        # x(N) = x0 + v0 T + sum_i wx_i u_i
        self._wx = spec.dt * spec.dt * (n - np.arange(n) - 0.5)
        self.warm: Guess | None = None  # chosen plan of the last step, shifted
        self.alt: Guess | None = None  # best plan of the other class, shifted
        self.cooldown = 0  # steps until the heuristic opposite guess is retried
        self.soft_streak = False  # the last chosen plan violated d_min
        self.inputs = SolveInputs.empty()  # the current solve's pedestrians
        self.input_floor = spec.comfort_bound  # [m/s^2] lower input bound of this solve

    def reset(self) -> None:
        """Forget the warm starts (call at the start of an episode)."""
        self.warm = None
        self.alt = None
        self.cooldown = 0
        self.soft_streak = False

    # ------------------------------------------------------------- bounds
    def floors(self) -> FloatArray:
        """(nu,) lower input bounds [m/s^2] of the next attempts.

        The floor; the contingency branch's own inputs may brake fully (``a_min``)
        while its belief weight is below ``contingency_emergency_belief``.
        """
        out = np.full(self.decision.n_inputs, self.input_floor)
        if self.inputs.contingency_belief < self.spec.params.contingency_emergency_belief:
            out[self.spec.horizon_steps :] = self.spec.a_min
        return out

    # ------------------------------------------------------------- guesses
    def simulate_inputs(self, x0: float, v0: float, policy: str, x_stop: float) -> FloatArray:
        """Inputs ``(N,)`` of a simple policy, respecting input and speed bounds.

        ``go``: u = (v_ref - v)/1 s; ``rush``: full acceleration (pass the
        conflict as early as possible); ``yield``: constant deceleration to stop
        at ``x_stop`` (full braking if already past it).
        """
        spec = self.spec
        dt = spec.dt
        u = np.zeros(spec.horizon_steps)
        x, v = x0, v0
        floor = self.input_floor
        a_stop = floor
        if policy == "yield":
            gap = x_stop - x0
            a_stop = floor if gap <= 0.05 else max(floor, -v0 * v0 / (2.0 * gap))
        for i in range(spec.horizon_steps):
            if policy == "go":
                a = (spec.params.v_ref - v) / 1.0
            elif policy == "rush":
                a = spec.a_max
            else:
                a = a_stop if v > 0.0 else 0.0
            a = min(max(a, floor), spec.a_max)
            a = min(max(a, (spec.v_min - v) / dt), (spec.v_max - v) / dt)
            u[i] = a
            x, v = double_integrator(x, v, a, dt)
        return u

    def passes(self, u: FloatArray, x0: float, v0: float, ctx: DecisionContext) -> bool:
        """Homotopy class of a plan: does the vehicle pass the nearest conflict?"""
        x_end = x0 + v0 * self.spec.horizon_s + float(self._wx @ u[: self.spec.horizon_steps])
        return x_end > ctx.x_conflict

    def heuristic(self, policy: str, x0: float, v0: float, ctx: DecisionContext) -> Guess:
        """Named heuristic initial guess (``go``, ``rush`` or ``yield``)."""
        x_stop = (
            ctx.x_conflict - ctx.d_min - self.spec.params.yield_margin if ctx.open else math.inf
        )
        return Guess(policy, self.with_contingency(
            self.simulate_inputs(x0, v0, policy, x_stop), v0))

    def with_contingency(self, u: FloatArray, v0: float) -> FloatArray:
        """Append the contingency branch's guess: after the shared inputs, stop at the floor.

        With no plausible non-reactive pedestrian (every contingency d_min is 0) the branch
        copies the nominal plan instead (a braking guess then led the SQP into a worse
        local plan on some corpus states).
        """
        dec = self.decision
        if not dec.mixed:
            return u
        if self.branch_idle():
            return np.concatenate([u, u[dec.shared :]])
        dt = self.spec.dt
        v = v0 + dt * float(np.sum(u[: dec.shared]))
        uc = np.zeros(dec.n_contingency)
        for j in range(dec.n_contingency):
            a = max(self.floors()[-1], -max(v, 0.0) / dt)
            uc[j] = a
            v += dt * a
        return np.concatenate([u, uc])

    def branch_idle(self) -> bool:
        """Is the contingency branch idle (mixed, every contingency d_min is 0)?

        No pedestrian is then a plausible non-reactive one: the branch has nothing to
        keep its distance from.
        """
        return self.decision.mixed and not np.any(self.inputs.d_min_contingency > 0.0)

    def idle_branch(self, g: Guess) -> Guess:
        """A stored plan for this solve: an idle branch restarts as a copy of the nominal.

        A branch stored while it braked for a plausible non-reactive pedestrian is far
        from the idle branch's optimum (the nominal plan's copy), and the Gauss-Newton
        SQP started there can stall at a braking plan many times as costly. The
        multipliers of the branch's bounds and rows are dropped with it.
        """
        if not self.branch_idle():
            return g
        dec, n = self.decision, self.spec.horizon_steps
        u = g.u.copy()
        u[n:] = u[dec.shared : n]
        lam_x, lam_g = g.lam_x, g.lam_g
        if lam_x is not None and lam_g is not None:
            lam_x = lam_x.copy()
            lam_x[n:] = 0.0
            lam_g = lam_g.copy()
            m = dec.distance_rows
            rows = lam_g[n : n + n * m].reshape(n, self.decision.n_pedestrians, 2)
            rows[:, :, 1] = 0.0  # the contingency rows (a view into lam_g)
            lam_g[n + n * m :] = 0.0  # the branch's speed rows
        return Guess(g.name, u, lam_x, lam_g)

    def braking_branch(self, first: Guess, result: Attempt, v0: float) -> Guess | None:
        """The warm nominal plan with a fresh braking branch, after a failed warm start.

        Only if the warm attempt failed or violated d_min while the branch is active
        (mixed); else None.

        A stored branch that braked late for the pedestrian's earlier motion can lead the
        Gauss-Newton SQP to a stationary point of the exact penalty that violates d_min,
        where the same nominal plan with a branch braking at once is clean.
        """
        if first.name != "warm" or not self.decision.mixed or self.branch_idle():
            return None
        if result.ok and not result.soft:
            return None
        return Guess("warm-braking", self.with_contingency(first.u[: self.spec.horizon_steps], v0))

    def guesses(self, x0: float, v0: float, ctx: DecisionContext) -> list[Guess]:
        """Initial guesses: warm start, plus one of the opposite class if open.

        The opposite-class guess is the tracked plan of that class from the
        previous step when there is one, else the ``rush``/``yield`` heuristic.
        """
        first = None if self.warm is None else self.idle_branch(self.warm)
        if first is None:
            first = self.heuristic("go", x0, v0, ctx)
        out = [first]
        if self.spec.params.multistart and ctx.open:
            alt_go = not self.passes(first.u, x0, v0, ctx)
            tracked = self.alt
            if tracked is not None and self.passes(tracked.u, x0, v0, ctx) == alt_go:
                name = "go-tracked" if alt_go else "yield-tracked"
                out.append(self.idle_branch(Guess(name, tracked.u, tracked.lam_x, tracked.lam_g)))
            elif self.cooldown <= 0 or self.warm is None:
                out.append(self.heuristic("rush" if alt_go else "yield", x0, v0, ctx))
            else:
                self.cooldown -= 1
        return out

    # ------------------------------------------------------------ shifting
    def shift_inputs(self, u: FloatArray) -> FloatArray:
        """Shift nominal (and contingency) inputs one step, repeating the last."""
        n, nu = self.spec.horizon_steps, self.decision.n_inputs
        out = [u[1:n], u[n - 1 : n]]
        if self.decision.n_contingency:
            out += [u[n + 1 : nu], u[nu - 1 : nu]]
        return np.concatenate(out)

    def shift_warm(self, att: Attempt) -> Guess:
        """Shift an accepted plan (and multipliers) one step for the next solve."""
        n, m, nu = self.spec.horizon_steps, self.decision.distance_rows, self.decision.n_inputs
        u = self.shift_inputs(att.w[:nu])
        lam_x = lam_g = None
        if att.lam_x is not None and att.lam_g is not None:
            lx, lg = att.lam_x, att.lam_g
            lam_x = self.shift_inputs(lx[:nu])
            # g = [v(1..N); N blocks of m distance rows; v_c; terminal rows; N blocks of K
            # band-stop rows]: drop step 1, repeat step N; the terminal rows (one per
            # pedestrian and branch) are kept
            e, nc = n + n * m, self.decision.n_contingency
            parts = [lg[1:n], lg[n - 1 : n], lg[n + m : e], lg[e - m : e]]
            if nc:
                parts += [lg[e + 1 : e + nc], lg[e + nc - 1 : e + nc]]
            t = e + nc + self.decision.terminal
            parts.append(lg[e + nc : t])
            k = self.decision.n_pedestrians if self.decision.band_rows else 0
            if k:  # band-stop rows: N blocks of K, shifted like the distance rows
                parts += [lg[t + k :], lg[len(lg) - k :]]
            lam_g = np.concatenate(parts)
        return Guess("warm", u, lam_x, lam_g)

    def shift_guess(self, g: Guess) -> Guess:
        """Shift a stored guess one step (inputs only)."""
        return Guess(g.name, self.shift_inputs(g.u))

    # ----------------------------------------------------------- selection
    def select(self, attempts: Sequence[Attempt], exposure: Exposure) -> Attempt | None:
        """Pick the plan among successful attempts.

        Hard attempts: lowest cost; the warm one wins within ``switch_tolerance``.
        Soft attempts (d_min already violated): lowest speed-weighted violation
        first, cost second, because a vehicle standing close to a pedestrian is
        safer than one passing close (the slack penalty alone cannot tell the two apart).
        """
        ok = [a for a in attempts if a.ok]
        if not ok:
            return None
        if any(a.soft for a in ok):
            expo = [exposure(a.w) for a in ok]
            lowest = min(expo)
            ok = [a for a, e in zip(ok, expo, strict=True) if e <= lowest + 0.01]
        best = min(ok, key=lambda a: a.cost)
        warm = next((a for a in ok if a.name == "warm"), None)
        tol = self.spec.params.switch_tolerance
        if warm is not None and best is not warm and best.cost >= warm.cost - tol * abs(warm.cost):
            return warm
        return best

    def solve_staged(
        self, run: Run, exposure: Exposure, x0: float, v0: float, ctx: DecisionContext,
        soft_fallback: bool = True, heuristics: bool = True,
    ) -> tuple[Attempt | None, list[Attempt]]:
        """Run the guesses in stages; return the chosen attempt and all attempts.

        1. warm start (+ opposite-class guess if the decision is open);
        2. if no attempt is a clean success (successful and within d_min), the
           heuristics ``rush``, ``go``, ``yield`` not tried yet (skipped while
           the previous plan already violated d_min: the violation persists);
        3. if still none, the per-step-slack problem from the previous soft
           plan and/or the least exposed successful attempts (or the first
           guess and ``yield``), chosen by speed-weighted violation (only with
           ``soft_fallback``).
        Without ``heuristics`` only stage 1 runs (and its plan is returned only if clean).
        A violating primary plan is returned if nothing better succeeded.
        """
        guesses = self.guesses(x0, v0, ctx)
        mode = self.primary_mode
        attempts = [run(mode, g) for g in guesses]
        braking = self.braking_branch(guesses[0], attempts[0], v0)
        if braking is not None:
            attempts.append(run(mode, braking))
        chosen = self.select([a for a in attempts if not a.soft], exposure)
        if chosen is not None or self.decision.n_pedestrians == 0 or not heuristics:
            return chosen, attempts
        if not self.soft_streak:
            tried = {g.name for g in guesses}
            for policy in ("rush", "go", "yield"):
                if policy not in tried:
                    attempts.append(run(mode, self.heuristic(policy, x0, v0, ctx)))
            chosen = self.select([a for a in attempts if not a.soft], exposure)
            if chosen is not None:
                return chosen, attempts
        if soft_fallback and self.spec.params.soft_fallback and self.fallback_mode is not None:
            nu = self.decision.n_inputs
            ok = sorted((a for a in attempts if a.ok), key=lambda a: exposure(a.w))
            seeds = [self.warm] if self.soft_streak and self.warm is not None else []
            seeds += [Guess(a.name, a.w[:nu]) for a in ok[: 2 - len(seeds)]]
            if not seeds:
                seeds = [guesses[0], self.heuristic("yield", x0, v0, ctx)]
            step = [run(self.fallback_mode, g) for g in seeds]
            attempts.extend(step)
            chosen = self.select(step, exposure)
        if chosen is None:  # a violating primary plan is still a valid soft plan
            chosen = self.select(attempts, exposure)
        return chosen, attempts

    def solve(
        self, run: Run, exposure: Exposure, set_floors: Callable[[FloatArray], None],
        x0: float, v0: float, ctx: DecisionContext,
    ) -> tuple[Attempt | None, list[Attempt]]:
        """Staged attempts under the comfort bound, relaxed in steps if none is clean.

        ``set_floors`` hands the input bounds of the next attempts to the backend. The
        bounds of ``comfort_relaxation`` between the comfort bound and ``a_min`` run the
        first guesses only, and their plan is taken only if clean; the last stage
        (``a_min``) is the full one. The soft fallback runs only in the last stage: the
        relaxed problem holds every plan of the bounded one, so its fallback searches a
        superset.
        """
        spec = self.spec
        comfort = spec.comfort_bound
        relaxable = comfort > spec.a_min
        self.input_floor = comfort
        set_floors(self.floors())
        chosen, attempts = self.solve_staged(
            run, exposure, x0, v0, ctx, soft_fallback=not relaxable)
        for bound in spec.params.comfort_relaxation:
            if (chosen is not None and not chosen.soft) or bound <= spec.a_min:
                break
            self.input_floor = bound
            set_floors(self.floors())
            stepped, more = self.solve_staged(
                run, exposure, x0, v0, ctx, soft_fallback=False, heuristics=False)
            attempts = attempts + more
            if stepped is not None and not stepped.soft:
                chosen = stepped
        if (chosen is None or chosen.soft) and relaxable:
            # no clean plan within the comfort bound: relax it to full braking
            self.input_floor = spec.a_min
            set_floors(self.floors())
            relaxed, more = self.solve_staged(run, exposure, x0, v0, ctx)
            attempts = attempts + more
            if relaxed is not None and (chosen is None or not relaxed.soft or (
                    exposure(relaxed.w) < exposure(chosen.w))):
                chosen = relaxed
        return chosen, attempts

    def after_solve(
        self, chosen: Attempt | None, attempts: Sequence[Attempt], x0: float, v0: float,
        ctx: DecisionContext,
    ) -> None:
        """Update the warm start and the tracked opposite-class plan."""
        if chosen is None:  # keep the old plans, time-aligned
            self.warm = None if self.warm is None else self.shift_guess(self.warm)
            self.alt = None if self.alt is None else self.shift_guess(self.alt)
            return
        n = self.spec.horizon_steps
        self.warm = self.shift_warm(chosen)
        self.soft_streak = chosen.soft
        self.alt = None
        if not ctx.open:
            self.cooldown = 0
            return
        cls = self.passes(chosen.w[:n], x0, v0, ctx)
        others = [
            a for a in attempts
            if a.ok and not a.soft and a is not chosen
            and self.passes(a.w[:n], x0, v0, ctx) != cls
        ]
        if others:
            self.alt = self.shift_warm(min(others, key=lambda a: a.cost))
        elif any(a.name in ("rush", "yield") for a in attempts):
            # the heuristic guess found no distinct plan: retry it only after
            # ``alt_retry_steps`` steps (the warm plan's class is re-checked then)
            self.cooldown = self.spec.params.alt_retry_steps
