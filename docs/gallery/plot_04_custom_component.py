"""
A custom component
==================

A component is a class: ports, ``Parameter`` and ``Variable`` declarations as class attributes,
and ``equations()`` returning :class:`hydronet.Eq` objects. Inside ``equations()`` every
declaration is a CasADi symbol (``self.G``, ``self.a.p``); outside, it reads as a number.

The component below is a laminar leak with a pressure-dependent conductance
``G(dp) = G0 * (1 + k * dp)``, a variable ``q`` for its flow, and a check of its parameters. The
balance rule: one equation per variable plus one per physical port (here ``q``, ``a``, ``b``: 3).
See :doc:`/howto/components` for ``if_else``, smooth helpers and breakpoints.
"""
import casadi as ca

import hydronet as hn
from hydronet.components import FlowSource, Tank, Volume


class PressureLeak(hn.Component):
    """Laminar leak whose conductance grows with the pressure drop [example].

    Parameters
    ----------
    G0 : float
        Conductance at zero pressure drop [m^3/(s*Pa)], > 0, default 1e-11.
    k : float
        Relative growth per Pa [1/Pa], >= 0, default 2e-8.
    """

    a = hn.HydraulicPort("inlet")
    b = hn.HydraulicPort("outlet")
    G0 = hn.Parameter(1e-11, "m^3/(s*Pa)", positive=True, description="conductance at dp = 0")
    k = hn.Parameter(2e-8, "1/Pa", bounds=(0.0, None), description="relative growth per Pa")
    q = hn.Variable(0.0, nominal=1e-5, unit="m^3/s", description="leak flow a -> b")

    def equations(self):
        dp = self.a.p - self.b.p
        return [hn.Eq(self.q, self.G0 * (1 + self.k * ca.fabs(dp)) * dp),
                hn.Eq(self.a.q, self.q),            # flow enters at a ...
                hn.Eq(self.a.q + self.b.q, 0)]      # ... and leaves at b

    def constraints(self):
        # checked for every params= override, and inside exported FMUs
        return [hn.Require(self.k * 1e8 <= 10, "k", "{k!r} 1/Pa would let G grow tenfold per bar")]


c = hn.Circuit("custom")
src = c.add("pump", FlowSource(q=1e-4))
vol = c.add("vol", Volume(V=1e-4))
leak = c.add("leak", PressureLeak())
tank = c.add("tank", Tank(p=1e5))
c.connect(src.port, vol.port, leak.a)
c.connect(leak.b, tank.port)
system = hn.compile(c)
print(system.report)

# %%
# At equilibrium the leak passes the pump flow: ``G0*(1 + k*dp)*dp = q``, a quadratic in ``dp``.
res = hn.simulate(system, t_end=0.5)
G0, k, q = 1e-11, 2e-8, 1e-4
dp = (-1 + (1 + 4 * k * q / G0) ** 0.5) / (2 * k)
print(f"simulated {res.final('vol.port.p') - 1e5:.6g} Pa, closed form {dp:.6g} Pa")
assert abs(res.final("vol.port.p") - 1e5 - dp) < 1e-4 * dp

# %%
# The constraint refuses a value outside its declared relation, naming the parameter:
try:
    hn.simulate(system, t_end=0.1, params={"leak.k": 1e-6})
except ValueError as exc:
    print(exc)
fig = res.plot("vol.port.p")
