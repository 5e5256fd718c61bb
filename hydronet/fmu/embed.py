"""``embed_external``: Model Exchange FMU components moved from hidden inputs into the DAE.

:func:`hydronet.compile` builds the System of a circuit with :class:`~hydronet.fmu.FMUComponent`
as usual (in SX, the FMU's derivatives ``fmu_der_k`` and outputs ``fmu_out_j`` being unconnected
inputs), then calls :func:`embed_external`, which returns the System whose

* inputs are the circuit's own inputs (the hidden ones removed);
* tear variables are the circuit's tear variables followed by ``w = [xdot_f; y_f]`` of every FMU
  component (paths ``<comp>.fmu_der_k``, ``<comp>.fmu_out_j``);
* loop residuals are the circuit's, followed by ``(w - F(t, x_f, u_f)) / w_nominal`` per component,
  ``F`` its :class:`casadi.Callback` (see :mod:`hydronet.fmu.component`);
* ``f_ode``, ``g_alg``, ``f_out`` are MX functions of the usual ``(t, x, z, p, u)``: the SX
  functions of the compiled circuit evaluated with ``u_full`` = the user inputs and ``w`` at the
  hidden positions.

The start guess of ``w`` is 0: with a guess of 0 the first Newton step of a loop-free FMU gives
``w = F`` exactly (no rounding in ``0 - (0 - F)``), so the residual test passes after one step.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..errors import ModelError

__all__ = ["embed_external"]


def embed_external(system: Any, components: dict[str, Any]) -> Any:
    """The System with the FMU components' hidden inputs replaced by algebraic unknowns.

    Parameters
    ----------
    system : System
        As compiled from the circuit (SX functions, hidden inputs among ``inputs``).
    components : dict of str to FMUComponent
        The FMU components by path.

    Returns
    -------
    System
        A new System (MX functions with the callbacks; ``external`` = ``components``).

    Raises
    ------
    ModelError
        A hidden input or an FMU state did not survive compilation as expected (a bug), or an FMU
        state was merged with another state.
    """
    from ..system import System, _frozen_array
    inputs = list(system.inputs)
    index = {p: i for i, p in enumerate(inputs)}
    hidden: list[str] = []
    per_comp = []
    for path, comp in sorted(components.items()):
        names = [f"{path}.{h}" for h in comp.hidden_inputs()]
        missing = [n for n in names if n not in index]
        if missing:
            raise ModelError(f"{path}: the FMU's hidden inputs {missing} are not inputs of the compiled system "
                             "(were they connected? ports named fmu_der_*/fmu_out_* are internal)")
        states = []
        for s in comp.fmu_states:
            hit = system.state_of(f"{path}.{s.variable}")
            if hit is None or system.states[hit[0]] != f"{path}.{s.variable}":
                raise ModelError(f"{path}: FMU state {s.fmu_name} ({path}.{s.variable}) is not a state of its "
                                 "own in the compiled system")
            states.append(hit)
        rows = [system.output_index(f"{path}.{p}") for p in comp.input_ports()]
        per_comp.append((path, comp, names, states, rows))
        hidden.extend(names)
    hidden_set = set(hidden)
    user = [p for p in inputs if p not in hidden_set]
    nz0, nw = system.nz, len(hidden)

    t = ca.MX.sym("t")
    x = ca.MX.sym("x", system.nx)
    z = ca.MX.sym("z", nz0 + nw)
    p = ca.MX.sym("p", len(system.parameters))
    u = ca.MX.sym("u", len(user))
    z0, w = z[:nz0], z[nz0:]
    w_at = {name: k for k, name in enumerate(hidden)}
    u_at = {name: k for k, name in enumerate(user)}
    pieces = [w[w_at[name]] if name in hidden_set else u[u_at[name]] for name in inputs]
    u_full = ca.vertcat(*pieces) if pieces else ca.MX(0, 1)

    y = system.f_out(t, x, z0, p, u_full)
    residuals = [system.g_alg(t, x, z0, p, u_full)]
    nominal: list[float] = []
    offset = 0
    for path, comp, names, states, rows in per_comp:
        xf = ca.vertcat(*[sign * x[i] for i, sign in states]) if states else ca.MX(0, 1)
        uf = ca.vertcat(*[y[r] for r in rows]) if rows else ca.MX(0, 1)
        wn = comp.w_nominal()
        wc = w[offset:offset + len(names)]
        residuals.append((wc - comp.function()(t, xf, uf)) / ca.DM(wn))
        nominal.extend(wn.tolist())
        offset += len(names)
    g = ca.vertcat(*residuals)
    args, argn = [t, x, z, p, u], ["t", "x", "z", "p", "u"]
    f_ode = ca.Function("ode", args, [system.f_ode(t, x, z0, p, u_full)], argn, ["xdot"])
    g_alg = ca.Function("alg", args, [g], argn, ["res"])
    f_out = ca.Function("out", args, [y], argn, ["y"])

    fields = {k: getattr(system, k) for k in System._FIELDS}
    fields.update(inputs=user, algebraics=list(system.algebraics) + hidden, f_ode=f_ode, g_alg=g_alg, f_out=f_out,
                  _z_start=_frozen_array(np.concatenate([system._z_start, np.zeros(nw)])),
                  z_nominal=_frozen_array(np.concatenate([system.z_nominal, nominal])),
                  u_default=_frozen_array(np.zeros(len(user))), external=dict(components))
    twin = object.__new__(System)
    twin.__setstate__(fields)
    return twin


def explicit_unknowns(system: Any) -> ca.Function | None:
    """``(t, x, p, u) -> w`` (physical units) when the FMUs can be evaluated in order, else None.

    * No FMU input depends on a tear variable (``w`` included): one pass, ``w = F(t, x_f, u_f)``.
    * The FMU inputs depend on ``w`` only through outputs the FMU declares free of direct
      feed-through (``ModelStructure``: the output depends on no input; e.g. a pressure state fed
      back through a controller): two passes, the first (inputs computed with those outputs at 0)
      gives the feed-through-free outputs exactly, the second everything.
    * Otherwise (a direct feed-through loop, or an FMU input that depends on the circuit's own tear
      variables): None, and the solvers keep the Newton iteration over all tear variables.

    Either pass costs one FMU evaluation per component; only the circuit's own torn loops need
    Newton afterwards.
    """
    comps = getattr(system, "external", None)
    if not comps:
        return None
    nw = sum(len(c.hidden_inputs()) for c in comps.values())
    nz0 = system.nz - nw
    t, x = ca.MX.sym("t"), ca.MX.sym("x", system.nx)
    z0, w = ca.MX.sym("z0", nz0), ca.MX.sym("w", nw)
    p, u = ca.MX.sym("p", len(system.parameters)), ca.MX.sym("u", len(system.inputs))
    y = system.f_out(t, x, ca.vertcat(z0, w), p, u)
    calls, free, offset = [], [], 0
    for path, comp in sorted(comps.items()):
        rows = [system.output_index(f"{path}.{name}") for name in comp.input_ports()]
        uf = ca.vertcat(*[y[r] for r in rows]) if rows else ca.MX(0, 1)
        if rows and ca.depends_on(uf, z0):
            return None
        states = [system.state_of(f"{path}.{s.variable}") for s in comp.fmu_states]
        xf = ca.vertcat(*[sign * x[i] for i, sign in states]) if states else ca.MX(0, 1)
        calls.append((comp.function(), xf, uf))
        nx_c = len(comp.fmu_states)
        free.extend(offset + nx_c + j for j in comp.no_feedthrough_outputs())
        offset += len(comp.hidden_inputs())
    used = set()
    for _, _, uf in calls:
        if uf.numel():
            sp = ca.jacobian_sparsity(uf, w)
            used.update(int(c) for c in np.flatnonzero(np.diff(np.asarray(sp.colind()))))
    if used - set(free):
        return None                      # a loop through a feed-through output: Newton

    def one_pass(w_in: ca.MX) -> ca.MX:
        return ca.vertcat(*[f(t, xf, ca.substitute([uf], [w], [w_in])[0]) for f, xf, uf in calls])
    w_out = one_pass(ca.MX.zeros(nw))
    if used:
        w_out = one_pass(w_out)          # the feed-through-free outputs of pass 1 are exact
    # the FMU inputs do not depend on z0: evaluate them at any z0 (zeros) to drop the symbol
    w_out = ca.substitute([w_out], [z0], [ca.MX.zeros(nz0)])[0]
    return ca.Function("fmu_w", [t, x, p, u], [w_out], ["t", "x", "p", "u"], ["w"])
