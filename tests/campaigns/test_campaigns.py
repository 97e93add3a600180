"""Campaigns: reproducible runs, the same bits on every executor and chunking, checkpoints,
honest statistics, and bad campaign files refused before any flight."""

import json

import numpy as np
import pytest
from scipy import stats

from flatpilot.campaigns.distributions import parse_distribution
from flatpilot.campaigns.runner import METRICS, fly_runs, prepare_campaign, replay_run, run_campaign
from flatpilot.campaigns.spec import VARIABLES, CampaignSpec, load_campaign, parse_campaign, run_parameters, run_table
from flatpilot.campaigns.statistics import failure_modes, wilson_interval
from flatpilot.errors import FileFormatError, InvalidInput

from campaign_support import HOP as SCENARIO



@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "hop.toml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture(scope="module")
def spec(scenario_file):
    return parse_campaign(f"""
[sweep]
scenario = "{scenario_file}"
runs = 12
seed = 5
keep_worst = 2
[sweep.vary]
wind_speed = {{ uniform = [0.0, 3.0] }}
wind_heading = {{ uniform = [0.0, 6.283185] }}
gust_std = {{ uniform = [0.0, 0.3] }}
mass_scale = {{ normal = [1.0, 0.05] }}
position_noise = {{ uniform = [0.0, 0.003] }}
start_offset = {{ normal = [0.0, 0.02] }}
""", "campaign.toml")


@pytest.fixture(scope="module")
def plan(spec):
    return prepare_campaign(spec)


@pytest.fixture(scope="module")
def local(spec, plan):
    return run_campaign(spec, plan=plan, chunk=12, batch=12)


# ---- statistics ------------------------------------------------------------------------------------
@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (81, 100), (999, 1000)])
def test_wilson_bounds_solve_the_score_equation(k, n):
    """Each bound p solves (p - k/n)^2 = z^2 p (1 - p) / n (or is 0 or 1), and brackets k/n."""
    z = stats.norm.ppf(0.975)
    low, high = wilson_interval(k, n)
    assert low <= k / n <= high
    for p in (low, high):
        if 0 < p < 1:
            assert (p - k / n) ** 2 == pytest.approx(z * z * p * (1 - p) / n, rel=1e-9)


def test_wilson_covers_95_percent():
    rng = np.random.default_rng(0)
    n, p = 60, 0.2
    k = rng.binomial(n, p, 4000)
    covered = [lo <= p <= hi for lo, hi in (wilson_interval(int(x), n) for x in k)]
    assert 0.93 <= np.mean(covered) <= 0.98


# ---- distributions and runs ------------------------------------------------------------------------
def test_quantiles_match_scipy():
    u = np.linspace(0.01, 0.99, 50)
    normal = parse_distribution("t", "x", {"normal": [1.0, 0.2]})
    np.testing.assert_allclose(normal.quantile(u), stats.norm.ppf(u, 1.0, 0.2), rtol=1e-12)
    lognormal = parse_distribution("t", "x", {"lognormal": [-1.0, 0.5]})
    np.testing.assert_allclose(lognormal.quantile(u), stats.lognorm.ppf(u, 0.5, scale=np.exp(-1.0)), rtol=1e-10)
    choice = parse_distribution("t", "x", {"choice": [1.0, 2.0, 4.0]})
    assert set(choice.quantile(u).tolist()) == {1.0, 2.0, 4.0}


def test_runs_are_a_function_of_seed_and_index(spec):
    table = run_table(spec, np.arange(spec.runs))
    for i in (0, 7, 11):
        row = run_parameters(spec, i)
        for name in VARIABLES:
            assert row[name] == table[name][i]
    again = run_table(spec.replace(runs=5000), [4321])
    assert run_table(spec.replace(runs=5000), np.arange(4300, 4330))["wind_speed"][21] == again["wind_speed"][0]
    more = spec.replace(vary={**spec.vary, "gain_scale": parse_distribution("t", "gain_scale", {"uniform": [0.9, 1.1]})})
    np.testing.assert_array_equal(run_table(more, np.arange(12))["wind_speed"], table["wind_speed"])
    assert stats.kstest(run_table(spec.replace(runs=3000), np.arange(3000))["wind_speed"] / 3.0, "uniform").pvalue > 1e-3


# ---- flights -------------------------------------------------------------------------------------
def test_same_bits_in_any_chunking(spec, plan, local):
    other = run_campaign(spec, plan=plan, chunk=5, batch=3)
    np.testing.assert_array_equal(other.metrics, local.metrics)
    np.testing.assert_array_equal(fly_runs(plan, [7, 2]), local.metrics[[7, 2]])


def test_dask_local_cluster_gives_the_same_bits(spec, plan, local):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address.replace("tcp://", "dask://")
        remote = run_campaign(spec, plan=plan, executor=address, chunk=6, batch=6)
    np.testing.assert_array_equal(remote.metrics, local.metrics)


def test_replay_equals_the_campaign_run(plan, local):
    flight = replay_run(plan, 4)
    assert float(flight.status) == local.column("status")[4] or int(flight.status) == int(local.column("status")[4])
    assert flight.time[-1] == pytest.approx(local.column("end_time")[4])
    assert np.linalg.norm(flight.positions[-1] - plan.target) == local.column("goal_error")[4]


def test_checkpoint_resumes_only_what_is_missing(spec, plan, local, tmp_path):
    path = tmp_path / "checkpoint.json"
    run_campaign(spec, plan=plan, chunk=4, batch=4, checkpoint=path)
    data = json.loads(path.read_text())
    assert sorted(data["chunks"]) == ["0", "4", "8"]
    del data["chunks"]["8"]
    path.write_text(json.dumps(data))
    calls = []

    from concurrent.futures import Executor

    from flatpilot.tuning.executors import InProcessExecutor

    class CountingExecutor(Executor):
        def submit(self, fn, /, *args, **kwargs):
            calls.append(args[1].tolist())
            return InProcessExecutor().submit(fn, *args, **kwargs)

    resumed = run_campaign(spec, plan=plan, chunk=4, batch=4, checkpoint=path, executor=CountingExecutor())
    assert calls == [[8, 9, 10, 11]]
    np.testing.assert_array_equal(resumed.metrics, local.metrics)
    with pytest.raises(InvalidInput, match="another campaign"):
        run_campaign(spec.replace(seed=6), plan=plan, chunk=4, checkpoint=path)


def test_metrics_are_sane_and_failures_are_counted(spec, plan, local):
    assert local.metrics.shape == (12, len(METRICS))
    assert np.all(np.isfinite(local.metrics))
    assert np.all(local.column("min_clearance") > 0)
    storm = spec.replace(vary={"mass_scale": parse_distribution("t", "mass_scale", 1.8),     # barely hovers
                               "gain_scale": parse_distribution("t", "gain_scale", 0.1)}, runs=3)
    stormy = run_campaign(storm, plan=prepare_campaign(storm), chunk=3, batch=3)
    assert stormy.column("success").sum() == 0
    modes = failure_modes(stormy, plan.radius, plan.scenario.mission.landing_tolerance)
    assert modes["success"] == 0 and sum(modes.values()) == 3


# ---- bad campaigns ---------------------------------------------------------------------------------
@pytest.mark.parametrize("text, word", [
    ('[sweep]\nscenario = "rubble"\nruns = 0', "runs"),
    ('[sweep]\nscenario = "rubble"\nruns = -3', "runs"),
    ('[sweep]\nscenario = "rubble"\nseed = -1', "seed"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nwind_speed = { uniform = [2.0, 1.0] }', "wind_speed"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nmass_scale = { normal = [1.0, -0.1] }', "mass_scale"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nwind_speed = { normal = [1.0, 0.5] }', "wind_speed"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\ngust_std = { uniform = [-1.0, 1.0] }', "gust_std"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nmass_scale = 0.0', "mass_scale"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\ntemperature = 3.0', "temperature"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nwind_speed = { beta = [1, 2] }', "beta"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nwind_speed = { uniform = [1.0] }', "wind_speed"),
    ('[sweep]\nscenario = "rubble"\n[sweep.vary]\nwind_speed = { uniform = [0, inf] }', "wind_speed"),
    ('[sweep]\nscenario = "rubble"\nspeed = 3', "speed"),
    ('[sweep]\nruns = 3', "scenario"),
    ('[mission]\nstart = [0, 0, 1]', "sweep"),
    ('[sweep\n', "TOML"),
])
def test_bad_campaign_files(text, word):
    with pytest.raises((InvalidInput, FileFormatError), match=word):
        parse_campaign(text, "bad.toml")


def test_missing_and_unreadable_campaign_files(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        load_campaign(tmp_path / "missing.toml")
    with pytest.raises(FileFormatError, match="directory"):
        load_campaign(tmp_path)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"[sweep]\nscenario = \"caf\xe9\"\n")
    with pytest.raises(FileFormatError, match="UTF-8"):
        load_campaign(latin)


def test_a_dask_address_that_does_not_answer(spec, plan):
    pytest.importorskip("distributed")
    with pytest.raises(InvalidInput, match="127.0.0.1:9"):
        run_campaign(spec, plan=plan, executor="dask://127.0.0.1:9")


def test_spec_round_trip(spec):
    again = CampaignSpec.from_dict(spec.to_dict(), "again")
    assert again.to_dict() == spec.to_dict()
