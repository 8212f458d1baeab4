"""One solve's inputs: validated, defaulted and packed into the parameter vector."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from negotiation.agents.mpc.layout import PEDESTRIAN_SLOTS, ParameterLayout
from negotiation.agents.mpc.solution import FloatArray, PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec

BIG = 1e6
"""[m] the largest |position| a pedestrian input may have."""


@dataclass(frozen=True, slots=True)
class SolveInputs:
    """The validated pedestrian inputs of one solve, every default filled in.

    Arrays have length K (world coordinates); predictions are ``(K, N+1, 2)`` [m].
    """

    x: FloatArray  # [m]
    y: FloatArray  # [m]
    heading: FloatArray  # +1 walks towards +y, -1 towards -y
    v_ref: FloatArray  # [m/s]
    d_min: FloatArray  # [m]
    d_min_contingency: FloatArray  # [m]
    predicted: FloatArray | None  # implicit: the given prediction
    cv_predicted: FloatArray | None  # mixed: the constant-velocity prediction
    contingency_belief: float = 1.0  # mixed: the belief weight before its floor [-]

    @classmethod
    def empty(cls) -> SolveInputs:
        """The inputs of a problem without pedestrians."""
        none = np.zeros(0)
        return cls(none, none, none, none, none, none, None, None)


def finite_scalar(name: str, value: Any) -> float:
    """Convert to float, raising ValueError naming ``name`` if not finite."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}={value!r} is not a real number") from exc
    if not math.isfinite(out):
        raise ValueError(f"{name}={out} is not finite")
    return out


def pedestrian_vector(
    peds: PedestrianInputs, name: str, k_n: int, default: float | None, lo: float, hi: float
) -> FloatArray:
    """Field ``name`` of ``peds`` as a ``(K,)`` array within ``[lo, hi]`` (``default`` if None)."""
    raw = getattr(peds, name)
    if raw is None:
        if default is None:
            raise ValueError(f"pedestrians.{name} is required")
        return np.full(k_n, float(default))
    try:
        arr = np.asarray(raw, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"pedestrians.{name}={raw!r} is not numeric") from exc
    if arr.shape != (k_n,):
        raise ValueError(f"pedestrians.{name} has shape {np.shape(raw)}, expected ({k_n},)")
    bad = ~((arr >= lo) & (arr <= hi))  # also catches NaN
    if bad.any():
        j = int(np.argmax(bad))
        what = "is not finite" if not math.isfinite(arr[j]) else (
            f"is outside the allowed range [{lo:g}, {hi:g}]"
        )
        raise ValueError(f"pedestrians.{name}[{j}]={arr[j]} {what}")
    return arr


def trajectory_array(
    raw: Any, name: str, required: bool, kind: str, shape: tuple[int, int, int]
) -> FloatArray | None:
    """Validate a ``(K, N+1, 2)`` prediction array [m]."""
    if raw is None:
        if required:
            raise ValueError(f"pedestrians.{name} is required for kind={kind!r}")
        return None
    arr = np.asarray(raw, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"pedestrians.{name} has shape {arr.shape}, expected {shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise ValueError(f"pedestrians.{name}[{idx}]={arr[idx]} is not finite")
    return arr


def branch_weights(spec: ProblemSpec, peds: PedestrianInputs | None) -> tuple[float, float]:
    """Validated contingency belief P and its floored cost weight (mixed) [-]."""
    raw = None if peds is None else peds.contingency_weight
    weight = 0.5 if raw is None else finite_scalar("pedestrians.contingency_weight", raw)
    if not 0.0 <= weight <= 1.0:
        raise ValueError(
            f"pedestrians.contingency_weight={weight} is outside the allowed range [0, 1]"
        )
    floor = spec.params.contingency_min_weight
    return weight, min(max(weight, floor), 1.0 - floor)


def pack(
    spec: ProblemSpec,
    layout: ParameterLayout,
    kind: str,
    x_veh: float,
    v_veh: float,
    peds: PedestrianInputs | None,
) -> tuple[FloatArray, SolveInputs]:
    """Validate one solve's inputs and pack the parameter vector ``p`` (see ``layout``).

    Raises:
        ValueError: on a non-finite or out-of-range value, naming it.
    """
    prm = spec.params
    x0 = finite_scalar("x_veh", x_veh)
    v0 = finite_scalar("v_veh", v_veh)
    lo, hi = spec.v_init_range
    if not lo <= v0 <= hi:
        raise ValueError(
            f"v_veh={v0} is outside the allowed range [{lo:g}, {hi:g}] m/s "
            "(speed bounds infeasible at the first step)"
        )
    k_n, n = layout.n_pedestrians, layout.horizon_steps
    p = np.empty(layout.size)
    p[layout.vehicle_x], p[layout.vehicle_speed] = x0, v0
    if k_n == 0:
        if layout.mixed:
            _, weight = branch_weights(spec, None)
            p[layout.nominal_weight], p[layout.contingency_weight] = 1.0 - weight, weight
        return p, SolveInputs.empty()
    if peds is None:
        raise ValueError(f"pedestrians is None but the problem has {k_n} pedestrians")

    def vec(name: str, default: float | None, lo_: float, hi_: float) -> FloatArray:
        return pedestrian_vector(peds, name, k_n, default, lo_, hi_)

    xs = vec("x", None, -BIG, BIG)
    ys = vec("y", None, -BIG, BIG)
    vys = vec("vy", 0.0, -10.0, 10.0)
    vrefs = vec("v_ref", prm.ped_v_ref, 0.05, 5.0)
    w3s = vec("w3_scale", 1.0, 0.0, 1e3)
    dmins = vec("d_min", spec.d_min, 0.0, 20.0)
    heads = vec("heading", 1.0, -1.0, 1.0)
    if np.any(np.abs(heads) != 1.0):
        raise ValueError(f"pedestrians.heading={heads.tolist()} must be +1 or -1")
    vxs = vec("vx", 0.0, -10.0, 10.0)
    dmins_c = vec("d_min_contingency", None, 0.0, 20.0) if (
        peds.d_min_contingency is not None) else dmins
    shape = (k_n, n + 1, 2)
    pred = trajectory_array(peds.predicted, "predicted", layout.implicit, kind, shape)
    cv = None
    belief = 1.0
    if layout.mixed:
        cv = trajectory_array(peds.cv_predicted, "cv_predicted", False, kind, shape)
        if cv is None:
            t = np.arange(n + 1) * spec.dt
            cv = np.empty(shape)
            cv[:, :, 0] = xs[:, None] + vxs[:, None] * t[None]
            cv[:, :, 1] = ys[:, None] + vys[:, None] * t[None]
        belief, weight = branch_weights(spec, peds)
        p[layout.nominal_weight], p[layout.contingency_weight] = 1.0 - weight, weight
    start = layout.block(0)
    block = p[start : start + k_n * layout.stride].reshape(k_n, layout.stride)  # a view
    block[:, : len(PEDESTRIAN_SLOTS)] = np.column_stack(
        [xs, heads * ys, heads * vys, vrefs, w3s, dmins, dmins_c]
    )
    if pred is not None and layout.implicit:
        o = layout.predicted_start
        block[:, o : o + 2 * n] = pred[:, 1:, :].reshape(k_n, -1)
    if cv is not None:
        o = layout.cv_start
        block[:, o : o + 2 * n] = cv[:, 1:, :].reshape(k_n, -1)
    inputs = SolveInputs(
        x=xs, y=ys, heading=heads, v_ref=vrefs, d_min=dmins, d_min_contingency=dmins_c,
        predicted=pred, cv_predicted=cv, contingency_belief=belief,
    )
    return p, inputs
