"""
Steady state and linearization
==============================

:func:`hydronet.steady_state` finds the operating point (every derivative zero, inside the
physical range); :func:`hydronet.analysis.linearize` gives the linear model
``dx = A dx + B du, dy = C dx + D du`` there from the exact CasADi Jacobian, with its modes.

The circuit is the thesis' pressure control valve (chapter 3) with the solenoid force ``valve.F_M``
left as an external input.
"""
import numpy as np

import hydronet as hn
from hydronet import analysis as an

system = hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))
print(system.inputs, system.states)

op = hn.steady_state(system, inputs={"valve.F_M": 70.0})
print(f"consumer pressure {op['consumer.port.p'] / 1e5:.3f} bar, spool at {op['valve.x'] * 1e3:.4f} mm")

# %%
# The linear model from the solenoid force to the consumer pressure, and its modes (frequency,
# damping ratio, the states that take part):
model = an.linearize(system, op, inputs=["valve.F_M"], outputs=["consumer.port.p"])
print(model)
print(model.eig().table())
assert model.is_stable()

# %%
# The static gain ``-C A^-1 B + D`` agrees with a finite difference of two steady states:
gain = float((-model.C @ np.linalg.solve(model.A, model.B) + model.D)[0, 0])
op2 = hn.steady_state(system, inputs={"valve.F_M": 70.5}, guess=op)
fd = (op2["consumer.port.p"] - op["consumer.port.p"]) / 0.5
print(f"static gain {gain:.5g} Pa/N, finite difference {fd:.5g} Pa/N")
assert np.isclose(gain, fd, rtol=2e-2)

# %%
# Frequency response of the linear model (magnitude in bar per N):
f = np.geomspace(1, 2000, 200)
H = model.frequency_response(f)
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(7, 3))
ax.loglog(f, np.abs(np.ravel(H)) / 1e5)
ax.set_xlabel("f [Hz]"); ax.set_ylabel("|p / F_M| [bar/N]"); ax.grid(True, which="both", alpha=0.3)
