"""A reference simulation of a compiled system with CasADi SUNDIALS (cvodes / idas).

Used by :func:`hydronet.fmu.compare` when ``hydronet.simulate`` is not available, and by the tests.
The integration runs in scaled variables ``x / x_nominal`` (CasADi has a single absolute tolerance).
Inputs are held at constant values.
"""
from __future__ import annotations

from typing import Any, Mapping

import casadi as ca
import numpy as np

from .errors import VariableNameError
from .model import _suggest

__all__ = ["simulate_reference"]


def simulate_reference(system: Any, t_end: float, *, rtol: float = 1e-8, n_out: int = 201,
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
    u_val = np.array(getattr(system, "u_default", np.zeros(len(system.inputs))), dtype=float).reshape(-1)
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
    integ = ca.integrator("hn_reference", solver, dae, 0.0, grid, opts)
    z0 = (np.asarray(system.z_guess(), dtype=float).reshape(-1) / zn) if nz else np.zeros(0)
    sol = integ(x0=x0 / xn, z0=z0, p=np.concatenate([p_val, u_val]))
    X = np.asarray(sol["xf"]) * xn[:, None]
    Z = np.asarray(sol["zf"]) * zn[:, None] if nz else np.zeros((0, grid.size))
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
