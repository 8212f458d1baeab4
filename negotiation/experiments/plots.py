"""The evaluation's PNG plots: J per controller, trajectories and speed profiles of chosen runs.

Every marker has a legend entry. Runs that collided score about ``-collision_penalty`` and
would squash the J axis, so they get a lower panel of their own (a broken axis). The
trajectory plots show runs in which a pedestrian and the vehicle interact — a pedestrian
steps onto the road before the vehicle has passed it — before any other kept run, mark the
crossing on the vehicle's x(t) and say, per pedestrian, which model walked (mixed
scenarios: SFM or constant speed) and whether it meant to cross.

Plots use matplotlib's object interface (``Figure`` renders with Agg on ``savefig``), so
no global backend is switched and no window opens. Each file is written atomically.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from negotiation.experiments.evaluation import EvaluationResult
from negotiation.experiments.result_folder import atomic_path
from negotiation.experiments.results import RunResult, Trajectory


@dataclass(frozen=True, slots=True)
class PlotParams:
    """The choices the plots make."""

    dpi: int = 120  # [dots/inch] of the PNGs
    plotted_runs: int = 3  # [-] runs side by side in trajectories.png and speed_profiles.png

    def __post_init__(self) -> None:
        for name in ("dpi", "plotted_runs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"PlotParams.{name} must be an integer >= 1, got {value!r}")


PARAMS = PlotParams()
MEDIAN: dict[str, Any] = {"color": "black", "linewidth": 1.5}
MEAN: dict[str, Any] = {"marker": "D", "markerfacecolor": "white", "markeredgecolor": "black",
                        "markersize": 6}
CROSSING: dict[str, Any] = {"color": "0.35", "linestyle": ":", "linewidth": 1.2}
ROAD = "0.85"  # grey of the road band in the pedestrian y(t) panel
CONSTANT_SPEED_STYLE: Final = "--"  # line style of a constant-speed walker (the model's: solid)

Draw = Callable[[Axes, Trajectory, str, str], None]
Backdrop = Callable[[Axes, Trajectory], None]


def save_figure(figure: Figure, path: Path) -> Path:
    """Render ``figure`` into ``path`` (PNG by the suffix), atomically."""
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=PARAMS.dpi)
    return path


def _colours(result: EvaluationResult) -> dict[str, str]:
    return {name: f"C{k % 10}" for k, name in enumerate(result.controllers)}


def _padded(values: Sequence[float]) -> tuple[float, float]:
    low, high = min(values), max(values)
    pad = max(0.08 * (high - low), 0.5)
    return low - pad, high + pad


def _draw_j(axes: Axes, result: EvaluationResult, colours: dict[str, str]) -> None:
    data = [[run.j_overall for run in result.runs_of(name)] for name in result.controllers]
    axes.boxplot(data, tick_labels=list(result.controllers), showmeans=True, showfliers=False,
                 medianprops=MEDIAN, meanprops=MEAN)
    for k, name in enumerate(result.controllers, start=1):
        runs = result.runs_of(name)
        spread = np.array([k + 0.25 * ((i * 0.618_034) % 1.0 - 0.5) for i in range(len(runs))])
        values = np.array([run.j_overall for run in runs])
        hit = np.array([run.collided for run in runs], dtype=bool)
        axes.scatter(spread[~hit], values[~hit], s=8, alpha=0.5, color=colours[name], zorder=3)
        axes.scatter(spread[hit], values[hit], s=40, marker="x", color=colours[name], zorder=3)
    axes.grid(axis="y", alpha=0.3)


def plot_j_distribution(result: EvaluationResult, path: Path) -> Path:
    """Box plot of J per controller, every run a dot; collided runs on a lower, broken axis."""
    return save_figure(j_distribution_figure(result), path)


def j_distribution_figure(result: EvaluationResult) -> Figure:
    """The figure of ``plot_j_distribution``."""
    colours = _colours(result)
    safe = [run.j_overall for run in result.runs if not run.collided]
    hit = [run.j_overall for run in result.runs if run.collided]
    broken = bool(safe and hit)
    figure = Figure(figsize=(2.6 + 1.6 * len(result.controllers), 5.2 if broken else 4.4),
                    layout="constrained")
    if broken:
        upper, lower = figure.subplots(2, 1, sharex=True, height_ratios=[3, 1])
        for axes in (upper, lower):
            _draw_j(axes, result, colours)
        upper.set_ylim(*_padded(safe))
        lower.set_ylim(*_padded(hit))
        upper.spines["bottom"].set_visible(False)
        lower.spines["top"].set_visible(False)
        upper.tick_params(bottom=False, labelbottom=False)
        cut: dict[str, Any] = {"marker": [(-1, -0.5), (1, 0.5)], "markersize": 10,
                               "linestyle": "none", "color": "black", "clip_on": False}
        upper.plot([0, 1], [0, 0], transform=upper.transAxes, **cut)
        lower.plot([0, 1], [1, 1], transform=lower.transAxes, **cut)
        penalty = result.scenario.scoring.collision_penalty
        lower.set_ylabel(f"collided\n(−{penalty:g} penalty)", fontsize="small")
        top = upper
    else:
        top = figure.subplots()
        _draw_j(top, result, colours)
    top.set_ylabel("J_overall [-]  (higher is better)")
    top.set_title(f"J per run, {result.scenario.name} ({result.config.runs} runs per "
                  "controller)")
    handles: list[Artist] = [
        Patch(facecolor="white", edgecolor="black", label="quartiles; whiskers 1.5 IQR"),
        Line2D([], [], **MEDIAN, label="median"),
        Line2D([], [], linestyle="none", **MEAN, label="mean (collisions included)"),
        Line2D([], [], linestyle="none", marker="o", color="0.4", markersize=4, alpha=0.6,
               label="one run"),
        Line2D([], [], linestyle="none", marker="x", color="0.4", markersize=7,
               label="one run with a collision"),
    ]
    figure.legend(handles=handles, loc="outside lower center", ncols=3, fontsize="small")
    return figure


# -- trajectories ----------------------------------------------------------------------------


def kept_run(result: EvaluationResult, controller: str, index: int) -> RunResult | None:
    """``controller``'s run ``index`` if its trajectory was kept."""
    for run in result.runs_of(controller):
        if run.run == index and run.trajectory is not None:
            return run
    return None


def interacts(result: EvaluationResult, trajectory: Trajectory) -> bool:
    """Whether a pedestrian is on the road while the vehicle has not yet passed it."""
    scenario = result.scenario
    radius = scenario.pedestrian.radius
    kerb = scenario.zones.road_half_width + radius
    rear = trajectory.vehicle[:, 0] - scenario.vehicle.half_length
    x, y = trajectory.pedestrians[:, :, 0], trajectory.pedestrians[:, :, 1]
    on_road = np.abs(y) <= kerb
    not_passed = rear[:, None] < x + radius
    return bool((on_road & not_passed).any())


def plotted_runs(result: EvaluationResult, count: int = PARAMS.plotted_runs) -> list[int]:
    """Up to ``count`` kept run indices: runs with an interaction first, then the others."""
    kept = sorted({run.run for run in result.runs if run.trajectory is not None})

    def shows_interaction(index: int) -> bool:
        runs = (kept_run(result, name, index) for name in result.controllers)
        return any(run is not None and run.trajectory is not None
                   and interacts(result, run.trajectory) for run in runs)

    interacting = [index for index in kept if shows_interaction(index)]
    others = [index for index in kept if index not in interacting]
    # variety first: one run of each kind of pedestrian (model and intent), then the rest
    kinds: set[tuple[str, ...]] = set()
    varied = []
    for index in interacting:
        trajectory = _reference(result, index).trajectory
        assert trajectory is not None
        kind = tuple(pedestrian_labels(result, trajectory))
        if kind not in kinds:
            kinds.add(kind)
            varied.append(index)
    ordered = varied + [index for index in interacting if index not in varied] + others
    return sorted(ordered[:count])


def _reference(result: EvaluationResult, index: int) -> RunResult:
    return next(run for run in result.runs if run.run == index and run.trajectory is not None)


def _is_constant_speed(trajectory: Trajectory, k: int) -> bool:
    return trajectory.constant_speed is not None and bool(trajectory.constant_speed[k])


def pedestrian_labels(result: EvaluationResult, trajectory: Trajectory) -> list[str]:
    """Per pedestrian: which model walked (mixed: SFM or constant speed) and its intent."""
    model = result.setup.pedestrian_model
    labels = []
    for k in range(trajectory.pedestrians.shape[1]):
        if model == "mixed":
            walker = "constant-speed walker" if _is_constant_speed(trajectory, k) else "SFM"
        else:
            walker = model
        intent = trajectory.crossing_intent
        if intent is not None:
            walker += ", means to cross" if intent[k] else ", no crossing intent"
        labels.append(walker)
    return labels


def _run_title(result: EvaluationResult, index: int) -> str:
    reference = _reference(result, index)
    assert reference.trajectory is not None
    labels = pedestrian_labels(result, reference.trajectory)
    shown = "; ".join(labels) if len(labels) <= 2 else f"{len(labels)} pedestrians"
    return f"run {index} (seed {reference.seed})\n{shown}"


def crossing_positions(trajectory: Trajectory, kerb: float) -> list[float]:
    """Per pedestrian, its x where it first steps onto the road (else its starting x) [m]."""
    positions = []
    for k in range(trajectory.pedestrians.shape[1]):
        on_road = np.flatnonzero(np.abs(trajectory.pedestrians[:, k, 1]) <= kerb)
        step = int(on_road[0]) if on_road.size else 0
        positions.append(float(trajectory.pedestrians[step, k, 0]))
    return positions


def _empty(path: Path, message: str) -> Path:
    figure = Figure(figsize=(5.0, 2.0))
    figure.text(0.5, 0.5, message, ha="center", va="center")
    return save_figure(figure, path)


def _trajectory_grid(
    result: EvaluationResult,
    path: Path,
    panels: list[tuple[str, Draw, Backdrop | None]],
    extra_legend: list[Artist],
) -> Path:
    """One column per plotted run, one row per panel; a cross marks where a collision ended it."""
    indices = plotted_runs(result)
    if not indices:
        return _empty(path, "no trajectories kept (trajectory_runs = 0)")
    figure = Figure(figsize=(4.2 * len(indices), 2.8 * len(panels) + 1.0), layout="constrained")
    grid = figure.subplots(len(panels), len(indices), squeeze=False, sharex="col")
    colours = _colours(result)
    for column, index in enumerate(indices):
        reference = _reference(result, index).trajectory
        assert reference is not None
        for row, (label, draw, backdrop) in enumerate(panels):
            axes = grid[row][column]
            if backdrop is not None:
                backdrop(axes, reference)
            for name in result.controllers:
                run = kept_run(result, name, index)
                if run is None or run.trajectory is None:
                    continue
                draw(axes, run.trajectory, name, colours[name])
                if run.collided:
                    line = axes.get_lines()[-1]
                    axes.plot(line.get_xdata()[-1:], line.get_ydata()[-1:], "x",
                              color=colours[name], markersize=9)
            axes.set_ylabel(label)
            axes.grid(alpha=0.3)
        grid[0][column].set_title(_run_title(result, index), fontsize="medium")
        grid[-1][column].set_xlabel("t [s]")
    handles: list[Artist] = [Line2D([], [], color=colours[name], label=name)
                             for name in result.controllers]
    handles.append(Line2D([], [], linestyle="none", marker="x", color="0.3", markersize=8,
                          label="collision (end of run)"))
    handles += extra_legend
    figure.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4),
                  fontsize="small")
    return save_figure(figure, path)


def plot_trajectories(result: EvaluationResult, path: Path) -> Path:
    """Vehicle x(t) with the crossing marked, and pedestrian y(t) with the road shaded."""
    kerb = result.scenario.zones.road_half_width

    def crossing(axes: Axes, trajectory: Trajectory) -> None:
        for x in crossing_positions(trajectory, kerb + result.scenario.pedestrian.radius):
            axes.axhline(x, **CROSSING)

    def road(axes: Axes, trajectory: Trajectory) -> None:
        axes.axhspan(-kerb, kerb, color=ROAD, zorder=0)

    def vehicle_x(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 0], color=colour, label=name)

    def pedestrian_y(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        for k in range(trajectory.pedestrians.shape[1]):
            style = CONSTANT_SPEED_STYLE if _is_constant_speed(trajectory, k) else "-"
            axes.plot(trajectory.time, trajectory.pedestrians[:, k, 1], color=colour,
                      linestyle=style)

    legend: list[Artist] = [
        Line2D([], [], **CROSSING, label="crossing: pedestrian's x on stepping onto the road"),
        Patch(color=ROAD, label="road"),
    ]
    if result.setup.pedestrian_model == "mixed":
        legend += [Line2D([], [], color="0.3", label="SFM pedestrian"),
                   Line2D([], [], color="0.3", linestyle=CONSTANT_SPEED_STYLE,
                          label="constant-speed walker")]
    return _trajectory_grid(
        result, path,
        [("vehicle x [m]", vehicle_x, crossing), ("pedestrian y [m]", pedestrian_y, road)],
        legend,
    )


def plot_speed_profiles(result: EvaluationResult, path: Path) -> Path:
    """Vehicle speed and acceleration over time of the plotted runs, one column per run."""

    def speed(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 1], color=colour, label=name)

    def acceleration(axes: Axes, trajectory: Trajectory, name: str, colour: str) -> None:
        axes.plot(trajectory.time, trajectory.vehicle[:, 2], color=colour, label=name)

    return _trajectory_grid(
        result, path,
        [("vehicle speed [m/s]", speed, None), ("vehicle acceleration [m/s^2]", acceleration,
                                                 None)],
        [],
    )
