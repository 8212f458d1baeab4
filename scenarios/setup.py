"""Experiment set-ups: a scenario, the pedestrian model that plays in it, each agent's parameters.

A ``Scenario`` (``scenarios/base.py``) is physics and the distribution of initial states.
Which pedestrian model plays and which parameters each vehicle controller uses (tuned
weights as ``MpcConfig``, ``RuleParams``, ``CruiseParams`` objects) are choices of an
experiment: a ``Setup`` holds them beside its scenario. A name the user types
(``--scenario paper-sfm``) resolves to a set-up (``get_setup``); ``get_scenario`` of the
same name is its scenario alone.

The set-ups live beside the scenarios, whose names they share, in a module of their own:
the parameter types belong to the agents, which import ``Scenario``, so
``negotiation.scenarios`` itself does not import this module.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TypeVar

from negotiation.agents.belief import BeliefParams
from negotiation.agents.mpc.config import MpcConfig
from negotiation.agents.mpc.controller import MpcControllerParams
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.relevance import RelevanceParams
from negotiation.agents.registry import CONFIG_TYPES
from negotiation.agents.rule_based import RuleParams
from negotiation.scenarios import get_scenario
from negotiation.scenarios.base import Scenario

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Setup:
    """A scenario with the pedestrian model that plays and the agents' parameters."""

    scenario: Scenario
    pedestrian_model: str = "constant-speed"  # registry name of the simulated pedestrians
    # per agent registry name (controller or pedestrian model), the parameter object its
    # factory receives as ``Seat.config``; a built-in controller's is of ``CONFIG_TYPES``
    configs: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f"Setup.scenario must be a Scenario, got "
                             f"{type(self.scenario).__name__} {self.scenario!r}")
        if not isinstance(self.pedestrian_model, str) or not self.pedestrian_model.strip():
            raise ValueError(f"Setup.pedestrian_model must be a pedestrian policy name, got "
                             f"{self.pedestrian_model!r}")
        for name, config in self.configs.items():
            kind = CONFIG_TYPES.get(name)
            if kind is not None and not isinstance(config, kind):
                raise ValueError(f"Setup.configs[{name!r}] must be a {kind.__name__}, got "
                                 f"{type(config).__name__} {config!r}")

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.scenario.name

    def config_for(self, agent: str) -> object | None:
        """The parameters of the agent called ``agent`` (``None``: its defaults)."""
        return self.configs.get(agent)

    def config_as(self, agent: str, kind: type[T]) -> T:
        """The parameters of ``agent``, a ``kind`` (``kind()`` when the set-up has none)."""
        config = self.config_for(agent)
        if config is None:
            return kind()
        if not isinstance(config, kind):
            raise ValueError(f"the parameters of {agent!r} are a {type(config).__name__}, not "
                             f"a {kind.__name__}")
        return config

    def with_config(self, agent: str, config: object) -> Setup:
        """This set-up with ``config`` as the parameters of ``agent``."""
        return dataclasses.replace(self, configs={**self.configs, agent: config})

    def with_values(self, controller: str, values: Mapping[str, float]) -> Setup:
        """This set-up with ``values`` replacing fields of ``controller``'s parameters.

        ``values`` are e.g. a tuning trial's; for an ``MpcConfig`` they name ``MpcParams``
        or ``MpcControllerParams`` fields.

        Raises:
            ValueError: ``controller`` has no parameter type, or a name is not a field.

        """
        current = self.config_for(controller)
        if current is None:
            kind = CONFIG_TYPES.get(controller)
            if kind is None:
                raise ValueError(f"controller {controller!r} has no parameters in this set-up "
                                 f"and no built-in parameter type; built-in: "
                                 f"{', '.join(sorted(CONFIG_TYPES))}")
            current = kind()
        return self.with_config(controller, replaced(current, values))

    def digest(self) -> str:
        """A hash of the set-up's contents (scenario, pedestrian model, parameters)."""
        return content_digest(self)


def replaced(config: object, values: Mapping[str, float]) -> object:
    """``config`` (a parameter dataclass or ``MpcConfig``) with ``values`` replacing fields."""
    if isinstance(config, MpcConfig):
        return config.with_values(values)
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ValueError(f"cannot set {sorted(values)} on {type(config).__name__} {config!r}: "
                         "not a parameter dataclass")
    names = [f.name for f in dataclasses.fields(config)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"unknown {type(config).__name__} parameters {unknown}; allowed: "
                         f"{names}")
    return dataclasses.replace(config, **values)


def as_code(value: object) -> str:
    """``value`` as Python source: a parameter dataclass by its non-default fields.

    ``as_code(MpcConfig(params=MpcParams(w_acc=0.5)))`` is
    ``"MpcConfig(params=MpcParams(w_acc=0.5))"``; other values are their ``repr``.
    """
    if not dataclasses.is_dataclass(value) or isinstance(value, type):
        return repr(value)
    try:
        default: object | None = type(value)()
    except TypeError:  # required fields: give them all
        default = None
    changed = [
        f"{f.name}={as_code(getattr(value, f.name))}"
        for f in dataclasses.fields(value)
        if default is None or getattr(value, f.name) != getattr(default, f.name)
    ]
    return f"{type(value).__name__}({', '.join(changed)})"


def plain(value: object) -> object:
    """``value`` as JSON data: dataclasses by type and fields, mappings with sorted keys."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__,
                **{f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, Mapping):
        return {str(key): plain(value[key]) for key in sorted(value, key=str)}
    if isinstance(value, (tuple, list)):
        return [plain(item) for item in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def content_digest(value: object) -> str:
    """SHA-256 (16 hex digits) of ``plain(value)``: equal contents, equal digest."""
    text = json.dumps(plain(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- the named set-ups -------------------------------------------------------------------------

# tuned: negotiation tune --controller NAME --scenario paper-sfm --trials 50 --seed 0
PAPER_SFM_EXPLICIT = MpcParams(
    w_acc=0.3378684968835466, w_speed=0.08283466420360791, w_dist=131.81439290831884
)
PAPER_SFM_IMPLICIT = MpcParams(
    w_acc=0.45134018206952436, w_speed=0.05825597698606011, w_dist=62.8634439476438
)
PAPER_SFM_RULES = RuleParams(
    target_speed=5.706222403459903, high_intention=0.9947481037335199,
    medium_intention=0.18138335035897551, stop_gain=2.3128059433797348,
)
# paper-mixed's implicit MPC: paper-sfm's weights but w_dist 160 (paper-sfm: 62.9). With a
# weaker distance cost it comes so close to a constant-speed walker still in its path band
# that its own on-path check brakes fully (|a_max| 6 m/s^2); chosen on training seeds, mean J
# has a plateau for w_dist in [130, 300] and falls off below 100 (README, Table II). With
# band_stop the full braking is gone at 62.9 too, which then scores better on the clean
# training seeds but worse with sensor noise, so 160 stays
PAPER_MIXED_IMPLICIT = dataclasses.replace(PAPER_SFM_IMPLICIT, w_dist=160.0)
PAPER_MIXED_RULES = RuleParams(
    target_speed=9.114044618430679, high_intention=0.9052164216791279,
    medium_intention=0.025071179278694886, stop_gain=3.243823443301982,
)


PAPER_MIXED_CONTROLLER = MpcControllerParams(clear_acceleration=True, pass_ahead_margin=0.2)
"""paper-mixed's MPCs: once the pedestrians are clear of the path band, a yielding vehicle
leaves at up to the episode's peak |acceleration|; a walker the vehicle's rear passes at
least 0.2 s before his observed velocity brings him into the path band does not make it
stop (chosen on training seeds, base 1000: see the README)."""


def _mixed(
    params: MpcParams, controller: MpcControllerParams | None = None,
    belief: BeliefParams | None = None,
) -> MpcConfig:
    """paper-mixed's MPC: a contingency branch against a constant-speed prediction.

    Both MPCs keep it for each pedestrian the belief still holds plausibly non-reactive
    (paper Sec. IV-B), with ``params`` (paper-sfm's weights; the implicit MPC's w_dist
    raised), a 2.5 m/s^2 comfort bound, an emergency-stop contingency for unlikely
    non-reactive pedestrians and the branch's stop short of a body in the path band
    (``MpcParams.band_stop``: the on-path check's own test along the prediction, not tuned);
    ``controller``: the controller's choices (default
    ``PAPER_MIXED_CONTROLLER``); ``belief``: the behaviour belief's (default ``BeliefParams()``).
    """
    return MpcConfig(
        params=dataclasses.replace(params, a_comfort=-2.5, contingency_emergency_belief=0.5,
                                   band_stop=True),
        controller=controller or PAPER_MIXED_CONTROLLER,
        mixed=True, belief=belief or BeliefParams(),
    )


PAPER_MIXED_EXPLICIT_CONTROLLER = dataclasses.replace(
    PAPER_MIXED_CONTROLLER, non_reactive_waiting=True, least_braking_override=True
)
"""paper-mixed's explicit MPC: a walker standing at the kerb counts as waiting under both
hypotheses it fits (no kerb deadlock), and a rejected command brakes no harder than the
on-path check and the shield need (chosen on training seeds, base 1000: see the README)."""


PAPER_MIXED_EXPLICIT_BELIEF = BeliefParams(
    velocity_filter=True, prior_interactive=0.41, prior_non_reactive=0.09, prior_waiting=0.5
)
"""paper-mixed's explicit MPC: each hypothesis predicts from its own filtered velocity (a
walker slowing for the kerb is told from a constant-speed one under sensor noise), and the
first observation, which carries no motion yet, lowers for a low-intention pedestrian
(P(waiting) 0.6 with intention 0, the value received before the first signal) and keeps no
contingency branch (P(non-reactive) 0.09, below plausible_belief 0.1: the branch waits for
motion that fits it; the shield covers the step); chosen on training seeds, base 1000: see
the README."""


CROWD_MPC = MpcConfig(relevance=RelevanceParams(max_pedestrians=6))
"""The crowd's MPCs hold at most 6 pedestrians (``agents/mpc/relevance.py``): the solve time
grows with every pedestrian block, and real time (dt = 0.1 s) needs few of them."""


PAPER_MIXED_EXPLICIT = dataclasses.replace(PAPER_SFM_EXPLICIT, comfort_relaxation=(-3.5,))
"""paper-mixed's explicit MPC: paper-sfm's weights; with no clean plan under the comfort
bound it tries 3.5 m/s^2 before full braking (chosen on training seeds, base 1000: see the
README)."""


def paper_sfm(name: str = "paper-sfm") -> Setup:
    """Table I: SFM pedestrians, the controllers tuned on this set-up."""
    return Setup(get_scenario(name), pedestrian_model="social-force", configs={
        "explicit-mpc": MpcConfig(params=PAPER_SFM_EXPLICIT),
        "implicit-mpc": MpcConfig(params=PAPER_SFM_IMPLICIT),
        "rule-based": PAPER_SFM_RULES,
    })


def paper_mixed(name: str = "paper-mixed") -> Setup:
    """Table II: per episode an SFM pedestrian or a constant-speed walker (``mixed``)."""
    return Setup(get_scenario(name), pedestrian_model="mixed", configs={
        "explicit-mpc": _mixed(
            PAPER_MIXED_EXPLICIT, PAPER_MIXED_EXPLICIT_CONTROLLER, PAPER_MIXED_EXPLICIT_BELIEF
        ),
        "implicit-mpc": _mixed(PAPER_MIXED_IMPLICIT),
        "rule-based": PAPER_MIXED_RULES,
    })


def crowd() -> Setup:
    """50 SFM pedestrians in two opposing flows; the MPCs hold the 6 most relevant."""
    return Setup(get_scenario("crowd"), pedestrian_model="social-force", configs={
        "explicit-mpc": CROWD_MPC, "implicit-mpc": CROWD_MPC,
    })


def crowd_two_way() -> Setup:
    """The crowd on the two-lane road: SFM pedestrians, the MPCs of ``crowd``."""
    return dataclasses.replace(crowd(), scenario=get_scenario("crowd-two-way"))


def two_way() -> Setup:
    """Two vehicles, SFM pedestrians from both sides; paper-sfm's controllers in each vehicle.

    With the default weights 9 of 100 explicit-MPC runs end in a standstill beside a
    walker who waits without intent; the weights tuned on paper-sfm pass it.
    """
    return dataclasses.replace(paper_sfm(), scenario=get_scenario("two-way"))


SETUPS: dict[str, Callable[[], Setup]] = {
    "paper-sfm": paper_sfm,
    "paper-mixed": paper_mixed,
    "crowd": crowd,
    "crowd-two-way": crowd_two_way,
    "paper-sfm-noisy": lambda: paper_sfm("paper-sfm-noisy"),
    "paper-mixed-noisy": lambda: paper_mixed("paper-mixed-noisy"),
    "two-way": two_way,
}
"""Set-up name (the scenario's name) -> factory, for the scenarios whose set-up is not the
default ``Setup(scenario)`` (constant-speed pedestrians, every agent's default parameters)."""


def get_setup(name: str) -> Setup:
    """The set-up of the scenario ``name`` (the names ``--scenario`` takes).

    Raises:
        ValueError: ``name`` is not a registered scenario (the message lists them).

    """
    return setup_for(get_scenario(name))


def setup_for(scenario: Scenario) -> Setup:
    """The set-up registered under ``scenario``'s name, applied to ``scenario`` itself.

    A scenario changed from a registered one (another pedestrian count, noise, …) keeps the
    set-up of its name, so ``build_agents(SharedSpaceEnv("paper-sfm"), ...)`` plays what
    ``--scenario paper-sfm`` plays; a name without a set-up gets ``Setup(scenario)``.
    """
    if scenario.name not in SETUPS:
        return Setup(scenario)
    return dataclasses.replace(SETUPS[scenario.name](), scenario=scenario)

