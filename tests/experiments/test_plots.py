import numpy as np
import pytest

from negotiation.experiments.evaluation import EvaluationConfig, EvaluationResult
from negotiation.experiments.plots import (
    crossing_positions,
    interacts,
    j_distribution_figure,
    pedestrian_labels,
    plotted_runs,
)
from negotiation.experiments.results import RunResult, Trajectory, summarise
from negotiation.scenarios.setup import Setup, get_setup


@pytest.fixture(scope="module")
def mixed() -> Setup:
    return get_setup("paper-mixed")


def trajectory(pedestrian_y: np.ndarray, *, constant_speed: bool = False,
               intent: bool = True) -> Trajectory:
    """Vehicle from x = -12.5 at 6 m/s; one pedestrian at x = 0.5 walking along ``y``."""
    steps = pedestrian_y.size
    time = 0.1 * np.arange(steps, dtype=np.float64)
    vehicle = np.column_stack([-12.5 + 6.0 * time, np.full(steps, 6.0), np.zeros(steps)])
    pedestrians = np.zeros((steps, 1, 4))
    pedestrians[:, 0, 0] = 0.5
    pedestrians[:, 0, 1] = pedestrian_y
    return Trajectory(time=time, vehicle=vehicle, pedestrians=pedestrians,
                      constant_speed=np.array([constant_speed]),
                      crossing_intent=np.array([intent]))


WAITING = np.full(40, -2.2)  # at the kerb the whole time
CROSSING = np.linspace(-3.0, 3.0, 40)  # on the road at t = 1.3-2.6 s, the vehicle passes ~2.6 s
LATE = np.concatenate([np.full(35, -2.2), np.linspace(-2.2, 0.0, 5)])  # steps on after it passed


def run(index: int, j: float, kept: Trajectory | None, collided: bool = False) -> RunResult:
    times = np.full(10, 1e-3)
    return RunResult(controller="cruise", run=index, seed=100 + index, ttc_min=1.0,
                     total_time=4.0, max_abs_acceleration=1.0, min_clearance=0.5,
                     collided=collided, passed=not collided, truncated=False, j_overall=j,
                     fallbacks=0, act_time_mean=1e-3, act_time_p99=1e-3, step_times=times,
                     trajectory=kept)


def result_of(setup: Setup, runs: list[RunResult]) -> EvaluationResult:
    return EvaluationResult(setup=setup, controllers=("cruise",),
                            config=EvaluationConfig(runs=len(runs), progress=False),
                            runs=tuple(runs), summaries=(summarise("cruise", runs),),
                            wall_time=1.0)


def test_an_interaction_is_a_pedestrian_on_the_road_before_the_vehicle_passed(
    mixed: Setup,
) -> None:
    result = result_of(mixed, [run(0, -3.0, None)])
    assert interacts(result, trajectory(CROSSING))
    assert not interacts(result, trajectory(WAITING))
    assert not interacts(result, trajectory(LATE))


def test_plotted_runs_show_interactions_before_waiting_pedestrians(mixed: Setup) -> None:
    runs = [run(0, -3.0, trajectory(WAITING)), run(1, -3.0, trajectory(LATE)),
            run(2, -3.0, trajectory(CROSSING)), run(3, -3.0, trajectory(WAITING)),
            run(4, -3.0, trajectory(CROSSING, constant_speed=True)), run(5, -3.0, None)]
    result = result_of(mixed, runs)
    assert plotted_runs(result, count=2) == [2, 4]
    assert plotted_runs(result, count=3) == [0, 2, 4]  # then the others, by index


def test_plotted_runs_prefer_one_of_each_kind_of_pedestrian(mixed: Setup) -> None:
    runs = [run(0, -3.0, trajectory(CROSSING)), run(1, -3.0, trajectory(CROSSING)),
            run(2, -3.0, trajectory(CROSSING, constant_speed=True))]
    assert plotted_runs(result_of(mixed, runs), count=2) == [0, 2]


def test_labels_say_which_model_walked_and_its_intent(mixed: Setup) -> None:
    result = result_of(mixed, [run(0, -3.0, None)])
    assert pedestrian_labels(result, trajectory(CROSSING)) == ["SFM, means to cross"]
    assert pedestrian_labels(result, trajectory(CROSSING, constant_speed=True, intent=False)) == [
        "constant-speed walker, no crossing intent"]
    sfm = result_of(get_setup("paper-sfm"), [run(0, -3.0, None)])
    assert pedestrian_labels(sfm, trajectory(WAITING)) == ["social-force, means to cross"]


def test_the_crossing_is_where_the_pedestrian_steps_onto_the_road() -> None:
    walk = trajectory(CROSSING)
    walk.pedestrians[:, 0, 0] = np.linspace(0.0, 1.0, 40)  # drifting along x
    first_on_road = int(np.flatnonzero(np.abs(CROSSING) <= 1.77)[0])
    assert crossing_positions(walk, 1.77) == [pytest.approx(walk.pedestrians[first_on_road, 0, 0])]
    assert crossing_positions(trajectory(WAITING), 1.77) == [0.5]


def test_collisions_get_their_own_axis_and_every_marker_a_legend(mixed: Setup) -> None:
    runs = [run(i, -3.0 - 0.5 * i, None) for i in range(8)] + [run(8, -104.0, None, True)]
    figure = j_distribution_figure(result_of(mixed, runs))
    upper, lower = figure.axes
    assert upper.get_ylim()[0] > -10.0, "the collision squashes the distribution"
    assert lower.get_ylim()[0] < -104.0 < lower.get_ylim()[1]
    labels = [text.get_text() for legend in figure.legends for text in legend.get_texts()]
    assert labels == ["quartiles; whiskers 1.5 IQR", "median", "mean (collisions included)",
                      "one run", "one run with a collision"]
    assert "higher is better" in upper.get_ylabel()


def test_without_collisions_one_axis(mixed: Setup) -> None:
    figure = j_distribution_figure(result_of(mixed, [run(i, -3.0 - i, None) for i in range(5)]))
    assert len(figure.axes) == 1


@pytest.mark.parametrize("field", ["dpi", "plotted_runs"])
def test_bad_plot_params_are_rejected(field: str) -> None:
    from negotiation.experiments.plots import PlotParams

    with pytest.raises(ValueError, match=f"PlotParams.{field} must be an integer >= 1, got 0"):
        PlotParams(**{field: 0})
