"""The ``cylinder_drive`` circuit: extend at Q/A_cap, retract at Q/A_rod while the relief valve is
closed, the closed centre holds the load, pressures bounded by the relief setting."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.cylinder_drive import CYLINDER_DRIVE_DEFAULTS, cylinder_drive, drive_metrics
from hydronet.errors import ParameterError

D = {k: d[0] for k, d in CYLINDER_DRIVE_DEFAULTS.items()}
A_CAP = math.pi * D["bore"] ** 2 / 4
A_ROD = math.pi * (D["bore"] ** 2 - D["rod"] ** 2) / 4
Q_PUMP = D["V_g"] * D["n"]
P_CRACK = D["p_relief"] + 1e5            # absolute, tank at 1 bar
P_FULL = P_CRACK + D["dp_relief"]


@pytest.fixture(scope="module")
def run():
    circuit = cylinder_drive()
    system = hn.compile(circuit)
    res = hn.simulate(system, circuit.metadata["t_end"], rtol=1e-8, atol=1e-10, n_points=2201)
    return system, res


def window(res, a: float, b: float) -> np.ndarray:
    """The middle half of the phase [a, b] (transients of the command ramps excluded)."""
    lo, hi = a + 0.25 * (b - a), a + 0.75 * (b - a)
    return (res.t >= lo) & (res.t <= hi)


def pump_leak(res, w: np.ndarray) -> float:
    """Mean laminar leakage of the pump over ``w``: C_leak*(p_out - p_in)/eta (defaults 1e-14, 0.01 Pa s)."""
    return float(np.mean(1e-14 * (res["line.port.p"][w] - 1e5) / 0.01))


def test_extend_speed_is_pump_flow_over_cap_area_with_the_relief_closed(run):
    _, res = run
    m = drive_metrics(res)
    w = window(res, D["t_extend"] + D["t_ramp"], D["t_stop"])
    assert np.max(res["relief.a.q"][w]) < 1e-4 * Q_PUMP               # relief closed
    assert m.extend_speed == pytest.approx(m.extend_expected, rel=1e-4)
    # the pump delivers V_g*n less its laminar leakage C_leak*dp/eta (1 % at the 13 bar of extending)
    assert m.extend_expected == pytest.approx((Q_PUMP - pump_leak(res, w)) / A_CAP, rel=1e-4)
    assert np.allclose(res["load.v"][w], Q_PUMP / A_CAP, rtol=0.015)
    # the valve is fully open: the supply-to-cap drop is the rating law dp_nom*(q/Q_nom)^2
    q_pa = res["valve.q_PA"][w]
    dp = res["line.port.p"][w] - res["cylinder.p_A"][w]
    assert np.allclose(dp, D["dp_nom"] * (q_pa / D["Q_nom"]) ** 2, rtol=1e-3)
    # the cap chamber takes what the valve delivers (continuity, the chamber pressure is steady)
    assert np.allclose(-res["valve.A.q"][w], A_CAP * res["load.v"][w], rtol=1e-4)


def test_retract_speed_is_pump_flow_over_rod_area_with_the_relief_closed(run):
    _, res = run
    m = drive_metrics(res)
    w = window(res, D["t_retract"] + D["t_ramp"], D["t_hold"])
    assert np.max(res["relief.a.q"][w]) < 1e-4 * Q_PUMP
    assert m.retract_speed == pytest.approx(m.retract_expected, rel=1e-4)
    assert m.retract_expected == pytest.approx((Q_PUMP - pump_leak(res, w)) / A_ROD, rel=1e-4)
    assert np.allclose(res["load.v"][w], -Q_PUMP / A_ROD, rtol=0.03)           # 2.7 % pump leakage at 33 bar
    # the cap side empties through A -> T at the area ratio times the pump flow
    assert np.allclose(res["valve.q_AT"][w], A_CAP / A_ROD * res["valve.q_PB"][w], rtol=1e-4)


@pytest.mark.parametrize("a, b", [(D["t_stop"], D["t_retract"]), (D["t_hold"], D["t_end"])])
def test_closed_centre_holds_the_position(run, a, b):
    _, res = run
    hold = (res.t >= a + 0.05) & (res.t <= b)            # 50 ms after the stop command: spool and ringing settled
    x = res["load.a.s"][hold]
    assert np.ptp(x) < 5e-6                              # < 5 um over the stop
    assert np.max(np.abs(res["load.v"][hold])) < 1e-4
    assert np.max(np.abs(res["valve.x"][hold])) < 0.05   # spool centred, inside its 10 % overlap
    # all the pump flow goes over the relief valve, at its setting
    assert np.allclose(res["relief.a.q"][hold], -res["pump.outlet.q"][hold], rtol=1e-3)
    p = res["line.port.p"][hold]
    assert np.all((p > P_CRACK) & (p < P_FULL))


def test_pressures_are_bounded_by_the_relief_setting_and_stay_above_vacuum(run):
    _, res = run
    for path in ("line.port.p", "cylinder.p_A", "cylinder.p_B"):
        p = res[path]
        assert np.max(p) < P_FULL, path
        assert np.min(p) > 0.5e5, path


def test_a_tighter_relief_setting_caps_the_supply_pressure():
    circuit = cylinder_drive(p_relief=50e5)
    res = hn.simulate(hn.compile(circuit), circuit.metadata["t_end"], n_points=1101)
    assert np.max(res["line.port.p"]) < 50e5 + 1e5 + D["dp_relief"]
    assert np.max(res["line.port.p"]) > 50e5 + 1e5


def test_operating_point_at_rest_has_the_pump_over_the_relief_valve(run):
    system, _ = run
    op = hn.steady_state(system)
    assert P_CRACK < op["line.port.p"] < P_FULL
    assert op["relief.a.q"] == pytest.approx(-op["pump.outlet.q"], rel=1e-9)
    assert op["load.v"] == pytest.approx(0.0, abs=1e-12)


def test_bad_settings_are_refused_naming_them():
    with pytest.raises(ParameterError, match="unknown setting 'bores'"):
        cylinder_drive(bores=0.05)
    with pytest.raises(ParameterError, match="t_stop"):
        cylinder_drive(t_stop=0.01)
