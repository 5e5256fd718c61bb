"""Analyses of compiled systems: continuation, linearization and modes, stability maps,
frequency response, limit cycles and non-dimensionalization.

Everything here is built on the public :class:`hydronet.System` interface (CasADi functions
``f_ode``, ``g_alg``, ``f_out`` and the path lists) and on :func:`hydronet.steady_state` /
:func:`hydronet.simulate`. One module per concept:

* :mod:`.continuation` -- :func:`follow_branch` (steady states along a parameter or input;
  natural-parameter or pseudo-arclength through folds, with fold and Hopf detection)
* :mod:`.linearize` -- :func:`linearize`, :class:`LinearModel`, :class:`Modes`
* :mod:`.sweep` -- :func:`stability_map`, :class:`StabilityMap` (process pool or Dask)
* :mod:`.frequency` -- :func:`bode`, :func:`forced_response`, :func:`compare_responses`
* :mod:`.limit_cycle` -- :func:`detect_limit_cycle`
* :mod:`.scaling` -- :func:`nondimensionalize`
* :mod:`.examples` -- reference circuits with closed-form results
"""
from .continuation import Branch, follow_branch
from .frequency import Bode, ForcedResponse, bode, compare_responses, fit_harmonic, forced_response
from .limit_cycle import LimitCycle, detect_limit_cycle
from .linearize import LinearModel, Mode, Modes, linearize
from .scaling import Scaling, nondimensionalize
from .sweep import StabilityMap, boundary_lines, stability_map

__all__ = ["Branch", "follow_branch", "LinearModel", "Mode", "Modes", "linearize", "StabilityMap",
           "stability_map", "boundary_lines", "Bode", "bode", "ForcedResponse", "forced_response",
           "compare_responses", "fit_harmonic", "LimitCycle", "detect_limit_cycle", "Scaling",
           "nondimensionalize"]
