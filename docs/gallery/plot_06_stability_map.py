"""
A stability map
===============

:func:`hydronet.analysis.stability_map` solves the steady state at every point of a parameter grid
(continuation along each line, Newton on all lines at once) and records the largest real part of
the eigenvalues there: negative is stable. This is the thesis' chapter 3 study of the pressure
control valve, on a coarse grid (the full 50 x 50 map is ``examples/pcv_stability.py``).
"""
import numpy as np

import hydronet as hn
from hydronet import analysis as an

system = hn.compile(hn.circuits.get("pressure_control_valve", geometry="circular", leakage=False,
                                    solenoid="input"))
smap = an.stability_map(system, {"supply.p": np.linspace(15e5, 50e5, 15)},
                        {"load.A": np.geomspace(1e-8, 3e-7, 15)},
                        params={"valve.d": 10.0}, inputs={"valve.F_M": 70.0})
print(smap.summary())

# %%
# Each point is an ordinary linearization: the map's value at one grid point equals the largest
# real part of :func:`~hydronet.analysis.linearize` there.
i, j = 7, 7
p_s, area = smap.axes[0][1][i], smap.axes[1][1][j]
model = an.linearize(system, params={"supply.p": p_s, "load.A": area, "valve.d": 10.0},
                     input_values={"valve.F_M": 70.0},
                     start=dict(zip(smap.state_names, smap.states[i, j])))
print(f"map {smap.max_real[i, j]:.6g} 1/s, linearize {model.eig().max_real:.6g} 1/s")
assert np.isclose(smap.max_real[i, j], model.eig().max_real, rtol=1e-6, atol=1e-6)

# %%
# The plot: colour is ``max Re(eig)``, the black line the stability boundary.
fig = smap.plot()
