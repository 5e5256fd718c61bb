"""A reference simulation of a compiled system with CasADi SUNDIALS (cvodes / idas).

Used by :func:`hydronet.fmu.compare` when ``hydronet.simulate`` is not available, and by the tests.
The integration runs in scaled variables ``x / x_nominal`` (CasADi has a single absolute tolerance)
and restarts at the system's breakpoints for the parameters in use (``system.breakpoints(p)``).
Inputs are held at constant values.
"""
from __future__ import annotations

from typing import Mapping

import casadi as ca
import numpy as np

from .errors import VariableNameError
from ..system import System
from .model import _suggest

__all__ = ["simulate_reference"]


def simulate_reference(system: System, t_end: float, *, rtol: float = 1e-8, n_out: int = 201,
                       times: np.ndarray | None = None, params: Mapping[str, float] | None = None,
                       inputs: Mapping[str, float] | None = None, start: Mapping[str, float] | None = None
                       ) -> dict[str, np.ndarray]:
    """Simulate ``system`` from t = 0 to ``t_end``.

    Parameters
    ----------
    system : System
        Compiled system (docs/system-interface.md).
    t_end : float
        End time [s].
    rtol : float
        Relative tolerance; the absolute tolerance is ``rtol`` in scaled units (``rtol * x_nominal``).
    n_out : int
        Number of output times (evenly spaced, t = 0 included) when ``times`` is not given.
    times : numpy.ndarray, optional
        Output times, increasing, starting at 0.
    params, inputs, start : mapping of str to float, optional
        Parameter, (constant) input and state-start overrides by path.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` and every state and every path of ``system.outputs``.
    """
    t_out = np.linspace(0.0, float(t_end), int(n_out)) if times is None else np.asarray(times, dtype=float)
    nx, nz = len(system.states), len(system.algebraics)
    p_val = (system.param_vector(dict(params)) if params else np.asarray(system.p_default, dtype=float))
    u_val = np.array(system.u_default, dtype=float).reshape(-1)
    for path, value in (inputs or {}).items():
        if path not in system.inputs:
            raise VariableNameError(f"'{path}' is not an input of {system.name}{_suggest(path, system.inputs)}")
        u_val[system.inputs.index(path)] = float(value)
    x0 = np.asarray(system.x_start(params=params, start=start) if (params or start) else system.x_start(),
                    dtype=float).reshape(-1)
    xn = np.abs(np.asarray(system.x_nominal, dtype=float).reshape(-1))
    xn = np.where(xn > 0, xn, 1.0)
    zn = np.abs(np.asarray(system.z_nominal, dtype=float).reshape(-1)) if nz else np.zeros(0)
    zn = np.where(zn > 0, zn, 1.0)

    t = ca.SX.sym("t")
    xs = ca.SX.sym("xs", nx)
    zs = ca.SX.sym("zs", nz)
    pu = ca.SX.sym("pu", len(p_val) + len(u_val))
    p, u = pu[:len(p_val)], pu[len(p_val):]
    x = xs * ca.DM(xn)
    z = zs * ca.DM(zn) if nz else ca.SX(0, 1)
    dae = {"t": t, "x": xs, "p": pu, "ode": system.f_ode(t, x, z, p, u) / ca.DM(xn)}
    opts = {"reltol": rtol, "abstol": rtol, "max_num_steps": 1000000}
    if nz:
        dae["z"] = zs
        dae["alg"] = system.g_alg(t, x, z, p, u)
        solver = "idas"
    else:
        solver = "cvodes"
    grid = t_out[1:] if t_out[0] == 0.0 else t_out
    t_last = float(grid[-1]) if grid.size else 0.0
    edges = [0.0] + [b for b in system.breakpoints(p_val) if 0.0 < b < t_last] + [t_last]
    xs_k = x0 / xn
    z0 = (np.asarray(system.z_guess(), dtype=float).reshape(-1) / zn) if nz else np.zeros(0)
    zs_k = z0
    pu_val = np.concatenate([p_val, u_val])
    X_parts, Z_parts = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = grid[(grid > a) & (grid <= b)] if a > 0.0 else grid[(grid >= a) & (grid <= b)]
        seg = np.unique(np.append(inside, b))
        integ = ca.integrator("hn_reference", solver, dae, a, seg, opts)
        sol = integ(x0=xs_k, z0=zs_k, p=pu_val)
        xf, zf = np.asarray(sol["xf"]), np.asarray(sol["zf"]) if nz else np.zeros((0, seg.size))
        keep = np.isin(seg, inside)
        X_parts.append(xf[:, keep])
        Z_parts.append(zf[:, keep])
        xs_k, zs_k = xf[:, -1], (zf[:, -1] if nz else zs_k)
    X = np.hstack(X_parts) * xn[:, None]
    Z = np.hstack(Z_parts) * zn[:, None] if nz else np.zeros((0, grid.size))
    if t_out[0] == 0.0:
        if nz:
            # consistent z at t = 0 (idas computed it; solve it again here for the output)
            rf = ca.rootfinder("z0", "newton", ca.Function("g0", [zs], [system.g_alg(0.0, x0, zs * ca.DM(zn),
                                                                                      p_val, u_val)]))
            z_start = np.asarray(rf(z0)).reshape(-1) * zn
        else:
            z_start = np.zeros(0)
        X = np.hstack([x0[:, None], X])
        Z = np.hstack([z_start[:, None], Z]) if nz else np.zeros((0, t_out.size))
    out_map = system.f_out.map(t_out.size)
    Y = np.asarray(out_map(t_out[None, :], X, Z if nz else np.zeros((0, t_out.size)),
                           np.repeat(p_val[:, None], t_out.size, 1), np.repeat(u_val[:, None], t_out.size, 1)))
    result: dict[str, np.ndarray] = {"time": t_out}
    for i, path in enumerate(system.states):
        result[path] = X[i]
    for i, path in enumerate(system.outputs):
        result.setdefault(path, Y[i])
    return result
