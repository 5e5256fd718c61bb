"""
Chapter 2: control-edge flow with leakage [T, I]
================================================

The flow through a spool valve's control edge for three notch geometries -- a full circumferential
(rectangular) edge, triangular notches, circular holes -- ideal and with the thesis' leakage model
(a laminar gap in series with the turbulent orifice, so the flow through a covered edge is small
but not zero). Parameters of Table 2.1 at ``dp = 20 bar``; ``gamma_F`` and ``n_N = 4`` inferred from
the figures **[I]**; the laws are **[T]**, two factors of the circular-notch law corrected **[I]**.

The laws are plain functions in ``hydronet.components.edge_laws`` (numpy or CasADi), used by the
edge components. ``examples/thesis_figures.py`` writes Figures 2.4, 2.7 and 2.9 with the zoomed
panels; ``tests/test_edge_laws.py`` and ``tests/test_thesis_figures.py`` check them.
"""
import matplotlib.pyplot as plt
import numpy as np

from hydronet.components import edge_laws as el

T = el.TABLE_2_1
LEAK = dict(leakage=True, dr=T["dr"], eta=T["eta"])
laws = {
    "rectangular (Fig. 2.4)": lambda x, **kw: el.rectangular_flow(x, T["dp"], 0.0, d=T["d"], u=T["u"], **kw),
    "triangular (Fig. 2.7)": lambda x, **kw: el.triangular_flow(x, T["dp"], 0.0, d=T["d"], a4=T["a4"], b4=T["b4"],
                                                                n_N=T["n_N"], u=T["u"], **kw),
    "circular (Fig. 2.9)": lambda x, **kw: el.circular_flow(x, T["dp"], 0.0, r=T["r"], n_N=T["n_N"], d=T["d"],
                                                            u=T["u"], **kw),
}
x = np.linspace(0.0, 5e-3, 1001)
fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
for ax, (name, law) in zip(axes, laws.items()):
    ideal, leaky = law(x), law(x, **LEAK)
    ax.plot(x * 1e3, ideal * 6e4, label="ideal")
    ax.plot(x * 1e3, leaky * 6e4, "--", label="leakage")
    ax.axvline(T["u"] * 1e3, color="0.5", lw=0.8, ls=":")
    ax.set_title(name, fontsize=10); ax.set_xlabel("x [mm]"); ax.set_ylabel("q [l/min]")
    ax.grid(True, alpha=0.3); ax.legend(fontsize=8)
    covered = x < T["u"]
    print(f"{name}: covered edge passes {np.max(ideal[covered]):.2g} m^3/s ideal, "
          f"{np.max(leaky[covered]):.2g} m^3/s with leakage; {ideal[-1] * 6e4:.1f} l/min at 5 mm")
fig.tight_layout()
