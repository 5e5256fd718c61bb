"""Frequency response of a hydraulic line: the modal ``Line`` against the exact dissipative model.

A 10 m oil line of 10 mm bore at 50 bar, driven by the supply pressure at ``a`` and blocked at ``b``
(reference section Lines). The linearization of the compiled circuit gives the blocked-end transfer
``p_b/p_a`` and the input impedance ``p_a/q_a``; the exact model ``1/cosh Gamma`` and
``Z_c coth Gamma`` (Bessel functions of the Womersley number, ``scipy.special.jv``) is drawn over
them, for the exact residues (``window="none"``) and the default window (``"lanczos2"``), up to
beyond the fifth resonance. Prints the resonance frequencies and peaks of both.

    python examples/line_frequency_response.py --out figures/ [--n-modes 16]
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet import analysis as an
from hydronet.components import Fluid, PressureSource
from hydronet.components.lines import Line, exact_line_matrix
from hydronet.util import save_figure

L, D, P0 = 10.0, 0.01, 50e5
RHO, E0, ETA = 850.0, 1.65e9, 0.01


def model_response(window: str, n_modes: int, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p_b/p_a, p_a/q_a) of the Line model at frequencies ``f`` [Hz], by linearization."""
    c = hn.Circuit("line_fr", fluid=Fluid(Kp=0.0, rho=RHO, E0=E0, eta=ETA))
    src = c.add("src", PressureSource(p=P0))
    line = c.add("line", Line(L, D, p0=P0, n_modes=n_modes, window=window))
    c.connect(src.port, line.a)
    system = hn.compile(c)
    model = an.linearize(system, hn.steady_state(system), inputs=["src.p"], outputs=["line.b.p", "line.a.q"])
    return (model.frequency_response(f, "src.p", "line.b.p"), 1 / model.frequency_response(f, "src.p", "line.a.q"))


def peaks(f: np.ndarray, mag: np.ndarray, n: int = 5) -> list[tuple[float, float]]:
    """The first ``n`` local maxima of ``mag`` as (frequency, value)."""
    i = np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    return [(float(f[k]), float(mag[k])) for k in i[:n]]


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="output folder")
    parser.add_argument("--n-modes", type=int, default=16, help="modes of the line model")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    c = math.sqrt(E0 / RHO)
    f = np.linspace(2.0, 11 * c / (4 * L), 6000)
    gamma, zc = exact_line_matrix(2 * np.pi * f, L=L, D=D, rho=RHO, nu=ETA / RHO, c=c)
    exact = {"G": 1 / np.cosh(gamma), "Z": zc / np.tanh(gamma)}
    models = {w: dict(zip("GZ", model_response(w, args.n_modes, f))) for w in ("none", "lanczos2")}

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
    for ax, key, label in ((axes[0], "G", "|p_b / p_a|  (blocked end)"),
                           (axes[1], "Z", "|Z_in| = |p_a / q_a|  [Pa s/m^3]")):
        ax.semilogy(f, np.abs(exact[key]), "k-", lw=2.2, label="exact dissipative model (Bessel)")
        ax.semilogy(f, np.abs(models["none"][key]), "-", lw=1.1, label=f"Line, {args.n_modes} modes, window none")
        ax.semilogy(f, np.abs(models["lanczos2"][key]), "--", lw=1.1,
                    label=f"Line, {args.n_modes} modes, window lanczos2 (default)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("frequency [Hz]")
    fig.suptitle(f"{L:g} m x {1e3 * D:g} mm oil line at {P0 / 1e5:g} bar: model vs exact")
    fig.tight_layout()
    path = save_figure(fig, args.out / "line_frequency_response.png", "the line frequency response plot")
    plt.close(fig)

    summary = {"plot": str(path), "exact": peaks(f, np.abs(exact["G"])),
               "none": peaks(f, np.abs(models["none"]["G"])), "lanczos2": peaks(f, np.abs(models["lanczos2"]["G"]))}
    print("resonance   exact f [Hz]  |pb/pa|     none: f err %  peak err %   lanczos2: f err %  peak err %")
    for k, (fe, pe) in enumerate(summary["exact"]):
        fn, pn = summary["none"][k]
        fl, pl = summary["lanczos2"][k]
        print(f"{k + 1:9d}   {fe:12.2f}  {pe:7.3f}   {100 * (fn / fe - 1):13.3f}  {100 * (pn / pe - 1):10.2f}"
              f"   {100 * (fl / fe - 1):17.3f}  {100 * (pl / pe - 1):10.2f}")
    print(f"wrote {path}")
    return summary


if __name__ == "__main__":
    main()
