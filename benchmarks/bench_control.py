"""Control benchmark (issue 10): time to derive the laws from a circuit, and closed-loop against
open-loop simulation cost.

Plants:
* ``cylinder``: flow-driven cylinder (3 states, position output, relative degree 3), the test plant
  of ``tests/test_control_feedback.py``;
* ``vane_pump_servo(valve_dynamics=True)``: the 6-state servo-valve vane pump (solenoid force in,
  ring position out, relative degree 5), when that circuit is available.

For each: the stages ``affine`` (input-affine form), ``relative_degree``, the law block
(``FeedbackLinearization``; also the observers), ``closed_loop`` + ``compile``, then the
simulation of the closed loop against the open loop (the plant with its input held) over the same
span, and the cost of the observer-based loop.

Run:  python benchmarks/bench_control.py
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import hydronet as hn
from hydronet import control as ctl
from hydronet.components import Step

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def timed(fn: Callable[[], Any], repeat: int = 1) -> tuple[Any, float]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def bench(label: str, build: Callable[[], hn.Circuit], inp: str, out: str, poles: list[float], ref: Any,
          t_end: float, obs_poles: list[float], start_scale: np.ndarray | None = None) -> None:
    print(f"\n== {label}")
    plant, t_build = timed(build)
    system, t_comp = timed(lambda: hn.compile(plant))
    model, t_aff = timed(lambda: ctl.affine(system, [inp], [out]))
    r, t_rd = timed(lambda: model.relative_degree())
    print(f"  {system.nx} states, relative degree {r} ({model.relative_degree_method[0]})")
    law, t_law = timed(lambda: ctl.FeedbackLinearization(model, poles=poles))
    loop_sys, t_loop = timed(lambda: hn.compile(ctl.closed_loop(build(), law, reference=ref())))
    print(f"  compile plant {t_comp * 1e3:8.1f} ms | affine {t_aff * 1e3:8.1f} ms | relative degree "
          f"{t_rd * 1e3:8.1f} ms | law block {t_law * 1e3:8.1f} ms | closed_loop+compile {t_loop * 1e3:8.1f} ms")
    for name, make in (("ExtendedLuenberger", lambda: ctl.ExtendedLuenberger(model, poles=obs_poles)),
                       ("TrackingObserver", lambda: ctl.TrackingObserver(model, poles=obs_poles)),
                       ("HighGainObserver", lambda: ctl.HighGainObserver(model, chi=-max(obs_poles)))):
        try:
            obs, t_obs = timed(make)
        except hn.errors.HydronetError as exc:       # e.g. not observable at the start point
            print(f"  {name:19s} refused: {str(exc)[:150]}")
            continue
        law2 = ctl.FeedbackLinearization(model, poles=poles)
        s_obs, t_c = timed(lambda: hn.compile(ctl.closed_loop(build(), law2, reference=ref(), observer=obs)))
        res, t_sim = timed(lambda: hn.simulate(s_obs, t_end=t_end, n_points=201), repeat=3)
        print(f"  {name:19s} block {t_obs * 1e3:7.1f} ms, loop compile {t_c * 1e3:7.1f} ms, "
              f"simulate {t_sim * 1e3:7.1f} ms ({s_obs.nx} states)")
    # open loop: the plant alone with the input held at the law's start value; closed: the loop
    try:
        u0 = float(np.asarray(hn.simulate(loop_sys, t_end=1e-6, n_points=2)[inp])[0])
        _, t_open = timed(lambda: hn.simulate(system, t_end=t_end, n_points=201, inputs={inp: u0}, max_wall=60),
                          repeat=3)
        res, t_closed = timed(lambda: hn.simulate(loop_sys, t_end=t_end, n_points=201, max_wall=10), repeat=3)
    except hn.errors.HydronetError as exc:
        print(f"  simulation failed: {str(exc)[:300]}")
        return
    print(f"  simulate {t_end} s: open loop {t_open * 1e3:7.1f} ms, closed loop {t_closed * 1e3:7.1f} ms "
          f"(x{t_closed / t_open:.2f}); closed-loop states {loop_sys.nx}")
    y = np.asarray(res[out])
    print(f"  output {out}: start {y[0]:.6g}, end {y[-1]:.6g}")


def main() -> None:
    from test_control_feedback import POLES, S0, cylinder
    bench("cylinder (flow source, piston chamber, mass-spring-damper)", cylinder, "src.u", "m.a.s", POLES,
          lambda: Step(offset=S0, height=1e-3, t0=0.01), 0.3, [-200.0, -250.0, -300.0])
    try:
        from hydronet.circuits.vane_pump_servo import RING_POSITION, SOLENOID_INPUT, vane_pump_servo
        plant = vane_pump_servo(valve_dynamics=True)
        x_ring = float(hn.compile(plant).x_start()[hn.compile(plant).states.index(RING_POSITION)])
    except Exception as exc:     # the circuit is developed alongside; say why it is left out
        print(f"\n== vane_pump_servo: skipped ({type(exc).__name__}: {exc})")
        return
    lam = -300.0
    bench("vane_pump_servo(valve_dynamics=True), Table 6.2 pump + servo valve", lambda: vane_pump_servo(
        valve_dynamics=True), SOLENOID_INPUT, RING_POSITION, [lam * (1 + 0.1 * k) for k in range(5)],
        lambda: Step(offset=x_ring, height=2e-4, t0=0.01), 0.1, [5 * lam * (1 + 0.1 * k) for k in range(6)])
    # the thesis loop (per-edge designs without valve dynamics, hydronet.circuits.vane_pump_servo_loop)
    try:
        from hydronet.circuits.vane_pump_servo_loop import vane_pump_servo_loop
        loop, t_build = timed(lambda: hn.compile(vane_pump_servo_loop("flc")))
        open_sys = hn.compile(vane_pump_servo())
        _, t_open = timed(lambda: hn.simulate(open_sys, t_end=0.1, n_points=201, max_wall=60), repeat=3)
        _, t_closed = timed(lambda: hn.simulate(loop, t_end=0.1, n_points=201, max_wall=60), repeat=3)
    except Exception as exc:
        print(f"\n== vane_pump_servo_loop: skipped ({type(exc).__name__}: {str(exc)[:200]})")
        return
    print(f"\n== vane_pump_servo_loop('flc') (drop/rise laws, spool position input)\n  derive laws + wire + "
          f"compile {t_build * 1e3:7.1f} ms ({loop.nx} states); simulate 0.1 s: open loop (spool held) "
          f"{t_open * 1e3:7.1f} ms, closed loop {t_closed * 1e3:7.1f} ms (x{t_closed / t_open:.2f})")
    # the r = 5 loop on the real valve (hydronet.circuits.vane_pump_servo_valve, valve_column_poles):
    # the design model's law is derived, the real valve is reached through EquivalentOpening
    from hydronet.circuits.vane_pump_servo_loop import flow_reference
    from hydronet.circuits.vane_pump_servo_valve import valve_column_poles, vane_pump_servo_valve_loop
    ref = flow_reference([0.0, 0.01, 0.011, 0.1], [4e-4, 4e-4, 6e-4, 6e-4])
    for observer in (False, True):
        loop5, t_build5 = timed(lambda: hn.compile(vane_pump_servo_valve_loop(
            reference=ref, poles=valve_column_poles(), filter_pole=-300.0, observer=observer)))
        open5 = hn.compile(vane_pump_servo(valve_dynamics=True))
        _, t_open5 = timed(lambda: hn.simulate(open5, t_end=0.1, n_points=201, max_wall=60), repeat=3)
        _, t_closed5 = timed(lambda: hn.simulate(loop5, t_end=0.1, n_points=201, max_wall=60), repeat=3)
        print(f"\n== vane_pump_servo_valve_loop (r = 5, valve_column_poles{', observer from 20 % off' if observer else ''})"
              f"\n  derive law + wire + compile {t_build5 * 1e3:7.1f} ms ({loop5.nx} states); simulate a 24 -> 36 l/min "
              f"step, 0.1 s: open loop (force held) {t_open5 * 1e3:7.1f} ms, closed loop {t_closed5 * 1e3:7.1f} ms "
              f"(x{t_closed5 / t_open5:.2f})")


if __name__ == "__main__":
    main()
