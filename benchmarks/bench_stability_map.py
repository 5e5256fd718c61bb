"""Benchmark: a 50 x 50 stability map of the pressure control valve.

Default circuit: the registered ``pressure_control_valve`` (thesis chapter 3; circular notches,
ideal edges, solenoid force 70 N, spool damping 10 N s/m), 3 states, stiff. Map axes: supply pressure 15..50 bar (followed
by continuation) x load orifice area 1e-8..3e-7 m^2. ``--circuit example`` maps the smaller
``hydronet.analysis.examples.pressure_valve_circuit`` over supply pressure x spool damping instead.

Prints: the cost of one operating point plus eigenvalues, the map's wall time with the serial
in-process loop, 1 and 2 worker processes (spawned pool, start-up included), and per grid point.

Run:  python benchmarks/bench_stability_map.py [--n 50] [--workers 1 2] [--plot map.png]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis.examples import pressure_valve_circuit


def _time_point(system, base: dict, n: int = 200) -> tuple[float, float, float]:
    """Seconds per operating point (warm-started), per linearization + eigenvalues, per cold solve."""
    op = hn.steady_state(system, params=base)
    t0 = time.perf_counter()
    for k in range(n):
        hn.steady_state(system, params={**base, "supply.p": 30e5 + 1e3 * k}, guess=op)
    t_ss = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n):
        an.linearize(system, op, inputs=[], outputs=[]).eig()
    t_eig = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for k in range(n // 4):
        hn.steady_state(system, params={**base, "supply.p": 30e5 + 1e3 * k})
    t_cold = (time.perf_counter() - t0) / (n // 4)
    return t_ss, t_eig, t_cold


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=50, help="grid points per axis (default 50)")
    ap.add_argument("--workers", type=int, nargs="*", default=[1, 2], help="pool sizes to time (default 1 2)")
    ap.add_argument("--no-serial", action="store_true", help="skip the in-process run")
    ap.add_argument("--plot", default=None, help="save the map's figure here")
    ap.add_argument("--circuit", choices=["pcv", "example"], default="pcv")
    args = ap.parse_args()

    if args.circuit == "pcv":
        system = hn.compile(hn.circuits.get("pressure_control_valve", geometry="circular", leakage=False))
        base = {"solenoid.offset": 70.0, "valve.d": 10.0}
        axes = ({"supply.p": np.linspace(15e5, 50e5, args.n)}, {"load.A": np.geomspace(1e-8, 3e-7, args.n)})
    else:
        system = hn.compile(pressure_valve_circuit())
        base = {}
        axes = ({"supply.p": np.linspace(25e5, 150e5, args.n)}, {"damper.d": np.linspace(1.0, 80.0, args.n)})
    t_ss, t_eig, t_cold = _time_point(system, base)

    rows = []
    ref = None
    runs = ([0] if not args.no_serial else []) + list(args.workers)
    for w in runs:
        m = an.stability_map(system, *axes, params=base, workers=w)
        if ref is None:
            ref = m
        same = np.array_equal(m.max_real, ref.max_real, equal_nan=True)
        rows.append((("serial (in process)" if w == 0 else f"{w} worker process{'es' if w > 1 else ''}"),
                     m.wall_time, m.time_per_point, float(np.mean(m.line_times)), same))

    n_pts = ref.max_real.size
    print(f"stability map of {system.name}: {args.n} x {args.n} = {n_pts} points "
          f"({ref.axes[0][0]} x {ref.axes[1][0]}), {system.nx} states; cpu_count = {os.cpu_count()}")
    print(f"  operating points found: {int(ref.ok.sum())}/{n_pts}, stable: {int(ref.stable.sum())}, "
          f"refined boundary crossings: {len(ref.crossings)}")
    print()
    print(f"  {'one operating point (warm start, continuation)':<52} {1e3 * t_ss:9.3f} ms")
    print(f"  {'one operating point (cold start)':<52} {1e3 * t_cold:9.3f} ms")
    print(f"  {'linearization + eigenvalues + participation':<52} {1e3 * t_eig:9.3f} ms")
    print(f"  {'sum per point (warm)':<52} {1e3 * (t_ss + t_eig):9.3f} ms")
    print()
    print(f"  {'run':<24} {'wall [s]':>10} {'per point [ms]':>15} {'per line [s]':>13} {'speed-up':>9}  same result")
    base = rows[0][1]
    for name, wall, per, line, same in rows:
        print(f"  {name:<24} {wall:>10.3f} {1e3 * per:>15.3f} {line:>13.3f} {base / wall:>9.2f}  {same}")
    if args.plot:
        ref.plot(args.plot)
        print(f"\n  figure: {args.plot}")


if __name__ == "__main__":
    main()
