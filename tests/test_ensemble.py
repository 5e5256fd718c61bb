"""Transient ensembles (hydronet.simulate_many): classification, per-case failures, identical backends."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hydronet as hn
from hydronet.ensemble import CaseError, parse_metric

T_END = 0.03
KEEP = ["consumer.port.p", "valve.x"]


@pytest.fixture(scope="module")
def pcv():
    return hn.compile(hn.circuits.get("pressure_control_valve"))


def scattered(n: int, seed: int = 7) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [{"load.A": 3e-7 * (1 + 0.05 * rng.uniform(-1, 1)), "valve.d": 20.0 * (1 + 0.05 * rng.uniform(-1, 1))}
            for _ in range(n)]


def values(ens) -> list:
    return [None if r is None else r.values for r in ens.results]


def same(a, b) -> bool:
    return all((x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
               for x, y in zip(a, b))


def test_cases_match_single_simulations_and_failures_stay_per_case(pcv):
    cases = scattered(5)
    cases[2] = {"valve.d": -1.0}                 # out of range: an error of that case only
    cases[3] = {"valve.d": "soft"}               # not a number
    ens = hn.simulate_many(pcv, cases, T_END, workers=0, progress=False, n_points=61)
    assert ens.ok.tolist() == [True, True, False, False, True]
    assert isinstance(ens.errors[2], CaseError) and ens.errors[2].type == "ParameterError"
    assert "valve.d" in ens.errors[2].message and ens.results[2] is None
    assert "expected a number" in ens.errors[3].message
    assert isinstance(ens.errors[2].exception(), hn.errors.ParameterError)
    for i in (0, 1, 4):
        ref = hn.simulate(pcv, T_END, params=cases[i], n_points=61)
        assert np.array_equal(ens.results[i].values, ref.values)
    peaks = ens.metric("max:consumer.port.p")
    assert np.isnan(peaks[[2, 3]]).all()
    assert peaks[0] == pytest.approx(ens.results[0]["consumer.port.p"].max())


def test_paths_are_classified_and_unknown_ones_raise_before_any_run(pcv):
    base = hn.simulate(pcv, T_END, start={"valve.x": 1e-4, "consumer.port.p": 5e5}, n_points=31)
    ens = hn.simulate_many(pcv, [{"valve.x": 1e-4, "consumer.port.p": 5e5, "valve.d": 20.0}], T_END,
                           workers=0, progress=False, n_points=31)
    assert np.array_equal(ens.results[0].values, base.values)    # states went to start=, valve.d to params=
    with pytest.raises(hn.errors.ParameterError, match=r"'valve.dd'.*did you mean: valve.d"):
        hn.simulate_many(pcv, [{"valve.d": 20.0}, {"valve.dd": 1.0}], T_END, workers=0)
    with pytest.raises(hn.errors.ParameterError, match="computed variable"):
        hn.simulate_many(pcv, [{"valve.A.q": 0.0}], T_END, workers=0)
    with pytest.raises(hn.errors.ParameterError, match="unknown keyword 'n_point'"):
        hn.simulate_many(pcv, [{}], T_END, n_point=5)
    with pytest.raises(hn.errors.ParameterError, match="t_end"):
        hn.simulate_many(pcv, [{}], -1.0)


def test_dataframe_cases_keep_and_long_format(pcv):
    pd = pytest.importorskip("pandas")
    cases = pd.DataFrame(scattered(3))
    ens = hn.simulate_many(pcv, cases, T_END, workers=0, progress=False, n_points=21, keep=KEEP)
    assert ens.results[0].paths == KEEP and ens.results[0].states == KEEP
    df = ens.to_pandas()
    assert list(df.columns) == ["case", "t", "path", "value"] and len(df) == 3 * 2 * 21
    row = df[(df.case == 1) & (df.path == "valve.x")]
    assert np.array_equal(row.value.to_numpy(), ens.results[1]["valve.x"])
    table = ens.cases_frame()
    assert table.loc[2, "load.A"] == cases.loc[2, "load.A"] and table.ok.all()


def test_backends_are_bit_identical_and_progress_changes_nothing(pcv, capsys):
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster
    cases = scattered(12)
    cases[5] = {"valve.d": -3.0}
    kw = dict(n_points=41, keep=KEEP)
    serial = hn.simulate_many(pcv, cases, T_END, workers=0, threads=1, progress=False, **kw)
    threads = hn.simulate_many(pcv, cases, T_END, workers=0, threads=2, progress=True, **kw)
    procs = hn.simulate_many(pcv, cases, T_END, workers=2, progress=False, **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = hn.simulate_many(pcv, cases, T_END, client=client, progress=False, **kw)
    assert (serial.backend, threads.backend, procs.backend, dask.backend) == ("serial", "threads", "processes", "dask")
    assert "ensemble" in capsys.readouterr().err          # the bar was shown (12 >= 10 cases)
    for other in (threads, procs, dask):
        assert same(values(serial), values(other))
        assert [str(e) for e in other.errors] == [str(e) for e in serial.errors]


def test_workers_none_stays_in_process_for_short_ensembles(pcv):
    ens = hn.simulate_many(pcv, scattered(4), T_END, progress=False, n_points=11)
    assert ens.backend in ("serial", "threads") and ens.ok.all()


def test_solver_failure_is_recorded_not_raised(pcv):
    cases = [{"valve.d": 20.0}, {"valve.d": 20.0}]
    ens = hn.simulate_many(pcv, cases, T_END, workers=0, progress=False, n_points=11, solver="radau", max_step=-1.0)
    # a bad max_step fails every run inside simulate: recorded per case with its type
    assert not ens.ok.any() and all(e.type for e in ens.errors)


def test_metric_grammar():
    t = np.linspace(0, 1, 11)
    res = hn.Result(t, ["y"], (2 * t)[:, None], {"y": "m"}, ["y"], "test")
    assert parse_metric("max:y")(res) == 2.0 and parse_metric("final:y")(res) == 2.0
    assert parse_metric("mean:y")(res) == pytest.approx(1.0)
    assert parse_metric("at:y:0.25")(res) == pytest.approx(0.5)
    assert parse_metric("first_above:y:1.05")(res) == pytest.approx(0.525)
    assert parse_metric("time_above:y:1.0")(res) == pytest.approx(0.5, abs=0.06)
    assert np.isnan(parse_metric("first_above:y:5")(res))
    for bad, msg in [("maxx:y", "did you mean: max"), ("at:y", "at:PATH:NUMBER"), ("at:y:__import__", "not a number")]:
        with pytest.raises(ValueError, match=msg):
            parse_metric(bad)


def test_fan_plot_writes_png(pcv, tmp_path: Path):
    ens = hn.simulate_many(pcv, scattered(4), T_END, workers=0, progress=False, n_points=21)
    fig = ens.plot("consumer.port.p", file=tmp_path / "fan.png")
    assert (tmp_path / "fan.png").stat().st_size > 1000 and fig.axes[0].get_ylabel().endswith("[bar]")
    with pytest.raises(KeyError, match="did you mean"):
        ens.plot("consumer.port.pp")


def test_monte_carlo_example_runs_small(tmp_path: Path):
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "examples" / "monte_carlo_clutch.py"), "--n", "8",
                          "--workers", "0", "--out", str(tmp_path / "mc.png")], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "fill time" in out.stdout and (tmp_path / "mc.png").stat().st_size > 1000
