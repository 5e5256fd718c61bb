"""The variable table of an FMU: which paths are exported, with which value reference and role.

:func:`build_export_model` turns a compiled ``System`` (see ``docs/system-interface.md``) into an
:class:`ExportModel`, the single description from which the C code, the ``modelDescription.xml`` and
the checks are generated. Value references are laid out in blocks, in this order (the C core relies
on it): states, state derivatives, parameters, inputs, other exported variables, and ``time``.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import casadi as ca
import numpy as np

from ..errors import HydronetError
from ..system import System
from .errors import UnsupportedFeatureError, VariableNameError

__all__ = ["ScalarVariable", "ExportModel", "build_export_model", "resolve_system", "model_identifier",
           "parameter_range"]

_STRUCTURED_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?"
                              r"(\.[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?)*$")


@dataclass
class ScalarVariable:
    """One exported scalar (all hydronet FMU variables are Real / Float64).

    Attributes
    ----------
    name : str
        Variable name in the model description (``der(path)`` for derivatives).
    vr : int
        Value reference.
    role : str
        ``"state"``, ``"derivative"``, ``"parameter"``, ``"input"``, ``"output"``, ``"local"``,
        ``"indicator"`` (an event indicator, see :mod:`hydronet.fmu.events`) or ``"time"``.
    index : int
        Position in the C vector of its block (x, x, p, u, y, event indicators).
    causality, variability, initial : str or None
        FMI attributes.
    start : float or None
        Start value, written only where ``initial`` is exact or approx, or for inputs.
    unit, description : str
        Unit text (``""`` for none) and one-line description.
    derivative_of : int or None
        For derivatives: the value reference of the state.
    min, max : float or None
        Closed range of a parameter (its declaration ``bounds``), written to the model description.
    """

    name: str
    vr: int
    role: str
    index: int
    causality: str
    variability: str
    initial: str | None
    start: float | None = None
    unit: str = ""
    description: str = ""
    derivative_of: int | None = None
    min: float | None = None
    max: float | None = None


@dataclass
class ExportModel:
    """Everything the generators need to know about one FMU.

    Attributes
    ----------
    system : hydronet.System
        The compiled system.
    model_name, identifier : str
        Human name and C identifier (file names, symbol prefix).
    variables : list of ScalarVariable
        In value-reference order; ``time`` last.
    y_paths : list of str
        Paths computed by the generated output function, in VR order of the ``y`` block.
    y_rows : list of int
        Row of each ``y_paths`` entry in ``system.f_out``.
    outputs : list of str
        Paths with causality output (states included).
    naming : str
        ``"structured"`` or ``"flat"`` (FMI variable naming convention).
    n_indicators : int
        Number of event indicators (switching functions of the model, :mod:`hydronet.fmu.events`);
        exported as the locals ``_eventIndicator[k]`` (k from 1) after the ``y`` block.

    The time events are not stored: the FMU evaluates ``system.f_breaks`` at its current parameter
    values, so every parameter, breakpoint times included, stays tunable.
    """

    system: System
    model_name: str
    identifier: str
    variables: list[ScalarVariable]
    y_paths: list[str]
    y_rows: list[int]
    outputs: list[str]
    naming: str = "structured"
    n_indicators: int = 0

    @property
    def nx(self) -> int:
        return len(self.system.states)

    @property
    def nz(self) -> int:
        return len(self.system.algebraics)

    @property
    def np_(self) -> int:
        return len(self.system.parameters)

    @property
    def nu(self) -> int:
        return len(self.system.inputs)

    @property
    def ny(self) -> int:
        return len(self.y_paths)

    @property
    def nbreaks(self) -> int:
        """Number of rows of ``system.f_breaks`` (some may be non-finite: no event)."""
        return int(self.system.f_breaks.numel_out(0))

    @property
    def nchecks(self) -> int:
        """Number of lowered component constraints (rows of ``system.f_check``)."""
        return len(self.system.constraints)

    def by_name(self) -> dict[str, ScalarVariable]:
        """Variables by name."""
        return {v.name: v for v in self.variables}

    def block_start(self, role: str) -> int:
        """First value reference of a block: ``x``, ``der``, ``p``, ``u``, ``y``, ``e`` (event indicators), ``end``."""
        nx, np_, nu = self.nx, self.np_, self.nu
        e0 = 2 * nx + np_ + nu + self.ny
        return {"x": 0, "der": nx, "p": 2 * nx, "u": 2 * nx + np_, "y": 2 * nx + np_ + nu,
                "e": e0, "end": e0 + self.n_indicators}[role]


# ------------------------------------------------------------------------------------------------

def _suggest(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


def model_identifier(name: str) -> str:
    """A C identifier derived from a model name (letters, digits and ``_``; no leading digit)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_") or "model"
    if ident[0].isdigit():
        ident = "m_" + ident
    return ident


def resolve_system(system_or_circuit: Any) -> System:
    """Return a compiled system: the argument itself, or ``hydronet.compile(circuit)``.

    Raises
    ------
    HydronetError
        When the argument is neither a ``hydronet.System`` nor a ``hydronet.Circuit``.
    """
    if isinstance(system_or_circuit, System):
        return system_or_circuit
    import hydronet
    if not isinstance(system_or_circuit, hydronet.Circuit):
        raise HydronetError(f"expected a hydronet.System or a hydronet.Circuit, got {type(system_or_circuit).__name__}")
    return hydronet.compile(system_or_circuit)


def _as_sx(system: System, attr: str) -> ca.Function:
    """The function ``attr`` of the system as an SX function (expanded when it is MX)."""
    f = getattr(system, attr)
    if not isinstance(f, ca.Function):
        raise UnsupportedFeatureError(f"system.{attr} is not a CasADi Function ({type(f).__name__})")
    if f.is_a("SXFunction"):
        return f
    try:
        return f.expand()
    except Exception as exc:  # noqa: BLE001 - CasADi raises RuntimeError with its own text
        raise UnsupportedFeatureError(
            f"system.{attr} cannot be expanded to scalar expressions for C code generation "
            f"(it contains an external function, an interpolant or a callback): {exc}") from exc


def _check_supported(system: System) -> None:
    """Refuse model features that a standalone C FMU cannot carry, naming the component."""
    for path in getattr(system, "external", {}) or {}:
        raise UnsupportedFeatureError(f"{path}: a Model Exchange FMU component (FMUComponent) cannot be exported; its "
                                      "equations are the FMU's binary called through a CasADi callback. Export the "
                                      "circuit without it, or use native hydronet components")
    for block in system.sampled_blocks:
        raise UnsupportedFeatureError(f"{block}: a co-simulated block (SampledBlock) cannot be exported; its outputs "
                                      "are computed outside the equations. Export the circuit without it, or "
                                      "replace it by native hydronet components")
    for attr in ("f_ode", "g_alg", "f_out", "f_check", "f_show", "f_breaks"):
        f = getattr(system, attr)
        if f.has_free():
            raise UnsupportedFeatureError(f"system.{attr} has free symbols {f.get_free()}: a component uses a "
                                          "symbol that is neither a state, algebraic, parameter nor input")


def _default_outputs(system: System) -> list[str]:
    real_outputs = set(system.real_outputs)
    chosen = list(system.states)
    for path in system.outputs:
        if path in chosen:
            continue
        if path.endswith(".p") or path.endswith(".q") or path in real_outputs:
            chosen.append(path)
    return chosen


def build_export_model(system: System, *, outputs: Sequence[str] | None = None, model_name: str | None = None,
                       export_locals: bool = True) -> ExportModel:
    """Build the variable table of the FMU of ``system``.

    Parameters
    ----------
    system : System
        A compiled system (``hydronet.compile(circuit)``).
    outputs : sequence of str, optional
        Paths exported with causality output. Default: every state, every path ending in ``.p`` or
        ``.q`` and every RealOutput (``system.real_outputs``).
    model_name : str, optional
        Model name; default ``system.name``.
    export_locals : bool
        Also export the remaining paths of ``system.outputs`` with causality local.

    Returns
    -------
    ExportModel

    Raises
    ------
    VariableNameError
        An output path that the system does not have.
    ValueError
        An output path that is a parameter or an input.
    UnsupportedFeatureError
        See :func:`_check_supported`.
    """
    _check_supported(system)
    states = list(system.states)
    params = list(system.parameters)
    inputs = list(system.inputs)
    sys_outputs = list(system.outputs)
    known = set(states) | set(sys_outputs)
    if outputs is None:
        chosen = _default_outputs(system)
    else:
        chosen = []
        for path in outputs:
            if path in params:
                raise ValueError(f"'{path}' is a parameter; it is exported as a tunable parameter, not as an output")
            if path in inputs:
                raise ValueError(f"'{path}' is an input of the model and cannot also be an output")
            if path not in known:
                raise VariableNameError(f"output '{path}' is not a variable of {system.name}"
                                        f"{_suggest(path, known)}")
            if path not in chosen:
                chosen.append(path)
    chosen_set = set(chosen)
    units = dict(system.units)
    descr = dict(system.descriptions)

    x0 = np.asarray(system.x_start(), dtype=float).reshape(-1)
    p0 = np.asarray(system.p_default, dtype=float).reshape(-1)
    u0 = np.asarray(system.u_default, dtype=float).reshape(-1)
    if x0.size != len(states) or p0.size != len(params) or u0.size != len(inputs):
        raise HydronetError("system start/default vectors do not match its path lists")

    row_of = {path: i for i, path in enumerate(sys_outputs)}
    taken = set(states) | set(params) | set(inputs)
    y_paths = [path for path in sys_outputs if path not in taken and (export_locals or path in chosen_set)]
    y_rows = [row_of[path] for path in y_paths]

    variables: list[ScalarVariable] = []
    vr = 0
    for i, path in enumerate(states):
        causality = "output" if path in chosen_set else "local"
        variables.append(ScalarVariable(path, vr, "state", i, causality, "continuous", "exact", float(x0[i]),
                                        units.get(path, ""), descr.get(path, "")))
        vr += 1
    for i, path in enumerate(states):
        variables.append(ScalarVariable(f"der({path})", vr, "derivative", i, "local", "continuous", "calculated",
                                        None, _der_unit(units.get(path, "")), f"time derivative of {path}",
                                        derivative_of=i))
        vr += 1
    for i, path in enumerate(params):
        # every parameter is tunable: the FMU recomputes its time events (system.f_breaks) and checks
        # the bounds and the component constraints (system.f_check) whenever parameters change
        lo, hi = parameter_range(system, path)
        variables.append(ScalarVariable(path, vr, "parameter", i, "parameter", "tunable", "exact", float(p0[i]),
                                        units.get(path, ""), descr.get(path, ""), min=lo, max=hi))
        vr += 1
    for i, path in enumerate(inputs):
        variables.append(ScalarVariable(path, vr, "input", i, "input", "continuous", None, float(u0[i]),
                                        units.get(path, ""), descr.get(path, "")))
        vr += 1
    for i, path in enumerate(y_paths):
        role = "output" if path in chosen_set else "local"
        variables.append(ScalarVariable(path, vr, role, i, role, "continuous", "calculated", None,
                                        units.get(path, ""), descr.get(path, "")))
        vr += 1
    name = model_name or system.name
    model = ExportModel(system=system, model_name=name, identifier=model_identifier(name), variables=variables,
                        y_paths=y_paths, y_rows=y_rows, outputs=[p for p in states + y_paths if p in chosen_set])
    from .events import model_indicators
    model.n_indicators = int(model_indicators(model).numel())
    for k in range(model.n_indicators):
        variables.append(ScalarVariable(f"_eventIndicator[{k + 1}]", vr, "indicator", k, "local", "continuous",
                                        "calculated", None, "", "switching function of the model (event indicator)"))
        vr += 1
    variables.append(ScalarVariable("time", vr, "time", 0, "independent", "continuous", None, None, "s",
                                    "simulation time"))
    model.naming = "structured" if all(_STRUCTURED_NAME.match(v.name) for v in variables
                                       if v.role != "derivative") else "flat"
    return model


def parameter_range(system: System, path: str) -> tuple[float | None, float | None]:
    """Closed range ``(low, high)`` of a parameter from its declaration (None: unbounded side)."""
    lo, hi = system.declarations[path].bounds
    lo = float(lo) if lo is not None and np.isfinite(lo) else None
    hi = float(hi) if hi is not None and np.isfinite(hi) else None
    return lo, hi


def _der_unit(unit: str) -> str:
    if not unit or unit == "1":
        return "1/s"
    if "/" in unit or " " in unit or "." in unit or "*" in unit:
        return f"({unit})/s"
    return f"{unit}/s"
