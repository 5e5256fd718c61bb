"""``System``: a compiled circuit as CasADi functions of (t, x, z, p, u); see docs/system-interface.md.

A ``System`` is a closed value: plain data (paths, nominal values, start data, declarations) plus
CasADi ``Function`` objects. It holds no component or circuit (only co-simulated blocks, which carry
external state), never changes after :func:`hydronet.compile` returns, pickles (CasADi serializes
its functions) and may be used from several threads. Derived functions — integrators, output
maps, Jacobians, steady-state and linearization functions — live in one lazily filled
:class:`SystemCache`, ``system.cache``, shared by simulation, analysis and FMU export.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Hashable

import casadi as ca
import numpy as np

from .core.symbolic_lock import SYMBOLIC_LOCK
from .errors import InitializationError, ParameterError, UnknownPathError
from .util import suggest

__all__ = ["System", "StateStart", "SystemLookup", "SystemCache", "ConstraintSpec"]


@dataclass(frozen=True)
class StateStart:
    """Start data of one state: value, fixedness and the alias members it stands for."""

    path: str
    value: float
    fixed: bool | None
    members: list[str]
    signs: dict[str, float]


class SystemLookup:
    """Sizes and path lookups of a compiled system.

    Needs the attributes ``name``, ``states``, ``algebraics``, ``outputs``, ``_output_index``
    (path -> output row), ``_member_state`` (alias path -> (state index, sign)) and ``_z_start``.
    """

    name: str
    states: list[str]
    algebraics: list[str]
    outputs: list[str]
    _output_index: dict[str, int]
    _member_state: dict[str, tuple[int, float]]
    _z_start: np.ndarray

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def nz(self) -> int:
        """Number of tear variables."""
        return len(self.algebraics)

    def output_index(self, path: str) -> int:
        """Index of ``path`` in ``outputs``; unknown paths raise with close names suggested."""
        try:
            return self._output_index[path]
        except KeyError:
            raise UnknownPathError(f"{self.name}: no variable '{path}'{suggest(path, self.outputs)}") from None

    def state_of(self, path: str) -> tuple[int, float] | None:
        """(state index, sign) when ``path`` is a state or an alias of one, else None."""
        return self._member_state.get(path)

    def z_guess(self, start: dict[str, float] | None = None) -> np.ndarray:
        """First guess of the tear variables (their start values, or ``start`` by path)."""
        z = np.array(self._z_start, dtype=float)
        for path, value in (start or {}).items():
            if path in self.algebraics:
                z[self.algebraics.index(path)] = float(value)
        return z


@dataclass(frozen=True)
class ConstraintSpec:
    """One lowered ``Require`` of a component: row ``index`` of ``System.f_check``.

    ``names`` maps the message's field names (the component's local parameter names, its fluid's as
    ``fluid_<name>``) to parameter paths; ``show`` maps further field names to rows of ``f_show``.
    """

    owner: str
    parameter: str
    message: str
    names: dict[str, str]
    show: dict[str, int] = field(default_factory=dict)

    def text(self, p_values: dict[str, float], shown: np.ndarray) -> str:
        """The refusal message with the values in use."""
        values = {k: float(p_values[path]) for k, path in self.names.items()}
        values.update({k: float(shown[i]) for k, i in self.show.items()})
        try:
            why = self.message.format(**values)
        except (KeyError, IndexError, ValueError):
            why = self.message          # a template naming a value it does not have: say it as written
        return f"{self.owner}.{self.parameter}: {why}"


class SystemCache:
    """Lazily built derived functions of one system, keyed by what they depend on.

    Thread-safe: a key is built once even when several threads ask for it together. Functions
    that keep state between calls — SUNDIALS integrators, Newton rootfinders — must not run in two
    threads at once (CasADi releases the GIL while they run): ask for them with
    ``per_thread=True`` and each thread gets its own, dropped when the thread ends. Not pickled
    (a copy of the system in another process builds its own).
    """

    def __init__(self) -> None:
        self._items: dict[Hashable, Any] = {}
        self._lock = threading.RLock()
        self._local = threading.local()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable, build: Callable[[], Any], *, per_thread: bool = False) -> Any:
        """The cached value of ``key``, built by ``build()`` on first use (in this thread if
        ``per_thread``)."""
        if per_thread:
            items = self._local.__dict__.setdefault("items", {})
            if key not in items:
                self.misses += 1
                with SYMBOLIC_LOCK:
                    items[key] = build()
            else:
                self.hits += 1
            return items[key]
        try:
            value = self._items[key]
            self.hits += 1
            return value
        except KeyError:
            pass
        with SYMBOLIC_LOCK:                 # before the cache's own lock: builders nest across caches
            with self._lock:
                if key not in self._items:
                    self.misses += 1
                    self._items[key] = build()
                return self._items[key]

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        """Drop every derived function (they are rebuilt on demand); per-thread ones of this thread too."""
        with self._lock:
            self._items.clear()
        self._local.__dict__.pop("items", None)


def _frozen_array(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.flags.writeable = False
    return arr


class System(SystemLookup):
    """A compiled circuit. Build with :func:`hydronet.compile`; simulate with :func:`hydronet.simulate`.

    Attributes
    ----------
    states, algebraics, parameters, inputs, outputs : list of str
        Paths of x, z (tear variables), p, u and of every reported variable y.
    f_ode, g_alg, f_out : casadi.Function
        ``(t, x, z, p, u) -> xdot``, ``-> res`` (loop residuals) and ``-> y``.
    f_check, f_show, f_breaks : casadi.Function
        ``p -> ok`` (one row per component constraint, 1 where it holds), ``p -> shown`` (values the
        refusal messages quote) and ``p -> breakpoint times [s]``.
    x_nominal, z_nominal, p_default, u_default : numpy.ndarray
        Read-only.
    cache : SystemCache
        Derived functions, built on first use.
    compile_time : float
        Seconds spent in :func:`hydronet.compile`.
    """

    _FIELDS = ("name", "states", "algebraics", "parameters", "inputs", "outputs", "f_ode", "g_alg", "f_out",
               "f_check", "f_show", "f_breaks", "constraints", "state_starts", "_z_start", "x_nominal",
               "z_nominal", "p_default", "u_default", "units", "descriptions", "declarations", "owners",
               "variables", "closed_ports", "fluid_of", "sampled", "n_equations", "compile_time", "_report",
               "external")

    def _repr_html_(self) -> str:
        from .notebook import system_html
        return system_html(self)

    def __init__(self, *, name: str, states: list[str], algebraics: list[str], parameters: list[str],
                 inputs: list[str], outputs: list[str], f_ode: ca.Function, g_alg: ca.Function,
                 f_out: ca.Function, f_check: ca.Function, f_show: ca.Function, f_breaks: ca.Function,
                 constraints: list[ConstraintSpec], state_starts: list[StateStart], z_start: list[float],
                 x_nominal: list[float], z_nominal: list[float], p_default: list[float],
                 units: dict[str, str], descriptions: dict[str, str], declarations: dict[str, Any],
                 owners: dict[str, str], variables: dict[str, Any], closed_ports: list[str],
                 fluid_of: dict[str, str], sampled: dict[str, Any], n_equations: int, report: str,
                 compile_time: float = 0.0, external: dict[str, Any] | None = None) -> None:
        put = object.__setattr__
        put(self, "name", name)
        put(self, "states", list(states))
        put(self, "algebraics", list(algebraics))
        put(self, "parameters", list(parameters))
        put(self, "inputs", list(inputs))
        put(self, "outputs", list(outputs))
        for k, f in (("f_ode", f_ode), ("g_alg", g_alg), ("f_out", f_out), ("f_check", f_check),
                     ("f_show", f_show), ("f_breaks", f_breaks)):
            put(self, k, f)
        put(self, "constraints", list(constraints))
        put(self, "state_starts", list(state_starts))
        put(self, "_z_start", _frozen_array(z_start))
        put(self, "x_nominal", _frozen_array(x_nominal))
        put(self, "z_nominal", _frozen_array(z_nominal))
        put(self, "p_default", _frozen_array(p_default))
        put(self, "u_default", _frozen_array(np.zeros(len(inputs))))
        for k, v in (("units", units), ("descriptions", descriptions), ("declarations", declarations),
                     ("owners", owners), ("variables", variables), ("fluid_of", fluid_of), ("sampled", sampled),
                     ("external", external or {})):
            put(self, k, dict(v))
        put(self, "closed_ports", list(closed_ports))
        put(self, "n_equations", int(n_equations))
        put(self, "compile_time", float(compile_time))
        put(self, "_report", report)
        self._init_derived()

    def _init_derived(self) -> None:
        put = object.__setattr__
        put(self, "cache", SystemCache())
        put(self, "_output_index", {p: i for i, p in enumerate(self.outputs)})
        put(self, "_param_index", {p: i for i, p in enumerate(self.parameters)})
        put(self, "_input_index", {p: i for i, p in enumerate(self.inputs)})
        member: dict[str, tuple[int, float]] = {}
        for i, st in enumerate(self.state_starts):
            for m in st.members:
                member[m] = (i, st.signs[m])
        put(self, "_member_state", member)

    # -- a closed value -----------------------------------------------------------------------
    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"a compiled System is immutable (tried to set '{name}'); derived data belongs "
                             "in system.cache, changed values in simulate(params=..., start=...)")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a compiled System is immutable (tried to delete '{name}')")

    def __getstate__(self) -> dict:
        if self.sampled:
            from .errors import ModelError
            raise ModelError(f"{self.name}: a System with co-simulated blocks ({', '.join(self.sampled)}) cannot "
                             "be pickled: the blocks hold live external state; send the circuit builder instead")
        if self.external:       # Model Exchange FMUs (hydronet.fmu.FMUComponent): CasADi callbacks in f_ode
            from .errors import ModelError
            raise ModelError(f"{self.name}: a System with Model Exchange FMU component(s) ({', '.join(self.external)}) "
                             "cannot be pickled: its equations call the loaded FMU through a CasADi callback; send "
                             "the circuit builder instead and compile in the other process")
        return {k: getattr(self, k) for k in self._FIELDS}

    def __setstate__(self, state: dict) -> None:
        object.__setattr__(self, "external", {})      # states pickled before the field existed
        for k, v in state.items():
            object.__setattr__(self, k, v)
        self._init_derived()

    def with_compile_time(self, seconds: float) -> "System":
        """A copy stamped with the compile time (used once, by :func:`hydronet.compile`)."""
        twin = object.__new__(System)
        twin.__setstate__({**{k: getattr(self, k) for k in self._FIELDS}, "compile_time": float(seconds)})
        return twin

    # -- sizes and lookups ------------------------------------------------------------------
    @property
    def real_outputs(self) -> list[str]:
        """Paths of every ``RealOutput`` port of the circuit's components."""
        return sorted(k for k, v in self.variables.items() if v.kind == "output")

    @property
    def sampled_blocks(self) -> list[str]:
        """Paths of components computed outside the symbolic equations: co-simulated blocks
        (``SampledBlock``, whose outputs ``simulate`` holds) and Model Exchange FMU components
        (``FMUComponent``, CasADi callbacks); what FMU export refuses, naming them."""
        return list(self.sampled) + list(self.external)

    def refuse_sampled_blocks(self, what: str) -> None:
        """Raise when the system contains co-simulated blocks: only ``simulate`` steps them."""
        blocks = list(self.sampled)
        if blocks:
            from .errors import ModelError
            raise ModelError(f"{self.name}: {what} is not possible with the co-simulated block(s) "
                             f"{', '.join(blocks)}: their outputs exist only while simulate() steps them; "
                             "use the block's native equations (a hydronet component) instead")
        if self.external:       # FMUComponent: the DAE is MX with callbacks, the analyses need SX
            from .errors import ModelError
            raise ModelError(f"{self.name}: {what} is not possible with the Model Exchange FMU component(s) "
                             f"{', '.join(self.external)}: their equations are an external function (a CasADi "
                             "callback) without symbolic expressions; simulate() with cvodes, bdf, radau or lsoda "
                             "integrates them")

    # -- parameters -------------------------------------------------------------------------
    def param_vector(self, params: dict[str, float] | None = None) -> np.ndarray:
        """Parameter vector with ``params`` overrides, range-checked (``ParameterError`` names the path)."""
        p = np.array(self.p_default, dtype=float)
        if not params:
            return p
        for path, value in params.items():
            if path not in self._param_index:
                raise ParameterError(f"{self.name}: unknown parameter '{path}'{suggest(path, self.parameters)}")
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"{path}: expected a number, got {value!r}") from None
            why = self.declarations[path].violation(value)
            if why:
                raise ParameterError(f"{path}: {why}")
            p[self._param_index[path]] = value
        self.check_constraints(p)
        return p

    def check_constraints(self, p: np.ndarray) -> None:
        """Raise ``ParameterError`` for the first component constraint that ``p`` violates."""
        if not self.constraints:
            return
        ok = np.asarray(self.f_check(p), dtype=float).ravel()
        bad = np.flatnonzero(ok == 0.0)
        if bad.size:
            shown = np.asarray(self.f_show(p), dtype=float).ravel()
            raise ParameterError(self.constraints[int(bad[0])].text(dict(zip(self.parameters, p)), shown))

    def input_vector(self, inputs: dict[str, float] | None = None) -> np.ndarray:
        """External input values (constant over a run) with unknown paths refused."""
        u = np.array(self.u_default, dtype=float)
        for path, value in (inputs or {}).items():
            if path not in self._input_index:
                raise ParameterError(f"{self.name}: '{path}' is not an external input"
                                     f"{suggest(path, self.inputs)}; inputs: {', '.join(self.inputs) or 'none'}")
            u[self._input_index[path]] = float(value)
        return u

    def breakpoints(self, p: np.ndarray | None = None) -> list[float]:
        """Sorted distinct times where some component's inputs are non-smooth, for parameter vector ``p``."""
        p = self.p_default if p is None else p
        times = np.asarray(self.f_breaks(p), dtype=float).ravel()
        return sorted({float(t) for t in times if np.isfinite(t)})

    # -- starts -----------------------------------------------------------------------------
    def x_start(self, params: dict[str, float] | None = None, start: dict[str, float] | None = None) -> np.ndarray:
        """State start vector, with per-simulation ``start`` overrides by any alias path."""
        x0 = np.array([s.value for s in self.state_starts], dtype=float)
        for path, value in (start or {}).items():
            hit = self.state_of(path)
            if hit is None:
                if path in self.algebraics:
                    continue  # a guess for a tear variable, used by z_guess
                if path in self._output_index:
                    raise InitializationError(
                        f"initialization: '{path}' is not a state, it follows from the equations and cannot "
                        f"be given a start; states: {', '.join(self.states)}")
                raise InitializationError(f"initialization: unknown variable '{path}'{suggest(path, self.outputs)}")
            i, sign = hit
            x0[i] = float(value) * sign
        return x0

    def fixed_mask(self) -> np.ndarray:
        """True for states whose start is imposed even in a steady-state initialization."""
        return np.array([bool(s.fixed) for s in self.state_starts], dtype=bool)

    # -- derived functions ------------------------------------------------------------------
    def explicit(self) -> ca.Function:
        """``(t, x, p, u) -> (xdot, y)`` with the tear variables eliminated by a Newton rootfinder."""
        return self.cache.get("explicit", self._build_explicit)

    def _build_explicit(self) -> ca.Function:
        t, x = ca.MX.sym("t"), ca.MX.sym("x", self.nx)
        p, u = ca.MX.sym("p", len(self.parameters)), ca.MX.sym("u", len(self.inputs))
        if self.nz:
            zs = ca.MX.sym("z", self.nz)
            scale = ca.DM(self.z_nominal)
            res = self.g_alg(t, x, zs * scale, p, u)
            g = ca.Function("g", [zs, ca.vertcat(t, x, p, u)], [res])
            rf = ca.rootfinder("loops", "newton", g, {"abstol": 1e-12, "max_iter": 50, "error_on_fail": False})
            z = rf(ca.DM(self._z_start) / scale, ca.vertcat(t, x, p, u)) * scale
        else:
            z = ca.MX(0, 1)
        return ca.Function("explicit", [t, x, p, u], [self.f_ode(t, x, z, p, u), self.f_out(t, x, z, p, u)],
                           ["t", "x", "p", "u"], ["xdot", "y"])

    # -- report -----------------------------------------------------------------------------
    @property
    def report(self) -> str:
        """Deterministic text: sizes, states, aliases, index reduction, blocks, loops."""
        return self._report

    def __repr__(self) -> str:
        return f"<System {self.name}: {self.nx} states, {self.nz} tear variables, {len(self.parameters)} parameters>"
