"""numpy functions on symbols in equations (issue 11: ``np.tanh`` on a symbol used to warn)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import hydronet as hn


class TanhDecay(hn.Component):
    """x' = -tanh(x)/tau, written with numpy: from x0 = 0.1 very nearly exponential."""

    x = hn.Variable(0.1)
    tau = hn.Parameter(1.0, "s", positive=True)

    def equations(self):
        return [hn.Eq(hn.der(self.x), -np.tanh(self.x) / self.tau)]


def test_numpy_function_on_a_symbol_compiles_silently_and_is_exact():
    c = hn.Circuit("tanh")
    c.add("d", TanhDecay())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        system = hn.compile(c)
        r = hn.simulate(system, 1.0, rtol=1e-10, atol=1e-12)
    # sinh(x(t)) = sinh(x0)*exp(-t/tau) is the exact solution of x' = -tanh(x)/tau
    assert r.final("d.x") == pytest.approx(math.asinh(math.sinh(0.1) * math.exp(-1.0)), rel=1e-7)
