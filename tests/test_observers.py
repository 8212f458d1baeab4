import subprocess
import sys
from typing import Any

from negotiation.env import SharedSpaceEnv
from negotiation.observers import StepObserver, StepRecord, StepRecorder
from negotiation.recording import Recorder
from negotiation.scenarios import Scenario
from tests.conftest import cruise, walk


class Log:
    """A step observer that notes every call, with its name."""

    def __init__(self, name: str, calls: list[str]) -> None:
        self.name = name
        self.calls = calls

    def on_reset(self, scenario: Scenario, world: Any) -> None:
        self.calls.append(f"{self.name} reset")

    def on_step(self, record: StepRecord) -> None:
        self.calls.append(f"{self.name} step {record.world.step}")


def test_observers_are_told_in_order() -> None:
    calls: list[str] = []
    env = SharedSpaceEnv("crossing-deterministic",
                         observers=[Log("a", calls), Log("b", calls)])
    env.reset(seed=0)
    env.step({"vehicle": cruise(), "pedestrian_0": walk()})
    assert calls == ["a reset", "b reset", "a step 1", "b step 1"]


def test_the_recorder_is_the_last_observer_and_can_be_swapped() -> None:
    first, _ = Recorder.in_memory()
    second, _ = Recorder.in_memory()
    log = Log("log", [])
    env = SharedSpaceEnv("crossing-deterministic", recorder=first, observers=[log])
    assert env.observers == (log, first)
    env.recorder = second
    assert env.recorder is second and env.observers == (log, second)
    env.recorder = None
    assert env.recorder is None and env.observers == (log,)


def test_the_recorder_is_a_step_recorder() -> None:
    recorder, _ = Recorder.in_memory()
    assert isinstance(recorder, StepObserver) and isinstance(recorder, StepRecorder)


def test_no_observer_means_no_record() -> None:
    env = SharedSpaceEnv("crossing-deterministic")
    assert env.observers == ()


def test_env_and_recording_import_each_other_no_more() -> None:
    for first, absent in (("negotiation.recording", "negotiation.env"),
                          ("negotiation.env", "negotiation.recording")):
        probe = f"import sys, {first}; print({absent!r} in sys.modules, 'rerun' in sys.modules)"
        printed = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                 check=True).stdout.split()
        assert printed[0] == "False", (first, absent)
        if first == "negotiation.env":
            assert printed[1] == "False"  # recording off: rerun is not even imported
