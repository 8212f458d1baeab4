import dataclasses
from typing import Any

import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.belief import BeliefParams
from negotiation.agents.mpc.config import MpcConfig, build_mpc
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.relevance import RelevanceParams
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import checked_factory, vehicle_factory
from negotiation.agents.rule_based import RuleBasedVehicle, RuleParams
from negotiation.agents.simple import CruiseParams
from negotiation.env import SharedSpaceEnv
from negotiation.rollout import build_agents, run_episode
from negotiation.scenarios import SCENARIOS, get_scenario
from negotiation.scenarios.setup import (
    PAPER_MIXED_CONTROLLER,
    PAPER_MIXED_EXPLICIT_BELIEF,
    PAPER_MIXED_EXPLICIT_CONTROLLER,
    PAPER_SFM_IMPLICIT,
    SETUPS,
    Setup,
    as_code,
    get_setup,
)
from negotiation.seeding import episode_seed

# The string-keyed overrides the scenarios carried before the set-ups existed.
OLD_OVERRIDES: dict[str, dict[str, dict[str, Any]]] = {
    "paper-sfm": {
        "explicit-mpc": {"w_acc": 0.3378684968835466, "w_speed": 0.08283466420360791,
                         "w_dist": 131.81439290831884},
        "implicit-mpc": {"w_acc": 0.45134018206952436, "w_speed": 0.05825597698606011,
                         "w_dist": 62.8634439476438},
        "rule-based": {"target_speed": 5.706222403459903, "high_intention": 0.9947481037335199,
                       "medium_intention": 0.18138335035897551, "stop_gain": 2.3128059433797348},
    },
    "paper-mixed": {
        "explicit-mpc": {"mixed": 1.0, "w_acc": 0.3378684968835466,
                         "w_speed": 0.08283466420360791, "w_dist": 131.81439290831884,
                         "a_comfort": -2.5, "contingency_emergency_belief": 0.5,
                         "comfort_relaxation": (-3.5,), "band_stop": True},
        # w_dist 62.86 -> 160 on purpose (scenarios/setup.py, PAPER_MIXED_IMPLICIT); both
        # MPCs' contingency branches stop short of a walker in the path band (band_stop)
        "implicit-mpc": {"mixed": 1.0, "w_acc": 0.45134018206952436,
                         "w_speed": 0.05825597698606011, "w_dist": 160.0,
                         "a_comfort": -2.5, "contingency_emergency_belief": 0.5,
                         "band_stop": True},
        "rule-based": {"target_speed": 9.114044618430679, "high_intention": 0.9052164216791279,
                       "medium_intention": 0.025071179278694886, "stop_gain": 3.243823443301982},
    },
    "crowd": {"explicit-mpc": {"max_pedestrians": 6.0}, "implicit-mpc": {"max_pedestrians": 6.0}},
}
OLD_PEDESTRIANS = {"paper-sfm": "social-force", "paper-mixed": "mixed", "crowd": "social-force",
                   "paper-sfm-noisy": "social-force", "paper-mixed-noisy": "mixed",
                   "two-way": "social-force",  # two-way: new with the set-ups
                   "crowd-two-way": "social-force"}  # new with the two-vehicle crowd


def test_every_scenario_name_resolves_to_a_setup_of_that_scenario() -> None:
    assert set(SETUPS) <= set(SCENARIOS)
    assert get_setup("crossing") == Setup(get_scenario("crossing"))  # the default set-up
    for name in SCENARIOS:
        setup = get_setup(name)
        assert setup.name == name and setup.scenario == get_scenario(name)
        assert setup.pedestrian_model == OLD_PEDESTRIANS.get(name, "constant-speed")


@pytest.mark.parametrize("name", ["paper-sfm", "paper-mixed", "crowd", "paper-mixed-noisy"])
@pytest.mark.parametrize("kind", ["explicit", "implicit"])
def test_the_mpcs_get_the_parameters_the_old_overrides_gave(name: str, kind: str) -> None:
    setup = get_setup(name)
    old = dict(OLD_OVERRIDES[name.removesuffix("-noisy")][f"{kind}-mpc"])
    mixed = bool(old.pop("mixed", False))
    slots = old.pop("max_pedestrians", None)
    vehicle = vehicle_factory(f"{kind}-mpc")(
        Seat(VEHICLE, setup.scenario, setup.config_for(f"{kind}-mpc")))
    assert isinstance(vehicle, MpcVehicle)
    assert vehicle.params == dataclasses.replace(MpcParams(), **old)
    assert vehicle.problem.mixed == mixed
    # paper-mixed's MPCs leave briskly once the way is clear (on purpose: clear_acceleration)
    # and go first past a walker they clear in time (pass_ahead_margin);
    # its explicit MPC has more controller choices of its own (kerb waiting, least braking)
    explicit_mixed = kind == "explicit" and name.startswith("paper-mixed")
    expected = (PAPER_MIXED_EXPLICIT_CONTROLLER if explicit_mixed
                else PAPER_MIXED_CONTROLLER if name.startswith("paper-mixed")
                else MpcControllerParams())
    assert vehicle.controller == expected
    assert PAPER_MIXED_CONTROLLER == MpcControllerParams(
        clear_acceleration=True, pass_ahead_margin=0.2)
    assert PAPER_MIXED_EXPLICIT_CONTROLLER == MpcControllerParams(
        clear_acceleration=True, pass_ahead_margin=0.2, non_reactive_waiting=True,
        least_braking_override=True)
    # ... and its own belief (filtered velocities, a prior that lowers at the first step)
    belief = PAPER_MIXED_EXPLICIT_BELIEF if explicit_mixed else BeliefParams()
    noise = max(belief.observation_std, setup.scenario.observation_noise.velocity_std)
    assert vehicle.belief_params == dataclasses.replace(belief, observation_std=noise)
    assert PAPER_MIXED_EXPLICIT_BELIEF == BeliefParams(
        velocity_filter=True, prior_interactive=0.41, prior_non_reactive=0.09, prior_waiting=0.5)
    expected = RelevanceParams() if slots is None else RelevanceParams(int(slots))
    assert vehicle.relevance.slots == min(expected.max_pedestrians, setup.scenario.n_pedestrians)
    untuned = build_mpc(setup.scenario, kind, setup.config_as(f"{kind}-mpc", MpcConfig),
                        tuned=False)
    assert untuned.params == MpcParams() and untuned.problem.mixed == mixed


@pytest.mark.parametrize("name", ["paper-sfm", "paper-mixed"])
def test_the_rule_set_gets_the_parameters_the_old_overrides_gave(name: str) -> None:
    setup = get_setup(name)
    env = SharedSpaceEnv(setup.scenario)
    vehicle = build_agents(env, "rule-based", setup=setup)[VEHICLE]
    assert isinstance(vehicle, RuleBasedVehicle)
    assert vehicle.params == RuleParams(**OLD_OVERRIDES[name]["rule-based"])


def test_the_mpc_step_and_limits_come_from_the_scenario() -> None:
    scenario = dataclasses.replace(get_scenario("crossing"), dt=0.05)
    vehicle = build_mpc(scenario, "explicit", MpcConfig(params=MpcParams(w_acc=2.0)))
    assert (vehicle.spec.dt, vehicle.params.w_acc) == (0.05, 2.0)
    # the configuration's belief reaches the controller
    belief = BeliefParams(velocity_filter=True, floor=0.05)
    assert build_mpc(scenario, "explicit", MpcConfig(belief=belief)).belief_params == belief
    assert vehicle.spec.a_min == scenario.vehicle.min_acceleration


def test_a_setup_checks_the_parameter_types_of_built_in_controllers() -> None:
    crossing = get_scenario("crossing")
    with pytest.raises(ValueError, match=r"Setup.configs\['rule-based'\] must be a RuleParams, "
                                         r"got CruiseParams CruiseParams\("):
        Setup(crossing, configs={"rule-based": CruiseParams()})
    with pytest.raises(ValueError, match="Setup.pedestrian_model must be a pedestrian policy "
                                         "name, got ''"):
        Setup(crossing, pedestrian_model="")
    with pytest.raises(ValueError, match="Setup.scenario must be a Scenario, got str 'crossing'"):
        Setup("crossing")
    with pytest.raises(ValueError, match="MpcConfig.params must be a MpcParams, got dict"):
        MpcConfig(params={"w_acc": 1.0})
    with pytest.raises(ValueError, match="MpcConfig.belief must be a BeliefParams, got dict"):
        MpcConfig(belief={"floor": 0.1})
    # a plug-in's parameters are its own business
    assert Setup(crossing, configs={"mypkg:Car": {"gain": 2}}).config_for("mypkg:Car") == {
        "gain": 2}


def test_a_factory_refuses_parameters_of_another_type() -> None:
    seat = Seat(VEHICLE, get_scenario("crossing"), CruiseParams())
    with pytest.raises(ValueError, match="the agent of seat 'vehicle' takes a RuleParams as its "
                                         "parameters, got CruiseParams"):
        vehicle_factory("rule-based")(seat)


def test_a_pedestrian_model_without_parameters_refuses_some() -> None:
    setup = get_setup("paper-sfm").with_config("social-force", RuleParams())
    env = SharedSpaceEnv(setup.scenario)
    with pytest.raises(ValueError, match=r"the agent of seat 'pedestrian_0' "
                                         r"\(SocialForcePedestrian\) takes no parameters from "
                                         r"the set-up, got RuleParams\("):
        build_agents(env, "cruise", setup=setup)


def test_values_replace_fields_of_the_typed_parameters() -> None:
    setup = get_setup("paper-mixed")
    tuned = setup.with_values("explicit-mpc", {"w_acc": 2.0, "waiting_belief": 0.6})
    config = tuned.config_as("explicit-mpc", MpcConfig)
    assert (config.params.w_acc, config.controller.waiting_belief, config.mixed) == (2.0, 0.6, True)
    assert config.params.a_comfort == -2.5  # the rest stays
    assert setup.config_as("explicit-mpc", MpcConfig).params.w_acc != 2.0  # frozen: a copy
    assert get_setup("crossing").with_values("cruise", {"gain": 3.0}).config_for("cruise") == (
        CruiseParams(gain=3.0))
    with pytest.raises(ValueError, match=r"unknown RuleParams parameters \['w9'\]; allowed: "):
        setup.with_values("rule-based", {"w9": 1.0})
    with pytest.raises(ValueError, match="controller 'mypkg:Car' has no parameters in this "
                                         "set-up and no built-in parameter type"):
        setup.with_values("mypkg:Car", {"gain": 1.0})


def test_parameters_print_as_code_that_builds_them() -> None:
    config = get_setup("paper-mixed").config_as("implicit-mpc", MpcConfig)
    code = as_code(config)
    assert code.startswith("MpcConfig(params=MpcParams(w_acc=0.45134018206952436, ")
    assert code.endswith(", mixed=True)")
    namespace = {"MpcConfig": MpcConfig, "MpcParams": MpcParams,
                 "MpcControllerParams": MpcControllerParams}
    assert eval(code, namespace) == config
    assert as_code(RuleParams()) == "RuleParams()"


def test_the_digest_follows_the_contents_not_the_name() -> None:
    setup = get_setup("paper-sfm")
    assert setup.digest() == get_setup("paper-sfm").digest()
    changed = setup.with_values("rule-based", {"stop_gain": 3.0})
    assert changed.name == setup.name and changed.digest() != setup.digest()
    other_walkers = dataclasses.replace(setup, pedestrian_model="mixed")
    assert other_walkers.digest() != setup.digest()
    noisy = get_setup("paper-sfm-noisy")
    assert dataclasses.replace(noisy, scenario=setup.scenario).digest() == setup.digest()


def test_an_unknown_setup_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="unknown scenario 'nowhere'; known scenarios: crossing, "):
        get_setup("nowhere")


def test_a_factory_of_the_old_two_argument_signature_is_refused() -> None:
    def old(agent_name: str, scenario: object) -> object:
        return object()

    with pytest.raises(ValueError, match="'old' is not an agent factory: it cannot be called "
                                         "with one argument; expected a factory or class "
                                         r"called as factory\(seat\)"):
        checked_factory("old", old)


class Remembering:
    """A pedestrian plug-in that keeps the seat it was built for."""

    seats: list[Seat] = []

    def __init__(self, seat: Seat) -> None:
        Remembering.seats.append(seat)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, observation: object) -> dict:
        return {}


def test_build_agents_hands_every_seat_its_parameters_from_the_setup() -> None:
    env = SharedSpaceEnv("paper-sfm", n_pedestrians=2)
    # default set-up: the one registered under the scenario's name, as --scenario gives it
    named = build_agents(env, "rule-based")
    assert isinstance(named[VEHICLE], RuleBasedVehicle)
    assert named[VEHICLE].params == get_setup("paper-sfm").config_for("rule-based")
    assert named[VEHICLE].params != RuleParams()
    assert type(named["pedestrian_0"]).__name__ == "SocialForcePedestrian"
    # a name without a registered set-up: the agents' defaults
    unnamed = SharedSpaceEnv(dataclasses.replace(get_scenario("paper-sfm"), name="mine"))
    plain = build_agents(unnamed, "rule-based")
    assert isinstance(plain[VEHICLE], RuleBasedVehicle) and plain[VEHICLE].params == RuleParams()
    assert type(plain["pedestrian_0"]).__name__ == "ConstantSpeedPedestrian"
    plug_in = "tests.scenarios.test_setup:Remembering"
    setup = get_setup("paper-sfm").with_config(plug_in, {"boldness": 1.0})
    Remembering.seats.clear()
    agents = build_agents(env, "rule-based", plug_in, setup)
    assert agents[VEHICLE].params == setup.config_for("rule-based")
    assert [(seat.name, seat.config) for seat in Remembering.seats] == [
        ("pedestrian_0", {"boldness": 1.0}), ("pedestrian_1", {"boldness": 1.0})]
    assert all(seat.scenario is env.scenario for seat in Remembering.seats)


def test_paper_mixeds_implicit_mpc_yields_to_a_constant_speed_walker_within_its_comfort_bound(
) -> None:
    # Table II episodes (base seed 0, runs 38, 29, 30) with a constant-speed walker: with
    # paper-sfm's w_dist the implicit MPC closed in on the walker still in its path band and
    # its own on-path check braked fully; with paper-mixed's it stays within the comfort bound
    setup = get_setup("paper-mixed")
    config = setup.config_as("implicit-mpc", MpcConfig)
    assert config.params.w_dist > PAPER_SFM_IMPLICIT.w_dist
    env = SharedSpaceEnv(setup.scenario)
    shipped = build_agents(env, "implicit-mpc", setup=setup)
    for run in (38, 29, 30):
        metrics = run_episode(env, shipped, episode_seed(0, run))
        assert not metrics.collided and metrics.passed
        assert metrics.max_abs_acceleration <= -config.params.a_comfort + 1e-9
    # paper-sfm's w_dist without the branch's stop short of a walker in the band: full
    # braking; with it (band_stop, shipped), the comfort bound even at that weight
    old = setup.with_values("implicit-mpc", {"w_dist": PAPER_SFM_IMPLICIT.w_dist,
                                             "band_stop": False})
    weaker = setup.with_values("implicit-mpc", {"w_dist": PAPER_SFM_IMPLICIT.w_dist})
    hard = run_episode(env, build_agents(env, "implicit-mpc", setup=old), episode_seed(0, 38))
    assert hard.max_abs_acceleration == pytest.approx(-setup.scenario.vehicle.min_acceleration)
    kept = run_episode(env, build_agents(env, "implicit-mpc", setup=weaker), episode_seed(0, 38))
    assert kept.max_abs_acceleration <= -config.params.a_comfort + 1e-9
