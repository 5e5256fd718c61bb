"""Switched system of the thesis introduction: stable parts, stable or unstable switching."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.switched import A1, A2


def test_each_part_is_stable_alone():
    for a in (A1, A2):
        assert np.all(np.linalg.eigvals(np.array(a)).real < 0)


@pytest.mark.parametrize("law, grows", [(1.0, False), (-1.0, True)])
def test_switching_law_decides_stability(law, grows):
    system = hn.compile(hn.circuits.get("switched_system", law=law))
    res = hn.simulate(system, 1.0, rtol=1e-8, atol=1e-12, n_points=1001)
    norm = np.hypot(res["sys.x1"], res["sys.x2"])
    # the thesis example: the decay (growth) rate per second is far beyond 1e4
    if grows:
        assert norm[-1] > 1e4 * norm[0]
    else:
        assert norm[-1] < 1e-4 * norm[0]
    # the law is applied by quadrant: A1 in quadrants 1 and 3 for law +1, A2 there for law -1
    for x in ([0.3, 0.7], [-0.2, -0.5], [0.4, -0.6], [-0.1, 0.9]):
        in_13 = x[0] * x[1] > 0
        a = np.array(A1 if in_13 == (law > 0) else A2)
        xdot = np.array(system.f_ode(0, [x[system.states.index("sys.x1")], x[system.states.index("sys.x2")]],
                                     [], system.p_default, [])).ravel()
        order = [system.states.index("sys.x1"), system.states.index("sys.x2")]
        assert np.allclose(xdot[order], a @ np.array(x))


def test_law_must_be_plus_or_minus_one():
    with pytest.raises(hn.errors.ParameterError, match=r"sys.law: must be \+1 or -1"):
        hn.compile(hn.circuits.get("switched_system", law=0.5))
