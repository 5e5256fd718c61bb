"""Checks of the estimators' arguments: every refusal names the path or argument and the fix."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import ModelError, ParameterError, UnknownPathError
from ..system import System
from ..util import suggest

__all__ = ["check_system", "check_params", "check_outputs", "check_time", "check_series", "check_sigmas",
           "check_inputs", "state_or_param"]


def check_system(system: Any, what: str) -> System:
    """Refuse anything but a compiled System without co-simulated blocks."""
    if not isinstance(system, System):
        from ..circuit import Circuit
        if isinstance(system, Circuit):
            raise ModelError(f"{what} needs a compiled system, got the circuit '{system.name}': "
                             "compile it first: system = hn.compile(circuit)")
        raise ModelError(f"{what} needs a compiled System from hn.compile(circuit), got {type(system).__name__}")
    system.refuse_sampled_blocks(what)
    if system.nx == 0:
        raise ModelError(f"{what}: the system {system.name} has no states; nothing to estimate over time")
    return system


def check_params(system: System, params: Any, what: str, with_sigma: bool) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(paths, guesses, sigmas) of ``params`` = ``{path: (guess, sigma)}`` or ``{path: guess}``.

    A guess is range-checked against the parameter's declaration; a sigma must be finite and > 0.
    """
    if params is None:
        params = {}
    if not isinstance(params, Mapping):
        raise ParameterError(f"{what}: params must be a dict of parameter path -> "
                             f"{'(guess, sigma)' if with_sigma else 'guess'}, got {type(params).__name__}")
    paths, guesses, sigmas = [], [], []
    for path, spec in params.items():
        if path not in system.parameters:
            kind = " (a state or output, not a parameter)" if path in system.outputs else ""
            raise UnknownPathError(f"{what}: unknown parameter '{path}'{kind}{suggest(path, system.parameters)}")
        if with_sigma:
            if not (isinstance(spec, (tuple, list)) and len(spec) == 2):
                raise ParameterError(f"{what}: params['{path}'] must be (guess, sigma), got {spec!r}")
            guess, sigma = spec
        else:
            guess, sigma = spec, 1.0
        guess, sigma = _number(guess, f"{what}: guess of {path}"), _number(sigma, f"{what}: sigma of {path}")
        why = system.declarations[path].violation(guess)
        if why:
            raise ParameterError(f"{what}: guess of {path} {why}")
        if not sigma > 0:
            raise ParameterError(f"{what}: sigma of {path} must be > 0, got {sigma!r}")
        paths.append(path)
        guesses.append(guess)
        sigmas.append(sigma)
    return paths, np.array(guesses, dtype=float), np.array(sigmas, dtype=float)


def check_outputs(system: System, outputs: Any, what: str) -> list[str]:
    """Measured output paths: a non-empty list of distinct paths of ``system.outputs``."""
    if isinstance(outputs, str):
        outputs = [outputs]
    outputs = list(outputs or [])
    if not outputs:
        raise ParameterError(f"{what}: no measured outputs given; name at least one path of system.outputs")
    for path in outputs:
        if path not in system._output_index:
            raise UnknownPathError(f"{what}: unknown output '{path}'{suggest(str(path), system.outputs)}")
    if len(set(outputs)) != len(outputs):
        raise ParameterError(f"{what}: an output is listed twice in {outputs}")
    return outputs


def check_sigmas(outputs: list[str], sigmas: Any, what: str, name: str = "measurement_noise") -> np.ndarray:
    """Standard deviations for each of ``outputs`` from the dict ``sigmas`` (each finite and > 0)."""
    if not isinstance(sigmas, Mapping):
        raise ParameterError(f"{what}: {name} must be a dict of output path -> sigma, got {type(sigmas).__name__}")
    extra = [p for p in sigmas if p not in outputs]
    if extra:
        raise UnknownPathError(f"{what}: {name} names '{extra[0]}', which is not a measured output"
                               f"{suggest(str(extra[0]), outputs)}; outputs: {', '.join(outputs)}")
    out = []
    for path in outputs:
        if path not in sigmas:
            raise ParameterError(f"{what}: {name} has no sigma for the measured output '{path}'")
        v = _number(sigmas[path], f"{what}: {name}['{path}']")
        if not v > 0:
            raise ParameterError(f"{what}: {name}['{path}'] must be > 0, got {v!r}")
        out.append(v)
    return np.array(out, dtype=float)


def check_time(t: Any, what: str) -> np.ndarray:
    """Sample times: 1-D, finite, at least two, strictly increasing."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: t must be an array of times [s]") from None
    if arr.ndim != 1 or arr.size < 2:
        raise ParameterError(f"{what}: t must be a 1-D array of at least two times [s], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        k = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ParameterError(f"{what}: t[{k}] = {arr[k]!r} is not finite")
    steps = np.diff(arr)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ParameterError(f"{what}: t is not strictly increasing: t[{k}] = {arr[k]!r} s, "
                             f"t[{k + 1}] = {arr[k + 1]!r} s; sort the samples and drop repeated times")
    return arr


def check_series(data: Any, paths: list[str], n: int, what: str, name: str = "y",
                 allow_nan: bool = True, known: list[str] | None = None) -> np.ndarray:
    """``(n, len(paths))`` array of the series ``data[path]`` (each of length ``n``).

    NaN marks a missing sample when ``allow_nan``; inf is always refused. Keys of ``data`` that are
    not in ``paths`` are refused (a misspelt path would otherwise be silently ignored).
    """
    if not isinstance(data, Mapping):
        raise ParameterError(f"{what}: {name} must be a dict of path -> array, got {type(data).__name__}")
    for key in data:
        if key not in paths:
            raise UnknownPathError(f"{what}: {name} has the series '{key}', which is not among {', '.join(paths)}"
                                   f"{suggest(str(key), known or paths)}")
    out = np.empty((n, len(paths)))
    for j, path in enumerate(paths):
        if path not in data:
            raise ParameterError(f"{what}: {name} has no series for '{path}'")
        try:
            arr = np.asarray(data[path], dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{what}: {name}['{path}'] must be an array of numbers") from None
        if arr.shape != (n,):
            raise ParameterError(f"{what}: {name}['{path}'] has shape {arr.shape}, but t has {n} samples")
        bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise ParameterError(f"{what}: {name}['{path}'][{k}] = {arr[k]!r} is not finite"
                                 + ("; use NaN for a missing sample" if allow_nan else ""))
        out[:, j] = arr
    return out


def check_inputs(system: System, constant: Any, series: Any, n: int, what: str) -> np.ndarray:
    """Input values at each sample, shape ``(n, nu)``: constants by path, overridden by series by path."""
    u = np.tile(system.input_vector(constant or {}), (n, 1))
    if series is None:
        return u
    if not isinstance(series, Mapping):
        raise ParameterError(f"{what}: u must be a dict of input path -> array, got {type(series).__name__}")
    for path in series:
        if path not in system.inputs:
            raise UnknownPathError(f"{what}: '{path}' is not an external input{suggest(str(path), system.inputs)}; "
                                   f"inputs: {', '.join(system.inputs) or 'none'}")
    rows = check_series(series, list(series), n, what, name="u", allow_nan=False)
    for j, path in enumerate(series):
        u[:, system.inputs.index(path)] = rows[:, j]
    return u


def state_or_param(system: System, path: str, params: list[str], what: str) -> None:
    """Refuse a path that is neither a state (or alias of one) nor an estimated parameter."""
    if system.state_of(path) is None and path not in params:
        raise UnknownPathError(f"{what}: '{path}' is neither a state nor an estimated parameter"
                               f"{suggest(path, system.states + params)}")


def _number(value: Any, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ParameterError(f"{what}: must be finite, got {v!r}")
    return v
