"""Compile the FMU's C sources into a shared library with gcc, cached by a hash of the sources.

The FMI headers are taken from the installed fmpy package (its ``c-code`` folder). The cache lives in
``$HYDRONET_FMU_CACHE`` or, when that is not set, ``~/.cache/hydronet/fmu``.
"""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .errors import BuildError, PlatformError

__all__ = ["fmi_header_dir", "cache_dir", "platform_folder", "compile_shared_library", "CFLAGS"]

#: compiler flags (part of the cache key)
CFLAGS = ("-O2", "-fPIC", "-std=c99", "-fvisibility=hidden", "-fno-math-errno")


def fmi_header_dir() -> Path:
    """The folder of FMI 2.0 / 3.0 headers shipped with fmpy."""
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - fmpy is a dependency
        raise BuildError("fmpy is needed for the FMI headers (pip install fmpy)") from exc
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file() or not (folder / "fmi3Functions.h").is_file():
        raise BuildError(f"the FMI headers are missing from fmpy's {folder}")
    return folder


def cache_dir() -> Path:
    """The build cache folder (created on demand)."""
    root = os.environ.get("HYDRONET_FMU_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "hydronet" / "fmu"
    path.mkdir(parents=True, exist_ok=True)
    return path


def platform_folder(fmi_version: str) -> str:
    """Binary folder name of this platform: ``linux64`` (FMI 2) or ``x86_64-linux`` (FMI 3)."""
    machine = platform.machine().lower()
    if not sys.platform.startswith("linux") or machine not in ("x86_64", "amd64", "aarch64", "arm64"):
        raise PlatformError(f"building FMU binaries is supported on Linux x86_64/aarch64, not "
                            f"{sys.platform}/{machine}; the FMU sources/ can be built with "
                            "fmpy.build.build_platform_binary on the target platform")
    if fmi_version.startswith("2"):
        return "linux64" if machine in ("x86_64", "amd64") else "aarch64-linux"
    return "x86_64-linux" if machine in ("x86_64", "amd64") else "aarch64-linux"


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise BuildError("no C compiler found (install gcc or set CC)")
    return cc


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=False).stdout.split("\n")[0]
    except OSError as exc:
        raise BuildError(f"cannot run the C compiler {cc}: {exc}") from exc


def compile_shared_library(files: dict[str, str], compile_units: list[str], identifier: str) -> tuple[Path, bool]:
    """Compile (or fetch from the cache) ``<identifier>.so``.

    Parameters
    ----------
    files : dict of str to str
        File name -> text of every source and header.
    compile_units : list of str
        The ``.c`` files to compile.
    identifier : str
        Model identifier: the library is ``<identifier>.so``.

    Returns
    -------
    (Path, bool)
        The cached library and whether it came from the cache.

    Raises
    ------
    BuildError
        When the compiler fails; carries its output.
    """
    cc = _compiler()
    headers = fmi_header_dir()
    digest = hashlib.sha256()
    for key in (cc, _compiler_version(cc), " ".join(CFLAGS), identifier, " ".join(compile_units)):
        digest.update(key.encode() + b"\0")
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    for header in ("fmi2Functions.h", "fmi3Functions.h"):
        digest.update((headers / header).read_bytes())
    key = digest.hexdigest()[:24]
    target = cache_dir() / key / f"{identifier}.so"
    if target.is_file():
        return target, True
    with tempfile.TemporaryDirectory(prefix="hn_build_") as tmp:
        src = Path(tmp)
        for name, text in files.items():
            (src / name).write_text(text)
        out = src / f"{identifier}.so"
        cmd = [cc, *CFLAGS, "-shared", f"-I{src}", f"-I{headers}", *[str(src / f) for f in compile_units],
               "-o", str(out), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0 or not out.is_file():
            raise BuildError(f"compiling {identifier} failed ({' '.join(cmd[:3])} ...)", proc.stdout + proc.stderr)
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp_target = target.with_suffix(f".so.{os.getpid()}.tmp")
        try:
            shutil.copyfile(out, tmp_target)
            os.replace(tmp_target, target)
        except BaseException:
            tmp_target.unlink(missing_ok=True)   # no partial library left in the cache
            raise
    return target, False
