"""
Parameters without recompiling
==============================

Parameters are symbols in the compiled functions: ``simulate(system, ..., params={path: value})``
changes them for one run without compiling again, and ``start={path: value}`` changes initial
states. Every value is range-checked against its declaration first.
"""
import time

import numpy as np

import hydronet as hn

t0 = time.perf_counter()
system = hn.compile(hn.circuits.get("demo_pump_volume"))
print(f"compiled once in {time.perf_counter() - t0:.3f} s")
print([p for p in system.parameters if not p.startswith("fluid.")])

# %%
# Three orifice areas, same System. The steady pressure drop scales as ``1/A^2`` (orifice law),
# less the share the laminar leak takes.
fig = None
for area in (1.5e-6, 2e-6, 3e-6):
    res = hn.simulate(system, t_end=0.05, params={"orifice.A": area})
    print(f"A = {area:.1e} m^2: p_end = {res.final('vol.port.p') / 1e5:6.2f} bar")
    fig = res.plot("vol.port.p", ax=None if fig is None else fig.axes[0])
fig.axes[0].legend([f"A = {a:.1e} m^2" for a in (1.5e-6, 2e-6, 3e-6)])

# %%
# A start value by path (any alias of a state), and a steady start (``init="steady"``):
res = hn.simulate(system, t_end=0.01, start={"vol.port.p": 20e5})
print("from 20 bar:", res["vol.port.p"][0] / 1e5, "->", res.final("vol.port.p") / 1e5, "bar")
steady = hn.simulate(system, t_end=0.01, init="steady")
print("steady start stays at", np.ptp(steady["vol.port.p"]), "Pa of variation")

# %%
# A value outside its declared range is refused before any work, naming the parameter:
try:
    hn.simulate(system, t_end=0.01, params={"orifice.A": -1e-6})
except ValueError as exc:          # hydronet.errors.ParameterError
    print(type(exc).__name__, exc)
