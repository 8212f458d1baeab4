"""Step observers: what the env tells whoever watches a run, and the record of one step.

An observer has ``on_reset(scenario, world)`` (a new episode: its scene and first state)
and ``on_step(record)`` (one step: what was sent, delivered and moved). The Rerun recorder
is one observer; a test, a HUD or a logger may be others. The env calls them in order and
builds a record only when it has observers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from negotiation.actions import PedestrianSignals, VehicleSignals
from negotiation.bus import Delivery
from negotiation.levels.table import SIGNALS, SignalTable
from negotiation.scenarios.base import Scenario
from negotiation.shield import PASS, ShieldVerdict
from negotiation.world import Contact, WorldState


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What one step sent, delivered and moved: the observers' input."""

    scenario: Scenario
    world: WorldState  # after the step
    zones_at_send: NDArray[np.int64]  # (N,) zones that gated this step's signals
    vehicle: VehicleSignals
    pedestrians: PedestrianSignals
    delivery: Delivery
    ttc: NDArray[np.float64]  # (N,) [s] after the step, each pedestrian's least over vehicles
    clearance: NDArray[np.float64]  # (N,) [m] after the step, the same
    shield: ShieldVerdict = PASS  # the safety shield's verdict on this step's command
    signals: SignalTable = SIGNALS  # the table the signals were checked and gated by
    # every vehicle's signals, delivery, shield verdict and contact, in agent order (the
    # single fields above are the first vehicle's)
    vehicle_signals: tuple[VehicleSignals, ...] = ()
    deliveries: tuple[Delivery, ...] = ()
    shields: tuple[ShieldVerdict, ...] = ()
    contacts: tuple[Contact, ...] = ()


@runtime_checkable
class StepObserver(Protocol):
    """Watches the env's episodes step by step."""

    def on_reset(self, scenario: Scenario, world: WorldState) -> None:
        """A new episode of ``scenario`` starts in ``world``."""

    def on_step(self, record: StepRecord) -> None:
        """One step happened."""


@runtime_checkable
class StepRecorder(StepObserver, Protocol):
    """The env's ``recorder``: an observer that also takes the vehicle's belief."""

    def log_belief(
        self, time: float, hypotheses: tuple[str, ...], probabilities: np.ndarray,
        rows: Sequence[str] | None = None,
    ) -> None:
        """The vehicle's belief at ``time`` [s]: ``(N, H)`` probabilities over ``hypotheses``.

        ``rows`` names the rows (default: the pedestrians), for several vehicles' beliefs.
        """
