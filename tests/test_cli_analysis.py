"""``hydronet eig | sweep | bode`` through the command line (subprocess), against in-process results."""
from __future__ import annotations

import csv
import re
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

import hydronet as hn
from hydronet.analysis import linearize

PCV = ["pressure_control_valve", "--option", "solenoid=input"]
OP = ["--input", "valve.F_M=70", "--start", "valve.x=6e-4", "--start", "consumer.port.p=10e5"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hydronet.cli", *args], capture_output=True, text=True)


def pcv(**options):
    return hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input", **options))


def modes_at(system, **params):
    op = hn.steady_state(system, params=params or None, inputs={"valve.F_M": 70.0},
                         start={"valve.x": 6e-4, "consumer.port.p": 10e5})
    return op, linearize(system, op).eig()


def max_real_printed(stdout: str) -> float:
    return float(re.search(r"max Re\(lambda\) = (\S+) 1/s", stdout).group(1))


def test_eig_prints_operating_point_and_modes():
    out = run("eig", *PCV, *OP)
    assert out.returncode == 0, out.stderr
    op, modes = modes_at(pcv())
    assert max_real_printed(out.stdout) == pytest.approx(modes.max_real, rel=1e-5)
    assert modes.max_real < 0 and "asymptotically stable" in out.stdout
    # the dominant mode is the valve/consumer oscillation (~450 Hz), named by its states
    dom = re.search(r"dominant mode: .*\(([\d.]+) Hz, damping ([-\d.]+)\); states: (.*)", out.stdout)
    assert float(dom.group(1)) == pytest.approx(modes.dominant.frequency, rel=1e-3)
    assert 300 < float(dom.group(1)) < 600
    assert dom.group(3).split(", ")[0] == "consumer.port.p"
    p = float(re.search(r"consumer.port.p\s+(\S+) \[Pa\]", out.stdout).group(1))
    assert p == pytest.approx(op["consumer.port.p"], rel=1e-7)
    # options reach the factory: the circular notch with ideal edges is unstable there
    bad = run("eig", *PCV, "--option", "geometry=circular", "--option", "leakage=false", *OP)
    assert bad.returncode == 0, bad.stderr
    _, m_circ = modes_at(pcv(geometry="circular", leakage=False))
    assert max_real_printed(bad.stdout) == pytest.approx(m_circ.max_real, rel=1e-5) and m_circ.max_real > 0
    assert "UNSTABLE" in bad.stdout


def test_sweep_1d_boundary_matches_root_of_max_real():
    """Damping sweep of the circular notch: the refined boundary is where max Re = 0."""
    out = run("sweep", *PCV, "--option", "geometry=circular", "--option", "leakage=false", *OP,
              "--param", "valve.d=5:60:12", "--refine", "--workers", "0")
    assert out.returncode == 0, out.stderr
    d_cli = float(re.search(r"boundary \(max Re = 0\) at (\S+)", out.stdout).group(1))
    system = pcv(geometry="circular", leakage=False)
    d_ref = brentq(lambda d: modes_at(system, **{"valve.d": d})[1].max_real, 5.0, 60.0, xtol=1e-10)
    assert d_cli == pytest.approx(d_ref, rel=1e-5)
    rows = re.findall(r"^\s+([\d.]+)\s+(\S+)\s+\S+\s+\S+\s+(yes|no)$", out.stdout, re.M)
    assert len(rows) == 12
    assert all((float(d) > d_ref) == (s == "yes") for d, _, s in rows)


def test_sweep_2d_writes_map_csv_and_shows_progress(tmp_path):
    png, table = tmp_path / "map.png", tmp_path / "map.csv"
    out = run("sweep", *PCV, "--option", "leakage=false", *OP, "--set", "valve.d=5",
              "--param", "load.A=1e-8:3e-7:8:log", "--param", "supply.p=15e5:50e5:8",
              "--plot", str(png), "--csv", str(table), "--workers", "0")
    assert out.returncode == 0, out.stderr
    assert "64/64" in out.stderr                              # progress bar (tqdm) for a 64-point sweep
    assert png.stat().st_size > 5000
    with open(table) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 64
    mr = np.array([float(r["max_real"]) for r in rows])
    assert all(int(r["stable"]) == (m < 0) for r, m in zip(rows, mr))
    # the triangular notch at 5 N s/m: stable at low supply pressure, unstable at high
    share = float(re.search(r"stable share: ([\d.]+) %", out.stdout).group(1))
    assert share == pytest.approx(100 * np.mean(mr < 0), abs=0.05) and 40 < share < 90
    sp = np.array([float(r["supply.p"]) for r in rows])
    assert np.all(mr[sp == sp.min()] < 0) and np.any(mr[sp == sp.max()] > 0)
    # the grid point values agree with a direct linearization
    r = rows[10]
    at = {"valve.d": 5.0, "load.A": float(r["load.A"]), "supply.p": float(r["supply.p"])}
    _, m = modes_at(pcv(leakage=False), **at)
    assert float(r["max_real"]) == pytest.approx(m.max_real, rel=1e-6)


def test_sweep_on_dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  protocol="tcp", host="127.0.0.1") as cluster:
        out = run("sweep", *PCV, *OP, "--param", "valve.d=5:40:6", "--dask", cluster.scheduler_address)
    assert out.returncode == 0, out.stderr
    assert "dask with 1 worker(s)" in out.stdout
    system = pcv()
    rows = re.findall(r"^\s+([\d.]+)\s+(\S+)\s+\S+\s+\S+\s+(yes|no)$", out.stdout, re.M)
    assert len(rows) == 6
    for d, mr, _ in rows:
        assert float(mr) == pytest.approx(modes_at(system, **{"valve.d": float(d)})[1].max_real, rel=1e-5)


def test_bode_static_gain_resonance_and_rolloff(tmp_path):
    table, png = tmp_path / "bode.csv", tmp_path / "bode.png"
    out = run("bode", *PCV, *OP, "--output", "consumer.port.p", "--fmin", "0.1", "--fmax", "1e5", "--n", "301",
              "--csv", str(table), "--plot", str(png))
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 5000
    data = np.loadtxt(table, delimiter=",", skiprows=1)
    f, mag, phase = data[:, 0], data[:, 1], data[:, 3]
    assert len(f) == 301 and f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(1e5)
    # static gain: the sensitivity dp/dF_M of the steady state (central difference), ~1/A_F
    system = pcv()
    start = {"valve.x": 6e-4, "consumer.port.p": 10e5}
    p = [hn.steady_state(system, inputs={"valve.F_M": F}, start=start)["consumer.port.p"] for F in (69.9, 70.1)]
    static = (p[1] - p[0]) / 0.2
    assert mag[0] == pytest.approx(static, rel=1e-4)
    assert 0.9 / 5e-5 < static < 1.0 / 5e-5 and abs(phase[0]) < 0.1
    # resonance at the valve/consumer mode, then -40 dB/decade (force -> acceleration -> v -> p)
    _, modes = modes_at(system)
    k = int(np.argmax(mag))
    assert f[k] == pytest.approx(modes.dominant.natural_frequency, rel=0.15)
    slope = np.log10(mag[-1] / mag[-31]) / np.log10(f[-1] / f[-31])
    assert slope == pytest.approx(-2.0, abs=0.05)
    assert phase[-1] == pytest.approx(-180.0, abs=5.0)


@pytest.mark.parametrize("args, needle", [
    (("eig", "no_such_circuit"), "no circuit named 'no_such_circuit'"),
    (("eig", "pressure_control_valve", "--option", "geometry=hexagonal"), "geometry must be one of"),
    (("eig", "pressure_control_valve", "--option", "Vol=1"), "unknown setting 'Vol'"),
    (("eig", "pressure_control_valve", "--option", "geometry"), "must look like key=value"),
    (("sweep", "pressure_control_valve", "--param", "valve.d=1:2"), "must look like path=start:stop:n"),
    (("sweep", "pressure_control_valve", "--param", "valve.dd=1:2:3"), "did you mean: valve.d"),
    (("sweep", "pressure_control_valve"), "give at least one --param"),
    (("sweep", "pressure_control_valve", "--param", "valve.d=-1:2:3:log"), "needs start > 0"),
    (("bode", *PCV, "--input", "valve.F_M=70", "--output", "consumer.port.p", "--fmin", "0"),
     "need 0 < --fmin < --fmax"),
    (("bode", *PCV, "--input", "valve.F_X", "--output", "consumer.port.p"),
     "neither an external input nor a parameter"),
    (("bode", *PCV, "--input", "valve.F_M=70"), "give the output path"),
])
def test_bad_input_exits_nonzero_with_one_line(args, needle):
    res = run(*args)
    assert res.returncode == 2, (args, res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def test_sweep_transient_table_csv_and_errors(tmp_path):
    out = run("sweep", "pressure_control_valve", "--transient", "--param", "valve.d=-1:20:2", "--t-end", "0.02",
              "--metric", "max:consumer.port.p", "--csv", str(tmp_path / "e.csv"), "--workers", "0")
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "e.csv")))
    assert [r["ok"] for r in rows] == ["0", "1"] and "valve.d" in rows[0]["error"]
    ref = hn.simulate(hn.compile(hn.circuits.get("pressure_control_valve")), 0.02, params={"valve.d": 20.0},
                      n_points=1201)
    assert float(rows[1]["max:consumer.port.p"]) == pytest.approx(ref["consumer.port.p"].max(), rel=1e-9)
    bad = run("sweep", "pressure_control_valve", "--transient", "--param", "valve.d=1:2:2", "--metric", "peak:x")
    assert bad.returncode == 2 and "unknown kind 'peak'" in bad.stderr
    assert run("sweep", "pressure_control_valve", "--param", "valve.d=1:2:2", "--metric", "max:valve.x").returncode == 2
