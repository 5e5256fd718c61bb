"""``export``: a compiled system (or a circuit) as a standalone C FMU (FMI 2.0 or 3.0)."""
from __future__ import annotations

import os
import tempfile
import time
import zipfile
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Sequence

from .build import compile_shared_library, platform_folder
from .errors import FMUFileError
from .codegen import generate_sources
from .description import build_description_xml, model_description_xml
from .model import build_export_model, resolve_system
from .structure import dependencies

__all__ = ["export", "ExportInfo", "last_export_info"]

_KINDS = ("ModelExchange", "CoSimulation")
_LAST: dict[str, "ExportInfo"] = {}


@dataclass
class ExportInfo:
    """Timings and facts of the last :func:`export` call (see :func:`last_export_info`)."""

    path: Path
    identifier: str
    guid: str
    cached_binary: bool
    seconds_codegen: float
    seconds_compile: float
    seconds_total: float
    n_variables: int


def last_export_info() -> ExportInfo | None:
    """Facts of the last export in this process (timings, cache hit), or None."""
    return _LAST.get("info")


def export(system_or_circuit: Any, path: str | PathLike, *, fmi_version: str = "2.0",
           kinds: Sequence[str] = _KINDS, outputs: Sequence[str] | None = None, model_name: str | None = None,
           rtol: float = 1e-6, stop_time: float | None = None, description: str = "") -> Path:
    """Export a compiled system, or a circuit, as a standalone C FMU.

    The FMU contains CasADi-generated C for the state derivatives, the outputs, the Jacobians and
    forward-mode directional derivatives; a damped Newton iteration in C for the torn algebraic loops;
    a hand-written FMI wrapper; the time events (``system.f_breaks``) and the parameter checks
    (declaration bounds and ``system.f_check``) as C functions of the parameters, so every parameter
    stays tunable and a value that violates a constraint is refused with the constraint named; for
    Co-Simulation an embedded L-stable Rosenbrock integrator (Rodas3)
    with error control; the Linux binary and ``sources/`` for rebuilding elsewhere.

    Parameters
    ----------
    system_or_circuit : System or Circuit
        A compiled ``hydronet.System``, or a circuit, compiled with ``hydronet.compile``.
    path : str or path-like
        The ``.fmu`` file to write (parent folders are created).
    fmi_version : {"2.0", "3.0"}
        FMI version.
    kinds : sequence of {"ModelExchange", "CoSimulation"}
        Interfaces the FMU provides.
    outputs : sequence of str, optional
        Paths with causality output; default every state, every ``*.p`` / ``*.q`` and every
        RealOutput. All other reported paths are exported as locals.
    model_name : str, optional
        Model name (default ``system.name``); the C model identifier is derived from it.
    rtol : float
        Default tolerance of the CS integrator and of the DefaultExperiment.
    stop_time : float, optional
        DefaultExperiment stop time.
    description : str
        Model description text.

    Returns
    -------
    Path
        The written FMU.

    Raises
    ------
    ValueError
        Unknown FMI version or interface kind, or an output that is a parameter or an input.
    VariableNameError
        An output path that the model does not have.
    UnsupportedFeatureError
        A model feature the exporter cannot carry, e.g. a co-simulated block (names the component).
    BuildError
        The C compiler failed.
    FMUFileError
        ``path`` is a folder, or its folder cannot be created or written (also an ``OSError``); nothing
        is left behind.
    """
    t0 = time.perf_counter()
    if fmi_version not in ("2.0", "3.0"):
        raise ValueError(f"fmi_version must be '2.0' or '3.0', got {fmi_version!r}")
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in _KINDS]
    if bad or not kinds:
        raise ValueError(f"kinds must be a non-empty subset of {_KINDS}, got {kinds!r}")
    if not rtol > 0:
        raise ValueError(f"rtol must be > 0, got {rtol!r}")
    system = resolve_system(system_or_circuit)
    model = build_export_model(system, outputs=outputs, model_name=model_name)
    deps = dependencies(model)
    sources = generate_sources(model, fmi_version=fmi_version, kinds=kinds, rtol=rtol)
    t1 = time.perf_counter()
    library, cached = compile_shared_library(sources.files, sources.compile_units, model.identifier)
    t2 = time.perf_counter()
    xml = model_description_xml(model, deps, fmi_version=fmi_version, guid=sources.guid, kinds=kinds,
                                source_files=sources.compile_units, rtol=rtol, stop_time=stop_time,
                                description=description)
    out = Path(path)
    binary_name = f"binaries/{platform_folder(fmi_version)}/{model.identifier}.so"
    entries: list[tuple[str, bytes]] = [("modelDescription.xml", xml.encode("utf-8"))]
    for name in sorted(sources.files):
        entries.append((f"sources/{name}", sources.files[name].encode("utf-8")))
    if fmi_version.startswith("3"):
        entries.append(("sources/buildDescription.xml",
                        build_description_xml(model, sources.compile_units).encode("utf-8")))
    entries.append((binary_name, library.read_bytes()))
    _write_zip_atomic(out, entries)
    _LAST["info"] = ExportInfo(path=out, identifier=model.identifier, guid=sources.guid, cached_binary=cached,
                               seconds_codegen=t1 - t0, seconds_compile=t2 - t1,
                               seconds_total=time.perf_counter() - t0, n_variables=len(model.variables))
    return out


def _write_zip_atomic(out: Path, entries: list[tuple[str, bytes]]) -> None:
    """Write the ZIP ``out`` atomically: a temporary file in the target folder, renamed on success and
    removed on failure, so ``out`` is either the complete new FMU or untouched.

    Raises
    ------
    FMUFileError
        ``out`` is a folder, or the folder cannot be created or written.
    """
    if out.is_dir():
        raise FMUFileError(f"cannot export to {out}: it is a folder; give a file name such as "
                           f"{out / 'model.fmu'}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FMUFileError(f"cannot export to {out}: the folder {out.parent} cannot be created "
                           f"({exc.strerror or exc}); choose a writable folder") from None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    except OSError as exc:
        raise FMUFileError(f"cannot export to {out}: the folder {out.parent} is not writable "
                           f"({exc.strerror or exc}); choose a writable folder or fix its permissions") from None
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as handle, zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, data in entries:
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                zf.writestr(info, data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise FMUFileError(f"cannot export to {out}: writing failed ({exc.strerror or exc}); check the free "
                           "space and the permissions of the folder") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
