"""FMU benchmark: export time (cold compile and cached) and run time of the exported FMU versus the
native simulation of the same model, with the error of each against a tight reference.

Models: the FMU test circuits (hydronet.fmu.testmodels, compiled by hydronet.compile) and a chain of N volumes joined by orifices
(N = 10, 50) to show how export and run time grow with size.

Run:  python benchmarks/bench_fmu.py
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

import fmpy
from fmpy import extract, instantiate_fmu, read_model_description

import hydronet as hn
from hydronet.analysis.examples import orifice_chain as chain
from hydronet.fmu import export, last_export_info
from hydronet.fmu.reference import simulate_reference
from hydronet.fmu.testmodels import MODELS, build_model



def _best(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _cs_loop(path: Path, inputs: dict[str, float], t_end: float, step: float) -> tuple[float, dict]:
    """Wall time of a bare doStep loop (no recording) and the final state."""
    md = read_model_description(str(path))
    unzip = extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = instantiate_fmu(unzip, md, fmi_type="CoSimulation")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for k, v in inputs.items():
        fmu.setReal([vr[k]], [v])
    fmu.exitInitializationMode()
    n = int(round(t_end / step))
    t0 = time.perf_counter()
    for i in range(n):
        fmu.doStep(i * step, step)
    wall = time.perf_counter() - t0
    states = [v.name for v in md.modelVariables if v.causality in ("output", "local") and
              f"der({v.name})" in vr]
    final = dict(zip(states, fmu.getReal([vr[s] for s in states])))
    fmu.terminate()
    fmu.freeInstance()
    return wall, final


def main() -> None:
    os.environ["HYDRONET_FMU_CACHE"] = tempfile.mkdtemp(prefix="hn_bench_cache_")
    out = Path(tempfile.mkdtemp(prefix="hn_bench_fmu_"))
    cases = [(name, build_model(name), MODELS[name][1], MODELS[name][2]) for name in MODELS]
    for n in (10, 50):
        cases.append((f"chain{n}", hn.compile(chain(n)), {}, 0.05))
    rows = []
    for name, system, inputs, t_end in cases:
        t0 = time.perf_counter()
        path = export(system, out / f"{name}.fmu")
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        export(system, out / f"{name}_again.fmu")
        warm = time.perf_counter() - t0
        assert last_export_info().cached_binary
        ref = simulate_reference(system, t_end, rtol=1e-10, n_out=2, inputs=inputs)

        def me():
            return fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=t_end, relative_tolerance=1e-6,
                                     output_interval=t_end / 100, start_values=inputs, output=list(system.states))

        t_me = _best(me)
        r = me()
        err_me = max(abs(r[s][-1] - ref[s][-1]) / max(abs(ref[s]).max(), 1e-30) for s in system.states)
        t_native = _best(lambda: hn.simulate(system, t_end, rtol=1e-6, inputs=inputs or None, n_points=101))
        native = "hydronet.simulate"
        t_cs3, fin3 = _cs_loop(path, inputs, t_end, 1e-3)
        t_cs5, _ = _cs_loop(path, inputs, min(t_end, 0.02), 1e-5)
        err_cs = max(abs(fin3[s] - ref[s][-1]) / max(abs(ref[s]).max(), 1e-30) for s in system.states)
        rows.append((name, len(system.states), len(system.algebraics), cold, warm, t_me, t_native, native,
                     t_cs3, err_me, err_cs, t_cs5))
    print(f"{'model':<18} {'nx':>3} {'nz':>3} {'export':>8} {'cached':>8} {'ME fmpy':>9} {'native':>9} "
          f"{'ME/nat':>7} {'CS 1e-3':>9} {'err ME':>9} {'err CS':>9} {'CS 1e-5 (20ms)':>15}")
    for (name, nx, nz, cold, warm, t_me, t_nat, native, t_cs3, e_me, e_cs, t_cs5) in rows:
        print(f"{name:<18} {nx:>3} {nz:>3} {cold:8.3f} {warm:8.3f} {t_me:9.4f} {t_nat:9.4f} "
              f"{t_me / t_nat:7.2f} {t_cs3:9.4f} {e_me:9.1e} {e_cs:9.1e} {t_cs5:15.4f}   ({native})")
    print("times in s; ME via fmpy CVode rtol 1e-6 (Python callbacks), CS = bare doStep loop, "
          "embedded Rodas3 at the FMU default rtol 1e-6; errors: final state vs reference rtol 1e-10.")


if __name__ == "__main__":
    main()
