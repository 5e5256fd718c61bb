"""Monte Carlo tolerance study of the clutch fill: fill time and overshoot under +-5 % scatter.

Each run draws the clutch return spring (stiffness ``clutch.c_K`` and preload ``clutch.F_K0``),
the feed orifice area ``feed.A`` and the piston area ``clutch.A_K`` independently and uniformly
within +-5 % of their defaults, simulates the shift of ``clutch_actuation`` up to shortly after
the end of the fill plateau (t_ramp = 0.2 s, so 0.25 s is enough for the metrics) and reads off
the fill time (pulse start to kiss point) and the pressure overshoot after the kiss point
(:func:`hydronet.circuits.clutch_actuation.shift_metrics`). Writes a histogram of both.

Run: ``python examples/monte_carlo_clutch.py [--n 1000] [--workers N] [--seed 1] [--out mc.png]``
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet.circuits.clutch_actuation import shift_metrics

#: scattered parameters (relative half-width of the uniform scatter)
SCATTER = {"clutch.c_K": 0.05, "clutch.F_K0": 0.05, "feed.A": 0.05, "clutch.A_K": 0.05}
T_END = 0.25        # [s] fill pulse at 0.02 s, kiss point ~0.05..0.1 s, plateau read at 0.2 s
N_POINTS = 1001     # 0.25 ms output grid: the kiss time is interpolated between points


def draw_cases(system: hn.System, n: int, seed: int) -> list[dict[str, float]]:
    """``n`` cases, each parameter uniform in default * (1 +- rel)."""
    rng = np.random.default_rng(seed)
    nominal = {p: float(system.p_default[system.parameters.index(p)]) for p in SCATTER}
    draws = {p: nominal[p] * (1 + SCATTER[p] * rng.uniform(-1, 1, n)) for p in SCATTER}
    return [{p: float(draws[p][i]) for p in SCATTER} for i in range(n)]


def fill_time(res: hn.Result) -> float:
    """Fill time [s]."""
    return shift_metrics(res).fill_time


def overshoot(res: hn.Result) -> float:
    """Clutch pressure overshoot over the plateau within 30 ms of the kiss point [Pa]."""
    return shift_metrics(res).overshoot


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="number of runs (1000)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: automatic; 0: in process)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("monte_carlo_clutch.png"), help="histogram (PNG)")
    args = ap.parse_args(argv)
    system = hn.compile(hn.circuits.get("clutch_actuation"))
    cases = draw_cases(system, args.n, args.seed)
    t0 = time.perf_counter()
    ens = hn.simulate_many(system, cases, T_END, workers=args.workers, n_points=N_POINTS,
                           keep=["clutch.x_K", "clutch.p_K"])
    wall = time.perf_counter() - t0
    t_fill, over = ens.metric(fill_time, on_error="nan"), ens.metric(overshoot, on_error="nan")
    good = np.isfinite(t_fill) & np.isfinite(over)
    print(f"{args.n} runs of clutch_actuation in {wall:.1f} s ({ens.backend}, {ens.n_workers} workers); "
          f"{int(ens.ok.sum())} simulated, {int(good.sum())} reached the kiss point")
    for e in ens.failures[:5]:
        print(f"  failed: {e}")
    if not good.any():
        print("no run reached the kiss point", file=sys.stderr)
        return 1
    for name, v, k, unit in (("fill time", t_fill[good], 1e3, "ms"), ("overshoot", over[good], 1e-5, "bar")):
        lo, med, hi = np.percentile(v * k, [0.5, 50, 99.5])
        print(f"{name:10s} mean {np.mean(v) * k:8.3f} {unit}, std {np.std(v) * k:7.3f} {unit}, "
              f"median {med:8.3f}, 0.5..99.5 % {lo:8.3f} .. {hi:8.3f} {unit}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    bins = max(5, min(40, int(np.sqrt(good.sum()))))
    axes[0].hist(1e3 * t_fill[good], bins=bins, color="tab:blue", alpha=0.8)
    axes[0].set_xlabel("fill time [ms]")
    axes[1].hist(1e-5 * over[good], bins=bins, color="tab:orange", alpha=0.8)
    axes[1].set_xlabel("overshoot over the plateau [bar]")
    for a in axes:
        a.set_ylabel("runs")
        a.grid(True, alpha=0.3)
    fig.suptitle(f"clutch fill under +-5 % scatter of {', '.join(SCATTER)} ({int(good.sum())} runs)", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
