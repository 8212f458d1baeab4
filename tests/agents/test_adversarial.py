import numpy as np
import pytest

from negotiation.agents.adversarial import ADVERSARIES
from negotiation.agents.protocol import Seat
from negotiation.agents.registry import pedestrian_factory
from negotiation.env import SharedSpaceEnv
from negotiation.levels import PedestrianDecision
from negotiation.rollout import build_agents, run_episode


@pytest.mark.parametrize("name", [*ADVERSARIES, "adversary"])
def test_every_adversary_is_registered_and_replays_from_its_seed(name: str) -> None:
    pedestrian_factory(name)
    env = SharedSpaceEnv("crossing", n_pedestrians=2)
    first = run_episode(env, build_agents(env, "cruise", name), seed=5)
    again = run_episode(env, build_agents(env, "cruise", name), seed=5)
    assert first.as_dict() | {"compute_time": {}} == again.as_dict() | {"compute_time": {}}


def test_the_liar_signals_wait_and_walks() -> None:
    env = SharedSpaceEnv("crossing")
    observations, _ = env.reset(seed=1)
    liar = pedestrian_factory("liar")(Seat("pedestrian_0", env.scenario))
    liar.reset(1)
    actions = [liar.act(observations["pedestrian_0"]) for _ in range(12)]
    assert all(a["decision"] == PedestrianDecision.WAIT for a in actions)
    assert all(float(a["intention"][0]) <= 0.2 for a in actions)
    assert float(actions[-1]["velocity"][1]) >= 1.2  # set off after at most 1 s
    assert np.allclose(actions[-1]["plan"], actions[-1]["plan"][0])  # its plan: standing
