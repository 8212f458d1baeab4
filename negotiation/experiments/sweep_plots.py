"""The sweep's PNG plots: J per level and controller with its interval, and the paired gap.

Collided runs score about ``-collision_penalty`` and drag a point's mean down; the plots
show the means as they are and mark points with collisions with a red ring.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from negotiation.experiments.evaluation import paired_differences
from negotiation.experiments.plots import save_figure
from negotiation.experiments.sweep import SweepResult

COLOURS = {"rule-based": "tab:grey", "implicit-mpc": "tab:blue", "explicit-mpc": "tab:orange"}
FALLBACK_COLOURS = ("tab:green", "tab:purple", "tab:brown", "tab:pink")
DODGE = 0.015  # [share of the level range] horizontal offset between controllers' markers


def _colour(result: SweepResult, controller: str) -> str:
    others = [name for name in result.controllers if name not in COLOURS]
    if controller in COLOURS:
        return COLOURS[controller]
    return FALLBACK_COLOURS[others.index(controller) % len(FALLBACK_COLOURS)]


def _draw_knob(axes: Axes, result: SweepResult, name: str) -> None:
    points = result.of(name)
    values = np.array([point.value for point in points])
    span = float(np.ptp(values)) or 1.0
    for position, controller in enumerate(result.controllers):
        # dodge: the controllers' bars side by side instead of on top of each other
        shift = (position - 0.5 * (len(result.controllers) - 1)) * DODGE * span
        summaries = [point.result.summary(controller) for point in points]
        mean = np.array([s.j_mean for s in summaries])
        low = np.array([s.j_ci_low for s in summaries])
        high = np.array([s.j_ci_high for s in summaries])
        colour = _colour(result, controller)
        axes.errorbar(values + shift, mean, yerr=[mean - low, high - mean], color=colour,
                      marker="o", markersize=4, capsize=3, label=controller)
        collided = np.array([s.collisions > 0 for s in summaries])
        if collided.any():
            axes.scatter(values[collided] + shift, mean[collided], s=90, facecolors="none",
                         edgecolors="red", linewidths=1.2, zorder=3)
    base = [point.value for point in points if point.is_base]
    for value in base:
        axes.axvline(value, color="0.6", linestyle=":", linewidth=1.0)
    axes.set_xlabel(points[0].knob.label or name, fontsize=8)
    axes.set_ylabel("mean J_overall", fontsize=8)
    axes.tick_params(labelsize=7)
    axes.grid(alpha=0.3)


def _grid(count: int) -> tuple[Figure, list[Axes]]:
    columns = min(3, count)
    rows = math.ceil(count / columns)
    figure = Figure(figsize=(3.6 * columns, 2.9 * rows), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel().tolist()
    for extra in axes[count:]:
        extra.set_visible(False)
    return figure, axes[:count]


def plot_overview(result: SweepResult, path: Path) -> Path:
    """One panel per knob: mean J with its interval per controller over the levels."""
    figure, axes = _grid(len(result.knobs))
    for panel, item in zip(axes, result.knobs, strict=True):
        _draw_knob(panel, result, item.name)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"sweep on {result.scenario.name}: mean J, {result.config.confidence:.0%} "
                    f"interval, {result.config.runs} runs per point (red ring: collisions; "
                    "dotted: base)", fontsize=9)
    return save_figure(figure, path)


def plot_knob(result: SweepResult, name: str, path: Path) -> Path:
    """One knob's panel on its own."""
    figure = Figure(figsize=(4.5, 3.2), layout="constrained")
    axes = figure.subplots()
    _draw_knob(axes, result, name)
    axes.legend(fontsize=7)
    return save_figure(figure, path)


def plot_advantage(result: SweepResult, path: Path) -> Path:
    """Per knob the paired difference J(explicit) - J(implicit) with its interval."""
    figure, axes = _grid(len(result.knobs))
    for panel, item in zip(axes, result.knobs, strict=True):
        points = result.of(item.name)
        values, mean, low, high = [], [], [], []
        for point in points:
            pair = next(p for p in paired_differences(point.result)
                        if {p.first, p.second} == {"explicit-mpc", "implicit-mpc"})
            sign = 1.0 if pair.first == "explicit-mpc" else -1.0
            bounds = sorted((sign * pair.ci_low, sign * pair.ci_high))
            values.append(point.value)
            mean.append(sign * pair.mean)
            low.append(bounds[0])
            high.append(bounds[1])
        m = np.array(mean)
        panel.errorbar(values, m, yerr=[m - np.array(low), np.array(high) - m],
                       color="tab:orange", marker="o", markersize=4, capsize=3)
        panel.axhline(0.0, color="black", linewidth=0.8)
        for point in points:
            if point.is_base:
                panel.axvline(point.value, color="0.6", linestyle=":", linewidth=1.0)
        panel.set_xlabel(item.label or item.name, fontsize=8)
        panel.set_ylabel("J(explicit) − J(implicit)", fontsize=8)
        panel.tick_params(labelsize=7)
        panel.grid(alpha=0.3)
    figure.suptitle("explicit MPC's advantage over the implicit one: paired difference of J "
                    f"on the same episodes, {result.config.confidence:.0%} interval "
                    "(above 0: explicit better)", fontsize=9)
    return save_figure(figure, path)
