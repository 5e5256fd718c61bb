"""Scaling benchmark: compile time and simulate time per integrator step against the number of
states N, for two network topologies built from library components.

- chain: FlowSource -> Volume - Orifice - Volume - ... - Volume - Orifice - Tank (N volumes,
  N orifices; tridiagonal Jacobian).
- grid: an n x n lattice of volumes (N = n^2), each joined to its right and lower neighbour by an
  orifice; a flow source feeds the corner (0, 0), an orifice drains the corner (n-1, n-1) into a
  tank (a 2-D Laplacian-like Jacobian, where a sparse factorization fills in).

Each size runs in its own process (clean memory, hard time limit). Compile time is the wall time
of ``hn.compile``. The cost per step is marginal: two simulations over a long horizon and a tiny
one (a few steps; repeat calls, so the scaled problem is already built), ``(wall_long - wall_short) /
(steps_long - steps_short)``; what is left, ``wall_long - steps_long * per_step``, is the fixed
cost of a simulate call (integrator construction, outputs). Log-log slopes are fitted for
N >= 100 (below that fixed overheads dominate): compile should grow at most like N log N
(slope ~1.1 over this range), the cost per step like N (slope ~1, sparse linear algebra).

Run:  python benchmarks/bench_scaling.py [plot.png] [--max-n 10000] [--timeout 60] [--kinds chain,grid]
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np

from hydronet.analysis.examples import orifice_chain as chain

CHAIN_SIZES = [10, 30, 100, 300, 1000, 3000, 10000]
GRID_SIDES = [3, 5, 10, 17, 32, 55, 100]      # N = 9, 25, 100, 289, 1024, 3025, 10000
T_LONG, T_SHORT = 0.05, 1e-5                  # simulated horizons [s]; the short one: a few steps
FIT_FROM = 100                                # fit slopes on N >= this



def grid(side: int):
    """side x side volumes, orifices to the right and lower neighbours; source at (0, 0), tank at
    the opposite corner."""
    import hydronet as hn
    from hydronet.components import FlowSource, Orifice, Tank, Volume
    c = hn.Circuit(f"grid{side}x{side}")
    node = {}
    for i in range(side):
        for j in range(side):
            node[i, j] = [c.add(f"v{i}_{j}", Volume(V=1e-5)).port]
    for i in range(side):
        for j in range(side):
            for di, dj, tag in ((0, 1, "h"), (1, 0, "v")):
                if i + di < side and j + dj < side:
                    o = c.add(f"o{tag}{i}_{j}", Orifice(A=4e-6))
                    node[i, j].append(o.a)
                    node[i + di, j + dj].append(o.b)
    node[0, 0].append(c.add("src", FlowSource(q=1e-4)).port)
    drain = c.add("drain", Orifice(A=4e-6))
    node[side - 1, side - 1].append(drain.a)
    c.connect(drain.b, c.add("tank", Tank(p=1e5)).port)
    for ports in node.values():
        c.connect(*ports)
    return c


def run_case(kind: str, size: int) -> dict:
    """Compile and simulate one circuit; the child process prints this dict as JSON."""
    import hydronet as hn
    circuit = chain(size) if kind == "chain" else grid(size)
    t0 = time.perf_counter()
    system = hn.compile(circuit)
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    hn.simulate(system, T_LONG, n_points=11)
    t_first = time.perf_counter() - t0

    def timed(t_end: float) -> tuple[float, float]:
        best, steps = math.inf, 0.0
        for _ in range(3 if t_first < 1.0 else 1):      # best of 3 where it is cheap
            t0 = time.perf_counter()
            res = hn.simulate(system, t_end, n_points=11)
            best, steps = min(best, time.perf_counter() - t0), float(res.stats.get("nsteps", 0))
        return best, steps

    w_long, s_long = timed(T_LONG)
    w_short, s_short = timed(T_SHORT)
    if s_long - s_short >= 0.5 * s_long and w_long > w_short:
        per_step = (w_long - w_short) / (s_long - s_short)
    else:                      # horizons too alike in step count: plain average
        per_step = w_long / max(s_long, 1.0)
    return {"kind": kind, "size": size, "N": system.nx, "nz": system.nz, "compile": t_compile,
            "first_sim": t_first, "sim": w_long, "steps": s_long, "per_step": per_step,
            "fixed": max(w_long - s_long * per_step, 0.0)}


def _child(kind: str, size: int, timeout: float) -> tuple[dict | None, str]:
    cmd = [sys.executable, __file__, "--case", kind, str(size)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, f"> {timeout:g} s (timed out)"
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ["?"])[-1]
        return None, f"failed: {tail[:120]}"
    return json.loads(out.stdout.strip().splitlines()[-1]), ""


def _slope(ns, ts) -> float:
    pts = [(n, t) for n, t in zip(ns, ts) if n >= FIT_FROM and t > 0]
    if len(pts) < 2:
        return math.nan
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def _plot(rows: dict[str, list[dict]], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, title in ((axes[0], "compile", "compile time [s]"), (axes[1], "per_step", "simulate time per step [s]")):
        for kind, rs in rows.items():
            if rs:
                ax.loglog([r["N"] for r in rs], [r[key] for r in rs], "o-", label=kind)
        allr = [r for rs in rows.values() for r in rs]
        if allr:
            n = np.array([min(r["N"] for r in allr), max(r["N"] for r in allr)], dtype=float)
            ref = max(allr, key=lambda r: r["N"])[key]
            for k, style in ((1, "k--"), (2, "k:")):
                ax.loglog(n, ref * (n / n[-1]) ** k, style, lw=0.8, label=f"slope {k}")
        ax.set_xlabel("states N")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plot", nargs="?", default="bench_scaling.png", help="PNG to write (default bench_scaling.png)")
    ap.add_argument("--max-n", type=int, default=10000, help="largest number of states (default 10000)")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="seconds per size (compile + simulations); larger sizes are skipped after one exceeds it")
    ap.add_argument("--kinds", default="chain,grid", help="comma-separated: chain, grid")
    ap.add_argument("--case", nargs=2, metavar=("KIND", "SIZE"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case[0], int(args.case[1]))))
        return

    sizes = {"chain": [n for n in CHAIN_SIZES if n <= args.max_n],
             "grid": [s for s in GRID_SIDES if s * s <= args.max_n]}
    rows: dict[str, list[dict]] = {}
    head = f"{'circuit':14s}{'N':>7s}{'compile s':>11s}{'x prev':>8s}{'1st sim s':>11s}{'sim s':>9s}" \
           f"{'steps':>7s}{'s/step':>11s}{'x prev':>8s}{'fixed s':>9s}"
    print(head)
    print("-" * len(head))
    notes = []
    for kind in [k.strip() for k in args.kinds.split(",") if k.strip()]:
        rows[kind] = []
        for size in sizes[kind]:
            r, why = _child(kind, size, args.timeout)
            label = f"{kind}{size}" if kind == "chain" else f"grid{size}x{size}"
            if r is None:
                n = size if kind == "chain" else size * size
                print(f"{label:14s}{n:7d}  {why}")
                skipped = [s for s in sizes[kind] if s > size]
                if skipped:
                    notes.append(f"{kind}: N = {n} {why}; skipped larger sizes " +
                                 ", ".join(str(s if kind == 'chain' else s * s) for s in skipped))
                break
            prev = rows[kind][-1] if rows[kind] else None
            rc = f"{r['compile'] / prev['compile']:8.2f}" if prev else f"{'':8s}"
            rs = f"{r['per_step'] / prev['per_step']:8.2f}" if prev else f"{'':8s}"
            print(f"{label:14s}{r['N']:7d}{r['compile']:11.3f}{rc}{r['first_sim']:11.3f}{r['sim']:9.3f}"
                  f"{r['steps']:7.0f}{r['per_step']:11.2e}{rs}{r['fixed']:9.3f}")
            rows[kind].append(r)
            sys.stdout.flush()
    print()
    for note in notes:
        print("note:", note)
    print(f"log-log slopes (N >= {FIT_FROM}; 1 = linear, N log N ~ 1.1, 2 = quadratic):")
    for kind, rs in rows.items():
        ns = [r["N"] for r in rs]
        print(f"  {kind:6s} compile {_slope(ns, [r['compile'] for r in rs]):5.2f}   "
              f"per step {_slope(ns, [r['per_step'] for r in rs]):5.2f}   "
              f"simulate fixed cost {_slope(ns, [r['fixed'] for r in rs]):5.2f}")
    for kind, rs in rows.items():
        big = [r for r in rs if r["N"] >= 10000]
        if big:
            print(f"  {kind}: {big[0]['N']} states compile in {big[0]['compile']:.1f} s (target < 30 s)")
    if any(rows.values()):
        _plot(rows, args.plot)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
