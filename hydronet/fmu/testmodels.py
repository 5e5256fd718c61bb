"""Models used by the FMU tests and ``benchmarks/bench_fmu.py``: small circuits built from
:mod:`hydronet.components` and compiled by :func:`hydronet.compile` (the real ``System``).

* ``series_orifices`` -- a flow input fills a volume that drains through two orifices in series (one
  algebraic loop, the node pressure ``o1.b.p`` is a tear variable) into a second volume and through a
  third orifice into a tank; an unconnected sine block gives a RealOutput. Stiff.
* ``stiff_msd_circuit`` -- two masses, a very stiff damped spring between them and a soft spring to
  the ground, driven by a force input; eigenvalues down to about -1e6 1/s, no algebraic loop.
* ``step_pi_flow`` -- a step (a parameter-dependent breakpoint ``step.t0``) feeds a limited PI
  controller (a cross-parameter constraint ``ctrl.y_max > ctrl.y_min``) whose output is the flow of a
  source filling a volume drained by an orifice into a tank.
"""
from __future__ import annotations

from typing import Any, Callable

__all__ = ["series_orifices_circuit", "stiff_msd_circuit", "step_pi_flow_circuit", "MODELS", "build_model"]


def series_orifices_circuit() -> Any:
    """Flow source (RealInput ``src.u``) -> volume -> two orifices in series (an algebraic loop) ->
    volume -> orifice -> tank; plus an unconnected sine block (a RealOutput)."""
    import hydronet as hn
    from hydronet.components import ControlledFlowSource, Orifice, Sine, Tank, Volume
    c = hn.Circuit("series_orifices")
    src = c.add("src", ControlledFlowSource())
    v1 = c.add("vol1", Volume(V=1e-5))
    o1 = c.add("o1", Orifice(A=2e-6))
    o2 = c.add("o2", Orifice(A=3e-6))
    v2 = c.add("vol2", Volume(V=2e-5))
    o3 = c.add("o3", Orifice(A=4e-6))
    c.add("sine", Sine(amplitude=2e-5, f=5.0, offset=1e-4))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(src.port, v1.port, o1.a)
    c.connect(o1.b, o2.a)
    c.connect(o2.b, v2.port, o3.a)
    c.connect(o3.b, tank.port)
    return c


def stiff_msd_circuit() -> Any:
    """Force input ``force.u`` on a 1 kg mass coupled to a 10 g mass by a very stiff damped spring
    (eigenvalues down to -1e6 1/s), the small mass held by a soft spring to the ground."""
    import hydronet as hn
    from hydronet.components import Damper, Fixed, Force, Mass, Spring
    c = hn.Circuit("stiff_msd_circuit")
    f = c.add("force", Force())
    m1 = c.add("m1", Mass(m=1.0))
    m2 = c.add("m2", Mass(m=1e-2))
    k1 = c.add("k1", Spring(c=1e8))
    d1 = c.add("d1", Damper(d=1e4))
    k2 = c.add("k2", Spring(c=40.0))
    ground = c.add("ground", Fixed())
    c.connect(f.flange, m1.a)
    c.connect(m1.b, k1.a, d1.a)
    c.connect(k1.b, d1.b, m2.a)
    c.connect(m2.b, k2.a)
    c.connect(k2.b, ground.flange)
    return c


def step_pi_flow_circuit() -> Any:
    """Step (``step.t0`` = 0.05 s, a tunable breakpoint) -> limited PI controller (output limits
    0..2e-4 m^3/s) -> flow source -> volume (10 cm^3) -> orifice -> tank at 1 bar."""
    import hydronet as hn
    from hydronet.components import ControlledFlowSource, LimPI, Orifice, Step, Tank, Volume
    c = hn.Circuit("step_pi_flow")
    step = c.add("step", Step(offset=0.5, height=1.0, t0=0.05))
    ctrl = c.add("ctrl", LimPI(K=1e-4, Ti=0.05, y_min=0.0, y_max=2e-4))
    src = c.add("src", ControlledFlowSource())
    vol = c.add("vol", Volume(V=1e-5))
    ori = c.add("ori", Orifice(A=3e-6))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(step.y, ctrl.u)
    c.connect(ctrl.y, src.u)
    c.connect(src.port, vol.port, ori.a)
    c.connect(ori.b, tank.port)
    return c


#: name -> (circuit builder, constant inputs for simulations, end time [s])
MODELS: dict[str, tuple[Callable[[], Any], dict[str, float], float]] = {
    "series_orifices": (series_orifices_circuit, {"src.u": 1e-4}, 0.2),
    "stiff_msd_circuit": (stiff_msd_circuit, {"force.u": 10.0}, 0.2),
    "step_pi_flow": (step_pi_flow_circuit, {}, 0.2),
}


def build_model(name: str) -> Any:
    """The compiled ``System`` of the circuit :data:`MODELS` names (``hydronet.compile``)."""
    import hydronet as hn
    return hn.compile(MODELS[name][0]())
