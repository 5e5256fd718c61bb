"""Transient ensemble of the pressure control valve: in process (serial, threads) vs 2 worker
processes vs a 2-worker Dask LocalCluster. Prints seconds, ratios to serial, and checks that every
backend gives bit-identical trajectories.

Run: ``python benchmarks/bench_ensemble.py [--n 1000]``
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import hydronet as hn

KEEP = ["consumer.port.p", "valve.x"]


def cases(system: hn.System, n: int, seed: int = 3) -> list[dict[str, float]]:
    """Load area and spool damping scattered uniformly by +-5 %."""
    rng = np.random.default_rng(seed)
    a0 = float(system.p_default[system.parameters.index("load.A")])
    d0 = float(system.p_default[system.parameters.index("valve.d")])
    return [{"load.A": a0 * (1 + 0.05 * rng.uniform(-1, 1)), "valve.d": d0 * (1 + 0.05 * rng.uniform(-1, 1))}
            for _ in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    n = ap.parse_args().n
    circuit = hn.circuits.get("pressure_control_valve")
    system = hn.compile(circuit)
    t_end, kw = circuit.metadata["t_end"], dict(n_points=circuit.metadata["n_points"], keep=KEEP, progress=False)
    cs = cases(system, n)
    runs = {}

    def timed(label, **extra):
        t0 = time.perf_counter()
        runs[label] = hn.simulate_many(system, cs, t_end, **kw, **extra)
        return time.perf_counter() - t0

    secs = {"in process, serial": timed("in process, serial", workers=0, threads=1),
            "in process, 2 threads": timed("in process, 2 threads", workers=0, threads=2),
            "2 worker processes": timed("2 worker processes", workers=2)}
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, Client(cl) as c:
        c.run(lambda: None)
        secs["Dask LocalCluster, 2 workers"] = timed("Dask LocalCluster, 2 workers", client=c)
    ref = runs["in process, serial"]
    base = secs["in process, serial"]
    print(f"{n} runs of pressure_control_valve to t = {t_end} s ({int(ref.ok.sum())} ok)")
    for label, s in secs.items():
        same = all((a is None and b is None) or np.array_equal(a.values, b.values)
                   for a, b in zip(ref.results, runs[label].results))
        print(f"  {label:30s} {s:7.2f} s   speed-up x{base / s:5.2f}   identical: {same}")


if __name__ == "__main__":
    main()
