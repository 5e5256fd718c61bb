"""Detection of sustained oscillations (limit cycles) in a simulated trajectory.

The signal is cut into cycles at its upward crossings of a reference level (the median of the
analysed window, or the mean over the complete cycles found with it). Per cycle: amplitude (half the peak-to-peak, extremes refined by a parabola through the three
samples around each) and the time of its maximum; the period is the spacing of those maxima. The amplitude ratio from one cycle to the next, fitted over the last cycles,
says whether the oscillation decays, grows or is sustained.

Cutting at level crossings rather than at peaks keeps one cycle per period also for relaxation
oscillations with several local extrema per period. The sampling must resolve a period
(>= ~20 samples per period for 1 % amplitude accuracy).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["LimitCycle", "detect_limit_cycle"]


@dataclass
class LimitCycle:
    """What :func:`detect_limit_cycle` found.

    Attributes
    ----------
    path : str
        Analysed variable.
    kind : str
        ``"sustained"``, ``"decaying"``, ``"growing"`` or ``"none"`` (no oscillation: steady,
        monotone or fewer than ``min_cycles`` cycles).
    period : float
        Mean period of the last cycles [s] (NaN for ``"none"``).
    amplitude : float
        Half peak-to-peak of the last cycle (unit of the variable).
    mean : float
        Time average over the last complete cycles (unit of the variable); the reference level
        when no cycle was found.
    growth_per_cycle : float
        Amplitude ratio from one cycle to the next (1: sustained).
    growth_rate : float
        ``ln(growth_per_cycle)/period`` [1/s] (> 0 growing).
    n_cycles : int
        Complete cycles found in the window.
    cycle_starts : numpy.ndarray
        Times of the upward level crossings [s].
    amplitudes : numpy.ndarray
        Amplitude of each complete cycle.
    period_spread : float
        Relative standard deviation of the periods used (irregular oscillation when large).
    message : str
        Why ``kind`` is "none", or notes.
    """

    path: str
    kind: str
    period: float = float("nan")
    amplitude: float = 0.0
    mean: float = float("nan")
    growth_per_cycle: float = float("nan")
    growth_rate: float = float("nan")
    n_cycles: int = 0
    cycle_starts: np.ndarray = field(default_factory=lambda: np.zeros(0))
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    period_spread: float = float("nan")
    message: str = ""

    @property
    def frequency(self) -> float:
        """``1/period`` [Hz]."""
        return 1.0 / self.period if self.period > 0 else float("nan")

    @property
    def sustained(self) -> bool:
        return self.kind == "sustained"

    def __str__(self) -> str:
        if self.kind == "none":
            return f"{self.path}: no oscillation ({self.message})"
        return (f"{self.path}: {self.kind} oscillation, period {self.period:.6g} s ({self.frequency:.5g} Hz), "
                f"amplitude {self.amplitude:.5g} about {self.mean:.5g}, amplitude ratio per cycle "
                f"{self.growth_per_cycle:.4f}")


def _extreme(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Time and value of the extreme at sample i, refined by a parabola through its neighbours."""
    if 0 < i < len(y) - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            d = 0.5 * (y0 - y2) / den
            if abs(d) <= 1:
                h = t[i + 1] - t[i] if d > 0 else t[i] - t[i - 1]
                return float(t[i] + d * h), float(y1 - 0.25 * (y0 - y2) * d)
    return float(t[i]), float(y[i])


def detect_limit_cycle(result: Any, path: str | None = None, *, t_from: float | None = None,
                       n_cycles: int = 5, min_cycles: int = 3, tol: float = 0.01,
                       min_amplitude: float | None = None) -> LimitCycle:
    """Detect an oscillation of ``path`` in a simulation result and classify it.

    Parameters
    ----------
    result : Result or (t, y) tuple
        A :class:`hydronet.Result` (then ``path`` is required) or time and value arrays.
    path : str, optional
        Variable to analyse.
    t_from : float, optional
        Analyse only ``t >= t_from`` [s] (skip the start transient). Default: the whole result.
    n_cycles : int
        Number of last cycles used for period, amplitude and growth.
    min_cycles : int
        Fewer complete cycles than this gives ``kind = "none"``.
    tol : float
        ``|growth_per_cycle - 1| <= tol`` counts as sustained.
    min_amplitude : float, optional
        Amplitudes below this are "no oscillation"; default ``1e-9*max(|mean|, range)``.

    Returns
    -------
    LimitCycle
    """
    if isinstance(result, tuple):
        t, y = (np.asarray(a, dtype=float).ravel() for a in result)
        name = path or "signal"
    else:
        if path is None:
            raise ValueError("detect_limit_cycle: give the path of the variable to analyse")
        t, y = np.asarray(result.t, dtype=float), np.asarray(result[path], dtype=float)
        name = path
    if t_from is not None:
        keep = t >= t_from
        t, y = t[keep], y[keep]
    if len(t) < 8:
        return LimitCycle(name, "none", message="fewer than 8 samples in the window")
    level = float(np.median(y))
    span = float(np.max(y) - np.min(y))
    floor = min_amplitude if min_amplitude is not None else 1e-9 * max(abs(level), span, 1e-300)
    if span / 2 <= floor:
        return LimitCycle(name, "none", mean=level, message="the signal is constant (steady)")
    def crossings(lev: float):
        d = y - lev
        up = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
        return up, t[up] - d[up] * (t[up + 1] - t[up]) / (d[up + 1] - d[up])

    # level 1: the median (near the equilibrium of a growing or decaying oscillation, the centre
    # of a sustained one); level 2: the mean over the complete cycles found with level 1. The
    # level giving more cycles wins (the second on a tie: it is unbiased by partial cycles).
    level = float(np.median(y))
    up, tc = crossings(level)
    if len(tc) >= 2:
        w = (t >= tc[0]) & (t <= tc[-1])
        if w.sum() >= 3:
            tw, yw = t[w], y[w]
            lev2 = float(np.sum(0.5 * (yw[1:] + yw[:-1]) * np.diff(tw)) / (tw[-1] - tw[0]))
            up2, tc2 = crossings(lev2)
            if len(tc2) >= len(tc):
                level, up, tc = lev2, up2, tc2
    if len(tc) < min_cycles + 1:
        return LimitCycle(name, "none", mean=level, cycle_starts=tc,
                          message=f"{max(len(tc) - 1, 0)} complete cycle(s) about the mean; need {min_cycles}")
    amps, t_max = [], []
    for k in range(len(up) - 1):
        seg = slice(up[k] + 1, up[k + 1] + 1)
        ys = y[seg]
        tmx, ymx = _extreme(t, y, up[k] + 1 + int(np.argmax(ys)))
        _, ymn = _extreme(t, y, up[k] + 1 + int(np.argmin(ys)))
        amps.append(0.5 * (ymx - ymn))
        t_max.append(tmx)
    amps = np.array(amps)
    # periods between the cycles' maxima: exact for a damped sine too, where level crossings
    # drift as the amplitude shrinks about a slightly offset level
    periods = np.diff(t_max) if len(t_max) >= 2 else np.diff(tc)
    use = slice(max(0, len(periods) - n_cycles), None)
    per = periods[use]
    a_use = amps[use]
    period = float(np.mean(per))
    # mean over the complete cycles used (a window of whole periods: no bias from a partial cycle)
    w = (t >= tc[-min(len(per), len(tc) - 1) - 1]) & (t <= tc[-1])
    if w.sum() >= 3:
        tw, yw = t[w], y[w]
        level = float(np.sum(0.5 * (yw[1:] + yw[:-1]) * np.diff(tw)) / (tw[-1] - tw[0]))
    spread = float(np.std(per) / period) if period > 0 else float("nan")
    amp = float(amps[-1])
    if amp <= floor:
        return LimitCycle(name, "none", mean=level, amplitude=amp, n_cycles=len(amps), cycle_starts=tc,
                          amplitudes=amps, message="oscillation amplitude below the threshold")
    if len(a_use) >= 2 and np.all(a_use > 0):
        slope = np.polyfit(np.arange(len(a_use)), np.log(a_use), 1)[0]
        ratio = float(np.exp(slope))
    else:
        ratio = float("nan")
    if not np.isfinite(ratio):
        kind = "none"
        msg = "cannot estimate the amplitude trend"
    elif abs(ratio - 1.0) <= tol:
        kind, msg = "sustained", ""
    elif ratio < 1.0:
        kind, msg = "decaying", ""
    else:
        kind, msg = "growing", ""
    if spread > 0.1:
        msg = (msg + "; " if msg else "") + f"irregular periods (spread {spread:.0%})"
    return LimitCycle(name, kind, period, amp, level, ratio, float(np.log(ratio) / period) if ratio > 0 else float("nan"),
                      len(amps), tc, amps, spread, msg)
