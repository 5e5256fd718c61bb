"""MIMO control of the transmission (thesis chapter 9, reference section 9 [R]): input-output
linearization with the decoupling matrix, linear tracking loops, and the unknown loads estimated
by a disturbance observer and by a PI observer for offset-free tracking.

Run ``python examples/transmission_control.py [outdir]``; prints the numbers and writes
``transmission_steps.png`` (decoupled steps), ``transmission_demand.png`` (demand step with and
without observers) and ``transmission_robustness.png`` (secondary orifice +-20 %).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits import transmission as T
from hydronet.components import Constant, Step
from hydronet.control.disturbance import DisturbanceObserver, NominalDisturbance, PIObserver
from hydronet.util import save_figure

P_K, Q_SEC = 11e5, 3.5e-4                      # operating point: clutch 11 bar abs, 21 l/min secondary
POLES = [[-150.0, -160.0], [-100.0, -110.0]]   # error poles of p_K and q_sec [1/s]
CH3 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE, T.SERVO_BIAS: "chamber.port.p"}
CH2 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE}
DEMAND_STEP = 3e-5                             # extra draw from the line [m^3/s] (1.8 l/min, 9 % of q_sec)


def setup():
    """Plant (full servo valve), its operating point and the design model of the law."""
    plant = hn.compile(T.transmission())
    op = T.operating_point(plant, P_K, Q_SEC)
    x = dict(zip(plant.states, op.x))
    design = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6), x))
    model = ctl.affine(design, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: T.TRANSMISSION_DEFAULTS["u_V"][0]})
    return plant, op, model


def observers(model):
    """name -> factory of the load estimator fed to the law."""
    return {
        "none": lambda: NominalDisturbance(model, channels=CH3),
        "DOB": lambda: DisturbanceObserver(model, channels=CH3, bandwidth=1000.0),
        "PI": lambda: PIObserver(model, channels=CH2, omega=300.0, hold={T.SERVO_BIAS: 0.0}),
    }


def loop(plant, op, model, refs, observer):
    pc = T.with_start(T.transmission(), dict(zip(plant.states, op.x)))
    law = ctl.FeedbackLinearization(model, poles=POLES)
    return hn.compile(ctl.closed_loop(pc, law, refs, observer=observer))


def main(outdir: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plant, op, model = setup()
    A = model.decoupling_matrix(model.x0)
    print(f"operating point: servo.x = {op.u[plant.inputs.index(T.SERVO_INPUT)]:.4g} m, "
          f"valve.F_M = {op.u[plant.inputs.index(T.SOLENOID_INPUT)]:.4g} N, p_1 = {float(op[T.LINE_PRESSURE]):.4g} Pa")
    print(f"relative degree {model.relative_degree()}, decoupling matrix\n{A}")
    obs = observers(model)

    # 1. decoupled steps (DOB in the loop)
    y0, steps, names = [P_K, Q_SEC], [1e5, 2e-5], ["p_K [Pa]", "q_sec [m^3/s]"]
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for i in range(2):
        refs = [Step(offset=y0[k], height=steps[k] if k == i else 0.0, t0=0.01) for k in range(2)]
        res = hn.simulate(loop(plant, op, model, refs, obs["DOB"]()), 0.25, n_points=1001)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        o = 1 - i
        cross = np.max(np.abs(y[o] - y0[o])) / steps[o] * 100
        final = (y[i][-1] - y0[i]) / steps[i] * 100
        rel = np.max(np.abs(y[o] - y0[o])) / y0[o] * 100
        print(f"step in {names[i]}: reached {final:.1f} % of the step at 0.25 s; cross-coupling into "
              f"{names[o]}: peak {cross:.2f} % of the step used for {names[o]} ({rel:.2f} % of its operating value)")
        for k in range(2):
            ax[k, i].plot(res.t, y[k])
            ax[k, i].set_ylabel(names[k])
        ax[0, i].set_title(f"step in {names[i]}")
    for a in ax[1]:
        a.set_xlabel("t [s]")
    save_figure(fig, outdir / "transmission_steps.png", "figure")

    # 2. demand step: with and without observers
    refs = lambda: [Constant(k=P_K), Constant(k=Q_SEC)]   # noqa: E731
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, make in obs.items():
        w_set = T.TRANSMISSION_DEFAULTS["w_line"][0] + DEMAND_STEP
        res = hn.simulate(loop(plant, op, model, refs(), make()), 0.3, params={"demand.w_set": w_set},
                          n_points=601)
        e_K = (res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K * 100
        e_q = (res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC * 100
        print(f"demand step {DEMAND_STEP:g} m^3/s, {name:4s}: steady error p_K {e_K:+.3f} %, q_sec {e_q:+.3f} %")
        ax[0].plot(res.t, res[T.CLUTCH_PRESSURE], label=name)
        ax[1].plot(res.t, res[T.SECONDARY_FLOW], label=name)
    ax[0].set_ylabel("p_K [Pa]")
    ax[1].set_ylabel("q_sec [m^3/s]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend()
    save_figure(fig, outdir / "transmission_demand.png", "figure")

    # 3. robustness: the secondary orifice +-20 % in the plant (the law keeps the nominal area)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    A_sec = T.TRANSMISSION_DEFAULTS["A_sec"][0]
    for f in (0.8, 1.2):
        for name in ("DOB", "PI"):
            try:
                res = hn.simulate(loop(plant, op, model, refs(), obs[name]()), 0.3,
                                  params={"secondary.A": f * A_sec}, n_points=601, max_wall=60)
            except hn.errors.SolverError as exc:
                print(f"A_sec x {f}: {name:4s}: run failed ({str(exc)[:120]}...)")
                continue
            e_K = (res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K * 100
            e_q = (res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC * 100
            peak = np.max(np.abs(res[T.CLUTCH_PRESSURE] - P_K)) / P_K * 100
            print(f"A_sec x {f}: {name:4s}: steady error p_K {e_K:+.3f} % (peak {peak:.2f} %), q_sec {e_q:+.3f} % "
                  f"(the law's q_sec is the nominal orifice law of the line pressure)")
            ax[0].plot(res.t, res[T.CLUTCH_PRESSURE], label=f"{name}, A_sec x {f}")
            ax[1].plot(res.t, res[T.SECONDARY_FLOW], label=f"{name}, A_sec x {f}")
    ax[0].set_ylabel("p_K [Pa]")
    ax[1].set_ylabel("q_sec [m^3/s]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend(fontsize=7)
    save_figure(fig, outdir / "transmission_robustness.png", "figure")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    main(out)
