"""Stability maps of the pressure control valve over (p_S - p, X) for the three notch types.

Thesis chapter 3 / reference section 4: the rectangular edge is unstable for nearly all pressure
differences, triangular notches have a larger stable region than circular ones, and more spool
damping enlarges every region. The maps here use one duty grid for every notch, load orifice area
x supply pressure at a solenoid force of 70 N, so that each notch works at the same loads and
supplies; each operating point is drawn at its own coordinates ``p_S - p`` [bar] and
``X = x/u`` (the supply edge is open for ``X > 1``). Ideal edges by default (``--leakage`` for
the thesis' leakage model).

Outputs in ``--out``: ``pcv_map_<notch>.png`` (largest real part of the eigenvalues, boundary
``max Re = 0`` in black), ``eigenvalues.txt`` (modes at the default operating point per notch and
the stable shares per damping) and ``summary.json`` (the same numbers).

    python examples/pcv_stability.py --out figures/ [--quick] [--leakage] [--workers N]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

GEOMETRIES = ("rectangular", "triangular", "circular")
F_M = 70.0                     # N, solenoid force of the maps and of the eigenvalue table


def compute_map(geometry: str, d: float, load_areas: np.ndarray, supply: np.ndarray, *, leakage: bool,
                workers: int | None):
    """Stability map of one notch over load area [m^2] x supply pressure [Pa] at damping ``d`` [N s/m].

    Returns the compiled system and the :class:`hydronet.analysis.StabilityMap`.
    """
    import hydronet as hn
    from hydronet.analysis import stability_map
    system = hn.compile(hn.circuits.get("pressure_control_valve", geometry=geometry, leakage=leakage,
                                        solenoid="input"))
    smap = stability_map(system, {"load.A": load_areas}, {"supply.p": supply}, params={"valve.d": d},
                         inputs={"valve.F_M": F_M}, start={"consumer.port.p": 10e5, "valve.x": 6e-4},
                         workers=workers, refine=False)
    return system, smap


def plot_map(system, smap, geometry: str, d: float, file: Path) -> None:
    """Largest real part over (p_S - p [bar], X = x/u) with the boundary max Re = 0."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    u = dict(zip(system.parameters, system.p_default))["valve.u_PA"]
    supply = smap.axes[1][1]
    X = smap.states[..., system.states.index("valve.x")] / u
    dp = (supply[None, :] - smap.states[..., system.states.index("consumer.port.p")]) / 1e5
    z = np.ma.masked_invalid(smap.max_real)
    vmax = float(np.nanmax(np.abs(smap.max_real))) or 1.0
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    mesh = ax.pcolormesh(dp, X, z, cmap="RdBu_r", shading="gouraud",
                         norm=mcolors.SymLogNorm(linthresh=max(1e-3 * vmax, 1e-9), vmin=-vmax, vmax=vmax))
    fig.colorbar(mesh, ax=ax, label="max Re(lambda) [1/s]")
    if np.nanmin(smap.max_real) < 0 < np.nanmax(smap.max_real):
        ax.contour(dp, X, smap.max_real, levels=[0.0], colors="k", linewidths=1.5)
    ax.plot(dp.ravel(), X.ravel(), "k.", ms=2)
    ax.set_xlabel("p_S - p [bar]")
    ax.set_ylabel("X = x/u [-]")
    ax.set_title(f"{geometry} notch, d = {d:g} N s/m: {100 * smap.stable.mean():.0f} % stable")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def default_modes(geometry: str, leakage: bool) -> tuple[dict, str]:
    """Operating point and modes of the circuit's defaults at F_M = 70 N."""
    import hydronet as hn
    from hydronet.analysis import linearize
    system = hn.compile(hn.circuits.get("pressure_control_valve", geometry=geometry, leakage=leakage,
                                        solenoid="input"))
    op = hn.steady_state(system, inputs={"valve.F_M": F_M}, start={"consumer.port.p": 10e5, "valve.x": 6e-4})
    modes = linearize(system, op).eig()
    point = {s: float(v) for s, v in zip(system.states, op.x)}
    entry = {"operating_point": point, "max_real": modes.max_real,
             "eigenvalues": [[float(l.real), float(l.imag)] for l in modes.eigenvalues],
             "dominant_states": modes.dominant.states if modes.dominant else []}
    text = (f"{geometry}: p = {point['consumer.port.p'] / 1e5:.4f} bar, x = {1e3 * point['valve.x']:.4f} mm, "
            f"{'stable' if modes.stable else 'UNSTABLE'}\n{modes.table()}\n")
    return entry, text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--quick", action="store_true", help="coarse 6x6 grids, one damping (for tests)")
    ap.add_argument("--leakage", action="store_true", help="thesis leakage model on the edges")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores; 0: serial)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    n = 6 if args.quick else 24
    load_areas = np.geomspace(1e-8, 3e-7, n)          # m^2
    supply = np.linspace(15e5, 50e5, n)               # Pa
    dampings = (20.0,) if args.quick else (5.0, 10.0, 20.0, 40.0)
    workers = 0 if args.quick and args.workers is None else args.workers

    summary: dict = {"F_M": F_M, "leakage": args.leakage, "grid": n, "stable_share": {}, "default": {}}
    lines = [f"pressure control valve, F_M = {F_M:g} N, {'leakage' if args.leakage else 'ideal edges'}\n"]
    for geo in GEOMETRIES:
        entry, text = default_modes(geo, args.leakage)
        summary["default"][geo] = entry
        lines.append(text)
    lines.append(f"stable share of the {n}x{n} duty grid (load area x supply pressure):")
    lines.append(f"{'d [N s/m]':>10}" + "".join(f"{g:>14}" for g in GEOMETRIES))
    for d in dampings:
        row = {}
        for geo in GEOMETRIES:
            system, smap = compute_map(geo, d, load_areas, supply, leakage=args.leakage, workers=workers)
            row[geo] = float(smap.stable.mean())
            if d == 20.0:
                plot_map(system, smap, geo, d, args.out / f"pcv_map_{geo}.png")
        summary["stable_share"][f"{d:g}"] = row
        lines.append(f"{d:>10g}" + "".join(f"{100 * row[g]:>13.1f}%" for g in GEOMETRIES))
    (args.out / "eigenvalues.txt").write_text("\n".join(lines) + "\n")
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
