"""Line (modal line with frequency-dependent friction) against the textbook results of
``../shared/reference/fluid-power.md``, section Lines: Hagen-Poiseuille and Blasius at steady flow,
the lossless step (arrival after L/c, 2 dP, period 4L/c), Joukowsky, the frequency response of the
exact dissipative model (Bessel functions of the Womersley number) and mass conservation."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.signal import find_peaks

import hydronet as hn
from hydronet import analysis as an
from hydronet.components import (ControlledPressureSource, FlowSource, Fluid, Orifice, PressureSource, Ramp, Step,
                                 Tank, VariableOrifice, Volume)
from hydronet.components.lines import (Line, exact_line_matrix, friction_impedance, friction_impedance_exact,
                                       modal_weights)
from hydronet.errors import ParameterError

RHO, E0 = 850.0, 1.65e9
C = math.sqrt(E0 / RHO)                 # wave speed of the default oil with Kp = 0 [m/s]


def steady_bench(L: float, D: float, p_a: float, p_t: float, A_valve: float, eta: float = 0.01) -> hn.System:
    """Supply p_a -> Line -> orifice A_valve -> tank p_t (constant bulk modulus)."""
    c = hn.Circuit("steady", fluid=Fluid(Kp=0.0, eta=eta))
    src = c.add("src", PressureSource(p=p_a))
    line = c.add("line", Line(L, D, p0=p_a))
    ori = c.add("valve", Orifice(A=A_valve))
    tank = c.add("tank", Tank(p=p_t))
    c.connect(src.port, line.a)
    c.connect(line.b, ori.a)
    c.connect(ori.b, tank.port)
    return hn.compile(c)


def closing_valve_bench(name: str, fluid: Fluid, p_a: float, line: Line, A0: float, t0: float, duration: float,
                        p_t: float) -> hn.Circuit:
    """Supply p_a -> ``line`` -> variable orifice -> tank p_t, the orifice area ramped from ``A0`` to 0
    [m^2] over ``duration`` from ``t0`` [s] (a valve closure)."""
    c = hn.Circuit(name, fluid=fluid)
    src = c.add("src", PressureSource(p=p_a))
    c.add("line", line)
    valve = c.add("valve", VariableOrifice())
    cmd = c.add("cmd", Ramp(offset=A0, height=-A0, t0=t0, duration=duration, units={"y": "m^2"}))
    tank = c.add("tank", Tank(p=p_t))
    c.connect(src.port, line.a)
    c.connect(line.b, valve.a)
    c.connect(valve.b, tank.port)
    c.connect(cmd.y, valve.A)
    return c


# --------------------------------------------------------------------------------------------
# steady flow


def test_hagen_poiseuille_drop_exactly_at_steady_laminar_flow():
    L, D, eta = 12.0, 0.008, 0.01
    op = hn.steady_state(steady_bench(L, D, 60e5, 1e5, 2e-6, eta))
    q_a, q_b = op.values["line.a.q"], -op.values["line.b.q"]
    assert q_a == pytest.approx(q_b, rel=1e-12)                         # mass conserved at steady flow
    re = 4 * RHO * q_a / (math.pi * D * eta)
    assert 100 < re < 2000                                              # laminar
    dp = op.values["line.a.p"] - op.values["line.b.p"]
    assert dp == pytest.approx(128 * eta * L * q_a / (math.pi * D ** 4), rel=1e-9)


def test_turbulent_drop_follows_blasius_at_high_reynolds_number():
    L, D, eta = 5.0, 0.01, 0.002
    op = hn.steady_state(steady_bench(L, D, 100e5, 1e5, 2e-5, eta))
    q = op.values["line.a.q"]
    v = q / (math.pi * D ** 2 / 4)
    re = RHO * v * D / eta
    assert 1e4 < re < 1e5                                               # Blasius range, above Re_turb
    f = 0.316 * re ** -0.25
    dp = op.values["line.a.p"] - op.values["line.b.p"]
    assert dp == pytest.approx(f * L / D * RHO * v ** 2 / 2, rel=1e-9)


def test_both_ends_on_pressure_sources_give_the_steady_drop():
    """The flow-side port b on a pressure source (b.p is a state the engine fixes there)."""
    c = hn.Circuit("two_sources", fluid=Fluid(Kp=0.0))
    pa, pb = c.add("pa", PressureSource(p=30e5)), c.add("pb", PressureSource(p=29e5))
    line = c.add("line", Line(4.0, 0.006, p0=30e5, n_modes=6))
    c.connect(pa.port, line.a)
    c.connect(line.b, pb.port)
    op = hn.steady_state(hn.compile(c))
    q = op.values["line.a.q"]
    assert q == pytest.approx(1e5 * math.pi * 0.006 ** 4 / (128 * 0.01 * 4.0), rel=1e-9)


def test_flow_source_on_a_and_volume_on_b():
    """The pressure-side port a on a flow source (a.q fixed there) and a Volume merged with b.p: the
    line passes the pump flow on at steady state, and from rest the pump's volume goes into the
    line (V_c), the volume and the orifice (the balance closes at the solver tolerance)."""
    c = hn.Circuit("pump_line", fluid=Fluid(Kp=0.0))
    pump = c.add("pump", FlowSource(q=1e-4))
    c.add("line", Line(3.0, 0.01, p0=60e5, n_modes=6))
    vol = c.add("vol", Volume(V=1e-4, p0=60e5))
    ori = c.add("ori", Orifice(A=5e-6))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(pump.port, c.components["line"].a)
    c.connect(c.components["line"].b, vol.port, ori.a)
    c.connect(ori.b, tank.port)
    system = hn.compile(c)
    assert "line.b.p = vol.port.p" in system.report
    op = hn.steady_state(system)
    assert op.values["ori.a.q"] == pytest.approx(1e-4, rel=1e-9)
    res = hn.simulate(system, 0.02, n_points=4001, rtol=1e-10, atol=1e-12)
    assert np.array_equal(res["vol.port.p"], res["line.b.p"])
    t, q_ori = res.t, res["ori.a.q"]
    out = np.sum(0.5 * (q_ori[1:] + q_ori[:-1]) * np.diff(t))
    stored = (res["line.V_c"][-1] - res["line.V_c"][0]) + 1e-4 / E0 * (res["vol.port.p"][-1] - 60e5)
    assert 1e-4 * t[-1] == pytest.approx(out + stored, rel=1e-5)


# --------------------------------------------------------------------------------------------
# transients in the lossless limit


@pytest.fixture(scope="module")
def step_run():
    """A 10 bar pressure step at the open end a of a 10 m line closed at b; viscosity 1e-7 Pa s
    (lossless limit); the step at t0 = 1 ms."""
    L = 10.0
    c = hn.Circuit("step", fluid=Fluid(Kp=0.0, eta=1e-7))
    sig = c.add("sig", Step(offset=20e5, height=10e5, t0=1e-3, units={"y": "Pa"}))
    src = c.add("src", ControlledPressureSource())
    c.add("line", Line(L, 0.05, p0=20e5))
    c.connect(sig.y, src.u)
    c.connect(src.port, c.components["line"].a)
    T = L / C
    res = hn.simulate(hn.compile(c), 1e-3 + 8 * T, n_points=8001, rtol=1e-8, atol=1e-10)
    return (res.t - 1e-3) / T, (res["line.b.p"] - 20e5) / 10e5, res


def test_step_reaches_the_closed_end_after_L_over_c(step_run):
    tau, pb, _ = step_run
    assert np.max(np.abs(pb[tau < 0.85])) < 0.01          # nothing arrives before L/c (within the window)
    first = tau[np.argmax(pb > 1.0)]                      # crosses half of the 2 dP jump at L/c
    assert first == pytest.approx(1.0, abs=0.02)
    plateau = (tau > 1.25) & (tau < 2.75)
    assert np.allclose(pb[plateau], 2.0, atol=0.005)      # 2 dP at the closed end


def test_step_oscillates_with_period_4L_over_c(step_run):
    tau, pb, _ = step_run
    s = pb - 1.0                                          # oscillation about dP
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    crossings = tau[up] - s[up] * (tau[up + 1] - tau[up]) / (s[up + 1] - s[up])
    assert len(crossings) >= 2
    assert np.mean(np.diff(crossings)) == pytest.approx(4.0, rel=1e-3)


def test_no_overshoot_above_the_lossless_peak(step_run):
    """Bound tested: max p_b <= p0 + 2 dP (1 + 0.5 %), min p_b >= p0 - 0.5 % dP, over 8 L/c."""
    _, pb, _ = step_run
    assert pb.max() <= 2.0 * 1.005
    assert pb.min() >= -0.005


def test_without_window_the_truncated_modes_ring():
    """window="none" keeps the exact residues: the Gibbs overshoot (~9 % of the jump) the default
    window removes."""
    L = 10.0
    c = hn.Circuit("step_none", fluid=Fluid(Kp=0.0, eta=1e-7))
    src = c.add("src", PressureSource(p=20e5))
    line = c.add("line", Line(L, 0.05, p0=20e5, window="none"))
    c.connect(src.port, line.a)
    res = hn.simulate(hn.compile(c), 3 * L / C, params={"src.p": 30e5}, n_points=3001, rtol=1e-8, atol=1e-10)
    assert (res["line.b.p"].max() - 20e5) / 10e5 > 2.1


def test_joukowsky_at_fast_valve_closure():
    """Low friction (eta 1e-5 Pa s, 25 mm, v0 ~ 0.1 m/s): the valve closes in 1 ms,
    2L/c = 72 ms; the rise at the valve within the first 2L/c is rho c v0 within 1 %."""
    L, D = 50.0, 0.025
    c = closing_valve_bench("wh", Fluid(Kp=0.0, eta=1e-5), 20.1e5, Line(L, D, p0=20.1e5), A0=1.7e-5, t0=5e-3,
                            duration=1e-3, p_t=20e5)
    T = L / C
    res = hn.simulate(hn.compile(c), 5e-3 + 2 * T, init="steady", n_points=4001, rtol=1e-8, atol=1e-10)
    v0 = res["valve.a.q"][0] / (math.pi * D ** 2 / 4)
    assert 0.05 < v0 < 0.2
    rise = res["line.b.p"].max() - res["line.b.p"][0]
    assert rise == pytest.approx(RHO * C * v0, rel=0.01)
    assert abs(res["valve.a.q"][-1]) < 1e-3 * res["valve.a.q"][0]      # closed


def exact_valve_response(t: np.ndarray, dq: np.ndarray, *, L: float, D: float, nu: float) -> np.ndarray:
    """Pressure change at b of the exact dissipative line (a at constant pressure) for the flow change
    ``dq(t)`` out of b: ``-Z_c tanh(Gamma) dq`` inverted numerically (FFT along s = a + j omega, the
    damping ``a`` removes the wrap-around), B(s) through Bessel functions of complex argument."""
    from scipy.special import jve
    n = 2 ** 16
    dt = t[-1] / 2000
    tt = np.arange(n) * dt
    a = 6.0 / (n * dt)
    spec = np.fft.rfft(np.interp(tt, t, dq) * np.exp(-a * tt))
    s = a + 2j * np.pi * np.fft.rfftfreq(n, dt)
    r0 = D / 2
    x = 1j * r0 * np.sqrt(s / nu)
    B = 1 - 2 * jve(1, x) / (x * jve(0, x))
    gamma, zc = (L / C) * s / np.sqrt(B), RHO * C / (math.pi * r0 ** 2) / np.sqrt(B)
    p = np.fft.irfft(-zc * np.tanh(gamma) * spec, n) * np.exp(a * tt)
    return np.interp(t, tt, p)


def test_valve_closure_with_friction_follows_the_exact_model():
    """eta 1e-3 Pa s: unsteady friction packs the line, the pressure at the closed valve keeps rising
    above Joukowsky (2.8 % by 2L/c, exact model). The model follows the exact response to the
    simulated valve flow within 1.5 % of rho c v0 on the first plateau (1.06 % measured: the late,
    low-frequency part of the packing is underestimated) and its peak stays below the
    exact peak (no spurious overshoot; bound: + 0.5 % of rho c v0)."""
    L, D, eta = 50.0, 0.025, 1e-3
    c = closing_valve_bench("wh_f", Fluid(Kp=0.0, eta=eta), 20.1e5, Line(L, D, p0=20.1e5), A0=1.7e-5, t0=5e-3,
                            duration=1e-3, p_t=20e5)
    T = L / C
    res = hn.simulate(hn.compile(c), 5e-3 + 2 * T, init="steady", n_points=4001, rtol=1e-8, atol=1e-10)
    q = res["valve.a.q"]
    jk = RHO * C * q[0] / (math.pi * D ** 2 / 4)
    model = res["line.b.p"] - res["line.b.p"][0]
    exact = exact_valve_response(res.t, q - q[0], L=L, D=D, nu=eta / RHO)
    plateau = (res.t > 12e-3) & (res.t < 5e-3 + 1.85 * T)        # before the smeared reflection
    assert exact[plateau].max() > 1.02 * jk                                   # the friction effect is there
    assert np.max(np.abs(model[plateau] - exact[plateau])) < 0.015 * jk
    assert model.max() <= exact.max() + 0.005 * jk


# --------------------------------------------------------------------------------------------
# frequency response against the exact dissipative model


def _peaks(f: np.ndarray, mag: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """First ``n`` maxima of ``mag`` on the uniform grid ``f``, refined by a parabola through the
    logarithm of the three samples around each."""
    idx, _ = find_peaks(mag)
    idx = idx[:n]
    y0, y1, y2 = (np.log(mag[idx + d]) for d in (-1, 0, 1))
    shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return f[idx] + shift * (f[1] - f[0]), np.exp(y1 - 0.25 * (y0 - y2) * shift)


@functools.lru_cache(maxsize=None)
def response(window: str) -> dict:
    """Oil line 10 m x 10 mm at 50 bar, blocked at b, driven by the supply pressure at a:
    p_b/p_a and the input admittance q_a/p_a from the linearization, and the exact model."""
    L, D = 10.0, 0.01
    c = hn.Circuit("fr", fluid=Fluid(Kp=0.0))
    src = c.add("src", PressureSource(p=50e5))
    line = c.add("line", Line(L, D, p0=50e5, window=window))
    c.connect(src.port, line.a)
    system = hn.compile(c)
    model = an.linearize(system, hn.steady_state(system), inputs=["src.p"], outputs=["line.b.p", "line.a.q"])
    f1 = C / (4 * L)
    f = np.linspace(0.05 * f1, 10.5 * f1, 2500)
    gamma, zc = exact_line_matrix(2 * np.pi * f, L=L, D=D, rho=RHO, nu=0.01 / RHO, c=C)
    return {"f": f, "w": line.weights,
            "G": model.frequency_response(f, "src.p", "line.b.p"),
            "Y": model.frequency_response(f, "src.p", "line.a.q"),
            "G_exact": 1 / np.cosh(gamma), "Y_exact": np.tanh(gamma) / zc}


@pytest.mark.parametrize("window", ["none", "lanczos2"])
@pytest.mark.parametrize("which", ["G", "Y"])
def test_resonances_match_the_exact_dissipative_model(window, which):
    """Blocked-end transfer p_b/p_a = 1/cosh(Gamma) and input admittance 1/Z_in = tanh(Gamma)/Z_c, first
    five resonances (f_k ~ (2k-1) c/4L): frequencies within 0.2 %; peaks within 2 % without window,
    within 2 % of w_k times the exact peak with the default window (it lowers mode k by w_k)."""
    r = response(window)
    f = r["f"]
    fm, pm = _peaks(f, np.abs(r[which]), 5)
    fe, pe = _peaks(f, np.abs(r[which + "_exact"]), 5)
    assert len(fm) == len(fe) == 5
    lossless = C / (4 * 10.0) * np.array([1, 3, 5, 7, 9])
    assert fe[0] < 0.98 * lossless[0]          # friction lowers the first resonance by 3 % (10 mm oil line)
    assert np.allclose(fm, fe, rtol=2e-3)      # and the model has that shift
    scale = 1.0 if window == "none" else r["w"][:5]
    assert np.allclose(pm, scale * pe, rtol=0.02)


def test_input_impedance_maxima_without_window():
    """|Z_in| = |Z_c coth Gamma| maxima (f ~ k c/2L, the zeros of the admittance; they depend on every
    residue, so truncation shows): frequencies within 2.5 %, peaks within 10 %, window "none"."""
    r = response("none")
    f = r["f"]
    fm, pm = _peaks(f, np.abs(1 / r["Y"]), 5)
    fe, pe = _peaks(f, np.abs(1 / r["Y_exact"]), 5)
    assert np.allclose(fm, fe, rtol=0.025)
    assert np.allclose(pm, pe, rtol=0.10)


def test_friction_fit_matches_the_bessel_expression():
    """Fitted unsteady friction impedance vs the exact ``sigma/B - sigma - 8`` (B from I0, I1):
    relative error below 1 % over the dimensionless frequencies 1e-2 .. 1e6."""
    w = np.logspace(-2, 6, 200)
    re, im = friction_impedance(w)
    exact = friction_impedance_exact(w)
    assert np.max(np.abs(re + 1j * im - exact) / np.abs(exact)) < 0.01
    # and the Bessel expression itself against jv of the reference at one point (x = j r0 sqrt(s/nu))
    gamma, zc = exact_line_matrix(np.array([500.0]), L=1.0, D=0.01, rho=RHO, nu=1e-5, c=C)
    s, r0, nu = 500j, 0.005, 1e-5
    B = (s * 1.0 / C / gamma[0]) ** 2
    zf = (s * r0 ** 2 / nu) / B - s * r0 ** 2 / nu - 8
    assert zf == pytest.approx(friction_impedance_exact(np.array([500 * r0 ** 2 / nu]))[0], rel=1e-10)


# --------------------------------------------------------------------------------------------
# conservation, weights, bad input


def test_mass_conservation_over_a_transient():
    """d V_c/dt = q_a - q_b (constant bulk modulus): the stored volume follows the integrated
    boundary flows through a valve closure and the ringing after it."""
    c = closing_valve_bench("mass", Fluid(Kp=0.0), 40e5, Line(8.0, 0.01, p0=40e5, n_modes=8), A0=3e-6, t0=2e-3,
                            duration=2e-3, p_t=1e5)
    res = hn.simulate(hn.compile(c), 0.05, init="steady", n_points=20001, rtol=1e-10, atol=1e-12)
    net = res["line.a.q"] + res["line.b.q"]                     # into the line at a and at b
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(res.t))])
    stored = res["line.V_c"] - res["line.V_c"][0]
    assert np.max(np.abs(stored)) > 1e-7                        # the closure compresses fluid
    assert np.allclose(stored, cum, rtol=0, atol=1e-4 * np.max(np.abs(stored)))


def test_modal_weights_keep_the_dc_sums():
    for window in ("none", "lanczos", "lanczos2"):
        for n in (2, 5, 16, 64):
            w, s, rho_r = modal_weights(n, window)
            assert np.sum(1 / s) == pytest.approx(1.0, rel=1e-12)        # p_b = p_a at rest, q_a = q_b
            s0 = s * w
            assert rho_r * np.sum(w / s0 ** 2) == pytest.approx(2.0, rel=1e-12)
            assert np.all(w > 0)
    w, _, _ = modal_weights(16, "none")
    assert np.all(w[:-1] == 1.0)                                 # exact residues but the last


@pytest.mark.parametrize("kwargs, match", [({"n_modes": 1}, "n_modes"), ({"n_modes": 2.5}, "n_modes"),
                                           ({"window": "hann"}, "window"), ({"p0": float("nan")}, "p0")])
def test_bad_constructor_options_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Line(1.0, 0.01, **kwargs)


def test_bad_parameters_are_refused():
    c = hn.Circuit("bad")
    src = c.add("src", PressureSource(p=10e5))
    line = c.add("line", Line(1.0, 0.01, p0=10e5, n_modes=3))
    c.connect(src.port, line.a)
    system = hn.compile(c)
    with pytest.raises(ParameterError, match="Re_turb"):
        system.param_vector({"line.Re_turb": 1000.0})
    with pytest.raises(ParameterError, match="viscosity"):
        system.param_vector({"fluid.eta": 0.0})
    with pytest.raises(ParameterError):
        system.param_vector({"line.L": -1.0})
