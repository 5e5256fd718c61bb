"""Input-affine form ``x' = f(x) + g(x) u, y = h(x)`` of a compiled system (thesis chapter 7).

The thesis writes its hydraulic models by hand in this form and derives the exact input-output
linearization from the Lie derivatives ``L_f^k h`` and ``L_g L_f^k h`` (thesis-models.md
section 8). Here the form is taken from the compiled equations exactly: ``g`` is the CasADi
Jacobian of ``f_ode`` with respect to the chosen inputs, and a symbolic test proves that ``g`` does
not depend on them (otherwise the input enters nonlinearly and is refused, or extended by an
integrator with ``extend=True``). Torn algebraic loops are eliminated implicitly.
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

import casadi as ca
import numpy as np

from ..errors import ModelError, UnknownPathError
from ..system import System
from ..util import suggest
from .relative_degree import RelativeDegree, vector_relative_degree
from .symbolic import ImplicitVariables
from .zero_dynamics import NormalForm, ZeroDynamics, normal_form, zero_dynamics

__all__ = ["affine", "AffineModel", "extension_state", "extension_input"]


def extension_state(input_path: str) -> str:
    """Path of the integrator state that dynamic extension puts in front of ``input_path``."""
    return f"{input_path}.ext"


def extension_input(input_path: str) -> str:
    """Path of the new input (the rate of the extended input) of the dynamic extension."""
    return f"der({extension_state(input_path)})"


def _owner_of_input(path: str) -> str:
    return path.rsplit(".", 1)[0] if "." in path else path


class AffineModel:
    """An input-affine model ``x' = f(x, p) + g(x, p) u``, ``y = h(x, p)`` built by :func:`affine`.

    Attributes
    ----------
    states : list of str
        State paths in the order of ``x`` (the system's states, then the extension states
        ``<input>.ext`` of dynamically extended inputs).
    inputs : list of str
        Input paths in the order of ``u`` (an extended input is replaced by ``der(<input>.ext)``).
    outputs : list of str
        Output paths in the order of ``y``.
    p_default : numpy.ndarray
        Parameter vector of the defaults (with the ``params`` given to :func:`affine`).
    x0 : numpy.ndarray
        Start point: the system's start states (extension states at the held input value).
    x_nominal : numpy.ndarray
        Typical state magnitudes (sample boxes and scaling).
    held_inputs : dict
        The system inputs not chosen, and the value each is held at.
    extended : dict
        Original input path -> extension state path.
    system : System
        The compiled system the model comes from.
    relative_degree_method : tuple of str or None
        After :meth:`relative_degree`: per output ``"symbolic"`` (every vanishing ``L_g L_f^k h``
        proved zero in CasADi's graph) or ``"sampled"`` (some judged zero only at sample points).
    """

    def __init__(self, *, system: System, states: list[str], inputs: list[str], outputs: list[str],
                 p_default: np.ndarray, x0: np.ndarray, x_nominal: np.ndarray, held_inputs: dict[str, float],
                 extended: dict[str, str], iv: ImplicitVariables, f: ca.SX, g: ca.SX, h: ca.SX,
                 u_sym: ca.SX) -> None:
        self.system = system
        self.states, self.inputs, self.outputs = states, inputs, outputs
        self.p_default = p_default
        self.x0, self.x_nominal = x0, x_nominal
        self.held_inputs, self.extended = held_inputs, extended
        self.relative_degree_method: tuple[str, ...] | None = None
        self.relative_degree_info: RelativeDegree | None = None
        self._iv, self._f, self._g, self._h, self._u = iv, f, g, h, u_sym
        self._lie_cache: dict[int, list[ca.SX]] = {}
        self._functions: dict[Any, ca.Function] = {}

    # -- sizes and symbols ---------------------------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.states)

    @property
    def nu(self) -> int:
        return len(self.inputs)

    @property
    def ny(self) -> int:
        return len(self.outputs)

    @property
    def implicit(self) -> ImplicitVariables:
        """The symbols ``(x, z, p)`` and the implicit elimination of the tear variables."""
        return self._iv

    def _function(self, key: Any, build) -> ca.Function:
        if key not in self._functions:
            self._functions[key] = build()
        return self._functions[key]

    # -- f, g, h ------------------------------------------------------------------------------
    @property
    def f(self) -> ca.Function:
        """``(x, p) -> f`` the drift [state units/s]."""
        return self._function("f", lambda: self._iv.function("f", [self._f], ["f"]))

    @property
    def g(self) -> ca.Function:
        """``(x, p) -> g`` the input matrix (n x m) [state units/(s input unit)]."""
        return self._function("g", lambda: self._iv.function("g", [self._g], ["g"]))

    @property
    def h(self) -> ca.Function:
        """``(x, p) -> h`` the outputs."""
        return self._function("h", lambda: self._iv.function("h", [self._h], ["h"]))

    @property
    def expressions(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(f, g, h)`` as expressions of the symbols ``(x, z, p)`` of :attr:`implicit` (control
        blocks substitute their own symbols into them; the Functions above wrap the same)."""
        return self._f, self._g, self._h

    def output_index(self, output: int | str) -> int:
        """Index of an output given by position or path."""
        if isinstance(output, str):
            if output not in self.outputs:
                raise UnknownPathError(f"control: '{output}' is not an output of this model; outputs: "
                                       f"{', '.join(self.outputs)}{suggest(output, self.outputs)}")
            return self.outputs.index(output)
        if not -self.ny <= int(output) < self.ny:
            raise UnknownPathError(f"control: output {output} out of range; the model has {self.ny} outputs")
        return int(output) % self.ny

    # -- Lie derivatives ----------------------------------------------------------------------
    def lie_expr(self, k: int, output: int | str = 0) -> ca.SX:
        """``L_f^k h_i`` as an expression of the symbols ``(x, z, p)`` of :attr:`implicit`."""
        if int(k) < 0:
            raise ValueError(f"control: Lie derivative order must be >= 0, got {k}")
        i = self.output_index(output)
        chain = self._lie_cache.setdefault(i, [self._h[i]])
        while len(chain) <= k:
            chain.append(ca.mtimes(self._iv.jacobian(chain[-1]), self._f))
        return chain[int(k)]

    def lie_g_expr(self, k: int, output: int | str = 0) -> ca.SX:
        """``L_g L_f^k h_i`` (1 x m) as an expression of ``(x, z, p)``."""
        return ca.mtimes(self._iv.jacobian(self.lie_expr(k, output)), self._g)

    def lie(self, k: int, output: int | str = 0) -> ca.Function:
        """``(x, p) -> L_f^k h_i``, the k-th Lie derivative of output ``i`` along ``f``
        [output unit/s^k]."""
        i = self.output_index(output)
        return self._function(("lie", int(k), i),
                              lambda: self._iv.function(f"L_f{k}_h{i}", [self.lie_expr(k, i)], ["L"]))

    def lie_g(self, k: int, output: int | str = 0) -> ca.Function:
        """``(x, p) -> L_g L_f^k h_i``, a row with one entry per input."""
        i = self.output_index(output)
        return self._function(("lie_g", int(k), i),
                              lambda: self._iv.function(f"L_g_L_f{k}_h{i}", [self.lie_g_expr(k, i)], ["LgL"]))

    def lie_gradient(self, k: int, output: int | str = 0) -> ca.Function:
        """``(x, p) -> d(L_f^k h_i)/dx`` (1 x n), the total gradient (tear variables eliminated)."""
        i = self.output_index(output)
        return self._function(("grad", int(k), i), lambda: self._iv.function(
            f"dL_f{k}_h{i}", [self._iv.jacobian(self.lie_expr(k, i))], ["dL"]))

    # -- points ---------------------------------------------------------------------------------
    def point(self, at: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """``(x, p)`` of an operating point: ``None`` (the start point), an
        :class:`~hydronet.OperatingPoint` of the system (its states and parameters; extension
        states from its inputs) or a state vector (with :attr:`p_default`)."""
        if at is None:
            return self.x0.copy(), self.p_default
        if hasattr(at, "x") and hasattr(at, "p") and hasattr(at, "u"):
            x = list(np.asarray(at.x, dtype=float).ravel())
            u = np.asarray(at.u, dtype=float).ravel()
            for path in self.extended:
                x.append(float(u[self.system.inputs.index(path)]))
            return np.asarray(x), np.asarray(at.p, dtype=float).ravel()
        x = np.asarray(at, dtype=float).ravel()
        if x.size != self.nx:
            raise ValueError(f"control: a state vector needs {self.nx} entries ({', '.join(self.states)}), "
                             f"got {x.size}")
        return x, self.p_default

    # -- structure ------------------------------------------------------------------------------
    def relative_degree(self, at: Any = None) -> tuple[int, ...]:
        """Vector relative degree ``(r_1, ..., r_q)``: ``r_i`` is the smallest ``k`` with
        ``L_g L_f^{k-1} h_i != 0`` at ``at`` (default: the start point).

        A vanishing ``L_g L_f^k h_i`` is proved zero symbolically where CasADi's graph shows it,
        otherwise judged zero over sample points (``at``, the start point and random points in a
        box of +-10 % around ``at``); :attr:`relative_degree_method` says which. A term that vanishes
        at ``at`` but not elsewhere makes the relative degree ill-defined there: refused with a
        ``ModelError`` naming the point. With several outputs the decoupling matrix must be of full
        row rank at ``at`` (refused otherwise).
        """
        info = vector_relative_degree(self, at)
        self.relative_degree_info = info
        self.relative_degree_method = info.methods
        return info.degrees

    def decoupling_matrix(self, at: Any = None) -> ca.Function | np.ndarray:
        """The decoupling matrix ``A(x)``, row ``i`` = ``L_g L_f^{r_i - 1} h_i`` (q x m).

        Without ``at``: a Function ``(x, p) -> A`` (relative degree taken at the start point);
        with ``at``: its value there, refused if it is rank deficient."""
        r = self.relative_degree(at)
        fun = self._function(("decoupling", r), lambda: self._iv.function(
            "decoupling", [ca.vertcat(*[self.lie_g_expr(ri - 1, i) for i, ri in enumerate(r)])], ["A"]))
        if at is None:
            return fun
        x, p = self.point(at)
        return np.asarray(fun(x, p), dtype=float)

    def normal_form(self, at: Any = None) -> NormalForm:
        """Byrnes-Isidori coordinates ``xi`` (outputs and their Lie derivatives) and internal
        coordinates (a complement of states) at ``at``; see :class:`NormalForm`."""
        return normal_form(self, at)

    def zero_dynamics(self, at: Any = None) -> ZeroDynamics:
        """Linearized zero dynamics (internal dynamics with the outputs held) at ``at``; see
        :class:`ZeroDynamics`."""
        return zero_dynamics(self, at)

    def __repr__(self) -> str:
        return (f"AffineModel({self.system.name}: {self.nx} states, inputs {self.inputs}, "
                f"outputs {self.outputs})")


# -- construction --------------------------------------------------------------------------------
def _check_paths(kind: str, given: Iterable[str], known: list[str]) -> list[str]:
    given = [given] if isinstance(given, str) else list(given)
    if not given:
        raise ModelError(f"control.affine: give at least one {kind}")
    for path in given:
        if path not in known:
            raise UnknownPathError(f"control.affine: '{path}' is not a {kind} of the system"
                                   f"{suggest(path, known)}; {kind}s: {', '.join(known) or 'none'}")
    if len(set(given)) != len(given):
        raise ModelError(f"control.affine: {kind}s named twice: {given}")
    return given


def _rows_depending(expr: ca.SX, sym: ca.SX) -> list[int]:
    return [i for i in range(expr.size1()) if ca.depends_on(expr[i, :], sym)]


def _nonlinear_inputs(xdot: ca.SX, u: ca.SX) -> dict[int, list[int]]:
    """Input index -> state rows in which it enters nonlinearly (its column of the Jacobian
    depends on some input, or it appears in another input's column)."""
    jac = ca.jacobian(xdot, u)
    bad: dict[int, set[int]] = {}
    for j in range(u.numel()):
        rows = _rows_depending(jac[:, j], u)
        if rows:
            bad.setdefault(j, set()).update(rows)
        for k in range(u.numel()):
            rows_k = [i for i in range(jac.size1()) if ca.depends_on(jac[i, k], u[j])]
            if rows_k:
                bad.setdefault(j, set()).update(rows_k)
    return {j: sorted(rows) for j, rows in bad.items()}


def affine(system: System, inputs: Sequence[str] | str, outputs: Sequence[str] | str, *,
           params: dict[str, float] | None = None, extend: bool | Sequence[str] = False) -> AffineModel:
    """Input-affine form of a compiled system for the chosen inputs and outputs.

    Parameters
    ----------
    system : System
        The compiled system (``hydronet.compile``); must not depend on time explicitly.
    inputs : list of str
        External inputs (paths of ``system.inputs``) that form ``u``. The other inputs are held at
        ``system.u_default`` or at the value ``params`` gives for them.
    outputs : list of str
        Paths of ``system.outputs`` (states, algebraics, aliases) that form ``y = h(x)``.
    params : dict, optional
        Parameter values (``{path: value}``, the defaults otherwise), and values of held inputs
        (and the start value of extended inputs) by input path.
    extend : bool or list of str
        ``False``: an input entering nonlinearly is refused. ``True``: every such input gets an
        integrator in front (dynamic extension: new state ``<input>.ext``, new input
        ``der(<input>.ext)``). A list names the inputs to extend (affine or not).

    Returns
    -------
    AffineModel

    Raises
    ------
    ModelError
        An input entering nonlinearly (naming the input's component and the state equation),
        explicit time dependence (the states whose equations depend on ``t``; the thesis' control
        laws are for autonomous models, so no evaluation at ``t = 0`` is attempted), an output that
        depends on an input directly, or torn algebraic loops that depend on a chosen input.
    UnknownPathError
        An input or output path the system does not have.

    Notes
    -----
    ``g = d xdot/du`` (CasADi Jacobian), ``f = xdot|_{u=0}``; affinity is proved by
    ``casadi.depends_on(g, u) == False``. With tear variables ``z`` (``system.nz > 0``) the
    expressions stay in ``(x, z, p)`` and ``x``-derivatives are total derivatives,
    ``dz/dx = -(dg_alg/dz)^-1 dg_alg/dx`` (implicit function theorem); the Functions of ``(x, p)``
    solve the loops by Newton's method from ``system.z_guess()``.
    """
    system.refuse_sampled_blocks("the input-affine analysis")
    inputs = _check_paths("input", inputs, system.inputs)
    outputs = _check_paths("output", outputs, system.outputs)
    params = dict(params or {})
    held_values = {k: params.pop(k) for k in list(params) if k in system.inputs}
    p_default = np.asarray(system.param_vector(params), dtype=float)
    u_values = np.asarray(system.input_vector(held_values), dtype=float)
    extend_list: list[str] | None = None
    if not isinstance(extend, bool):
        extend_list = _check_paths("input", extend, inputs)

    nx, nz, npar = system.nx, system.nz, len(system.parameters)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", nx)
    z = ca.SX.sym("z", nz)
    p = ca.SX.sym("p", npar)
    u = ca.SX.sym("u", len(inputs))
    u_full = ca.vertcat(*[u[inputs.index(path)] if path in inputs else ca.SX(float(u_values[k]))
                          for k, path in enumerate(system.inputs)]) if system.inputs else ca.SX(0, 1)
    xdot = system.f_ode(t, x, z, p, u_full)
    res = system.g_alg(t, x, z, p, u_full) if nz else ca.SX(0, 1)
    out_rows = [system.output_index(path) for path in outputs]
    h = system.f_out(t, x, z, p, u_full)[out_rows]

    # autonomy
    timed = _rows_depending(xdot, t)
    if timed or ca.depends_on(res, t) or ca.depends_on(h, t):
        where = ", ".join(f"der({system.states[i]}) (component {system.variables[system.states[i]].owner})"
                          for i in timed) or "the torn loops or the outputs"
        raise ModelError(f"control.affine: system '{system.name}' depends on time explicitly in {where}; "
                         f"the input-affine form is for autonomous models: make the time signal an external "
                         f"input (a RealInput left unconnected) and hold it or choose it as an input")
    if nz and ca.depends_on(res, u):
        raise ModelError(f"control.affine: the torn algebraic loops of '{system.name}' "
                         f"(tear variables {', '.join(system.algebraics)}) depend on the chosen inputs "
                         f"{inputs}; this is not supported: put a volume (a state) between the input and the "
                         f"loop, or choose another input")
    if ca.depends_on(h, u):
        rows = [outputs[i] for i in _rows_depending(h, u)]
        raise ModelError(f"control.affine: outputs {rows} depend on the inputs directly (relative degree 0, "
                         f"y = h(x) + D u); choose outputs that are states or follow from the states")

    # dynamic extension
    bad = _nonlinear_inputs(xdot, u)
    to_extend = [inputs.index(path) for path in extend_list] if extend_list is not None else (
        sorted(bad) if extend else [])
    unresolved = {j: rows for j, rows in bad.items() if j not in to_extend}
    if unresolved:
        parts = []
        for j, rows in unresolved.items():
            eqs = ", ".join(f"der({system.states[i]}) (equation of component "
                            f"{system.variables[system.states[i]].owner})" for i in rows)
            parts.append(f"input '{inputs[j]}' (component {_owner_of_input(inputs[j])}) enters {eqs} nonlinearly")
        raise ModelError("control.affine: " + "; ".join(parts) + ". Fix: affine(..., extend=True) puts an "
                         "integrator in front of it (dynamic extension: new state <input>.ext, new input its "
                         "derivative), or choose an input that enters affinely")
    states = list(system.states)
    x0 = np.asarray(system.x_start(params), dtype=float)
    x_nominal = np.asarray(system.x_nominal, dtype=float)
    extended: dict[str, str] = {}
    model_inputs = list(inputs)
    if to_extend:
        x_ext = ca.SX.sym("x_ext", len(to_extend))
        w = ca.SX.sym("w", len(to_extend))
        new_u = [u[j] for j in range(len(inputs))]
        for k, j in enumerate(to_extend):
            new_u[j] = w[k]
        xdot = ca.substitute(xdot, u, ca.vertcat(*[x_ext[to_extend.index(j)] if j in to_extend else u[j]
                                                   for j in range(len(inputs))]))
        xdot = ca.vertcat(xdot, w)
        u = ca.vertcat(*new_u)
        x = ca.vertcat(x, x_ext)
        starts, noms = [], []
        for j in to_extend:
            path = inputs[j]
            extended[path] = extension_state(path)
            states.append(extension_state(path))
            model_inputs[j] = extension_input(path)
            starts.append(float(u_values[system.inputs.index(path)]))
            noms.append(float(system.variables[path].nominal) if path in system.variables
                        and system.variables[path].nominal else 1.0)
        x0 = np.concatenate([x0, starts])
        x_nominal = np.concatenate([x_nominal, noms])
        still = _nonlinear_inputs(xdot, u)
        if still:
            names = [model_inputs[j] for j in still]
            raise ModelError(f"control.affine: inputs {names} still enter nonlinearly after dynamic extension; "
                             f"extend them too (extend=True or list them)")
    g = ca.jacobian(xdot, u)
    f = ca.substitute(xdot, u, ca.DM.zeros(u.numel()))
    iv = ImplicitVariables(x, z, p, res, system.z_guess() if nz else [])
    return AffineModel(system=system, states=states, inputs=model_inputs, outputs=outputs, p_default=p_default,
                       x0=x0, x_nominal=x_nominal,
                       held_inputs={k: float(u_values[i]) for i, k in enumerate(system.inputs) if k not in inputs},
                       extended=extended, iv=iv, f=f, g=g, h=h, u_sym=u)
