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

The problem is built once with ``slots`` pedestrian blocks (``min(N, max_pedestrians)``).
Relevant pedestrians fill the slots in index order; the unused slots get an inert
pedestrian (far behind the vehicle and off the road, ~no weight, no distance). If more are
relevant than there are slots, the earliest reachable ones are kept (ties: the nearer) and
the step is counted as an overflow: then the selection is *not* safe by this argument, and
only the operational safety layer, which always checks every pedestrian, stands behind the
plan.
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


@dataclass(frozen=True, slots=True)
class RelevanceParams:
    """How many pedestrians the MPC problem holds, and the speed it assumes they reach."""

    # [-] pedestrian blocks of the MPC problem at most: the solve grows with it (20 is the
    # problem's limit); the paper's scenes (N = 1) are unaffected
    max_pedestrians: int = 20
    # [m/s] pedestrians' top speed for the reachability test; None: the scenario's cap
    max_speed: float | None = None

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


def crossing_heading(pedestrians: FloatArray) -> FloatArray:
    """Per pedestrian +1 if it crosses towards +y, -1 towards -y, from ``(x, y, vx, vy)`` rows.

    A pedestrian on the far side (``y > 0``) walking towards the road (``vy < 0``) crosses
    towards -y; every other one towards +y (the paper's pedestrians start at ``y < 0``).
    """
    towards_minus = (pedestrians[:, 1] > 0.0) & (pedestrians[:, 3] < 0.0)
    return np.where(towards_minus, -1.0, 1.0)


class Relevance:
    """Picks each step's pedestrians for a problem of ``slots`` pedestrian blocks."""

    def __init__(
        self, n_pedestrians: int, spec: ProblemSpec, scenario_max_speed: float,
        relevance: RelevanceParams | None = None,
    ) -> None:
        self.config = relevance or RelevanceParams()
        self.spec = spec
        self.slots = min(n_pedestrians, self.config.max_pedestrians)
        cap = self.config.max_speed if self.config.max_speed is not None else scenario_max_speed
        self.max_speed = max(cap, spec.params.ped_v_ref)
        self.overflows = 0  # steps on which more pedestrians were relevant than slots

    def select(self, x0: float, v0: float, positions: FloatArray) -> IntArray:
        """Indices of the pedestrians to consider, ascending, at most ``slots`` of them."""
        first = earliest_reach(x0, v0, positions, self.spec, self.max_speed)
        relevant = np.flatnonzero(np.isfinite(first))
        if relevant.shape[0] <= self.slots:
            return relevant
        self.overflows += 1
        distance = np.abs(positions[relevant, 0] - x0) + np.abs(positions[relevant, 1])
        order = np.lexsort((distance, first[relevant]))
        return np.sort(relevant[order[: self.slots]])

    def pick(self, inputs: PedestrianInputs, x0: float, v0: float) -> PedestrianInputs:
        """The problem's inputs: the selected pedestrians' rows, inert rows in unused slots.

        ``inputs`` holds every pedestrian (arrays of length N). When all of them are
        selected and fill the slots, ``inputs`` is returned as it is.
        """
        x = np.asarray(inputs.x, dtype=np.float64)
        y = np.asarray(inputs.y, dtype=np.float64)
        chosen = self.select(x0, v0, np.column_stack((x, y)))
        if chosen.shape[0] == self.slots == x.shape[0]:
            return inputs
        p = self.spec
        far_x, far_y = x0 - INERT_OFFSET, -INERT_OFFSET
        inert = {"x": far_x, "y": far_y, "vy": 0.0, "v_ref": p.params.ped_v_ref,
                 "w3_scale": INERT_WEIGHT,
                 "d_min": 0.0, "heading": 1.0, "vx": 0.0, "d_min_contingency": 0.0}
        defaults = {"w3_scale": 1.0, "d_min": p.d_min}  # fields an inert row must override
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
            picked[name] = self._padded(values, chosen, np.array(fill))
        for name in ("predicted", "cv_predicted"):
            raw = getattr(inputs, name)
            if raw is None:
                picked[name] = None
                continue
            still = np.tile((far_x, far_y), (p.horizon_steps + 1, 1))
            picked[name] = self._padded(np.asarray(raw, dtype=np.float64), chosen, still)
        return PedestrianInputs(
            x=picked["x"], y=picked["y"], vy=picked["vy"], v_ref=picked["v_ref"],
            w3_scale=picked["w3_scale"], d_min=picked["d_min"], heading=picked["heading"],
            vx=picked["vx"], predicted=picked["predicted"], cv_predicted=picked["cv_predicted"],
            d_min_contingency=picked["d_min_contingency"],
            contingency_weight=inputs.contingency_weight,
        )

    def _padded(self, values: FloatArray, chosen: IntArray, inert: FloatArray) -> FloatArray:
        """``values[chosen]`` followed by ``inert`` rows up to ``slots`` rows."""
        out = np.empty((self.slots, *values.shape[1:]))
        out[: chosen.shape[0]] = values[chosen]
        out[chosen.shape[0] :] = inert
        return out
