"""Vector relative degree and decoupling matrix of an input-affine model (thesis chapter 7).

``r_i`` is the smallest ``k`` with ``L_g L_f^{k-1} h_i(x) != 0``. A term is *zero* when CasADi's
graph proves it (every entry the constant 0: ``method = "symbolic"``) or, failing that, when it
vanishes at every sample point (``method = "sampled"``: the evaluation point, the start point and
random points in a box of +-10 % around the evaluation point). A term that is nonzero somewhere but
vanishes at the evaluation point leaves the relative degree ill-defined there (a valve inside its
overlap, an extended input at zero): refused, naming the point.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ModelError
from .symbolic import structurally_zero

if TYPE_CHECKING:  # pragma: no cover
    from .affine import AffineModel

__all__ = ["RelativeDegree", "vector_relative_degree", "sample_points", "ZERO_RTOL", "RANK_RTOL"]

#: a sampled ``L_g L_f^k h`` is zero when ``|sum_j a_j g_j| <= ZERO_RTOL * sum_j |a_j g_j|``
ZERO_RTOL = 1e-10
#: the equilibrated decoupling matrix is singular when ``s_min / s_max <= RANK_RTOL``
RANK_RTOL = 1e-10
#: number of random sample points, their box half-width (relative) and seed
N_RANDOM, BOX, SEED = 6, 0.1, 20170


@dataclass(frozen=True)
class RelativeDegree:
    """Result of :func:`vector_relative_degree`.

    Attributes
    ----------
    degrees : tuple of int
        ``(r_1, ..., r_q)``.
    methods : tuple of str
        Per output: ``"symbolic"`` or ``"sampled"`` (see the module docstring).
    x, p : numpy.ndarray
        The evaluation point and parameters.
    decoupling : numpy.ndarray
        The decoupling matrix (q x m) at ``x``.
    n_samples : int
        Number of points the sampled tests used.
    """

    degrees: tuple[int, ...]
    methods: tuple[str, ...]
    x: np.ndarray
    p: np.ndarray
    decoupling: np.ndarray
    n_samples: int


def sample_points(model: "AffineModel", x_at: np.ndarray) -> list[np.ndarray]:
    """``x_at``, the model's start point and ``N_RANDOM`` seeded random points in the box
    ``x_at +- BOX * max(|x_at|, x_nominal)``."""
    rng = np.random.default_rng(SEED)
    half = BOX * np.maximum(np.abs(x_at), np.abs(model.x_nominal))
    pts = [np.asarray(x_at, dtype=float), np.asarray(model.x0, dtype=float)]
    pts += [x_at + half * rng.uniform(-1.0, 1.0, size=x_at.size) for _ in range(N_RANDOM)]
    return pts


def _describe(model: "AffineModel", x: np.ndarray) -> str:
    return ", ".join(f"{s}={v:.6g}" for s, v in zip(model.states, x))


def _term_values(model: "AffineModel", k: int, i: int, pts: list[np.ndarray], p: np.ndarray,
                 g_vals: list[np.ndarray | None]) -> list[bool | None]:
    """Per point: True where ``L_g L_f^k h_i`` is nonzero, False where zero, None where not evaluable."""
    grad = model.lie_gradient(k, i)
    flags: list[bool | None] = []
    for x, g in zip(pts, g_vals):
        if g is None:
            flags.append(None)
            continue
        try:
            a = np.asarray(grad(x, p), dtype=float).reshape(1, -1)
        except RuntimeError:
            flags.append(None)
            continue
        value = np.abs(a @ g)
        scale = np.abs(a) @ np.abs(g)
        flags.append(bool(np.any((value > ZERO_RTOL * scale) & (scale > 0))))
    return flags


def vector_relative_degree(model: "AffineModel", at: Any = None) -> RelativeDegree:
    """Vector relative degree of ``model`` at ``at`` (see the module docstring).

    Raises
    ------
    ModelError
        An output the inputs do not reach (no finite relative degree), a relative degree
        ill-defined at ``at``, or a decoupling matrix of less than full row rank at ``at``.
    """
    x_at, p = model.point(at)
    pts = sample_points(model, x_at)
    g_vals: list[np.ndarray | None] = []
    for k, x in enumerate(pts):
        try:
            g_vals.append(np.asarray(model.g(x, p), dtype=float))
        except RuntimeError as exc:  # torn loops without a solution there
            if k == 0:
                raise ModelError(f"control: cannot evaluate the model at {_describe(model, x)}: {exc}") from exc
            g_vals.append(None)
    degrees, methods = [], []
    for i, out in enumerate(model.outputs):
        method = "symbolic"
        for k in range(model.nx):
            if structurally_zero(model.lie_g_expr(k, i)):
                continue
            flags = _term_values(model, k, i, pts, p, g_vals)
            if not any(flags):
                method = "sampled"
                continue
            if not flags[0]:
                where = next(j for j, f in enumerate(flags) if f)
                raise ModelError(
                    f"control: the relative degree of output '{out}' is not defined at {_describe(model, x_at)}: "
                    f"L_g L_f^{k} h vanishes there but not at {_describe(model, pts[where])}; evaluate at "
                    f"another operating point (relative_degree(at=...)) or choose another input/output")
            degrees.append(k + 1)
            methods.append(method)
            break
        else:
            raise ModelError(f"control: output '{out}' is not reached by the inputs {model.inputs} "
                             f"(L_g L_f^k h = 0 for k < {model.nx}): no finite relative degree")
    rows = [np.asarray(model.lie_g(r - 1, i)(x_at, p), dtype=float).reshape(1, -1) for i, r in enumerate(degrees)]
    decoupling = np.vstack(rows)
    _check_rank(model, decoupling, x_at, degrees)
    return RelativeDegree(tuple(degrees), tuple(methods), x_at, p, decoupling, len(pts))


def _check_rank(model: "AffineModel", a: np.ndarray, x_at: np.ndarray, degrees: list[int]) -> None:
    q, m = a.shape
    if q > m:
        raise ModelError(f"control: {q} outputs {model.outputs} but only {m} inputs {model.inputs}: the "
                         f"decoupling matrix cannot have full row rank; choose at most {m} outputs")
    e = a / np.linalg.norm(a, axis=1, keepdims=True)
    col = np.linalg.norm(e, axis=0)
    e = e[:, col > 0] / col[col > 0]
    s = np.linalg.svd(e, compute_uv=False)
    if s.size < q or s[-1] <= RANK_RTOL * s[0]:
        raise ModelError(f"control: the decoupling matrix (rows L_g L_f^(r_i-1) h_i, r = {tuple(degrees)}) of "
                         f"outputs {model.outputs} and inputs {model.inputs} is singular at "
                         f"{_describe(model, x_at)} (singular values {np.array2string(s, precision=3)}); "
                         f"A = {np.array2string(a, precision=4)}: the outputs cannot be decoupled; choose other "
                         f"outputs or inputs, or extend an input dynamically (extend=[...])")
