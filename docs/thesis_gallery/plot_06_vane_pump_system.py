"""
Chapter 6: vane pump with its passive regulator valve [F parameters, R equations]
=================================================================================

Six states (ring position and velocity, regulator position and velocity, line and actuator chamber
pressures) with the parameters of Table 6.2 **[F]** and reconstructed equations **[R]**. The
thesis studies the stability of the equilibrium against the load flow, the viscosity and the system
pressure, finds where a complex pair crosses the imaginary axis (a Hopf point) and follows the limit
cycles by simulation.

``tests/test_circuits_vane_pump.py`` checks: the derived values of Table 6.2 (cracking pressure
``F_R0/A_R`` = 5.8 bar, regulator 164 Hz and damping ratio 0.65, cam ring 19.9 Hz and 0.125 **[I]**)
in closed form and in the linearization; a stable equilibrium for warm oil; in cold oil (0.4 Pa s)
one Hopf crossing at about 0.6 l/min of load flow, a 3.9 Hz pair on the ring and the line; a
sustained limit cycle beyond it. ``examples/vane_pump_stability.py`` makes the full maps.
"""
import matplotlib.pyplot as plt
import numpy as np

import hydronet as hn
from hydronet import analysis as an
from hydronet.circuits.vane_pump import (VANE_PUMP_SYSTEM_DEFAULTS, cracking_pressure, damping_ratio,
                                         natural_frequency, regulated_start)

D = {k: d[0] for k, d in VANE_PUMP_SYSTEM_DEFAULTS.items()}
print(f"cracking pressure {cracking_pressure(D['F_R0'], D['A_R']) / 1e5:.2f} bar; "
      f"regulator {natural_frequency(D['m_R'], D['k_R']):.1f} Hz, zeta {damping_ratio(D['m_R'], D['k_R'], D['d_R']):.3f}; "
      f"cam ring {natural_frequency(D['m_PS'], D['k_S']):.2f} Hz, zeta {damping_ratio(D['m_PS'], D['k_S'], D['d_PS']):.3f}")

system = hn.compile(hn.circuits.get("vane_pump_system", load="orifice"))
loads = np.geomspace(5e-8, 1.4e-5, 12)
smap = an.stability_map(system, {"load.A": loads}, {"fluid.eta": [0.01, 0.1, 0.4]}, start=regulated_start(),
                        workers=0, outputs=["load.a.q"])
print(smap.summary())
A_c, eta_c = smap.crossings[0]
op = hn.steady_state(system, params={"load.A": A_c, "fluid.eta": eta_c}, start=regulated_start())
hopf = an.linearize(system, op).eig().dominant
print(f"Hopf point: eta = {eta_c} Pa s, load flow {op['load.a.q'] * 6e4:.2f} l/min, pair at {hopf.frequency:.2f} Hz "
      f"on {', '.join(hopf.states)}")

fig, ax = plt.subplots(figsize=(7, 3.2))
for k, eta in enumerate(smap.axes[1][1]):
    ax.semilogx(smap.values["load.a.q"][:, k] * 6e4, smap.max_real[:, k], "o-", ms=3, label=f"eta = {eta} Pa s")
ax.axhline(0, color="k", lw=0.8)
ax.set_xlabel("load flow [l/min]"); ax.set_ylabel("max Re(eig) [1/s]"); ax.grid(True, alpha=0.3); ax.legend()

# %%
# Beyond the Hopf point (80 % of its load area, cold oil) a small kick grows into a sustained
# oscillation of the line pressure at about the frequency of the crossing pair.
pr = {"load.A": 0.8 * A_c, "fluid.eta": 0.4}
op = hn.steady_state(system, params=pr, start=regulated_start())
start = {k: op[k] for k in system.states}
start["line.port.p"] += 0.1e5
res = hn.simulate(system, 6.0, params=pr, start=start, n_points=3001, rtol=1e-7, atol=1e-9)
lc = an.detect_limit_cycle(res, "line.port.p", t_from=4.0)
print(f"limit cycle: sustained {lc.sustained}, {lc.frequency:.2f} Hz, amplitude {lc.amplitude / 1e5:.2f} bar")
fig2 = res.plot("line.port.p")
