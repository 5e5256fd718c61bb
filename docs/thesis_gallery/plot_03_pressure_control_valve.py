"""
Chapter 3: the pressure control valve [R model, F results]
==========================================================

A direct-acting three-way spool valve (supply edge P -> A, tank edge A -> T, overlap ``u``, notches
of chapter 2), the controlled pressure acting on a feedback area against a spring and the solenoid
force, a consumer volume and a load orifice. The model equations are reconstructed **[R]**; the
results found in the thesis' fragments **[F]** are what the tests check
(``tests/test_circuits_pcv.py``):

* with load flow, the eigenvalues are the roots of the dimensionless cubic
  ``l^3 + 2 D w l^2 + (A1 A2 + w^2) l - A1 dQ/dX`` (Hurwitz condition **[I]**);
* the rectangular notch is unstable for nearly all pressure differences, triangular notches have a
  larger stable region than circular ones, more spool damping enlarges every region;
* with zero load flow an ideal valve is only neutrally stable (eigenvalue 0), leakage makes the
  equilibrium unique and asymptotically stable **[I]**.

The full maps are ``examples/pcv_stability.py``; here a 12 x 12 grid per notch.
"""
import matplotlib.pyplot as plt
import numpy as np

import hydronet as hn
from hydronet import analysis as an

supply = np.linspace(15e5, 50e5, 12)
loads = np.geomspace(1e-8, 3e-7, 12)
fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
share = {}
for ax, geometry in zip(axes, ("rectangular", "triangular", "circular")):
    system = hn.compile(hn.circuits.get("pressure_control_valve", geometry=geometry, leakage=False,
                                        solenoid="input"))
    smap = an.stability_map(system, {"load.A": loads}, {"supply.p": supply}, params={"valve.d": 10.0},
                            inputs={"valve.F_M": 70.0}, start={"consumer.port.p": 10e5, "valve.x": 6e-4})
    share[geometry] = smap.stable[smap.ok].mean()
    smap.plot(ax=ax)
    ax.set_title(f"{geometry}: {100 * share[geometry]:.0f} % stable", fontsize=10)
fig.tight_layout()
print({g: f"{100 * s:.0f} % stable" for g, s in share.items()})

# %%
# The modes at the default operating point of the triangular notch, and the zero-load case: an
# ideal valve has an eigenvalue at zero (a family of equilibria across the overlap).
system = hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))
model = an.linearize(system, inputs=["valve.F_M"], input_values={"valve.F_M": 70.0})
print(model.eig().table())
