"""Which pedestrians an MPC must consider: those that can reach the vehicle within the horizon.

Selection (a reachability test, so it holds whatever the pedestrians do):

* the vehicle's centre at step ``i`` of the horizon lies in ``[x_lo(i), x_hi(i)]`` on
  ``y = 0``: ``x_hi`` accelerates at ``a_max`` up to ``v_max``, ``x_lo`` brakes at ``a_min``
  down to ``v_min`` (the MPC's own double integrator and bounds, so every plan it may
  choose, the shifted fallback and full braking stay inside);
* the *path band* of step ``i`` is that segment grown by ``band`` (the MPC's ``d_min``, the
  largest distance any of its constraints asks for) on every side;
* a pedestrian moves at most ``max_speed · t_i`` by step ``i`` (``max_speed``: the larger of
  the scenario's pedestrian speed cap, which the env enforces, and the MPC's ``v_ped_ref``,
  the fastest its own pedestrian model walks);
* a pedestrian is *relevant* if at some step ``i = 0..N`` its distance to the band of step
  ``i`` is at most ``max_speed · t_i``. A pedestrian left out is farther than ``d_min`` from
  every position the vehicle can take at every step, under every prediction the MPC makes
  (SFM, sigmoid or constant velocity, all bounded by ``max_speed``): none of its distance
  constraints can be active, so leaving it out changes no constraint of the problem (only
  its cost term ``w3 / d^4``, which is below ``w3 / d_min^4``, is dropped).

The controller builds one problem per block count of ``block_counts`` (``max_pedestrians``,
then the larger ``larger_blocks``, each at most N). Each step the smallest problem that holds
every relevant pedestrian is solved: relevant pedestrians fill its slots in index order and
the unused slots get an inert pedestrian (far behind the vehicle and off the road, ~no
weight, no distance). Every relevant pedestrian is then in the problem, and the argument
above holds.

If more are relevant than even the largest problem holds (an *overflow*), the largest
problem keeps the ``K - 1`` pedestrians whose reach starts lowest on the road (the smallest
vehicle position at which they can reach the band, ``lowest_reach``) and its last slot
holds a *wall*: a still pedestrian on the vehicle's line at ``x_cap + d_min``, where
``x_cap`` is ``WALL_MARGIN`` below the lowest reach of every pedestrian left out. Its
distance constraint ``(x - x_wall)^2 >= d_min^2`` keeps every planned position at or
below ``x_cap`` (a step of at most ``v_max dt < 2 d_min`` cannot jump past the wall), so
a left-out pedestrian cannot reach the band of any position the plan takes; full braking
stays below the cap, so the problem keeps a feasible plan. If even full braking passes the
cap (``x_cap < x_lo(N)``: too many pedestrians can reach the vehicle's stopping range) no
plan is provably safe for the left-out ones; the step counts as *uncovered* and the
selection asks the controller to brake (``Selection.brake``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MAX_SLOTS = 20
"""The most pedestrian blocks an MPC problem takes (``MpcProblem``'s limit)."""

INERT_OFFSET = 1000.0
"""[m] an unused slot's pedestrian stands this far behind the vehicle and this far off the road."""


INERT_WEIGHT = 1e-12
"""[-] an unused slot's ``w3`` factor: not 0, where the cost's square root has no derivative."""

WALL_MARGIN = 0.1
"""[m] the wall's cap stays this far below the lowest reach of a left-out pedestrian: more
than the soft distance violation a controller accepts (``max_soft_violation``, 0.05 m)."""

WALL_SPEED = 0.05
"""[m/s] the wall's ``v_ref``, the lowest the problem takes (the explicit model divides by
it): its explicit model lets the wall drift off the line by at most ``WALL_SPEED · t``."""


@dataclass(frozen=True, slots=True)
class RelevanceParams:
    """How many pedestrians the MPC problems hold, and the speed it assumes they reach."""

    # [-] pedestrian blocks of the smallest MPC problem, solved while the relevant
    # pedestrians fit: the solve grows with it (20 is the problem's limit); the paper's
    # scenes (N = 1) are unaffected
    max_pedestrians: int = 20
    # [m/s] pedestrians' top speed for the reachability test; None: the scenario's cap
    max_speed: float | None = None
    # [-] block counts of the larger problems solved when the relevant pedestrians overflow
    # the smaller ones (ascending; those up to max_pedestrians are not built)
    larger_blocks: tuple[int, ...] = (8, 12, 20)

    def __post_init__(self) -> None:
        if (
            isinstance(self.max_pedestrians, bool)
            or not isinstance(self.max_pedestrians, int)
            or not 1 <= self.max_pedestrians <= MAX_SLOTS
        ):
            raise ValueError(
                f"RelevanceParams.max_pedestrians must be an integer in [1, {MAX_SLOTS}], "
                f"got {self.max_pedestrians!r}"
            )
        if self.max_speed is not None and not 0.0 < self.max_speed < np.inf:
            raise ValueError(
                f"RelevanceParams.max_speed must be a finite speed > 0 m/s or None, got "
                f"{self.max_speed!r}"
            )
        blocks = self.larger_blocks
        if (
            not isinstance(blocks, tuple)
            or not all(
                isinstance(b, int) and not isinstance(b, bool) and 2 <= b <= MAX_SLOTS
                for b in blocks
            )
            or list(blocks) != sorted(set(blocks))
        ):
            raise ValueError(
                f"RelevanceParams.larger_blocks must be a strictly ascending tuple of integers "
                f"in [2, {MAX_SLOTS}], got {blocks!r}"
            )

    def block_counts(self, n_pedestrians: int) -> tuple[int, ...]:
        """The problems' block counts for ``n_pedestrians``, ascending (the first: the default)."""
        first = min(n_pedestrians, self.max_pedestrians)
        return tuple(sorted({first, *(min(n_pedestrians, b) for b in self.larger_blocks
                                      if b > first)}))


@dataclass(frozen=True, slots=True)
class Selection:
    """One step's pedestrians for a problem of ``blocks`` slots."""

    chosen: IntArray  # indices of the pedestrians in the problem, ascending
    blocks: int  # the problem's pedestrian blocks
    x_cap: float | None = None  # [m] highest planned position allowed (a wall); None: no wall
    brake: bool = False  # uncovered overflow: full braking passes the cap, brake


def reachable_interval(
    x0: float, v0: float, spec: ProblemSpec
) -> tuple[FloatArray, FloatArray]:
    """``(x_lo, x_hi)`` [m], ``(N+1,)``: the vehicle centre's reach at each horizon step."""
    n, dt = spec.horizon_steps, spec.dt
    k = np.arange(n + 1) * dt
    v_fast = np.minimum(v0 + spec.a_max * k, max(spec.v_max, v0))
    v_slow = np.maximum(v0 + spec.a_min * k, min(spec.v_min, v0))
    # the double integrator: x(k+1) - x(k) = dt (v(k) + v(k+1)) / 2
    x_hi = x0 + np.concatenate(([0.0], np.cumsum(0.5 * dt * (v_fast[:-1] + v_fast[1:]))))
    x_lo = x0 + np.concatenate(([0.0], np.cumsum(0.5 * dt * (v_slow[:-1] + v_slow[1:]))))
    return x_lo, x_hi


def earliest_reach(
    x0: float, v0: float, positions: FloatArray, spec: ProblemSpec, max_speed: float
) -> FloatArray:
    """Per pedestrian the first step index at which it can reach the band; ``inf``: never.

    Args:
        x0: the vehicle's position [m].
        v0: the vehicle's speed [m/s].
        positions: ``(K, 2)`` pedestrian positions [m].
        spec: the MPC's horizon, step, bounds and ``d_min`` (the band's half-width).
        max_speed: the pedestrians' top speed [m/s].
    """
    x_lo, x_hi = reachable_interval(x0, v0, spec)
    band = spec.d_min
    px = positions[:, 0:1]
    dx = np.maximum(np.maximum((x_lo - band) - px, px - (x_hi + band)), 0.0)  # (K, N+1)
    dy = np.maximum(np.abs(positions[:, 1:2]) - band, 0.0)
    walk = max_speed * spec.dt * np.arange(spec.horizon_steps + 1)
    reaches = np.hypot(dx, dy) <= walk
    first = np.argmax(reaches, axis=1).astype(np.float64)
    first[~reaches.any(axis=1)] = np.inf
    return first


def lowest_reach(
    x0: float, v0: float, positions: FloatArray, spec: ProblemSpec, max_speed: float
) -> FloatArray:
    """Per pedestrian the lowest vehicle position [m] where it can reach the band; ``inf``: never.

    At step ``i`` a pedestrian at ``(px, py)`` reaches the band around a vehicle centre ``x``
    if ``|px - x| <= d_min + r_i`` with ``r_i = sqrt((max_speed t_i)^2 - dy^2)`` and
    ``dy = max(|py| - d_min, 0)`` (the test of ``earliest_reach``); the lowest such ``x``
    within ``[x_lo(i), x_hi(i)]``, over all steps. A plan whose positions all stay below it
    keeps that pedestrian out of the band at every step.
    """
    x_lo, x_hi = reachable_interval(x0, v0, spec)
    band = spec.d_min
    walk = max_speed * spec.dt * np.arange(spec.horizon_steps + 1)
    dy = np.maximum(np.abs(positions[:, 1:2]) - band, 0.0)
    r = np.sqrt(np.maximum(walk**2 - dy**2, 0.0))  # (K, N+1)
    low = positions[:, 0:1] - band - r
    high = positions[:, 0:1] + band + r
    reaches = (walk >= dy) & (low <= x_hi) & (high >= x_lo)
    lowest = np.where(reaches, np.maximum(low, x_lo), np.inf)
    return np.asarray(lowest.min(axis=1), dtype=np.float64)


class Relevance:
    """Picks each step's pedestrians and the problem (block count) that holds them."""

    def __init__(
        self, n_pedestrians: int, spec: ProblemSpec, scenario_max_speed: float,
        relevance: RelevanceParams | None = None,
    ) -> None:
        self.config = relevance or RelevanceParams()
        self.spec = spec
        self.block_counts = self.config.block_counts(n_pedestrians)
        self.slots = self.block_counts[0]  # the default problem's blocks
        cap = self.config.max_speed if self.config.max_speed is not None else scenario_max_speed
        self.max_speed = max(cap, spec.params.ped_v_ref)
        self.enlarged = 0  # steps solved with a larger problem than the default one
        self.overflows = 0  # steps on which more were relevant than the largest problem holds
        self.uncovered = 0  # overflows on which no wall could stand ahead of the vehicle
        self.last: Selection | None = None

    def reset(self) -> None:
        """Zero the counters."""
        self.enlarged = self.overflows = self.uncovered = 0
        self.last = None

    def select(self, x0: float, v0: float, positions: FloatArray) -> Selection:
        """The pedestrians to consider and the problem for them (see the module)."""
        first = earliest_reach(x0, v0, positions, self.spec, self.max_speed)
        relevant = np.flatnonzero(np.isfinite(first))
        count = relevant.shape[0]
        for blocks in self.block_counts:
            if count <= blocks:
                self.enlarged += blocks > self.slots
                return Selection(relevant, blocks)
        self.overflows += 1
        blocks = self.block_counts[-1]
        lowest = lowest_reach(x0, v0, positions[relevant], self.spec, self.max_speed)
        order = np.argsort(lowest, kind="stable")
        kept = np.sort(relevant[order[: blocks - 1]])
        x_cap = float(lowest[order[blocks - 1 :]].min()) - WALL_MARGIN
        x_lo, _ = reachable_interval(x0, v0, self.spec)
        if x_cap < x_lo[-1]:  # even full braking passes the cap
            self.uncovered += 1
            return Selection(kept, blocks, x_cap, brake=True)
        return Selection(kept, blocks, x_cap)

    def wall_distance(self) -> float:
        """[m] the least ``|x - x_wall|`` the wall's distance constraint allows over the horizon.

        ``(x - x_wall)^2 + y_wall^2 >= d_min^2`` with ``|y_wall| <= WALL_SPEED · T``.
        """
        drift = WALL_SPEED * self.spec.dt * self.spec.horizon_steps
        return float(np.sqrt(self.spec.d_min**2 - drift**2))

    def pick(self, inputs: PedestrianInputs, x0: float, v0: float) -> PedestrianInputs:
        """The problem's inputs: the selected pedestrians' rows, then the wall, then inert rows.

        ``inputs`` holds every pedestrian (arrays of length N). When all of them are
        selected and fill the default problem, ``inputs`` is returned as it is. The
        selection is kept in ``last``; the problem's block count is the rows' length.
        """
        x = np.asarray(inputs.x, dtype=np.float64)
        y = np.asarray(inputs.y, dtype=np.float64)
        selection = self.select(x0, v0, np.column_stack((x, y)))
        self.last = selection
        chosen = selection.chosen
        if chosen.shape[0] == selection.blocks == x.shape[0]:
            return inputs
        p = self.spec
        far_x, far_y = x0 - INERT_OFFSET, -INERT_OFFSET
        inert = {"x": far_x, "y": far_y, "vy": 0.0, "v_ref": p.params.ped_v_ref,
                 "w3_scale": INERT_WEIGHT,
                 "d_min": 0.0, "heading": 1.0, "vx": 0.0, "d_min_contingency": 0.0}
        wall_x = 0.0 if selection.x_cap is None else selection.x_cap + self.wall_distance()
        wall = {**inert, "x": wall_x, "y": 0.0, "v_ref": WALL_SPEED,
                "d_min": p.d_min, "d_min_contingency": p.d_min}
        walls = int(selection.x_cap is not None)
        # fields an inert row or the wall must override
        defaults = {"w3_scale": 1.0, "d_min": p.d_min, "v_ref": p.params.ped_v_ref}
        picked: dict[str, FloatArray | None] = {}
        for name, fill in inert.items():
            raw = getattr(inputs, name)
            if raw is None and name not in defaults:
                picked[name] = None
                continue
            values = (
                np.full(x.shape[0], defaults[name]) if raw is None
                else np.asarray(raw, dtype=np.float64).reshape(-1)
            )
            picked[name] = self._padded(
                values, selection, np.array(fill), np.array(wall[name]), walls)
        for name in ("predicted", "cv_predicted"):
            raw = getattr(inputs, name)
            if raw is None:
                picked[name] = None
                continue
            still = np.tile((far_x, far_y), (p.horizon_steps + 1, 1))
            wall_still = np.tile((wall_x, 0.0), (p.horizon_steps + 1, 1))
            picked[name] = self._padded(
                np.asarray(raw, dtype=np.float64), selection, still, wall_still, walls)
        return PedestrianInputs(
            x=picked["x"], y=picked["y"], vy=picked["vy"], v_ref=picked["v_ref"],
            w3_scale=picked["w3_scale"], d_min=picked["d_min"], heading=picked["heading"],
            vx=picked["vx"], predicted=picked["predicted"], cv_predicted=picked["cv_predicted"],
            d_min_contingency=picked["d_min_contingency"],
            contingency_weight=inputs.contingency_weight,
        )

    @staticmethod
    def _padded(
        values: FloatArray, selection: Selection, inert: FloatArray, wall: FloatArray,
        walls: int,
    ) -> FloatArray:
        """``values[chosen]``, then ``walls`` wall rows, then ``inert`` rows up to ``blocks``."""
        out = np.empty((selection.blocks, *values.shape[1:]))
        k = selection.chosen.shape[0]
        out[:k] = values[selection.chosen]
        out[k : k + walls] = wall
        out[k + walls :] = inert
        return out
