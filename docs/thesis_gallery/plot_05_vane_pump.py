"""
Chapter 5: the translatory variable displacement vane pump [R, with F clues]
============================================================================

The cam ring and its actuator move as one mass (found in the thesis **[F]**); the eccentricity ``e``
sets the displacement per revolution ``V_g = 4 b R e z sin(pi/z)``, and the pressure on the inner
ring over the delivery arc, with the port plate rotated by ``alpha``, pushes the ring toward smaller
eccentricity: direct pressure compensation. The equations and the ring geometry are
**reconstructed [R]**; masses, springs and dampers are those of Table 6.2 **[F]**.

``tests/test_circuits_vane_pump.py`` checks the displacement law at sample points, the delivered
flow linear in ``e``, the ring force, and that the directly compensated pump alone is *unstable*
inside its compensation range exactly as the third-order closed form of its linearization says
(a 37 Hz ring mode), which a compensator dashpot would cure -- the reason for chapter 6's regulator.
"""
import numpy as np

import hydronet as hn
from hydronet import analysis as an
from hydronet.circuits.vane_pump import VANE_PUMP_DEFAULTS, displacement

v = {k: d[0] for k, d in VANE_PUMP_DEFAULTS.items()}
print(f"V_g at full eccentricity: {displacement(v['b'], v['R'], v['e_max'], v['z']) * 1e6:.2f} cm^3/rev")

pump = hn.compile(hn.circuits.get("vane_pump", load="orifice"))
below = hn.steady_state(pump, params={"load.A": 2e-5}, start={"line.port.p": 20e5})
inside = hn.steady_state(pump, params={"load.A": 6e-6}, start={"line.port.p": 29e5, "ring.a.s": 2e-3})
for label, op in (("below the onset", below), ("compensating", inside)):
    modes = an.linearize(pump, op).eig()
    print(f"{label}: p = {op['line.port.p'] / 1e5:.1f} bar, ring at {op['ring.a.s'] * 1e3:.2f} mm, "
          f"{'stable' if modes.stable else 'UNSTABLE'}; dominant: {modes.dominant}")

# %%
# The default scenario of the circuit: a load step into the compensation range, after which the
# ring hunts (the unstable mode grows into a limit cycle bounded by the ring's stops).
circuit = hn.circuits.get("vane_pump")
res = hn.simulate(hn.compile(circuit), circuit.metadata["t_end"], n_points=1500)
fig = res.plot("line.port.p")
