"""Estimators of unknown, slowly varying loads for offset-free tracking (thesis chapter 9,
thesis-models.md section 9 [R]: the thesis text of the chapter is not available; the observers
below are the textbook designs the section names, written for this toolkit).

An unknown load (a consumer's demand, a leakage) is a state ``w`` of the design model with
``w' ~ 0`` that enters the balance of one measured state ``s`` (a pressure) affinely::

    s' = F_s(x, u) = a_s(x, u) + beta(x) * w

The other states are measured (the laws of this toolkit need them anyway). Two estimators, one
channel ``(w, s)`` per load, all channels in one block:

* :class:`DisturbanceObserver` (reduced-order, [R]): ``w_hat = zeta + k*s``,
  ``zeta' = -k*F_s(x, w_hat, u)`` with ``k = L/beta_0``: then ``w_hat' = k*beta*(w - w_hat)``, the
  estimate follows the load with the bandwidth ``L*beta/beta_0`` (``L`` where ``beta = beta_0``,
  the value at the design point; ``beta = -E(p)/V`` changes with the pressure).
* :class:`PIObserver` ([R], the PI observer of the chapter): a copy ``s_hat`` of the measured
  state with proportional and integral output injection,
  ``s_hat' = F_s(x, s_hat, w_hat, u) + L_P*(s - s_hat)``, ``w_hat' = L_I*(s - s_hat)``; the error
  ``(s - s_hat, w - w_hat)`` has the characteristic polynomial ``l^2 + (L_P - a)*l + beta*L_I``
  (``a = dF_s/ds``), placed at a double pole ``-omega``: ``L_P = 2*omega + a``,
  ``L_I = omega^2/beta`` (at the design point).

Output channels ``(w, y)`` ([R]): ``y`` is a measured output of the model that is no state (a
flow sensor: ``secondary.a.q``) and depends on the load affinely, ``y = h(x, w)`` with
``beta = dh/dw`` (e.g. the consumer's orifice area as a state,
:mod:`hydronet.circuits.transmission_consumer`). The output is static in ``w``, so both
estimators integrate the output mismatch: ``w_hat' = k*(y - h(x, w_hat))``, ``k = L/beta_0``
(DOB) or ``L_I = omega/beta_0`` (PI observer, no proportional part and no copy), error pole
``-L*beta/beta_0``; ``h`` is taken at the measured states (PI: not at its copies, which would
couple the channels). At rest ``h(x, w_hat) = y``: a law that tracks the model output then
tracks the *measured* one, offset-free whatever the real area.

:class:`NominalDisturbance` gives the nominal loads (no estimation: the law without observer).

Every block is used as ``observer=`` of :func:`~hydronet.control.closed_loop`: its ``model``
attribute is a small facade whose ``states`` are the estimated loads and whose ``inputs`` are the
plant input paths (for a dynamically extended input the integrator's output, i.e. the input
itself), and ``measured`` lists the measured states; the law's other states are tapped.

Ports
-----
y_<k> : RealInput
    Measured state or output ``measured[k]`` (the measured states first, then the outputs of the
    output channels).
u_<j> : RealInput
    Plant input ``model.inputs[j]``.
x_hat_<load> : RealOutput
    Estimate of each load state (``x_hat_`` + the path with ``.`` made ``_``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..core import Eq, Parameter, RealInput, RealOutput, Variable, der
from ..errors import ModelError, ParameterError, UnknownPathError
from ..util import suggest
from .blocks import ModelBlock, mangle

__all__ = ["DisturbanceObserver", "PIObserver", "NominalDisturbance", "EstimatorFacade"]


@dataclass
class EstimatorFacade:
    """What :func:`~hydronet.control.closed_loop` reads of an observer's model: the estimated
    states, the plant inputs the block takes, and no extensions."""

    states: list[str]
    inputs: list[str]
    implicit: Any = None
    system: Any = None
    extended: dict[str, str] = field(default_factory=dict)


class _LoadEstimator(ModelBlock):
    """Shared set-up: channels, measured states, input ports, design-point values."""

    partial = True

    def _setup(self, model: Any, channels: dict[str, str], what: str, hold: dict[str, float] | None = None) -> None:
        from .affine import AffineModel
        if not isinstance(model, AffineModel):
            raise ModelError(f"{what}: the first argument must be an AffineModel (hydronet.control.affine(...)), "
                             f"got {type(model).__name__}")
        if not channels:
            raise ParameterError(f"{what}: give at least one channel {{load state: measured state}}")
        for w, s in channels.items():
            if w not in model.states:
                raise UnknownPathError(f"{what}: '{w}' is not a state of the model"
                                       f"{suggest(w, model.states)}; states: {', '.join(model.states)}")
            if s not in model.states and s not in model.outputs:
                raise UnknownPathError(f"{what}: '{s}' is neither a state (balance channel) nor an output (output "
                                       f"channel) of the model{suggest(s, model.states + model.outputs)}; states: "
                                       f"{', '.join(model.states)}; outputs: {', '.join(model.outputs)}")
            if w == s:
                raise ParameterError(f"{what}: load state and measured state are the same ('{w}')")
        taken = [s for s in channels.values()]
        twice = sorted({s for s in taken if taken.count(s) > 1})
        if twice:
            raise ParameterError(f"{what}: {twice} measure more than one load; each channel needs its own "
                                 f"measured state or output (one equation per unknown load)")
        hold = dict(hold or {})
        for w in hold:
            if w not in model.states or w in channels:
                raise ParameterError(f"{what}: held load '{w}' must be a model state that is not a channel"
                                     f"{suggest(w, model.states)}")
        self.channels = dict(channels)
        #: output channels: load -> model output (a measured variable that is no state of the model)
        self.output_channels = {w: s for w, s in channels.items() if s not in model.states}
        self.held = hold
        ext_states = set(model.extended.values())
        self.loads = list(channels)
        self.measured = [s for s in model.states if s not in channels and s not in hold and s not in ext_states]
        self.measured += [s for s in self.output_channels.values() if s not in self.measured]
        originals = {f"der({e})": p for p, e in model.extended.items()}
        plant_inputs = [originals.get(u, u) for u in model.inputs]
        self.model_law = model
        self._begin_declarations()
        self._declare_model(model)
        self.model = EstimatorFacade(states=list(self.loads) + list(hold), inputs=plant_inputs, implicit=model.implicit,
                                     system=model.system)
        self._y = [self._declare(f"y_{k}", RealInput(f"measured {s}")) for k, s in enumerate(self.measured)]
        self._u = [self._declare(f"u_{j}", RealInput(f"plant input {p}")) for j, p in enumerate(plant_inputs)]
        self._out = {w: self._declare("x_hat_" + mangle(w), RealOutput(f"estimate of {w}"))
                     for w in self.loads + list(hold)}
        self._held = {w: self._declare("w0_" + mangle(w), Parameter(float(value), "1", description=f"held {w}"))
                      for w, value in hold.items()}
        # design-point values: beta = dF_s/dw, a = dF_s/ds at the model's start point
        f, g, h = model.expressions
        iv = model.implicit
        jac = iv.function("load_jac", [iv.jacobian(f), iv.jacobian(h)])
        J, Jh = (np.asarray(v, dtype=float) for v in jac(model.x0, model.p_default))
        J, Jh = J.reshape(model.nx, model.nx), Jh.reshape(model.ny, model.nx)
        self._beta, self._a = {}, {}
        for w, s in channels.items():
            k = model.states.index(w)
            if w in self.output_channels:
                i = model.outputs.index(s)
                beta, a, kind = float(Jh[i, k]), 0.0, "the output"
            else:
                i = model.states.index(s)
                beta, a, kind = float(J[i, k]), float(J[i, i]), "the balance of"
            if beta == 0.0 or not np.isfinite(beta):
                raise ModelError(f"{what}: the load '{w}' does not enter {kind} '{s}' at the design point "
                                 f"(d/dw = {beta}); pair each load with the state whose equation it enters, or "
                                 f"with the output that depends on it")
            self._beta[w], self._a[w] = beta, a

    def _held_equations(self) -> list[Eq]:
        return [Eq(self.sig(self._out[w]), self.sym(n)) for w, n in self._held.items()]

    # -- closed_loop interface --------------------------------------------------------------
    def estimate_port(self, state: str):
        """The RealOutput with the estimate of load ``state``."""
        if state not in self._out:
            raise UnknownPathError(f"{type(self).__name__}: '{state}' is not an estimated load"
                                   f"{suggest(state, list(self._out))}")
        return self.port(self._out[state])

    def measurement_port(self, k: int = 0):
        """The RealInput of measured state ``measured[k]``."""
        return self.port(self._y[k])

    def input_port(self, j: int = 0):
        """The RealInput of plant input ``model.inputs[j]``."""
        return self.port(self._u[j])

    # -- model evaluation ---------------------------------------------------------------------
    def _model_rates(self, loads: dict[str, Any],
                     override: dict[str, Any] | None = None) -> tuple[ca.SX, ca.SX, list[Eq]]:
        """``F = f + g u`` and the outputs ``h`` of the design model at the measured states, the
        given loads and the plant inputs (an extension state takes its plant input, its rate
        input is 0 as it enters only the extension's own row); ``override`` replaces states (the
        PI observer's copies). One evaluation, so the loop equations of tear variables appear once."""
        m = self.model_law
        y = {s: self.sig(n) for s, n in zip(self.measured, self._y)}
        u_plant = {p: self.sig(n) for p, n in zip(self.model.inputs, self._u)}
        ext_of = {e: p for p, e in m.extended.items()}
        x_parts = []
        for s in m.states:
            if override and s in override:
                x_parts.append(override[s])
            elif s in loads:
                x_parts.append(loads[s])
            elif s in self._held:
                x_parts.append(self.sym(self._held[s]))
            elif s in ext_of:
                x_parts.append(u_plant[ext_of[s]])
            else:
                x_parts.append(y[s])
        x = ca.vertcat(*x_parts)
        f, g, h = m.expressions
        u_model = [ca.SX(0.0) if inp.startswith("der(") else u_plant[self.model.inputs[j]]
                   for j, inp in enumerate(m.inputs)]
        F = f + ca.mtimes(g, ca.vertcat(*u_model))
        if override and self.output_channels:
            # the output channels compare the measurement with the model output at the *measured*
            # states (the copies of the PI observer would couple the channels' error dynamics); a
            # second evaluation, so no tear variables allowed (checked by PIObserver.__init__)
            x_meas = ca.vertcat(*[y[s] if s in override else x[k] for k, s in enumerate(m.states)])
            (F_b,), loops = self._model_exprs([F], x)
            (h_b,), _ = self._model_exprs([h], x_meas)
            return F_b, h_b, [Eq(res, 0) for res in loops]
        (F_b, h_b), loops = self._model_exprs([F, h], x)
        return F_b, h_b, [Eq(res, 0) for res in loops]

    def _measurement(self, path: str) -> ca.SX:
        """Symbol of the measured state or output ``path``."""
        return self.sig(self._y[self.measured.index(path)])


class DisturbanceObserver(_LoadEstimator):
    """Reduced-order disturbance observer of unknown loads (module docstring; [R]).

    Parameters
    ----------
    model : AffineModel
        The design model (the law's), whose states include the load states.
    channels : dict of str to str
        ``{load state: measured state}`` (balance channel), e.g. ``{"demand.w": "line.port.p"}``,
        or ``{load state: model output}`` (output channel), e.g.
        ``{"secondary.area": "secondary.a.q"}``; each measured path at most once.
    bandwidth : float or dict
        ``L`` [1/s] > 0 per channel (one value for all, or by load), default 200.
    w0 : dict, optional
        Start of the estimates (default the model's start values).
    hold : dict, optional
        Further load states of the model held at the given values (not estimated; output
        ``x_hat_<load>`` constant, tunable ``w0_<load>``).

    Other Parameters
    ----------------
    k_<load> : ``L/beta_0``; ``p_<path>``: the model's belief about the plant parameters.
    """

    def __init__(self, model: Any, *, channels: dict[str, str], bandwidth: Any = 200.0,
                 w0: dict[str, float] | None = None, hold: dict[str, float] | None = None, **kwargs: Any) -> None:
        self._setup(model, channels, "DisturbanceObserver", hold)
        bw = _per_load(bandwidth, self.loads, "DisturbanceObserver bandwidth")
        self._k, self._zeta = {}, {}
        for w in self.loads:
            s = self.channels[w]
            k = bw[w] / self._beta[w]
            kw = model.states.index(w)
            w_start = float((w0 or {}).get(w, model.x0[kw]))
            self._k[w] = self._declare("k_" + mangle(w), Parameter(k, "1", description=f"gain L/beta of {w}"))
            if w in self.output_channels:
                # the output is static in the load: integrate the output mismatch (no reduced-order state)
                self._zeta[w] = self._declare("w_hat_" + mangle(w), Variable(
                    w_start, nominal=float(max(abs(model.x_nominal[kw]), 1e-12)), description=f"estimate of {w}"))
                continue
            s_start = float(model.x0[model.states.index(s)])
            self._zeta[w] = self._declare("zeta_" + mangle(w), Variable(
                w_start - k * s_start, nominal=max(abs(k * s_start), 1e-12), description=f"observer state of {w}"))
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        m = self.model_law
        w_hat = {w: self.sym(self._zeta[w]) if w in self.output_channels
                 else self.sym(self._zeta[w]) + self.sym(self._k[w]) * self._measurement(self.channels[w])
                 for w in self.loads}
        F, H, loops = self._model_rates(w_hat)
        eqs = list(loops)
        for w in self.loads:
            s = self.channels[w]
            if w in self.output_channels:
                # w_hat' = k*(y - h(x, w_hat)) = k*beta*(w - w_hat) for h affine in w
                mismatch = self._measurement(s) - H[m.outputs.index(s)]
                eqs.append(Eq(der(self.sym(self._zeta[w])), self.sym(self._k[w]) * mismatch))
            else:
                eqs.append(Eq(der(self.sym(self._zeta[w])), -self.sym(self._k[w]) * F[m.states.index(s)]))
            eqs.append(Eq(self.sig(self._out[w]), w_hat[w]))
        return eqs + self._held_equations()


class PIObserver(_LoadEstimator):
    """PI observer of unknown loads, ``w_hat' = L_I*(s - s_hat)`` (module docstring; [R]).

    Parameters
    ----------
    model : AffineModel
        The design model (the law's), whose states include the load states.
    channels : dict of str to str
        ``{load state: measured state}`` or ``{load state: model output}`` (output channel, as
        :class:`DisturbanceObserver`).
    omega : float or dict
        Double pole ``-omega`` [1/s] > 0 of each balance channel's error (single pole of an output
        channel), default 200. The copy of a balance channel stays stable while ``a(x) = dF_s/ds``
        along the run stays below ``L_P = 2*omega + a_0``: on the transmission's servo channel
        (chamber pressure) ``a_0 = 0`` at the design point and ``a(x)`` reaches ~200 1/s on a
        demand step (the design edge running backwards), so ``omega`` >= 300 takes that channel
        (``tests/test_control_disturbance.py``).
    w0 : dict, optional
        Start of the estimates (default the model's start values).
    hold : dict, optional
        Further load states held at the given values (as :class:`DisturbanceObserver`).

    Other Parameters
    ----------------
    L_P_<load> [1/s], L_I_<load> [load unit/(state unit*s)]: the injection gains.
    """

    def __init__(self, model: Any, *, channels: dict[str, str], omega: Any = 200.0,
                 w0: dict[str, float] | None = None, hold: dict[str, float] | None = None, **kwargs: Any) -> None:
        self._setup(model, channels, "PIObserver", hold)
        if self.output_channels and model.implicit.nz:
            raise ModelError(f"PIObserver: output channels {list(self.output_channels.values())} need a model "
                             f"without torn algebraic loops (tear variables {', '.join(model.system.algebraics)}): "
                             f"the output is compared at the measured states, the balances at the copies; use "
                             f"the DisturbanceObserver")
        om = _per_load(omega, self.loads, "PIObserver omega")
        self._lp, self._li, self._sh, self._wh = {}, {}, {}, {}
        for w in self.loads:
            s = self.channels[w]
            kw = model.states.index(w)
            if w in self.output_channels:
                # static output: only the integral injection, first-order error pole -omega
                self._li[w] = self._declare("L_I_" + mangle(w), Parameter(om[w] / self._beta[w], "1",
                                                                          description=f"integral gain of {w}"))
            else:
                ks = model.states.index(s)
                self._lp[w] = self._declare("L_P_" + mangle(w), Parameter(2.0 * om[w] + self._a[w], "1/s",
                                                                          description=f"proportional gain of {w}"))
                self._li[w] = self._declare("L_I_" + mangle(w), Parameter(om[w] ** 2 / self._beta[w], "1",
                                                                          description=f"integral gain of {w}"))
                self._sh[w] = self._declare("s_hat_" + mangle(w), Variable(
                    float(model.x0[ks]), nominal=float(max(model.x_nominal[ks], 1e-12)),
                    description=f"estimate of {s}"))
            self._wh[w] = self._declare("w_hat_" + mangle(w), Variable(
                float((w0 or {}).get(w, model.x0[kw])), nominal=float(max(model.x_nominal[kw], 1e-12)),
                description=f"estimate of {w}"))
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        m = self.model_law
        w_hat = {w: self.sym(self._wh[w]) for w in self.loads}
        s_hat = {self.channels[w]: self.sym(self._sh[w]) for w in self.loads if w not in self.output_channels}
        F, H, loops = self._model_rates(w_hat, override=s_hat)
        eqs = list(loops)
        for w in self.loads:
            s = self.channels[w]
            if w in self.output_channels:
                # y_hat = h(x_hat, w_hat): the model output at the observer's state copies
                err = self._measurement(s) - H[m.outputs.index(s)]
                eqs.append(Eq(der(w_hat[w]), self.sym(self._li[w]) * err))
            else:
                err = self._measurement(s) - s_hat[s]
                eqs.append(Eq(der(s_hat[s]), F[m.states.index(s)] + self.sym(self._lp[w]) * err))
                eqs.append(Eq(der(w_hat[w]), self.sym(self._li[w]) * err))
            eqs.append(Eq(self.sig(self._out[w]), w_hat[w]))
        return eqs + self._held_equations()


class NominalDisturbance(_LoadEstimator):
    """No estimation: the loads are held at their nominal values ``w0`` (default the model's start
    values), so a law fed by this block tracks with the steady error a load change leaves.

    Parameters
    ----------
    model : AffineModel
    channels : dict of str to str
        ``{load state: measured state}`` (the measured state is not used).
    w0 : dict, optional
        Nominal loads (tunable parameters ``w0_<load>``).
    """

    def __init__(self, model: Any, *, channels: dict[str, str], w0: dict[str, float] | None = None,
                 **kwargs: Any) -> None:
        self._setup(model, channels, "NominalDisturbance")
        self._w0 = {w: self._declare("w0_" + mangle(w), Parameter(
            float((w0 or {}).get(w, model.x0[model.states.index(w)])), "1", description=f"nominal {w}"))
            for w in self.loads}
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        return [Eq(self.sig(self._out[w]), self.sym(self._w0[w])) for w in self.loads]


def _per_load(value: Any, loads: list[str], what: str) -> dict[str, float]:
    vals = dict(value) if isinstance(value, dict) else {w: value for w in loads}
    out = {}
    for w in loads:
        if w not in vals:
            raise ParameterError(f"{what}: no value for load '{w}'")
        v = float(vals[w])
        if not (np.isfinite(v) and v > 0):
            raise ParameterError(f"{what}: must be finite and > 0 for '{w}', got {vals[w]!r}")
        out[w] = v
    return out
