"""A PI pressure controller as an FMU, co-simulated with the pressure control valve circuit.

The controller is a signal-only hydronet circuit, ``setpoint`` (Constant, the pressure setpoint
[Pa], FMU parameter ``setpoint.k``) -> ``error`` (Feedback: setpoint - measured pressure; the FMU
input ``error.u2`` [Pa]) -> ``pi`` (LimPI, output ``pi.y``: the solenoid force [N], limited to
0..150 N with anti-windup), exported as a Co-Simulation FMU. The plant is the registered
``pressure_control_valve`` circuit with its solenoid force ``valve.F_M`` left as an input and a
PressureSensor on the consumer volume. Three runs of the same closed loop:

(a) hydronet: the controller FMU as an FMUBlock in the plant circuit (sample-and-hold at the
    communication step, the plant integrated by CVODES);
(b) hydronet, native: the same controller as LimPI components in the circuit (continuous, no
    sampling): the reference that (a) approaches as the step shrinks (first order in the step);
(c) both as FMUs, plant exported with ``valve.F_M`` as FMU input, by the fixed-step master loop
    below (fmpy). It exchanges in the same order as hydronet (plant outputs at t_k -> controller
    input, controller output -> plant input, then both doStep), so (a) and (c) hold the same
    values over the same steps and differ only by the plant integrators' tolerances. With ecospy
    (Vico libecos), when it is installed, as well: libecos is a Jacobi master (outputs transferred
    after all FMUs stepped), so the controller's proportional path reaches the plant one step
    later; it agrees with a Jacobi fmpy loop to round-off and with (a) to first order in the step.

    python examples/fmu_cosimulation.py --out out/ [--step 1e-4] [--fmi 2.0]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import hydronet as hn
from hydronet.components import Constant, Feedback, LimPI, PressureSensor

#: controller settings: setpoint [Pa], gain [N/Pa], integral time [s], force limits [N]
SETPOINT = 12e5
K = 2e-5
TI = 2e-3
F_MIN, F_MAX = 0.0, 150.0
T_END = 0.06
STEP = 1e-4
#: FMU names of the controller's and the plant's interface
CTRL_IN, CTRL_OUT = "error.u2", "pi.y"
PLANT_IN, PLANT_OUT = "valve.F_M", "consumer.port.p"


def add_controller(c: hn.Circuit, setpoint: float = SETPOINT) -> tuple[Any, Any]:
    """Add the PI pressure controller to ``c``; returns (measured-pressure input, force output)."""
    sp = c.add("setpoint", Constant(k=setpoint))
    err = c.add("error", Feedback())
    pi = c.add("pi", LimPI(K=K, Ti=TI, y_min=F_MIN, y_max=F_MAX))
    c.connect(sp.y, err.u1)
    c.connect(err.y, pi.u)
    return err.u2, pi.y


def controller_circuit(setpoint: float = SETPOINT) -> hn.Circuit:
    """The controller alone: input ``error.u2`` (measured pressure [Pa]), output ``pi.y`` (force [N])."""
    c = hn.Circuit("pressure_pi", description="PI pressure controller: measured pressure [Pa] -> solenoid force [N]")
    add_controller(c, setpoint)
    return c


def plant_circuit() -> tuple[hn.Circuit, Any]:
    """The valve circuit with ``valve.F_M`` unconnected and a pressure sensor on the consumer."""
    c = hn.circuits.get("pressure_control_valve", solenoid="input")
    sensor = c.add("sensor", PressureSensor())
    c.connect(sensor.port, c.consumer.port)
    return c, sensor


def native_loop(setpoint: float = SETPOINT) -> hn.Circuit:
    """(b): plant plus the native controller components."""
    c, sensor = plant_circuit()
    p_in, f_out = add_controller(c, setpoint)
    c.connect(sensor.p, p_in)
    c.connect(f_out, c.valve.F_M)
    return c


def fmu_block_loop(controller_fmu: str | Path, step: float, parameters: dict | None = None) -> hn.Circuit:
    """(a): plant plus the controller FMU as an FMUBlock."""
    from hydronet.fmu import FMUBlock
    c, sensor = plant_circuit()
    block = FMUBlock(controller_fmu, parameters=parameters, step=step, ports={CTRL_IN: "p", CTRL_OUT: "F"})
    ctrl = c.add("ctrl", block.component())
    c.connect(sensor.p, ctrl.p)
    c.connect(ctrl.F, c.valve.F_M)
    return c


def export_fmus(folder: str | Path, fmi_version: str = "2.0") -> tuple[Path, Path]:
    """Export the controller and the plant (input ``valve.F_M``) as Co-Simulation FMUs."""
    from hydronet.fmu import export
    folder = Path(folder)
    v = fmi_version[0]
    ctrl = export(hn.compile(controller_circuit()), folder / f"pressure_pi_fmi{v}.fmu", fmi_version=fmi_version,
                  kinds=["CoSimulation"], outputs=[CTRL_OUT], description="PI pressure controller")
    plant = export(hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input")),
                   folder / f"pcv_plant_fmi{v}.fmu", fmi_version=fmi_version, kinds=["CoSimulation"],
                   outputs=[PLANT_OUT, "valve.x"], rtol=1e-8, description="pressure control valve plant")
    return ctrl, plant


def run_hydronet(circuit: hn.Circuit, step: float, t_end: float = T_END, force: str = "valve.F_M") -> dict:
    """Simulate with hydronet on the communication grid; p [Pa], x [m], F [N] (F at t_k: the controller output exchanged at t_k)."""
    system = hn.compile(circuit)
    n = int(round(t_end / step))
    grid = np.linspace(0.0, n * step, n + 1)
    t0 = time.perf_counter()
    res = hn.simulate(system, float(grid[-1]), t_eval=grid, rtol=1e-8, atol=1e-10)
    return {"time": res.t, "p": res[PLANT_OUT], "x": res["valve.x"], "F": res[force],
            "seconds": time.perf_counter() - t0}


class _Slave:
    """An FMI 2.0 or 3.0 Co-Simulation instance with name-based get/set (fmpy)."""

    def __init__(self, path: str | Path, parameters: dict | None = None) -> None:
        import fmpy
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave
        md = fmpy.read_model_description(str(path))
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.unzipdir = fmpy.extract(str(path))
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=self.unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName=md.modelName)
        self.fmu.instantiate()
        for name, value in (parameters or {}).items():
            self.set(name, value)
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, name: str) -> float:
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([self.vr[name]])[0]

    def set(self, name: str, value: float) -> None:
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([self.vr[name]], [float(value)])

    def close(self) -> None:
        import shutil
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def run_fmpy_master(plant_fmu: str | Path, controller_fmu: str | Path, step: float, t_end: float = T_END,
                    order: str = "gauss-seidel") -> dict:
    """(c): a fixed-step master loop over the two FMUs.

    ``order="gauss-seidel"``: at t_k the plant output goes to the controller, the controller output
    (direct feed-through of the proportional part) to the plant, then both step -- what hydronet's
    ``FMUBlock(order="jacobi")`` (the default) does: the exchange at t_k is sequential, the steps are
    parallel from the values at t_k. ``order="jacobi"`` here: both outputs are read after both stepped
    and transferred together (libecos' order; the feed-through reaches the plant one step late).
    ``FMUBlock(order="gauss-seidel")`` (the FMU steps first, the plant holds its output at t_k+1) has
    no counterpart here. ``F`` is the force exchanged at ``t_k`` (what hydronet records at ``t_k``).
    """
    if order not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"order must be 'gauss-seidel' or 'jacobi', got {order!r}")
    plant, ctrl = _Slave(plant_fmu), _Slave(controller_fmu)
    n = int(round(t_end / step))
    out = {k: np.zeros(n + 1) for k in ("time", "p", "x", "F")}
    t0 = time.perf_counter()
    try:
        ctrl.set(CTRL_IN, plant.get(PLANT_OUT))
        plant.set(PLANT_IN, ctrl.get(CTRL_OUT))
        for k in range(n + 1):
            t = k * step
            if order == "gauss-seidel":
                ctrl.set(CTRL_IN, plant.get(PLANT_OUT))
                plant.set(PLANT_IN, ctrl.get(CTRL_OUT))
            out["time"][k], out["p"][k], out["x"][k] = t, plant.get(PLANT_OUT), plant.get("valve.x")
            out["F"][k] = ctrl.get(CTRL_OUT)
            if k == n:
                break
            plant.fmu.doStep(t, step)
            ctrl.fmu.doStep(t, step)
            if order == "jacobi":
                p_new, f_new = plant.get(PLANT_OUT), ctrl.get(CTRL_OUT)
                ctrl.set(CTRL_IN, p_new)
                plant.set(PLANT_IN, f_new)
    finally:
        plant.close()
        ctrl.close()
    out["seconds"] = time.perf_counter() - t0
    return out


def run_ecospy(plant_fmu: str | Path, controller_fmu: str | Path, step: float, t_end: float = T_END) -> dict:
    """(c) with ecospy (Vico libecos, FMI 2.0); raises ImportError/OSError when it cannot load."""
    from ecospy import EcosSimulation, EcosSimulationStructure
    ss = EcosSimulationStructure()
    ss.add_model("plant", str(plant_fmu))
    ss.add_model("ctrl", str(controller_fmu))
    ss.make_real_connection(f"plant::{PLANT_OUT}", f"ctrl::{CTRL_IN}")
    ss.make_real_connection(f"ctrl::{CTRL_OUT}", f"plant::{PLANT_IN}")
    sim = EcosSimulation(structure=ss, step_size=step)
    n = int(round(t_end / step))
    out = {k: np.zeros(n + 1) for k in ("time", "p", "x", "F")}
    t0 = time.perf_counter()
    sim.init()
    try:
        for k in range(n + 1):
            out["time"][k] = sim.get_time()
            out["p"][k] = sim.get_real(f"plant::{PLANT_OUT}")
            out["x"][k] = sim.get_real("plant::valve.x")
            out["F"][k] = sim.get_real(f"ctrl::{CTRL_OUT}")
            if k < n:
                sim.step()
    finally:
        sim.terminate()
    out["seconds"] = time.perf_counter() - t0
    return out


def difference(a: dict, b: dict, key: str = "p") -> float:
    """max |a - b| / max |b| of one trajectory on the common grid."""
    if len(a[key]) != len(b[key]) or not np.allclose(a["time"], b["time"], atol=1e-9):
        raise ValueError("the runs must share the communication grid")
    return float(np.max(np.abs(np.asarray(a[key]) - b[key])) / np.max(np.abs(b[key])))


def run_all(folder: str | Path, step: float = STEP, fmi_version: str = "2.0", ecospy: bool = True) -> dict:
    """Export, run (a), (b), (c) and return the trajectories and the differences."""
    ctrl_fmu, plant_fmu = export_fmus(folder, fmi_version)
    runs = {"a_hydronet_fmublock": run_hydronet(fmu_block_loop(ctrl_fmu, step), step),
            "b_hydronet_native": run_hydronet(native_loop(), step),
            "c_fmpy_master": run_fmpy_master(plant_fmu, ctrl_fmu, step)}
    a = runs["a_hydronet_fmublock"]
    summary: dict[str, Any] = {"step": step, "fmi_version": fmi_version,
                               "a_vs_b_p": difference(a, runs["b_hydronet_native"]),
                               "a_vs_c_p": difference(a, runs["c_fmpy_master"]),
                               "a_vs_c_x": difference(a, runs["c_fmpy_master"], "x"),
                               "p_final_bar": float(a["p"][-1] / 1e5)}
    if ecospy and fmi_version == "2.0":
        try:
            runs["c_ecospy"] = run_ecospy(plant_fmu, ctrl_fmu, step)
        except (ImportError, OSError) as exc:
            summary["ecospy"] = f"not run: {exc}"
        else:
            runs["c_fmpy_jacobi"] = run_fmpy_master(plant_fmu, ctrl_fmu, step, order="jacobi")
            summary["ecospy_vs_fmpy_jacobi_p"] = difference(runs["c_ecospy"], runs["c_fmpy_jacobi"])
            summary["a_vs_ecospy_p"] = difference(a, runs["c_ecospy"])
    summary["seconds"] = {k: round(r["seconds"], 4) for k, r in runs.items()}
    return {"runs": runs, "summary": summary, "fmus": (ctrl_fmu, plant_fmu)}


def plot(runs: dict, file: str | Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    styles = {"a_hydronet_fmublock": ("C0", "-", 2.5), "b_hydronet_native": ("0.5", ":", 2.0),
              "c_fmpy_master": ("C3", "--", 1.2), "c_ecospy": ("C2", "-.", 1.0)}
    for name, r in runs.items():
        if name not in styles:
            continue
        color, ls, lw = styles[name]
        ax1.plot(r["time"] * 1e3, r["p"] / 1e5, ls, color=color, lw=lw, label=name)
        ax2.step(r["time"] * 1e3, r["F"], ls, color=color, lw=lw, where="post" if name.startswith("c") else "pre")
    ax1.axhline(SETPOINT / 1e5, color="k", lw=0.6)
    ax1.set_ylabel("consumer pressure [bar]")
    ax2.set_ylabel("solenoid force [N]")
    ax2.set_xlabel("time [ms]")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    Path(file).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(file, dpi=110)
    plt.close(fig)
    return Path(file)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("fmu_cosimulation"), help="folder for the FMUs and the plot")
    ap.add_argument("--step", type=float, default=STEP, help="communication step [s]")
    ap.add_argument("--fmi", default="2.0", choices=["2.0", "3.0"])
    ap.add_argument("--no-ecospy", action="store_true", help="skip the ecospy run")
    args = ap.parse_args(argv)
    result = run_all(args.out, args.step, args.fmi, ecospy=not args.no_ecospy)
    png = plot(result["runs"], args.out / "fmu_cosimulation.png")
    print(f"wrote {result['fmus'][0]}, {result['fmus'][1]}, {png}")
    print(json.dumps(result["summary"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
