"""Find agents by name: the built-in registries, entry points, or ``module:attribute``.

A name resolves, in this order, to a factory in the built-in registry, to an
entry point of the group (``negotiation.vehicles`` or ``negotiation.pedestrians``),
to a built-in agent with an argument (pedestrians: ``scripted:PATH`` or
``replay:PATH``, a script in TOML), or, if it contains a colon, to
``module:attribute``. The attribute is a factory ``(agent_name, scenario) -> Agent``
(a class with that constructor works too).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from collections.abc import Callable
from importlib.metadata import entry_points

from negotiation.agents.adversarial import ADVERSARIES, RandomAdversary
from negotiation.agents.mpc.controller import MpcVehicle
from negotiation.agents.protocol import Agent, AgentFactory
from negotiation.agents.rule_based import RuleBasedVehicle, RuleParams
from negotiation.agents.scripted import ScriptedPedestrian, load_script
from negotiation.agents.sfm_pedestrian import MixedPedestrian, SocialForcePedestrian
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseParams, CruiseVehicle
from negotiation.scenarios.base import Scenario

VEHICLE_GROUP = "negotiation.vehicles"
PEDESTRIAN_GROUP = "negotiation.pedestrians"


def _cruise(agent_name: str, scenario: Scenario) -> CruiseVehicle:
    params = dataclasses.replace(CruiseParams(), **scenario.overrides_for("cruise"))
    return CruiseVehicle(scenario, params)


def _constant_speed(agent_name: str, scenario: Scenario) -> ConstantSpeedPedestrian:
    return ConstantSpeedPedestrian(scenario)


def _rule_based(agent_name: str, scenario: Scenario) -> RuleBasedVehicle:
    params = dataclasses.replace(RuleParams(), **scenario.overrides_for("rule-based"))
    return RuleBasedVehicle(scenario, params)


def _mpc(kind: str) -> AgentFactory:
    def factory(agent_name: str, scenario: Scenario) -> MpcVehicle:
        return MpcVehicle.from_scenario(scenario, kind)

    return factory


VEHICLES: dict[str, AgentFactory] = {
    "cruise": _cruise,
    "rule-based": _rule_based,
    "explicit-mpc": _mpc("explicit"),
    "implicit-mpc": _mpc("implicit"),
}
"""Built-in vehicle controllers by name. Each reads its overrides from the scenario;
an MPC's overrides are ``MpcParams`` and ``MpcControllerParams`` fields plus ``mixed``
(1: also keep the distance against a constant-speed prediction, the paper's second
evaluation)."""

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
    "social-force": SocialForcePedestrian,
    "mixed": MixedPedestrian,
    **ADVERSARIES,
    "adversary": RandomAdversary,
}
"""Built-in pedestrian policies by name (the adversarial ones: ``agents/adversarial.py``)."""


def _scripted(path: str) -> AgentFactory:
    script = load_script(path)

    def factory(agent_name: str, scenario: Scenario) -> ScriptedPedestrian:
        return ScriptedPedestrian(scenario, script)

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
    """``factory`` if it can be called as ``factory(agent_name, scenario)`` and builds an agent.

    The signature is checked now (``os:getcwd`` fails here, before any episode); what the
    factory returns is checked when it is called: an object with ``reset`` and ``act``.
    """
    expected = "a factory or class called as factory(agent_name, scenario)"
    if not callable(factory):
        raise ValueError(f"{name!r} is not callable; expected {expected}")
    try:
        inspect.signature(factory).bind("vehicle", None)
    except TypeError:
        raise ValueError(f"{name!r} is not an agent factory: it cannot be called with two "
                         f"arguments; expected {expected}") from None
    except ValueError:  # no signature to inspect (some built-ins): the call tells
        pass

    def build(agent_name: str, scenario: Scenario) -> Agent:
        try:
            agent = factory(agent_name, scenario)
        except TypeError as error:  # e.g. operator:add, which takes two values of one kind
            raise ValueError(f"{name!r} is not an agent factory: calling it as "
                             f"factory(agent_name, scenario) failed: {error}") from None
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
