"""Identification of a clutch fed by a pressure control valve (thesis chapter 10, reconstructed [R]).

The consumer of the thesis' identification chapter: the direct-acting pressure control valve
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
2. the EKF, the UKF and the batch least-squares fit started from ±30 % wrong guesses of the
   identifiable parameters (``clutch.c_K`` and ``fluid.alpha_d`` held: see 1.), and the batch fit
   started from the UKF's estimate: estimates, sigma-distance to the truth, NEES, NIS, wall time.

Run: ``python examples/identify_clutch.py [--out DIR] [--seed N]`` (a few minutes on 2 cores).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import hydronet as hn
from hydronet.circuits.clutch_actuation import CLUTCH_DEFAULTS, add_valve_and_clutch, connect_valve_and_clutch
from hydronet.components import PressureSource, Tank
from hydronet.errors import SolverError
from hydronet.estimation import ExtendedKalmanFilter, UnscentedKalmanFilter, fit_parameters

#: the true values of the candidate parameters (defaults of clutch_actuation, a leak of 2e-12)
TRUTH = {"clutch.F_K0": 200.0, "clutch.c_K": 2e4, "clutch.x_fill": 2e-3, "clutch.G_leak": 2e-12,
         "fluid.E0": 1.65e9, "fluid.alpha_d": 0.6}
#: the wrong guesses: ±30 %
FACTORS = {"clutch.F_K0": 1.3, "clutch.c_K": 0.7, "clutch.x_fill": 1.3, "clutch.G_leak": 0.7,
           "fluid.E0": 1.3, "fluid.alpha_d": 0.7}
SIGMA_P = 0.05e5       # pressure sensor noise [Pa]
SIGMA_X = 2e-5         # travel sensor noise [m]
DT, T_END = 2e-3, 0.14


def clutch_fill_circuit() -> hn.Circuit:
    """Valve + clutch of ``clutch_actuation`` with an ideal line-pressure supply and a compressed cycle."""
    v = {k: d[0] for k, d in CLUTCH_DEFAULTS.items()}
    v.update(t_fill=0.005, T_pulse=0.03, t_ramp=0.06, T_ramp=0.06)
    c = hn.Circuit("clutch_fill")
    tank = c.add("tank", Tank(p=1e5))
    supply = c.add("supply", PressureSource(p=v["p_line"]))
    parts = add_valve_and_clutch(c, v, geometry="triangular", leakage=True)
    c.connect(tank.port, parts.valve.T)
    c.connect(supply.port, parts.valve.P)
    connect_valve_and_clutch(c, parts)
    return c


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("identify_clutch_figures"), help="directory for the figures")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--params", default="clutch.F_K0,clutch.x_fill,clutch.G_leak,fluid.E0",
                    help="comma-separated parameters to estimate (default: the ones pressure identifies)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    system = hn.compile(clutch_fill_circuit())
    t = np.arange(0.0, T_END + 1e-12, DT)
    true = hn.simulate(system, T_END, t_eval=t, params=TRUTH)
    print(f"{system}: kiss point reached at max travel {1e3 * true['clutch.x_K'].max():.3f} mm "
          f"(x_fill {1e3 * TRUTH['clutch.x_fill']:.1f} mm), final pressure {true['clutch.p_K'][-1] / 1e5:.2f} bar abs")

    identifiability(system, t, ["clutch.p_K"], [SIGMA_P])
    identifiability(system, t, ["clutch.p_K", "clutch.x_K"], [SIGMA_P, SIGMA_X])

    chosen = [p.strip() for p in args.params.split(",") if p.strip()]
    rng = np.random.default_rng(args.seed)
    y = true["clutch.p_K"] + SIGMA_P * rng.standard_normal(len(t))
    guesses = {p: TRUTH[p] * FACTORS[p] for p in chosen}
    truth = {p: TRUTH[p] for p in chosen}
    fixed = {p: v for p, v in TRUTH.items() if p not in chosen}
    print(f"\n-- estimation from ±30 % guesses: {', '.join(f'{p} = {g:.4g}' for p, g in guesses.items())} --")
    rows = []
    for cls in (ExtendedKalmanFilter, UnscentedKalmanFilter):
        name = cls.__name__
        f = cls(system, ["clutch.p_K"], params={p: (g, 0.3 * g) for p, g in guesses.items()},
                measurement_noise={"clutch.p_K": SIGMA_P}, fixed=fixed)
        t0 = time.perf_counter()
        try:
            est = f.run(t, {"clutch.p_K": y})
        except SolverError as exc:
            print(f"{name}: diverged after {time.perf_counter() - t0:.1f} s: {str(exc).splitlines()[0][:200]}")
            continue
        nees = est.nees(truth)[-1]
        lo, hi = est.nees_band(len(truth))
        nis, (nlo, nhi) = est.nis_mean()
        rows.append((name, {p: (est.final(p), est.sigma(p)[-1]) for p in chosen}, est.wall_time))
        print(f"{name}: {est.wall_time:.1f} s; final NEES {nees:.2f} (95 % band {lo:.2f}..{hi:.2f}); "
              f"mean NIS {nis:.2f} (band {nlo:.2f}..{nhi:.2f})")
        est.plot(*chosen, "clutch.p_K", truth={**truth, "clutch.p_K": true["clutch.p_K"]},
                 file=args.out / f"identify_clutch_{est.method.lower()}.png")
    t0 = time.perf_counter()
    fit = fit_parameters(system, t, {"clutch.p_K": y}, guesses, weights={"clutch.p_K": 1 / SIGMA_P},
                         absolute_sigma=True, fixed=fixed)
    rows.append(("fit (±30 % guesses)", {p: (fit.values[p], fit.stderr[p]) for p in chosen}, time.perf_counter() - t0))
    print(f"fit_parameters from the guesses: {fit.wall_time:.1f} s, {fit.nfev} simulations; weighted residual "
          f"rms {fit.sigma_residual:.3f}\n{fit.table()}")
    ukf = [r for r in rows if r[0] == "UnscentedKalmanFilter"]
    if ukf:
        # the usual two-stage identification: the recursive estimate starts the batch refinement
        start = {p: v for p, (v, _) in ukf[0][1].items()}
        t0 = time.perf_counter()
        fit2 = fit_parameters(system, t, {"clutch.p_K": y}, start, weights={"clutch.p_K": 1 / SIGMA_P},
                              absolute_sigma=True, fixed=fixed)
        rows.append(("fit (from the UKF)", {p: (fit2.values[p], fit2.stderr[p]) for p in chosen},
                     time.perf_counter() - t0))
        print(f"fit_parameters from the UKF estimate: {fit2.wall_time:.1f} s, {fit2.nfev} simulations; weighted "
              f"residual rms {fit2.sigma_residual:.3f}\n{fit2.table()}")

    print(f"\n{'':16s}" + "".join(f"{name:>30s}" for name, _, _ in rows))
    for p in chosen:
        cells = []
        for _, vals, _ in rows:
            v, s = vals[p]
            cells.append(f"{v:11.4g} ±{s:9.2g} ({(v - TRUTH[p]) / s:+5.1f}σ)")
        print(f"{p:16s}" + "".join(f"{c:>30s}" for c in cells))
    print(f"{'wall time [s]':16s}" + "".join(f"{w:>30.1f}" for _, _, w in rows))
    print(f"figures in {args.out}/")


if __name__ == "__main__":
    main()
