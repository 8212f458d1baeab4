"""Views of the env for learning libraries: flat ``Box`` spaces and a single-agent vehicle env.

``FlatBoxEnv`` is a PettingZoo parallel env in which every agent observes one
flat ``float64`` vector (as ``gymnasium.spaces.flatten``: discrete fields one-hot)
and acts with one vector in ``[-1, 1]^d``:

- a continuous field (the vehicle's ``acceleration``, a pedestrian's ``velocity``
  and, with signals, its ``intention`` and the vehicle's ``belief``) takes one component
  per number (in the field's shape in the dict action), scaled
  to the field's bounds: ``c · |low|`` below 0 and ``c · high`` above when
  ``low < 0 < high`` (0 stays "no command"), otherwise affinely ``[-1, 1] → [low, high]``;
- a discrete field (with signals: ``emergency_brake``, ``ehmi``, ``decision``)
  takes one score per choice; the choice is the highest score (the first on a
  tie), so every vector decodes to a valid choice. ``gymnasium.spaces.unflatten``
  of a continuous vector gives no valid choice: it reads the one-hot slots as is.

Without signals only the operational command is in the vector; every signal is
silent. The tactical plan is never in the flat view (its rows are unbounded); send
plans through the env's dict actions.

``ClipActions`` keeps the dict actions and clips their bounded numbers instead of
rejecting them. ``VehicleEnv`` is a ``gymnasium.Env`` of the vehicle alone, with these flat
spaces, against pedestrians driven by a registered policy (scripted, SFM, …).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo.utils import BaseParallelWrapper

from negotiation.actions import VEHICLE
from negotiation.agents.protocol import Agent, Seat
from negotiation.agents.registry import pedestrian_factory
from negotiation.env import SharedSpaceEnv
from negotiation.levels.signals import Level
from negotiation.levels.table import SIGNALS, Role
from negotiation.render import Image
from negotiation.rewards import RewardSpec
from negotiation.scenarios import Scenario
from negotiation.seeding import agent_seeds

OUT_OF_BOX = ("raise", "clip")

OPERATIONAL_FIELDS = frozenset(SIGNALS.command(role) for role in Role)
"""The commands of the signal table: the flat view's only fields without signals."""
PLAN_FIELDS = frozenset(row.name for row in SIGNALS.rows if row.level is Level.TACTICAL)
"""The tactical plan's fields, never in the flat view."""

FlatVector = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class FlatViewParams:
    """What the flat view holds and how it treats an action outside ``[-1, 1]``."""

    signals: bool = False  # also the cooperation and strategic signals and the emergency flag
    out_of_box: str = "raise"  # "raise": ValueError; "clip": clip into [-1, 1] first

    def __post_init__(self) -> None:
        if not isinstance(self.signals, bool):
            raise ValueError(f"FlatViewParams.signals must be True or False, got {self.signals!r}")
        if self.out_of_box not in OUT_OF_BOX:
            raise ValueError(
                f"FlatViewParams.out_of_box must be one of {list(OUT_OF_BOX)}, "
                f"got {self.out_of_box!r}"
            )


@dataclass(frozen=True, slots=True)
class _Slot:
    """One field of the dict action inside the flat vector: ``vector[start:stop]``."""

    field: str
    start: int
    stop: int
    low: NDArray[np.float64] | None  # bounds of a continuous field, None for a discrete one
    high: NDArray[np.float64] | None
    shape: tuple[int, ...] = ()  # the continuous field's shape in the dict action


class ActionCodec:
    """Turns one agent's flat action vector into its dict action."""

    def __init__(self, agent: str, space: spaces.Dict, params: FlatViewParams) -> None:
        self.agent = agent
        self.params = params
        slots = []
        start = 0
        for field, sub in space.spaces.items():
            if field in PLAN_FIELDS or (not params.signals and field not in OPERATIONAL_FIELDS):
                continue
            if isinstance(sub, spaces.Box):
                size = int(np.prod(sub.shape))
                low = np.asarray(sub.low, dtype=np.float64).reshape(-1)
                high = np.asarray(sub.high, dtype=np.float64).reshape(-1)
                slots.append(_Slot(field, start, start + size, low, high, sub.shape))
            elif isinstance(sub, spaces.Discrete):
                size = int(sub.n)
                slots.append(_Slot(field, start, start + size, None, None))
            else:  # pragma: no cover - the action spaces hold Box and Discrete only
                raise TypeError(f"no flat form for {field} of type {type(sub).__name__}")
            start += size
        self.slots = tuple(slots)
        self.space = spaces.Box(-1.0, 1.0, shape=(start,), dtype=np.float64)

    def decode(self, vector: Any) -> dict[str, Any]:
        """The dict action of ``vector`` (``ValueError`` outside ``[-1, 1]`` unless clipping)."""
        flat = np.asarray(vector, dtype=np.float64)
        if flat.shape != self.space.shape:
            raise ValueError(
                f"flat action of {self.agent} must have shape {self.space.shape}, "
                f"got {flat.shape}"
            )
        if not np.isfinite(flat).all():
            raise ValueError(f"flat action of {self.agent} holds a non-finite value: {flat}")
        if self.params.out_of_box == "clip":
            flat = np.clip(flat, -1.0, 1.0)
        elif np.abs(flat).max(initial=0.0) > 1.0:
            bad = int(np.argmax(np.abs(flat)))
            raise ValueError(
                f"flat action of {self.agent} must lie in [-1, 1], got {float(flat[bad])!r} at "
                f"index {bad} (FlatViewParams(out_of_box='clip') clips instead)"
            )
        action: dict[str, Any] = {}
        for slot in self.slots:
            part = flat[slot.start : slot.stop]
            if slot.low is None or slot.high is None:
                action[slot.field] = int(np.argmax(part))
            else:
                action[slot.field] = _scaled(part, slot.low, slot.high).reshape(slot.shape)
        return action


def _scaled(c: FlatVector, low: FlatVector, high: FlatVector) -> FlatVector:
    """``c`` in ``[-1, 1]`` to ``[low, high]``; 0 stays 0 when the bounds straddle it."""
    straddles = (low < 0.0) & (high > 0.0)
    around_zero = np.where(c < 0.0, -c * low, c * high)
    affine = low + 0.5 * (c + 1.0) * (high - low)
    # the end points map exactly onto the bounds (no rounding past them)
    return np.clip(np.where(straddles, around_zero, affine), low, high)


class ObservationFlattener:
    """``gymnasium.spaces.flatten`` of one Dict observation space, with the layout precomputed.

    Gives the same vector as gymnasium (a test holds them equal) at a fraction of its
    cost: one preallocated vector filled field by field, one-hot slots set by index.
    """

    def __init__(self, space: spaces.Dict) -> None:
        self.space = space
        layout: list[tuple[str, str, int, int, NDArray[np.intp] | None]] = []
        start = 0
        for field, sub in space.spaces.items():
            if isinstance(sub, spaces.Box | spaces.MultiBinary):
                size = int(np.prod(sub.shape))
                layout.append((field, "dense", start, size, None))
            elif isinstance(sub, spaces.Discrete):
                size = int(sub.n)
                layout.append((field, "one-hot", start, size, None))
            elif isinstance(sub, spaces.MultiDiscrete):
                nvec = np.asarray(sub.nvec).reshape(-1)
                offsets = (start + np.concatenate(([0], np.cumsum(nvec)[:-1]))).astype(np.intp)
                size = int(nvec.sum())
                layout.append((field, "multi-one-hot", start, size, offsets))
            else:  # pragma: no cover - the observation spaces hold these four only
                raise TypeError(f"no flat form for {field} of type {type(sub).__name__}")
            start += size
        self.size = start
        self._layout = tuple(layout)
        self.slices = {field: slice(start, start + size) for field, _, start, size, _ in layout}
        """Where each field of the observation sits in the flat vector."""

    def __call__(self, observation: Mapping[str, Any]) -> FlatVector:
        """The flat vector of ``observation``."""
        flat = np.zeros(self.size)
        for field, kind, start, size, offsets in self._layout:
            value = observation[field]
            if kind == "dense":
                flat[start : start + size] = np.ravel(value)
            elif kind == "one-hot":
                flat[start + int(value)] = 1.0
            else:
                assert offsets is not None
                flat[offsets + np.ravel(value)] = 1.0
        return flat


class FlatBoxEnv(BaseParallelWrapper[str, FlatVector, FlatVector]):
    """``SharedSpaceEnv`` with a flat ``Box`` observation and action per agent (see module)."""

    def __init__(self, env: SharedSpaceEnv, params: FlatViewParams | None = None) -> None:
        """Wrap ``env``; ``params`` default to ``FlatViewParams()`` (no signals, raise)."""
        super().__init__(env)
        self.params = params or FlatViewParams()
        self.metadata = env.metadata
        self.possible_agents = env.possible_agents
        self._flatteners: dict[str, ObservationFlattener] = {}
        self._flat_obs_spaces: dict[str, spaces.Box] = {}
        self._codecs: dict[str, ActionCodec] = {}
        for agent in env.possible_agents:
            obs_space = env.observation_space(agent)
            act_space = env.action_space(agent)
            assert isinstance(obs_space, spaces.Dict) and isinstance(act_space, spaces.Dict)
            self._flatteners[agent] = ObservationFlattener(obs_space)
            flat = spaces.flatten_space(obs_space)
            assert isinstance(flat, spaces.Box)
            self._flat_obs_spaces[agent] = flat
            self._codecs[agent] = ActionCodec(agent, act_space, self.params)

    @property
    def agents(self) -> list[str]:
        """The live agents of the wrapped env."""
        return self.env.agents

    def observation_space(self, agent: str) -> spaces.Box:
        """The flat observation space of ``agent`` (the same object on every call)."""
        return self._flat_obs_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        """The flat action space of ``agent``: ``[-1, 1]^d`` (the same object on every call)."""
        return self._codecs[self._known(agent)].space

    def decode(self, agent: str, vector: Any) -> dict[str, Any]:
        """The dict action the flat ``vector`` of ``agent`` stands for."""
        return self._codecs[self._known(agent)].decode(vector)

    def observation_slices(self, agent: str) -> dict[str, slice]:
        """Where each field of ``agent``'s observation sits in its flat vector."""
        return self._flatteners[self._known(agent)].slices

    def flatten(self, agent: str, observation: Mapping[str, Any]) -> FlatVector:
        """The flat form of a dict observation of ``agent``."""
        return self._flatteners[agent](observation)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FlatVector], dict[str, dict[str, Any]]]:
        """Reset the wrapped env and flatten its observations."""
        observations, infos = self.env.reset(seed=seed, options=options)
        return {a: self.flatten(a, o) for a, o in observations.items()}, infos

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, FlatVector],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Decode the flat actions, step the wrapped env, flatten its observations."""
        unknown = sorted(str(a) for a in actions if a not in self._codecs)
        if unknown:
            raise ValueError(
                f"actions name agents that are not live: {unknown}; live agents: {self.agents}"
            )
        decoded = {agent: self._codecs[agent].decode(vector) for agent, vector in actions.items()}
        observations, rewards, terminations, truncations, infos = self.env.step(decoded)
        flat = {a: self.flatten(a, o) for a, o in observations.items()}
        return flat, rewards, terminations, truncations, infos

    def _known(self, agent: str) -> str:
        if agent not in self._codecs:
            raise ValueError(f"unknown agent {agent!r}; agents: {self.possible_agents}")
        return agent


class ClipActions(BaseParallelWrapper[str, Any, Any]):
    """``SharedSpaceEnv`` with dict actions whose bounded numbers are clipped, not rejected.

    Every bounded ``Box`` field of an action (the vehicle's ``acceleration``, a
    pedestrian's ``velocity`` and ``intention``) is clipped into its bounds before
    the env checks it; NaN, unknown fields, bad choices and bad shapes are still
    rejected by the env with its message.
    """

    def __init__(self, env: SharedSpaceEnv) -> None:
        """Wrap ``env``."""
        super().__init__(env)
        self.metadata = env.metadata
        self.possible_agents = env.possible_agents
        self._bounds: dict[str, dict[str, tuple[FlatVector, FlatVector]]] = {}
        for agent in env.possible_agents:
            space = env.action_space(agent)
            assert isinstance(space, spaces.Dict)
            self._bounds[agent] = {
                field: (np.asarray(sub.low, dtype=np.float64), np.asarray(sub.high, np.float64))
                for field, sub in space.spaces.items()
                if isinstance(sub, spaces.Box) and sub.is_bounded()
            }

    @property
    def agents(self) -> list[str]:
        """The live agents of the wrapped env."""
        return self.env.agents

    def step(
        self, actions: Mapping[str, Mapping[str, Any]]
    ) -> tuple[
        dict[str, Any],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Clip the bounded fields of every action, then step the wrapped env."""
        clipped: dict[str, Any] = {}
        for agent, action in actions.items():
            bounds = self._bounds.get(agent)
            if bounds is None or not isinstance(action, Mapping):
                clipped[agent] = action  # the env names what is wrong with it
                continue
            clipped[agent] = {
                field: _clipped(value, *bounds[field]) if field in bounds else value
                for field, value in action.items()
            }
        return self.env.step(clipped)


def _clipped(value: Any, low: FlatVector, high: FlatVector) -> Any:
    """``value`` clipped into ``[low, high]`` (values that are no numbers pass unchanged)."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return value
    if array.size != low.size:
        return value  # a bad shape: the env's check names it
    return np.clip(array.reshape(low.shape), low, high)  # NaN stays NaN: the env rejects it


@dataclass(frozen=True, slots=True)
class VehicleEnvParams:
    """The single-agent vehicle env: who the pedestrians are and what the flat view holds."""

    pedestrian: str = "social-force"  # registry name: social-force, constant-speed, scripted:PATH
    flat: FlatViewParams = FlatViewParams()

    def __post_init__(self) -> None:
        if not isinstance(self.pedestrian, str) or not self.pedestrian:
            raise ValueError(
                "VehicleEnvParams.pedestrian must be a pedestrian policy name (e.g. "
                f"'social-force', 'constant-speed', 'scripted:PATH'), got {self.pedestrian!r}"
            )


class VehicleEnv(gymnasium.Env[NDArray[Any], NDArray[Any]]):
    """The vehicle learns alone; the pedestrians are driven by a registered policy.

    Observation and action are the vehicle's flat view (``FlatBoxEnv``); rewards follow
    the env's ``rewards``. Episode ``seed`` seeds the env and the pedestrians as
    ``negotiation.seeding.agent_seeds`` (as ``negotiation run``), so a seeded episode
    meets the same pedestrians as ``negotiation run --seed``.
    """

    metadata = SharedSpaceEnv.metadata

    def __init__(
        self,
        scenario: Scenario | str = "crossing",
        *,
        n_pedestrians: int | None = None,
        params: VehicleEnvParams | None = None,
        rewards: RewardSpec | str = "paper",
        render_mode: str | None = None,
    ) -> None:
        """Build the shared-space env and one pedestrian agent per pedestrian seat."""
        self.params = params or VehicleEnvParams()
        shared = SharedSpaceEnv(
            scenario, n_pedestrians=n_pedestrians, rewards=rewards, render_mode=render_mode
        )
        self.flat = FlatBoxEnv(shared, self.params.flat)
        self.shared = shared
        self.metadata = shared.metadata
        self.render_mode = render_mode
        factory = pedestrian_factory(self.params.pedestrian)
        self.pedestrians: dict[str, Agent] = {
            name: factory(Seat(name, shared.scenario)) for name in shared.pedestrian_agents
        }
        self.observation_space = self.flat.observation_space(VEHICLE)
        self.action_space = self.flat.action_space(VEHICLE)
        self._observations: dict[str, Any] = {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FlatVector, dict[str, Any]]:
        """Start an episode; without ``seed`` the episode seed comes from ``np_random``."""
        super().reset(seed=seed)
        n = len(self.pedestrians)
        base = seed if seed is not None else int(self.np_random.integers(2**31 - 1 - n))
        self._observations, infos = self.shared.reset(seed=base, options=options)
        seeds = agent_seeds(base, self.shared.possible_agents)
        for name, agent in self.pedestrians.items():
            agent.reset(seeds[name])
        return self.flat.flatten(VEHICLE, self._observations[VEHICLE]), infos[VEHICLE]

    def step(
        self, action: FlatVector
    ) -> tuple[FlatVector, float, bool, bool, dict[str, Any]]:
        """Apply the vehicle's flat action; the pedestrians act on their own observations."""
        if not self.shared.agents:
            raise RuntimeError("step() needs a running episode: call reset() first")
        actions: dict[str, Any] = {VEHICLE: self.flat.decode(VEHICLE, action)}
        for name, agent in self.pedestrians.items():
            actions[name] = agent.act(self._observations[name])
        self._observations, rewards, terminations, truncations, infos = self.shared.step(actions)
        observation = self.flat.flatten(VEHICLE, self._observations[VEHICLE])
        return (
            observation, rewards[VEHICLE], terminations[VEHICLE], truncations[VEHICLE],
            infos[VEHICLE],
        )

    def render(self) -> Image | None:
        """The shared env's image (``"rgb_array"``) or window (``"human"``)."""
        return self.shared.render()

    def close(self) -> None:
        """Close the shared env's window, if any."""
        self.shared.close()


VEHICLE_ENV_ID = "negotiation/Vehicle-v0"
"""``gymnasium.make(VEHICLE_ENV_ID, ...)`` builds a ``VehicleEnv`` (keywords as its own)."""
if VEHICLE_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=VEHICLE_ENV_ID, entry_point="negotiation.wrappers:VehicleEnv")
