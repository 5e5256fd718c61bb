"""``System``: a compiled circuit as CasADi functions of (t, x, z, p, u); see docs/system-interface.md."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .errors import InitializationError, ParameterError
from .util import suggest

__all__ = ["System", "StateStart", "SystemLookup"]


@dataclass
class StateStart:
    """Start data of one state: value, fixedness and the alias members it stands for."""

    path: str
    value: float
    fixed: bool | None
    members: list[str]
    signs: dict[str, float]


class SystemLookup:
    """Sizes and path lookups shared by :class:`System` and its picklable worker copy
    (``hydronet.analysis._image.SystemImage``).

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
            raise KeyError(f"{self.name}: no variable '{path}'{suggest(path, self.outputs)}") from None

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


class System(SystemLookup):
    """A compiled circuit. Build with :func:`hydronet.compile`; simulate with :func:`hydronet.simulate`.

    Attributes
    ----------
    states, algebraics, parameters, inputs, outputs : list of str
        Paths of x, z (tear variables), p, u and of every reported variable y.
    f_ode, g_alg, f_out : casadi.Function
        ``(t, x, z, p, u) -> xdot``, ``-> res`` (loop residuals) and ``-> y``.
    x_nominal, z_nominal, p_default, u_default : numpy.ndarray
    compile_time : float
        Seconds spent in :func:`hydronet.compile`.
    """

    def __init__(self, *, name: str, circuit: Any, states: list[str], algebraics: list[str],
                 parameters: list[str], inputs: list[str], outputs: list[str], f_ode: ca.Function,
                 g_alg: ca.Function, f_out: ca.Function, state_starts: list[StateStart],
                 z_start: list[float], x_nominal: list[float], z_nominal: list[float],
                 p_default: list[float], flat_info: dict, alias: Any, blocks: Any, n_equations: int) -> None:
        self.name = name
        self.circuit = circuit
        self.states, self.algebraics = states, algebraics
        self.parameters, self.inputs, self.outputs = parameters, inputs, outputs
        self.f_ode, self.g_alg, self.f_out = f_ode, g_alg, f_out
        self.state_starts = state_starts
        self._z_start = np.array(z_start, dtype=float)
        self.x_nominal = np.array(x_nominal, dtype=float)
        self.z_nominal = np.array(z_nominal, dtype=float)
        self.p_default = np.array(p_default, dtype=float)
        self.u_default = np.zeros(len(inputs))
        self.units: dict[str, str] = flat_info["units"]
        self.descriptions: dict[str, str] = flat_info["descriptions"]
        self._info = flat_info
        self._alias = alias
        self._blocks = blocks
        self.n_equations = n_equations
        self.compile_time = 0.0
        self._explicit: ca.Function | None = None
        self._output_index = {p: i for i, p in enumerate(outputs)}
        self._param_index = {p: i for i, p in enumerate(parameters)}
        self._member_state: dict[str, tuple[int, float]] = {}
        for i, st in enumerate(state_starts):
            for m in st.members:
                self._member_state[m] = (i, st.signs[m])

    # -- sizes and lookups ------------------------------------------------------------------
    @property
    def real_outputs(self) -> list[str]:
        """Paths of every ``RealOutput`` port of the circuit's components."""
        return sorted(k for k, v in self._info["variables"].items() if v.kind == "output")

    @property
    def sampled_blocks(self) -> list[str]:
        """Paths of co-simulated blocks (``SampledBlock``), whose outputs are held by ``simulate``."""
        from .core.sampled import SampledBlock
        return [p for p, c in self._info["components"].items() if isinstance(c, SampledBlock)]

    def refuse_sampled_blocks(self, what: str) -> None:
        """Raise when the system contains co-simulated blocks: only ``simulate`` steps them."""
        blocks = self.sampled_blocks
        if blocks:
            from .errors import ModelError
            raise ModelError(f"{self.name}: {what} is not possible with the co-simulated block(s) "
                             f"{', '.join(blocks)}: their outputs exist only while simulate() steps them; "
                             "use the block's native equations (a hydronet component) instead")

    # -- parameters -------------------------------------------------------------------------
    def param_vector(self, params: dict[str, float] | None = None) -> np.ndarray:
        """Parameter vector with ``params`` overrides, range-checked (``ParameterError`` names the path)."""
        p = self.p_default.copy()
        if not params:
            return p
        for path, value in params.items():
            if path not in self._param_index:
                raise ParameterError(f"{self.name}: unknown parameter '{path}'{suggest(path, self.parameters)}")
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"{path}: expected a number, got {value!r}") from None
            why = self._info["declarations"][path].violation(value)
            if why:
                raise ParameterError(f"{path}: {why}")
            p[self._param_index[path]] = value
        from .compiler import check_components
        check_components(self._info["components"], dict(zip(self.parameters, p)), self._info["fluid_of"])
        return p

    def input_vector(self, inputs: dict[str, float] | None = None) -> np.ndarray:
        """External input values (constant over a run) with unknown paths refused."""
        u = self.u_default.copy()
        for path, value in (inputs or {}).items():
            if path not in self.inputs:
                raise ParameterError(f"{self.name}: '{path}' is not an external input"
                                     f"{suggest(path, self.inputs)}; inputs: {', '.join(self.inputs) or 'none'}")
            u[self.inputs.index(path)] = float(value)
        return u

    def breakpoints(self, p: np.ndarray) -> list[float]:
        """Sorted times where some component's inputs are non-smooth, for parameter vector ``p``."""
        values = dict(zip(self.parameters, p))
        out: set[float] = set()
        for path, comp in self._info["components"].items():
            local = {n: values[f"{path}.{n}"] for n in comp._parameters}
            out.update(float(t) for t in comp.breakpoints(local))
        return sorted(out)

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
        if self._explicit is not None:
            return self._explicit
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
        self._explicit = ca.Function("explicit", [t, x, p, u],
                                     [self.f_ode(t, x, z, p, u), self.f_out(t, x, z, p, u)],
                                     ["t", "x", "p", "u"], ["xdot", "y"])
        return self._explicit

    # -- report -----------------------------------------------------------------------------
    @property
    def report(self) -> str:
        """Deterministic text: sizes, states, aliases, index reduction, blocks, loops."""
        al, bl = self._alias, self._blocks
        lines = [f"system {self.name}",
                 f"  equations: {self.n_equations} flattened, {len(al.removed)} removed as aliases/knowns, "
                 f"{len(al.equations)} left",
                 f"  states ({self.nx}): " + ", ".join(self.states),
                 f"  tear variables ({self.nz}): " + (", ".join(self.algebraics) or "none"),
                 f"  parameters: {len(self.parameters)}; inputs: " + (", ".join(self.inputs) or "none")]
        sizes = [len(b) for b in bl.blocks]
        kinds = {k: bl.block_kind.count(k) for k in ("explicit", "linear", "torn")}
        lines.append(f"  blocks: {len(sizes)} (largest {max(sizes) if sizes else 0}); explicit {kinds['explicit']}, "
                     f"linear {kinds['linear']}, algebraic loops torn {kinds['torn']}")
        for k, blk in enumerate(bl.blocks):
            if bl.block_kind[k] != "explicit":
                owners = sorted({al.equations[i].owner for i in blk})
                lines.append(f"    {bl.block_kind[k]} block of {len(blk)} equations: {', '.join(owners)}")
        if al.merged_states:
            lines.append("  merged states (derivatives of one variable in several components; two volumes joined directly "
                         "are reduced this way):")
            for grp in al.merged_states:
                lines.append("    " + " = ".join(grp))
        if al.known_states:
            lines.append("  states fixed by a source (no dynamics left):")
            for s, by in al.known_states:
                lines.append(f"    {s} by {by}")
        closed = self._info["closed_ports"]
        if closed:
            lines.append("  unconnected ports (closed, zero flow/force): " + ", ".join(closed))
        lines.append("  index: 1 (after alias elimination" + (" and state merging)" if al.merged_states else ")"))
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<System {self.name}: {self.nx} states, {self.nz} tear variables, {len(self.parameters)} parameters>"
