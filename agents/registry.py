"""Find agents by name: the built-in registries, entry points, or ``module:attribute``.

A name resolves, in this order, to a factory in the built-in registry, to an
entry point of the group (``negotiation.vehicles`` or ``negotiation.pedestrians``),
to a built-in agent with an argument (pedestrians: ``scripted:PATH`` or
``replay:PATH``, a script in TOML), or, if it contains a colon, to
``module:attribute``. Every factory is called as ``factory(seat) -> Agent`` with a
``Seat`` (the agent's name, the scenario, the set-up's parameters for it; a class with
that constructor works too). A built-in controller takes its parameter object of
``CONFIG_TYPES`` from ``seat.config`` (``None``: the defaults); a built-in vehicle
controller learns where the road is in its own path frame from the seat's name
(``negotiation.road_frame.road_of``).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import TypeVar

from negotiation.agents.adversarial import ADVERSARIES, RandomAdversary
from negotiation.agents.mpc.config import MpcConfig, build_mpc
from negotiation.agents.protocol import Agent, AgentFactory, Seat
from negotiation.agents.rule_based import RuleBasedVehicle, RuleParams
from negotiation.agents.scripted import ScriptedPedestrian, load_script
from negotiation.agents.sfm_pedestrian import MixedPedestrian, SocialForcePedestrian
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseParams, CruiseVehicle
from negotiation.road_frame import road_of
from negotiation.scenarios.base import Scenario

VEHICLE_GROUP = "negotiation.vehicles"
PEDESTRIAN_GROUP = "negotiation.pedestrians"


T = TypeVar("T")


def config_of(seat: Seat, kind: type[T]) -> T:
    """The seat's parameters, a ``kind`` (``None``: ``kind()``, the defaults)."""
    if seat.config is None:
        return kind()
    if not isinstance(seat.config, kind):
        raise ValueError(f"the agent of seat {seat.name!r} takes a {kind.__name__} as its "
                         f"parameters, got {type(seat.config).__name__} {seat.config!r}")
    return seat.config


def _cruise(seat: Seat) -> CruiseVehicle:
    return CruiseVehicle(seat.scenario, config_of(seat, CruiseParams))


def _rule_based(seat: Seat) -> RuleBasedVehicle:
    return RuleBasedVehicle(
        seat.scenario, config_of(seat, RuleParams), road_of(seat.scenario, seat.name)
    )


def _mpc(kind: str) -> AgentFactory:
    def factory(seat: Seat) -> Agent:
        return build_mpc(seat.scenario, kind, config_of(seat, MpcConfig),
                         road=road_of(seat.scenario, seat.name))

    return factory


def without_config(seat: Seat, agent: str) -> Seat:
    """``seat``, checked to carry no parameters: ``agent`` takes none from the set-up."""
    if seat.config is not None:
        raise ValueError(f"the agent of seat {seat.name!r} ({agent}) takes no parameters from "
                         f"the set-up, got {seat.config!r}")
    return seat


def _constant_speed(seat: Seat) -> ConstantSpeedPedestrian:
    return ConstantSpeedPedestrian(without_config(seat, "constant-speed").scenario)


def _by_name(build: Callable[[str, Scenario], Agent]) -> AgentFactory:
    """The factory of an agent class constructed as ``build(agent_name, scenario)``."""

    def factory(seat: Seat) -> Agent:
        without_config(seat, build.__name__)
        return build(seat.name, seat.scenario)

    return factory


VEHICLES: dict[str, AgentFactory] = {
    "cruise": _cruise,
    "rule-based": _rule_based,
    "explicit-mpc": _mpc("explicit"),
    "implicit-mpc": _mpc("implicit"),
}
"""Built-in vehicle controllers by name."""

CONFIG_TYPES: dict[str, type] = {
    "cruise": CruiseParams,
    "rule-based": RuleParams,
    "explicit-mpc": MpcConfig,
    "implicit-mpc": MpcConfig,
}
"""Per built-in controller, the type of its parameters in an experiment set-up."""

TUNING_SPACES: dict[str, dict[str, tuple[float, float, bool]]] = {
    "cruise": {"gain": (0.1, 5.0, True)},
    # MPC weights bounded so that w_speed / w_acc <= 20: with a ratio ~1000 the Gauss-Newton
    # SQP stops converging on the yield branch (issue 11); the comfort bound is searched too
    "explicit-mpc": {
        "w_acc": (0.05, 10.0, True),
        "w_speed": (0.01, 1.0, True),
        "w_dist": (1.0, 1e3, True),
        "a_comfort": (-4.5, -1.5, False),
    },
    "implicit-mpc": {
        "w_acc": (0.05, 10.0, True),
        "w_speed": (0.01, 1.0, True),
        "w_dist": (1.0, 1e3, True),
        "a_comfort": (-4.5, -1.5, False),
    },
    "rule-based": {
        "target_speed": (4.0, 10.0, False),
        "high_intention": (0.3, 1.0, False),
        "medium_intention": (0.0, 0.6, False),
        "stop_gain": (2.0, 20.0, True),
    },
}
"""Per controller: parameter -> (low, high, log scale) searched by ``negotiation tune``."""

PEDESTRIANS: dict[str, AgentFactory] = {
    "constant-speed": _constant_speed,
    "social-force": _by_name(SocialForcePedestrian),
    "mixed": _by_name(MixedPedestrian),
    **{name: _by_name(adversary) for name, adversary in ADVERSARIES.items()},
    "adversary": _by_name(RandomAdversary),
}
"""Built-in pedestrian policies by name (the adversarial ones: ``agents/adversarial.py``)."""


def _scripted(path: str) -> AgentFactory:
    script = load_script(path)

    def factory(seat: Seat) -> ScriptedPedestrian:
        return ScriptedPedestrian(without_config(seat, f"script {path}").scenario, script)

    return factory


PARAMETRISED_PEDESTRIANS: dict[str, Callable[[str], AgentFactory]] = {
    "scripted": _scripted,
    "replay": _scripted,  # a saved human run is a script
}
"""Built-in pedestrians that take an argument, named ``kind:argument``."""


def resolve(
    name: str,
    registry: dict[str, AgentFactory],
    group: str,
    parametrised: dict[str, Callable[[str], AgentFactory]] | None = None,
) -> AgentFactory:
    """The factory called ``name``: built-in, entry point, or ``module:attribute``."""
    if name in registry:
        return registry[name]
    for entry in entry_points(group=group):
        if entry.name == name:
            return checked_factory(name, entry.load())
    kind, _, argument = name.partition(":")
    if parametrised and kind in parametrised:
        if not argument.strip():
            raise ValueError(f"{name!r} names no file; give {kind}:PATH with the path of a TOML "
                             "script, e.g. {kind}:walk.toml")
        return parametrised[kind](argument)
    if ":" in name:
        module_name, _, attribute = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as error:
            raise ValueError(f"cannot import module {module_name!r} of {name!r}: {error}") from None
        try:
            factory: AgentFactory = getattr(module, attribute)
        except AttributeError:
            raise ValueError(f"module {module_name!r} has no attribute {attribute!r}") from None
        return checked_factory(name, factory)
    known = sorted({*registry, *(entry.name for entry in entry_points(group=group))})
    raise ValueError(
        f"unknown agent {name!r}; known: {', '.join(known)} (or an entry point of group "
        f"{group!r}, or module:attribute)"
    )


def checked_factory(name: str, factory: object) -> AgentFactory:
    """``factory`` if it can be called as ``factory(seat)`` and builds an agent.

    The signature is checked now (``os:getcwd`` fails here, before any episode); what the
    factory returns is checked when it is called: an object with ``reset`` and ``act``.
    """
    expected = "a factory or class called as factory(seat) with a negotiation.agents.Seat"
    if not callable(factory):
        raise ValueError(f"{name!r} is not callable; expected {expected}")
    try:
        inspect.signature(factory).bind(None)
    except TypeError:
        raise ValueError(f"{name!r} is not an agent factory: it cannot be called with one "
                         f"argument; expected {expected}") from None
    except ValueError:  # no signature to inspect (some built-ins): the call tells
        pass

    def build(seat: Seat) -> Agent:
        try:
            agent = factory(seat)
        except TypeError as error:  # e.g. operator:neg, which takes a number
            raise ValueError(f"{name!r} is not an agent factory: calling it as "
                             f"factory(seat) failed: {error}") from None
        missing = [method for method in ("reset", "act")
                   if not callable(getattr(agent, method, None))]
        if missing:
            methods = " and no ".join(f"{method}()" for method in missing)
            raise ValueError(f"{name!r} built a {type(agent).__name__}, not an agent: it has no "
                             f"{methods} method; expected {expected} returning an object with "
                             "reset(seed) and act(observation)")
        return agent

    return build


def vehicle_factory(name: str) -> AgentFactory:
    """The vehicle controller called ``name``."""
    return resolve(name, VEHICLES, VEHICLE_GROUP)


def pedestrian_factory(name: str) -> AgentFactory:
    """The pedestrian policy called ``name``."""
    return resolve(name, PEDESTRIANS, PEDESTRIAN_GROUP, PARAMETRISED_PEDESTRIANS)
