"""Regenerate thesis Figures 2.4, 2.7 and 2.9: control-edge flow, ideal and with leakage.

Each figure has the thesis' two panels: (a) x = 0..5 mm, (b) the zoom where leakage matters
(around x = u for the rectangular and circular notch, around x = u + b4 for the triangular one).
Parameters: Table 2.1, dp = 20 bar, gamma_F = 0.029104 and n_N = 4 (reference 2.6 [I]).

    python examples/thesis_figures.py --out figures/
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hydronet.components import edge_laws as el  # noqa: E402

T = el.TABLE_2_1
LEAK = dict(leakage=True, dr=T["dr"], eta=T["eta"])


def _rect(x, **kw):
    return el.rectangular_flow(x, T["dp"], 0.0, d=T["d"], u=T["u"], **kw)


def _tri(x, **kw):
    return el.triangular_flow(x, T["dp"], 0.0, d=T["d"], a4=T["a4"], b4=T["b4"], n_N=T["n_N"], u=T["u"], **kw)


def _circ(x, **kw):
    return el.circular_flow(x, T["dp"], 0.0, r=T["r"], n_N=T["n_N"], d=T["d"], u=T["u"], **kw)


#: file stem, law, flow symbol index (the thesis': 2 rectangular, 4 triangular, o circular),
#: zoom window (x range [m], q range [m^3/s]) as in the thesis' panels (b)
FIGURES = [
    ("figure_2_4", "rectangular notch", _rect, "2", ((4e-4, 6e-4), (0.0, 1.3e-4))),
    ("figure_2_7", "triangular notches", _tri, "4", ((2.4e-3, 2.6e-3), (3e-4, 4.5e-4))),
    ("figure_2_9", "circular notches", _circ, r"\circ", ((4e-4, 6e-4), (0.0, 1e-5))),
]


def _panel(ax, law, symbol: str, x: np.ndarray, title: str) -> None:
    ax.plot(x, law(x), "-", lw=1.6, label="ideal")
    ax.plot(x, law(x, **LEAK), "--", lw=1.6, label="leakage")
    ax.axvline(T["u"], color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("x [m]")
    ax.set_ylabel(rf"$q_{{{symbol}}}$, $q_{{{symbol} L}}$ [m$^3$/s]")
    ax.set_title(title, fontsize=10)
    ax.ticklabel_format(axis="both", style="sci", scilimits=(0, 0))
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=8)


def make_figures(out: Path) -> list[Path]:
    """Write one PNG per figure into ``out`` and return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, what, law, symbol, (xlim, ylim) in FIGURES:
        fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(10, 4))
        _panel(ax_a, law, symbol, np.linspace(0.0, 5e-3, 2001), f"(a) flow through {what}")
        _panel(ax_b, law, symbol, np.linspace(*xlim, 2001), "(b) zoomed")
        ax_b.set_xlim(*xlim)
        ax_b.set_ylim(*ylim)
        if law is _tri:
            ax_b.axvline(T["u"] + T["b4"], color="0.5", lw=0.8, ls=":")
        fig.suptitle(f"Figure {stem[len('figure_'):].replace('_', '.')}: {what}, overlap u = {T['u']} m, "
                     f"dp = {T['dp'] / 1e5:g} bar, n_N = {T['n_N']}", fontsize=10)
        fig.tight_layout()
        path = out / f"{stem}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output directory (default: figures/)")
    args = parser.parse_args(argv)
    for path in make_figures(args.out):
        print(path)


if __name__ == "__main__":
    main()
