"""Engine benchmark: a stiff pressure-control-valve circuit built with hydronet versus the same
equations written by hand as a numpy right-hand side for scipy ``solve_ivp(BDF)`` with a
finite-difference Jacobian (what a user would otherwise write).

Circuit: spool mass-spring-damper with preload, pressure feedback area on the controlled pressure,
a 3-way rectangular control edge (supply P->A for x > u, tank A->T for x < -u), the consumer volume
with E(p) = E0 + Kp*p, a load orifice and a load step (a second orifice opening at t_step).

Run:  python benchmarks/bench_engine.py
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

import hydronet as hn
from hydronet.components import Damper, Fixed, Fluid, Mass, Orifice, PressureSource, Spring, Step, Tank, Volume
from hydronet.core import reg_root

P = dict(m=0.02, c=8000.0, F0=30.0, d=8.0, A_F=3e-5, D=0.008, u=1e-4, pS=40e5, pT=1e5, V=5e-5,
         A1=1e-6, A2=2e-6, t_step=0.05, dp_t=1e3, t_end=0.1)
FLUID = Fluid()
GAMMA = 0.6 * np.sqrt(2 / 850.0)


class Edge(hn.Component):
    """Rectangular control edge a -> b on the spool flange: area = pi*D*max(sign*s - u, 0)."""

    a = hn.HydraulicPort()
    b = hn.HydraulicPort()
    spool = hn.Flange()
    D = hn.Parameter(P["D"], "m", positive=True)
    u = hn.Parameter(P["u"], "m", bounds=(0, None))
    sign = hn.Parameter(1.0)
    dp_t = hn.Parameter(P["dp_t"], "Pa", positive=True)
    uses_fluid = True

    def equations(self):
        area = ca.pi * self.D * ca.fmax(self.sign * self.spool.s - self.u, 0)
        return [hn.Eq(self.a.q, self.fluid.gamma() * area * reg_root(self.a.p - self.b.p, self.dp_t)),
                hn.Eq(self.a.q + self.b.q, 0), hn.Eq(self.spool.f, 0)]


class FeedbackArea(hn.Component):
    """Pressure on a spool area A_F pushing toward -x; the chamber shrinks as the spool moves +x."""

    port = hn.HydraulicPort()
    spool = hn.Flange()
    A_F = hn.Parameter(P["A_F"], "m^2", positive=True)

    def equations(self):
        return [hn.Eq(self.spool.f, self.port.p * self.A_F), hn.Eq(self.port.q, -self.A_F * hn.der(self.spool.s))]


class SignalOrifice(hn.Component):
    """Orifice whose area [m^2] is a signal."""

    a = hn.HydraulicPort()
    b = hn.HydraulicPort()
    area = hn.RealInput()
    dp_t = hn.Parameter(P["dp_t"], "Pa", positive=True)
    uses_fluid = True

    def equations(self):
        return [hn.Eq(self.a.q, self.fluid.gamma() * self.area * reg_root(self.a.p - self.b.p, self.dp_t)),
                hn.Eq(self.a.q + self.b.q, 0)]


def pcv_circuit() -> hn.Circuit:
    c = hn.Circuit("pcv_bench", fluid=FLUID)
    sup, tank = c.add("supply", PressureSource(p=P["pS"])), c.add("tank", Tank(p=P["pT"]))
    house = c.add("housing", Fixed())
    spool = c.add("spool", Mass(m=P["m"]))
    spring = c.add("spring", Spring(c=P["c"], F0=P["F0"]))
    damper = c.add("damper", Damper(d=P["d"]))
    fb = c.add("feedback", FeedbackArea())
    pa = c.add("edge_PA", Edge(sign=1.0))
    at = c.add("edge_AT", Edge(sign=-1.0))
    vol = c.add("consumer", Volume(V=P["V"], p0=P["pT"]))
    load = c.add("load", Orifice(A=P["A1"]))
    step = c.add("load_step", Step(height=P["A2"], t0=P["t_step"]))
    extra = c.add("extra_load", SignalOrifice())
    # spring between housing and spool: preload pushes the spool toward +x (opening P->A)
    c.connect(house.flange, spring.b, damper.b)
    c.connect(spring.a, damper.a, spool.a)
    c.connect(spool.b, fb.spool, pa.spool, at.spool)
    c.connect(sup.port, pa.a)
    c.connect(pa.b, at.a, vol.port, fb.port, load.a, extra.a)
    c.connect(at.b, load.b, extra.b, tank.port)
    c.connect(step.y, extra.area)
    return c


def hand_rhs(t: float, y: np.ndarray) -> np.ndarray:
    """The same equations by hand (states: spool position x, velocity v, pressure p)."""
    x, v, p = y
    g, b = GAMMA, np.pi * P["D"]
    rr = lambda dp, dpt: dp / (dp * dp + dpt * dpt) ** 0.25
    q_s = g * b * max(x - P["u"], 0.0) * rr(P["pS"] - p, P["dp_t"])
    q_t = g * b * max(-x - P["u"], 0.0) * rr(p - P["pT"], P["dp_t"])
    nu = FLUID.eta / FLUID.rho
    dpt1 = (FLUID.Re_crit * nu / (g * np.sqrt(4 * P["A1"] / np.pi))) ** 2
    q_l = g * P["A1"] * rr(p - P["pT"], dpt1)
    a2 = P["A2"] if t >= P["t_step"] else 0.0
    q_l2 = g * a2 * rr(p - P["pT"], P["dp_t"])
    # spring (tension c*(s_b - s_a) + F0, housing at 0) pushes the spool to +x; feedback to -x
    force = P["c"] * (0.0 - x) + P["F0"] + P["d"] * (0.0 - v) - P["A_F"] * p
    E = FLUID.E0 + FLUID.Kp * p
    dp = E / P["V"] * (q_s - q_t - q_l - q_l2 + P["A_F"] * v)
    return np.array([v, force / P["m"], dp])


def run_hand(rtol: float, atol: np.ndarray, t_eval: np.ndarray):
    y0 = np.array([0.0, 0.0, P["pT"]])
    ts, ys, nfev = [], [], 0
    for ta, tb in ((0.0, P["t_step"]), (P["t_step"], P["t_end"])):
        te = t_eval[(t_eval >= ta) & (t_eval <= tb)]
        sol = solve_ivp(hand_rhs, (ta, tb), y0, method="BDF", rtol=rtol, atol=atol, t_eval=te)
        assert sol.success, sol.message
        y0 = sol.y[:, -1]
        ts.append(sol.t)
        ys.append(sol.y)
        nfev += sol.nfev
    return np.concatenate(ts), np.hstack(ys), nfev


def main() -> None:
    rtol, atol = 1e-6, 1e-8
    t_eval = np.linspace(0, P["t_end"], 1001)
    t0 = time.perf_counter()
    system = hn.compile(pcv_circuit())
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = hn.simulate(system, P["t_end"], rtol=rtol, atol=atol, t_eval=t_eval)
    t_first = time.perf_counter() - t0
    reps = 5
    t0 = time.perf_counter()
    for _ in range(reps):
        res = hn.simulate(system, P["t_end"], rtol=rtol, atol=atol, t_eval=t_eval)
    t_sim = (time.perf_counter() - t0) / reps
    # same effective tolerances for the hand-written version: atol scaled by the state nominals
    atol_hand = atol * np.array([1e-3, 1.0, 1e5])
    t0 = time.perf_counter()
    th, yh, nfev = run_hand(rtol, atol_hand, t_eval)
    t_hand = time.perf_counter() - t0
    ph = np.interp(res.t, th, yh[2])
    err = np.max(np.abs(res["consumer.port.p"] - ph)) / np.max(np.abs(ph))
    print(system.report)
    print(f"\nstates: {system.states}")
    print(f"{'':36s}{'seconds':>12s}")
    print(f"{'hydronet compile':36s}{t_compile:12.4f}")
    print(f"{'hydronet simulate (first call)':36s}{t_first:12.4f}")
    print(f"{'hydronet simulate (repeat, mean 5)':36s}{t_sim:12.4f}")
    print(f"{'hand-written numpy + BDF + FD jac':36s}{t_hand:12.4f}   ({nfev} rhs calls)")
    print(f"simulate speed-up (hand / hydronet repeat): {t_hand / t_sim:8.1f}x")
    print(f"simulate speed-up (hand / hydronet first):  {t_hand / t_first:8.1f}x")
    print(f"compile + first simulate vs hand:           {t_hand / (t_compile + t_first):8.1f}x")
    print(f"max relative difference in consumer pressure: {err:.2e}")
    print(f"final pressure: hydronet {res['consumer.port.p'][-1]:.6g} Pa, hand {yh[2, -1]:.6g} Pa")


if __name__ == "__main__":
    main()
