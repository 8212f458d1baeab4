import numpy as np
import pytest

from negotiation.env import SharedSpaceEnv
from negotiation.render import RenderParams
from tests.conftest import cruise, walk


def colour_at(image: np.ndarray, params: RenderParams, x: float, y: float) -> tuple:
    row = int((params.y_max - y) * params.pixels_per_metre)
    column = int((x - params.x_min) * params.pixels_per_metre)
    return tuple(int(c) for c in image[row, column])


def test_rgb_array_draws_road_zones_vehicle_plan_and_pedestrian() -> None:
    env = SharedSpaceEnv("crossing-deterministic", render_mode="rgb_array")
    env.reset(seed=0)
    plan = np.column_stack((np.linspace(-10.0, 5.0, 30), np.full(30, 6.0)))
    env.step({"vehicle": cruise(0.0, plan=plan), "pedestrian_0": walk(vy=0.0)})
    image = env.render()
    p = env.render_params
    assert isinstance(image, np.ndarray)
    assert image.shape == (280, 640, 3) and image.dtype == np.uint8
    world = env.world
    assert colour_at(image, p, world.vehicle.x, 0.5) == p.vehicle
    assert colour_at(image, p, 10.0, 1.0) == p.road
    assert colour_at(image, p, 10.0, -2.5) == p.near_zone
    assert colour_at(image, p, 10.0, 5.0) == p.safe_zone
    x, y = world.positions[0]
    assert colour_at(image, p, x, y) == p.pedestrian_near  # at 3.5 m: the near zone
    assert colour_at(image, p, 5.0, 0.0) == p.plan  # the plan's last row


def test_emergency_brake_shows_a_red_rim() -> None:
    env = SharedSpaceEnv("crossing-deterministic", render_mode="rgb_array")
    env.reset(seed=0)
    env.step({"vehicle": cruise(0.0, emergency_brake=1), "pedestrian_0": walk()})
    image = env.render()
    assert isinstance(image, np.ndarray)
    p = env.render_params
    v = env.scenario.vehicle
    assert colour_at(image, p, env.world.vehicle.x, v.half_width - 0.02) == p.emergency
    assert colour_at(image, p, env.world.vehicle.x, 0.3) == p.vehicle


def test_human_mode_shows_a_window_and_returns_none(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = SharedSpaceEnv(render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    env.close()


def test_render_without_mode_returns_none() -> None:
    env = SharedSpaceEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render\\(\\) was called without a render_mode"):
        assert env.render() is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"pixels_per_metre": 0.0}, r"RenderParams.pixels_per_metre must be a finite number > 0"),
        ({"x_min": 5.0, "x_max": 5.0}, "RenderParams.x_min must be below RenderParams.x_max"),
        ({"road": (0, 0, 300)}, r"RenderParams.road must be an RGB triple in 0..255"),
    ],
)
def test_bad_render_params_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RenderParams(**kwargs)


def test_metadata_lists_the_render_modes_and_the_frame_rate() -> None:
    env = SharedSpaceEnv()
    assert env.metadata["render_modes"] == ["human", "rgb_array"]
    assert env.metadata["render_fps"] == pytest.approx(10.0)  # one frame per step of 0.1 s
