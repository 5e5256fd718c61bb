"""Identification of a clutch fed by a pressure control valve (thesis chapter 10, reconstructed [R]).

The consumer of the thesis' identification chapter (built by ``hydronet.estimation.thesis_case``): the
direct-acting pressure control valve
(``pressure_control_valve``, chapter 3) fills the clutch of ``clutch_actuation`` (chapter 4) through
its feed orifice. The values are those of ``clutch_actuation`` (``CLUTCH_DEFAULTS``); the main line
(pump and relief regulator) is replaced by an ideal supply at the regulated line pressure, so the
estimators' model keeps the six states that matter (valve spool, valve chamber, clutch piston)
[R]. The solenoid runs a compressed fill-and-ramp cycle (fast-fill pulse, plateau, ramp).

Unknown: return-spring preload ``clutch.F_K0`` and stiffness ``clutch.c_K``, the kiss point
``clutch.x_fill`` (fill volume A_K*x_fill), the seal leakage ``clutch.G_leak``, the bulk modulus
``fluid.E0`` and the discharge coefficient ``fluid.alpha_d`` (gamma_F = alpha_d*sqrt(2/rho)).
Measured: the clutch pressure ``clutch.p_K`` with white noise, sampled at 500 Hz (a second
sensor, the piston travel ``clutch.x_K``, for comparison).

What it prints (and plots into ``--out``):

1. identifiability: standard errors and correlations from the Fisher information at the truth,
   pressure alone and with the travel sensor;
2. side by side from ±30 % wrong guesses of the identifiable parameters (``clutch.c_K`` and
   ``fluid.alpha_d`` held: see 1.): EKF, iterated EKF, UKF (sigma points in one mapped integrator
   call), the batch fit from the raw guesses, the multi-start fit and the fit started from the
   UKF's estimate -- estimate ± sigma, distance to the truth in sigmas, final NEES, wall time;
3. what the second sensor adds: the UKF with ``fluid.alpha_d`` estimated too, pressure alone and
   pressure + travel -- sigmas and the x_fill/alpha_d correlation of the final covariance.

Run: ``python examples/identify_clutch.py [--out DIR] [--seed N] [--quick]`` (about ten minutes on
2 shared cores; ``--quick`` skips the slow iterated EKF and multi-start fit).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet.estimation import fit_parameters
from hydronet.estimation.thesis_case import (DT, SIGMA_P, SIGMA_X, T_END, TRUTH, clutch_fill_circuit, compare,
                                             measurements, table)


def identifiability(system, t, outputs, sigmas) -> None:
    """Standard errors and correlations of all candidates from the Fisher information at the truth
    (one simulation with sensitivities: ``fit_parameters`` started at the truth on clean data)."""
    clean = hn.simulate(system, T_END, t_eval=t, params=TRUTH)
    y = {p: clean[p] for p in outputs}
    fit = fit_parameters(system, t, y, TRUTH, weights={p: 1 / s for p, s in zip(outputs, sigmas)},
                         absolute_sigma=True, max_nfev=1)
    print(f"\n-- identifiability with {' + '.join(outputs)} (Cramer-Rao bound at the truth) --")
    names = list(TRUTH)
    print(f"{'parameter':16s} {'rel. stderr':>11s}   correlation")
    for i, p in enumerate(names):
        print(f"{p:16s} {100 * fit.stderr[p] / TRUTH[p]:10.3g}%   " + " ".join(f"{c:+.2f}" for c in fit.correlation[i]))
    print(f"condition number of the Fisher information: {fit.condition:.3g}")


def plot_filters(rows, chosen, clean, out: Path, tag: str) -> None:
    """Estimates with their 3-sigma bands and the NIS of each filter run that did not fail."""
    for r in rows:
        est = r["estimate"]
        if r["error"] or not hasattr(est, "plot"):
            continue
        name = r["name"].lower().replace(" ", "_").replace("(", "").replace(")", "")
        est.plot(*chosen, *est.outputs, truth={**{p: TRUTH[p] for p in chosen}, **{o: clean[o] for o in est.outputs}},
                 file=out / f"identify_clutch_{tag}_{name}.png")


def second_sensor(system, t, y, clean, out: Path) -> None:
    """The UKF with alpha_d estimated as well: pressure alone against pressure + piston travel."""
    chosen = ["clutch.F_K0", "clutch.x_fill", "clutch.G_leak", "fluid.E0", "fluid.alpha_d"]
    print(f"\n-- second sensor: UKF on {', '.join(chosen)} --")
    i, j = chosen.index("clutch.x_fill"), chosen.index("fluid.alpha_d")
    for outputs in (["clutch.p_K"], ["clutch.p_K", "clutch.x_K"]):
        rows = compare(system, t, y, chosen, outputs, methods=["UKF"], log=lambda s: None)
        r = rows[0]
        label = " + ".join(outputs)
        if r["error"]:
            print(f"{label}: UKF failed: {r['error']}")
            continue
        C = r["estimate"].covariance(chosen)[-1]
        sd = np.sqrt(np.diag(C))
        print(f"{label}: final NEES {r['nees']:.2f}, corr(x_fill, alpha_d) = {C[i, j] / (sd[i] * sd[j]):+.3f}, "
              f"{r['wall']:.1f} s")
        print(table(rows, chosen))
        plot_filters(rows, chosen, clean, out, "sensors_" + "_".join(o.split(".")[1] for o in outputs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("identify_clutch_figures"), help="directory for the figures")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--params", default="clutch.F_K0,clutch.x_fill,clutch.G_leak,fluid.E0",
                    help="comma-separated parameters to estimate (default: the ones pressure identifies)")
    ap.add_argument("--quick", action="store_true", help="skip the iterated EKF and the multi-start fit")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    system = hn.compile(clutch_fill_circuit())
    t = np.arange(0.0, T_END + 1e-12, DT)
    y, clean = measurements(system, t, seed=args.seed)
    true = hn.simulate(system, T_END, t_eval=t, params=TRUTH)
    print(f"{system}: kiss point reached at max travel {1e3 * true['clutch.x_K'].max():.3f} mm "
          f"(x_fill {1e3 * TRUTH['clutch.x_fill']:.1f} mm), final pressure {true['clutch.p_K'][-1] / 1e5:.2f} bar abs")

    identifiability(system, t, ["clutch.p_K"], [SIGMA_P])
    identifiability(system, t, ["clutch.p_K", "clutch.x_K"], [SIGMA_P, SIGMA_X])

    chosen = [p.strip() for p in args.params.split(",") if p.strip()]
    methods = ["EKF", "IEKF", "UKF", "fit", "fit (multi-start)", "fit (from UKF)"]
    if args.quick:
        methods = [m for m in methods if m not in ("IEKF", "fit (multi-start)")]
    print("\n-- estimation from ±30 % guesses, clutch pressure only --")
    rows = compare(system, t, y, chosen, ["clutch.p_K"], methods=methods)
    print(table(rows, chosen))
    plot_filters(rows, chosen, clean, args.out, "pressure")
    second_sensor(system, t, y, clean, args.out)
    print(f"figures in {args.out}/")


if __name__ == "__main__":
    main()
