"""Estimators on the thesis' clutch identification case (chapter 10 [R]): the UKF with its sigma
points looped in Python against one mapped integrator call (ratio printed, results compared), then
EKF, iterated EKF, UKF and the batch fits side by side (accuracy and wall time).

Run: ``python benchmarks/bench_estimation.py [--quick] [--seed N]`` (several minutes on 2 cores;
``--quick``: only the UKF timing). One run each: wall times on a shared machine scatter by tens of
percent, so read the ratio, not the digits.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

import hydronet as hn
from hydronet.estimation import UnscentedKalmanFilter
from hydronet.estimation import thesis_case as tc

CHOSEN = ["clutch.F_K0", "clutch.x_fill", "clutch.G_leak", "fluid.E0"]
P = "clutch.p_K"


def ukf_timing(system, t, y) -> None:
    """Looped against batched sigma points (1 and 2 threads): wall time of each, ratio, largest
    difference. The integrations are the work (3 ms per point and interval in free travel, 25-40
    ms after the kiss point), so batching gains what idle cores give, not more."""
    g, fixed = tc.guesses(CHOSEN)
    runs = {}
    for label, batched, threads in (("looped", False, 1), ("mapped, 1 thread", True, 1), ("mapped, 2 threads", True, 2)):
        f = UnscentedKalmanFilter(system, [P], params={p: (v, 0.3 * v) for p, v in g.items()},
                                  measurement_noise={P: tc.SIGMA_P}, fixed=fixed, batched=batched, threads=threads)
        f.run(t[:3], {P: y[P][:3]})                  # build the integrators outside the timing
        t0 = time.perf_counter()
        runs[label] = (f.run(t, {P: y[P]}), time.perf_counter() - t0)
    loop, tl = runs["looped"]
    print(f"UKF, {len(t)} samples, {2 * (system.nx + len(CHOSEN)) + 1} sigma points "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):")
    for label, (est, tm) in runs.items():
        diff = max(float(np.max(np.abs(est[p] - loop[p]) / np.abs(loop[p]))) for p in CHOSEN)
        print(f"  {label:18s} {tm:6.2f} s   ratio looped/this {tl / tm:5.2f}   largest relative difference "
              f"of the estimates from the looped run {diff:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the UKF looped/batched timing")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    system = hn.compile(tc.clutch_fill_circuit())
    t = np.arange(0.0, tc.T_END + 1e-12, tc.DT)
    y, _ = tc.measurements(system, t, seed=args.seed)
    ukf_timing(system, t, y)
    if args.quick:
        return
    print(f"\nside by side from ±30 % guesses, pressure only ({len(t)} samples at {1 / tc.DT:.0f} Hz):")
    rows = tc.compare(system, t, y, CHOSEN, [P])
    print(tc.table(rows, CHOSEN))


if __name__ == "__main__":
    main()
