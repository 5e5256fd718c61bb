"""``hydronet identify``: a batch fit from a measurement CSV, through the handler and the parser."""
from __future__ import annotations

import argparse

import numpy as np
import pytest

import hydronet as hn
from hydronet.errors import ParameterError, UnknownPathError
from hydronet.estimation.cli import add_parser, identify, read_measurements

A_TRUE = 2e-6          # orifice area of the registered demo circuit [m^2]


def _args(argv):
    ap = argparse.ArgumentParser(prog="hydronet")
    add_parser(ap.add_subparsers(dest="command", required=True))
    return ap.parse_args(argv)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """Noisy pressure of demo_pump_volume with the orifice area A_TRUE, as a CSV with one gap."""
    system = hn.compile(hn.circuits.get("demo_pump_volume"))
    t = np.linspace(0.0, 0.02, 81)
    p = hn.simulate(system, 0.02, t_eval=t, params={"orifice.A": A_TRUE})["vol.port.p"]
    y = p + 0.05e5 * np.random.default_rng(4).standard_normal(len(t))
    path = tmp_path_factory.mktemp("identify") / "meas.csv"
    lines = ["time,vol.port.p"] + [f"{float(a)!r},{'' if k == 7 else repr(float(b))}" for k, (a, b) in enumerate(zip(t, y))]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_identify_fits_the_orifice_area(data, tmp_path, capsys):
    out_csv = tmp_path / "fit.csv"
    args = _args(["identify", "demo_pump_volume", str(data), "--param", "orifice.A=1.4e-6",
                  "--sigma", "vol.port.p=5e3", "--csv", str(out_csv)])
    assert args.handler is identify and identify(args) == 0
    text = capsys.readouterr().out
    row = next(line for line in text.splitlines() if line.startswith("orifice.A"))
    guess, value, stderr = (float(x) for x in row.split()[1:4])
    assert guess == 1.4e-6 and abs(value - A_TRUE) < 3 * stderr and stderr < 0.05 * A_TRUE
    t, cols = read_measurements(out_csv)
    assert len(t) == 81 and np.isnan(cols["residual(vol.port.p)"][7])
    # the fitted pressure rises monotonically towards the balance of pump, orifice and leak
    assert np.all(np.diff(cols["fit(vol.port.p)"]) > 0)


def test_identify_refuses_bad_input(data, tmp_path):
    with pytest.raises(UnknownPathError, match="orifice.AA"):
        identify(_args(["identify", "demo_pump_volume", str(data), "--param", "orifice.AA"]))
    with pytest.raises(UnknownPathError, match="'vol.p' is not a column"):
        identify(_args(["identify", "demo_pump_volume", str(data), "--param", "orifice.A", "--output", "vol.p"]))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,vol.port.p\n0,1e5\n0.001,__import__('os')\n")
    with pytest.raises(ParameterError, match="line 3, column 'vol.port.p'"):
        identify(_args(["identify", "demo_pump_volume", str(bad), "--param", "orifice.A"]))
    back = tmp_path / "back.csv"
    back.write_text("t,vol.port.p\n0,1e5\n0.002,2e5\n0.001,3e5\n")
    with pytest.raises(ParameterError, match="not strictly increasing"):
        identify(_args(["identify", "demo_pump_volume", str(back), "--param", "orifice.A"]))
    with pytest.raises(SystemExit):
        _args(["identify", "demo_pump_volume", str(data)])          # --param is required


def test_identify_through_the_console_entry_point(data, capsys):
    """Importing hydronet.estimation.cli registers ``identify`` with hydronet.cli.main: a bad path
    exits with status 2 and one line naming it, a good run with 0."""
    from hydronet.cli import main
    assert main(["identify", "demo_pump_volume", str(data), "--param", "orifice.Aa"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hydronet identify: error:") and "orifice.Aa" in err and "\n" not in err
    assert main(["identify", "demo_pump_volume", str(data), "--param", "orifice.A=3e-6", "--max-nfev", "20"]) == 0
    assert "orifice.A" in capsys.readouterr().out
