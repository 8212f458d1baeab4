"""What sets up one MPC controller apart from the scenario, and how it is built from it."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

from negotiation.agents.belief import BeliefParams
from negotiation.agents.mpc.controller import MpcControllerParams, MpcVehicle
from negotiation.agents.mpc.params import MpcParams
from negotiation.agents.mpc.relevance import RelevanceParams
from negotiation.road_frame import RoadFrame
from negotiation.scenarios.base import Scenario

MPC_FIELDS = tuple(f.name for f in dataclasses.fields(MpcParams))
CONTROLLER_FIELDS = tuple(f.name for f in dataclasses.fields(MpcControllerParams))


@dataclass(frozen=True, slots=True)
class MpcConfig:
    """The parameters of the explicit or implicit MPC controller in an experiment set-up.

    The step ``dt`` and the vehicle limits are not among ``params``: the controller takes
    them from the scenario when it is built (``ProblemSpec.for_scenario``).
    """

    params: MpcParams = field(default_factory=MpcParams)  # weights, d_min, solver settings
    controller: MpcControllerParams = field(default_factory=MpcControllerParams)
    # also keep the distance against a constant-speed prediction (the paper's Table II)
    mixed: bool = False
    relevance: RelevanceParams | None = None  # pedestrians the problem holds; None: default
    # the behaviour belief's noise model and priors (its observation_std is raised to the
    # scenario's sensor noise when the controller is built)
    belief: BeliefParams = field(default_factory=BeliefParams)

    def __post_init__(self) -> None:
        for name, kind in (("params", MpcParams), ("controller", MpcControllerParams),
                           ("belief", BeliefParams)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise ValueError(f"MpcConfig.{name} must be a {kind.__name__}, got "
                                 f"{type(value).__name__} {value!r}")
        if not isinstance(self.mixed, bool):
            raise ValueError(f"MpcConfig.mixed must be a bool, got {self.mixed!r}")
        if self.relevance is not None and not isinstance(self.relevance, RelevanceParams):
            raise ValueError(f"MpcConfig.relevance must be a RelevanceParams or None, got "
                             f"{type(self.relevance).__name__} {self.relevance!r}")

    def with_values(self, values: Mapping[str, float]) -> MpcConfig:
        """This configuration with ``values`` replacing ``MpcParams`` and controller fields.

        Raises:
            ValueError: a name that is neither an ``MpcParams`` nor an
                ``MpcControllerParams`` field.

        """
        unknown = sorted(set(values) - set(MPC_FIELDS) - set(CONTROLLER_FIELDS))
        if unknown:
            raise ValueError(f"unknown MPC parameters {unknown}; allowed: "
                             f"{list(MPC_FIELDS) + sorted(CONTROLLER_FIELDS)}")
        params = {k: v for k, v in values.items() if k in MPC_FIELDS}
        controller = {k: v for k, v in values.items() if k in CONTROLLER_FIELDS}
        return dataclasses.replace(
            self, params=dataclasses.replace(self.params, **params),
            controller=dataclasses.replace(self.controller, **controller),
        )


def build_mpc(
    scenario: Scenario, kind: str, config: MpcConfig | None = None, *, solver: str = "fast",
    tuned: bool = True, road: RoadFrame | None = None,
) -> MpcVehicle:
    """The ``<kind>-mpc`` controller for ``scenario`` with the set-up's ``config``.

    Args:
        scenario: the running scenario (step, vehicle limits, pedestrians).
        kind: ``"explicit"`` or ``"implicit"``.
        config: the controller's configuration; ``None``: ``MpcConfig()``.
        solver: ``"fast"`` or ``"reference"``.
        tuned: use ``config.params`` (the tuned weights); False keeps the default
            ``MpcParams`` and only the rest of ``config``.
        road: the road's centreline in the vehicle's path frame; ``None``: the
            scenario's only vehicle's.
    """
    config = config or MpcConfig()
    params = config.params if tuned else MpcParams()
    return MpcVehicle(
        scenario, kind, mixed=config.mixed, params=params, controller=config.controller,
        solver=solver, belief=config.belief, relevance=config.relevance, road=road,
    )
