"""Line benchmark: compile and simulate cost against the number of modes, beside the naive ladder.

Scenario (both models): the ``water_hammer`` circuit's line -- supply 50 bar, 20 m x 20 mm oil line
(constant bulk modulus), a valve closing in 2 ms at t = 10 ms into a 1 bar tank, 0.2 s simulated
(cvodes, rtol 1e-6). The modal :class:`~hydronet.components.lines.Line` runs with n_modes in
``--modes``; the naive ladder is N pairs (Inductance l = L/N, Volume V = A L/N) with a laminar
Hagen-Poiseuille throttle per segment (its steady friction), N in ``--ladder``.

Per model: compile wall time, simulate wall time, number of states, and the accuracy of what a
water-hammer user reads: peak rise at the valve over rho c v0 and the period over 4L/c (the
period of the dissipative model is ~2 % above 4L/c for this line). Ratios are to the ladder with
the largest N (the issue measured 8 s for N = 200). Each case runs in this process, one after
another; timings are single runs on a shared machine (compare within one run only).

Run:  python benchmarks/bench_line.py [--modes 4,8,16,32] [--ladder 25,50,100,200] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import hydronet as hn
from hydronet.circuits.water_hammer import WATER_HAMMER_DEFAULTS, _steady_flow, hammer_metrics
from hydronet.components import Fluid, Inductance, PressureSource, Ramp, Tank, Throttle, VariableOrifice, Volume
from hydronet.components.lines import Line

V = {k: float(d[0]) for k, d in WATER_HAMMER_DEFAULTS.items()}


def _valve(c: hn.Circuit):
    valve = c.add("valve", VariableOrifice())
    closure = c.add("closure", Ramp(offset=V["A_valve"], height=-V["A_valve"], t0=V["t_close"],
                                    duration=V["T_close"], units={"y": "m^2"}))
    tank = c.add("tank", Tank(p=V["p_tank"]))
    c.connect(valve.b, tank.port)
    c.connect(closure.y, valve.A)
    return valve


def modal(n_modes: int) -> hn.Circuit:
    fluid = Fluid(Kp=0.0)
    c = hn.Circuit("modal", fluid=fluid)
    sup = c.add("supply", PressureSource(p=V["p_supply"]))
    line = c.add("line", Line(V["L"], V["D"], p0=V["p_supply"], q0=_steady_flow(V, fluid), n_modes=n_modes))
    valve = _valve(c)
    c.connect(sup.port, line.a)
    c.connect(line.b, valve.a)
    return c


def ladder(n: int) -> hn.Circuit:
    """Supply -> N x (Inductance, Throttle, Volume) -> valve; the valve end is the last volume."""
    c = hn.Circuit("ladder", fluid=Fluid(Kp=0.0))
    sup = c.add("supply", PressureSource(p=V["p_supply"]))
    area = math.pi * V["D"] ** 2 / 4
    node = sup.port
    for i in range(n):
        ind = c.add(f"l{i}", Inductance(l=V["L"] / n, A=area))
        thr = c.add(f"r{i}", Throttle(D=V["D"], l=V["L"] / n))
        vol = c.add(f"v{i}", Volume(V=area * V["L"] / n, p0=V["p_supply"]))
        c.connect(node, ind.a)
        c.connect(ind.b, thr.a)
        c.connect(thr.b, vol.port)
        node = vol.port
    valve = _valve(c)
    c.connect(node, valve.a)
    return c


def measure(name: str, circuit: hn.Circuit, pb_path: str) -> dict:
    t0 = time.perf_counter()
    system = hn.compile(circuit)
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = hn.simulate(system, 0.2, n_points=4001, init="steady", rtol=1e-6)
    t_sim = time.perf_counter() - t0

    class _View:                                    # hammer_metrics reads line.b.p and valve.a.q
        t = res.t

        def __getitem__(self, path):
            return res[pb_path] if path == "line.b.p" else res[path]
    m = hammer_metrics(_View(), L=V["L"], D=V["D"], t_close=V["t_close"])
    row = {"model": name, "states": system.nx, "compile_s": t_compile, "simulate_s": t_sim,
           "steps": int(res.stats.get("nsteps", 0)), "peak_over_joukowsky": m.peak_rise / m.joukowsky,
           "period_over_4L_c": m.period / m.period_theory}
    print(f"{name:14s} states {row['states']:5d}  compile {t_compile:7.2f} s  simulate {t_sim:7.2f} s  "
          f"steps {row['steps']:6d}  peak/Joukowsky {row['peak_over_joukowsky']:.4f}  "
          f"period/(4L/c) {row['period_over_4L_c']:.4f}", flush=True)
    return row


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="4,8,16,32", help="n_modes of the Line, comma separated")
    parser.add_argument("--ladder", default="25,50,100,200", help="N of the naive ladder, comma separated")
    parser.add_argument("--json", default=None, help="write the rows to this file")
    args = parser.parse_args(argv)
    rows = [measure(f"Line n={n}", modal(n), "line.b.p") for n in map(int, args.modes.split(",")) if n]
    ladders = [int(n) for n in args.ladder.split(",") if n]
    rows += [measure(f"ladder N={n}", ladder(n), f"v{n - 1}.port.p") for n in ladders]
    if ladders:
        ref = rows[-1]
        print(f"\nratios to {ref['model']} (compile, simulate):")
        for r in rows[:-1]:
            print(f"  {r['model']:14s} {r['compile_s'] / ref['compile_s']:7.3f}  {r['simulate_s'] / ref['simulate_s']:7.3f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return rows


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
