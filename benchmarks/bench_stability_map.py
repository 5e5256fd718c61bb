"""Benchmark: a 50 x 50 stability map of the pressure control valve.

Default circuit: the registered ``pressure_control_valve`` (thesis chapter 3; circular notches,
ideal edges, solenoid force 70 N, spool damping 10 N s/m), 3 states, stiff. Map axes: supply pressure 15..50 bar (followed
by continuation) x load orifice area 1e-8..3e-7 m^2. ``--circuit example`` maps the smaller
``hydronet.analysis.examples.pressure_valve_circuit`` over supply pressure x spool damping instead.

Prints: the cost of one operating point plus eigenvalues; the map's wall time side by side with
the point-by-point reference (each point ``steady_state`` + ``linearize(...).eig()``, as
``stability_map`` did before batching; in process and on 2 spawned worker processes, start-up
included) and with the batched ``stability_map`` in process (``workers=0``), automatic
(``workers=None``) and on 1 and 2 worker processes; the largest deviation of the batched results
from the reference (eigenvalues, states, crossings) and whether the classification is identical.

Run:  python benchmarks/bench_stability_map.py [--n 50] [--workers 1 2] [--repeat 3] [--plot map.png]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis.continuation import _with_value, follow_branch
from hydronet.analysis.examples import pressure_valve_circuit
from hydronet.parallel import run_tasks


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


# --------------------------------------------------------------------------------------------
# reference: one line point by point (follow_branch, then linearize + eig per point, Brent on
# max_real with steady_state per evaluation)


def _reference_line(system, task: tuple) -> tuple:
    follow, values, fixed, inputs, refine_tol = task
    n = len(values)
    mr, fr = np.full(n, np.nan), np.full(n, np.nan)
    xs = np.full((n, system.nx), np.nan)
    branch = follow_branch(system, follow, values, params=fixed, inputs=inputs)

    def evaluate(op):
        modes = an.linearize(system, op, inputs=[], outputs=[]).eig()
        return modes.max_real, modes.dominant.frequency

    for j, op in enumerate(branch.points):
        if op is not None:
            mr[j], fr[j] = evaluate(op)
            xs[j] = op.x
    from scipy.optimize import brentq
    kind = "parameter" if follow in system.parameters else "input"
    crossings = []
    for j in range(n - 1):
        a, b = mr[j], mr[j + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or (a < 0) == (b < 0):
            continue
        guess = {"op": branch.points[j]}

        def fun(lam):
            pr, inp = _with_value(follow, kind, lam, fixed, inputs)
            guess["op"] = hn.steady_state(system, params=pr, inputs=inp, guess=guess["op"])
            return evaluate(guess["op"])[0]
        crossings.append(brentq(fun, values[j], values[j + 1], xtol=refine_tol * abs(values[j + 1] - values[j]),
                                rtol=1e-12, maxiter=60))
    return mr, fr, xs, crossings


def _reference_map(system, axes, base, workers: int):
    (fpath, fvals), (opath, ovals) = [(p, np.asarray(v, float)) for a in axes for p, v in a.items()]
    t0 = time.perf_counter()
    tasks = [(fpath, fvals, {**base, opath: float(v)}, {}, 1e-6) for v in ovals]
    res, _, _ = run_tasks(system, _reference_line, tasks, workers=workers)
    wall = time.perf_counter() - t0
    mr = np.stack([r[0] for r in res], axis=1)
    fr = np.stack([r[1] for r in res], axis=1)
    xs = np.stack([r[2] for r in res], axis=1)
    cr = np.array([[c, v] for r, v in zip(res, ovals) for c in r[3]]).reshape(-1, 2)
    return wall, mr, fr, xs, cr


def _rel(a, b, floor=0.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return np.inf
    return float(np.nanmax(np.abs(a - b) / np.maximum(np.abs(b), floor))) if a.size else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=50, help="grid points per axis (default 50)")
    ap.add_argument("--workers", type=int, nargs="*", default=[1, 2], help="pool sizes to time (default 1 2)")
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions of each batched run (best kept)")
    ap.add_argument("--no-reference", action="store_true", help="skip the point-by-point reference runs")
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
    if not args.no_reference:
        for w in (0, 2):
            wall, mr, fr, xs, cr = _reference_map(system, axes, base, w)
            ref = ref or (mr, fr, xs, cr)
            rows.append((f"point by point, {'in process' if w == 0 else f'{w} workers'}", wall, None))
    runs = [("batched, in process", 0), ("batched, workers=None", None)] + [
        (f"batched, {w} worker process{'es' if w > 1 else ''}", w) for w in args.workers]
    first = None
    for name, w in runs:
        best = None
        for _ in range(args.repeat if w in (0, None) else 1):
            m = an.stability_map(system, *axes, params=base, workers=w)
            best = m if best is None or m.wall_time < best.wall_time else best
        first = first or best
        same = (np.array_equal(best.max_real, first.max_real) and np.array_equal(best.states, first.states)
                and np.array_equal(best.crossings, first.crossings))
        rows.append((f"{name} ({best.backend})", best.wall_time, same))

    n_pts = first.max_real.size
    print(f"stability map of {system.name}: {args.n} x {args.n} = {n_pts} points "
          f"({first.axes[0][0]} x {first.axes[1][0]}), {system.nx} states; cpu_count = {os.cpu_count()}")
    print(f"  operating points found: {int(first.ok.sum())}/{n_pts}, stable: {int(first.stable.sum())}, "
          f"refined boundary crossings: {len(first.crossings)}")
    print()
    print(f"  {'one operating point (steady_state, warm start)':<52} {1e3 * t_ss:9.3f} ms")
    print(f"  {'one operating point (steady_state, cold start)':<52} {1e3 * t_cold:9.3f} ms")
    print(f"  {'linearize + eig (with participation)':<52} {1e3 * t_eig:9.3f} ms")
    print()
    print(f"  {'run':<46} {'wall [s]':>9} {'per point [ms]':>15} {'speed-up':>9}  same as batched in process")
    t_base = rows[0][1]
    for name, wall, same in rows:
        print(f"  {name:<46} {wall:>9.3f} {1e3 * wall / n_pts:>15.4f} {t_base / wall:>9.2f}  "
              f"{'' if same is None else same}")
    if ref is not None:
        mr, fr, xs, cr = ref
        scale_x = np.where(system.x_nominal > 0, system.x_nominal, 1.0)
        print()
        print("  batched vs point by point (in process):")
        print(f"    max_real   largest relative deviation {_rel(first.max_real, mr):.2e}")
        print(f"    frequency  largest relative deviation {_rel(first.frequency, fr, 1e-300):.2e} "
              f"(of nonzero; 0 Hz agree: {np.array_equal(first.frequency == 0, fr == 0)})")
        print(f"    states     largest deviation / nominal {np.nanmax(np.abs(first.states - xs) / scale_x):.2e}")
        print(f"    crossings  largest deviation / grid step {_crossing_dev(first, cr):.2e} "
              f"({len(first.crossings)} vs {len(cr)})")
        print(f"    stable/unstable classification identical: {np.array_equal(first.max_real < 0, mr < 0)}")
    if args.plot:
        first.plot(args.plot)
        print(f"\n  figure: {args.plot}")


def _crossing_dev(m, cr: np.ndarray) -> float:
    if m.crossings.shape != cr.shape:
        return np.inf
    step = np.diff(m.axes[0][1]).mean()
    return float(np.max(np.abs(np.sort(m.crossings[:, 0]) - np.sort(cr[:, 0])), initial=0.0) / step)


if __name__ == "__main__":
    main()
