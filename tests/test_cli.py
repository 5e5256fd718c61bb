"""The command line: registered circuits, one-line errors with non-zero exit codes."""
from __future__ import annotations

import subprocess
import sys

import numpy as np


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hydronet.cli", *args], capture_output=True, text=True)


def test_list_report_and_simulate_writes_csv_and_plot(tmp_path):
    out = run("list")
    assert out.returncode == 0 and "demo_pump_volume" in out.stdout
    rep = run("report", "demo_pump_volume")
    assert rep.returncode == 0 and "states (1): vol.port.p" in rep.stdout
    csv, png = tmp_path / "d.csv", tmp_path / "d.png"
    sim = run("simulate", "demo_pump_volume", "--t-end", "0.02", "--set", "orifice.A=1e-6",
              "--csv", str(csv), "--plot", str(png))
    assert sim.returncode == 0, sim.stderr
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape[1] == 4 and data[-1, 0] == 0.02
    assert png.stat().st_size > 5000


def test_bad_input_exits_nonzero_with_one_line():
    for args, needle in ((("simulate", "nope"), "no circuit named 'nope'"),
                         (("simulate", "demo_pump_volume", "--set", "orifice.AA=1"), "did you mean: orifice.A"),
                         (("simulate", "demo_pump_volume", "--set", "orifice.A"), "must look like path=value"),
                         (("simulate", "demo_pump_volume", "--set", "orifice.A=-1"), "orifice.A: must be > 0")):
        res = run(*args)
        assert res.returncode == 2, (args, res.stderr)
        assert needle in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
