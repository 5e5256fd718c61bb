"""
Chapter 4: clutch actuation in an automatic transmission [R]
============================================================

A fixed displacement pump, the main pressure regulator, the pressure control valve of chapter 3 and
a clutch: piston, return spring, fill stroke to the kiss point, then a stiff plate-pack contact.
The shift demand is a fast-fill pulse, a low fill plateau and a ramp to full pressure. The whole
chapter is **reconstructed [R]** from the thesis' table of contents and textbook values (the
parameter ranges of ``shared/reference/thesis-models.md`` section 5).

``tests/test_circuits_clutch.py`` checks: the kiss point is reached with at least the spring force,
the fill cannot be faster than ``A_K x_fill / (V_g n)``, the final pressure is the valve's force
balance, the line pressure is held, the fill volume balances, and the notch type changes the
overshoot at the kiss point. This page runs the main job (``hydronet simulate clutch_actuation``)
for the three notch types.
"""
import matplotlib.pyplot as plt

import hydronet as hn
from hydronet.circuits.clutch_actuation import shift_metrics

fig, (ax_p, ax_x) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
for geometry in ("rectangular", "triangular", "circular"):
    circuit = hn.circuits.get("clutch_actuation", geometry=geometry)
    res = hn.simulate(hn.compile(circuit), circuit.metadata["t_end"], n_points=1201)
    m = shift_metrics(res)
    print(f"{geometry:12s} fill time {1e3 * m.fill_time:5.1f} ms, kiss-point overshoot "
          f"{m.overshoot / 1e5:5.2f} bar, final {m.final_pressure / 1e5:5.2f} bar")
    ax_p.plot(res.t * 1e3, res["clutch.p_K"] / 1e5, label=geometry)
    ax_x.plot(res.t * 1e3, res["clutch.x_K"] * 1e3, label=geometry)
ax_p.set_ylabel("clutch pressure [bar]"); ax_x.set_ylabel("piston travel [mm]"); ax_x.set_xlabel("t [ms]")
for ax in (ax_p, ax_x):
    ax.grid(True, alpha=0.3); ax.legend(fontsize=8)
fig.tight_layout()
