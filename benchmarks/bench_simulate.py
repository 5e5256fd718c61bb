"""Overhead of ``hydronet.simulate`` over raw CasADi integration of the same equations.

Side by side, in one run (best of ``--reps`` wall times, warm: the integrators are cached):

(a) the PCV bench circuit of ``bench_engine.py`` (0..0.1 s, 1001 points) and ``clutch_actuation``
    (0..0.1 s, 501 points): ``simulate`` vs ``ca.integrator("cvodes")`` on the scaled equations
    ``f_ode(t, xs*xn, z, p, u)/xn`` with the same tolerances, the same breakpoint segments and grid;
(b) the 1000-volume orifice chain (0..0.05 s, 501 points): the same comparison, plus the cost of
    one right-hand-side evaluation with and without the parameter-only part hoisted out;
(c) the 100-volume chain with 501 vs 7001 output points;
(d) the three-orifice loop with tear variables (``series_orifices_circuit``, ``src.u = 1e-4``,
    2001 points): time spent on the tear variables along the output.

Targets: (a) <= 1.3x, (b) <= 2x, (c) <= 1.3x. ``simulate`` returns the outputs lazily: the column
"+read" includes reading one output path (which evaluates every output at every point).

Run:  python benchmarks/bench_simulate.py [--reps 5] [--quick]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hydronet as hn  # noqa: E402
from hydronet.solvers.problem import newton_scale  # noqa: E402
from bench_engine import P as PCV, pcv_circuit  # noqa: E402
from bench_scaling import chain  # noqa: E402

RTOL, ATOL = 1e-6, 1e-8


def best(fn, reps: int) -> float:
    """Smallest wall time [s] of ``reps`` calls of ``fn`` (after one warm-up call)."""
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def raw_cvodes(system: hn.System, t_end: float, grid: np.ndarray):
    """A closure integrating the scaled ODE of ``system`` with CasADi cvodes segment by segment
    (split at the system's breakpoints like ``simulate``), integrators built beforehand."""
    if system.nz:
        raise ValueError(f"{system.name}: raw comparison needs a system without tear variables")
    xn = np.where(system.x_nominal > 0, system.x_nominal, 1.0)
    t, xs = ca.SX.sym("t"), ca.SX.sym("xs", system.nx)
    par = ca.SX.sym("p", len(system.parameters))
    u = ca.DM(system.u_default)
    ode = system.f_ode(t, xs * ca.DM(xn), ca.SX(0, 1), par, u) / ca.DM(xn)
    dae = {"x": xs, "p": par, "t": t, "ode": ode}
    # the same SUNDIALS options as simulate (including its Newton tolerance, solvers.problem.NEWTON_RTOL)
    opts = {"abstol": ATOL, "reltol": RTOL, "max_num_steps": 200000, "show_eval_warnings": False,
            "nonlin_conv_coeff": 0.1 * newton_scale(RTOL)}
    edges = [0.0] + [b for b in system.breakpoints() if 0.0 < b < t_end] + [t_end]
    segs = []
    for ta, tb in zip(edges[:-1], edges[1:]):
        pts = grid[(grid > ta) & (grid <= tb)]
        pts = pts if len(pts) and pts[-1] == tb else np.append(pts, tb)
        segs.append(ca.integrator("raw", "cvodes", dae, ta, list(pts), opts))
    x0 = system.x_start() / xn
    p0 = system.p_default

    def run() -> np.ndarray:
        x, out = x0, []
        for f in segs:
            xf = np.array(f(x0=x, p=p0)["xf"])
            out.append(xf)
            x = xf[:, -1]
        return np.hstack(out)
    return run


def compare(label: str, system: hn.System, t_end: float, n_points: int, reps: int, target: float,
            inputs: dict | None = None) -> None:
    grid = np.linspace(0.0, t_end, n_points)
    raw = raw_cvodes(system, t_end, grid)
    kw = dict(rtol=RTOL, atol=ATOL, n_points=n_points, inputs=inputs)
    path = system.states[0]
    t_sim = best(lambda: hn.simulate(system, t_end, **kw), reps)
    t_read = best(lambda: hn.simulate(system, t_end, **kw).values, reps)
    t_raw = best(raw, reps)
    res = hn.simulate(system, t_end, **kw)
    xr = raw()[:, -1] * np.where(system.x_nominal > 0, system.x_nominal, 1.0)
    err = np.max(np.abs(np.array([res.final(s) for s in system.states]) - xr) / np.maximum(np.abs(xr), 1e-300))
    ratio = t_sim / t_raw
    print(f"{label:28s}{t_raw * 1e3:10.2f}{t_sim * 1e3:10.2f}{t_read * 1e3:10.2f}{ratio:8.2f}x"
          f"{t_read / t_raw:8.2f}x  (target {target}x: {'ok' if ratio <= target else 'MISSED'}); "
          f"{int(res.stats.get('nsteps', 0))} steps, final-state rel. diff {err:.1e}")


def rhs_cost(system: hn.System, reps: int = 2000) -> tuple[float, float]:
    """Seconds per evaluation of the scaled rhs: the plain one of (t, xs, z, p, u) and the one
    simulate integrates (parameter-only part precomputed), both through ``Function.buffer``."""
    from hydronet.solvers.problem import FastCall
    from hydronet.solvers.simulate import _problem
    prob = _problem(system)
    ode_s, _ = prob.dae_functions()
    nx = system.nx
    xs = system.x_start() / prob.xn
    plain = FastCall(ode_s)
    plain.set(1, xs)
    plain.set(3, system.p_default)
    hoisted = getattr(prob, "hoisted", None)
    out = []
    for fc in (plain,):
        t0 = time.perf_counter()
        for _ in range(reps):
            fc()
        out.append((time.perf_counter() - t0) / reps)
    if hoisted is None:
        return out[0], float("nan")
    h = prob.hoisted()
    w = np.array(h.pre(system.p_default)).ravel()
    fc = FastCall(h.ode)
    fc.set(1, xs[:nx])
    fc.set(3, w)
    t0 = time.perf_counter()
    for _ in range(reps):
        fc()
    return out[0], (time.perf_counter() - t0) / reps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the 1000-volume chain")
    args = ap.parse_args()
    reps = args.reps
    print(f"{'case':28s}{'raw ms':>10s}{'sim ms':>10s}{'+read ms':>10s}{'sim/raw':>9s}{'+read/raw':>9s}")
    pcv = hn.compile(pcv_circuit())
    compare("(a) PCV bench 0.1 s, 1001 pt", pcv, PCV["t_end"], 1001, reps, 1.3)
    clutch = hn.compile(hn.circuits.get("clutch_actuation"))
    compare("(a) clutch 0.1 s, 501 pt", clutch, 0.1, 501, reps, 1.3)
    if not args.quick:
        big = hn.compile(chain(1000))
        compare("(b) chain1000 0.05 s, 501 pt", big, 0.05, 501, max(2, reps // 2), 2.0)
        plain, hoisted = rhs_cost(big)
        print(f"    chain1000 rhs evaluation: plain {plain * 1e6:.0f} us, as integrated {hoisted * 1e6:.0f} us")
    c100 = hn.compile(chain(100))
    t501 = best(lambda: hn.simulate(c100, 0.05, n_points=501)["v0.port.p"], 3 * reps)
    t7001 = best(lambda: hn.simulate(c100, 0.05, n_points=7001)["v0.port.p"], 3 * reps)
    n1 = hn.simulate(c100, 0.05, n_points=501).stats["nsteps"]
    n2 = hn.simulate(c100, 0.05, n_points=7001).stats["nsteps"]
    r = t7001 / t501
    print(f"(c) chain100 0.05 s: 501 pt {t501 * 1e3:.1f} ms ({n1:.0f} steps), 7001 pt {t7001 * 1e3:.1f} ms "
          f"({n2:.0f} steps), simulate and read a state: {r:.2f}x (target 1.3x: {'ok' if r <= 1.3 else 'MISSED'})")
    from hydronet.fmu.testmodels import series_orifices_circuit
    loop = hn.compile(series_orifices_circuit())
    kw = dict(n_points=2001, inputs={"src.u": 1e-4})
    t_sim = best(lambda: hn.simulate(loop, 0.1, **kw), reps)
    t_all = best(lambda: hn.simulate(loop, 0.1, **kw)["o1.b.p"], reps)
    print(f"(d) three-orifice loop 0.1 s, 2001 pt ({loop.nz} tear): simulate {t_sim * 1e3:.1f} ms, "
          f"+ outputs and tears {t_all * 1e3:.1f} ms: tears and outputs {(t_all - t_sim) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
