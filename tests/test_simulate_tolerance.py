"""A looser tolerance is never more work: on every registered circuit's default scenario the
integrator takes at most as many steps at rtol 1e-3 and 1e-4 as at 1e-6 (cvodes, and scipy BDF).

Before the Newton test was decoupled from rtol (``solvers.problem.NEWTON_RTOL``) the clutch took
15M steps at rtol 1e-3 against 8.6k at 1e-6: the corrector's slack (rtol*|p|, hundreds of Pa) lay
across the orifices' sub-Pa laminar kernels and the stiff chamber mode chattered."""
from __future__ import annotations

import pytest

import hydronet as hn
from hydronet.solvers.problem import NEWTON_RTOL, newton_scale


@pytest.fixture(scope="module")
def scenarios():
    out = {}
    for name in hn.circuits.names():
        c = hn.circuits.get(name)
        out[name] = (hn.compile(c), float(c.metadata.get("t_end", 0.1)))
    return out


@pytest.mark.parametrize("name", hn.circuits.names())
def test_loose_tolerance_takes_no_more_steps_than_tight(scenarios, name):
    system, t_end = scenarios[name]
    steps = {rtol: hn.simulate(system, t_end, rtol=rtol).stats["nsteps"] for rtol in (1e-3, 1e-4, 1e-6)}
    assert steps[1e-3] <= steps[1e-6] and steps[1e-4] <= steps[1e-6], steps


def test_loose_tolerance_is_still_accurate_to_its_rtol(scenarios):
    """The tighter Newton test changes the work, not what rtol means: the clutch pressure at rtol 1e-3
    stays within ~1 % of a tight run (errors scale with rtol)."""
    import numpy as np
    system, t_end = scenarios["clutch_actuation"]
    ref = hn.simulate(system, t_end, rtol=1e-9, atol=1e-10)["clutch.p_K"]
    loose = hn.simulate(system, t_end, rtol=1e-3)["clutch.p_K"]
    assert np.max(np.abs(loose - ref)) / np.max(np.abs(ref)) < 2e-2


def test_scipy_bdf_newton_tolerance_is_capped():
    from scipy.integrate import BDF
    from hydronet.solvers.scipy_backend import _METHOD
    solver = _METHOD["bdf"](lambda t, y: -y, 0.0, [1.0], 1.0, rtol=1e-3, atol=1e-8)
    assert isinstance(solver, BDF)
    assert solver.newton_tol == pytest.approx(0.1 * newton_scale(1e-3)) and newton_scale(1e-3) == NEWTON_RTOL / 1e-3
