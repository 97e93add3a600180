"""tune(): better than the defaults on held-out flights, resumable bit for bit, bad input named up front."""

import dataclasses
import json

import numpy as np
import pytest

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.tuning import TuningProblem, load_checkpoint, load_gains, resume, tune
from flatpilot.tuning.executors import InProcessExecutor
from flatpilot.vehicles import preset


@pytest.mark.parametrize("controller", ["pd", "so3", "se3"])
def test_tuned_gains_beat_the_defaults_on_held_out_flights(controller):
    """Margin: at least 20 % lower mean position RMSE on 4 held-out flights, none of them worse.

    (Measured: 44 % for pd, 27 % for so3 and 30 % for se3 with 10 particles x 8 iterations on 3
    flights of 3 s at 200 Hz; the flights start 0.1 m, 0.1 m/s and 0.1 rad off their references.)
    """
    problem = TuningProblem(controller=controller, particles=10, iterations=8, scenario_count=3, flight_time=3.0,
                            dt=0.005, record_every=2, validation_count=4, seed=0)
    result = tune(problem)
    v = result.validation
    assert np.all(v.tuned_status == 0)
    assert v.improvement > 0.20
    assert np.all(v.tuned_rmse <= v.default_rmse * 1.02)
    assert result.best_cost < result.default_cost
    assert np.all(np.diff(result.history) <= 0)                       # best-so-far never rises


def test_default_cost_is_the_cost_of_the_default_gains(small_problem):
    result = tune(small_problem)
    direct = small_problem.evaluator()(result.default.gains_vector()[None])[0]
    assert result.default_cost == pytest.approx(direct, rel=1e-9)


class KilledAfter(InProcessExecutor):
    """Runs the evaluator for ``k`` swarms, then the evaluation raises ``error`` (a crash or Ctrl-C)."""

    def __init__(self, k, error=KeyboardInterrupt):
        self.left, self.error = k, error

    def submit(self, fn, /, *args, **kwargs):
        self.left -= 1
        return super().submit(fn if self.left >= 0 else self._fail, *args, **kwargs)

    def _fail(self, *args, **kwargs):
        raise self.error("evaluator killed")


@pytest.mark.parametrize("error", [KeyboardInterrupt, RuntimeError])
def test_kill_and_resume_gives_the_uninterrupted_result(small_problem, tmp_path, error):
    problem = dataclasses.replace(small_problem, iterations=5)
    whole = tune(problem)
    path = tmp_path / "run.json"
    with pytest.raises(error, match="evaluator killed"):
        tune(problem, executor=KilledAfter(2, error), checkpoint=path)
    assert load_checkpoint(path)[1].iteration == 2
    resumed = resume(path)
    np.testing.assert_array_equal(resumed.history, whole.history)
    np.testing.assert_array_equal(resumed.median_costs, whole.median_costs)
    np.testing.assert_array_equal(resumed.controller.gains_vector(), whole.controller.gains_vector())
    assert resumed.default_cost == whole.default_cost
    np.testing.assert_array_equal(resumed.validation.tuned_rmse, whole.validation.tuned_rmse)
    assert load_checkpoint(path)[1].iteration == 5


def test_resuming_a_finished_run_flies_no_more_iterations(small_problem, tmp_path):
    path = tmp_path / "run.json"
    first = tune(small_problem, checkpoint=path)
    again = resume(path, executor=KilledAfter(0))
    np.testing.assert_array_equal(first.best_position, again.best_position)


def test_results_written(small_problem, tmp_path):
    result = tune(small_problem)
    paths = result.write(tmp_path / "out")
    ctrl = load_gains(paths["gains"], preset("crazyflie"))
    np.testing.assert_array_equal(ctrl.gains_vector(), result.controller.gains_vector())
    rows = paths["convergence"].read_text().splitlines()
    assert rows[0] == "iteration,best_cost,median_cost" and len(rows) == 1 + small_problem.iterations
    assert float(rows[-1].split(",")[1]) == result.best_cost


@pytest.mark.parametrize("settings, message", [
    (dict(particles=0), "particles"),
    (dict(iterations=0), "iterations"),
    (dict(controller="pid"), "controller: expected one of pd, so3, se3"),
    (dict(gains=("kp_position", "k_i")), "unknown gain 'k_i'"),
    (dict(bounds={"kp_position": (5.0, 1.0)}), "low 5.0 >= high 1.0"),
    (dict(bounds={"kp_position": ([], [])}), "kp_position"),
    (dict(bounds={"kp_position": ("low", 2.0)}), "a number or a list"),
    (dict(bounds={"kp_position": (1.0,)}), r"expected \(low, high\)"),
    (dict(vehicle="blimp"), "vehicle"),
    (dict(scenario="nowhere"), "scenario"),
    (dict(dt=0.0), "dt"),
    (dict(colour="red"), "unknown setting 'colour'"),
])
def test_bad_input_named_before_any_simulation(settings, message, monkeypatch):
    monkeypatch.setattr("flatpilot.tuning.evaluate.SwarmEvaluator.simulate", _no_simulation)
    base = dict(particles=4, iterations=2, scenario_count=1, flight_time=1.0, dt=0.01)
    with pytest.raises(InvalidInput, match=message):
        tune(**{**base, **settings})


def test_bad_executor_named_before_any_simulation(monkeypatch):
    monkeypatch.setattr("flatpilot.tuning.evaluate.SwarmEvaluator.simulate", _no_simulation)
    with pytest.raises(InvalidInput, match="executor"):
        tune(particles=2, iterations=1, executor="gpu")


def _checkpoint_variants(good):
    data = json.loads(good)
    other_format = dict(data, format="something-else")
    short_swarm = json.loads(good)
    short_swarm["swarm"]["positions"] = short_swarm["swarm"]["positions"][:-1]
    wrong_bounds = json.loads(good)
    wrong_bounds["problem"]["spread"] = 9.0
    no_problem = {k: v for k, v in data.items() if k != "problem"}
    return {
        "truncated": (good[: len(good) // 2], "not JSON"),
        "format": (json.dumps(other_format), "not a tuning checkpoint"),
        "swarm": (json.dumps(short_swarm), "positions"),
        "bounds": (json.dumps(wrong_bounds), "bounds differ"),
        "problem": (json.dumps(no_problem), "problem"),
    }


@pytest.mark.parametrize("variant", ["truncated", "format", "swarm", "bounds", "problem"])
def test_corrupt_checkpoint_named(small_problem, tmp_path, variant):
    path = tmp_path / "run.json"
    tune(dataclasses.replace(small_problem, iterations=1), checkpoint=path)
    text, message = _checkpoint_variants(path.read_text())[variant]
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message):
        resume(path, executor=KilledAfter(0))


def test_missing_checkpoint_named(tmp_path):
    with pytest.raises(FileFormatError, match="cannot read checkpoint"):
        resume(tmp_path / "none.json")


def test_problem_and_settings_together_rejected(small_problem):
    with pytest.raises(InvalidInput, match="not both"):
        tune(small_problem, particles=3)


def _no_simulation(*args, **kwargs):
    raise AssertionError("simulated before the input was checked")


def test_problem_with_bounds_gains_and_decreasing_inertia_survives_the_checkpoint(small_problem, tmp_path):
    problem = dataclasses.replace(small_problem, controller="se3", gains=("k_x", "k_v"), iterations=4,
                                  bounds={"k_x": (0.05, 0.5)}, inertia=(0.9, 0.4))
    assert TuningProblem.from_dict(json.loads(json.dumps(problem.to_dict()))) == problem
    whole = tune(problem)
    path = tmp_path / "run.json"
    with pytest.raises(KeyboardInterrupt):
        tune(problem, executor=KilledAfter(1), checkpoint=path)
    resumed = resume(path)
    np.testing.assert_array_equal(resumed.best_position, whole.best_position)
    tuned = resumed.controller
    assert 0.05 <= tuned.k_x <= 0.5 and tuned.k_R == whole.default.k_R      # k_R was not tuned
