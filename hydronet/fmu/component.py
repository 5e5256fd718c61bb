"""``FMUComponent``: a Model Exchange FMU (FMI 2.0 or 3.0) inside a circuit's DAE.

The FMU's continuous states become states of the circuit and are integrated by the circuit's own
(stiff) solver together with everything else: no communication step, no hold (compare
:class:`~hydronet.fmu.FMUBlock`, which co-simulates a Co-Simulation FMU).

How it enters the equations (design, [R] reconstructed from the FMI 2.0/3.0 standards' Model
Exchange interface; no reference model):

* The circuit is compiled into CasADi **SX** expressions, in which an external function cannot be
  called. The component therefore declares, per FMU state ``x_k``, the equation
  ``der(x_k) = fmu_der_k`` and, per FMU output ``y_j``, ``y_j = fmu_out_j``, where ``fmu_der_k`` and
  ``fmu_out_j`` are hidden ``RealInput`` ports left unconnected (so they are external inputs of the
  flattened system, the way :mod:`hydronet.core.sampled` introduces its held inputs).
* After the structural pipeline, :func:`hydronet.fmu.embed.embed_external` turns those hidden inputs
  into algebraic unknowns ``w = [xdot_f; y_f]`` of the DAE with the residual

      ``(w - F(t, x_f, u_f)) / w_nominal = 0``,

  where ``F`` is a :class:`casadi.Callback` calling the FMU (``setTime``, ``setContinuousStates``,
  set inputs; ``getDerivatives`` / ``getContinuousStateDerivatives`` and the outputs), ``x_f`` the
  FMU's states in the circuit's state vector and ``u_f`` the circuit's values at the component's
  input ports (functions of ``t, x, z, p`` and ``w``). The system's functions become CasADi **MX**
  functions of the ordinary ``(t, x, z, p, u)``.
* The solvers' right-hand side (:meth:`hydronet.solvers.problem.ScaledProblem.fmu_tears`,
  :func:`hydronet.fmu.embed.explicit_unknowns`) evaluates ``F`` directly when no FMU input depends
  on a tear variable (one FMU call per right-hand side), in two passes when the inputs depend on
  ``w`` only through outputs the FMU's ``ModelStructure`` declares free of direct feed-through (two
  calls), and otherwise solves the residual by Newton with the circuit's own torn loops: a direct
  feed-through loop (an FMU output feeding back to one of its inputs without a state in between)
  is solved correctly, only more slowly.
* The Jacobian of ``F`` with respect to ``(t, x_f, u_f)`` comes from the FMU's directional
  derivatives (``fmi2GetDirectionalDerivative`` / ``fmi3GetDirectionalDerivative``, one call per
  state and Real input) when the FMU declares ``providesDirectionalDerivative(s)``; otherwise, and
  for the time column always, from **forward finite differences** inside the callback (step
  ``sqrt(eps) * max(|v|, nominal)``), which limits the Jacobian to about 8 digits.

Limitations (refused, not silently wrong, unless said otherwise):

* Events (:mod:`hydronet.fmu.state_events`). With ``event_indicators="handle"`` (default) the
  FMU's event indicators are root functions of the scipy solvers ``bdf``, ``radau``, ``lsoda``:
  each zero crossing is located (bisection on the step's dense output), the FMU goes through event
  mode (FMI 2: ``enterEventMode``, ``newDiscreteStates`` until no new discrete states are needed,
  ``enterContinuousTimeMode``; FMI 3: ``updateDiscreteStates``), states it re-initializes
  (``valuesOfContinuousStatesChanged``) are read back and the integration restarts from them. Time
  events (``nextEventTime``) end an integration piece exactly there; ``completedIntegratorStep`` is
  called after every accepted step (an event or termination it requests is honoured at the end of
  that step). ``cvodes`` and ``idas`` have no zero-crossing location in hydronet and refuse such a
  System naming the component. ``event_indicators="ignore"`` is the explicit opt-out: the
  indicators are never evaluated and no event mode is entered (right only when the FMU's equations
  are continuous across them, as in hydronet's own exports, whose indicators mark kinks of smooth
  kernels), and every solver that takes FMUs works; ``"refuse"`` refuses such an FMU when made.
* With events handled, the FMU is initialized again at the start of every run, its discrete state
  advances with the run, and one instance serves one run at a time (segments of concurrent runs
  are serialized by the component's lock; a run whose FMU another run re-initialized in between
  stops with ``FMUError`` instead of continuing from a foreign state). The FMU's outputs (and
  everything computed from them) are recorded at each output point during the run, with the FMU in
  the discrete state of that time. ``nominalsOfContinuousStatesChanged`` is ignored (the circuit's
  state scaling is fixed). An indicator that crosses zero and back within one solver step is not
  seen (limit the step with ``max_step``).
* FMU parameters are fixed when the component is made (``parameters=``); they are not hydronet
  parameters and ``simulate(params=...)`` cannot change them.
* Solvers: ``cvodes`` (default), ``bdf``, ``radau`` and ``lsoda`` (only the last three when
  events are handled, see above). ``idas``, ``init="steady"``,
  linearization and the other symbolic analyses need SX expressions of the whole DAE and are refused
  naming the component; so are pickling the System and exporting it as an FMU.
* Threads: one FMU instance per component; every evaluation holds the component's lock, so
  several threads simulating Systems that contain the same component are safe but serialized. Two
  components (``FMUComponent(path)`` twice) have two instances and run in parallel.

Example::

    fmu = circuit.add("plant", FMUComponent("plant.fmu", parameters={"ori.A": 3e-6}))
    circuit.connect(source.y, fmu.src_u)
    circuit.connect(fmu.vol_port_p, sensor.u)
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from os import PathLike
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np
from ctypes import POINTER as ctypes_pointer

from ..core import Component, Eq, RealInput, RealOutput, Variable, der
from ..errors import ParameterError
from .block import FMUBlock, FMUInstance, _port_name, _unit
from .errors import FMUError, UnsupportedFeatureError

__all__ = ["FMUComponent", "FMUState", "EVENT_POLICIES"]

#: prefixes of the hidden inputs the embedding replaces by algebraic unknowns
DER_PREFIX = "fmu_der_"
OUT_PREFIX = "fmu_out_"
STATE_PREFIX = "x_"
EVENT_POLICIES = ("handle", "ignore", "refuse")


@dataclass(frozen=True)
class FMUState:
    """One continuous state of the FMU.

    Attributes
    ----------
    fmu_name : str
        Name of the state variable in the FMU.
    variable : str
        Name of the component's ``Variable`` holding it (``x_`` + the port-style name).
    derivative : str
        Name of the FMU variable of its derivative.
    value_reference, derivative_reference : int
        FMU value references of the state and of its derivative.
    unit : str
    start : float
        Its value after the FMU's initialization at t = 0 (with ``start=`` / ``parameters=`` set).
    nominal : float
        Nominal value (FMU ``nominal``, else its declared type's, else ``max(|start|, 1)``), > 0.
    """

    fmu_name: str
    variable: str
    derivative: str
    value_reference: int
    derivative_reference: int
    unit: str
    start: float
    nominal: float


def _nominal(v: Any, value: float) -> float:
    raw = getattr(v, "nominal", None)
    if raw is None and getattr(v, "declaredType", None) is not None:
        raw = getattr(v.declaredType, "nominal", None)
    try:
        nom = abs(float(raw)) if raw is not None else 0.0
    except (TypeError, ValueError):
        nom = 0.0
    return nom if nom > 0 and math.isfinite(nom) else max(abs(value), 1.0) if math.isfinite(value) else 1.0


class _Runtime(FMUInstance):
    """The FMU instance of one component and its evaluation ``F(t, x_f, u_f) -> [xdot_f; y_f]``.

    Initialized once (at construction, to read the start values); evaluations set time, states and
    inputs and read derivatives and outputs. Every call holds ``lock``.
    """

    def __init__(self, block: FMUBlock, states: list[tuple[Any, Any]], provides_dd: bool, label: str) -> None:
        self._init_instance(block)
        self.label = label
        self.lock = threading.RLock()
        self.nx = len(states)
        self.state_vrs = [int(s.valueReference) for s, _ in states]
        self.der_vrs = [int(d.valueReference) for _, d in states]
        real = ("Real", "Float64", "Float32")
        self.real_in = [k for k, p in enumerate(block.inputs) if p.type in real]
        self.real_out = [k for k, p in enumerate(block.outputs) if p.type in real]
        self.provides_dd = provides_dd
        self.n_eval = 0
        self.n_jac = 0
        #: event indicators of the FMU, and whether it declares completedIntegratorStepNotNeeded
        self.n_indicators = 0
        self.completed_not_needed = True
        self.n_events = 0
        self.next_time: float | None = None      # the time event the FMU announced last
        self._x = np.zeros(self.nx)
        self._dx = np.zeros(self.nx)
        # every input and output Real (Float64): set and get them through ctypes arrays made once
        # (fmpy's setReal/getReal build them per call; this is the hot path of every evaluation)
        self._fast = all(p.type in ("Real", "Float64") for p in block.inputs + block.outputs)
        from ctypes import c_double, c_uint32
        self._vr_in = (c_uint32 * len(self._inputs))(*[vr for _, vr, _ in self._inputs])
        self._vr_out = (c_uint32 * len(self._outputs))(*[vr for _, vr, _ in self._outputs])
        self._u_buf = np.zeros(len(self._inputs))
        self._y_buf = np.zeros(len(self._outputs))
        self._ptr = lambda a: a.ctypes.data_as(ctypes_pointer(c_double))

    def _where(self) -> str:
        return f"{self.label} ({self.block.path.name})"

    # -- life cycle ----------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0) -> None:
        """Instantiate, set parameters and starts, initialize at ``t0``, enter continuous-time mode."""
        with self.lock:
            self.end()
            self._instantiate("ModelExchange", self.label)
            try:
                self._set_start_values()
                if self._fmi3:
                    self._fmu.enterInitializationMode(startTime=t0)
                    self._fmu.exitInitializationMode()
                    update = self._fmu.updateDiscreteStates
                else:
                    self._fmu.setupExperiment(startTime=t0)
                    self._fmu.enterInitializationMode()
                    self._fmu.exitInitializationMode()
                    update = self._fmu.newDiscreteStates
                self._initialized = True
                self.next_time = None
                for _ in range(100):          # the event iteration after initialization
                    info = update()
                    needed, terminate = info[:2]
                    if terminate:
                        raise FMUError(f"{self._where()}: the FMU asked to terminate during its initialization")
                    self.next_time = float(info[5]) if info[4] else None     # a time event announced
                    if not needed:
                        break
                self._fmu.enterContinuousTimeMode()
            except Exception as exc:
                err = exc if isinstance(exc, FMUError) else self._fail("initialization", exc, t0)
                self.end()
                raise err from None

    def states(self) -> np.ndarray:
        """The FMU's continuous states now."""
        from ctypes import POINTER, c_double
        with self.lock:
            x = np.zeros(self.nx)
            if self.nx:
                self._fmu.getContinuousStates(x.ctypes.data_as(POINTER(c_double)), self.nx)
            return x

    # -- events (used by hydronet.fmu.state_events) ---------------------------------------------
    def indicators(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The FMU's event indicators at ``(t, x_f, u_f)`` (a new array of ``n_indicators``)."""
        z = np.zeros(self.n_indicators)
        if not self.n_indicators:
            return z
        with self.lock:
            self._ready()
            try:
                self._load(t, x, u)
                self._fmu.getEventIndicators(self._ptr(z), self.n_indicators)
            except Exception as exc:
                raise self._fail("getEventIndicators", exc, t) from None
        return z

    def event_update(self, t: float, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray | None, bool]:
        """Event mode at ``(t, x_f, u_f)``: enterEventMode, the discrete-state iteration,
        enterContinuousTimeMode. Returns the new states when the FMU changed them (else None) and
        whether it asked to terminate; ``next_time`` is set to the announced time event (or None)."""
        with self.lock:
            self._ready()
            update = self._fmu.updateDiscreteStates if self._fmi3 else self._fmu.newDiscreteStates
            changed = terminate = False
            try:
                self._load(t, x, u)
                self._fmu.enterEventMode()
                for _ in range(100):
                    needed, terminate, _, values_changed, time_defined, next_time = update()[:6]
                    changed = changed or bool(values_changed)
                    self.next_time = float(next_time) if time_defined else None
                    if terminate or not needed:
                        break
                else:
                    raise FMUError("the discrete-state iteration did not converge in 100 iterations")
                # also after a request to terminate: the recorded outputs are evaluated afterwards,
                # which needs continuous-time mode (setContinuousStates)
                self._fmu.enterContinuousTimeMode()
                if terminate:
                    return None, True
            except Exception as exc:
                raise self._fail("the event iteration (event mode)", exc, t) from None
            self.n_events += 1
            return (self.states() if changed else None), False

    def completed_step(self, t: float, x: np.ndarray, u: np.ndarray) -> tuple[bool, bool]:
        """``completedIntegratorStep`` at the accepted point ``(t, x_f, u_f)``: (enter event mode,
        terminate); (False, False) without a call when the FMU declares it not needed."""
        if self.completed_not_needed:
            return False, False
        with self.lock:
            self._ready()
            try:
                self._load(t, x, u)
                enter, terminate = self._fmu.completedIntegratorStep(True)
            except Exception as exc:
                raise self._fail("completedIntegratorStep", exc, t) from None
        return bool(enter), bool(terminate)

    def outputs_now(self) -> list[float]:
        with self.lock:
            return self._get(self._outputs)

    def _ready(self) -> None:
        if self._fmu is None:
            self.initialize(0.0)

    # -- evaluation ----------------------------------------------------------------------------
    def _prepare_calls(self) -> None:
        """The FMI calls of an evaluation as (raw C function, arguments) with the buffers bound once.

        The raw functions of the loaded library (fmpy's ``_functions``) skip fmpy's per-call
        wrapper and its ctypes array construction; the status is checked in :meth:`_call`."""
        fns, inst, v3 = self._fmu._functions, self._fmu.component, self._fmi3
        nx, nu, ny = self.nx, len(self._inputs), len(self._outputs)
        x_p, dx_p = self._ptr(self._x), self._ptr(self._dx)
        u_p, y_p = self._ptr(self._u_buf), self._ptr(self._y_buf)
        self._c_time = fns["fmi3SetTime" if v3 else "fmi2SetTime"]
        load, read = [], []
        if nx:
            load.append(("setContinuousStates", fns["fmi3SetContinuousStates" if v3 else "fmi2SetContinuousStates"],
                         (inst, x_p, nx)))
            read.append(("getDerivatives", fns["fmi3GetContinuousStateDerivatives" if v3 else "fmi2GetDerivatives"],
                         (inst, dx_p, nx)))
        if nu and self._fast:
            load.append(("setReal", fns["fmi3SetFloat64" if v3 else "fmi2SetReal"],
                         (inst, self._vr_in, nu, u_p, nu) if v3 else (inst, self._vr_in, nu, u_p)))
        if ny and self._fast:
            read.append(("getReal", fns["fmi3GetFloat64" if v3 else "fmi2GetReal"],
                         (inst, self._vr_out, ny, y_p, ny) if v3 else (inst, self._vr_out, ny, y_p)))
        self._c_load, self._c_read, self._c_inst = load, read, inst
        self._c_for = self._fmu

    def _call(self, name: str, fn: Any, args: tuple) -> None:
        status = fn(*args)
        if status > 1:       # fmiOK = 0, fmiWarning = 1; discard, error, fatal
            raise FMUError(f"fmi {name} returned status {status}")

    def _load(self, t: float, x: np.ndarray, u: np.ndarray) -> None:
        if getattr(self, "_c_for", None) is not self._fmu:
            self._prepare_calls()
        self._call("setTime", self._c_time, (self._c_inst, float(t)))
        self._x[:] = x
        self._u_buf[:] = u
        for name, fn, args in self._c_load:
            self._call(name, fn, args)
        if self._inputs and not self._fast:
            self._set(self._inputs, list(u))

    def _read(self) -> np.ndarray:
        for name, fn, args in self._c_read:
            self._call(name, fn, args)
        if self._outputs and not self._fast:
            self._y_buf[:] = self._get(self._outputs)
        return np.concatenate([self._dx, self._y_buf])

    def evaluate(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``[xdot_f; y_f]`` at ``(t, x_f, u_f)`` (a new array)."""
        with self.lock:
            self._ready()
            try:
                self._load(t, x, u)
                w = self._read()
            except Exception as exc:
                raise self._fail("evaluating the derivatives and outputs", exc, t) from None
            self.n_eval += 1
        if not np.all(np.isfinite(w)):
            raise FMUError(f"{self._where()}: the FMU returned a non-finite derivative or output at t = {t:.6g} s")
        return w

    def jacobian(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray,
                 nominal_x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``dF/dt`` (nw x 1), ``dF/dx_f`` (nw x nx), ``dF/du_f`` (nw x nu) at the point where ``F = w``.

        Directional derivatives of the FMU for the state and Real-input columns when it provides
        them, forward differences otherwise; the time column always by a forward difference.
        Integer and Boolean inputs have zero columns (the FMU sees them rounded).
        """
        nu, nw = len(self._inputs), len(w)
        jt, jx, ju = np.zeros((nw, 1)), np.zeros((nw, self.nx)), np.zeros((nw, nu))
        eps = math.sqrt(np.finfo(float).eps)
        with self.lock:
            self._ready()
            self.n_jac += 1
            h = eps * max(abs(t), 1.0)
            jt[:, 0] = (self.evaluate(t + h, x, u) - w) / h
            if self.provides_dd:
                try:
                    self._load(t, x, u)
                    self._directional(jx, ju)
                    return jt, jx, ju
                except Exception as exc:
                    raise self._fail("fmiGetDirectionalDerivative", exc, t) from None
            for j in range(self.nx):
                xp = np.array(x, dtype=float)
                hj = eps * max(abs(xp[j]), nominal_x[j])
                xp[j] += hj
                jx[:, j] = (self.evaluate(t, xp, u) - w) / hj
            for j in self.real_in:
                up = np.array(u, dtype=float)
                hj = eps * max(abs(up[j]), 1.0)
                up[j] += hj
                ju[:, j] = (self.evaluate(t, x, up) - w) / hj
        # Integer and Boolean outputs are piecewise constant: zero rows (a difference across a jump
        # would be a huge spurious slope)
        discrete = [self.nx + k for k in range(len(self._outputs)) if k not in set(self.real_out)]
        for m in (jt, jx, ju):
            m[discrete, :] = 0.0
        return jt, jx, ju

    def _directional(self, jx: np.ndarray, ju: np.ndarray) -> None:
        """Fill the state and Real-input columns from the FMU's directional derivatives."""
        rows = list(range(self.nx)) + [self.nx + k for k in self.real_out]
        unknowns = self.der_vrs + [self._outputs[k][1] for k in self.real_out]
        knowns = [(jx, j, vr) for j, vr in enumerate(self.state_vrs)]
        knowns += [(ju, j, self._inputs[j][1]) for j in self.real_in]
        if not unknowns:
            return
        for target, col, vr in knowns:
            column = self._fmu.getDirectionalDerivative(unknowns, [vr], [1.0])
            target[rows, col] = column


class _FMUFunction(ca.Callback):
    """``F(t, x_f, u_f) -> w = [xdot_f; y_f]`` of one FMU component, with its Jacobian."""

    def __init__(self, name: str, rt: _Runtime, nominal_x: np.ndarray) -> None:
        ca.Callback.__init__(self)
        self.rt = rt
        self.nx, self.nu = rt.nx, len(rt._inputs)
        self.nw = rt.nx + len(rt._outputs)
        self.nominal_x = np.asarray(nominal_x, dtype=float)
        self._jacs: list[_FMUJacobian] = []
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 3

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("t", "x", "u")[i]

    def get_name_out(self, i: int) -> str:
        return "w"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((1, self.nx, self.nu)[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.nw, 1)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        # raw buffers: no DM conversion per call (see problem.FastCall for the same reason)
        t = memoryview(arg[0]).cast("d")[0]
        x = np.frombuffer(memoryview(arg[1]).cast("B"), dtype=float, count=self.nx) if self.nx else np.zeros(0)
        u = np.frombuffer(memoryview(arg[2]).cast("B"), dtype=float, count=self.nu) if self.nu else np.zeros(0)
        w = self.rt.evaluate(t, x, u)
        if self.nw:
            np.frombuffer(memoryview(res[0]).cast("B"), dtype=float, count=self.nw)[:] = w
        return 0

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        # every Jacobian made is kept alive here: CasADi holds only a reference to the Python
        # object, and it may ask more than once (several integrators, several threads at a time);
        # replacing the previous one would free a callback CasADi still calls
        jac = _FMUJacobian(name, self, opts)
        self._jacs.append(jac)
        return jac


class _FMUJacobian(ca.Callback):
    """Jacobian of :class:`_FMUFunction`: inputs ``(t, x, u, w)``, outputs ``dw/dt, dw/dx, dw/du``."""

    def __init__(self, name: str, f: _FMUFunction, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.f = f
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return 3

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        f = self.f
        return ca.Sparsity.dense((1, f.nx, f.nu, f.nw)[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        f = self.f
        return ca.Sparsity.dense(f.nw, (1, f.nx, f.nu)[i])

    def eval(self, arg):
        t = float(arg[0])
        x = np.asarray(arg[1], dtype=float).ravel()
        u = np.asarray(arg[2], dtype=float).ravel()
        w = np.asarray(arg[3], dtype=float).ravel()
        return [ca.DM(m) for m in self.f.rt.jacobian(t, x, u, w, self.f.nominal_x)]


class FMUComponent(Component):
    """A Model Exchange FMU (FMI 2.0 or 3.0) as a component of a circuit (see the module docstring).

    ``FMUComponent(path, ...)`` reads and checks the FMU with the parsing of :class:`FMUBlock`
    (ports, units from declared types, aliases, start values, min/max checks and its refusals), loads
    and initializes it once at t = 0 to read its states, and returns a component (an instance of a
    subclass made for this FMU) to add with ``circuit.add(name, ...)``. Each call makes a new
    instance with its own FMU instance.

    Parameters
    ----------
    path : str or path-like
        The ``.fmu`` file (or an extracted FMU folder) with a Model Exchange interface.
    parameters : dict of str to float, optional
        FMU parameter values by FMU variable name, set before initialization; fixed for the life of
        the component (not tunable by ``simulate(params=...)``).
    start : dict of str to float, optional
        FMU start values by FMU variable name (see :class:`FMUBlock`). The states' values after the
        FMU's initialization are the start values of the circuit's states ``x_<name>``; a
        ``simulate(start={"<comp>.x_<name>": v})`` overrides them like any state.
    outputs : sequence of str, optional
        FMU outputs that become ports (default every Real, Integer and Boolean output).
    ports : dict of str to str, optional
        Port names for FMU variables (FMU name -> Python identifier); default the FMU name with
        every non-alphanumeric character replaced by ``_``.
    event_indicators : {"handle", "ignore", "refuse"}
        What to do with an FMU that has event indicators (default ``"handle"``): locate their zero
        crossings and run the FMU's event mode there (solvers ``bdf``, ``radau``, ``lsoda``; see
        :mod:`hydronet.fmu.state_events`); ``"ignore"``: never evaluate them (right only when the
        FMU is continuous across them; every solver); ``"refuse"``: raise when the FMU has any.

    Attributes
    ----------
    interface : FMUBlock
        The parsed model description (``inputs``, ``outputs``, ``parameters``, ``start``, ``aliases``,
        ``ignored``).
    fmu_states : list of FMUState
        The FMU's continuous states, in the FMU's order.
    directional_derivatives : bool
        True when the Jacobian comes from the FMU's directional derivatives (else finite differences).
    stats : dict
        ``{"evaluations": ..., "jacobians": ..., "events": ...}``: FMU evaluations, Jacobian
        evaluations and event iterations (event mode entered) so far.
    handles_events : bool
        True when the FMU has event indicators and ``event_indicators="handle"``.
    n_indicators : int
        The FMU's number of event indicators (``numberOfEventIndicators``).

    Raises
    ------
    UnsupportedFeatureError
        The FMU has no Model Exchange interface (use :class:`FMUBlock`), has event indicators
        and ``event_indicators="refuse"``, clocks or arrays (refused by the parsing).
    VariableNameError, ParameterError, NotAnFMUError, PlatformError, FileNotFoundError
        As :class:`FMUBlock`: unknown parameter/start/output/port names, bad values, a file that is
        not an FMU or has no binary for this platform.
    FMUError
        The FMU failed to instantiate or initialize.
    """

    partial = True
    #: marks a component that :func:`hydronet.fmu.embed.embed_external` replaces in the DAE
    embeds_external_function = True

    def __new__(cls, *args: Any, **kwargs: Any) -> "FMUComponent":
        if cls is not FMUComponent:
            return super().__new__(cls)
        return super().__new__(_component_class(*args, **kwargs))

    def __init__(self, path: str | PathLike, parameters: Mapping[str, float] | None = None, *,
                 start: Mapping[str, float] | None = None, outputs: Sequence[str] | None = None,
                 ports: Mapping[str, str] | None = None, event_indicators: str = "handle") -> None:
        super().__init__()
        spec = type(self)._spec
        self.interface: FMUBlock = spec["block"]
        self.fmu_states: list[FMUState] = list(spec["states"])
        self.directional_derivatives: bool = spec["provides_dd"]
        rt = spec.pop("runtime", None)
        if rt is None:
            rt = _Runtime(self.interface, spec["state_vars"], self.directional_derivatives, self.interface.path.name)
            rt.n_indicators = self.n_indicators if spec["handles"] else 0
            rt.completed_not_needed = spec["not_needed"] or not spec["handles"]
        self._runtime: _Runtime = rt
        self._function: _FMUFunction | None = None

    @property
    def stats(self) -> dict:
        return {"evaluations": self._runtime.n_eval, "jacobians": self._runtime.n_jac,
                "events": self._runtime.n_events}

    def input_ports(self) -> list[str]:
        """Port names of the FMU inputs, in the order of ``F``'s input ``u_f``."""
        return [p.port for p in self.interface.inputs]

    def output_ports(self) -> list[str]:
        """Port names of the FMU outputs, in the order of ``y_f``."""
        return [p.port for p in self.interface.outputs]

    def hidden_inputs(self) -> list[str]:
        """Names of the hidden inputs replaced by ``w = [xdot_f; y_f]``, in that order."""
        return ([f"{DER_PREFIX}{k}" for k in range(len(self.fmu_states))]
                + [f"{OUT_PREFIX}{j}" for j in range(len(self.interface.outputs))])

    def no_feedthrough_outputs(self) -> list[int]:
        """Indices (in ``interface.outputs``) of the outputs that the FMU's ``ModelStructure`` declares
        independent of every input (no direct feed-through); an output without declared
        dependencies depends on everything (FMI default)."""
        return list(type(self)._spec["no_feedthrough"])

    def w_nominal(self) -> np.ndarray:
        """Nominal values of ``w``: the state nominals per second for the derivatives, the outputs'
        nominal (else ``max(|start|, 1)``)."""
        outs = type(self)._spec["out_nominal"]
        return np.array([s.nominal for s in self.fmu_states] + list(outs), dtype=float)

    def function(self) -> _FMUFunction:
        """The CasADi callback ``F(t, x_f, u_f) -> [xdot_f; y_f]`` of this component (one per component)."""
        if self._function is None:
            label = "".join(ch if ch.isalnum() else "_" for ch in (self.path or "fmu"))
            self._function = _FMUFunction(f"FMUComponent_{label}", self._runtime,
                                          np.array([s.nominal for s in self.fmu_states]))
            self._runtime.label = self.path or self._runtime.label
        return self._function

    def equations(self):
        eqs = []
        for k, s in enumerate(self.fmu_states):
            eqs.append(Eq(der(getattr(self, s.variable)), getattr(self, f"{DER_PREFIX}{k}")))
        for j, p in enumerate(self.interface.outputs):
            eqs.append(Eq(getattr(self, p.port), getattr(self, f"{OUT_PREFIX}{j}")))
        return eqs

    def end(self) -> None:
        """Terminate and free the FMU instance (it is loaded again at the next evaluation)."""
        with self._runtime.lock:
            self._runtime.end()


def _component_class(path: str | PathLike, parameters: Mapping[str, float] | None = None, *,
                     start: Mapping[str, float] | None = None, outputs: Sequence[str] | None = None,
                     ports: Mapping[str, str] | None = None, event_indicators: str = "handle") -> type:
    """The FMUComponent subclass for one FMU: parse, check, initialize once, declare the ports."""
    import xml.etree.ElementTree as ET

    from .check import read_model_description_xml
    if event_indicators not in EVENT_POLICIES:
        raise ParameterError(f"FMUComponent: event_indicators must be one of {', '.join(EVENT_POLICIES)}, "
                             f"got {event_indicators!r}")
    block = FMUBlock(path, parameters, outputs=outputs, ports=ports, start=start)
    name = block.path.name
    if "ModelExchange" not in block.kinds:
        raise UnsupportedFeatureError(
            f"FMUComponent({name}): the FMU has no Model Exchange interface (it has "
            f"{', '.join(block.kinds) or 'none'}); a Co-Simulation FMU joins a circuit as "
            f"hydronet.fmu.FMUBlock('{name}', step=...).component()")
    md = block._md
    n_ind = int(getattr(md, "numberOfEventIndicators", 0) or 0)
    if n_ind and event_indicators == "refuse":
        raise UnsupportedFeatureError(
            f"FMUComponent({name}): the FMU has {n_ind} event indicator(s) and event_indicators='refuse' was "
            "given. Use event_indicators='handle' (default: state events located by the solvers bdf, radau, "
            "lsoda) or 'ignore' if the FMU's equations are continuous across them (its indicators only mark "
            "kinks)")
    root = ET.fromstring(read_model_description_xml(block.path))
    me = root.find("ModelExchange")
    not_needed = me is not None and me.get("completedIntegratorStepNotNeeded", "false").strip().lower() == "true"
    attr = "providesDirectionalDerivatives" if block.fmi_version.startswith("3") else "providesDirectionalDerivative"
    provides_dd = me is not None and me.get(attr, "false").strip().lower() == "true"
    state_vars = []
    for unknown in md.derivatives:
        dvar = unknown.variable
        svar = dvar.derivative
        if svar is None:
            raise FMUError(f"FMUComponent({name}): derivative '{dvar.name}' names no state variable")
        if getattr(svar, "dimensions", None):
            raise UnsupportedFeatureError(f"FMUComponent({name}): state '{svar.name}' is an array (FMI 3 "
                                          "dimensions); only scalar states are supported")
        state_vars.append((svar, dvar))
    rt = _Runtime(block, state_vars, provides_dd, name)
    handles = bool(n_ind) and event_indicators == "handle"
    rt.n_indicators = n_ind if handles else 0          # "ignore": never evaluated
    rt.completed_not_needed = not_needed or not handles
    rt.initialize(0.0)                        # the states after initialization are the circuit's starts
    x0 = rt.states()
    y0 = rt.outputs_now()
    taken = {p.port for p in block.inputs + block.outputs} | set(dir(FMUComponent))
    states: list[FMUState] = []
    for (svar, dvar), value in zip(state_vars, x0):
        var = STATE_PREFIX + _port_name(svar.name)
        base, k = var, 2
        while var in taken:
            var, k = f"{base}_{k}", k + 1
        taken.add(var)
        states.append(FMUState(svar.name, var, dvar.name, int(svar.valueReference), int(dvar.valueReference),
                               _unit(svar), float(value), _nominal(svar, float(value))))
    for hidden in [f"{DER_PREFIX}{k}" for k in range(len(states))] + [f"{OUT_PREFIX}{j}"
                                                                       for j in range(len(block.outputs))]:
        if hidden in taken:
            raise ParameterError(f"FMUComponent({name}): port name '{hidden}' is reserved; rename it with ports=")
    attrs: dict[str, Any] = {}
    for p in block.inputs:
        attrs[p.port] = RealInput(f"FMU input {p.fmu_name}", unit=p.unit or None)
    for j, p in enumerate(block.outputs):
        attrs[p.port] = RealOutput(f"FMU output {p.fmu_name}", unit=p.unit or None)
        attrs[f"{OUT_PREFIX}{j}"] = RealInput(f"value of {p.fmu_name} (computed by the FMU)", unit=p.unit or None)
    for k, s in enumerate(states):
        attrs[s.variable] = Variable(s.start, nominal=s.nominal, unit=s.unit or "1",
                                     description=f"FMU state {s.fmu_name}")
        dunit = f"{s.unit}/s" if s.unit else None
        attrs[f"{DER_PREFIX}{k}"] = RealInput(f"der({s.fmu_name}) (computed by the FMU)", unit=dunit)
    out_vars = {p.fmu_name: block._vars.get(p.fmu_name) for p in block.outputs}
    input_vrs = {(p.type, p.value_reference) for p in block.inputs}
    deps_of = {}
    for unknown in md.outputs:   # ModelStructure: dependencies None = depends on everything
        v = unknown.variable
        deps_of[(v.type, int(v.valueReference))] = unknown.dependencies
    no_feedthrough = []
    for j, p in enumerate(block.outputs):
        deps = deps_of.get((p.type, p.value_reference))
        if deps is not None and not any((d.type, int(d.valueReference)) in input_vrs for d in deps):
            no_feedthrough.append(j)
    out_nominal = [_nominal(out_vars[p.fmu_name], y) for p, y in zip(block.outputs, y0)]
    ident = "".join(ch if ch.isalnum() else "_" for ch in block.model_name) or "fmu"
    attrs["__doc__"] = (f"Model Exchange FMU {name} (FMI {block.fmi_version}) as a component: inputs "
                        f"{[p.port for p in block.inputs]}, outputs {[p.port for p in block.outputs]}, "
                        f"states {[s.variable for s in states]}.")
    attrs["handles_events"] = handles      # read by hydronet.fmu.state_events
    attrs["n_indicators"] = n_ind
    attrs["_spec"] = {"block": block, "handles": handles, "not_needed": not_needed, "states": states,
                      "state_vars": state_vars, "provides_dd": provides_dd,
                      "runtime": rt, "out_nominal": out_nominal,
                      "no_feedthrough": no_feedthrough}
    return type(f"FMUComponent_{ident}", (FMUComponent,), attrs)

