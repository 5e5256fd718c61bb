"""MIMO control of the transmission (thesis chapter 9, reference section 9 [R]): input-output
linearization with the decoupling matrix, linear tracking loops, and the unknown loads estimated
by a disturbance observer and by a PI observer for offset-free tracking.

Run ``python examples/transmission_control.py [outdir]``; prints the table of the numbers and
writes ``transmission_steps.png`` (decoupled steps), ``transmission_demand.png`` (demand step with
and without observers), ``transmission_robustness.png`` (secondary orifice +-20 %, the law
on the nominal orifice law and with a flow sensor and the area estimated),
``transmission_overlap.png`` (50 um servo overlap with and without overlap compensation) and
``transmission_deadband.png`` (the decoupling matrix's servo entry over the spool position).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits import transmission as T
from hydronet.components import Constant, Step
from hydronet.circuits.transmission_deadband import servo_gain_sweep
from hydronet.control.disturbance import DisturbanceObserver, NominalDisturbance, PIObserver
from hydronet.util import save_figure

P_K, Q_SEC = 11e5, 3.5e-4                      # operating point: clutch 11 bar abs, 21 l/min secondary
POLES = [[-150.0, -160.0], [-100.0, -110.0]]   # error poles of p_K and q_sec [1/s]
CH3 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE, T.SERVO_BIAS: "chamber.port.p"}
CH2 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE}
CH4 = {**CH3, T.SECONDARY_AREA: T.SECONDARY_FLOW}   # + the area from the flow sensor on the consumer
DEMAND_STEP = 3e-5                             # extra draw from the line [m^3/s] (1.8 l/min, 9 % of q_sec)
U_50 = 5e-5                                    # chapter 8's servo overlap [m]
A_SEC = T.TRANSMISSION_DEFAULTS["A_sec"][0]
W0 = T.TRANSMISSION_DEFAULTS["w_line"][0]


def setup(servo="valve", consumer="orifice", **overrides):
    """Plant, its operating point and the design model of the law (ideal edge, constant loads)."""
    plant = hn.compile(T.transmission(servo=servo, **overrides))
    op = T.operating_point(plant, P_K, Q_SEC, **overrides)
    x = dict(zip(plant.states, op.x))
    design = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6, consumer=consumer, **overrides), x))
    u_V = overrides.get("u_V", T.TRANSMISSION_DEFAULTS["u_V"][0])
    model = ctl.affine(design, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: u_V})
    return plant, op, model


def observers(model, channels=CH3):
    """name -> factory of the load estimator fed to the law."""
    pi = ({"channels": channels, "omega": 1000.0} if T.SECONDARY_AREA in channels
          else {"channels": CH2, "omega": 300.0, "hold": {T.SERVO_BIAS: 0.0}})
    return {
        "none": lambda: NominalDisturbance(model, channels=channels),
        "DOB": lambda: DisturbanceObserver(model, channels=channels, bandwidth=1000.0),
        "PI": lambda: PIObserver(model, **pi),
    }


def loop(plant, op, model, refs, observer, servo="valve", **overrides):
    pc = T.with_start(T.transmission(servo=servo, **overrides), dict(zip(plant.states, op.x)))
    law = ctl.FeedbackLinearization(model, poles=POLES)
    return hn.compile(ctl.closed_loop(pc, law, refs, observer=observer))


def errors(res):
    """Steady errors [%] of p_K and q_sec at the end of the run."""
    return ((res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K * 100, (res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC * 100)


def steps(plant, op, model, obs, ax=None, label="", **kw):
    """Decoupled steps of 1 bar in p_K and 2e-5 m^3/s in q_sec: (reached %, cross-coupling %) each."""
    y0, height, names = [P_K, Q_SEC], [1e5, 2e-5], ["p_K [Pa]", "q_sec [m^3/s]"]
    out = []
    for i in range(2):
        refs = [Step(offset=y0[k], height=height[k] if k == i else 0.0, t0=0.01) for k in range(2)]
        res = hn.simulate(loop(plant, op, model, refs, obs(), **kw), 0.15, n_points=601, max_wall=120)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        o = 1 - i
        out.append(((y[i][-1] - y0[i]) / height[i] * 100, np.max(np.abs(y[o] - y0[o])) / height[o] * 100))
        if ax is not None:
            for k in range(2):
                ax[k, i].plot(res.t, y[k], label=label)
                ax[k, i].set_ylabel(names[k])
            ax[0, i].set_title(f"step in {names[i]}")
    return out


def settled_steps(plant, op, model, obs, params, t0=0.3, t_end=0.45, **kw):
    """Steps from the state settled under ``params`` (e.g. a wrong orifice area): per output
    (reached % of the step, cross-coupling % of the other output's step), measured from t0."""
    y0, height = [P_K, Q_SEC], [1e5, 2e-5]
    out = []
    for i in range(2):
        refs = [Step(offset=y0[k], height=height[k] if k == i else 0.0, t0=t0) for k in range(2)]
        res = hn.simulate(loop(plant, op, model, refs, obs(), **kw), t_end, n_points=1801, params=params,
                          max_wall=120)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        base = [float(np.interp(t0 - 1e-3, res.t, yk)) for yk in y]
        after = res.t >= t0
        o = 1 - i
        out.append(((y[i][-1] - base[i]) / height[i] * 100, np.max(np.abs(y[o][after] - base[o])) / height[o] * 100))
    return out


def main(outdir: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = []          # (case, observer, e_K %, e_q %, note)
    plant, op, model = setup()
    A = model.decoupling_matrix(model.x0)
    print(f"operating point: servo.x = {op.u[plant.inputs.index(T.SERVO_INPUT)]:.4g} m, "
          f"valve.F_M = {op.u[plant.inputs.index(T.SOLENOID_INPUT)]:.4g} N, p_1 = {float(op[T.LINE_PRESSURE]):.4g} Pa")
    print(f"relative degree {model.relative_degree()}, decoupling matrix\n{A}")
    obs = observers(model)

    # 1. decoupled steps (DOB in the loop; 5 um overlap, and the flow sensor with the area estimated)
    plant_a, op_a, model_a = setup(consumer="estimated")
    obs_a = observers(model_a, CH4)
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for label, (pl, o, m, ob) in {"DOB, nominal orifice law": (plant, op, model, obs["DOB"]),
                                  "DOB + flow sensor": (plant_a, op_a, model_a, obs_a["DOB"])}.items():
        (r0, c0), (r1, c1) = steps(pl, o, m, ob, ax, label)
        print(f"steps ({label}): p_K step reached {r0:.2f} %, cross into q_sec {c0:.2f} % of its step; "
              f"q_sec step reached {r1:.2f} %, cross into p_K {c1:.2f} % of its step")
    ax[0, 0].legend(fontsize=7)
    for a in ax[1]:
        a.set_xlabel("t [s]")
    save_figure(fig, outdir / "transmission_steps.png", "figure")

    # 2. demand step: with and without observers
    refs = lambda: [Constant(k=P_K), Constant(k=Q_SEC)]   # noqa: E731
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, make in list(obs.items()) + [(k + "+sensor", v) for k, v in obs_a.items() if k != "none"]:
        pl, o, m = (plant_a, op_a, model_a) if "sensor" in name else (plant, op, model)
        res = hn.simulate(loop(pl, o, m, refs(), make()), 0.3, params={"demand.w_set": W0 + DEMAND_STEP},
                          n_points=601, max_wall=120)
        rows.append(("demand step +3e-5 m^3/s", name, *errors(res), ""))
        ax[0].plot(res.t, res[T.CLUTCH_PRESSURE], label=name)
        ax[1].plot(res.t, res[T.SECONDARY_FLOW], label=name)
    ax[0].set_ylabel("p_K [Pa]")
    ax[1].set_ylabel("q_sec [m^3/s]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend()
    save_figure(fig, outdir / "transmission_demand.png", "figure")

    # 3. robustness: the secondary orifice +-20 % in the plant (the law's model keeps the nominal area)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for f in (0.8, 1.2):
        cases = [("DOB (nominal orifice law)", plant, op, model, obs["DOB"]),
                 ("DOB + flow sensor", plant_a, op_a, model_a, obs_a["DOB"]),
                 ("PI + flow sensor", plant_a, op_a, model_a, obs_a["PI"])]
        for name, pl, o, m, make in cases:
            try:
                res = hn.simulate(loop(pl, o, m, refs(), make()), 0.3, params={"secondary.A": f * A_SEC},
                                  n_points=601, max_wall=120)
            except hn.errors.SolverError as exc:
                rows.append((f"A_sec x {f}", name, float("nan"), float("nan"), f"run failed: {str(exc)[:60]}"))
                continue
            note = (f"A_hat/A = {res['observer.x_hat_secondary_area'][-1] / (f * A_SEC):.5f}"
                    if "sensor" in name else "law's q_sec from the nominal orifice law")
            rows.append((f"A_sec x {f}", name, *errors(res), note))
            ax[0].plot(res.t, res[T.CLUTCH_PRESSURE], label=f"{name}, A_sec x {f}")
            ax[1].plot(res.t, res[T.SECONDARY_FLOW], label=f"{name}, A_sec x {f}")
    ax[0].set_ylabel("p_K [Pa]")
    ax[1].set_ylabel("q_sec [m^3/s]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend(fontsize=7)
    save_figure(fig, outdir / "transmission_robustness.png", "figure")

    # 3b. decoupled steps from the settled state with the wrong area (flow sensor, area estimated)
    comp = setup(servo="compensated", consumer="estimated", u_V=U_50)
    for label, (pl, o, m), kw in [("5 um valve", (plant_a, op_a, model_a), {}),
                                  ("50 um compensated", comp, {"servo": "compensated", "u_V": U_50})]:
        ob = observers(m, CH4)
        for f in (0.8, 1.2):
            for name in ("DOB", "PI"):
                (r0, c0), (r1, c1) = settled_steps(pl, o, m, ob[name], {"secondary.A": f * A_SEC}, **kw)
                print(f"steps at A_sec x {f} ({label}, {name}+sensor): p_K step reached {r0:.2f} %, cross into "
                      f"q_sec {c0:.2f} % of its step; q_sec step reached {r1:.2f} %, cross into p_K {c1:.2f} %")

    # 4. the chapter-8 overlap of 50 um: plain valve against overlap compensation (law on the ideal edge)
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for servo in ("valve", "compensated"):
        pl, o, m = setup(servo=servo, consumer="estimated", u_V=U_50)
        ob = observers(m, CH4)
        (r0, c0), (r1, c1) = steps(pl, o, m, ob["DOB"], ax, f"50 um, {servo}", servo=servo, u_V=U_50)
        print(f"steps (50 um overlap, {servo}): p_K step reached {r0:.2f} %, cross {c0:.2f} %; "
              f"q_sec step reached {r1:.2f} %, cross {c1:.2f} %")
        for name in ("DOB", "PI"):
            res = hn.simulate(loop(pl, o, m, refs(), ob[name](), servo=servo, u_V=U_50), 0.3,
                              params={"demand.w_set": W0 + DEMAND_STEP}, n_points=601, max_wall=120)
            tail = res.t > 0.2
            hunt = np.ptp(res[T.SECONDARY_FLOW][tail]) / Q_SEC * 100
            rows.append((f"50 um, {servo}, demand step", name + "+sensor", *errors(res),
                         f"q_sec peak-to-peak over 0.2-0.3 s {hunt:.3f} %"))
            if servo != "compensated":
                continue
            for f in (0.8, 1.2):
                res = hn.simulate(loop(pl, o, m, refs(), ob[name](), servo=servo, u_V=U_50), 0.3,
                                  params={"secondary.A": f * A_SEC}, n_points=601, max_wall=120)
                rows.append((f"50 um, compensated, A_sec x {f}", name + "+sensor", *errors(res),
                             f"A_hat/A = {res['observer.x_hat_secondary_area'][-1] / (f * A_SEC):.5f}"))
    ax[0, 0].legend(fontsize=7)
    for a in ax[1]:
        a.set_xlabel("t [s]")
    save_figure(fig, outdir / "transmission_overlap.png", "figure")

    # 5. dead bands: the servo entry a_qV of the decoupling matrix over the spool position (full valve)
    pl, o, _ = setup(u_V=U_50)
    x = dict(zip(pl.states, o.x))
    xs = np.linspace(-2.0 * U_50, 2.0 * U_50, 161)
    fig, ax = plt.subplots(figsize=(8, 4))
    for leakage in (True, False):
        m = ctl.affine(hn.compile(T.with_start(T.transmission(u_V=U_50, leakage=leakage), x)),
                       [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: 2 * U_50})
        a = servo_gain_sweep(m, xs)
        ax.plot(xs * 1e6, np.abs(a[:, 1, 0]), label=f"|a_qV|, leakage={leakage}")
        pick = {f"{v * 1e6:+.0f} um": float(servo_gain_sweep(m, [v])[0, 1, 0])
                for v in (-2 * U_50, -U_50, 0.0, 0.9 * U_50, U_50, 1.1 * U_50, 2 * U_50)}
        print(f"a_qV (leakage={leakage}) at " + ", ".join(f"{k}: {v:.4g}" for k, v in pick.items())
              + f"; a_KF = {float(a[0, 0, 1]):.4g} everywhere")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.axvspan(-U_50 * 1e6, U_50 * 1e6, alpha=0.15, label="overlap (dead band)")
    ax.set_xlabel("servo spool x_V [um]")
    ax.set_ylabel("|a_qV| = |d q_sec'' / d x_V'| [m^2/s^2]")
    ax.legend(fontsize=7)
    save_figure(fig, outdir / "transmission_deadband.png", "figure")

    print(f"\n{'case':32s} {'observer':26s} {'e_pK [%]':>10s} {'e_qsec [%]':>11s}  note")
    for case, name, e_K, e_q, note in rows:
        print(f"{case:32s} {name:26s} {e_K:+10.4f} {e_q:+11.4f}  {note}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    main(out)
