"""Frequency response: Bode data from the linearization, and the forced response by simulation.

The two are meant to be compared: for small forcing amplitudes the simulated steady oscillation
must match the linear model's gain and phase; for large ones the difference measures the
circuit's nonlinearity.

Forcing by simulation goes through a :class:`hydronet.components.Sine` block in the circuit,
named by its path (``sine="sine"``): the parameters ``<sine>.f`` [Hz] and ``<sine>.amplitude``
are set for each run, the operating point is the steady state with amplitude 0 (the signal is
``<sine>.offset``). The small-signal counterpart of that block is the parameter input
``<sine>.offset`` of :func:`~hydronet.analysis.linearize`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import ParameterError, UnknownPathError
from ..solvers.initialization import OperatingPoint, steady_state
from ..solvers.simulate import simulate
from ..util import save_figure, suggest
from .linearize import LinearModel, check_paths, linearize

__all__ = ["Bode", "bode", "ForcedResponse", "forced_response", "fit_harmonic", "compare_responses"]


@dataclass
class Bode:
    """Frequency response of one input/output pair of a linear model.

    Attributes
    ----------
    freqs : numpy.ndarray
        Frequencies [Hz].
    response : numpy.ndarray of complex
        ``G(j 2 pi f)`` in output units per input unit.
    input, output : str
    """

    freqs: np.ndarray
    response: np.ndarray
    input: str
    output: str

    @property
    def magnitude(self) -> np.ndarray:
        """``|G|`` [output unit / input unit]."""
        return np.abs(self.response)

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |G|`` [dB]."""
        return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of ``G`` [deg], unwrapped along frequency."""
        return np.degrees(np.unwrap(np.angle(self.response)))

    def plot(self, file: str | Path | None = None, *, forced: "ForcedResponse | None" = None, axes: Any = None):
        """Magnitude (log-log) and phase over frequency; ``forced`` adds simulated points.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib
        if file is not None and axes is None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        if axes is None:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
        else:
            fig = axes[0].figure
        a1, a2 = axes
        a1.loglog(self.freqs, self.magnitude, "-", label="linearization")
        ph = self.phase_deg
        a2.semilogx(self.freqs, ph, "-", label="linearization")
        if forced is not None:
            a1.loglog(forced.freqs, forced.gain, "o", mfc="none", label="forced response (simulation)")
            ref = np.interp(forced.freqs, self.freqs, ph)
            fp = forced.phase_deg + 360.0 * np.round((ref - forced.phase_deg) / 360.0)
            a2.semilogx(forced.freqs, fp, "o", mfc="none", label="forced response (simulation)")
        a1.set_ylabel(f"|{self.output} / {self.input}|")
        a2.set_ylabel("phase [deg]")
        a2.set_xlabel("frequency [Hz]")
        for a in axes:
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=8)
        fig.tight_layout()
        if file is not None:
            save_figure(fig, file, "the Bode plot")
        return fig


def bode(model: LinearModel | Any, input: str, output: str, freqs: Sequence[float] | np.ndarray, *,
         op: OperatingPoint | None = None, params: dict[str, float] | None = None,
         input_values: dict[str, float] | None = None) -> Bode:
    """Bode data of ``output`` per ``input``.

    Parameters
    ----------
    model : LinearModel or System
        A linear model, or a system to linearize (at ``op`` or at the steady state for ``params``).
    input : str
        Input path: external input or parameter (e.g. ``"sine.offset"``).
    output : str
        Output path.
    freqs : array_like
        Frequencies [Hz].
    op, params : OperatingPoint, dict, optional
        Operating point / parameter overrides when ``model`` is a system.
    input_values : dict, optional
        Values of the external inputs at the operating point (by path), when ``op`` is not given.

    Raises
    ------
    ParameterError
        A frequency that is not a finite number > 0 (a Bode plot is logarithmic in frequency;
        the static gain is ``model.frequency_response([f_small], ...)``).
    UnknownPathError
        ``input`` or ``output`` is not a path of the model (close names suggested).
    """
    f = check_frequencies(freqs, "bode")
    if isinstance(model, LinearModel):
        for path, names, what in ((input, model.inputs, "input"), (output, model.outputs, "output")):
            if path not in names:
                raise UnknownPathError(f"bode: {what} '{path}' is not one of the linear model's {what}s: "
                                       f"{', '.join(names) or 'none'}{suggest(str(path), names)}")
    else:
        check_paths(model, [input], [output], "bode")
        model = linearize(model, op, params=params, inputs=[input], outputs=[output], input_values=input_values)
    return Bode(f, model.frequency_response(f, input, output), input, output)


def check_frequencies(freqs: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    """``freqs`` as a 1-D float array [Hz]; refuse (ParameterError) an empty set or a value that
    is not a finite number > 0, naming the first bad one."""
    try:
        f = np.asarray(freqs, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: frequencies must be numbers [Hz], got {freqs!r}") from None
    if f.size == 0:
        raise ParameterError(f"{what}: no frequencies given")
    bad = np.flatnonzero(~(np.isfinite(f) & (f > 0)))
    if bad.size:
        raise ParameterError(f"{what}: frequencies must be finite and > 0 Hz, got {float(f[bad[0]])!r} at index "
                             f"{int(bad[0])}; use e.g. np.logspace(-1, 3, 200)")
    return f


# --------------------------------------------------------------------------------------------
# forced response by simulation


def fit_harmonic(t: np.ndarray, y: np.ndarray, f: float) -> tuple[float, float, float, float]:
    """Least-squares fit ``y ~ c + Y sin(2 pi f t + phi)``.

    Returns
    -------
    mean, amplitude, phase, residual : float
        ``c``, ``Y`` (unit of y), ``phi`` [rad] and the rms misfit relative to ``Y`` (harmonics and
        transients left in the data show up here).
    """
    w = 2 * np.pi * f
    M = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(M, y, rcond=None)
    c, a, b = coef
    amp = float(np.hypot(a, b))
    res = y - M @ coef
    rel = float(np.sqrt(np.mean(res ** 2)) / amp) if amp > 0 else float("inf")
    return float(c), amp, float(np.arctan2(a, b)), rel


@dataclass
class ForcedResponse:
    """Steady harmonic response found by simulation, per forcing frequency.

    Attributes
    ----------
    freqs : numpy.ndarray
        Forcing frequencies [Hz].
    gain : numpy.ndarray
        Output amplitude per input amplitude at the forcing frequency.
    phase_deg : numpy.ndarray
        Phase of the output relative to the input sine [deg], in (-180, 180].
    mean : numpy.ndarray
        Mean of the output over the fitted periods.
    residual : numpy.ndarray
        Relative rms misfit of the one-harmonic fit (nonlinearity, unsettled transient).
    amplitude : float
        Input amplitude used.
    settle_time : numpy.ndarray
        Simulated time before the fitted window [s].
    sine, output : str
    """

    freqs: np.ndarray
    gain: np.ndarray
    phase_deg: np.ndarray
    mean: np.ndarray
    residual: np.ndarray
    amplitude: float
    settle_time: np.ndarray
    sine: str
    output: str
    stats: list[dict] = field(default_factory=list)

    @property
    def response(self) -> np.ndarray:
        """Complex gain ``gain * exp(j phase)``, comparable to ``Bode.response``."""
        return self.gain * np.exp(1j * np.radians(self.phase_deg))


def forced_response(system: Any, sine: str, output: str, freqs: Sequence[float] | np.ndarray, *,
                    amplitude: float, params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                    inputs: dict[str, float] | None = None, op: OperatingPoint | None = None, n_fit: int = 4,
                    n_settle: int = 10, settle_time: float | None = None, decay: float = 12.0,
                    max_settle_time: float | None = None, points_per_period: int = 64, solver: str = "cvodes",
                    rtol: float = 1e-9, atol: float = 1e-11) -> ForcedResponse:
    """Simulate the harmonic forcing through a ``Sine`` block until the oscillation is steady, and
    fit amplitude and phase at the forcing frequency on the last ``n_fit`` periods.

    Parameters
    ----------
    system : System
    sine : str
        Path of the ``Sine`` block (its ``f``, ``amplitude``, ``phase`` and ``t0`` are set).
    output : str
        Output path to analyse.
    freqs : array_like
        Forcing frequencies [Hz].
    amplitude : float
        Forcing amplitude (unit of the sine's signal, e.g. N for a force).
    params, start, inputs : dict, optional
        Parameter overrides, start guesses, external input values.
    op : OperatingPoint, optional
        Operating point to start from (default: steady state with the sine amplitude 0).
    n_fit : int
        Periods used for the fit.
    n_settle : int
        Minimum number of periods simulated before the fit.
    settle_time : float, optional
        Time [s] simulated before the fit; default ``max(n_settle/f, decay/sigma)`` where
        ``sigma`` is the slowest decay rate of the linearization (``exp(-decay)`` of the start
        transient is left).
    decay : float
        See ``settle_time``.
    max_settle_time : float, optional
        Upper limit of the automatic settle time [s].
    points_per_period : int
        Output samples per period in the fitted window.
    solver, rtol, atol : str, float, float
        Passed to :func:`hydronet.simulate`.

    Returns
    -------
    ForcedResponse
    """
    check_frequencies(freqs, "forced_response")
    if f"{sine}.f" not in system.parameters:
        raise UnknownPathError(f"forced_response: '{sine}' is not a Sine block of {system.name} (no parameter "
                               f"'{sine}.f'){suggest(f'{sine}.f', list(system.parameters))}")
    system.output_index(output)
    base = dict(params or {})
    base.update({f"{sine}.amplitude": 0.0, f"{sine}.phase": 0.0, f"{sine}.t0": 0.0})
    if op is None:
        op = steady_state(system, params=base, start=start, inputs=inputs)
    sigma = None
    if settle_time is None:
        modes = linearize(system, op, inputs=[], outputs=[]).eig()
        if modes.max_real >= 0:
            raise ValueError(f"forced_response: the operating point is not asymptotically stable "
                             f"(max Re(lambda) = {modes.max_real:.4g} 1/s); no steady oscillation to fit")
        sigma = -modes.max_real
    x_start = {s: float(v) for s, v in zip(system.states, op.x)}
    for a, v in zip(system.algebraics, op.z):
        x_start[a] = float(v)
    f_arr = np.asarray(freqs, dtype=float).ravel()
    gain, phase, mean, resid, settle, stats = [], [], [], [], [], []
    for f in f_arr:
        T = 1.0 / f
        ts = settle_time if settle_time is not None else max(n_settle * T, decay / sigma)
        if max_settle_time is not None:
            ts = min(ts, max_settle_time)
        ts = np.ceil(ts / T) * T
        t_end = ts + n_fit * T
        t_eval = np.linspace(ts, t_end, n_fit * points_per_period + 1)
        pr = dict(base)
        pr.update({f"{sine}.f": float(f), f"{sine}.amplitude": float(amplitude)})
        res = simulate(system, t_end, solver=solver, rtol=rtol, atol=atol, params=pr, start=x_start,
                       inputs=inputs, t_eval=t_eval)
        win = res.t >= ts - 1e-12 * t_end          # the result also holds the start point t = 0
        c, amp, phi, rel = fit_harmonic(res.t[win], res[output][win], f)
        gain.append(amp / abs(amplitude))
        phase.append(np.degrees(phi) + (180.0 if amplitude < 0 else 0.0))
        mean.append(c)
        resid.append(rel)
        settle.append(ts)
        stats.append(dict(res.stats))
    ph = (np.array(phase) + 180.0) % 360.0 - 180.0
    return ForcedResponse(f_arr, np.array(gain), ph, np.array(mean), np.array(resid), float(amplitude),
                          np.array(settle), sine, output, stats)


def compare_responses(linear: Bode, forced: ForcedResponse) -> dict[str, np.ndarray | float]:
    """Gain and phase differences between simulation and linearization at the forced frequencies.

    Returns
    -------
    dict
        ``gain_error`` (relative, forced/linear - 1), ``phase_error_deg`` (forced - linear,
        wrapped to +-180), and their largest magnitudes ``max_gain_error``,
        ``max_phase_error_deg``.
    """
    ref = np.array([linear.response[np.argmin(np.abs(linear.freqs - f))] if np.any(np.isclose(linear.freqs, f))
                    else np.nan for f in forced.freqs])
    missing = ~np.isfinite(ref)
    if missing.any():
        raise ValueError("compare_responses: the Bode data must contain every forced frequency")
    ratio = forced.response / ref
    gain_err = np.abs(ratio) - 1.0
    ph_err = np.degrees(np.angle(ratio))
    return {"gain_error": gain_err, "phase_error_deg": ph_err,
            "max_gain_error": float(np.max(np.abs(gain_err))), "max_phase_error_deg": float(np.max(np.abs(ph_err)))}
