"""Demo circuit of the engine: a pump filling a volume that leaks to tank through an orifice."""
from __future__ import annotations

from ..circuit import Circuit
from ..components import FlowSource, LaminarResistance, Orifice, Tank, Volume
from .registry import register

__all__ = ["pump_volume_leak"]


@register("demo_pump_volume", "pump filling a 0.1 l volume drained by an orifice and a laminar leak")
def pump_volume_leak(q: float = 1e-4, V: float = 1e-4, A: float = 2e-6) -> Circuit:
    """Pump (flow q [m^3/s]) -> volume V [m^3] -> orifice A [m^2] and a 1e-12 m^3/(s Pa) leak -> tank.

    Pressure rises from 1 bar to the level where the orifice and the leak take the pump flow.
    """
    c = Circuit("demo_pump_volume", description=pump_volume_leak.__doc__)
    pump = c.add("pump", FlowSource(q=q))
    vol = c.add("vol", Volume(V=V))
    ori = c.add("orifice", Orifice(A=A))
    leak = c.add("leak", LaminarResistance(G=1e-12))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(pump.port, vol.port, ori.a, leak.a)
    c.connect(ori.b, leak.b, tank.port)
    c.metadata.update(t_end=0.05, plot=["vol.port.p"], csv=["vol.port.p", "orifice.a.q", "leak.a.q"])
    return c
