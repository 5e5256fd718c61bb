"""The identification case of thesis chapter 10 (reconstructed [R]): a clutch filled by a pressure
control valve, with the true parameter values, the ±30 % wrong guesses and the sensor noise.

Shared by ``examples/identify_clutch.py``, ``benchmarks/bench_estimation.py`` and
``tests/test_estimation_clutch.py`` so that the numbers they report are of one and the same case.

The direct-acting pressure control valve (``pressure_control_valve``, chapter 3) fills the clutch of
``clutch_actuation`` (chapter 4) through its feed orifice, with the values of ``CLUTCH_DEFAULTS``;
the main line (pump and relief regulator) is replaced by an ideal supply at the regulated line
pressure, so the model keeps the six states that matter (valve spool position and velocity, valve
chamber pressure, clutch pressure, piston position and velocity) [R]. The solenoid runs a
compressed fill-and-ramp cycle: fast-fill pulse from 5 ms to 35 ms, plateau, ramp from 60 ms to
120 ms. The piston reaches the kiss point ``x_fill`` at about 23 ms.
"""
from __future__ import annotations

import numpy as np

__all__ = ["TRUTH", "FACTORS", "SIGMA_P", "SIGMA_X", "DT", "T_END", "clutch_fill_circuit", "guesses",
           "measurements", "compare", "table"]

#: true values of the candidate parameters (defaults of clutch_actuation, a seal leak of 2e-12 m^3/(s Pa))
TRUTH = {"clutch.F_K0": 200.0, "clutch.c_K": 2e4, "clutch.x_fill": 2e-3, "clutch.G_leak": 2e-12,
         "fluid.E0": 1.65e9, "fluid.alpha_d": 0.6}
#: the wrong first guesses: truth times these factors (±30 %)
FACTORS = {"clutch.F_K0": 1.3, "clutch.c_K": 0.7, "clutch.x_fill": 1.3, "clutch.G_leak": 0.7,
           "fluid.E0": 1.3, "fluid.alpha_d": 0.7}
SIGMA_P = 0.05e5       #: clutch pressure sensor noise, standard deviation [Pa]
SIGMA_X = 2e-5         #: piston travel sensor noise, standard deviation [m]
DT = 2e-3              #: sample interval [s] (500 Hz)
T_END = 0.14           #: end of the cycle [s]


def clutch_fill_circuit(t_fill: float = 0.005, T_pulse: float = 0.03, t_ramp: float = 0.06,
                        T_ramp: float = 0.06):
    """Valve + clutch of ``clutch_actuation`` with an ideal line-pressure supply.

    Parameters
    ----------
    t_fill, T_pulse : float
        Start [s] (default 5 ms) and length [s] (default 30 ms) of the fast-fill pulse.
    t_ramp, T_ramp : float
        Start [s] (default 60 ms) and length [s] (default 60 ms) of the pressure ramp.

    Returns
    -------
    hydronet.Circuit
    """
    import hydronet as hn
    from ..circuits.clutch_actuation import CLUTCH_DEFAULTS, add_valve_and_clutch, connect_valve_and_clutch
    from ..components import PressureSource, Tank
    v = {k: d[0] for k, d in CLUTCH_DEFAULTS.items()}
    v.update(t_fill=t_fill, T_pulse=T_pulse, t_ramp=t_ramp, T_ramp=T_ramp)
    c = hn.Circuit("clutch_fill")
    tank = c.add("tank", Tank(p=1e5))
    supply = c.add("supply", PressureSource(p=v["p_line"]))
    parts = add_valve_and_clutch(c, v, geometry="triangular", leakage=True)
    c.connect(tank.port, parts.valve.T)
    c.connect(supply.port, parts.valve.P)
    connect_valve_and_clutch(c, parts)
    return c


def guesses(chosen, factors: dict | None = None) -> tuple[dict[str, float], dict[str, float]]:
    """(wrong guesses of the ``chosen`` parameters, true values of the others held fixed).

    ``factors`` overrides entries of :data:`FACTORS`.
    """
    f = {**FACTORS, **(factors or {})}
    g = {p: TRUTH[p] * f[p] for p in chosen}
    return g, {p: v for p, v in TRUTH.items() if p not in g}


def measurements(system, t: np.ndarray, seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(noisy measurements, clean true outputs) of ``clutch.p_K`` and ``clutch.x_K`` at ``t``.

    White Gaussian noise of :data:`SIGMA_P` and :data:`SIGMA_X`, drawn from ``seed`` (pressure
    first, then travel).
    """
    import hydronet as hn
    true = hn.simulate(system, float(t[-1]), t_eval=t, params=TRUTH)
    rng = np.random.default_rng(seed)
    clean = {"clutch.p_K": np.asarray(true["clutch.p_K"]), "clutch.x_K": np.asarray(true["clutch.x_K"])}
    noisy = {"clutch.p_K": clean["clutch.p_K"] + SIGMA_P * rng.standard_normal(len(t)),
             "clutch.x_K": clean["clutch.x_K"] + SIGMA_X * rng.standard_normal(len(t))}
    return noisy, clean


def compare(system, t: np.ndarray, y: dict, chosen, outputs=("clutch.p_K",), *, methods=None,
            factors: dict | None = None, log=print) -> list[dict]:
    """Run the estimators side by side on the case from the ±30 % guesses.

    Parameters
    ----------
    system : System
        ``hn.compile(clutch_fill_circuit())``.
    t, y : numpy.ndarray, dict
        Sample times [s] and the noisy measurements (:func:`measurements`).
    chosen : list of str
        Estimated parameters (the others held at :data:`TRUTH`).
    outputs : sequence of str
        Measured outputs (``clutch.p_K``, optionally ``clutch.x_K``).
    methods : list of str, optional
        Any of "EKF", "IEKF", "UKF", "UKF (looped)", "fit", "fit (multi-start)",
        "fit (from UKF)"; default all but "UKF (looped)".
    factors : dict, optional
        Overrides of :data:`FACTORS` (the wrong guesses).
    log : callable
        Where progress lines go (default ``print``).

    Returns
    -------
    list of dict
        Per method: ``name``, ``values`` and ``sigma`` (dicts by parameter), ``nees`` (final,
        filters; NaN for fits), ``wall`` [s], ``estimate`` (the Estimate or FitResult) and
        ``error`` (the message of a failed run, else None).
    """
    import time

    from ..errors import SolverError
    from .batch import fit_parameters
    from .iterated import IteratedExtendedKalmanFilter
    from .kalman import ExtendedKalmanFilter, UnscentedKalmanFilter
    from .multistart import fit_multistart
    methods = list(methods or ["EKF", "IEKF", "UKF", "fit", "fit (multi-start)", "fit (from UKF)"])
    g, fixed = guesses(chosen, factors)
    noise = {"clutch.p_K": SIGMA_P, "clutch.x_K": SIGMA_X}
    outputs = list(outputs)
    data = {o: y[o] for o in outputs}
    weights = {o: 1.0 / noise[o] for o in outputs}
    truth = {p: TRUTH[p] for p in chosen}
    filters = {"EKF": (ExtendedKalmanFilter, {}), "IEKF": (IteratedExtendedKalmanFilter, {}),
               "UKF": (UnscentedKalmanFilter, {}), "UKF (looped)": (UnscentedKalmanFilter, {"batched": False})}
    rows: list[dict] = []
    ukf_values = None
    for name in methods:
        row = {"name": name, "values": {}, "sigma": {}, "nees": float("nan"), "wall": float("nan"),
               "estimate": None, "error": None}
        t0 = time.perf_counter()
        try:
            if name in filters:
                cls, extra = filters[name]
                f = cls(system, outputs, params={p: (v, 0.3 * v) for p, v in g.items()},
                        measurement_noise={o: noise[o] for o in outputs}, fixed=fixed, **extra)
                est = f.run(t, data)
                row["values"] = {p: est.final(p) for p in chosen}
                row["sigma"] = {p: float(est.sigma(p)[-1]) for p in chosen}
                row["nees"] = float(est.nees(truth)[-1])
                if name == "UKF":
                    ukf_values = row["values"]
            else:
                if name == "fit":
                    fit = fit_parameters(system, t, data, g, weights=weights, absolute_sigma=True, fixed=fixed)
                elif name == "fit (multi-start)":
                    fit = fit_multistart(system, t, data, g, weights=weights, absolute_sigma=True, fixed=fixed)
                elif name == "fit (from UKF)":
                    if ukf_values is None:
                        raise ValueError("needs the UKF's estimate: list 'UKF' before 'fit (from UKF)'")
                    fit = fit_parameters(system, t, data, ukf_values, weights=weights, absolute_sigma=True,
                                         fixed=fixed)
                else:
                    raise ValueError(f"compare: unknown method {name!r}")
                est = fit
                row["values"], row["sigma"] = dict(fit.values), dict(fit.stderr)
            row["estimate"] = est
        except SolverError as exc:
            row["error"] = str(exc).splitlines()[0][:160]
        row["wall"] = time.perf_counter() - t0
        log(f"{name:18s} {row['wall']:7.1f} s" + (f"  failed: {row['error']}" if row["error"] else ""))
        rows.append(row)
    return rows


def table(rows: list[dict], chosen) -> str:
    """Side-by-side text table of :func:`compare`'s rows: estimate ± sigma (distance to the truth
    in sigmas), final NEES and wall time."""
    w = 29
    lines = [f"{'':16s}" + "".join(f"{r['name']:>{w}s}" for r in rows)]
    for p in chosen:
        cells = []
        for r in rows:
            if r["error"] or p not in r["values"]:
                cells.append("failed")
                continue
            v, s = r["values"][p], r["sigma"][p]
            d = (v - TRUTH[p]) / s if s > 0 else float("inf")
            cells.append(f"{v:10.4g} ±{s:8.2g} ({d:+6.1f}σ)")
        lines.append(f"{p:16s}" + "".join(f"{c:>{w}s}" for c in cells))
    lines.append(f"{'final NEES':16s}" + "".join(f"{r['nees']:>{w}.3g}" for r in rows))
    lines.append(f"{'wall time [s]':16s}" + "".join(f"{r['wall']:>{w}.1f}" for r in rows))
    return "\n".join(lines)
