"""State, time and step events of Model Exchange FMU components, for the scipy solvers.

A :class:`~hydronet.fmu.FMUComponent` whose FMU declares event indicators (and was made with
``event_indicators="handle"``, the default) needs the integrator to stop where an indicator changes
sign, put the FMU into event mode and restart from the states the FMU returns. hydronet's scipy
solvers (``bdf``, ``radau``, ``lsoda``) do this here; CasADi's ``cvodes`` and ``idas`` have no root
finding in hydronet (their runs are segmented at time breakpoints only) and are refused by
:func:`check_solver`.

The integration loop (design [R] from the FMI 2.0 / 3.0 standards' Model Exchange calling sequence,
section "Model Exchange: state machine"; no reference implementation used):

* The scipy stepper (``scipy.integrate.BDF`` / ``Radau`` / ``LSODA``) is driven one step at a time.
  After each accepted step the FMU indicators ``z_j(t, x_f, u_f)`` (``fmi2GetEventIndicators``,
  ``fmi3GetEventIndicators``) and the user's :class:`~hydronet.solvers.simulate.Event` functions
  are evaluated; an indicator crossed when ``z_j > 0`` differs at the two ends of the step (the
  FMI definition: the domain changes between ``z > 0`` and ``z <= 0``).
* The crossing is located by bisection on the step's dense output to ``4 eps |t|`` and the event
  time is the bracket's end **after** the crossing, so the FMU sees its indicator on the new side.
* At the event: set time, states and inputs; ``enterEventMode``; ``newDiscreteStates`` (FMI 3:
  ``updateDiscreteStates``) until no new discrete states are needed; ``enterContinuousTimeMode``;
  when ``valuesOfContinuousStatesChanged`` the states are read back into the circuit's state
  vector; the stepper is restarted from there (new step-size selection, as after any restart).
* Time events: ``nextEventTime`` (from the initialization and from every event iteration) ends
  the current integration piece exactly there; the FMU gets its event at that time.
* Step events: ``fmi2CompletedIntegratorStep`` / ``fmi3CompletedIntegratorStep`` after every
  accepted step (unless the FMU declares ``completedIntegratorStepNotNeeded``); an ``enterEventMode``
  request is an event at the end of that step, a ``terminateSimulation`` ends the run there.
* Recorded values: the tear variables (the FMUs' derivatives and outputs among them) are computed
  at each output point while the run is there, so the Result's FMU outputs are those of the FMU's
  discrete state at that time.
* A run ended by the FMU (``terminateSimulation``) returns the values up to there, like a terminal
  :class:`~hydronet.solvers.simulate.Event`; ``Result.events`` lists ``<comp>.terminate``.

Every crossing is listed in ``Result.events`` as ``("<comp>.event_indicator[j]", t)`` (0-based
``j``; several indicators crossing in one step are all listed at the event time).
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["EVENT_SOLVERS", "handled_components", "check_solver", "FMUEventDriver"]

#: the solvers of hydronet.simulate that handle FMU state events
EVENT_SOLVERS = ("bdf", "radau", "lsoda")
#: at most this many events in a row without the time advancing by more than 1e-12 s (relative)
MAX_CHATTER = 100


def handled_components(system: Any) -> dict[str, Any]:
    """The FMU components of ``system`` whose event indicators are handled (path -> component)."""
    comps = getattr(system, "external", None) or {}
    return {path: c for path, c in sorted(comps.items()) if getattr(c, "handles_events", False)}


def check_solver(system: Any, solver: str) -> None:
    """Refuse a solver that cannot handle the state events of the system's FMU components.

    Raises
    ------
    UnsupportedFeatureError
        ``solver`` is not one of :data:`EVENT_SOLVERS` and an FMU component has event indicators
        that are to be handled; the message names the components and the fixes.
    """
    comps = handled_components(system)
    if not comps or solver in EVENT_SOLVERS:
        return
    from .errors import UnsupportedFeatureError
    names = ", ".join(f"{p} ({c.n_indicators} event indicator(s))" for p, c in comps.items())
    raise UnsupportedFeatureError(
        f"{system.name}: solver '{solver}' cannot handle the state events of the Model Exchange FMU "
        f"component(s) {names}: it has no zero-crossing location in hydronet. Use solver="
        f"{' / '.join(repr(s) for s in EVENT_SOLVERS)}, or make the component with "
        "FMUComponent(..., event_indicators='ignore') if the FMU is continuous across its indicators")


class _Crossing:
    """What happened in one accepted step: the event time, the state there and the hits."""

    def __init__(self, t: float, xs: np.ndarray, fmu: list[int], user: list[int]) -> None:
        self.t, self.xs, self.fmu, self.user = t, xs, fmu, user


class FMUEventDriver:
    """Integrates one segment of a scipy run with the FMU components' events (see the module doc).

    Parameters
    ----------
    backend : ScipyBackend
        Supplies the right-hand side and Jacobian (with the work budget), tolerances, ``max_step``,
        the user's events and where found events and statistics go.
    """

    def __init__(self, backend: Any) -> None:
        prob = backend.prob
        s = prob.system
        self.backend, self.prob = backend, prob
        self.comps = []      # (path, component, runtime, [(state index, sign)], input slice)
        offset = 0
        for path, comp in handled_components(s).items():
            states = [s.state_of(f"{path}.{st.variable}") for st in comp.fmu_states]
            n_in = len(comp.input_ports())
            self.comps.append((path, comp, comp._runtime, states, slice(offset, offset + n_in)))
            offset += n_in
        self._inputs = self._input_function(offset)
        self._last: tuple | None = None     # (point, FMU arguments) of the last _fmu_args call
        self._tears = None                  # FastCall of the tear variables (built when first needed)
        self._w = self._u = None
        self._begun = False
        self.n_events = 0

    # -- the FMU inputs u_f(t, xs) of every handled component ---------------------------------
    def _tear_expressions(self) -> tuple:
        """Symbols ``(t, xs, w, u)`` and the scaled tear variables ``zs`` (the FMUs' ``w`` among
        them) as the right-hand side computes them."""
        prob, s = self.prob, self.prob.system
        h = prob.hoisted()
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        w, u = ca.MX.sym("w", h.sym[3].numel()), ca.MX.sym("u", len(s.inputs))
        tears = prob.fmu_tears()
        if tears is not None:
            zs = tears(t, xs, w, u)
        else:        # a feed-through loop through the FMU: the same Newton as the right-hand side
            zs = prob.tear_rootfinder_hoisted()(ca.DM(s.z_guess()) / ca.DM(prob.zn), ca.vertcat(t, xs, w, u))
        return (t, xs, w, u), zs

    def _input_function(self, n_inputs: int):
        """FastCall of ``(t, xs, w, u) -> [u_f of each component]`` (None when there are none)."""
        if not n_inputs:
            return None
        from ..solvers.problem import FastCall
        s = self.prob.system
        (t, xs, w, u), zs = self._tear_expressions()
        y = self.prob.hoisted().out(t, xs, zs, w, u)
        rows = [s.output_index(f"{path}.{name}") for path, comp, *_ in self.comps for name in comp.input_ports()]
        return FastCall(ca.Function("fmu_event_inputs", [t, xs, w, u], [ca.vertcat(*[y[r] for r in rows])]))

    def _record(self, t: float, xs: np.ndarray) -> np.ndarray:
        """Scaled tear variables at an output point, computed while the FMUs are in the discrete
        state of that time: the recorded FMU outputs are those at ``t``, not those after the last
        event of the run (the Result evaluates its outputs from them)."""
        if self._tears is None:
            from ..solvers.problem import FastCall
            args, zs = self._tear_expressions()
            self._tears = FastCall(ca.Function("fmu_event_tears", list(args), [zs]))
            self._tears.set(2, self._w)
            self._tears.set(3, self._u)
        return self._tears(t, xs)[0].copy()

    def _fmu_args(self, t: float, xs: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(x_f, u_f)`` of each handled component at ``(t, xs)`` (physical units).

        The last point is kept: after an accepted step the indicators and ``completedIntegratorStep``
        need the same inputs (one evaluation of the circuit, and of the FMUs, instead of two)."""
        key = (float(t), np.asarray(xs, dtype=float).tobytes())
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        uf_all = self._inputs(t, xs)[0].copy() if self._inputs is not None else np.zeros(0)
        xn = self.prob.xn
        out = []
        for _, _, _, states, sl in self.comps:
            xf = np.array([sign * xs[i] * xn[i] for i, sign in states], dtype=float)
            out.append((xf, uf_all[sl]))
        self._last = (key, out)
        return out

    # -- event functions ---------------------------------------------------------------------
    def _g(self, t: float, xs: np.ndarray) -> np.ndarray:
        """All event functions at ``(t, xs)``: the FMU indicators, then the user's events."""
        parts = [rt.indicators(t, xf, uf) for (_, _, rt, _, _), (xf, uf) in zip(self.comps, self._fmu_args(t, xs))]
        b = self.backend
        if b.events:
            y = b._y(t, xs)[0]
            parts.append(np.array([y[b.prob.system.output_index(ev.path)] - ev.threshold for ev in b.events]))
        return np.concatenate(parts) if parts else np.zeros(0)

    def _crossed(self, g0: np.ndarray, g1: np.ndarray) -> np.ndarray:
        """Indices of the event functions that changed domain (``g > 0``) with an allowed direction."""
        n_f = self._n_fmu
        hit = (g0 > 0) != (g1 > 0)
        for k, ev in enumerate(self.backend.events):
            if ev.direction > 0 and not g1[n_f + k] > 0:
                hit[n_f + k] = False
            elif ev.direction < 0 and g1[n_f + k] > 0:
                hit[n_f + k] = False
        return np.flatnonzero(hit)

    def _locate(self, idx: int, g0: np.ndarray, t0: float, t1: float, dense) -> float:
        """The time just after event function ``idx`` changes domain in ``[t0, t1]`` (bisection)."""
        side = g0[idx] > 0
        a, b = t0, t1
        tol = 4 * np.finfo(float).eps * max(1.0, abs(t1))
        for _ in range(200):
            if b - a <= tol:
                break
            mid = a + 0.5 * (b - a)
            if (self._g(mid, dense(mid))[idx] > 0) == side:
                a = mid
            else:
                b = mid
        return b

    def _step_crossing(self, g0, g1, t0, t1, dense) -> _Crossing | None:
        hits = self._crossed(g0, g1)
        if not len(hits):
            return None
        times = {int(i): self._locate(int(i), g0, t0, t1, dense) for i in hits}
        n_f = self._n_fmu
        fmu_t = [times[i] for i in times if i < n_f]
        t_e = min(fmu_t) if fmu_t else max(times.values())
        user = sorted((i - n_f for i in times if i >= n_f and times[i] <= t_e), key=lambda k: times[k + n_f])
        # user events are listed at their own times; FMU indicators at the FMU's event time
        for k in user:
            ev = self.backend.events[k]
            self.backend.found.append((ev.path, times[k + n_f]))
            if ev.terminal:
                t_stop = times[k + n_f]
                return _Crossing(t_stop, dense(t_stop), [], [k])
        fmu = [i for i in times if i < n_f and times[i] <= t_e + 4 * np.finfo(float).eps * max(1.0, abs(t_e))]
        return _Crossing(t_e, dense(t_e), fmu, user) if fmu else None

    # -- FMU calls ----------------------------------------------------------------------------
    def _begin(self, t0: float) -> None:
        """A fresh FMU initialization per run: its discrete states start from the FMU's starts.
        The component's runtime remembers this driver as its owner (see :meth:`run`)."""
        for _, _, rt, _, _ in self.comps:
            rt.initialize(t0)
            rt.event_owner = self
        self._n_fmu = sum(rt.n_indicators for _, _, rt, _, _ in self.comps)
        self._begun = True

    def _next_time(self, after: float) -> float | None:
        times = [rt.next_time for _, _, rt, _, _ in self.comps if rt.next_time is not None and rt.next_time > after]
        return min(times) if times else None

    def _due_at(self, t: float) -> list[str]:
        """``<comp>.time_event`` of the components whose announced time event is ``t``."""
        tol = 1e-12 * max(1.0, abs(t))
        return [f"{path}.time_event" for path, _, rt, _, _ in self.comps
                if rt.next_time is not None and abs(rt.next_time - t) <= tol]

    def _event(self, t: float, xs: np.ndarray) -> tuple[np.ndarray, bool]:
        """Event mode of every handled FMU at ``(t, xs)``: the (possibly re-initialized) scaled
        states and whether an FMU asked to terminate."""
        xs = np.array(xs, dtype=float)
        xn = self.prob.xn
        stop = False
        for (path, _, rt, states, _), (xf, uf) in zip(self.comps, self._fmu_args(t, xs)):
            x_new, terminate = rt.event_update(t, xf, uf)
            if terminate:
                self.backend.found.append((f"{path}.terminate", float(t)))
                stop = True
            if x_new is not None:
                for (i, sign), v in zip(states, x_new):
                    xs[i] = sign * v / xn[i]
        self.n_events += 1
        self._last = None     # the FMUs' outputs, hence the circuit's values at their inputs, may have changed
        return xs, stop

    def _terminated(self, t: float) -> None:
        """The ``HydronetWarning`` of a run an FMU ended (``terminateSimulation``) at ``t``."""
        import warnings

        from ..errors import HydronetWarning
        who = [name.rsplit(".", 1)[0] for name, tt in self.backend.found if name.endswith(".terminate") and tt == t]
        warnings.warn(HydronetWarning(
            f"{self.prob.system.name}: the run ended at t = {t:.6g} s: the Model Exchange FMU of "
            f"{', '.join(who) or 'a component'} asked to terminate; the result holds the values up to there "
            "(Result.events lists '<component>.terminate')"), stacklevel=6)

    def _completed(self, t: float, xs: np.ndarray) -> tuple[bool, bool]:
        """``completedIntegratorStep`` of every handled FMU: (event requested, terminate)."""
        enter = stop = False
        for (path, _, rt, _, _), (xf, uf) in zip(self.comps, self._fmu_args(t, xs)):
            e, term = rt.completed_step(t, xf, uf)
            enter |= e
            if term:
                self.backend.found.append((f"{path}.terminate", float(t)))
                stop = True
        return enter, stop

    # -- the segment --------------------------------------------------------------------------
    def run(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, p: np.ndarray,
            u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled states and tear variables at ``t_out`` (fewer rows when the run ended early:
        ``backend.stopped_at``).

        Raises
        ------
        _Failure
            The stepper failed, the work budget was spent, or the FMU events chatter (more than
            :data:`MAX_CHATTER` events without time advancing).
        """
        from .errors import FMUError
        locks = [rt.lock for _, _, rt, _, _ in self.comps]
        for lock in locks:       # one run's segment at a time per FMU instance (threads)
            lock.acquire()
        try:
            if not self._begun:
                self._begin(ta)
            for path, _, rt, _, _ in self.comps:
                if getattr(rt, "event_owner", None) is not self:
                    raise FMUError(f"{path}: another simulation of a System with this FMU component started while "
                                   "this one ran; with handled events one FMU instance serves one run at a time "
                                   "(make one FMUComponent per concurrent simulation)")
            return self._run(ta, tb, t_out, xs0, p, u)
        finally:
            for lock in reversed(locks):
                lock.release()

    def _run(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, p: np.ndarray,
             u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from scipy.integrate import LSODA

        from ..solvers.casadi_backend import _Failure
        from ..solvers.scipy_backend import _Stop
        b = self.backend
        self._w, self._u = np.array(b._hoisted.w(p), dtype=float).ravel(), np.asarray(u, dtype=float)
        for fc in (self._inputs, self._tears):
            if fc is not None:
                fc.set(2, self._w)
                fc.set(3, self._u)
        self._last = None                   # the inputs u may differ from the last segment's
        cls = LSODA if b.method == "LSODA" else b.method
        kw = {"max_step": b.max_step} if b.max_step else {}
        out = np.empty((len(t_out), len(xs0)))
        z_out = np.empty((len(t_out), self.prob.system.nz))
        k, t, xs = 0, float(ta), np.array(xs0, dtype=float)
        chatter, t_last = 0, -np.inf
        b.stopped = None
        due = [rt.next_time for _, _, rt, _, _ in self.comps if rt.next_time is not None]
        if due and min(due) <= t + 1e-12 * max(1.0, abs(t)):
            # a time event at the start of this segment (the previous one ended exactly there)
            b.found.extend((path, t) for path in self._due_at(t))
            xs, stop = self._event(t, xs)
            if stop:
                b.stopped_at = t
                self._terminated(t)
                return out[:0], z_out[:0]
        while True:
            nxt = self._next_time(t)
            t_stop = nxt if nxt is not None and nxt < tb else tb
            solver = None
            try:
                solver = cls(b._fun, t, xs, t_stop, rtol=b.rtol, atol=b.atol, jac=b._jacobian, **kw)
                g_old = self._g(t, xs)
                hit = None
                while solver.status == "running":
                    message = solver.step()
                    if solver.status == "failed":
                        b._message = f"{cls.__name__}: {message}"
                        raise _Failure(b._message, float(solver.t))
                    dense = solver.dense_output()
                    g_new = self._g(solver.t, solver.y)
                    hit = self._step_crossing(g_old, g_new, solver.t_old, solver.t, dense)
                    t_upto = hit.t if hit is not None else solver.t
                    while k < len(t_out) and t_out[k] <= t_upto:
                        out[k] = dense(t_out[k])
                        z_out[k] = self._record(t_out[k], out[k])
                        k += 1
                    if hit is not None:
                        break
                    enter, stop = self._completed(solver.t, solver.y)
                    if stop:
                        b.stopped_at = float(solver.t)
                        self._terminated(b.stopped_at)
                        return out[:k], z_out[:k]
                    if enter:      # a step event: event mode at the end of this step
                        hit = _Crossing(float(solver.t), solver.y.copy(), [], [])
                        break
                    g_old = g_new
            except _Stop:
                raise _Failure("stopped by the work budget", b.stopped[0], "budget") from None
            finally:
                for name in ("nfev", "njev", "nlu"):
                    b.stats[name] = b.stats.get(name, 0) + float(getattr(solver, name, 0) or 0)
            if hit is not None and hit.user and not hit.fmu:
                b.stopped_at = hit.t            # a terminal user Event
                return out[:k], z_out[:k]
            if hit is not None:
                for i in hit.fmu:
                    b.found.append(self._indicator_name(i, hit.t))
                t, xs = hit.t, hit.xs
            elif t_stop >= tb:
                return out[:k], z_out[:k]
            else:
                t, xs = t_stop, solver.y.copy()     # a time event of an FMU
                b.found.extend((path, t) for path in self._due_at(t))
            xs, stop = self._event(t, xs)
            if stop:
                b.stopped_at = t
                self._terminated(t)
                return out[:k], z_out[:k]
            chatter = chatter + 1 if t - t_last <= 1e-12 * max(1.0, abs(t)) else 0
            t_last = t
            if chatter > MAX_CHATTER:
                names = ", ".join(path for path, *_ in self.comps)
                raise _Failure(f"the FMU event(s) of {names} chatter: more than {MAX_CHATTER} events at "
                               f"t = {t:.9g} s without time advancing", t)
            if t >= tb:
                # an event exactly at the segment end: the values at tb (and the next segment's
                # start) are those after it
                if k and t_out[k - 1] >= tb:
                    out[k - 1] = xs
                    z_out[k - 1] = self._record(tb, xs)
                return out[:k], z_out[:k]

    def _indicator_name(self, i: int, t: float) -> tuple[str, float]:
        for path, _, rt, _, _ in self.comps:
            if i < rt.n_indicators:
                return (f"{path}.event_indicator[{i}]", float(t))
            i -= rt.n_indicators
        raise IndexError(i)
