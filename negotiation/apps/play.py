"""Play the pedestrian yourself: a pygame window over the env, driven from the keyboard.

The person at the keyboard is an ordinary ``Agent`` (``KeyboardPedestrian``) to
which the app feeds the pressed keys; env, levels and recording are unchanged.
One frame is one env step of ``scenario.dt`` seconds, shown in real time
(``speed_factor`` scales it). Three parts:

- ``negotiation.apps.play_session``: the attempts, their history and saving (``run.rrd``,
  ``inputs.toml``, ``fig4.png`` per attempt); no pygame;
- ``negotiation.apps.play_view``: the picture of one frame;
- this module: the window, the loop and the keys (``PlayApp``, ``play``).

A test drives the app without a screen or sleeping: set ``SDL_VIDEODRIVER=dummy``,
build ``PlayApp(..., realtime=False)``, post key events and call
``app.handle_events(); app.tick()``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from negotiation.agents.keyboard import KeyboardPedestrian
from negotiation.apps.play_params import PlayParams, help_lines
from negotiation.apps.play_session import Attempt, PlaySession, SavedRun
from negotiation.apps.play_view import PlayFrame, PlayView
from negotiation.validation import require_positive

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
import pygame  # noqa: E402 -- after the banner switch

__all__ = ["PlayApp", "PlayParams", "SavedRun", "help_lines", "play"]


class PlayApp:
    """The play window: one env step per frame, keys to the keyboard pedestrian, HUD.

    Attributes:
        session: the attempts and their saving (``PlaySession``).
        view: draws each frame (``PlayView``).
        surface: the window's surface (screenshots: ``pygame.image.save``).
        paused: the simulation waits (P toggles).
        show_help: the key map is drawn over the view (H toggles).
        quit: the loop ends after this frame.

    """

    def __init__(
        self,
        controller: str,
        *,
        scenario: str = "crossing",
        seed: int = 0,
        out: str | Path | None = None,
        speed_factor: float = 1.0,
        max_seconds: float | None = None,
        params: PlayParams | None = None,
        realtime: bool = True,
        paused: bool = True,
    ) -> None:
        """Resolve the controller and scenario, open the window and start the first attempt.

        Args:
            controller: vehicle controller name, resolved by ``vehicle_factory``.
            scenario: registered scenario name; played with one pedestrian.
            seed: episode seed (the env and the agents as in ``run_episode``).
            out: folder of the saved run; default ``results/play/<timestamp>``.
            speed_factor: simulated seconds per wall-clock second [-].
            max_seconds: quit after this much app time, frames x ``dt / speed_factor``
                (wall-clock seconds in real time; pauses count) [s]; ``None``: no limit.
            params: keys, window and colours.
            realtime: pace frames with the pygame clock; ``False`` steps as fast as called.
            paused: each attempt starts paused (P starts it) so the player can get ready.

        Raises:
            ValueError: unknown controller or scenario, or bad speed factor / time limit.

        """
        require_positive("speed_factor", speed_factor, "-")
        if max_seconds is not None:
            require_positive("max_seconds", max_seconds, "s")
        self.params = params or PlayParams()
        self.session = PlaySession(controller, scenario=scenario, seed=seed, out=out,
                                   params=self.params)
        self.speed_factor = speed_factor
        self.max_seconds = max_seconds
        self.realtime = realtime
        self.start_paused = paused
        self.show_help = True
        self.quit = False
        self.app_time = 0.0  # [s] frames x frame period
        self.frame_period = self.session.scenario.dt / speed_factor  # [s]
        try:
            pygame.display.init()
            self.surface = pygame.display.set_mode(
                (self.params.window_width, self.params.window_height))
        except pygame.error:
            self.session.close()  # no window: leave no empty run folder behind
            raise
        pygame.display.set_caption(f"negotiation play — {scenario}, seed {seed}, {controller}")
        self.view = PlayView(self.surface, self.params)
        self.clock = pygame.time.Clock()
        self.paused = paused

    @property
    def attempt(self) -> Attempt:
        """The attempt being played."""
        return self.session.attempt

    @property
    def pedestrian(self) -> KeyboardPedestrian:
        """The keyboard pedestrian the keys drive."""
        return self.session.pedestrian

    @property
    def saved(self) -> list[SavedRun]:
        """Every attempt saved so far."""
        return self.session.saved

    def run(self) -> list[SavedRun]:
        """Loop until the player quits or ``max_seconds`` is reached; save and close."""
        try:
            while not self.quit:
                self.handle_events()
                self.tick()
        finally:
            self.close()
        return self.saved

    def handle_events(self) -> None:
        """Apply the queued window and key events: app keys here, the rest to the pedestrian."""
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.quit = True
            elif event.type == pygame.KEYDOWN:
                self.press(pygame.key.name(event.key))

    def press(self, key: str) -> None:
        """Act on one key, named as ``pygame.key.name`` spells it."""
        if key in ("escape", "q"):
            self.quit = True
        elif key == "p":
            self.paused = not self.paused
        elif key == "h":
            self.show_help = not self.show_help
        elif key == "r":
            self.restart()
        elif key == "f12":
            self.screenshot(self.attempt.folder / f"screenshot-{len(self.attempt.records):04d}.png")
        elif not self.attempt.over:
            self.pedestrian.press(key)

    def tick(self) -> None:
        """One frame: step the env unless paused or over, draw, count app time, pace."""
        if not self.paused and not self.attempt.over:
            self.session.step()
        self.draw()
        pygame.display.flip()
        self.app_time += self.frame_period
        if self.max_seconds is not None and self.app_time >= self.max_seconds - 1e-9:
            self.quit = True
        if self.realtime:
            self.clock.tick(1.0 / self.frame_period)

    def draw(self) -> None:
        """Draw the current frame into the window's surface."""
        self.view.draw(PlayFrame(session=self.session, speed_factor=self.speed_factor,
                                 paused=self.paused, show_help=self.show_help))

    def restart(self) -> None:
        """Save the attempt so far (if it has steps) and start a new one from the same seed."""
        self.session.restart()
        self.paused = self.start_paused

    def close(self) -> None:
        """Save the current attempt (if it has steps) and close the window."""
        self.session.close()
        pygame.display.quit()

    def screenshot(self, path: str | Path) -> Path:
        """Save the window's current frame as an image (format from the suffix)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pygame.image.save(self.surface, str(path))
        return path


def play(
    controller: str,
    *,
    scenario: str = "crossing",
    seed: int = 0,
    out: str | Path | None = None,
    speed_factor: float = 1.0,
    max_seconds: float | None = None,
) -> Sequence[SavedRun]:
    """Open the window, let the person play until they quit, return the saved attempts."""
    app = PlayApp(controller, scenario=scenario, seed=seed, out=out, speed_factor=speed_factor,
                  max_seconds=max_seconds)
    return app.run()
