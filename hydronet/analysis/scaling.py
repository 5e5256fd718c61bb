"""Non-dimensionalization: scale states, parameters and time by reference values.

The thesis (chapter 6) scales the vane pump model as ``x_S = l_S*X_S``, ``x_R = l_R*X_R``,
``p = p_hat*P``, ``t = T*tau``. In general, with a diagonal state reference ``S = diag(x_ref)``,
parameter references ``p_ref`` and a time reference ``T``:

    dX/dtau = T * S^-1 f(T*tau, S X, z, p_ref*P, u),     X = x/x_ref, P = p/p_ref.

The Jacobian becomes ``A_s = T S^-1 A S``: same eigenvalues times ``T``, but the entries are no
longer spread over many decades (Pa next to m), so its condition number -- what governs the
accuracy of the Newton and eigen-solves on it -- drops. :func:`nondimensionalize` reports that
condition number before and after, and gives the scaled right-hand side as a CasADi function.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..errors import UnknownPathError
from ..solvers.initialization import OperatingPoint, steady_state
from .linearize import linearize

__all__ = ["Scaling", "nondimensionalize"]


def _cond(M: np.ndarray) -> float:
    if M.size == 0:
        return 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.linalg.cond(M))


@dataclass
class Scaling:
    """A non-dimensionalization of a system and what it does to the Jacobian.

    Attributes
    ----------
    states : list of str
    x_ref : numpy.ndarray
        State references (``x = x_ref*X``), in the states' units.
    t_ref : float
        Time reference ``T`` [s] (``t = T*tau``).
    p_ref : dict of str to float
        Parameter references (``p = p_ref*P``) for the parameters given; others are 1.
    A : numpy.ndarray
        Jacobian ``df/dx`` in physical units at the operating point.
    A_scaled : numpy.ndarray
        ``T S^-1 A S``.
    cond_before, cond_after : float
        2-norm condition numbers of ``A`` and ``A_scaled``.
    B_p, B_p_scaled : numpy.ndarray
        Sensitivities ``df/dp`` to the referenced parameters, physical and ``T S^-1 df/dp p_ref``.
    unscaled : list of str
        States without a reference (left at 1).
    """

    system: Any
    states: list[str]
    x_ref: np.ndarray
    t_ref: float
    p_ref: dict[str, float]
    A: np.ndarray
    A_scaled: np.ndarray
    cond_before: float
    cond_after: float
    B_p: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    B_p_scaled: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    unscaled: list[str] = field(default_factory=list)
    op: OperatingPoint | None = None

    @property
    def improvement(self) -> float:
        """``cond_before / cond_after`` (> 1: the scaling helps)."""
        return self.cond_before / self.cond_after if self.cond_after > 0 else float("inf")

    @property
    def eigenvalues_scaled(self) -> np.ndarray:
        """Eigenvalues of ``A_scaled`` (dimensionless, = T * eigenvalues of A)."""
        return np.linalg.eigvals(self.A_scaled) if self.A_scaled.size else np.zeros(0, complex)

    def to_scaled(self, x: np.ndarray) -> np.ndarray:
        """Physical states -> dimensionless ``X``."""
        return np.asarray(x, dtype=float) / self.x_ref

    def to_physical(self, X: np.ndarray) -> np.ndarray:
        """Dimensionless ``X`` -> physical states."""
        return np.asarray(X, dtype=float) * self.x_ref

    def _p_ref_vector(self) -> np.ndarray:
        pr = np.ones(len(self.system.parameters))
        for path, v in self.p_ref.items():
            pr[self.system.parameters.index(path)] = v
        return pr

    def scale_parameters(self, p: np.ndarray) -> np.ndarray:
        """Full physical parameter vector -> ``P`` (divided by the references, 1 where none)."""
        return np.asarray(p, dtype=float) / self._p_ref_vector()

    def function(self) -> ca.Function:
        """``(tau, X, z, P, u) -> dX/dtau``: the dimensionless right-hand side.

        ``P`` is the full parameter vector divided by the references (1 where none was given);
        ``z`` (tear variables) and ``u`` stay physical.
        """
        s = self.system
        pr = self._p_ref_vector()
        tau = ca.SX.sym("tau")
        X, z = ca.SX.sym("X", s.nx), ca.SX.sym("z", s.nz)
        P, u = ca.SX.sym("P", len(s.parameters)), ca.SX.sym("u", len(s.inputs))
        rhs = self.t_ref * s.f_ode(self.t_ref * tau, X * ca.DM(self.x_ref), z, P * ca.DM(pr), u) / ca.DM(self.x_ref)
        return ca.Function("scaled_ode", [tau, X, z, P, u], [rhs], ["tau", "X", "z", "P", "u"], ["dX_dtau"])

    def report(self) -> str:
        """Text: references and the condition numbers before and after."""
        lines = [f"non-dimensionalization of {getattr(self.system, 'name', 'system')}: t = {self.t_ref:.4g} s * tau"]
        for name, r in zip(self.states, self.x_ref):
            unit = getattr(self.system, "units", {}).get(name, "")
            lines.append(f"  {name} = {r:.4g} {unit} * X" + ("   (no reference)" if name in self.unscaled else ""))
        for name, r in self.p_ref.items():
            lines.append(f"  parameter {name} = {r:.4g} * P")
        lines.append(f"  cond(A): {self.cond_before:.3e} before, {self.cond_after:.3e} after "
                     f"(improvement x{self.improvement:.3g})")
        return "\n".join(lines)

    __str__ = report


def nondimensionalize(system: Any, references: Mapping[str, float] | str = "nominal", *, time: float = 1.0,
                      parameters: Mapping[str, float] | None = None, op: OperatingPoint | None = None,
                      params: dict[str, float] | None = None) -> Scaling:
    """Scale states, parameters and time by reference values and compare Jacobian conditioning.

    Parameters
    ----------
    system : System
    references : dict or "nominal"
        State references: keys are state paths (or aliases), or unit strings such as ``"Pa"`` or
        ``"m"`` that apply to every state with that unit; a state path wins over its unit.
        ``"nominal"`` uses ``system.x_nominal``. States left out keep reference 1 (listed in
        ``Scaling.unscaled``). For a velocity, the consistent reference is ``l_ref/T``.
    time : float
        Time reference ``T`` [s], e.g. ``1/omega`` of the dominant mode.
    parameters : dict, optional
        Parameter references ``{path: p_ref}`` (``p = p_ref*P``).
    op : OperatingPoint, optional
        Where to evaluate the Jacobian (default: steady state for ``params``).
    params : dict, optional
        Parameter overrides for the default operating point.

    Returns
    -------
    Scaling
    """
    if not time > 0:
        raise ValueError(f"nondimensionalize: the time reference must be > 0, got {time!r}")
    n = system.nx
    if isinstance(references, str):
        if references != "nominal":
            raise ValueError("nondimensionalize: references must be a dict or 'nominal'")
        x_ref = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0).astype(float)
        unscaled: list[str] = []
    else:
        x_ref = np.full(n, np.nan)
        units = getattr(system, "units", {})
        for key, val in references.items():
            if not float(val) > 0:
                raise ValueError(f"nondimensionalize: reference of '{key}' must be > 0, got {val!r}")
            hit = system.state_of(key)
            if hit is not None:
                x_ref[hit[0]] = float(val)
        for key, val in references.items():
            if system.state_of(key) is None:
                matched = [i for i, s in enumerate(system.states) if units.get(s) == key]
                if not matched:
                    known = ", ".join(f"{s} [{units.get(s, '')}]" for s in system.states)
                    raise UnknownPathError(f"nondimensionalize: '{key}' is neither a state nor the unit of a state; "
                                   f"states: {known}")
                for i in matched:
                    if np.isnan(x_ref[i]):
                        x_ref[i] = float(val)
        unscaled = [s for s, r in zip(system.states, x_ref) if np.isnan(r)]
        x_ref = np.where(np.isnan(x_ref), 1.0, x_ref)
    p_ref = {str(k): float(v) for k, v in (parameters or {}).items()}
    for k, v in p_ref.items():
        if k not in system.parameters:
            raise UnknownPathError(f"nondimensionalize: unknown parameter '{k}'")
        if not v > 0:
            raise ValueError(f"nondimensionalize: reference of parameter '{k}' must be > 0, got {v!r}")
    if op is None:
        op = steady_state(system, params=params)
    lm = linearize(system, op, inputs=list(p_ref), outputs=[])
    A = lm.A
    As = time * A * x_ref[None, :] / x_ref[:, None]
    pr = np.array([p_ref[k] for k in p_ref])
    Bps = time * lm.B / x_ref[:, None] * pr[None, :] if len(pr) else np.zeros((n, 0))
    return Scaling(system, list(system.states), x_ref, float(time), p_ref, A, As, _cond(A), _cond(As), lm.B, Bps,
                   unscaled, op)
