import dataclasses

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    state_test,
)
from pettingzoo.utils.conversions import parallel_to_aec

from negotiation.env import SharedSpaceEnv
from negotiation.levels import Level, PedestrianDecision, VehicleDecision
from negotiation.scenarios import InitialStateDistribution, Scenario, get_scenario
from negotiation.shield import ShieldParams
from negotiation.zones import Zone
from tests.conftest import cruise, walk

PEDESTRIAN_COUNTS = [1, 3, 10]


@pytest.mark.parametrize("n_pedestrians", PEDESTRIAN_COUNTS)
def test_pettingzoo_parallel_api(n_pedestrians: int) -> None:
    parallel_api_test(SharedSpaceEnv(n_pedestrians=n_pedestrians), num_cycles=300)


@pytest.mark.parametrize("n_pedestrians", PEDESTRIAN_COUNTS)
def test_pettingzoo_parallel_seed(n_pedestrians: int) -> None:
    parallel_seed_test(lambda: SharedSpaceEnv(n_pedestrians=n_pedestrians), num_cycles=300)


# advice that does not fit this env by design: Dict spaces that differ between the roles
# (negotiation.wrappers.FlatBoxEnv gives Box views) and the role name "vehicle"
@pytest.mark.filterwarnings("ignore:Action space for each agent probably should be:UserWarning")
@pytest.mark.filterwarnings("ignore:We recommend agents to be named in the format:UserWarning")
@pytest.mark.filterwarnings("ignore:Agents have different .* space sizes:UserWarning")
@pytest.mark.parametrize("n_pedestrians", PEDESTRIAN_COUNTS)
def test_pettingzoo_aec_api(n_pedestrians: int) -> None:
    api_test(parallel_to_aec(SharedSpaceEnv(n_pedestrians=n_pedestrians)), num_cycles=300)


# positions are unbounded in the model (Gaussian initial positions): the state space says so
@pytest.mark.filterwarnings("ignore:Environment's m..imum state space value is:UserWarning")
@pytest.mark.parametrize("n_pedestrians", PEDESTRIAN_COUNTS)
def test_pettingzoo_state(n_pedestrians: int) -> None:
    state_test(
        parallel_to_aec(SharedSpaceEnv(n_pedestrians=n_pedestrians)),
        SharedSpaceEnv(n_pedestrians=n_pedestrians),
    )


@pytest.mark.parametrize("n_pedestrians", PEDESTRIAN_COUNTS)
def test_pettingzoo_render(n_pedestrians: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # "human" opens a window: headless here
    render_test(lambda render_mode: parallel_to_aec(
        SharedSpaceEnv(n_pedestrians=n_pedestrians, render_mode=render_mode)))


def test_every_agent_has_its_own_spaces() -> None:
    env = SharedSpaceEnv(n_pedestrians=3)
    first, second = (env.action_space(f"pedestrian_{k}") for k in (0, 1))
    assert first is not second and first == second
    assert env.observation_space("pedestrian_0") is not env.observation_space("pedestrian_1")
    first.seed(1)
    second.seed(2)
    # seeding one pedestrian's space leaves the other's generator alone
    assert not np.array_equal(first.sample()["velocity"], second.sample()["velocity"])


def test_state_holds_the_world_and_the_personas() -> None:
    env = SharedSpaceEnv(n_pedestrians=2)
    env.reset(seed=4)
    env.step({"vehicle": cruise(1.0), "pedestrian_0": walk(vy=1.0), "pedestrian_1": walk()})
    state = env.state()
    assert state.shape == env.state_space.shape == (4 + 2 * 11,)
    world, initial = env.world, env.initial_state
    assert state[:4] == pytest.approx(
        [0.1, world.vehicle.x, world.vehicle.speed, world.vehicle.acceleration])
    rows = state[4:].reshape(2, 11)
    assert rows[:, :2] == pytest.approx(world.positions)
    assert rows[:, 4].tolist() == world.zones.tolist()
    assert rows[:, 6] == pytest.approx(initial.intentions)
    assert rows[:, 8:10] == pytest.approx(initial.goals)


def test_unknown_render_mode_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"render_mode must be one of \['human', 'rgb_array'\] "
                       "or None, got 'ansi'"):
        SharedSpaceEnv(render_mode="ansi")


def test_unknown_agent_in_the_actions_is_rejected() -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions name agents that are not live: "
                       r"\['pedestrian_7'\]; live agents: \['vehicle', 'pedestrian_0'\]"):
        env.step({"vehicle": cruise(), "pedestrian_0": walk(), "pedestrian_7": walk()})


def test_defaults_give_the_crossing_scenario() -> None:
    env = SharedSpaceEnv()
    assert env.scenario == get_scenario("crossing")
    assert env.possible_agents == ["vehicle", "pedestrian_0"]


def pedestrian_at(distance: float) -> Scenario:
    """Deterministic crossing with the pedestrian ``distance`` m from the vehicle's path."""
    base = get_scenario("crossing-deterministic")
    return dataclasses.replace(
        base, initial=dataclasses.replace(base.initial, pedestrian_distance_mean=distance)
    )


def exchange_decisions(distance: float) -> tuple[dict, dict]:
    env = SharedSpaceEnv(pedestrian_at(distance))
    env.reset(seed=0)
    observations, *_ = env.step(
        {
            "vehicle": cruise(decision=VehicleDecision.YIELD),
            "pedestrian_0": walk(decision=PedestrianDecision.CROSS),
        }
    )
    return observations["vehicle"], observations["pedestrian_0"]


def test_strategic_signal_is_dropped_in_the_safe_zone() -> None:
    vehicle_obs, pedestrian_obs = exchange_decisions(distance=6.0)
    assert pedestrian_obs["zone"] == Zone.SAFE
    assert pedestrian_obs["decision"] == VehicleDecision.NONE
    assert vehicle_obs["decision"][0] == PedestrianDecision.NONE
    assert vehicle_obs["channel_open"][0, Level.STRATEGIC] == 0
    # the cooperation level is open from the safe zone on
    assert vehicle_obs["intention"][0] == pytest.approx(0.8)


def test_strategic_signal_is_delivered_in_the_near_zone() -> None:
    vehicle_obs, pedestrian_obs = exchange_decisions(distance=2.5)
    assert pedestrian_obs["zone"] == Zone.NEAR
    assert pedestrian_obs["decision"] == VehicleDecision.YIELD
    assert vehicle_obs["decision"][0] == PedestrianDecision.CROSS
    assert vehicle_obs["channel_open"][0].tolist() == [1, 1, 1, 1]


def test_channels_follow_each_pedestrians_zone() -> None:
    base = get_scenario("crossing-deterministic")
    scenario = dataclasses.replace(base, n_pedestrians=2)
    env = SharedSpaceEnv(scenario)
    env.reset(seed=0)
    positions = env.world.positions.copy()
    positions[1, 1] = -8.0  # the second pedestrian stands in the safe zone
    env._world = env.world._replace(  # a test-only rearrangement of the world
        positions=positions, zones=scenario.zones.zones_of(positions[:, 1])
    )
    observations, *_ = env.step(
        {"vehicle": cruise(decision=VehicleDecision.GO),
         "pedestrian_0": walk(), "pedestrian_1": walk()}
    )
    assert observations["pedestrian_0"]["decision"] == VehicleDecision.GO
    assert observations["pedestrian_1"]["decision"] == VehicleDecision.NONE


def run_fixed(env: SharedSpaceEnv, vehicle: dict, pedestrian: dict, seed: int = 0) -> dict:
    env.reset(seed=seed)
    infos: dict = {}
    while env.agents:
        _, _, _, _, infos = env.step(
            {agent: vehicle if agent == "vehicle" else pedestrian for agent in env.agents}
        )
    return infos["vehicle"]["metrics"]


def unshielded(name: str) -> Scenario:
    """The scenario with the env's safety shield switched off (to test raw contact)."""
    return dataclasses.replace(get_scenario(name), shield=ShieldParams(enabled=False))


def test_vehicle_driving_into_a_crossing_pedestrian_collides() -> None:
    env = SharedSpaceEnv(unshielded("crossing-deterministic"))
    metrics = run_fixed(env, cruise(0.0), walk(vy=1.4))
    assert metrics["collided"] and not metrics["passed"]
    assert metrics["min_clearance"] == 0.0
    assert metrics["j_overall"] < -90.0
    assert metrics["shield_overrides"] == 0


def test_the_shield_stops_a_vehicle_that_would_drive_into_a_crossing_pedestrian() -> None:
    metrics = run_fixed(SharedSpaceEnv("crossing-deterministic"), cruise(0.0), walk(vy=1.4))
    assert not metrics["collided"]
    assert metrics["shield_overrides"] > 0
    assert metrics["shield_overrides"] == sum(metrics["shield_reasons"].values())
    assert metrics["max_abs_acceleration"] == pytest.approx(6.0)  # full braking, no emergency


def test_vehicle_passes_a_pedestrian_who_waits() -> None:
    metrics = run_fixed(SharedSpaceEnv("crossing-deterministic"), cruise(0.0), walk(vy=0.0))
    assert metrics["passed"] and not metrics["collided"]
    # rear (x - 2 m) past the pedestrian (x = 0, radius 0.27 m): 12.5 + 2.27 m at 6 m/s
    assert metrics["total_time"] == pytest.approx(2.5, abs=0.051)
    assert metrics["min_clearance"] > 1.0


def test_time_limit_truncates_the_episode() -> None:
    scenario = dataclasses.replace(get_scenario("crossing-deterministic"), time_limit=1.0)
    env = SharedSpaceEnv(scenario)
    env.reset(seed=0)
    truncations: dict = {}
    steps = 0
    while env.agents:
        _, _, _, truncations, _ = env.step({"vehicle": cruise(-6.0), "pedestrian_0": walk()})
        steps += 1
    assert steps == 10 and all(truncations.values())
    assert env.agents == []


def test_identical_seeds_give_identical_episodes() -> None:
    def episode(seed: int) -> list:
        env = SharedSpaceEnv(n_pedestrians=3)
        observations, _ = env.reset(seed=seed)
        trace = [observations["vehicle"]["pedestrians"].copy()]
        while env.agents:
            observations, *_ = env.step(
                {agent: cruise(0.5) if agent == "vehicle" else walk(vy=1.0)
                 for agent in env.agents}
            )
            trace.append(observations["vehicle"]["pedestrians"].copy())
        return trace

    first, second, other = episode(7), episode(7), episode(8)
    assert len(first) == len(second)
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    assert not np.array_equal(first[0], other[0])


def test_observations_lie_in_their_spaces() -> None:
    env = SharedSpaceEnv(n_pedestrians=2)
    observations, _ = env.reset(seed=3)
    for _ in range(5):
        for agent, observation in observations.items():
            assert env.observation_space(agent).contains(observation), agent
        observations, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


@pytest.mark.parametrize(
    ("vehicle", "pedestrian", "message"),
    [
        (cruise(5.0), walk(), r"vehicle.acceleration must lie in \[-6.0, 2.0\], got 5.0"),
        (cruise(float("nan")), walk(), r"vehicle.acceleration must lie in .*got nan"),
        (cruise(), walk(vy=float("nan")), r"pedestrian_0.velocity components must lie in"),
        (cruise(), walk(vy=9.0), r"pedestrian_0.velocity components must lie in \[-2.5, 2.5\]"),
        (cruise(decision=7), walk(), r"vehicle.decision must be an integer in \[0, 2\], got 7"),
        ({"acceleration": [0.0], "horn": 1}, walk(), r"unknown fields \['horn'\]"),
        ({"ehmi": 1}, walk(), "lacks its operational command 'acceleration'"),
        (cruise(), walk(intention=1.5), r"pedestrian_0.intention must lie in \[0.0, 1.0\]"),
        ({"acceleration": 0.0, "plan": [[0.0, 1.0]] * 29, "plan_length": 30}, walk(),
         r"vehicle.plan must have shape \(30, 2\) when plan_length is 30, got \(29, 2\)"),
        ({"acceleration": 0.0, "plan": [[0.0, 1.0]] * 29 + [[0.0]], "plan_length": 30}, walk(),
         r"vehicle.plan must have shape \(30, 2\) .*got rows of different lengths"),
        (cruise(), {"velocity": [0.0, 1.0], "plan": [["a", "b"]] * 30, "plan_length": 30},
         r"pedestrian_0.plan must hold numbers"),
    ],
)
def test_actions_outside_the_space_are_rejected(vehicle: dict, pedestrian: dict,
                                                message: str) -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step({"vehicle": vehicle, "pedestrian_0": pedestrian})


def test_plan_with_nan_is_rejected() -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    plan = np.zeros((30, 2))
    plan[3, 1] = np.nan
    with pytest.raises(ValueError, match="vehicle.plan holds a non-finite value"):
        env.step({"vehicle": cruise(plan=plan), "pedestrian_0": walk()})


def test_missing_actions_are_rejected() -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions lack the live agents \['pedestrian_0'\]"):
        env.step({"vehicle": cruise()})


@pytest.mark.parametrize("n", [0, -2])
def test_zero_pedestrians_are_rejected(n: int) -> None:
    with pytest.raises(ValueError, match=f"n_pedestrians must be an integer >= 1, got {n}"):
        SharedSpaceEnv(n_pedestrians=n)


def test_negative_dt_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"Scenario.dt must lie in \[0.001, 1.0\] \[s\], got -0.1"):
        dataclasses.replace(get_scenario("crossing"), dt=-0.1)


def test_unknown_scenario_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown scenario 'roundabout'; known scenarios: "
                       "crossing, crossing-deterministic"):
        SharedSpaceEnv("roundabout")


def test_bad_initial_distribution_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"intent_probability must lie in \[0.0, 1.0\]"):
        InitialStateDistribution(intent_probability=1.5)
