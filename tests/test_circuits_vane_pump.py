"""Translatory variable displacement vane pump, alone and with its passive regulator valve
(thesis chapters 5 and 6; reference sections 6 and 7): kinematics, forces, the Table 6.2 derived
values, stability of the operating point (Hopf crossing, limit cycles) and mass conservation."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hydronet as hn
from hydronet.analysis import detect_limit_cycle, follow_branch, linearize, stability_map
from hydronet.analysis.linearize import modes_of
from hydronet.circuits.vane_pump import (VANE_PUMP_DEFAULTS, VANE_PUMP_SYSTEM_DEFAULTS, cracking_pressure,
                                         damping_ratio, displacement, natural_frequency, regulated_start,
                                         ring_stroke_force, system_pressure)
from hydronet.components import ControlledPressureSource, PressureSource, Ramp, RegulatorValve, Tank
from hydronet.errors import ParameterError

D = {k: v[0] for k, v in VANE_PUMP_SYSTEM_DEFAULTS.items()}
GAMMA = 0.6 * math.sqrt(2.0 / 850.0)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def system():
    """The default vane pump system with a fixed load orifice (parameter ``load.A``)."""
    return hn.compile(hn.circuits.get("vane_pump_system", load="orifice"))


@pytest.fixture(scope="module")
def pump_alone():
    return hn.compile(hn.circuits.get("vane_pump", load="orifice"))


def outputs_at(system, state: dict, params: dict | None = None) -> dict:
    """All outputs of ``system`` at the given state values (others from the start values)."""
    x = system.x_start(params, state)
    y = np.array(system.f_out(0.0, x, system.z_guess(None), system.param_vector(params),
                              system.input_vector(None))).ravel()
    return {p: y[system.output_index(p)] for p in system.outputs}


def derivatives_at(system, state: dict, params: dict | None = None) -> dict:
    x = system.x_start(params, state)
    f = np.array(system.f_ode(0.0, x, system.z_guess(None), system.param_vector(params),
                              system.input_vector(None))).ravel()
    return dict(zip(system.states, f))


# --------------------------------------------------------------------------------------------
# kinematics and forces


def test_displacement_law_at_sample_points_and_its_many_vane_limit():
    # 4*b*R*e*z*sin(pi/z) with the default ring: 24.2 cm^3/rev at full eccentricity
    assert displacement(0.016, 0.035, 3.5e-3, 10) == pytest.approx(2.42269e-5, rel=1e-5)
    assert displacement(0.02, 0.03, 2e-3, 7) == pytest.approx(4 * 0.02 * 0.03 * 2e-3 * 7 * 0.433884, rel=1e-6)
    # z -> infinity: the continuous ring 2*pi*D*e*b, approached from below (sin(x) < x)
    assert displacement(0.016, 0.035, 3.5e-3, 1e6) == pytest.approx(2 * math.pi * 0.07 * 3.5e-3 * 0.016, rel=1e-9)
    assert displacement(0.016, 0.035, 3.5e-3, 10) < 2 * math.pi * 0.07 * 3.5e-3 * 0.016
    assert displacement(0.016, 0.035, 0.0, 10) == 0.0


def test_delivered_flow_is_linear_in_the_eccentricity_and_vanishes_at_zero_stroke(pump_alone):
    n, e_max = VANE_PUMP_DEFAULTS["n"][0], VANE_PUMP_DEFAULTS["e_max"][0]
    xs = np.linspace(0.0, e_max, 8)
    q = np.array([-outputs_at(pump_alone, {"ring.a.s": x, "line.port.p": 1e5})["pump.outlet.q"] for x in xs])
    e = e_max - xs
    slope, icpt = np.polyfit(e, q, 1)
    assert np.max(np.abs(q - (slope * e + icpt))) < 1e-12 * np.max(q)       # exactly linear
    assert slope == pytest.approx(n * 4 * 0.016 * 0.035 * 10 * math.sin(math.pi / 10), rel=1e-12)
    assert abs(icpt) < 1e-15                                                    # no flow at e = 0
    # full stroke at 2000 rpm: 48.4 l/min
    assert q[0] * 6e4 == pytest.approx(48.45, rel=1e-3)
    # pressure takes the laminar leakage C_leak*dp/eta off the geometric flow
    q30 = -outputs_at(pump_alone, {"ring.a.s": 0.0, "line.port.p": 31e5})["pump.outlet.q"]
    assert q[0] - q30 == pytest.approx(1e-13 * 30e5 / 0.01, rel=1e-9)


def test_ring_force_pushes_towards_smaller_eccentricity(pump_alone):
    b, R, delta, alpha = (VANE_PUMP_DEFAULTS[k][0] for k in ("b", "R", "delta", "alpha"))
    for p in (10e5, 25e5, 40e5):
        out = outputs_at(pump_alone, {"ring.a.s": 1e-3, "line.port.p": p})
        f_on_ring = -out["pump.flange.f"]                 # along +x_S = towards e = 0
        assert f_on_ring == pytest.approx(ring_stroke_force(p - 1e5, b, R, delta, alpha), rel=1e-12)
        assert f_on_ring > 0
    # the ring force equals the preload F_S0 at the compensation onset ~20 bar (how alpha was chosen)
    assert ring_stroke_force(20e5, b, R, delta, alpha) == pytest.approx(25.0, rel=0.01)
    # at 40 bar the ring force beats spring and preload at mid stroke: the ring accelerates to +x_S
    acc = derivatives_at(pump_alone, {"ring.a.s": 1.75e-3, "line.port.p": 41e5})["ring.v"]
    assert acc == pytest.approx((ring_stroke_force(40e5, b, R, delta, alpha) - 25.0 - 5000 * 1.75e-3) / 0.32,
                                rel=1e-9)
    assert acc > 0


def test_system_ring_force_balance_and_chamber_pressure_strokes_the_ring(system):
    """Eq. 7.2: A_S1*(p_S - p_T) - A_S2*(p_1 - p_T) + F_pump - F_S0 - k_S*x_S on 0.32 kg."""
    b, R, delta, alpha = D["b"], D["R"], D["delta"], D["alpha"]
    for pS, p1 in ((25e5, 34e5), (1e5, 34e5), (34e5, 34e5)):
        acc = derivatives_at(system, {"ring.a.s": 1e-3, "line.port.p": p1, "chamber.port.p": pS,
                                      "regulator.x": D["l_R"]})["ring.v"]
        force = (D["A_S1"] * (pS - 1e5) - D["A_S2"] * (p1 - 1e5) + ring_stroke_force(p1 - 1e5, b, R, delta, alpha)
                 - D["F_S0"] - D["k_S"] * 1e-3)
        assert acc == pytest.approx(force / D["m_PS"], rel=1e-9)
    # chamber drained: the line pressure on A_S2 pushes the ring to full eccentricity (-x_S)
    assert derivatives_at(system, {"ring.a.s": 1e-3, "line.port.p": 34e5, "chamber.port.p": 1e5})["ring.v"] < 0


# --------------------------------------------------------------------------------------------
# regulator: cracking pressure


def regulator_bench(p_source) -> hn.Circuit:
    c = hn.Circuit("regulator_bench")
    tank = c.add("tank", Tank(p=1e5))
    chamber = c.add("chamber", PressureSource(p=20e5))
    reg = c.add("regulator", RegulatorValve())
    c.add("line", p_source)
    c.connect(p_source.port, reg.P)
    c.connect(reg.A, chamber.port)
    c.connect(reg.T, tank.port)
    return c


def test_regulator_cracking_pressure_from_the_parameters_and_observed(system):
    p = dict(zip(system.parameters, system.p_default))
    assert p["regulator.F0"] / p["regulator.A_F"] == pytest.approx(5.8e5, rel=1e-12)
    assert cracking_pressure(D["F_R0"], D["A_R"]) == pytest.approx(5.8e5, rel=1e-12)
    # steady-state sweep of the line pressure: at rest on the stop below 5.8 bar, then x = (A_R*dp - F0)/k
    bench = hn.compile(regulator_bench(PressureSource(p=1e5)))
    dps = np.linspace(4e5, 8e5, 21)
    x = np.array([hn.steady_state(bench, params={"line.p": 1e5 + dp})["regulator.x"] for dp in dps])
    k_contact = D["m_R"] * (2 * math.pi * 2000.0) ** 2             # the rest stop's penalty stiffness
    below = dps <= 5.0e5                                              # penetration beyond the smoothing width
    assert np.all(x[below] <= 0)                                     # pressed into its rest stop ...
    assert np.allclose(-x[below], (D["F_R0"] - D["A_R"] * dps[below]) / k_contact, rtol=0.02)   # ... by the net force
    moving = dps > 5.9e5
    slope, icpt = np.polyfit(dps[moving], x[moving], 1)
    assert slope == pytest.approx(D["A_R"] / D["k_R"], rel=1e-6)
    assert -icpt / slope == pytest.approx(5.8e5, rel=1e-4)          # the onset: 5.8 bar
    # slow ramp 1 -> 11 bar in 2 s: the spool leaves its stop as the gauge pressure passes 5.8 bar
    source = ControlledPressureSource()
    ramp_c = regulator_bench(source)
    ramp = ramp_c.add("ramp", Ramp(offset=1e5, height=10e5, t0=0.0, duration=2.0))
    ramp_c.connect(ramp.y, source.u)
    res = hn.simulate(hn.compile(ramp_c), 2.0, n_points=20001, rtol=1e-8, atol=1e-10)
    i = int(np.argmax(res["regulator.x"] > 2e-6))
    p_leave = res["regulator.P.p"][i] - 1e5
    assert p_leave == pytest.approx(5.8e5 + 2e-6 * D["k_R"] / D["A_R"], abs=0.03e5)


# --------------------------------------------------------------------------------------------
# natural frequencies and damping ratios (Table 6.2 derived values)


def test_regulator_and_cam_ring_modes_closed_form_and_linearized(system):
    f_R, z_R = natural_frequency(D["m_R"], D["k_R"]), damping_ratio(D["m_R"], D["k_R"], D["d_R"])
    f_S, z_S = natural_frequency(D["m_PS"], D["k_S"]), damping_ratio(D["m_PS"], D["k_S"], D["d_PS"])
    assert f_R == pytest.approx(164.4, abs=0.1) and z_R == pytest.approx(0.645, abs=0.001)
    assert f_S == pytest.approx(19.89, abs=0.01) and z_S == pytest.approx(0.125, abs=1e-9)
    op = hn.steady_state(system, start=regulated_start())
    lm = linearize(system, op)
    assert lm.is_stable()
    # mechanical subsystems: their rows and columns of A (pressures frozen), modes named by their states
    for states, f, z in ((["regulator.x", "regulator.v"], f_R, z_R), (["ring.a.s", "ring.v"], f_S, z_S)):
        idx = [lm.states.index(s) for s in states]
        modes = modes_of(lm.A[np.ix_(idx, idx)], states, lm.x_nominal[idx])
        assert len(modes) == 1
        m = modes[0]
        assert m.natural_frequency == pytest.approx(f, rel=1e-9)
        assert m.damping == pytest.approx(z, rel=1e-9)
        assert set(m.states) == set(states)
    # coupled: the least damped slow mode is the cam ring on the line pressure, near 10 Hz at the
    # default load; the regulator mode (186 Hz) is stiffened by the line pressure feedback
    slow = [m for m in lm.eig() if m.oscillatory and m.frequency < 100]
    assert slow and slow[0].states[0] == "ring.a.s"
    assert "line.port.p" in slow[0].states
    reg_mode = [m for m in lm.eig() if "regulator.v" in m.states[:2]]
    assert reg_mode and reg_mode[0].natural_frequency > f_R


# --------------------------------------------------------------------------------------------
# stability of the operating point


LOADS = np.geomspace(5e-8, 1.4e-5, 16)          # 0.16 .. 44 l/min at ~33 bar


def test_operating_point_is_stable_for_warm_oil_over_system_pressure_and_load_flow(system):
    sm = stability_map(system, {"load.A": LOADS}, {"regulator.l_R": [0.0082, 0.0098, 0.0114]},
                       params={"fluid.eta": 0.01}, start=regulated_start(), workers=0, outputs=["load.a.q", "line.port.p"])
    assert sm.ok.all()
    assert sm.stable.all() and len(sm.crossings) == 0
    # the regulated pressure follows (F_R0 + k_R*l_R)/A_R within the overlap's spread
    # plus the spring force of the spool travel past the land centre to where the edge 1 -> S opens
    # (x_R - l_R just above the overlap u) wherever the pump is not saturated (ring off its stop)
    i_xs = sm.state_names.index("ring.a.s")
    for j, l_R in enumerate([0.0082, 0.0098, 0.0114]):
        regulating = sm.states[:, j, i_xs] > 1e-5
        assert regulating.sum() >= 14
        extra = sm.values["line.port.p"][regulating, j] - 1e5 - system_pressure(29.0, 16000.0, l_R, 5e-5)
        assert np.all(extra > 16000 * D["u"] / 5e-5) and np.all(extra < 16000 * (D["u"] + 2e-4) / 5e-5)
    # the stability margin shrinks with the load flow (the orifice's conductance damps the line)
    low, high = np.nanmax(sm.max_real[:3]), np.nanmax(sm.max_real[8:12])
    assert -25.0 < low < -15.0 and high < low


@pytest.fixture(scope="module")
def cold_map(system):
    """Load flow x viscosity at the default system pressure."""
    return stability_map(system, {"load.A": LOADS}, {"fluid.eta": [0.01, 0.1, 0.4]}, start=regulated_start(),
                         workers=0, outputs=["load.a.q"])


def test_hopf_crossing_at_low_load_flow_in_cold_oil(system, cold_map):
    sm = cold_map
    assert sm.ok.all()
    assert sm.stable[:, :2].all()                      # eta = 0.01 and 0.1 Pa s: stable everywhere
    # eta = 0.4 Pa s (cold ATF): exactly one crossing, unstable below a small load flow
    assert len(sm.crossings) == 1
    A_c, eta_c = sm.crossings[0]
    assert eta_c == 0.4
    assert 1.5e-7 < A_c < 2.5e-7
    assert not sm.stable[0, 2] and sm.stable[-1, 2]
    op = hn.steady_state(system, params={"load.A": A_c, "fluid.eta": 0.4}, start=regulated_start())
    d = linearize(system, op).eig().dominant
    assert abs(d.eigenvalue.real) < 1e-3 * abs(d.eigenvalue.imag)       # a complex pair on the axis
    assert 3.5 < d.frequency < 4.5                                       # ~3.9 Hz
    assert d.states[0] == "ring.a.s" and "line.port.p" in d.states
    q_c = op["load.a.q"] * 6e4
    assert 0.4 < q_c < 0.8                                               # ~0.6 l/min


def test_stability_versus_viscosity_and_system_pressure_at_low_load(system):
    # at 0.47 l/min the equilibrium loses stability as the oil gets colder (less leakage damping)
    br = follow_branch(system, "fluid.eta", np.geomspace(0.01, 0.4, 10), params={"load.A": 1.5e-7},
                       start=regulated_start())
    assert not br.failed
    mr = np.array([linearize(system, op).eig().max_real for op in br.points])
    assert mr[0] < 0 and mr[-1] > 0
    assert np.all(np.diff(mr) > 0)                    # monotone in the viscosity
    # a higher system pressure (longer l_R) moves the boundary to smaller load flow (more stable)
    sm = stability_map(system, {"load.A": np.geomspace(5e-8, 5e-7, 8)}, {"regulator.l_R": [0.0082, 0.0114]},
                       params={"fluid.eta": 0.4}, start=regulated_start(), workers=0)
    assert len(sm.crossings) == 2
    a = dict((l, A) for A, l in sm.crossings)
    assert a[0.0114] < 0.8 * a[0.0082]


def test_limit_cycle_beyond_the_hopf_point(system, cold_map):
    A_c = cold_map.crossings[0, 0]
    f_c = None
    for A in (0.8 * A_c,):
        pr = {"load.A": A, "fluid.eta": 0.4}
        op = hn.steady_state(system, params=pr, start=regulated_start())
        f_c = linearize(system, op).eig().dominant.frequency
        st = {k: op[k] for k in system.states}
        st["line.port.p"] += 0.1e5
        res = hn.simulate(system, 8.0, params=pr, start=st, n_points=4001, rtol=1e-7, atol=1e-9)
        lc = detect_limit_cycle(res, "line.port.p", t_from=5.0)
        assert lc.sustained
        assert lc.frequency == pytest.approx(f_c, rel=0.25)              # ~4.5 Hz vs 3.9 Hz
        assert 0.5e5 < lc.amplitude < 3e5                                 # ~1.2 bar
        xr = detect_limit_cycle(res, "regulator.x", t_from=5.0)
        assert xr.sustained and xr.amplitude > D["u"]                     # the land swings past its overlap
    # subcritical: on the stable side (1.3*A_c) the same 0.1 bar kick ends on a cycle of finite size
    pr = {"load.A": 1.3 * A_c, "fluid.eta": 0.4}
    op = hn.steady_state(system, params=pr, start=regulated_start())
    assert linearize(system, op).is_stable()
    st = {k: op[k] for k in system.states}
    st["line.port.p"] += 0.1e5
    res = hn.simulate(system, 6.0, params=pr, start=st, n_points=3001, rtol=1e-7, atol=1e-9)
    lc = detect_limit_cycle(res, "line.port.p", t_from=4.0)
    assert lc.sustained and lc.amplitude > 0.5e5


def test_rectangular_edges_with_line_displacement_lose_stability_at_3_l_per_min():
    """Variant: rectangular regulator edges and the actuator's line side as a moving boundary."""
    s = hn.compile(hn.circuits.get("vane_pump_system", load="orifice", geometry="rectangular",
                                   line_displacement=True))
    sm = stability_map(s, {"load.A": np.geomspace(5e-7, 4e-6, 8)}, start=regulated_start(), workers=0,
                       outputs=["load.a.q"])
    assert len(sm.crossings) == 1
    A_c = sm.crossings[0, 0]
    op = hn.steady_state(s, params={"load.A": A_c}, start=regulated_start())
    d = linearize(s, op).eig().dominant
    assert d.frequency == pytest.approx(natural_frequency(0.32, 5000.0), rel=0.03)   # the cam ring mode, 20 Hz
    assert 2.8 < op["load.a.q"] * 6e4 < 3.8
    op = hn.steady_state(s, params={"load.A": 0.8 * A_c}, start=regulated_start())
    st = {k: op[k] for k in s.states}
    st["ring.a.s"] += 1e-5
    res = hn.simulate(s, 3.0, params={"load.A": 0.8 * A_c}, start=st, n_points=6001, rtol=1e-7, atol=1e-9)
    lc = detect_limit_cycle(res, "line.port.p", t_from=2.0)
    assert lc.sustained
    assert lc.frequency == pytest.approx(d.frequency, rel=0.2)           # ~22.5 Hz vs 20.1 Hz
    assert 0.3e5 < lc.amplitude < 1e5                                     # ~0.56 bar


# --------------------------------------------------------------------------------------------
# the pump alone: direct pressure compensation


def test_directly_compensated_pump_alone_is_unstable_as_the_closed_form_says(pump_alone):
    v = {k: d[0] for k, d in VANE_PUMP_DEFAULTS.items()}
    # below the onset (~20 bar) the ring rests at full eccentricity and the mode is real and stable
    op = hn.steady_state(pump_alone, params={"load.A": 2e-5}, start={"line.port.p": 20e5})
    assert abs(op["ring.a.s"]) < 1e-6 and linearize(pump_alone, op).is_stable()
    # inside the compensation range: third-order closed form of the linearization (eq. 7.2 with
    # the ring force only, and the line balance) against the compiled model
    op = hn.steady_state(pump_alone, params={"load.A": 6e-6}, start={"line.port.p": 29e5, "ring.a.s": 2e-3})
    dp = op["line.port.p"] - 1e5
    assert 0 < op["ring.a.s"] < v["e_max"]
    assert ring_stroke_force(dp, v["b"], v["R"], v["delta"], v["alpha"]) == pytest.approx(
        v["F_S0"] + v["k_S"] * op["ring.a.s"], rel=1e-6)
    C = v["V_10"] / (1.65e9 + 9.558 * op["line.port.p"])
    G = GAMMA * 6e-6 / (2 * math.sqrt(dp)) + v["C_leak"] / v["eta"]
    Kq = v["n"] * 4 * v["b"] * v["R"] * v["z"] * math.sin(math.pi / v["z"])
    KF = 2 * v["b"] * v["R"] * math.cos(v["delta"]) * math.sin(v["alpha"])
    m, d, k = v["m_PS"], v["d_PS"], v["k_S"]
    A = np.array([[-G / C, -Kq / C, 0.0], [0.0, 0.0, 1.0], [KF / m, -k / m, -d / m]])
    lam = np.sort_complex(np.linalg.eigvals(A))
    lm = linearize(pump_alone, op)
    order = [lm.states.index(s) for s in ("line.port.p", "ring.a.s", "ring.v")]
    lam_model = np.sort_complex(np.linalg.eigvals(lm.A[np.ix_(order, order)]))
    assert np.allclose(lam, lam_model, rtol=1e-3)
    # Hurwitz for m*C*s^3 + (m*G + d*C)*s^2 + (k*C + d*G)*s + k*G + KF*Kq fails by a factor ~10
    a2, a1, a0 = (m * G + d * C) / (m * C), (k * C + d * G) / (m * C), (k * G + KF * Kq) / (m * C)
    assert a2 * a1 < 0.2 * a0
    assert not lm.is_stable()
    assert lm.eig().dominant.states[0] == "ring.a.s" and lm.eig().dominant.frequency == pytest.approx(37, abs=3)
    # ... and a compensator dashpot (d_PS = 400 N s/m) would stabilize it
    assert linearize(pump_alone, params={"load.A": 6e-6, "ring_damper.d": 400.0},
                     start={"line.port.p": 29e5, "ring.a.s": 2e-3}).is_stable()


def test_pump_alone_default_scenario_hunts_after_the_load_step():
    c = hn.circuits.get("vane_pump")
    res = hn.simulate(hn.compile(c), c.metadata["t_end"], n_points=c.metadata["n_points"])
    before = (res.t > 0.03) & (res.t < 0.05)
    assert np.all(res["ring.a.s"][before] < 1e-6)                        # on its stop: full flow
    assert np.mean(res["load.a.q"][before]) * 6e4 == pytest.approx(47.3, abs=0.5)
    after = res.t > 0.08
    assert np.ptp(res["ring.a.s"][after]) > 1e-3                          # strokes back and forth
    assert np.ptp(res["line.port.p"][after]) > 10e5


# --------------------------------------------------------------------------------------------
# conservation, scenario, settings


@pytest.mark.parametrize("line_displacement", [False, True])
def test_volume_balance_of_a_default_run(line_displacement):
    c = hn.circuits.get("vane_pump_system", line_displacement=line_displacement)
    s = hn.compile(c)
    res = hn.simulate(s, 0.2, n_points=40001, rtol=1e-10, atol=1e-12)
    t = res.t

    def integral(y):
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))

    def compressed(V, p):           # int V/E(p) dp along the run
        w = V / (1.65e9 + 9.558 * p)
        return float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(p)))

    x, p1, pS = res["ring.a.s"], res["line.port.p"], res["chamber.port.p"]
    a2 = D["A_S2"] if line_displacement else 0.0
    stored = (compressed(D["V_10"] - a2 * x, p1) + compressed(D["V_S0"] + D["A_S1"] * x, pS)
              + (D["A_S1"] - a2) * (x[-1] - x[0]))
    drawn = -integral(res["tank.port.q"])            # net volume taken from the tank
    # (the run with line displacement has steep relaxation cycles: the trapezoidal quadrature of the
    # samples is then good to ~3e-4; 5x finer samples bring it to 6e-5)
    assert drawn == pytest.approx(stored, rel=5e-4 if line_displacement else 1e-4)
    # line node: pump delivery = load + regulator + what the line stores
    delivered = integral(-res["pump.outlet.q"])
    assert delivered == pytest.approx(integral(res["load.a.q"]) + integral(res["regulator.P.q"])
                                      + integral(res["line.port.q"]), rel=1e-9)
    if not line_displacement:
        assert res.final("load.a.q") * 6e4 == pytest.approx(6.35, abs=0.1)   # settles after the step
        assert res.final("line.port.p") == pytest.approx(34.07e5, abs=0.2e5)


def test_settings_are_checked():
    with pytest.raises(ParameterError, match="unknown setting 'l_r'"):
        hn.circuits.get("vane_pump_system", l_r=0.01)
    with pytest.raises(ParameterError, match="load must be"):
        hn.circuits.get("vane_pump", load="sink")
    with pytest.raises(ParameterError, match="regulator.h_max"):
        hn.compile(hn.circuits.get("vane_pump_system", h_max=1e-4))
    assert "vane_pump" in hn.circuits.names() and "vane_pump_system" in hn.circuits.names()
    c = hn.circuits.get("vane_pump_system")
    assert set(c.metadata["sources"]) == set(VANE_PUMP_SYSTEM_DEFAULTS)
    assert "Table 6.2" in c.metadata["sources"]["m_R"] and "[R]" in c.metadata["sources"]["n"]


def test_stability_example_runs_quick(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "vane_pump_stability.py"), "--out", str(tmp_path),
                          "--quick"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for name in ("stability_load_viscosity.png", "stability_load_pressure.png", "limit_cycle.png", "summary.txt"):
        assert (tmp_path / name).stat().st_size > 0
    text = (tmp_path / "summary.txt").read_text()
    assert "Hopf" in text and "cracking pressure 5.800 bar" in text
