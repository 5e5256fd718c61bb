"""Signal blocks whose ports, parameters and variables are sized at construction.

A control law derived from an :class:`~hydronet.control.AffineModel` needs one ``RealInput`` per
model state, one parameter per plant parameter and as many filter states as the relative degree:
the set of declarations depends on the model, not on the class. :class:`DynamicBlock` keeps its
declarations on the instance (``_parameters``, ``_variables``, ``_port_decls``, which the
flattener and the binding context read from the instance), so each law is an ordinary component
of one class, with its symbols looked up by local name while the circuit compiles.

Naming: a path ``a.b.c`` becomes the local name ``a_b_c`` (:func:`mangle`); two paths that mangle
to the same name are refused.
"""
from __future__ import annotations

import re
from typing import Any, Iterable, Sequence

import casadi as ca

from ..core import Component, Parameter, RealInput, RealOutput, Variable
from ..core.context import binding
from ..core.ports import Port, PortDeclaration
from ..errors import ModelError

__all__ = ["DynamicBlock", "mangle"]

_BAD = re.compile(r"[^A-Za-z0-9_]")


def mangle(path: str) -> str:
    """Local name for a path: every character other than a letter, digit or ``_`` becomes ``_``
    (``"m.a.s"`` -> ``"m_a_s"``, ``"der(src.u.ext)"`` -> ``"der_src_u_ext_"``)."""
    return _BAD.sub("_", path)


class DynamicBlock(Component):
    """Base of blocks whose declarations are made per instance (see the module docstring).

    Subclasses call :meth:`_declare` for every parameter, variable and port **before**
    ``Component.__init__`` (which creates the ports), then read symbols with :meth:`sym`
    (parameters and variables) and :meth:`sig` (signal ports) inside ``equations()``.
    A declared port is also an attribute: ``block.u``.
    """

    partial = True

    def _begin_declarations(self) -> None:
        self.__dict__["_parameters"] = {}
        self.__dict__["_variables"] = {}
        self.__dict__["_port_decls"] = {}

    def _check_free(self, name: str) -> None:
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise ModelError(f"{type(self).__name__}: declaration name {name!r} is not an identifier")
        taken = (name in self.__dict__["_parameters"] or name in self.__dict__["_variables"]
                 or name in self.__dict__["_port_decls"])
        if taken or hasattr(type(self), name):
            raise ModelError(f"{type(self).__name__}: the name '{name}' is used twice (two paths that "
                             "mangle to the same local name, or a clash with a method); rename one")

    def _declare(self, name: str, decl: Parameter | Variable | PortDeclaration) -> str:
        """Add one declaration under local ``name``; returns the name."""
        self._check_free(name)
        decl.name = name
        if isinstance(decl, Parameter):
            self.__dict__["_parameters"][name] = decl
        elif isinstance(decl, Variable):
            self.__dict__["_variables"][name] = decl
        elif isinstance(decl, PortDeclaration):
            self.__dict__["_port_decls"][name] = decl
        else:  # pragma: no cover - internal misuse
            raise TypeError(decl)
        return name

    def _declare_inputs(self, names: Iterable[str], description: str = "", unit: str = "1") -> list[str]:
        return [self._declare(n, RealInput(description, unit=unit)) for n in names]

    def _declare_outputs(self, names: Iterable[str], description: str = "", unit: str = "1") -> list[str]:
        return [self._declare(n, RealOutput(description, unit=unit)) for n in names]

    # -- symbols while compiling -------------------------------------------------------------
    def _binding(self):
        b = binding(self)
        if b is None:
            raise ModelError(f"{type(self).__name__}: symbols exist only while the circuit compiles")
        return b

    def sym(self, name: str) -> ca.SX:
        """Symbol of a parameter or variable (while compiling)."""
        return self._binding().symbols[name]

    def sig(self, name: str) -> ca.SX:
        """Symbol of a signal port (while compiling)."""
        return self._binding().ports[name][""]

    def syms(self, names: Sequence[str]) -> ca.SX:
        """Column of parameter/variable symbols."""
        return ca.vertcat(*[self.sym(n) for n in names]) if names else ca.SX(0, 1)

    def sigs(self, names: Sequence[str]) -> ca.SX:
        """Column of signal-port symbols."""
        return ca.vertcat(*[self.sig(n) for n in names]) if names else ca.SX(0, 1)

    def port(self, name: str) -> Port:
        """The port of local name ``name``."""
        ports = self.__dict__.get("_ports", {})
        if name not in ports:
            from ..util import suggest
            raise AttributeError(f"{type(self).__name__} has no port '{name}'{suggest(name, list(ports))}")
        return ports[name]

    def __getattr__(self, item: str) -> Any:
        ports = self.__dict__.get("_ports")
        if ports is not None and item in ports:
            return ports[item]
        raise AttributeError(f"{type(self).__name__} has no attribute or port '{item}'")


class ModelBlock(DynamicBlock):
    """A :class:`DynamicBlock` that evaluates an :class:`~hydronet.control.AffineModel` on its own
    symbols: the plant parameters become tunable parameters of the block (``p_<path>``, defaults
    ``model.p_default``, so a law may run a plant whose values differ: mismatch studies), and the
    model's tear variables (torn algebraic loops of the plant, eliminated implicitly by the
    analysis) become algebraic variables of the block (``z_<path>``) with the plant's loop
    residuals as equations, so the block's expressions stay SX and the closed loop's compiler
    solves the loops as part of its own. [R] (a sound replacement of the analysis' rootfinder,
    which CasADi cannot inline into SX equations.)
    """

    partial = True

    def _declare_model(self, model: Any) -> None:
        self.model = model
        system = model.system
        self._p_names = []
        for path, value in zip(system.parameters, model.p_default):
            decl = system.declarations.get(path) if hasattr(system, "declarations") else None
            unit = getattr(decl, "unit", "1") if decl is not None else "1"
            self._p_names.append(self._declare(
                "p_" + mangle(path), Parameter(float(value), unit, description=f"plant parameter {path} used by the law")))
        iv = model.implicit
        self._z_names = []
        for k, path in enumerate(system.algebraics):
            start = float(iv.z_guess[k]) if k < iv.z_guess.size else 0.0
            nominal = float(system.z_nominal[k]) if hasattr(system, "z_nominal") else 1.0
            self._z_names.append(self._declare(
                "z_" + mangle(path), Variable(start, nominal=nominal if nominal > 0 else 1.0,
                                              description=f"plant tear variable {path} at the block's state")))

    def parameter_name(self, path: str) -> str:
        """Local name of the block parameter that copies plant parameter ``path``."""
        name = "p_" + mangle(path)
        if name not in self._parameters:
            from ..errors import UnknownPathError
            from ..util import suggest
            raise UnknownPathError(f"{type(self).__name__}: '{path}' is not a plant parameter of the model"
                                   f"{suggest(path, list(self.model.system.parameters))}")
        return name

    def _model_exprs(self, exprs: Sequence[ca.SX], x: ca.SX) -> tuple[list[ca.SX], list[ca.SX]]:
        """``exprs`` (in the model's ``(x, z, p)``) at the block's state ``x`` with the block's
        parameters and tear variables, and the loop residuals that define the tear variables."""
        from .design import substitute
        iv = self.model.implicit
        p = self.syms(self._p_names)
        z = self.syms(self._z_names)
        out = substitute(list(exprs) + ([iv.residual] if iv.nz else []), [iv.x, iv.z, iv.p], [x, z, p])
        if iv.nz:
            res = out.pop()
            return out, [res[k] for k in range(iv.nz)]
        return out, []


class EstimatePorts:
    """Mixin of observer blocks: ``estimate_port(state)``, the RealOutput that carries the
    estimate of a model state (``self._out`` maps state path -> port name)."""

    _out: dict[str, str]

    def _declare_estimates(self, model: Any, x0: Any, what: str) -> None:
        """Check the estimate's start ``x0`` (default ``model.x0``; one finite value per model state)
        and declare, after ``_declare_model``: the estimate states ``xh_<state>`` (nominal the
        model's), their RealOutputs ``x_hat_<state>`` (``self._out``) and the plant-input
        RealInputs ``u`` / ``u_<j>`` (``self._u``)."""
        import numpy as np

        from ..errors import ParameterError
        n = model.nx
        x_start = np.asarray(model.x0 if x0 is None else x0, dtype=float).ravel()
        if x_start.size != n or not np.all(np.isfinite(x_start)):
            raise ParameterError(f"{what}: x0 needs {n} finite values ({', '.join(model.states)}), got {x_start}")
        self._xh = [self._declare("xh_" + mangle(s), Variable(float(x_start[k]), nominal=float(
            model.x_nominal[k]) if model.x_nominal[k] > 0 else 1.0, description=f"estimate of {s}"))
            for k, s in enumerate(model.states)]
        self._out = {s: self._declare("x_hat_" + mangle(s), RealOutput(f"estimate of {s}")) for s in model.states}
        self._u = [self._declare("u" + ("" if model.nu == 1 else f"_{j}"), RealInput(f"plant input {model.inputs[j]}"))
                   for j in range(model.nu)]

    def estimate_port(self, state: str):
        """The RealOutput with the estimate of model state ``state``."""
        if state not in self._out:
            from ..errors import UnknownPathError
            from ..util import suggest
            raise UnknownPathError(f"{type(self).__name__}: '{state}' is not an estimated state"
                                   f"{suggest(state, list(self._out))}")
        return self.port(self._out[state])
