"""A picklable stand-in for a compiled :class:`~hydronet.System`, for worker processes.

A ``System`` holds CasADi SX expressions and the component objects of its circuit, which do not
pickle (and a user-defined component class living in ``__main__`` could not be re-imported in a
spawned worker anyway). What the analyses need in a worker is much less: the three CasADi
functions ``f_ode``, ``g_alg``, ``f_out`` (which serialize exactly with ``Function.serialize()``),
the path lists, the nominal values, the default parameters and the start data.

:class:`SystemImage` carries exactly that and offers the part of the ``System`` interface that
``hydronet.steady_state`` and :func:`hydronet.analysis.linearize` use, so the same code runs in the
parent and in the workers. Parameter values are range-checked in the parent (with the real
``System``) before any work is sent out; the image applies overrides without checking.
"""
from __future__ import annotations

import hashlib
import pickle
from typing import Any

import casadi as ca
import numpy as np

from ..system import SystemLookup

__all__ = ["SystemImage", "image_of", "image_key"]


class SystemImage(SystemLookup):
    """Picklable subset of the ``System`` interface (see module docstring).

    Parameters
    ----------
    system : System
        The compiled system to copy.
    """

    def __init__(self, system: Any) -> None:
        self.name = system.name
        self.states = list(system.states)
        self.algebraics = list(system.algebraics)
        self.parameters = list(system.parameters)
        self.inputs = list(system.inputs)
        self.outputs = list(system.outputs)
        self.f_ode, self.g_alg, self.f_out = system.f_ode, system.g_alg, system.f_out
        self.x_nominal = np.array(system.x_nominal, dtype=float)
        self.z_nominal = np.array(system.z_nominal, dtype=float)
        self.p_default = np.array(system.p_default, dtype=float)
        self.u_default = np.array(system.u_default, dtype=float)
        self.units = dict(system.units)
        self._x0 = np.array(system.x_start(), dtype=float)
        self._z_start = np.array(system.z_guess(), dtype=float)
        self._fixed = np.array(system.fixed_mask(), dtype=bool)
        self._member_state = {}
        for path in self.outputs:
            hit = system.state_of(path)
            if hit is not None:
                self._member_state[path] = (int(hit[0]), float(hit[1]))
        for i, s in enumerate(self.states):
            self._member_state.setdefault(s, (i, 1.0))
        self._init_indices()

    def _init_indices(self) -> None:
        self._output_index = {p: i for i, p in enumerate(self.outputs)}
        self._param_index = {p: i for i, p in enumerate(self.parameters)}

    # -- pickling: CasADi functions travel as their serialized text -------------------------
    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items()
                 if k not in ("f_ode", "g_alg", "f_out", "_output_index", "_param_index")
                 and not k.startswith("_steady") and not k.startswith("_scaled")}
        state["_functions"] = (self.f_ode.serialize(), self.g_alg.serialize(), self.f_out.serialize())
        return state

    def __setstate__(self, state: dict) -> None:
        fns = state.pop("_functions")
        self.__dict__.update(state)
        self.f_ode, self.g_alg, self.f_out = (ca.Function.deserialize(s) for s in fns)
        self._init_indices()

    # -- the rest of the System interface used by steady_state / linearize (sizes and lookups
    # come from SystemLookup) ------------------------------------------------------------------
    def param_vector(self, params: dict[str, float] | None = None) -> np.ndarray:
        p = self.p_default.copy()
        for path, value in (params or {}).items():
            p[self._param_index[path]] = float(value)
        return p

    def input_vector(self, inputs: dict[str, float] | None = None) -> np.ndarray:
        u = self.u_default.copy()
        for path, value in (inputs or {}).items():
            u[self.inputs.index(path)] = float(value)
        return u

    def x_start(self, params: dict[str, float] | None = None, start: dict[str, float] | None = None) -> np.ndarray:
        x0 = self._x0.copy()
        for path, value in (start or {}).items():
            hit = self.state_of(path)
            if hit is not None:
                x0[hit[0]] = float(value) * hit[1]
        return x0

    def fixed_mask(self) -> np.ndarray:
        return self._fixed.copy()

    def __repr__(self) -> str:
        return f"<SystemImage {self.name}: {self.nx} states, {self.nz} tear variables>"


def image_of(system: Any) -> SystemImage:
    """The image of ``system`` (itself when it already is one)."""
    return system if isinstance(system, SystemImage) else SystemImage(system)


def image_key(blob: bytes) -> str:
    """Short content hash of a pickled image, to cache its unpickled form per worker."""
    return hashlib.sha1(blob).hexdigest()[:16]


def dumps(image: SystemImage) -> bytes:
    return pickle.dumps(image, protocol=pickle.HIGHEST_PROTOCOL)
