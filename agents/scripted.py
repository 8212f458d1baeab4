"""A scripted pedestrian: follows a timeline of velocities and intentions, or waypoints.

A script is a TOML file with either a ``timeline`` (each entry holds until the
next one) or ``waypoints`` (walk straight from one to the next in the given
time)::

    # timeline: t [s], velocity (vx, vy) [m/s], intention I_ped in [0, 1]
    [[timeline]]
    t = 0.0
    velocity = [0.0, 1.4]
    intention = 0.9
    decision = "CROSS"          # optional: NONE, CROSS or WAIT

    # or waypoints: t [s], position (x, y) [m] relative to the start
    [[waypoints]]
    t = 0.0
    position = [0.0, 0.0]
    intention = 0.9
    [[waypoints]]
    t = 4.0
    position = [0.0, 6.0]       # 6 m further across (+y) after 4 s
    intention = 0.9

Times are simulation times as the pedestrian observes them; an entry applies
from its ``t`` on. Waypoint positions are relative: the pedestrian starts where
the scenario places it, and walks each leg's displacement (the difference of two
consecutive positions) at constant velocity in the leg's time, then stops at the
last waypoint. Only differences count, so the first waypoint (at ``t = 0``) may
as well be ``[0, 0]``. A recorded human run is saved in the timeline form, so
replaying it reproduces the run exactly.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from negotiation.agents.protocol import Action, pedestrian_action, straight_path
from negotiation.levels.signals import PedestrianDecision
from negotiation.scenarios.base import Scenario

TIME_TOLERANCE = 1e-9  # [s] an entry at t applies from an observed time t - tolerance on


@dataclass(frozen=True, slots=True)
class PedestrianScript:
    """A timeline: from ``times[i]`` on the pedestrian walks with ``velocities[i]``.

    Attributes:
        times: ``(K,)`` increasing start times [s].
        velocities: ``(K, 2)`` velocities [m/s].
        intentions: ``(K,)`` intentions in [0, 1].
        decisions: ``(K,)`` strategic decisions (``PedestrianDecision`` values).
    """

    times: NDArray[np.float64]
    velocities: NDArray[np.float64]
    intentions: NDArray[np.float64]
    decisions: NDArray[np.int64]

    def __post_init__(self) -> None:
        k = self.times.shape[0]
        if k == 0:
            raise ValueError("a pedestrian script needs at least one entry")
        if self.velocities.shape != (k, 2) or self.intentions.shape != (k,) or (
            self.decisions.shape != (k,)
        ):
            raise ValueError("a pedestrian script's columns must have one row per entry")
        if not np.isfinite(self.times).all() or (np.diff(self.times) <= 0).any():
            raise ValueError(f"script times must be finite and increasing, got {self.times}")
        if not np.isfinite(self.velocities).all():
            raise ValueError("script velocities must be finite numbers [m/s]")
        if not ((self.intentions >= 0) & (self.intentions <= 1)).all():
            raise ValueError(f"script intentions must lie in [0, 1], got {self.intentions}")

    def entry_at(self, time: float) -> int:
        """Index of the entry in force at ``time`` [s] (the first one before it starts)."""
        index = int(np.searchsorted(self.times, time + TIME_TOLERANCE, side="right")) - 1
        return max(index, 0)


def _decision(value: Any, where: str) -> int:
    names = [d.name for d in PedestrianDecision]
    if not isinstance(value, str) or value.upper() not in names:
        raise ValueError(f"{where}: decision must be one of {names}, got {value!r}")
    return int(PedestrianDecision[value.upper()])


def _number(entry: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    value = entry.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def _pair(entry: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    value = entry.get(key)
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"{where}: {key} must be a list of two numbers, got {value!r}")
    x, y = (_number({key: v}, key, where) for v in value)
    return x, y


def _entries(data: Mapping[str, Any], key: str, source: str) -> list[Mapping[str, Any]]:
    """The ``[[key]]`` entries; a single ``[key]`` table or a plain value is an error."""
    entries = data[key]
    if not isinstance(entries, list) or not all(isinstance(e, Mapping) for e in entries):
        found = "a single table [" + key + "]" if isinstance(entries, Mapping) else repr(entries)
        raise ValueError(f"{source}: {key!r} must be an array of tables, one [[{key}]] "
                         f"header per entry; got {found}")
    if not entries:
        raise ValueError(f"{source}: {key!r} has no entries")
    return entries


def script_from_mapping(data: Mapping[str, Any], source: str = "script") -> PedestrianScript:
    """Build a script from parsed TOML (a ``timeline`` or a ``waypoints`` table array)."""
    if ("timeline" in data) == ("waypoints" in data):
        raise ValueError(f"{source}: give exactly one of 'timeline' or 'waypoints'")
    if "timeline" in data:
        entries = _entries(data, "timeline", source)
        times = [_number(e, "t", f"{source} timeline[{i}]") for i, e in enumerate(entries)]
        velocities = [
            _pair(e, "velocity", f"{source} timeline[{i}]") for i, e in enumerate(entries)
        ]
    else:
        entries = _entries(data, "waypoints", source)
        if len(entries) < 2:
            raise ValueError(f"{source}: waypoints need at least two entries")
        times = [_number(e, "t", f"{source} waypoints[{i}]") for i, e in enumerate(entries)]
        if times[0] != 0.0:
            raise ValueError(f"{source}: the first waypoint is the start and must have t = 0.0, "
                             f"got t = {times[0]!r}")
        points = np.array(
            [_pair(e, "position", f"{source} waypoints[{i}]") for i, e in enumerate(entries)]
        )
        spans = np.diff(times)
        if (spans <= 0).any():
            raise ValueError(f"{source}: waypoint times must increase, got {times}")
        legs = np.diff(points, axis=0) / spans[:, None]
        velocities = [*map(tuple, legs), (0.0, 0.0)]  # stop at the last waypoint
    intentions = [
        _number(e, "intention", f"{source} entry {i}", default=0.0) for i, e in enumerate(entries)
    ]
    decisions = [
        _decision(e.get("decision", "NONE"), f"{source} entry {i}") for i, e in enumerate(entries)
    ]
    return PedestrianScript(
        times=np.array(times, dtype=np.float64),
        velocities=np.array(velocities, dtype=np.float64).reshape(-1, 2),
        intentions=np.array(intentions, dtype=np.float64),
        decisions=np.array(decisions, dtype=np.int64),
    )


def load_script(path: str | Path) -> PedestrianScript:
    """Read a script from a TOML file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"pedestrian script not found: {str(path)!r}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"pedestrian script {str(path)!r} is not valid TOML: {error}") from None
    return script_from_mapping(data, source=str(path))


def save_script(path: str | Path, script: PedestrianScript, comment: str = "") -> None:
    """Write a script as a TOML timeline that loads back exactly (floats in repr form)."""
    lines = [f"# {line}" for line in comment.splitlines()]
    for t, (vx, vy), intention, decision in zip(
        script.times.tolist(), script.velocities.tolist(), script.intentions.tolist(),
        script.decisions.tolist(), strict=True,
    ):
        lines += [
            "[[timeline]]",
            f"t = {t!r}",
            f"velocity = [{vx!r}, {vy!r}]",
            f"intention = {intention!r}",
            f'decision = "{PedestrianDecision(decision).name}"',
            "",
        ]
    Path(path).write_text("\n".join(lines))


class ScriptedPedestrian:
    """Plays a ``PedestrianScript``; signals the script's intention and decision."""

    def __init__(self, scenario: Scenario, script: PedestrianScript) -> None:
        self.scenario = scenario
        self.script = script

    def reset(self, seed: int | None = None) -> None:
        """A script has no state."""

    def act(self, observation: Mapping[str, Any]) -> Action:
        """The entry in force at the observed time, clipped to the velocity space."""
        i = self.script.entry_at(float(observation["time"][0]))
        limit = self.scenario.pedestrian.max_speed
        velocity = np.clip(self.script.velocities[i], -limit, limit)
        horizon = self.scenario.plan_horizon
        return pedestrian_action(
            velocity,
            intention=float(self.script.intentions[i]),
            decision=PedestrianDecision(int(self.script.decisions[i])),
            plan=straight_path(observation["self"][0:2], velocity, self.scenario.dt, horizon),
            horizon=horizon,
        )
