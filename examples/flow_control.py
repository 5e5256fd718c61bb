"""Flow control of the vane pump with a servo valve (thesis chapter 8, reference section 8): the
figures of the thesis' flow-control chapter, over 0..0.5 s, (a) delivered flow, (b) main chamber
(line) pressure, (c) actuation chamber pressure, and a tracking table.

Scenario (:data:`TIMES`, :data:`FLOWS`): the ring held at 24 l/min, a flow step up to 36 l/min at
0.05 s (the rise law vents the actuation chamber), a step down to 18 l/min at 0.15 s (the drop law
pressurizes it from the line), a ramp up to 30 l/min over 0.25..0.30 s and a ramp down to 21 l/min
over 0.38..0.43 s. A step is a 1 ms ramp of the setpoint; the laws' third-order reference filter
(pole -300 1/s) smooths it. Laws (``hydronet.circuits.vane_pump_servo_loop``), each as separate
drop and rise laws with full state feedback:

* ``flc (-300)^3``: exact (feedback) linearization, error poles -300 1/s (triple);
* ``flc, column poles``: the same law with the poles of
  :func:`~hydronet.circuits.vane_pump_servo_loop.column_poles` (-300 1/s and the plant's own
  2.2 kHz oil-column pair), the noise-robust choice (see the module docstring of the loop);
* ``feedforward, column poles``: feedforward linearization with the same poles (with (-300)^3 it
  stalls the integrator after the step down 36 -> 18 l/min: measured, left out);
* ``adaptive, column poles``: the certainty-equivalence law adapting the ring damping ``d_PS``;
  the plant's ``d_PS`` is 300 N s/m, the law starts from the Table 6.2 value 10 N s/m.

Figures: ``flow_control.png`` (the laws on the plant without valve dynamics, the design case;
with ``--noise`` also the column-pole law with 10 kPa RMS noise, 20..200 Hz, on both measured
pressures); ``flow_control_valve_dynamics.png``: the law designed without valve dynamics running
the plant with them (151 Hz spool): the (-300)^3 law cannot (it cancels the 2.2 kHz oil column
through the valve, far above the spool's bandwidth), the column-pole law, which leaves the column
alone, can.

    python examples/flow_control.py --out figures/ [--noise]

Prints and writes ``flow_control.txt``: per law and transition the rise time (10..90 % of the
change, from the start of the setpoint's change), the overshoot (beyond the new setting, in the
direction of the change, in % of the change) and the steady error at the end of the plateau.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hydronet as hn  # noqa: E402
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION,  # noqa: E402
                                               delivered_flow)
from hydronet.circuits.vane_pump_servo_loop import (column_poles, flow_reference,  # noqa: E402
                                                    vane_pump_servo_loop)
from hydronet.util import save_figure  # noqa: E402

TIMES = [0.0, 0.05, 0.051, 0.15, 0.151, 0.25, 0.30, 0.38, 0.43, 0.5]
FLOWS = [4e-4, 4e-4, 6e-4, 6e-4, 3e-4, 3e-4, 5e-4, 5e-4, 3.5e-4, 3.5e-4]        # m^3/s
#: (name, start of the change, end of the plateau, flow before, flow after)
TRANSITIONS = [("step up 24 -> 36", 0.05, 0.15, 4e-4, 6e-4),
               ("step down 36 -> 18", 0.15, 0.25, 6e-4, 3e-4),
               ("ramp up 18 -> 30 in 50 ms", 0.25, 0.38, 3e-4, 5e-4),
               ("ramp down 30 -> 21 in 50 ms", 0.38, 0.5, 5e-4, 3.5e-4)]
NOISE = {CHAMBER_PRESSURE: 1e4, LINE_PRESSURE: 1e4}                              # RMS [Pa], 20..200 Hz
LPM = 6e4                                                                        # (l/min) per (m^3/s)
D_PS_TRUE = 300.0                                                                # N s/m, adaptive case


def run(params: dict[str, float] | None = None, **kw) -> hn.Result:
    """Closed loop over 0..0.5 s for the reference of the module docstring."""
    loop = vane_pump_servo_loop(reference=flow_reference(TIMES, FLOWS), **kw)
    return hn.simulate(hn.compile(loop), 0.5, n_points=5001, params=params)


def flow_of(res: hn.Result) -> np.ndarray:
    """Delivered flow n*V_g(e) - q_leak [m^3/s] along a result."""
    return np.array([delivered_flow(x, p) for x, p in zip(res[RING_POSITION], res[LINE_PRESSURE])])


def transition_numbers(res: hn.Result, t_a: float, t_b: float, q0: float, q1: float) -> dict[str, float]:
    """Rise time [ms] (10..90 % of the change, measured from ``t_a``), overshoot [% of the change]
    and the flow error at ``t_b`` [l/min] of one transition ``q0 -> q1`` starting at ``t_a``."""
    m = (res.t >= t_a) & (res.t <= t_b)
    t, q = res.t[m], flow_of(res)[m]
    frac = (q - q0) / (q1 - q0)              # 0 -> 1 in either direction
    # a level never reached is NaN (np.argmax would return the window's start)
    t10, t90 = ((t[np.argmax(frac >= lvl)] if np.any(frac >= lvl) else np.nan) for lvl in (0.1, 0.9))
    return {"t10": 1e3 * (t10 - t_a), "t90": 1e3 * (t90 - t_a), "rise": 1e3 * (t90 - t10),
            "overshoot": 100.0 * max(0.0, frac.max() - 1.0), "error": LPM * (q[-1] - q1)}


def table(results: dict[str, hn.Result]) -> list[str]:
    """The tracking table, one line per law and transition."""
    lines = [f"{'law':30s} {'transition':28s} {'t10 [ms]':>9s} {'t90 [ms]':>9s} {'rise [ms]':>9s} "
             f"{'overshoot [%]':>13s} {'steady error [l/min]':>21s}"]
    for label, res in results.items():
        for name, t_a, t_b, q0, q1 in TRANSITIONS:
            n = transition_numbers(res, t_a, t_b, q0, q1)
            lines.append(f"{label:30s} {name:28s} {n['t10']:9.2f} {n['t90']:9.2f} {n['rise']:9.2f} "
                         f"{n['overshoot']:13.2f} {n['error']:+21.4f}")
    return lines


def plot(results: dict[str, hn.Result], title: str):
    """The thesis' three panels over 0..0.5 s: flow, main chamber and actuation chamber pressure."""
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True)
    axes[0].plot(TIMES, np.array(FLOWS) * LPM, "k:", label="setpoint")
    for label, res in results.items():
        axes[0].plot(res.t, flow_of(res) * LPM, label=label)
        axes[1].plot(res.t, res[LINE_PRESSURE] / 1e5, label=label)
        axes[2].plot(res.t, res[CHAMBER_PRESSURE] / 1e5, label=label)
    axes[0].set_ylabel("(a) delivered flow [l/min]")
    axes[1].set_ylabel("(b) main chamber p_1 [bar]")
    axes[2].set_ylabel("(c) actuation chamber p_S [bar]")
    axes[2].set_xlabel("t [s]")
    axes[2].set_xlim(0.0, 0.5)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="output directory")
    parser.add_argument("--noise", action="store_true", help="add a run with 10 kPa noise on both pressures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    robust = dict(poles=column_poles(), filter_pole=-300.0)
    adaptive_label = f"adaptive, column (d_PS {D_PS_TRUE:g})"
    design = {"flc (-300)^3": run(controller="flc"),
              "flc, column poles": run(controller="flc", **robust),
              "feedforward, column": run(controller="feedforward", **robust),
              adaptive_label: run(controller="adaptive", params={"ring.d": D_PS_TRUE}, **robust)}
    if args.noise:
        design["flc, column, 10 kPa noise"] = run(controller="flc", noise=NOISE, **robust)
    lines = table(design)
    adaptive = design[adaptive_label]
    lines.append(f"adaptive estimate of d_PS: {adaptive['law_drop.theta'][0]:.1f} -> "
                 f"{adaptive['law_drop.theta'][-1]:.1f} N s/m (drop law), "
                 f"{adaptive['law_rise.theta'][-1]:.1f} N s/m (rise law); true {D_PS_TRUE:g}")
    save_figure(plot(design, "vane pump flow control, servo valve without valve dynamics"),
                args.out / "flow_control.png", "flow control figure")
    vd = {"flc (-300)^3, valve dynamics": run(controller="flc", valve_dynamics=True),
          "flc column, valve dynamics": run(controller="flc", valve_dynamics=True, **robust)}
    save_figure(plot(vd, "laws designed without valve dynamics, plant with them (151 Hz spool)"),
                args.out / "flow_control_valve_dynamics.png", "flow control figure")
    lines += ["laws designed without valve dynamics, plant with them (NaN: the level is never reached):"]
    lines += table(vd)[1:]
    (args.out / "flow_control.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
