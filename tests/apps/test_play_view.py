"""The play view draws a frame onto any surface: no window, no event loop."""

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from negotiation.apps.play_params import PlayParams
from negotiation.apps.play_session import PlaySession

pygame = pytest.importorskip("pygame")
play_view = pytest.importorskip("negotiation.apps.play_view")

CONTROLLER = "tests.apps.test_play:BrakingVehicle"


def colours(surface: Any, top: int = 0, bottom: int | None = None) -> int:
    pixels = pygame.surfarray.array3d(surface)[:, top:bottom].reshape(-1, 3)
    return int(np.unique(pixels, axis=0).shape[0])


def test_a_frame_is_drawn_onto_an_offscreen_surface(tmp_path: Path) -> None:
    params = PlayParams()
    session = PlaySession(CONTROLLER, out=tmp_path / "run", params=params)
    for key in ("8", "up", "up"):
        session.pedestrian.press(key)
    for _ in range(10):
        session.step()
    surface = pygame.Surface((params.window_width, params.window_height))
    view = play_view.PlayView(surface, params)
    view.draw(play_view.PlayFrame(session=session, speed_factor=1.0, paused=False,
                                  show_help=False))
    assert colours(surface) > 50, "the view and the HUD have many colours"
    assert colours(surface, top=params.world_height) > 10, "the heads-up display has text"
    plain = pygame.surfarray.array3d(surface).copy()
    view.draw(play_view.PlayFrame(session=session, speed_factor=1.0, paused=True,
                                  show_help=True))
    assert not np.array_equal(pygame.surfarray.array3d(surface), plain), (
        "the help and the pause banner change the picture")
    session.close()


def test_to_screen_centres_the_view() -> None:
    params = PlayParams(window_width=800, window_height=600, world_height=400,
                        pixels_per_metre=10.0, view_centre_x=-2.0)
    view = play_view.PlayView(pygame.Surface((800, 600)), params)
    assert view.to_screen(-2.0, 0.0) == (400, 200)
    assert view.to_screen(0.0, 1.0) == (420, 190)
