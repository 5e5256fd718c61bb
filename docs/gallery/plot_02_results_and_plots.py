"""
Results and plots
=================

:func:`hydronet.simulate` returns a :class:`hydronet.Result`: the trajectory of *every* variable
and alias of the circuit by its dotted path (``component.port.variable`` or
``component.variable``), the time grid, units, solver counters. Only the states are stored by the
integrator; every other output is computed the first time it is read.
"""
import numpy as np

import hydronet as hn

system = hn.compile(hn.circuits.get("demo_pump_volume"))
res = hn.simulate(system, t_end=0.05, n_points=201)

print(res.t[:3], "...", res.t[-1])           # the output grid [s]
print(system.states)                         # what was integrated
print(res.units["vol.port.p"], res.units["orifice.a.q"])

# %%
# Any path reads as a numpy array. The flows into the tank node add up to the pump flow at the
# end (conservation at a node, with flows positive *into* each component):
q_orifice, q_leak = res.final("orifice.a.q"), res.final("leak.a.q")
print(f"orifice {q_orifice:.4e} + leak {q_leak:.4e} = {q_orifice + q_leak:.4e} m^3/s")
assert np.isclose(q_orifice + q_leak, 1e-4, rtol=1e-4)
print("p at 5 ms:", res.at("vol.port.p", 5e-3), "Pa")

# %%
# A mistyped path is a :class:`~hydronet.errors.UnknownPathError` (a ``KeyError``) that
# suggests the close names:
try:
    res["vol.port.P"]
except KeyError as exc:
    print(exc)

# %%
# Solver counters, and the same data as a table or a CSV file with units in the header:
print(res.stats)                            # CVODES counters: steps, f evaluations, ...; wall time [s]
df = res.to_pandas(["vol.port.p", "orifice.a.q"])
print(df.tail(3))

# %%
# ``plot`` puts paths with the same unit on one axis (pressures in bar); ``scale=`` multiplies a
# path for display, ``file=`` saves a PNG.
fig = res.plot("vol.port.p", "orifice.a.q", "leak.a.q", scale={"orifice.a.q": 1.0})
