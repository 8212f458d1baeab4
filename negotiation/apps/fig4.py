"""A Fig. 4-style plot of one run, from the per-step history of the play app.

Four panels share the time axis: the pedestrian's velocity, its intention, the
vehicle's speed and acceleration; vertical lines mark the zone transitions.

Uses matplotlib's object API with the Agg canvas only (no ``pyplot``), so it
never touches the process-wide backend and works without a display.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from negotiation.zones import Zone

ZONE_LINE_COLOURS = {Zone.SAFE: "tab:green", Zone.NEAR: "tab:orange", Zone.ROAD: "tab:red"}
ZONE_LABELS = {Zone.SAFE: "safe zone", Zone.NEAR: "near zone", Zone.ROAD: "road"}


@dataclass(frozen=True, slots=True)
class Fig4Trace:
    """Per-step history of a run, one row per env step.

    Attributes:
        time: ``(K,)`` simulation time at the end of each step [s].
        pedestrian_velocity: ``(K, 2)`` velocity ``(vx, vy)`` the pedestrian walked with [m/s].
        intention: ``(K,)`` intention ``I_ped`` the pedestrian sent [-].
        vehicle_speed: ``(K,)`` vehicle speed at the end of each step [m/s].
        vehicle_acceleration: ``(K,)`` acceleration the vehicle applied [m/s^2].
        zones: ``(K,)`` pedestrian's zone at the end of each step (``Zone`` codes).
        initial_zone: the pedestrian's zone at time 0.
        initial_vehicle_speed: the vehicle's speed at time 0 [m/s].

    """

    time: NDArray[np.float64]
    pedestrian_velocity: NDArray[np.float64]
    intention: NDArray[np.float64]
    vehicle_speed: NDArray[np.float64]
    vehicle_acceleration: NDArray[np.float64]
    zones: NDArray[np.int64]
    initial_zone: int
    initial_vehicle_speed: float

    def __post_init__(self) -> None:
        k = self.time.shape[0]
        if k == 0:
            raise ValueError("a Fig. 4 trace needs at least one step")
        shapes = {
            "pedestrian_velocity": (self.pedestrian_velocity.shape, (k, 2)),
            "intention": (self.intention.shape, (k,)),
            "vehicle_speed": (self.vehicle_speed.shape, (k,)),
            "vehicle_acceleration": (self.vehicle_acceleration.shape, (k,)),
            "zones": (self.zones.shape, (k,)),
        }
        for name, (shape, wanted) in shapes.items():
            if shape != wanted:
                raise ValueError(f"Fig4Trace.{name} must have shape {wanted}, got {shape}")

    def zone_transitions(self) -> list[tuple[float, Zone]]:
        """``(time [s], zone entered)`` for every step at whose end the zone changed."""
        previous = np.concatenate(([self.initial_zone], self.zones[:-1]))
        changed = np.flatnonzero(self.zones != previous)
        return [(float(self.time[i]), Zone(int(self.zones[i]))) for i in changed]


def plot_fig4(trace: Fig4Trace, path: str | Path, title: str = "") -> Path:
    """Draw the run as four stacked panels sharing the time axis and save it as an image.

    Args:
        trace: the run's per-step history.
        path: image file to write (format from its suffix, e.g. ``.png``); folder must exist.
        title: figure title, e.g. scenario, seed and controller.

    Returns:
        ``path`` as a ``Path``.

    """
    path = Path(path)
    figure = Figure(figsize=(8.0, 8.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(4, 1, sharex=True)
    # a value sent during a step holds from its start: prepend time 0 and step "pre"
    t = np.concatenate(([0.0], trace.time))

    def held(values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate((values[:1], values))

    vx, vy = held(trace.pedestrian_velocity[:, 0]), held(trace.pedestrian_velocity[:, 1])
    speed = np.hypot(vx, vy)

    pedestrian, intention, vehicle_speed, vehicle_acceleration = axes
    pedestrian.step(t, speed, where="pre", label="speed |v|", color="tab:purple")
    pedestrian.step(t, vy, where="pre", label="v_y (across the road)", color="tab:blue",
                    linestyle="--")
    pedestrian.step(t, vx, where="pre", label="v_x (along the road)", color="tab:gray",
                    linestyle=":")
    pedestrian.set_ylabel("pedestrian\nvelocity [m/s]")
    pedestrian.legend(loc="best", fontsize="small")

    intention.step(t, held(trace.intention), where="pre", color="tab:olive")
    intention.set_ylim(-0.05, 1.05)
    intention.set_ylabel("intention\nI_ped [-]")

    speeds = np.concatenate(([trace.initial_vehicle_speed], trace.vehicle_speed))
    vehicle_speed.plot(t, speeds, color="tab:cyan")
    vehicle_speed.set_ylabel("vehicle\nspeed [m/s]")

    vehicle_acceleration.step(t, held(trace.vehicle_acceleration), where="pre", color="tab:brown")
    vehicle_acceleration.axhline(0.0, color="black", linewidth=0.5)
    vehicle_acceleration.set_ylabel("vehicle\nacceleration [m/s²]")
    vehicle_acceleration.set_xlabel("time [s]")

    transitions = trace.zone_transitions()
    for time, zone in transitions:
        for ax in axes:
            ax.axvline(time, color=ZONE_LINE_COLOURS[zone], linewidth=1.0, linestyle="-.")
        pedestrian.annotate(
            f"→ {ZONE_LABELS[zone]}", xy=(time, 1.0), xycoords=("data", "axes fraction"),
            xytext=(2, -2), textcoords="offset points", va="top", fontsize="small",
            color=ZONE_LINE_COLOURS[zone],
        )
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_xlim(0.0, max(float(t[-1]), 1e-3))
    figure.suptitle(title or "manual run (Fig. 4 style)")
    figure.savefig(path, dpi=100)
    return path
