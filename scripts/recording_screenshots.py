"""Regenerate the README's screenshots of the Rerun viewer (docs/rerun-*.png).

Records `negotiation run --scenario paper-sfm --seed 20 --vehicle explicit-mpc` (the
pedestrian starts in the safe zone, negotiates in the near zone, the vehicle passes), opens
it in the real viewer (on Xvfb if there is no display) and saves the default layout at three
moments, quantised to 256 colours to keep the files small.

    .venv/bin/python scripts/recording_screenshots.py
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from PIL import Image

from negotiation.apps.viewer import screenshots, virtual_display
from negotiation.env import SharedSpaceEnv
from negotiation.recording import Recorder
from negotiation.rollout import build_agents, run_episode

DOCS = Path(__file__).resolve().parent.parent / "docs"
SEED = 20
MOMENTS = {"safe-zone": 0.4, "near-zone": 1.8, "passed": 2.7}  # [s] on the sim timeline


def main(argv: list[str] | None = None) -> None:
    """Record the run and save its three screenshots into docs/."""
    argparse.ArgumentParser(
        prog="scripts/recording_screenshots.py",
        description="Record paper-sfm seed 20 with the explicit MPC, open it in the real "
        "Rerun viewer (on Xvfb if there is no display) and overwrite the README's three "
        "screenshots in docs/ (safe zone 0.4 s, near zone 1.8 s, passed 2.7 s).",
    ).parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        recording = Path(folder) / "run.rrd"
        recorder = Recorder.to_file(recording)
        env = SharedSpaceEnv("paper-sfm", recorder=recorder)
        metrics = run_episode(env, build_agents(env, "explicit-mpc"), SEED)
        recorder.close()
        print(f"episode of {env.world.step} steps, J = {metrics.j_overall:.2f}")
        shots = [DOCS / f"rerun-{name}.png" for name in MOMENTS]
        with virtual_display():
            screenshots(recording, list(MOMENTS.values()), shots)
    for shot in shots:
        with Image.open(shot) as image:
            image.convert("RGB").quantize(256).save(shot, optimize=True)
        print(f"{shot}: {shot.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main()
