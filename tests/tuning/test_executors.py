"""The three executors give bit-identical tuning results for the same seed; bad executors are named."""

import json

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.tuning import tune
from flatpilot.tuning.executors import InProcessExecutor, check_executor_spec, map_chunks, open_executor


def _same(a, b):
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.median_costs, b.median_costs)
    np.testing.assert_array_equal(a.best_position, b.best_position)
    np.testing.assert_array_equal(a.validation.tuned_rmse, b.validation.tuned_rmse)


@pytest.fixture
def local_result(small_problem, tmp_path):
    return tune(small_problem, checkpoint=tmp_path / "local.json")


def test_process_pool_gives_the_same_bits(small_problem, local_result, tmp_path):
    result = tune(small_problem, executor="process", workers=2, checkpoint=tmp_path / "process.json")
    _same(local_result, result)
    local = json.loads((tmp_path / "local.json").read_text())
    assert json.loads((tmp_path / "process.json").read_text()) == local


def test_dask_local_cluster_gives_the_same_bits(small_problem, local_result):
    """A real LocalCluster of two workers, reached through its scheduler address."""
    distributed = pytest.importorskip("distributed", reason="the 'distributed' extra is not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address.replace("tcp://", "dask://")
        result = tune(small_problem, executor=address)
    _same(local_result, result)


def test_dask_client_used_as_given(small_problem, local_result):
    distributed = pytest.importorskip("distributed", reason="the 'distributed' extra is not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        result = tune(small_problem, executor=client)
        assert sum(client.nthreads().values()) == 2 and client.status == "running"     # not closed by tune
    _same(local_result, result)


def test_chunks_come_back_in_row_order():
    with open_executor("local") as pool:
        out = map_chunks(pool, lambda rows: rows[:, 0] * 10.0, np.arange(10.0).reshape(5, 2), chunks=3)
    np.testing.assert_array_equal(out, [0.0, 20.0, 40.0, 60.0, 80.0])


def test_in_process_executor_hands_exceptions_to_the_future():
    future = InProcessExecutor().submit(lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        future.result()


@pytest.mark.parametrize("spec", ["threads", "dask:/host:1", "dask://host", "dask://host:99999", 3])
def test_unknown_or_malformed_executor_named(spec):
    pytest.importorskip("distributed", reason="the 'distributed' extra is not installed")
    with pytest.raises(InvalidInput, match="executor"):
        check_executor_spec(spec)


def test_unreachable_scheduler_named_before_any_work():
    pytest.importorskip("distributed", reason="the 'distributed' extra is not installed")
    with pytest.raises(InvalidInput, match=r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1:9"):
        with open_executor("dask://127.0.0.1:9", connect_timeout=0.5):
            pass


def test_unreachable_scheduler_stops_tune_before_any_simulation(small_problem, monkeypatch):
    pytest.importorskip("distributed", reason="the 'distributed' extra is not installed")
    monkeypatch.setattr("flatpilot.tuning.executors.CONNECT_TIMEOUT", 0.5)
    monkeypatch.setattr("flatpilot.tuning.evaluate.SwarmEvaluator.simulate", _no_simulation)
    with pytest.raises(InvalidInput, match="cannot reach"):
        tune(small_problem, executor="dask://127.0.0.1:9")


def _no_simulation(*args, **kwargs):
    raise AssertionError("simulated before the executor was checked")
