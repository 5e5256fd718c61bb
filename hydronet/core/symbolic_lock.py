"""One process-wide lock for building CasADi expression graphs.

CasADi releases the GIL inside its symbolic operations (``jacobian``, ``simplify``, ``is_zero``,
building a ``Function``), and SX nodes shared between graphs -- the global ``time`` symbol,
constants -- are reference counted without atomics. Two threads building graphs at once can
therefore corrupt the heap (measured: a segfault in 1 of 8 runs of 60 compiles on 4 threads).
Every graph construction in hydronet (``compile``, and the values a :class:`~hydronet.system.SystemCache`
builds: integrators, rootfinders, Jacobians) holds this lock; *running* a built Function or
integrator does not, so simulations in parallel threads still run in parallel.
"""
from __future__ import annotations

import threading

__all__ = ["SYMBOLIC_LOCK"]

#: re-entrant: builders nest (a cached integrator built inside a cached problem)
SYMBOLIC_LOCK = threading.RLock()
