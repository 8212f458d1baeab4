"""Shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from negotiation.agents.protocol import pedestrian_action, vehicle_action
from negotiation.scenarios import Scenario, get_scenario


@pytest.fixture
def scenario() -> Scenario:
    return get_scenario("crossing-deterministic")


def cruise(acceleration: float = 0.0, horizon: int = 30, **signals: object) -> dict:
    return vehicle_action(acceleration, horizon=horizon, **signals)


def walk(vx: float = 0.0, vy: float = 0.0, horizon: int = 30, **signals: object) -> dict:
    signals.setdefault("intention", 0.8)
    return pedestrian_action(np.array([vx, vy]), horizon=horizon, **signals)
