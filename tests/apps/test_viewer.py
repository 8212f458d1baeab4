"""The real Rerun viewer opens a fresh recording and renders its default layout.

Needs a display (or Xvfb, which the test starts and stops) and a Vulkan driver (software:
Mesa's lavapipe); ``scripts/ci_viewer.sh`` installs both from Debian. In CI (``CI=true``) a
missing piece fails the test; elsewhere it skips.
"""

import os
import shutil
from pathlib import Path

import pytest

from negotiation.actions import VEHICLE
from negotiation.agents.simple import ConstantSpeedPedestrian, CruiseVehicle
from negotiation.apps.viewer import colour_share, lit_share, screenshots, virtual_display
from negotiation.env import SharedSpaceEnv
from negotiation.recording import Recorder
from negotiation.recording_layout import SAFE_COLOUR, vehicle_colour
from negotiation.rollout import run_episode

IN_CI = os.environ.get("CI", "").lower() == "true"
BACKGROUND = (13, 13, 13)  # the viewer's dark panel colour
SAFE_ON_BACKGROUND = (26, 87, 43)  # SAFE_COLOUR blended over the background, as rendered


def need(condition: bool, reason: str) -> None:
    if condition:
        return
    if IN_CI:
        pytest.fail(f"{reason} (CI=true: the viewer test must run)")
    pytest.skip(reason)


def test_viewer_renders_the_default_layout(tmp_path: Path) -> None:
    need(bool(os.environ.get("DISPLAY")) or shutil.which("Xvfb") is not None,
         "no DISPLAY and no Xvfb: run `bash scripts/ci_viewer.sh`")
    need(Path("/usr/share/vulkan/icd.d").is_dir(),
         "no Vulkan driver: run `bash scripts/ci_viewer.sh`")
    recording = tmp_path / "run.rrd"
    recorder = Recorder.to_file(recording)
    env = SharedSpaceEnv("crossing", n_pedestrians=2, recorder=recorder)
    agents = {VEHICLE: CruiseVehicle(env.scenario)}
    agents |= {name: ConstantSpeedPedestrian(env.scenario) for name in env.pedestrian_agents}
    run_episode(env, agents, seed=4)
    recorder.close()
    shot = tmp_path / "shot.png"
    with virtual_display():
        screenshots(recording, [1.0], [shot], wait_notices=False)  # raises on a viewer error
    assert shot.stat().st_size > 10_000
    assert lit_share(shot, threshold=BACKGROUND[0] + 5) > 0.2  # not a black or empty window
    assert SAFE_COLOUR[3] < 255  # translucent: its rendered colour is the blend below
    assert colour_share(shot, SAFE_ON_BACKGROUND) > 0.02  # the zones are drawn
    assert colour_share(shot, vehicle_colour(0)[:3]) > 0.0005  # and the vehicle
