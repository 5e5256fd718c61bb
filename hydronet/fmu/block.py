"""``FMUBlock``: an FMU as a block of a circuit (its inputs and outputs become signal ports).

Status: the FMU's interface is read and checked (file, platform binary, names, causalities), and the
port table is built. Embedding the FMU into a compiled circuit needs engine support that does not
exist yet; :meth:`FMUBlock.component` says exactly what is missing instead of failing obscurely.
"""
from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

from .check import read_model_description_xml, require_binary
from .errors import UnsupportedFeatureError, VariableNameError

__all__ = ["FMUBlock", "FMUPort"]


@dataclass(frozen=True)
class FMUPort:
    """One signal of the FMU interface: its FMU name, the port name in the circuit, unit and start."""

    fmu_name: str
    port: str
    causality: str
    unit: str
    start: float | None


def _port_name(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_") or "signal"


class FMUBlock:
    """An FMU used as a block in a circuit.

    Parameters
    ----------
    path : str or path-like
        The FMU (FMI 2.0 or 3.0, Co-Simulation or Model Exchange).
    parameters : dict of str to float, optional
        Values for FMU parameters (by FMU name).

    Attributes
    ----------
    inputs, outputs : list of FMUPort
        Become ``RealInput`` / ``RealOutput`` ports (dots in names turn into ``_``).
    parameters : dict of str to float
        Parameter start values, with the overrides applied.

    Raises
    ------
    NotAnFMUError, PlatformError
        The file is not an FMU, or has no binary for this platform.
    VariableNameError
        A parameter override that the FMU does not have.
    """

    def __init__(self, path: str | PathLike, parameters: dict[str, float] | None = None) -> None:
        self.path = Path(path)
        root = ET.parse(io.BytesIO(read_model_description_xml(self.path))).getroot()
        self.model_identifiers = require_binary(self.path)
        self.fmi_version = root.get("fmiVersion", "")
        fmi3 = self.fmi_version.startswith("3")
        self.kinds = [k for k in ("CoSimulation", "ModelExchange") if root.find(k) is not None]
        self.inputs: list[FMUPort] = []
        self.outputs: list[FMUPort] = []
        self.parameters: dict[str, float] = {}
        mv = root.find("ModelVariables")
        for el in (list(mv) if mv is not None else []):
            if fmi3:
                typed, kind = el, el.tag
            else:
                typed = next(iter(el), None)
                kind = typed.tag if typed is not None else ""
            if kind not in ("Real", "Float64", "Float32"):
                continue
            name, causality = el.get("name", ""), el.get("causality", "local")
            start = typed.get("start") if typed is not None else None
            unit = (typed.get("unit") if typed is not None else None) or ""
            value = float(start) if start is not None else None
            if causality == "input":
                self.inputs.append(FMUPort(name, _port_name(name), causality, unit, value))
            elif causality == "output":
                self.outputs.append(FMUPort(name, _port_name(name), causality, unit, value))
            elif causality == "parameter" and value is not None:
                self.parameters[name] = value
        for key, value in (parameters or {}).items():
            if key not in self.parameters:
                import difflib
                close = difflib.get_close_matches(key, list(self.parameters), n=3)
                raise VariableNameError(f"{self.path.name} has no parameter '{key}'"
                                        + (f" (did you mean {', '.join(close)}?)" if close else ""))
            self.parameters[key] = float(value)

    def __repr__(self) -> str:
        return (f"<FMUBlock {self.path.name} (FMI {self.fmi_version}): {len(self.inputs)} inputs, "
                f"{len(self.outputs)} outputs>")

    def component(self):
        """The block as a circuit component.

        Raises
        ------
        UnsupportedFeatureError
            Always, for now: the engine compiles circuits into pure CasADi SX expressions, and an FMU
            is a black box (a C library with its own state and, for CS, its own integrator).
        """
        raise UnsupportedFeatureError(
            f"FMUBlock({self.path.name}): the engine cannot embed an FMU yet. It needs either "
            "(a) Model Exchange: a component kind whose equations are an external function "
            "(CasADi Callback or ca.external, i.e. MX instead of SX) with its own state vector "
            "appended to x, derivatives from fmi2GetDerivatives and a Jacobian from "
            "fmi2GetDirectionalDerivative; or (b) Co-Simulation: a sampled block, i.e. solver support "
            "for a fixed communication step at which the circuit is stopped, inputs are handed to "
            "doStep and the outputs held constant until the next step.")
