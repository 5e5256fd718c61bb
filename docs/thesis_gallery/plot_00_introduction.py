"""
Introduction: a switched system [T]
===================================

The thesis opens with two linear systems ``x' = A_i x``, each stable on its own, combined by a
switching law: ``A1`` active in quadrants 1 and 3 and ``A2`` in 2 and 4 gives a stable system;
swapped, the same two stable parts make an unstable one. Stability of a switched system is not the
stability of its parts -- the reason critically lapped valves need care (chapter 2's leakage).

Circuit ``switched_system`` (``law=+1`` or ``-1``). Checked by
``tests/test_circuits_switched.py``: both parts stable, decay/growth by more than 1e4 in 1 s (0.3 s here), the
law applied by quadrant. Everything here is stated in the thesis **[T]**.
"""
import matplotlib.pyplot as plt
import numpy as np

import hydronet as hn
from hydronet.circuits.switched import A1, A2

print("eigenvalues of A1:", np.linalg.eigvals(np.array(A1)))
print("eigenvalues of A2:", np.linalg.eigvals(np.array(A2)))

fig, axes = plt.subplots(1, 2, figsize=(9, 4))
for ax, law in zip(axes, (1.0, -1.0)):
    res = hn.simulate(hn.compile(hn.circuits.get("switched_system", law=law)), 0.3, rtol=1e-8, n_points=1001)
    norm = np.hypot(res["sys.x1"], res["sys.x2"])
    print(f"law {law:+.0f}: |x| from {norm[0]:.3g} to {norm[-1]:.3g}")
    ax.plot(res["sys.x1"], res["sys.x2"], lw=0.8)
    ax.set_title(f"law {law:+.0f}: {'stable' if norm[-1] < norm[0] else 'unstable'}")
    ax.set_xlabel("x1"); ax.set_ylabel("x2"); ax.grid(True, alpha=0.3)
    lim = 1.5 * max(abs(res["sys.x1"][0]), abs(res["sys.x2"][0]))
    if law > 0:
        ax.set_xlim(-lim, lim); ax.set_ylim(-lim, lim)
    else:
        ax.set_xscale("symlog"); ax.set_yscale("symlog")
fig.tight_layout()
