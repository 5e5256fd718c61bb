"""Linearization of a compiled system at an operating point, and its modes.

The compiled system is the semi-explicit DAE

    dx/dt = f(t, x, z, p, u),     0 = g(t, x, z, p, u),     y = h(t, x, z, p, u)

with tear variables ``z`` (often none). At an operating point the exact CasADi Jacobians give,
after eliminating ``z`` by the implicit function theorem (``dz/dx = -g_z^-1 g_x``,
``dz/du = -g_z^-1 g_u``),

    A = f_x + f_z dz/dx,   B = f_u + f_z dz/du,   C = h_x + h_z dz/dx,   D = h_u + h_z dz/du.

"Inputs" of the linear model are external inputs of the system (unconnected ``RealInput``) and,
as an extension, any parameter path: the column of a parameter is the sensitivity of the
derivatives to it, e.g. the ``offset`` of a ``Sine`` block is the small-signal input of that block.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import casadi as ca
import numpy as np

from ..errors import HydronetWarning, ModelError, UnknownPathError
from ..solvers.initialization import OperatingPoint, steady_state
from ..util import suggest

__all__ = ["LinearModel", "Mode", "Modes", "linearize", "jacobian_functions", "state_matrices",
           "dominant_modes"]

def jacobian_functions(system: Any) -> ca.Function:
    """CasADi function ``(t, x, z, p, u) -> (f_x, f_z, f_u, f_p, g_x, g_z, g_u, g_p, h_x, h_z, h_u, h_p)``.

    Built once per system (``system.cache``) from the exact symbolic derivatives of ``f_ode``,
    ``g_alg`` and ``f_out``.
    """
    return system.cache.get("linearization", lambda: _build_jacobians(system))


def _build_jacobians(system: Any) -> ca.Function:
    t = ca.SX.sym("t")
    x, z = ca.SX.sym("x", system.nx), ca.SX.sym("z", system.nz)
    p, u = ca.SX.sym("p", len(system.parameters)), ca.SX.sym("u", len(system.inputs))
    f = system.f_ode(t, x, z, p, u)
    g = system.g_alg(t, x, z, p, u)
    h = system.f_out(t, x, z, p, u)
    outs = [ca.densify(ca.jacobian(e, v)) for e in (f, g, h) for v in (x, z, u, p)]
    return ca.Function("linearization", [t, x, z, p, u], outs, ["t", "x", "z", "p", "u"],
                       [f"{e}_{v}" for e in "fgh" for v in "xzup"])


# --------------------------------------------------------------------------------------------
# many linearizations at once

#: points per call of the mapped Jacobian function (the last chunk is padded)
_CHUNK = 256


def _mapped_state_jacobians(system: Any, n: int):
    """Buffered caller of ``(t, x, z, p, u) -> (f_x, f_z, g_x, g_z)`` (dense) mapped over ``n``
    points; one per thread (its buffers are state)."""
    from ..solvers.problem import FastCall

    def build():
        t = ca.SX.sym("t")
        x, z = ca.SX.sym("x", system.nx), ca.SX.sym("z", system.nz)
        p, u = ca.SX.sym("p", len(system.parameters)), ca.SX.sym("u", len(system.inputs))
        f = system.f_ode(t, x, z, p, u)
        g = system.g_alg(t, x, z, p, u)
        outs = [ca.densify(ca.jacobian(e, v)) for e in (f, g) for v in (x, z)]
        fun = ca.Function("state_jacobians", [t, x, z, p, u], outs)
        return FastCall(fun.map(n) if n > 1 else fun)
    return system.cache.get(("state_jacobians_map", n), build, per_thread=True)


def state_matrices(system: Any, x: np.ndarray, z: np.ndarray, p: np.ndarray, u: np.ndarray,
                   t: float = 0.0) -> np.ndarray:
    """State matrices ``A = f_x - f_z g_z^-1 g_x`` [1/s] at ``N`` points in few CasADi calls.

    The same matrices as :func:`linearize` gives one at a time (exact CasADi Jacobians, tear
    variables eliminated by the implicit function theorem).

    Parameters
    ----------
    system : System
    x, z, p, u : numpy.ndarray
        States, tear variables, parameters and inputs per point (physical units), shapes
        ``(N, nx)``, ``(N, nz)``, ``(N, n_p)``, ``(N, n_u)``.
    t : float
        Time [s].

    Returns
    -------
    numpy.ndarray
        Shape ``(N, nx, nx)``; NaN for a point where ``g_z`` is singular.
    """
    x, z, p, u = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (x, z, p, u))
    n = x.shape[0]
    nx, nz = system.nx, system.nz
    A = np.empty((n, nx, nx))
    size = min(n, _CHUNK)
    fc = _mapped_state_jacobians(system, size)
    fc.set(0, np.full(size, float(t)))
    for lo in range(0, n, size):
        take = np.arange(lo, lo + size).clip(max=n - 1)     # pad with the last point
        outs = fc(None, x[take].ravel(), z[take].reshape(size, nz).ravel(),
                  p[take].reshape(size, -1).ravel(), u[take].reshape(size, -1).ravel())
        fx, fz, gx, gz = [o.reshape(size, c, r).transpose(0, 2, 1)
                          for o, (r, c) in zip(outs, [(nx, nx), (nx, nz), (nz, nx), (nz, nz)])]
        m = min(size, n - lo)
        if nz:
            try:
                dz = -np.linalg.solve(gz[:m], gx[:m])
            except np.linalg.LinAlgError:
                dz = np.full((m, nz, nx), np.nan)
                for k in range(m):
                    try:
                        dz[k] = -np.linalg.solve(gz[k], gx[k])
                    except np.linalg.LinAlgError:
                        pass
            A[lo:lo + m] = fx[:m] + fz[:m] @ dz
        else:
            A[lo:lo + m] = fx[:m]
    return A


def dominant_modes(A: np.ndarray, scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray,
                                                                            np.ndarray, np.ndarray]:
    """Largest real part and the dominant mode of each of a stack of state matrices.

    Vectorized :func:`modes_of` followed by ``Modes.dominant``: the same eigen-solve of the scaled
    matrix, the same ordering (largest real part, then least damped; a conjugate pair stands as
    its member with ``imag >= 0``) and the same participation factors.

    Parameters
    ----------
    A : numpy.ndarray
        Shape ``(N, n, n)`` [1/s], finite.
    scale : numpy.ndarray, optional
        The states' nominal magnitudes (conditioning, as in ``modes_of``).

    Returns
    -------
    max_real : numpy.ndarray
        Largest real part [1/s] (``-inf`` for ``n = 0``).
    frequency : numpy.ndarray
        Damped frequency of the dominant mode [Hz].
    damping : numpy.ndarray
        Its damping ratio [-] (1 for ``n = 0``).
    state : numpy.ndarray of int
        Index of the state with the largest participation in it (-1 for ``n = 0``).
    """
    N, n = A.shape[0], A.shape[1]
    if n == 0:
        return np.full(N, -np.inf), np.zeros(N), np.ones(N), np.full(N, -1)
    s = np.ones(n) if scale is None else np.where(np.asarray(scale) > 0, scale, 1.0)
    As = A * s[None, None, :] / s[None, :, None]
    lam, V = np.linalg.eig(As)
    Vt = V.transpose(0, 2, 1)
    try:
        P = np.abs(Vt * np.linalg.inv(V))
    except np.linalg.LinAlgError:
        P = np.empty(V.shape)
        for k in range(N):
            try:
                P[k] = np.abs(Vt[k] * np.linalg.inv(V[k]))
            except np.linalg.LinAlgError:
                P[k] = np.abs(Vt[k]) ** 2
    tot = P.sum(axis=2, keepdims=True)
    P = P / np.where(tot > 0, tot, 1.0)
    zeta = _damping(lam)
    order = np.lexsort((zeta, -lam.real), axis=-1)
    lam = np.take_along_axis(lam, order, axis=1)
    zeta = np.take_along_axis(zeta, order, axis=1)
    P = np.take_along_axis(P, order[:, :, None], axis=1)
    conj_there = np.isclose(lam[:, None, :], np.conj(lam)[:, :, None], rtol=1e-9, atol=1e-12).any(axis=2)
    skip = (lam.imag < 0) & conj_there
    first = np.argmax(~skip, axis=1)            # a row of all-skips cannot happen (a pair has imag > 0)
    rows = np.arange(N)
    lam_d = lam[rows, first]
    state = np.argsort(-P[rows, first], axis=-1)[:, 0]
    return (lam.real.max(axis=1), np.abs(lam_d.imag) / (2 * np.pi), zeta[rows, first], state)


def max_real_parts(A: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Largest real part of the eigenvalues [1/s] of each of a stack ``(N, n, n)`` of matrices
    (eigenvalues only; ``-inf`` for ``n = 0``)."""
    N, n = A.shape[0], A.shape[1]
    if n == 0:
        return np.full(N, -np.inf)
    s = np.ones(n) if scale is None else np.where(np.asarray(scale) > 0, scale, 1.0)
    return np.linalg.eigvals(A * s[None, None, :] / s[None, :, None]).real.max(axis=1)


# --------------------------------------------------------------------------------------------
# modes


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (a conjugate pair counts once, with ``imag >= 0``) of a linear model.

    Attributes
    ----------
    eigenvalue : complex
        Eigenvalue [1/s].
    natural_frequency : float
        Undamped natural frequency ``|lambda|/(2 pi)`` [Hz].
    frequency : float
        Damped (oscillation) frequency ``|Im lambda|/(2 pi)`` [Hz]; 0 for a real mode.
    damping : float
        Damping ratio ``-Re(lambda)/|lambda|`` [-]; negative for a growing mode; 1 for a real
        decaying mode, 0 for ``lambda = 0``.
    time_constant : float
        ``-1/Re(lambda)`` [s]; ``inf`` on the imaginary axis, negative when growing.
    participation : dict of str to float
        Share of each state in the mode (participation factors, summing to 1), largest first.
    """

    eigenvalue: complex
    natural_frequency: float
    frequency: float
    damping: float
    time_constant: float
    participation: dict[str, float]

    @property
    def states(self) -> list[str]:
        """States this mode moves most (participation >= 10 % of the largest), largest first."""
        if not self.participation:
            return []
        top = max(self.participation.values())
        return [s for s, v in self.participation.items() if v >= 0.1 * top]

    @property
    def oscillatory(self) -> bool:
        return self.frequency > 0.0

    @property
    def stable(self) -> bool:
        return self.eigenvalue.real < 0.0

    def __str__(self) -> str:
        lam = self.eigenvalue
        kind = (f"{self.frequency:.4g} Hz, damping {self.damping:.3g}" if self.oscillatory
                else f"real, time constant {self.time_constant:.4g} s")
        return f"lambda = {lam.real:.5g}{lam.imag:+.5g}j ({kind}); states: {', '.join(self.states)}"


@dataclass
class Modes:
    """Eigen-analysis of a linear model: every eigenvalue, and the modes with their states.

    Attributes
    ----------
    eigenvalues : numpy.ndarray of complex
        All eigenvalues [1/s], sorted by decreasing real part (least stable first).
    natural_frequencies : numpy.ndarray
        ``|lambda|/(2 pi)`` [Hz], same order.
    damping_ratios : numpy.ndarray
        ``-Re/|lambda|`` [-], same order.
    participation : numpy.ndarray
        Participation factors, shape ``(n_eig, n_states)``; each row sums to 1.
    states : list of str
        Column names of ``participation``.
    right_vectors : numpy.ndarray
        Right eigenvectors (columns) in physical state units.
    modes : list of Mode
        One entry per real eigenvalue and per conjugate pair, least stable first.
    """

    eigenvalues: np.ndarray
    natural_frequencies: np.ndarray
    damping_ratios: np.ndarray
    participation: np.ndarray
    states: list[str]
    right_vectors: np.ndarray
    modes: list[Mode] = field(default_factory=list)

    def _repr_html_(self) -> str:
        from ..notebook import analysis_html
        return analysis_html(self)

    @property
    def max_real(self) -> float:
        """Largest real part [1/s] (the stability margin; < 0 is asymptotically stable)."""
        return float(np.max(self.eigenvalues.real)) if len(self.eigenvalues) else -np.inf

    @property
    def stable(self) -> bool:
        return self.max_real < 0.0

    @property
    def dominant(self) -> Mode | None:
        """The slowest / least damped mode: largest real part (then smallest damping ratio)."""
        return self.modes[0] if self.modes else None

    def __iter__(self) -> Iterator[Mode]:
        return iter(self.modes)

    def __len__(self) -> int:
        return len(self.modes)

    def __getitem__(self, i: int) -> Mode:
        return self.modes[i]

    def table(self) -> str:
        """Text table of the modes, least stable first."""
        rows = [f"{'eigenvalue [1/s]':>30}  {'f_n [Hz]':>10}  {'zeta':>8}  states"]
        for m in self.modes:
            lam = m.eigenvalue
            rows.append(f"{lam.real:>14.6g}{lam.imag:+14.6g}j  {m.natural_frequency:>10.4g}  {m.damping:>8.3g}  "
                        + ", ".join(f"{s} ({m.participation[s]:.2f})" for s in m.states))
        return "\n".join(rows)

    __str__ = table


def _damping(lam: np.ndarray) -> np.ndarray:
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    return zeta


def modes_of(A: np.ndarray, states: Sequence[str], scale: np.ndarray | None = None) -> Modes:
    """Eigenvalues, frequencies, damping ratios and participation factors of ``A``.

    ``scale`` (the states' nominal magnitudes) makes the eigen-solve better conditioned:
    ``S^-1 A S`` has the same eigenvalues; participation factors are scale invariant.
    """
    n = A.shape[0]
    if n == 0:
        return Modes(np.zeros(0, complex), np.zeros(0), np.zeros(0), np.zeros((0, 0)), list(states), np.zeros((0, 0)))
    s = np.ones(n) if scale is None else np.where(np.asarray(scale) > 0, scale, 1.0)
    As = A * s[None, :] / s[:, None]
    lam, V = np.linalg.eig(As)
    try:
        W = np.linalg.inv(V)          # rows: left eigenvectors with W V = I
        P = np.abs(V.T * W)           # P[k, i] = |v_ik w_ki|
    except np.linalg.LinAlgError:    # defective matrix: fall back to right-vector magnitudes
        P = np.abs(V.T) ** 2
    P = P / np.where(P.sum(axis=1, keepdims=True) > 0, P.sum(axis=1, keepdims=True), 1.0)
    zeta = _damping(lam)
    order = np.lexsort((zeta, -lam.real))          # largest real part first, then least damped
    lam, P, V, zeta = lam[order], P[order], V[:, order], zeta[order]
    modes = []
    for k in range(n):
        if lam[k].imag < 0 and np.any(np.isclose(lam, np.conj(lam[k]), rtol=1e-9, atol=1e-12)):
            continue                                # the conjugate with imag > 0 stands for the pair
        part = {states[i]: float(P[k, i]) for i in np.argsort(-P[k])}
        re = lam[k].real
        tc = -1.0 / re if re != 0 else np.inf
        modes.append(Mode(complex(lam[k]), float(abs(lam[k]) / (2 * np.pi)), float(abs(lam[k].imag) / (2 * np.pi)),
                          float(zeta[k]), float(tc), part))
    return Modes(lam, np.abs(lam) / (2 * np.pi), zeta, P, list(states), V * s[:, None], modes)


# --------------------------------------------------------------------------------------------
# linear model


@dataclass
class LinearModel:
    """``dx/dt = A dx + B du``, ``dy = C dx + D du`` about an operating point (deviations).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        State-space matrices in physical units (SI): ``A`` [1/s] and so on.
    states, inputs, outputs : list of str
        Paths naming the rows/columns. An input may be a parameter path (sensitivity).
    x0, u0, y0 : numpy.ndarray
        Operating point: states, input values (inputs/parameters), outputs.
    xdot0 : numpy.ndarray
        ``f`` at the operating point (zero at an equilibrium).
    x_nominal : numpy.ndarray
        Typical state magnitudes (used to condition eigen- and frequency-response solves).
    op : OperatingPoint or None
        The operating point the model was taken at.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    xdot0: np.ndarray
    x_nominal: np.ndarray
    op: OperatingPoint | None = None

    def _repr_html_(self) -> str:
        from ..notebook import analysis_html
        return analysis_html(self)

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    def eig(self) -> Modes:
        """Eigenvalues, natural frequencies [Hz], damping ratios and participation factors."""
        return modes_of(self.A, self.states, self.x_nominal)

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [1/s], least stable first."""
        return self.eig().eigenvalues

    def is_stable(self) -> bool:
        """True when every eigenvalue has a negative real part."""
        return self.eig().stable

    def to_scipy(self):
        """``scipy.signal.StateSpace(A, B, C, D)`` (continuous time)."""
        from scipy.signal import StateSpace
        return StateSpace(self.A, self.B, self.C, self.D)

    def to_control(self):
        """The model as a python-control ``StateSpace`` (continuous time), for loop design with the
        ``control`` package. Signals are named by their paths with ``.`` written as ``_``
        (python-control reserves the dot for subsystem names): ``valve.F_M`` -> ``valve_F_M``.

        Needs the optional dependency ``control`` (``pip install control``).
        """
        try:
            import control
        except ImportError as exc:
            raise ImportError("LinearModel.to_control() needs python-control: pip install control") from exc

        def labels(paths: list[str], what: str) -> list[str]:
            out = [p.replace(".", "_") for p in paths]
            if len(set(out)) != len(out):
                raise ModelError(f"to_control: the {what} {paths} give clashing names {out} once '.' is written "
                                 "as '_'; rename the components")
            return out
        return control.ss(self.A, self.B, self.C, self.D, states=labels(self.states, "states"),
                          inputs=labels(self.inputs, "inputs"), outputs=labels(self.outputs, "outputs"),
                          name="linearization")

    def _index(self, names: list[str], item: str | int, what: str) -> int:
        if isinstance(item, (int, np.integer)):
            return int(item)
        try:
            return names.index(item)
        except ValueError:
            raise UnknownPathError(f"linear model: '{item}' is not one of the {what}: {', '.join(names) or 'none'}"
                                   f"{suggest(str(item), names)}") from None

    def frequency_response(self, freqs: Sequence[float] | np.ndarray, input: str | int = 0,
                           output: str | int = 0) -> np.ndarray:
        """Complex frequency response ``G(j 2 pi f) = C (j w I - A)^-1 B + D`` for one pair.

        Parameters
        ----------
        freqs : array_like
            Frequencies [Hz].
        input, output : str or int
            Input and output path (or index).

        Returns
        -------
        numpy.ndarray of complex
            Output per input, in their units (e.g. m/N).
        """
        i = self._index(self.inputs, input, "inputs")
        o = self._index(self.outputs, output, "outputs")
        f = np.atleast_1d(np.asarray(freqs, dtype=float))
        s = np.where(self.x_nominal > 0, self.x_nominal, 1.0)
        As = self.A * s[None, :] / s[:, None]       # scaled states X = x / s
        b = self.B[:, i] / s
        c = self.C[o, :] * s
        eye = np.eye(self.nx)
        out = np.empty(len(f), dtype=complex)
        for k, fk in enumerate(f):
            if self.nx:
                out[k] = c @ np.linalg.solve(2j * np.pi * fk * eye - As, b) + self.D[o, i]
            else:
                out[k] = self.D[o, i]
        return out

    def __repr__(self) -> str:
        return (f"<LinearModel: {self.nx} states, {len(self.inputs)} inputs ({', '.join(self.inputs)}), "
                f"{len(self.outputs)} outputs>")


def linearize(system: Any, op: OperatingPoint | None = None, *, params: dict[str, float] | None = None,
              inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
              input_values: dict[str, float] | None = None, start: dict[str, float] | None = None,
              t: float | None = None, steady_tol: float | None = 1e-3) -> LinearModel:
    """Linear model of ``system`` at an operating point, from the exact CasADi Jacobian.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile`.
    op : OperatingPoint, optional
        Where to linearize. Default: ``hydronet.steady_state(system, params=params,
        inputs=input_values, start=start)``.
    params : dict, optional
        Parameter overrides for the default operating point (ignored when ``op`` is given).
    inputs : list of str, optional
        Columns of ``B``/``D``: external input paths (``system.inputs``) or parameter paths.
        Default: every external input.
    outputs : list of str, optional
        Rows of ``C``/``D``: any output path (``system.outputs``) or state path. Default: the states
        (``C = I``).
    input_values : dict, optional
        Values of the external inputs for the default operating point.
    start : dict, optional
        Start guesses for the default operating point.
    t : float, optional
        Time of the linearization [s] (default the operating point's).
    steady_tol : float or None
        Largest accepted distance of ``op`` from an equilibrium, relative to each state's scale
        (``max(|x|, nominal)``), estimated as the Newton step ``A^-1 x'``; beyond it a
        :class:`~hydronet.errors.HydronetWarning` names the state with the largest scaled
        derivative (eigenvalues of a point that is not steady describe no equilibrium). None:
        no check (a linearization along a trajectory on purpose).

    Returns
    -------
    LinearModel

    Raises
    ------
    UnknownPathError
        An input that is neither an external input nor a parameter, or an unknown output path
        (close names suggested); raised before any steady-state solve.

    Notes
    -----
    Tear variables are eliminated by the implicit function theorem; this needs ``g_z`` to be
    regular at the point (it is whenever the torn loops have an isolated solution).
    """
    refuse = getattr(system, "refuse_sampled_blocks", None)
    if refuse is not None:
        refuse("a linearization")
    in_paths = list(system.inputs) if inputs is None else list(inputs)
    out_paths = list(system.states) if outputs is None else list(outputs)
    check_paths(system, in_paths, out_paths, "linearize")
    if op is None:
        op = steady_state(system, params=params, inputs=input_values, start=start)
    tt = op.t if t is None else float(t)
    J = jacobian_functions(system)
    mats = [np.array(m) for m in J(tt, op.x, op.z, op.p, op.u)]
    fx, fz, fu, fp, gx, gz, gu, gp, hx, hz, hu, hp = [
        m.reshape(r, c) for m, (r, c) in zip(mats, [(J.size1_out(i), J.size2_out(i)) for i in range(12)])]
    nx, nz = system.nx, system.nz

    # input columns: external inputs or parameters
    cols_f, cols_g, cols_h, u0 = [], [], [], []
    for path in in_paths:
        if path in system.inputs:
            k = system.inputs.index(path)
            cols_f.append(fu[:, k]); cols_g.append(gu[:, k]); cols_h.append(hu[:, k]); u0.append(op.u[k])
        elif path in system.parameters:
            k = system.parameters.index(path)
            cols_f.append(fp[:, k]); cols_g.append(gp[:, k]); cols_h.append(hp[:, k]); u0.append(op.p[k])
        else:  # pragma: no cover - check_paths refused it
            raise UnknownPathError(f"linearize: '{path}' is neither an external input nor a parameter")
    ni = len(in_paths)
    Fu = np.column_stack(cols_f) if ni else np.zeros((nx, 0))
    Gu = np.column_stack(cols_g) if ni else np.zeros((nz, 0))
    Hu = np.column_stack(cols_h) if ni else np.zeros((hx.shape[0], 0))

    if nz:
        dz_dx = -np.linalg.solve(gz, gx)
        dz_du = -np.linalg.solve(gz, Gu) if ni else np.zeros((nz, 0))
    else:
        dz_dx, dz_du = np.zeros((0, nx)), np.zeros((0, ni))
    A = fx + fz @ dz_dx
    B = Fu + fz @ dz_du
    Hx = hx + hz @ dz_dx
    Hu_full = Hu + hz @ dz_du

    rows_c, rows_d = [], []
    for path in out_paths:
        if path in system.states:
            i = system.states.index(path)
            e = np.zeros(nx); e[i] = 1.0
            rows_c.append(e); rows_d.append(np.zeros(ni))
            continue
        k = system.output_index(path)
        rows_c.append(Hx[k]); rows_d.append(Hu_full[k])
    C = np.array(rows_c).reshape(len(out_paths), nx)
    D = np.array(rows_d).reshape(len(out_paths), ni)

    y_all = np.array(system.f_out(tt, op.x, op.z, op.p, op.u)).ravel()
    y0 = np.array([op.x[system.states.index(p)] if p in system.states else y_all[system.output_index(p)]
                   for p in out_paths])
    xdot0 = np.array(system.f_ode(tt, op.x, op.z, op.p, op.u)).ravel()
    xn = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0)
    if steady_tol is not None:
        warn_if_not_steady(system, A, np.asarray(op.x, float), xdot0, xn, steady_tol)
    return LinearModel(A, B, C, D, list(system.states), in_paths, out_paths, np.array(op.x, float),
                       np.array(u0, float), y0, xdot0, xn, op)


def check_paths(system: Any, inputs: Sequence[str], outputs: Sequence[str], what: str) -> None:
    """Refuse unknown input (external input or parameter) and output paths of ``system`` with
    :class:`~hydronet.errors.UnknownPathError`, naming ``what`` asked and suggesting close names."""
    allowed = list(system.inputs) + list(system.parameters)
    known_in = set(allowed)
    for path in inputs:
        if path not in known_in:
            raise UnknownPathError(
                f"{what}: input '{path}' is neither an external input nor a parameter of {system.name}"
                f"{suggest(str(path), allowed)}; external inputs: {', '.join(system.inputs) or 'none'}")
    known_out = set(system.outputs) | set(system.states)
    for path in outputs:
        if path not in known_out:
            raise UnknownPathError(f"{what}: output '{path}' is no variable of {system.name}"
                                   f"{suggest(str(path), list(system.outputs))}")


def warn_if_not_steady(system: Any, A: np.ndarray, x: np.ndarray, xdot: np.ndarray, nominal: np.ndarray,
                       tol: float) -> float:
    """Warn (:class:`~hydronet.errors.HydronetWarning`) when ``x`` is not an equilibrium.

    The distance is the Newton step ``A^-1 x'`` (least squares when ``A`` is singular) relative to
    each state's scale ``max(|x|, nominal)``: a derivative counts by how far it would move the
    state before the dynamics stop it, not by its size in its own units.

    Returns
    -------
    float
        The largest relative step (0 for a system without states).
    """
    if not len(x):
        return 0.0
    scale = np.maximum(np.abs(x), nominal)
    if not np.all(np.isfinite(xdot)):
        bad = int(np.flatnonzero(~np.isfinite(xdot))[0])
        warnings.warn(f"linearize: the point is not steady, der({system.states[bad]}) = {xdot[bad]!r}",
                      HydronetWarning, stacklevel=3)
        return float("inf")
    As = A * scale[None, :] / scale[:, None]
    rhs = xdot / scale
    try:
        step = np.linalg.lstsq(As, rhs, rcond=1e-12)[0] if np.all(np.isfinite(As)) else rhs
    except np.linalg.LinAlgError:
        step = rhs
    rel = float(np.max(np.abs(step)))
    if rel > tol:
        k = int(np.argmax(np.abs(rhs)))
        unit = system.units.get(system.states[k], "") if hasattr(system, "units") else ""
        warnings.warn(
            f"linearize: the point is not steady: der({system.states[k]}) = {xdot[k]:.4g} {unit}/s is the "
            f"largest derivative (relative to the state's scale {scale[k]:.4g} {unit}), and a Newton step "
            f"toward the equilibrium is {100 * rel:.3g} % of the state scale; the eigenvalues describe no equilibrium. Use "
            "op = hn.steady_state(system, ...) (or linearize(..., steady_tol=None) on purpose)",
            HydronetWarning, stacklevel=3)
    return rel
