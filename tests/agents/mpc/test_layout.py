"""The named parameter and decision layouts, and the packing of one solve's inputs."""

from __future__ import annotations

import numpy as np
import pytest

from negotiation.agents.mpc.inputs import pack
from negotiation.agents.mpc.layout import PEDESTRIAN_SLOTS, DecisionLayout, ParameterLayout
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.solution import PedestrianInputs
from negotiation.agents.mpc.spec import ProblemSpec
from negotiation.dynamics import PedestrianParams, VehicleParams

SPEC = ProblemSpec(MpcParams(), VehicleParams(), PedestrianParams(), dt=0.1)
N = SPEC.horizon_steps


@pytest.mark.parametrize(("implicit", "mixed"), [(False, False), (True, False), (False, True),
                                                  (True, True)])
def test_every_index_is_used_once(implicit: bool, mixed: bool) -> None:
    lay = ParameterLayout(N, 2, implicit, mixed)
    used = [lay.vehicle_x, lay.vehicle_speed]
    for k in range(2):
        used += [lay.slot(k, name) for name in PEDESTRIAN_SLOTS]
        for i in range(N):
            if implicit:
                used += list(lay.predicted(k, i))
            if mixed:
                used += list(lay.cv_predicted(k, i))
    if mixed:
        used += [lay.nominal_weight, lay.contingency_weight]
    assert sorted(used) == list(range(lay.size))


def test_decision_layout_counts() -> None:
    dec = DecisionLayout(N, 3, True, 1)
    assert dec.n_contingency == N - 1 and dec.n_inputs == 2 * N - 1
    assert dec.distance_rows == 6 and dec.n_constraints == N + 6 * N + N - 1
    assert (dec.n_slacks("none"), dec.n_slacks("linf"), dec.n_slacks("step")) == (0, 3, N)
    assert [dec.branch_input(i) for i in range(3)] == [0, N, N + 1]
    assert DecisionLayout(N, 0, False, 1).n_slacks("step") == 0


def test_pack_writes_each_value_to_its_named_slot() -> None:
    lay = ParameterLayout(N, 2, True, True)
    t = np.arange(N + 1) * SPEC.dt
    pred = np.stack([np.stack([np.full(N + 1, 1.0 + k), -3.0 + t], axis=-1) for k in range(2)])
    peds = PedestrianInputs(x=[1.0, 2.0], y=[-3.0, 2.0], vy=[1.0, -0.5], heading=[1, -1],
                            w3_scale=[0.5, 1.0], predicted=pred, contingency_weight=0.3)
    p, inputs = pack(SPEC, lay, "implicit", -12.5, 6.0, peds)
    assert (p[lay.vehicle_x], p[lay.vehicle_speed]) == (-12.5, 6.0)
    assert p[lay.slot(1, "y")] == -2.0 and p[lay.slot(1, "vy")] == 0.5  # heading coordinates
    assert p[lay.slot(0, "w3_scale")] == 0.5 and p[lay.slot(1, "d_min")] == SPEC.d_min
    assert p[lay.slot(0, "v_ref")] == SPEC.params.ped_v_ref
    assert p[list(lay.predicted(1, 4))].tolist() == pred[1, 5].tolist()
    # constant velocity by default: x + vx t, y + vy t
    assert p[list(lay.cv_predicted(0, 9))] == pytest.approx([1.0, -3.0 + 1.0 * t[10]])
    assert (p[lay.nominal_weight], p[lay.contingency_weight]) == (0.7, 0.3)
    assert inputs.contingency_belief == 0.3 and inputs.heading.tolist() == [1.0, -1.0]


def test_pack_names_a_bad_value() -> None:
    lay = ParameterLayout(N, 1, False, False)
    with pytest.raises(ValueError, match=r"pedestrians.heading=\[0.5\] must be \+1 or -1"):
        pack(SPEC, lay, "explicit", 0.0, 6.0, PedestrianInputs.single(0.0, -3.0, heading=0.5))
    with pytest.raises(ValueError, match=r"v_veh=12.0 is outside the allowed range \[-0.2, 10.6\]"):
        pack(SPEC, lay, "explicit", 0.0, 12.0, PedestrianInputs.single(0.0, -3.0))
