"""Exact input-output (feedback) linearization as a block (thesis chapter 7, thesis-models.md
section 8).

For an input-affine model ``x' = f(x) + g(x) u``, ``y = h(x)`` with vector relative degree
``(r_1, .., r_q)`` and decoupling matrix ``A(x)`` (row ``i`` = ``L_g L_f^{r_i-1} h_i``), the law

    u = A(x)^-1 (v - b(x)),   b_i = L_f^{r_i} h_i(x),
    v_i = y_ref,i^(r_i) - sum_{j<r_i} k_ij (L_f^j h_i(x) - y_ref,i^(j))

makes every output error obey ``e_i^(r_i) + sum_j k_ij e_i^(j) = 0``: its poles are the placed
ones, whatever the plant's nonlinearity (SISO: ``u = (v - L_f^r h)/(L_g L_f^{r-1} h)``). The
internal (zero) dynamics, ``n - sum r_i`` states, are left to themselves: check them with
``model.zero_dynamics()`` (minimum phase) before closing the loop.
"""
from __future__ import annotations

from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..core import Eq, Parameter, RealInput, RealOutput, Variable, der
from ..errors import ModelError, ParameterError
from .blocks import ModelBlock, mangle
from .design import check_real_poles, filter_coefficients, gains_from_poles, split_per_output

__all__ = ["FeedbackLinearization", "LinearizingLaw"]


def _suffix(i: int, n: int) -> str:
    return "" if n == 1 else f"_{i}"


class LinearizingLaw(ModelBlock):
    """Shared machinery of the linearizing laws: state inputs, reference handling, gains.

    See :class:`FeedbackLinearization` for the ports and parameters.
    """

    partial = True

    def _setup(self, model: Any, poles: Any, gains: Any, reference: str, filter_poles: Any, at: Any,
               what: str) -> None:
        from .affine import AffineModel
        if not isinstance(model, AffineModel):
            raise ModelError(f"{what}: the first argument must be an AffineModel (hydronet.control.affine(...)), "
                             f"got {type(model).__name__}")
        if model.ny != model.nu:
            raise ModelError(f"{what}: the law needs as many outputs as inputs (a square decoupling matrix); the "
                             f"model has {model.ny} outputs {model.outputs} and {model.nu} inputs {model.inputs}")
        if (poles is None) == (gains is None):
            raise ParameterError(f"{what}: give exactly one of poles= or gains=")
        if reference not in ("filter", "derivatives"):
            raise ParameterError(f"{what}: reference must be 'filter' (built-in reference filter of order r) or "
                                 f"'derivatives' (y_ref and its r derivatives as inputs), got {reference!r}")
        degrees = model.relative_degree(at)          # refuses a singular decoupling matrix
        self.degrees = tuple(degrees)
        self.reference_mode = reference
        if poles is not None:
            per = split_per_output(poles, degrees, f"{what} poles")
            self.poles = [list(map(complex, ps)) for ps in per]
            k_values = [gains_from_poles(ps, f"{what} poles of output {model.outputs[i]}") for i, ps in enumerate(per)]
        else:
            per = split_per_output(gains, degrees, f"{what} gains")
            k_values = [np.asarray(ks, dtype=float) for ks in per]
            self.poles = [list(np.roots(np.concatenate([[1.0], ks[::-1]]))) for ks in k_values]
            for i, ks in enumerate(k_values):
                if not np.all(np.isfinite(ks)):
                    raise ParameterError(f"{what}: gains of output {model.outputs[i]} must be finite, got {list(ks)}")
        q, m = model.ny, model.nu
        self._begin_declarations()
        self._declare_model(model)
        self.state_inputs = {path: self._declare("x_" + mangle(path), RealInput(f"measured or estimated {path}"))
                             for path in model.states}
        self._u_names = [self._declare("u" + _suffix(j, m), RealOutput(f"plant input {model.inputs[j]}"))
                         for j in range(m)]
        self._k_names = [[self._declare(f"k{_suffix(i, q)}_{j}", Parameter(float(k_values[i][j]),
                                        f"1/s^{degrees[i] - j}", description=f"gain on derivative {j} of the error "
                                        f"of {model.outputs[i]}")) for j in range(degrees[i])] for i in range(q)]
        self._yref_out = [self._declare("y_ref" + _suffix(i, q), RealOutput(f"reference of {model.outputs[i]} "
                                                                            "used by the law")) for i in range(q)]
        self._ref_names: list[list[str]] = []
        self._w_names: list[list[str]] = []
        self._fp_names: list[str] = []
        y0 = np.asarray(model.h(model.x0, model.p_default), dtype=float).ravel()
        if reference == "filter":
            fps = filter_poles if filter_poles is not None else [min(float(np.min(np.real(ps))), -1e-9) for ps in
                                                                 self.poles]
            fps = list(np.broadcast_to(np.asarray(fps, dtype=float), (q,))) if np.ndim(fps) <= 1 else fps
            fps = check_real_poles(list(np.ravel(fps)), f"{what} filter_poles")
            if len(fps) != q:
                raise ParameterError(f"{what}: filter_poles needs one pole per output ({q}), got {len(fps)}")
            for i in range(q):
                self._ref_names.append([self._declare("ref" + _suffix(i, q), RealInput(f"reference of "
                                                                                       f"{model.outputs[i]}"))])
                self._fp_names.append(self._declare("filter_pole" + _suffix(i, q), Parameter(
                    fps[i], "1/s", bounds=(None, 0.0), description=f"pole of the reference filter of "
                    f"{model.outputs[i]} (order {degrees[i]}, all poles here)")))
                self._w_names.append([self._declare(f"w{_suffix(i, q)}_{j}", Variable(
                    float(y0[i]) if j == 0 else 0.0, description=f"reference filter state: derivative {j} of the "
                    f"filtered reference of {model.outputs[i]}")) for j in range(degrees[i])])
        else:
            for i in range(q):
                sfx = _suffix(i, q)
                self._ref_names.append([self._declare("ref" + sfx, RealInput(f"reference of {model.outputs[i]}"))] +
                                       [self._declare(f"ref{sfx}_d{j}", RealInput(
                                           f"derivative {j} of the reference of {model.outputs[i]}"))
                                        for j in range(1, degrees[i] + 1)])

    # -- ports by meaning ----------------------------------------------------------------------
    def state_port(self, path: str):
        """The RealInput that takes model state ``path`` (measured or estimated)."""
        if path not in self.state_inputs:
            from ..errors import UnknownPathError
            from ..util import suggest
            raise UnknownPathError(f"{type(self).__name__}: '{path}' is not a model state"
                                   f"{suggest(path, list(self.state_inputs))}; states: {', '.join(self.state_inputs)}")
        return self.port(self.state_inputs[path])

    def input_port(self, j: int = 0):
        """The RealOutput of plant input ``j`` (``model.inputs[j]``)."""
        return self.port(self._u_names[j])

    def reference_ports(self, i: int = 0) -> list:
        """The reference RealInputs of output ``i``: ``[ref]`` (filter) or ``[ref, ref_d1, .., ref_dr]``."""
        return [self.port(n) for n in self._ref_names[i]]

    # -- equations -----------------------------------------------------------------------------
    def _reference_equations(self) -> tuple[list[Eq], list[list[ca.SX]]]:
        """Filter equations and, per output, ``[y_ref, y_ref', .., y_ref^(r)]``."""
        eqs, derivs = [], []
        for i, r in enumerate(self.degrees):
            if self.reference_mode == "derivatives":
                derivs.append([self.sig(n) for n in self._ref_names[i]])
                continue
            w = [self.sym(n) for n in self._w_names[i]]
            c = filter_coefficients(self.sym(self._fp_names[i]), r)
            top = c[0] * self.sig(self._ref_names[i][0]) - sum(c[j] * w[j] for j in range(r))
            eqs += [Eq(der(w[j]), w[j + 1]) for j in range(r - 1)] + [Eq(der(w[r - 1]), top)]
            derivs.append(w + [top])
        return eqs, derivs

    def _state(self) -> ca.SX:
        return self.sigs([self.state_inputs[s] for s in self.model.states])

    def _law_model(self, refs: list[list[ca.SX]], theta: dict[int, ca.SX] | None = None) -> ca.SX:
        """The linearizing input ``u = A(x)^-1 (v - b(x))`` as an expression of the model's symbols
        ``(x, z, p)`` (see :attr:`AffineModel.implicit`) and the block's reference and gain symbols.
        ``theta`` replaces parameter entries ``p[k]`` by other expressions (adaptive law)."""
        m = self.model
        lies, rows = [], []
        for i, r in enumerate(self.degrees):
            lies.append([m.lie_expr(k, i) for k in range(r + 1)])
            rows.append(m.lie_g_expr(r - 1, i))
        A = ca.vertcat(*rows)
        b = ca.vertcat(*[lies[i][r] for i, r in enumerate(self.degrees)])
        v = self._error_feedback(lies, refs)
        if A.numel() == 1:
            return (v - b) / A
        return ca.solve(A, v - b)

    def _at_block(self, exprs: list[ca.SX], x: ca.SX) -> tuple[list[ca.SX], list[Eq]]:
        """Model-symbol expressions at block state ``x`` (block parameters and tear variables)."""
        out, residuals = self._model_exprs(exprs, x)
        return out, [Eq(res, 0) for res in residuals]

    def _output_equations(self, u: ca.SX, refs: list[list[ca.SX]]) -> list[Eq]:
        return ([Eq(self.sig(n), u[j]) for j, n in enumerate(self._u_names)] +
                [Eq(self.sig(n), refs[i][0]) for i, n in enumerate(self._yref_out)])

    def _error_feedback(self, lies: list[list[ca.SX]], refs: list[list[ca.SX]]) -> ca.SX:
        """``v_i = y_ref^(r) - sum_j k_ij (L_f^j h_i - y_ref^(j))``."""
        v = []
        for i, r in enumerate(self.degrees):
            k = [self.sym(n) for n in self._k_names[i]]
            v.append(refs[i][r] - sum(k[j] * (lies[i][j] - refs[i][j]) for j in range(r)))
        return ca.vertcat(*v)


class FeedbackLinearization(LinearizingLaw):
    """Exact input-output linearization of an :class:`~hydronet.control.AffineModel` as a
    component (SISO and square MIMO), thesis chapter 7 (see the module docstring for the law).

    Parameters
    ----------
    model : AffineModel
        From :func:`hydronet.control.affine`; as many outputs as inputs.
    poles : sequence of complex, optional
        Poles of the output error dynamics [1/s]: ``r`` values (SISO), or ``sum(r_i)`` in output
        order, or one list of ``r_i`` per output (MIMO). Complex ones in conjugate pairs; all in the
        left half plane. Turned into the gains ``k`` (coefficients of ``prod (s - lambda)``).
    gains : sequence of float, optional
        The gains ``k_0 .. k_{r-1}`` (per output) instead of poles.
    reference : {"filter", "derivatives"}
        ``"filter"`` (default): the reference ``ref`` passes a built-in filter
        ``(s - a)^r y_f = (-a)^r ref`` of order ``r`` (its ``r`` states are states of the block,
        ``w_0 = y_f .. w_{r-1} = y_f^(r-1)``, ``w_0`` starting at ``h(model.x0)``), which supplies the
        ``r`` derivatives the law needs; a step reference then gives a smooth output.
        ``"derivatives"``: ``ref`` and its derivatives ``ref_d1 .. ref_dr`` are inputs (exact,
        from a smooth trajectory block such as :class:`~hydronet.control.SmoothStep`).
    filter_poles : float or sequence of float, optional
        Real negative pole ``a`` of each output's reference filter [1/s] (a tunable parameter,
        ``filter_pole``); default the real part of the fastest (most negative) placed pole of
        that output, so the filter adds no slower mode than the loop's own. Pass it explicitly
        where a placed pole is far faster than the tracking wanted (an oil-column pole kept as
        placed, say).
    at : optional
        Point where the relative degree is taken (see ``AffineModel.relative_degree``).

    Ports
    -----
    x_<state> : RealInput
        One per model state, named ``"x_" + path`` with every ``.``/``(``/``)`` made ``_``
        (``m.a.s`` -> ``x_m_a_s``; the state of a dynamic extension ``src.u.ext`` -> ``x_src_u_ext``);
        :meth:`state_port` finds it by path.
    ref : RealInput
        Reference of the output (``ref_<i>`` per output with several outputs); with
        ``reference="derivatives"`` also ``ref_d1 .. ref_d<r>`` (``ref_<i>_d<j>``).
    u : RealOutput
        The plant input (``u_<j>`` per input with several inputs), ``model.inputs[j]``.
    y_ref : RealOutput
        The (filtered) reference the law tracks (``y_ref_<i>``), for plots and error checks.

    Other Parameters
    ----------------
    k_<j> (``k_<i>_<j>``) : the gains; ``filter_pole`` (``filter_pole_<i>``); ``p_<path>``: a copy
    of every plant parameter (default ``model.p_default``): the law's belief about the plant,
    which may differ from the plant's own value (robustness against parameter mismatch).
    With torn algebraic loops in the plant, ``z_<path>`` are algebraic variables of the block
    (the plant's loop equations evaluated at the block's state).

    Attributes
    ----------
    model, degrees, poles, state_inputs : the model, ``(r_1, ..)``, the placed poles per output,
        state path -> port name.

    Raises
    ------
    ModelError
        Not an AffineModel; outputs and inputs in different numbers; a singular decoupling matrix
        or an ill-defined relative degree (from ``model.relative_degree``).
    ParameterError
        Neither or both of ``poles``/``gains``; a wrong number of poles or gains; a pole with
        ``Re >= 0``; an unpaired complex pole; a filter pole that is not real and negative.

    Examples
    --------
    >>> m = ctl.affine(hn.compile(plant), ["src.u"], ["m.a.s"])              # doctest: +SKIP
    >>> law = ctl.FeedbackLinearization(m, poles=[-50, -60, -70])            # doctest: +SKIP
    >>> loop = ctl.closed_loop(plant, law, reference=Step(height=1e-3))      # doctest: +SKIP
    """

    def __init__(self, model: Any, *, poles: Sequence[complex] | None = None, gains: Sequence[float] | None = None,
                 reference: str = "filter", filter_poles: Any = None, at: Any = None, **kwargs: Any) -> None:
        self._setup(model, poles, gains, reference, filter_poles, at, "FeedbackLinearization")
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        eqs, refs = self._reference_equations()
        (u,), loops = self._at_block([self._law_model(refs)], self._state())
        return eqs + loops + self._output_equations(u, refs)
