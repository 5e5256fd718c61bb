"""Where the transmission's decoupling matrix turns singular: the servo valve's dead band (thesis
chapter 9, reference section 9 [R]: the thesis text of the chapter is not available; the
criterion below is reconstructed).

For the full three-way servo valve (``transmission(servo="valve")``) with the spool extended by
one integrator, the decoupling matrix of ``(p_K, q_sec)`` is ``A = [[0, a_KF], [a_qV, 0]]``
(module docstring of :mod:`hydronet.circuits.transmission`), ``det A = -a_KF*a_qV``. The servo
entry is the chain of the secondary orifice's slope, the line's stiffness and the valve's
flow gain (the servo draws from the line)::

    a_qV = -(dq_sec/dp_1)*(E(p_1)/V_10)*dQ_V/dx_V,     Q_V = q_PS - q_ST

where only the supply edge P -> S counts, as only it draws from the line. Past the overlap
(``x_V > u_V``) ``dQ_V/dx_V = gamma_F*pi*D*sqrt(p_1 - p_S)``; inside it (``|x_V| < u_V``) ideal
edges pass nothing (``a_qV = 0``: ``A`` singular) and the thesis' leakage model leaves the
slope of the laminar gap flow, orders of magnitude below; with the tank edge open
(``x_V < -u_V``) the valve vents the chamber and takes nothing from the line, so ``x_V'`` does
not reach ``q_sec''`` either (the secondary flow sees the spool only through the ring and the
pump, a higher relative degree): the servo column vanishes on the whole vent side too.
Measured (``examples/transmission_control.py``, 50 um overlap, p_K = 11 bar, q_sec = 21 l/min):
``a_qV`` = -63.2 past the supply edge (closed form above -63.22), -0.04 (leakage) / 0 (ideal)
at the centre, -0.005 / 0 on the vent side. :func:`servo_gain_sweep` evaluates ``A`` over spool
positions; :func:`check_decoupling` refuses a point where the servo column has fallen below a
fraction of the open supply edge's gain, naming the dead band.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..control.affine import extension_state
from ..errors import ModelError, UnknownPathError

__all__ = ["servo_gain_sweep", "check_decoupling", "servo_overlap"]

_SERVO = "servo.x"


def servo_overlap(model: Any) -> float:
    """The servo valve's overlap [m] in the model's parameters (``servo.u_PA``)."""
    params = list(model.system.parameters)
    if "servo.u_PA" not in params:
        raise UnknownPathError(f"servo_overlap: {model.system.name} has no full servo valve (parameter servo.u_PA); "
                               f"build the model on transmission(servo='valve')")
    return float(model.p_default[params.index("servo.u_PA")])


def _servo_index(model: Any) -> int:
    ext = extension_state(_SERVO)
    if ext not in model.states:
        raise ModelError(f"check_decoupling: the model must extend the servo input "
                         f"(affine(..., extend=['{_SERVO}'])); states: {', '.join(model.states)}")
    return model.states.index(ext)


def _decoupling(model: Any, x: np.ndarray) -> np.ndarray:
    rows = [np.asarray(model.lie_g(1, i)(x, model.p_default), dtype=float).ravel() for i in range(model.ny)]
    return np.vstack(rows)


def servo_gain_sweep(model: Any, positions: Sequence[float], at: Any = None) -> np.ndarray:
    """Decoupling matrices at the model's point ``at`` (default its start) with the servo spool
    at each of ``positions`` [m].

    Parameters
    ----------
    model : AffineModel
        ``affine(compile(transmission(servo="valve", ...)), [servo.x, valve.F_M], [p_K, q_sec],
        extend=["servo.x"])`` (relative degree (2, 2) there; the rows are ``L_g L_f h``).
    positions : sequence of float
        Spool positions ``x_V`` [m].
    at : optional
        State vector (default ``model.x0``).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(positions), 2, 2)``; ``[:, 1, 0]`` is ``a_qV``, ``[:, 0, 1]`` is ``a_KF``.
    """
    x0, _ = model.point(at)
    k = _servo_index(model)
    out = []
    for xv in positions:
        x = x0.copy()
        x[k] = float(xv)
        out.append(_decoupling(model, x))
    return np.asarray(out)


def check_decoupling(model: Any, at: Any = None, *, min_ratio: float = 1e-2) -> np.ndarray:
    """The decoupling matrix at ``at``, refused inside the servo valve's dead band.

    The servo column ``a_qV`` is compared with its value at the same state but the supply edge
    open by one overlap (``x_V = 2*u_V``): below ``min_ratio`` of it the matrix is (numerically)
    singular there and a decoupling law would ask for unbounded spool rates.

    Parameters
    ----------
    model : AffineModel
        As for :func:`servo_gain_sweep`.
    at : optional
        State vector (default ``model.x0``).
    min_ratio : float
        Smallest accepted ``|a_qV(x_V)| / |a_qV(open)|`` [-], in (0, 1), default 1e-2.

    Returns
    -------
    numpy.ndarray
        ``A`` (2 x 2).

    Raises
    ------
    ModelError
        The spool inside its dead band: the message names the position, the overlap, both gains
        and the fix (overlap compensation, ``transmission(servo="compensated")``).
    ValueError
        ``min_ratio`` outside (0, 1).
    """
    if not 0.0 < float(min_ratio) < 1.0:
        raise ValueError(f"check_decoupling: min_ratio must be in (0, 1), got {min_ratio!r}")
    x, _ = model.point(at)
    k = _servo_index(model)
    u = servo_overlap(model)
    A = _decoupling(model, x)
    xv = float(x[k])
    x_open = x.copy()
    x_open[k] = 2.0 * u
    a_open = float(_decoupling(model, x_open)[1, 0])
    ratio = abs(float(A[1, 0])) / abs(a_open) if a_open != 0.0 else 0.0
    if ratio < min_ratio:
        where = (f"the spool sits in the servo valve's dead band |x_V| < u_V = {u:.4g} m (overlap), where its "
                 f"flow gain is gone" if abs(xv) < u else
                 f"the spool is past the tank edge (x_V < -u_V = {-u:.4g} m, dead band of the line side): it vents "
                 f"the chamber and draws nothing from the line")
        raise ModelError(f"check_decoupling: the decoupling matrix is singular at servo spool x_V = {xv:.4g} m: "
                         f"{where}: a_qV = {float(A[1, 0]):.4g} against {a_open:.4g} with the supply edge open "
                         f"(ratio {ratio:.3g} < {min_ratio:g}); A = {np.array2string(A, precision=4)}. Fix: "
                         f"compensate the overlap (transmission(servo='compensated'), the law on the ideal edge) "
                         f"or take the point outside the dead band")
    return A
