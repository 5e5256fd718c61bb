"""Flow control of the vane pump with a servo valve (thesis chapter 8, reference section 8): the
figures of the thesis' flow-control chapter, over 0..0.5 s, (a) delivered flow, (b) main chamber
(line) pressure, (c) actuation chamber pressure.

Scenario: the ring held at 24 l/min, a flow step up to 36 l/min at 0.05 s (the rise law vents the
actuation chamber), a step down to 18 l/min at 0.2 s (the drop law pressurizes it from the line),
a ramp back up to 30 l/min over 0.3..0.4 s. Laws: exact (feedback) linearization on the separate
drop and rise design models, error poles -300 1/s (triple), full state feedback
(``hydronet.circuits.vane_pump_servo_loop``). Figures:

* ``flow_control.png``: the laws on the plant without valve dynamics (the design case); with
  ``--noise`` also feedback linearization with 1 um RMS noise (20..200 Hz) on the measured ring
  position (the loop is far more sensitive to noise on the pressures: see the report of issue 10);
* ``flow_control_valve_dynamics.png``: the law designed without valve dynamics running the plant
  with them (151 Hz spool), which it cannot: the law cancels the 2.2 kHz oil column of the
  actuation chamber through the valve, far above the spool's bandwidth.

    python examples/flow_control.py --out figures/ [--noise]

Writes the figures and ``flow_control.txt`` (rise times, overshoot, steady errors).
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
from hydronet.circuits.vane_pump_servo_loop import flow_reference, vane_pump_servo_loop  # noqa: E402
from hydronet.util import save_figure  # noqa: E402

TIMES = [0.0, 0.05, 0.051, 0.2, 0.201, 0.3, 0.4, 0.5]
FLOWS = [4e-4, 4e-4, 6e-4, 6e-4, 3e-4, 3e-4, 5e-4, 5e-4]          # m^3/s
NOISE = {RING_POSITION: 1e-6}                                      # RMS [m], 20..200 Hz
LPM = 6e4                                                          # (l/min) per (m^3/s)


def run(**kw) -> hn.Result:
    """Closed loop over 0..0.5 s for the reference of the module docstring."""
    loop = vane_pump_servo_loop(reference=flow_reference(TIMES, FLOWS), **kw)
    return hn.simulate(hn.compile(loop), 0.5, n_points=5001)


def flow_of(res: hn.Result) -> np.ndarray:
    """Delivered flow n*V_g(e) - q_leak [m^3/s] along a result."""
    return np.array([delivered_flow(x, p) for x, p in zip(res[RING_POSITION], res[LINE_PRESSURE])])


def step_numbers(res: hn.Result, t_a: float, t_b: float, q0: float, q1: float) -> str:
    """Rise time (10-90 %), overshoot and the error at the end of a step's plateau."""
    m = (res.t >= t_a) & (res.t < t_b)
    t, frac = res.t[m], (flow_of(res)[m] - q0) / (q1 - q0)
    t10, t90 = t[np.argmax(frac >= 0.1)], t[np.argmax(frac >= 0.9)]
    return (f"rise time {1e3 * (t90 - t10):.1f} ms, overshoot {100 * max(0.0, frac.max() - 1.0):.2f} %, "
            f"error at {t_b:.2f} s {LPM * (flow_of(res)[m][-1] - q1):+.3f} l/min")


def plot(results: dict[str, hn.Result], title: str):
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
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="output directory")
    parser.add_argument("--noise", action="store_true", help="add a run with noise on the ring position")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    lines = []
    design = {"feedback linearization": run(controller="flc")}
    if args.noise:
        design["FL, 1 um noise on the ring position"] = run(controller="flc", noise=NOISE)
    for label, res in design.items():
        lines += [f"{label}:",
                  f"  step 24 -> 36 l/min: {step_numbers(res, 0.05, 0.2, 4e-4, 6e-4)}",
                  f"  step 36 -> 18 l/min: {step_numbers(res, 0.2, 0.3, 6e-4, 3e-4)}",
                  f"  ramp 18 -> 30 l/min: error at 0.5 s {LPM * (flow_of(res)[-1] - 5e-4):+.3f} l/min"]
    save_figure(plot(design, "vane pump flow control, servo valve without valve dynamics"),
                args.out / "flow_control.png", "flow control figure")
    vd = {"law without valve dynamics, plant with them": run(controller="flc", valve_dynamics=True),
          "design case (no valve dynamics)": design["feedback linearization"]}
    save_figure(plot(vd, "unmodelled valve dynamics (151 Hz spool)"), args.out / "flow_control_valve_dynamics.png",
                "flow control figure")
    res = vd["law without valve dynamics, plant with them"]
    lines += ["law designed without valve dynamics, plant with them:",
              f"  step 24 -> 36 l/min: {step_numbers(res, 0.05, 0.2, 4e-4, 6e-4)}",
              f"  flow at 0.3 s {LPM * flow_of(res)[np.argmin(abs(res.t - 0.3))]:.2f} l/min (setpoint 18)"]
    (args.out / "flow_control.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
