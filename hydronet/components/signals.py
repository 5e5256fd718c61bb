"""Signal sources and blocks: time-dependent inputs with their non-smooth instants declared as
breakpoints, so integrators restart exactly there instead of stepping over a kink."""
from __future__ import annotations

from typing import Iterable, Sequence

import casadi as ca
import numpy as np

from ..core import Component, Eq, Parameter, RealInput, RealOutput, time
from ..errors import ParameterError

__all__ = ["Constant", "Step", "Ramp", "Sine", "Table", "Gain", "Add"]


class Constant(Component):
    """Constant signal ``y = k``.

    Parameters
    ----------
    k : float
        Value, default 0.
    """

    y = RealOutput("constant value")
    k = Parameter(0.0, description="value")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.y, self.k)]


class Step(Component):
    """Step ``y = offset + height`` for ``t >= t0``, else ``offset``; breakpoint at ``t0``.

    Parameters
    ----------
    offset, height : float
        Value before the step and its size, defaults 0 and 1.
    t0 : float
        Step time [s], default 0.
    """

    y = RealOutput("step signal")
    offset = Parameter(0.0, description="value before the step")
    height = Parameter(1.0, description="step size")
    t0 = Parameter(0.0, "s", description="step time")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.y, self.offset + ca.if_else(time >= self.t0, self.height, 0.0))]

    def breakpoints(self) -> list:
        return [self.t0]


class Ramp(Component):
    """Ramp from ``offset`` at ``t0`` to ``offset + height`` at ``t0 + duration``; two breakpoints.

    Parameters
    ----------
    offset, height : float
        Start value and total rise, defaults 0 and 1.
    t0 : float
        Start time [s], default 0.
    duration : float
        Rise time [s], > 0, default 1.
    """

    y = RealOutput("ramp signal")
    offset = Parameter(0.0, description="value before the ramp")
    height = Parameter(1.0, description="total rise")
    t0 = Parameter(0.0, "s", description="start time")
    duration = Parameter(1.0, "s", positive=True, description="rise time")

    def equations(self) -> Iterable[Eq]:
        frac = ca.fmin(ca.fmax((time - self.t0) / self.duration, 0.0), 1.0)
        return [Eq(self.y, self.offset + self.height * frac)]

    def breakpoints(self) -> list:
        return [self.t0, self.t0 + self.duration]


class Sine(Component):
    """``y = offset + amplitude*sin(2*pi*f*(t - t0) + phase)`` for t >= t0, ``offset`` before.

    Parameters
    ----------
    amplitude : float
        Default 1.
    f : float
        Frequency [Hz], > 0, default 1.
    phase : float
        Phase [rad], default 0.
    offset : float
        Default 0.
    t0 : float
        Start time [s], default 0 (a breakpoint when > 0).
    """

    y = RealOutput("sine signal")
    amplitude = Parameter(1.0, description="amplitude")
    f = Parameter(1.0, "Hz", positive=True, description="frequency")
    phase = Parameter(0.0, "rad", description="phase at t0")
    offset = Parameter(0.0, description="offset")
    t0 = Parameter(0.0, "s", description="start time")

    def equations(self) -> Iterable[Eq]:
        wave = self.amplitude * ca.sin(2 * ca.pi * self.f * (time - self.t0) + self.phase)
        return [Eq(self.y, self.offset + ca.if_else(time >= self.t0, wave, 0.0))]

    def breakpoints(self) -> list:
        return [self.t0]      # one at or before the start of a run is dropped by simulate


class Table(Component):
    """Piecewise-linear signal through points ``(t_i, y_i)``, held constant outside; every ``t_i`` is a
    breakpoint. The table is structural (fixed at construction; not a tunable parameter).

    Parameters
    ----------
    times : sequence of float
        Strictly increasing times [s] (at least two).
    values : sequence of float
        Values at ``times``.
    """

    y = RealOutput("table signal")

    def __init__(self, times: Sequence[float], values: Sequence[float], **kwargs) -> None:
        super().__init__(**kwargs)
        t, v = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or len(t) < 2:
            raise ParameterError(f"Table: times and values must be 1-D of equal length >= 2, got {t.shape}, {v.shape}")
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(v)):
            raise ParameterError("Table: times must be finite and strictly increasing, values finite")
        self.times, self.values = t, v

    def equations(self) -> Iterable[Eq]:
        slopes = np.diff(self.values) / np.diff(self.times)
        expr = ca.SX(self.values[0])
        prev = 0.0
        # sum of ramps max(t - t_i, 0) with the slope changes: exact piecewise-linear interpolation
        for ti, si in zip(self.times[:-1], slopes):
            expr = expr + (si - prev) * ca.fmax(time - ti, 0.0)
            prev = si
        expr = expr - prev * ca.fmax(time - self.times[-1], 0.0)
        return [Eq(self.y, expr)]

    def breakpoints(self) -> list:
        return [float(t) for t in self.times]


class Gain(Component):
    """``y = k*u``.

    Parameters
    ----------
    k : float
        Gain, default 1.
    """

    u = RealInput("input")
    y = RealOutput("output")
    k = Parameter(1.0, description="gain")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.y, self.k * self.u)]


class Add(Component):
    """``y = k1*u1 + k2*u2``.

    Parameters
    ----------
    k1, k2 : float
        Weights, defaults 1 and 1.
    """

    u1 = RealInput("first input")
    u2 = RealInput("second input")
    y = RealOutput("weighted sum")
    k1 = Parameter(1.0, description="weight of u1")
    k2 = Parameter(1.0, description="weight of u2")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.y, self.k1 * self.u1 + self.k2 * self.u2)]
