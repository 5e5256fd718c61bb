"""Feedback against feedforward linearization under measurement noise (thesis chapter 8): the noise
table of ``hydronet.circuits.vane_pump_servo_loop`` (module docstring), reproduced.

Scenario: the ring held at 24 l/min, a flow step up to 36 l/min at 10 ms and down to 18 l/min at
60 ms (1 ms ramps of the setpoint), 0.11 s. Noise: :class:`MultiSine` (24 tones, 20..200 Hz) of
the given RMS on the ring position (1, 5 um) or on the pressures (1, 10 kPa: both pressures with
full state feedback; the line pressure, the only measured one, with the two-output observer).
Laws: feedback (``flc``) and feedforward linearization with error poles (-300)^3 1/s or
:func:`~hydronet.circuits.vane_pump_servo_loop.column_poles`; with full state feedback ("none")
or on the estimate of the two-output observer (oil-column pair and -5000, -5001 1/s, started at
the true state). Each case runs in its own process with a CPU-time limit (``--limit``, default
60 s), since some of the (-300)^3 cases do not fail but crawl.

    python examples/flow_control_noise.py [--limit 60]

Prints per case: whether it finishes (else where the integrator stopped, or the time limit), the
RMS of the delivered-flow error ``n*(V_g(x) - V_g(x_ref))`` [l/min] and of the ring error [um]
against the laws' filtered reference.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys

import numpy as np

OBSERVER_POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)
T_END = 0.11
NOISES = {"x 1 um": ("ring", 1e-6), "x 5 um": ("ring", 5e-6), "p 1 kPa": ("p", 1e3), "p 10 kPa": ("p", 1e4)}


def noise_of(kind: str, rms: float, observer: str) -> dict[str, float]:
    """The ``noise=`` dictionary of one case."""
    from hydronet.circuits.vane_pump_servo import CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION
    if kind == "ring":
        return {RING_POSITION: rms}
    return {LINE_PRESSURE: rms} if observer == "two_output" else {CHAMBER_PRESSURE: rms, LINE_PRESSURE: rms}


def run_case(controller: str, observer: str, poles: str, kind: str, rms: float) -> dict[str, float]:
    """One closed-loop run: ``{"t": last time reached, "rms_flow": l/min, "rms_x": m}`` (no RMS
    where the integrator stopped)."""
    import hydronet as hn
    from hydronet.circuits.vane_pump_servo import LINE_PRESSURE, RING_POSITION, delivered_flow
    from hydronet.circuits.vane_pump_servo_loop import column_poles, flow_reference, vane_pump_servo_loop
    from hydronet.errors import HydronetError
    kw: dict = dict(poles=column_poles(), filter_pole=-300.0) if poles == "column" else {}
    if observer == "two_output":
        kw.update(observer_poles=OBSERVER_POLES, observer_error=0.0)
    ref = flow_reference([0.0, 0.01, 0.011, 0.06, 0.061], [4e-4, 4e-4, 6e-4, 6e-4, 3e-4])
    loop = vane_pump_servo_loop(controller, observer, reference=ref, noise=noise_of(kind, rms, observer), **kw)
    try:
        res = hn.simulate(hn.compile(loop), T_END, n_points=int(T_END * 1e4) + 1)
    except HydronetError as exc:
        hit = re.search(r"failed at t = ([0-9.eE+-]+)", str(exc))
        return {"t": float(hit.group(1)) if hit else float("nan")}
    x, x_ref, p1 = (np.asarray(res[k]) for k in (RING_POSITION, "law_drop.y_ref", LINE_PRESSURE))
    err = np.array([delivered_flow(a, c) - delivered_flow(b, c) for a, b, c in zip(x, x_ref, p1)])
    return {"t": float(res.t[-1]), "rms_flow": 6e4 * float(np.sqrt(np.mean(err ** 2))),
            "rms_x": float(np.sqrt(np.mean((x - x_ref) ** 2)))}


def cell(controller: str, observer: str, poles: str, label: str, limit: float) -> str:
    """One table cell, the case run in a child process under ``limit`` seconds."""
    kind, rms = NOISES[label]
    args = [sys.executable, __file__, "--case", json.dumps([controller, observer, poles, kind, rms])]
    try:
        out = subprocess.run(args, capture_output=True, text=True, timeout=limit).stdout
    except subprocess.TimeoutExpired:
        return f"> {limit:g} s"
    line = [row for row in out.splitlines() if row.startswith("{")]
    if not line:
        return "error"
    r = json.loads(line[-1])
    if "rms_flow" not in r:
        return f"fails {1e3 * r['t']:.1f} ms"
    return f"{r['rms_flow']:.4f}/{1e6 * r['rms_x']:.2f}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=float, default=60.0, help="time limit per case [s]")
    parser.add_argument("--case", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.case:                                   # child process: one case, printed as JSON
        controller, observer, poles, kind, rms = json.loads(args.case)
        print(json.dumps(run_case(controller, observer, poles, kind, float(rms))))
        return
    print("RMS flow error [l/min] / RMS ring error [um]; 'fails t': the integrator stopped at t")
    print(f"{'law, poles':24s} {'observer':11s} " + " ".join(f"{k:>15s}" for k in NOISES))
    for poles in ("(-300)^3", "column"):
        for controller in ("flc", "feedforward"):
            for observer in ("none", "two_output"):
                cells = [cell(controller, observer, poles, k, args.limit) for k in NOISES]
                print(f"{controller + ' ' + poles:24s} {observer:11s} " + " ".join(f"{c:>15s}" for c in cells),
                      flush=True)


if __name__ == "__main__":
    main()
