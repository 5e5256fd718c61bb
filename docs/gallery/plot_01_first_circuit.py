"""
The first circuit
=================

A pump delivers a constant flow into an oil volume that drains to the tank through an orifice.
The pressure rises until the orifice passes the pump flow:
``q = alpha_d * A * sqrt(2 * (p - p_T) / rho)``, so the final pressure is known in closed form,
and the simulation is checked against it below.

Units are SI throughout and pressures are **absolute** (the tank is at 1 bar = 1e5 Pa); flows are
positive *into* a component, so the pump's port carries ``-q`` (:doc:`/howto/conventions`).
"""
import numpy as np

import hydronet as hn
from hydronet.components import FlowSource, Orifice, Tank, Volume

c = hn.Circuit("first")
pump = c.add("pump", FlowSource(q=1e-4))         # 6 l/min
vol = c.add("vol", Volume(V=1e-4))               # 0.1 l of oil
ori = c.add("orifice", Orifice(A=2e-6))          # 2 mm^2
tank = c.add("tank", Tank(p=1e5))                # 1 bar absolute
c.connect(pump.port, vol.port, ori.a)            # one node: equal pressure, flows sum to zero
c.connect(ori.b, tank.port)
print(c)

# %%
# Compiling flattens the circuit into equations, removes aliases, matches and sorts them, and
# returns an immutable :class:`hydronet.System`. Its report says what was found.
system = hn.compile(c)
print(system.report)

# %%
# Simulate 50 ms with the default solver (CVODES, BDF with the exact Jacobian).
res = hn.simulate(system, t_end=0.05)
print(res)
p_end = res.final("vol.port.p")

# %%
# Compare with the orifice law at equilibrium, using the fluid's density and discharge coefficient.
fluid = hn.components.Fluid()
dp = 0.5 * fluid.rho * (1e-4 / (fluid.alpha_d * 2e-6)) ** 2
print(f"simulated {p_end / 1e5:.4f} bar, orifice law {(1e5 + dp) / 1e5:.4f} bar")
assert abs(p_end - (1e5 + dp)) < 1e-3 * dp

# %%
# The first figure: pressures are drawn in bar, the data stay in Pa.
fig = res.plot("vol.port.p")
