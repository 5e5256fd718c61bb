"""``FMUBlock``: a Co-Simulation FMU as a block of a circuit (its inputs and outputs become signal ports).

The FMU runs as a :class:`hydronet.core.SampledBlock` (semantics in docs/cosimulation.md): at
every communication point ``t_k = t_0 + k step`` (the last step shortened to end at ``t_end``) the
circuit's values at its input ports are handed to the FMU, its outputs at ``t_k`` are read (these
are recorded at ``t_k``), the FMU advances with ``doStep(t_k, h)`` and the circuit integrates
``[t_k, t_k + h]`` with the FMU outputs held: at their ``t_k`` values (``order="jacobi"``, the
default) or at the values after the FMU's step (``order="gauss-seidel"``). An FMU's request to
terminate ends the run there; the result so far is returned (``Result.stats["terminated_by"]``).

Example::

    block = FMUBlock("controller.fmu", step=1e-4, parameters={"setpoint.k": 12e5})
    ctrl = circuit.add("ctrl", block.component())
    circuit.connect(sensor.p, ctrl.error_u2)
    circuit.connect(ctrl.pi_y, valve.F_M)

A Model Exchange FMU joins a circuit's DAE as :class:`hydronet.fmu.component.FMUComponent`.
"""
from __future__ import annotations

import difflib
import keyword
import math
import shutil
import tempfile
import weakref
from collections import deque
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.sampled import HELD_PREFIX, ORDERS, SampledBlock, StopRequest, sampled_block_class
from ..errors import ParameterError
from .check import read_model_description_xml, require_binary
from .errors import FMUError, NotAnFMUError, UnsupportedFeatureError, VariableNameError

__all__ = ["FMUBlock", "FMUPort", "FMUSampledBlock", "FMUInstance"]

_REAL_TYPES = ("Real", "Float64", "Float32")
_INT_TYPES = ("Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
_SIGNAL_TYPES = _REAL_TYPES + _INT_TYPES + ("Boolean",)


def _base_type(typ: str) -> str:
    """``"Real"``, ``"Integer"``, ``"Boolean"`` or the type itself (String, Binary, Clock)."""
    if typ in _REAL_TYPES:
        return "Real"
    if typ in _INT_TYPES:
        return "Integer"
    return typ


def _number(text: Any) -> float:
    """A scalar start value of the model description as a float (``true``/``false`` -> 1/0)."""
    if isinstance(text, str) and text.strip().lower() in ("true", "false"):
        return 1.0 if text.strip().lower() == "true" else 0.0
    return float(text)


def _bound(v: Any, which: str) -> float | None:
    """The declared ``min`` / ``max`` of a variable, else of its declared type (None when neither)."""
    raw = getattr(v, which, None)
    if raw is None and getattr(v, "declaredType", None) is not None:
        raw = getattr(v.declaredType, which, None)
    try:
        return float(raw) if raw is not None else None
    except (TypeError, ValueError):
        return None


def _unit(v: Any) -> str:
    """The unit of a variable, else of its declared type ("" when neither)."""
    unit = getattr(v, "unit", None)
    if not unit and getattr(v, "declaredType", None) is not None:
        unit = getattr(v.declaredType, "unit", None)
    return unit or ""


@dataclass(frozen=True)
class FMUPort:
    """One signal of the FMU interface.

    Attributes
    ----------
    fmu_name : str
        Variable name in the FMU.
    port : str
        Port name in the circuit (a Python identifier, see :class:`FMUBlock`).
    causality : str
        ``"input"`` or ``"output"``.
    unit : str
        Unit from the model description ("" when none).
    start : float or None
        Start value from the model description.
    value_reference : int
        The FMU value reference.
    type : str
        ``"Real"`` (FMI 2), ``"Float64"`` or ``"Float32"`` (FMI 3).
    """

    fmu_name: str
    port: str
    causality: str
    unit: str
    start: float | None
    value_reference: int = -1
    type: str = "Real"


def _port_name(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_") or "signal"


def _suggest(name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


class FMUBlock:
    """A Co-Simulation FMU (FMI 2.0 or 3.0) used as a block of a circuit.

    Construction reads and checks the FMU (file, platform binary, variable names); nothing is loaded
    until a simulation starts. :meth:`component` makes the circuit component (one per place in a
    circuit; call it again for a second instance).

    Parameters
    ----------
    path : str or path-like
        The ``.fmu`` file (or an extracted FMU folder).
    parameters : dict of str to float, optional
        Values for FMU parameters, by FMU variable name; set after instantiation, before
        initialization, at the start of every simulation.
    step : float, optional
        Communication step [s], > 0. Default: the FMU's ``DefaultExperiment stepSize``; one of the
        two is required by :meth:`component`.
    outputs : sequence of str, optional
        FMU outputs that become ports (default every Real output). Fewer outputs mean fewer held
        system inputs.
    start : dict of str to float, optional
        Start values by FMU variable name, for variables with ``initial="exact"`` or ``"approx"``,
        or locals and outputs with a start (set before initialization, like ``parameters``).
        Within the declared min/max; Booleans as 0/1.
    order : {"jacobi", "gauss-seidel"}
        Coupling order. ``"jacobi"``: FMU and circuit both advance from the values at ``t_k``
        (the circuit holds the FMU output at ``t_k``). ``"gauss-seidel"``: the FMU steps first and
        the circuit holds its output after the step (at ``t_k + h``, computed with the inputs at
        ``t_k``). Either way the value recorded at ``t_k`` is the FMU's output at ``t_k``.
    ports : dict of str to str, optional
        Port names for FMU variables (FMU name -> Python identifier), e.g. ``{"pi.y": "F"}``.
        Other variables get the FMU name with every character that is not a letter or digit replaced
        by ``_`` (``"error.u2"`` -> ``error_u2``); names that would collide with attributes of the
        block, with each other, or start with ``held_`` get a suffix or prefix.

    Attributes
    ----------
    inputs, outputs : list of FMUPort
        Become ``RealInput`` / ``RealOutput`` ports: Real, Integer, Enumeration and Boolean (FMI 2),
        Float32/64, (U)Int8..64, Enumeration and Boolean (FMI 3) variables, as reals in the circuit
        (a Boolean is 0/1; an Integer input is rounded, a Boolean input is ``value > 0.5``). Units
        from the variable, else from its declared type. String and Binary inputs and outputs are
        listed in ``ignored`` (inputs keep their start values).
    aliases : dict of str to str
        Variables sharing a value reference (alias -> the name kept: the first input, output or
        parameter of the group in the model description, else its first variable); one port, and
        the alias name is accepted everywhere.
    start : dict of str to float
        The start values that are set.
    parameters : dict of str to float
        Parameter start values, with the overrides applied (the ones that are set are in
        ``overrides``).
    fmi_version : str
    kinds : list of str
        Interfaces the FMU has (``"CoSimulation"``, ``"ModelExchange"``).
    step : float or None
        The communication step that :meth:`component` uses.

    Raises
    ------
    NotAnFMUError, PlatformError, FileNotFoundError
        The file is not an FMU, has no binary for this platform, or does not exist.
    VariableNameError
        A parameter, start, output or port-name key that the FMU does not have (close names
        suggested; a start value given as a parameter or vice versa says which to use).
    ParameterError
        A bad step or order, a parameter or start value that is not a finite number or is outside
        the declared min/max (both named), a bad port name.
    UnsupportedFeatureError
        FMI 3 clocks or a Scheduled-Execution-only FMU; an array (FMI 3 dimensions) input, output
        or parameter (named).
    """

    def __init__(self, path: str | PathLike, parameters: Mapping[str, float] | None = None,
                 step: float | None = None, *, outputs: Sequence[str] | None = None,
                 ports: Mapping[str, str] | None = None, start: Mapping[str, float] | None = None,
                 order: str = "jacobi") -> None:
        import xml.etree.ElementTree as ET

        import fmpy

        self.path = Path(path)
        xml = read_model_description_xml(self.path)          # NotAnFMUError / FileNotFoundError
        try:
            root = ET.fromstring(xml)
        except ET.ParseError as exc:
            raise NotAnFMUError(f"{self.path.name}: modelDescription.xml is not valid XML ({exc})") from None
        tags = {el.tag for el in root}
        if "ScheduledExecution" in tags and not tags & {"CoSimulation", "ModelExchange"}:
            raise UnsupportedFeatureError(
                f"FMUBlock({self.path.name}): the FMU has only the FMI 3 Scheduled Execution interface (clocked "
                "model partitions activated by the importer); FMUBlock runs Co-Simulation FMUs. Export it with "
                "a Co-Simulation interface.")
        self.model_identifiers = require_binary(self.path)    # PlatformError
        try:
            md = fmpy.read_model_description(str(self.path), validate=False)
        except Exception as exc:  # fmpy raises plain exceptions for malformed descriptions
            raise NotAnFMUError(f"{self.path.name}: cannot read its model description ({exc})") from None
        if order not in ORDERS:
            raise ParameterError(f"FMUBlock({self.path.name}): order must be one of {', '.join(ORDERS)}, got {order!r}")
        self.order = order
        self._md = md
        self.fmi_version = md.fmiVersion
        self.model_name = md.modelName
        self.kinds = [k for k, el in (("CoSimulation", md.coSimulation), ("ModelExchange", md.modelExchange))
                      if el is not None]
        self.inputs: list[FMUPort] = []
        self.outputs: list[FMUPort] = []
        self.parameters: dict[str, float] = {}
        self.ignored: list[str] = []
        self.aliases: dict[str, str] = {}
        self._param_vars: dict[str, Any] = {}
        self._vars: dict[str, Any] = {}
        fmi3 = md.fmiVersion.startswith("3")
        groups: dict[tuple, list[Any]] = {}
        for v in md.modelVariables:
            if v.type == "Clock" or getattr(v, "clocks", None):
                raise UnsupportedFeatureError(
                    f"FMUBlock({self.path.name}): variable '{v.name}' is "
                    + ("a Clock" if v.type == "Clock" else "clocked")
                    + "; FMI 3 clocks (synchronous clocks, scheduled execution) are not supported by FMUBlock")
            groups.setdefault((None if fmi3 else _base_type(v.type), int(v.valueReference)), []).append(v)
        kept_vars: list[Any] = []
        for group in groups.values():   # aliases share a value reference: one variable is kept
            interface = [v for v in group if v.causality in ("input", "output", "parameter")]
            keep_var = (interface or group)[0]
            kept_vars.append(keep_var)
            self.aliases.update({v.name: keep_var.name for v in group if v is not keep_var})
        order_of = {id(v): k for k, v in enumerate(md.modelVariables)}
        kept_vars.sort(key=lambda v: order_of[id(v)])
        sig_outputs: list[Any] = []
        sig_inputs: list[Any] = []
        for v in kept_vars:
            self._vars[v.name] = v
            if getattr(v, "dimensions", None) and v.causality in ("parameter", "input", "output"):
                raise UnsupportedFeatureError(
                    f"FMUBlock({self.path.name}): {v.causality} '{v.name}' is an array (FMI 3 dimensions); "
                    "FMUBlock connects scalar variables only: export the FMU with scalar inputs, outputs and "
                    "parameters")
            signal = v.type in _SIGNAL_TYPES
            if v.causality == "parameter" and signal:
                self._param_vars[v.name] = v
                if v.start is not None:
                    self.parameters[v.name] = _number(v.start)
            elif v.causality == "input" and signal:
                sig_inputs.append(v)
            elif v.causality == "output" and signal:
                sig_outputs.append(v)
            elif v.causality in ("input", "output"):
                self.ignored.append(v.name)
        if outputs is not None:
            names = [v.name for v in sig_outputs]
            picked: list[str] = []
            for name in outputs:
                name = self.aliases.get(name, name)
                if name not in names:
                    raise VariableNameError(f"{self.path.name} has no Real, Integer or Boolean output '{name}'"
                                            f"{_suggest(name, names)}; outputs: {', '.join(names) or 'none'}")
                picked.append(name)
            keep = set(picked)
            sig_outputs = [v for v in sig_outputs if v.name in keep]
        self.overrides: dict[str, float] = {}
        for key, value in (parameters or {}).items():
            name = self.aliases.get(key, key)
            if name not in self._param_vars:
                hint = (f"; '{name}' is a {self._vars[name].causality} variable: set its start value with "
                        f"start={{'{key}': ...}}" if name in self._vars else _suggest(key, list(self._param_vars)))
                raise VariableNameError(f"{self.path.name} has no parameter '{key}'{hint}")
            self.parameters[name] = self.overrides[name] = self._checked(self._param_vars[name], value, "parameter")
        self.start: dict[str, float] = {}
        for key, value in (start or {}).items():
            name = self.aliases.get(key, key)
            v = self._vars.get(name)
            if v is None:
                raise VariableNameError(f"start: {self.path.name} has no variable '{key}'{_suggest(key, list(self._vars))}")
            if v.causality == "parameter":
                raise VariableNameError(f"start: '{key}' of {self.path.name} is a parameter: pass "
                                        f"parameters={{'{key}': ...}}")
            settable = v.initial in ("exact", "approx") or (v.causality in ("local", "output") and v.start is not None)
            if not settable or v.type not in _SIGNAL_TYPES or v.variability == "constant":
                raise VariableNameError(
                    f"start: '{key}' of {self.path.name} ({v.causality}, initial={v.initial}, type {v.type}) has no "
                    "start value that can be set (only variables with initial='exact' or 'approx', or locals and "
                    "outputs with a start)")
            self.start[name] = self._checked(v, value, "start value of")
        names_by_var = self._port_names([v.name for v in sig_inputs + sig_outputs], dict(ports or {}))
        for v in sig_inputs:
            self.inputs.append(self._port(v, "input", names_by_var[v.name]))
        for v in sig_outputs:
            self.outputs.append(self._port(v, "output", names_by_var[v.name]))
        default_step = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment else None
        chosen = step if step is not None else (float(default_step) if default_step else None)
        if chosen is not None and not (isinstance(chosen, (int, float)) and math.isfinite(chosen) and chosen > 0):
            raise ParameterError(f"FMUBlock({self.path.name}): step must be a finite number > 0, got {chosen!r}")
        self.step: float | None = float(chosen) if chosen is not None else None
        self._class: type | None = None
        self._unzipped: Path | None = None

    def _checked(self, v: Any, value: Any, what: str) -> float:
        """``value`` as a finite number within the declared min/max of ``v`` (ParameterError otherwise)."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{self.path.name}: {what} {v.name} must be a number, got {value!r}") from None
        if not math.isfinite(number):
            raise ParameterError(f"{self.path.name}: {what} {v.name} must be finite, got {number}")
        if _base_type(v.type) == "Integer" and number != round(number):
            raise ParameterError(f"{self.path.name}: {what} {v.name} is an {v.type}: give a whole number, got {number}")
        low, high = _bound(v, "min"), _bound(v, "max")
        if low is not None and number < low:
            raise ParameterError(f"{self.path.name}: {what} {v.name} = {number:g} is below its declared min = {low:g}")
        if high is not None and number > high:
            raise ParameterError(f"{self.path.name}: {what} {v.name} = {number:g} is above its declared max = {high:g}")
        return number

    # -- interface ---------------------------------------------------------------------------
    @staticmethod
    def _port(v: Any, causality: str, port: str) -> FMUPort:
        return FMUPort(v.name, port, causality, _unit(v),
                       _number(v.start) if v.start is not None else None, int(v.valueReference), v.type)

    def _port_names(self, variables: list[str], given: dict[str, str]) -> dict[str, str]:
        for key, name in given.items():
            if key not in variables:
                raise VariableNameError(f"ports: {self.path.name} has no Real, Integer or Boolean input or output '{key}'"
                                        f"{_suggest(key, variables)}")
            if not (isinstance(name, str) and name.isidentifier() and not keyword.iskeyword(name)
                    and not name.startswith("_")):
                raise ParameterError(f"ports: port name {name!r} for '{key}' must be a Python identifier "
                                     "not starting with '_'")
        reserved = set(dir(FMUSampledBlock)) | {"block", "messages", "step"}
        taken: set[str] = set()
        out: dict[str, str] = {}
        for var in variables:
            if var in given:
                name = given[var]
                if name in reserved or name in taken or name.startswith(HELD_PREFIX):
                    raise ParameterError(f"ports: port name '{name}' for '{var}' is already used or reserved")
            else:
                name = _port_name(var)
                if name[0].isdigit():
                    name = "v_" + name
                if name.startswith(HELD_PREFIX):
                    name = "fmu_" + name
                if name in reserved or keyword.iskeyword(name):
                    name += "_"
                base, k = name, 2
                while name in taken or name in given.values():
                    name, k = f"{base}_{k}", k + 1
            taken.add(name)
            out[var] = name
        return out

    def port_of(self, fmu_name: str) -> str:
        """The port name of the FMU variable ``fmu_name``."""
        for p in self.inputs + self.outputs:
            if p.fmu_name == fmu_name:
                return p.port
        raise VariableNameError(f"{self.path.name}: '{fmu_name}' is not a port of this block"
                                f"{_suggest(fmu_name, [p.fmu_name for p in self.inputs + self.outputs])}")

    def __repr__(self) -> str:
        return (f"<FMUBlock {self.path.name} (FMI {self.fmi_version}): {len(self.inputs)} inputs, "
                f"{len(self.outputs)} outputs, step {self.step}>")

    # -- the circuit component ---------------------------------------------------------------
    def component(self, interface: str = "CoSimulation") -> "FMUSampledBlock":
        """A new circuit component running this FMU (add it with ``circuit.add(name, ...)``).

        Parameters
        ----------
        interface : {"CoSimulation", "ModelExchange"}
            Only Co-Simulation is supported.

        Returns
        -------
        FMUSampledBlock
            A :class:`hydronet.core.SampledBlock` with one ``RealInput`` per FMU input and one
            ``RealOutput`` per FMU output (names in ``inputs`` / ``outputs``).

        Raises
        ------
        UnsupportedFeatureError
            Model Exchange (asked for, or the only interface of the FMU): a Model Exchange FMU joins
            a circuit as :class:`hydronet.fmu.component.FMUComponent` (its states become states of
            the circuit's DAE).
        FMUError
            No communication step (neither ``step=`` nor a DefaultExperiment stepSize).
        """
        if interface not in ("CoSimulation", "ModelExchange"):
            raise ParameterError(f"interface must be 'CoSimulation' or 'ModelExchange', got {interface!r}")
        if interface == "ModelExchange" or "CoSimulation" not in self.kinds:
            raise UnsupportedFeatureError(
                f"FMUBlock({self.path.name}): FMUBlock co-simulates the Co-Simulation interface; a Model Exchange "
                "FMU is an external function inside the circuit's equations: add it with "
                f"hydronet.fmu.FMUComponent('{self.path.name}') (its states join the circuit's DAE). "
                + ("Or use its Co-Simulation interface with FMUBlock." if "CoSimulation" in self.kinds else
                   "This FMU has no Co-Simulation interface for FMUBlock."))
        if self.step is None:
            raise FMUError(f"FMUBlock({self.path.name}): no communication step: pass step= (the FMU has no "
                           "DefaultExperiment stepSize)")
        if self._class is None:
            ident = "".join(ch if ch.isalnum() else "_" for ch in self.model_name) or "fmu"
            self._class = sampled_block_class(
                f"FMU_{ident}", [(p.port, p.unit) for p in self.inputs], [(p.port, p.unit) for p in self.outputs],
                base=FMUSampledBlock)
            self._class.__doc__ = (f"FMU {self.path.name} (FMI {self.fmi_version}, Co-Simulation) as a sampled "
                                   f"block: inputs {[p.port for p in self.inputs]}, outputs "
                                   f"{[p.port for p in self.outputs]}.")
        return self._class(self)

    # -- runtime support ---------------------------------------------------------------------
    def _unzip_directory(self) -> Path:
        """The extracted FMU (extracted once, removed with this object)."""
        if self.path.is_dir():
            return self.path
        if self._unzipped is None or not self._unzipped.is_dir():
            import fmpy
            tmp = Path(tempfile.mkdtemp(prefix="hn_fmublock_"))
            try:
                fmpy.extract(str(self.path), str(tmp))
            except BaseException as exc:
                shutil.rmtree(tmp, ignore_errors=True)   # no empty folder left behind
                if isinstance(exc, Exception):
                    raise NotAnFMUError(f"{self.path}: cannot unpack the FMU ({exc})") from None
                raise
            weakref.finalize(self, shutil.rmtree, str(tmp), True)
            self._unzipped = tmp
        return self._unzipped


class FMUInstance:
    """A loaded FMU instance and typed access to its variables, shared by :class:`FMUSampledBlock`
    (Co-Simulation) and :class:`hydronet.fmu.component.FMUComponent` (Model Exchange).

    The user calls :meth:`_init_instance` with the :class:`FMUBlock` (the parsed model description)
    before loading the FMU.
    """

    block: FMUBlock
    messages: "deque[str]"
    _fmi3: bool

    def _init_instance(self, block: FMUBlock) -> None:
        """Attach ``block`` with no instance loaded yet: the message log (the last 20), the FMI
        version flag and the ``(port, value reference, type)`` lists of the inputs and outputs."""
        self.block = block
        self.messages = deque(maxlen=20)
        self._fmu: Any = None
        self._initialized = False
        self._callbacks: Any = None
        self._logger: Any = None
        self._fmi3 = block.fmi_version.startswith("3")
        self._inputs = [(p.port, p.value_reference, p.type) for p in block.inputs]
        self._outputs = [(p.port, p.value_reference, p.type) for p in block.outputs]

    def _where(self) -> str:
        return f"{getattr(self, 'path', None) or type(self).__name__} ({self.block.path.name})"

    def _fail(self, what: str, exc: BaseException, t: float | None = None) -> FMUError:
        at = f" at t = {t:.6g} s" if t is not None else ""
        last = next((m for m in reversed(self.messages) if m.startswith(("[error]", "[fatal]"))), None)
        reason = str(exc).strip().rstrip(".") or type(exc).__name__
        return FMUError(f"{self._where()}: {what} failed{at}: {reason}" + (f"; FMU says: {last}" if last else ""))

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        label = ["ok", "warning", "discard", "error", "fatal", "pending"][status] if 0 <= status < 6 else str(status)
        if status >= 1:
            text = message.decode("utf-8", "replace") if message else ""
            self.messages.append(f"[{label}] {text}")

    def _accessor(self, typ: str, kind: str) -> tuple[Any, Any]:
        """The fmpy get/set method for an FMI type and the conversion of a float to its values."""
        base = _base_type(typ)
        conv = {"Real": float, "Integer": lambda x: int(round(x)), "Boolean": lambda x: bool(x > 0.5)}[base]
        name = ("Int64" if typ == "Enumeration" else typ) if self._fmi3 else base
        return getattr(self._fmu, kind + name), conv

    def _set(self, items: list[tuple[str, int, str]], values: list[float]) -> None:
        by_type: dict[str, list[tuple[int, float]]] = {}
        for (_, vr, typ), val in zip(items, values):
            by_type.setdefault(typ, []).append((vr, val))
        for typ, sel in by_type.items():
            setter, conv = self._accessor(typ, "set")
            setter([vr for vr, _ in sel], [conv(float(val)) for _, val in sel])

    def _get(self, items: list[tuple[str, int, str]]) -> list[float]:
        out: dict[tuple[str, int], float] = {}
        by_type: dict[str, list[int]] = {}
        for _, vr, typ in items:
            by_type.setdefault(typ, []).append(vr)
        for typ, vrs in by_type.items():
            getter, _ = self._accessor(typ, "get")
            out.update(((typ, vr), float(val)) for vr, val in zip(vrs, getter(vrs)))
        return [out[(typ, vr)] for _, vr, typ in items]

    def _instantiate(self, interface: str, name: str) -> None:
        """Load the binary and instantiate the FMU (``interface``: "CoSimulation" or "ModelExchange")."""
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        from fmpy.fmi3 import FMU3Model, FMU3Slave
        md = self.block._md
        me = interface == "ModelExchange"
        ident = (md.modelExchange if me else md.coSimulation).modelIdentifier
        unzipdir = str(self.block._unzip_directory())
        self.messages.clear()
        try:
            if self._fmi3:
                cls = FMU3Model if me else FMU3Slave
                self._fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=ident, instanceName=name)
                self._fmu.instantiate(logMessage=lambda env, status, cat, msg: self._log(status, cat, msg))
            else:
                from fmpy import calloc, free
                from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
                cb = fmi2CallbackFunctions()
                self._logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self._log(status, cat, msg))
                cb.logger = self._logger
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                try:   # fmpy's proxy expands the printf-style arguments of FMI 2 log messages
                    from ctypes import byref

                    from fmpy.logging import addLoggerProxy
                    addLoggerProxy(byref(cb))
                except Exception:  # pragma: no cover - messages stay unformatted
                    pass
                self._callbacks = cb
                cls = FMU2Model if me else FMU2Slave
                self._fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=ident, instanceName=name)
                self._fmu.instantiate(callbacks=cb)
        except Exception as exc:
            self._fmu = None
            raise self._fail("loading and instantiating the FMU", exc) from None

    def _set_start_values(self) -> None:
        """The parameter overrides and start values of the block (before initialization)."""
        values = {**self.block.overrides, **self.block.start}
        if values:
            vars_ = [self.block._vars[n] for n in values]
            self._set([(v.name, int(v.valueReference), v.type) for v in vars_], list(values.values()))

    def end(self) -> None:
        """Terminate and free the FMU instance (safe to call twice and after a failure)."""
        fmu, self._fmu = self._fmu, None
        if fmu is None:
            return
        try:
            if self._initialized:
                fmu.terminate()
        except Exception:
            pass  # an instance in the error state may refuse terminate; free it anyway
        finally:
            self._initialized = False
            try:
                fmu.freeInstance()
            except Exception:
                pass


class FMUSampledBlock(SampledBlock, FMUInstance):
    """The circuit component of an :class:`FMUBlock` (made by :meth:`FMUBlock.component`).

    Attributes
    ----------
    block : FMUBlock
        The FMU interface.
    step : float
        Communication step [s].
    messages : collections.deque of str
        The FMU's last log messages (warnings and errors).
    """

    partial = True

    def __init__(self, block: FMUBlock) -> None:
        super().__init__()
        self._init_instance(block)
        self.step = float(block.step)
        self.order = block.order
        self._warned_step = False

    # -- SampledBlock hooks ----------------------------------------------------------------------
    #: SampledBlock.end (a no-op) comes first in the method order: the FMU's terminate and free
    end = FMUInstance.end

    def begin(self, t0: float) -> None:
        """Load and instantiate the FMU, set the parameters, run its initialization at ``t0``."""
        if self._fmu is not None:
            self.end()
        self._warned_step = False
        self._instantiate("CoSimulation", self.path or self.block._md.coSimulation.modelIdentifier)
        try:
            self._set_start_values()
            if self._fmi3:
                self._fmu.enterInitializationMode(startTime=t0)
            else:
                self._fmu.setupExperiment(startTime=t0)
                self._fmu.enterInitializationMode()
            self._fmu.exitInitializationMode()
            self._initialized = True
        except Exception as exc:
            err = self._fail("initialization", exc, t0)
            self.end()
            raise err from None

    def exchange(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        """Set the FMU inputs to the circuit's values at ``t`` and return its outputs at ``t``."""
        try:
            self._set(self._inputs, [float(inputs[n]) for n, _, _ in self._inputs])
            values = self._get(self._outputs)
        except Exception as exc:
            raise self._fail("exchanging inputs and outputs", exc, t) from None
        for (name, _, _), value in zip(self._outputs, values):
            if not math.isfinite(value):
                raise FMUError(f"{self._where()}: output {name} is {value} at t = {t:.6g} s")
        return {n: v for (n, _, _), v in zip(self._outputs, values)}

    def read(self, t: float) -> dict[str, float]:
        """The FMU outputs now (after ``doStep``), without setting inputs."""
        try:
            values = self._get(self._outputs)
        except Exception as exc:
            raise self._fail("reading the outputs", exc, t) from None
        return {n: v for (n, _, _), v in zip(self._outputs, values)}

    def advance(self, t: float, h: float) -> StopRequest | None:
        """``doStep(t, h)``; the FMU's request to terminate is returned as a :class:`StopRequest`
        (FMI 2: ``fmi2Discard`` with ``fmi2Terminated``; FMI 3: ``terminateSimulation``), any other
        failed or discarded step raises :class:`FMUError`."""
        if abs(h - self.step) > 1e-9 * self.step and not self._warned_step:
            cs = self.block._md.coSimulation
            if not getattr(cs, "canHandleVariableCommunicationStepSize", True):
                import warnings

                from ..errors import HydronetWarning
                self._warned_step = True
                warnings.warn(HydronetWarning(
                    f"{self._where()}: the last communication step is shortened to {h:.6g} s to end at t_end, but the "
                    "FMU declares canHandleVariableCommunicationStepSize=false; choose t_end a multiple of the step "
                    f"({self.step:g} s) if its result at t_end looks wrong"), stacklevel=4)
        try:
            result = self._fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as exc:
            stop = None if self._fmi3 else self._fmi2_terminated(t)
            if stop is not None:
                return stop
            raise self._fail(f"doStep({t:.6g}, {h:.3g})", exc, t) from None
        if self._fmi3 and result is not None and result[1]:
            reached = float(result[3]) if result[3] is not None else t
            return StopRequest(min(max(reached, t), t + h),
                               f"the FMU {self.block.path.name} asked to terminate (terminateSimulation in "
                               f"fmi3DoStep({t:.6g}, {h:.3g}))" + self._last_message())
        return None

    def _fmi2_terminated(self, t: float) -> StopRequest | None:
        """After a failed FMI 2 doStep: a StopRequest when the FMU says it terminated (fmi2Terminated)."""
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
        try:
            if not self._fmu.getBooleanStatus(fmi2Terminated):
                return None
        except Exception:
            return None
        try:
            reached = float(self._fmu.getRealStatus(fmi2LastSuccessfulTime))
        except Exception:
            reached = t
        return StopRequest(max(reached, t), f"the FMU {self.block.path.name} asked to terminate (fmi2DoStep "
                                            f"returned fmi2Discard with fmi2Terminated)" + self._last_message())

    def _last_message(self) -> str:
        return f"; FMU says: {self.messages[-1]}" if self.messages else ""
