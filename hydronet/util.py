"""Small helpers shared by several stages."""
from __future__ import annotations

import difflib
import os
import tempfile
from contextlib import contextmanager
from os import PathLike
from pathlib import Path
from typing import Any, Iterable, Iterator

__all__ = ["suggest", "atomic_write", "save_figure"]


def suggest(name: str, known: Iterable[str], n: int = 3) -> str:
    """Text ' (did you mean: a, b?)' listing close matches of ``name`` among ``known``, or ''."""
    close = difflib.get_close_matches(name, list(known), n=n, cutoff=0.5)
    return f" (did you mean: {', '.join(close)}?)" if close else ""


@contextmanager
def atomic_write(path: str | PathLike, what: str, error: type | None = None) -> Iterator[Path]:
    """Write a file atomically: yield a temporary path beside ``path``; on success it replaces
    ``path`` (``os.replace``), on any failure it is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or path-like
        The file to write; its folder is created when missing.
    what : str
        What is written, for messages ("the CSV of result pcv").
    error : type, optional
        The exception class raised for file-system problems (default ``hydronet.errors.FileError``;
        any ``HydronetError`` that is also an ``OSError``).

    Raises
    ------
    FileError
        ``path`` is a folder, its folder cannot be created, or it is not writable (path named).
    """
    if error is None:
        from .errors import FileError as error
    target = Path(path)
    if target.is_dir():
        raise error(f"cannot write {what} to {target}: it is a directory; give a file name inside it, such as "
                    f"{target / ('out' + (target.suffix or '.dat'))}")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    except OSError as exc:
        raise error(f"cannot write {what} to {target}: {exc.strerror or exc}; choose a writable folder") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)      # mkstemp makes 0600; results are ordinary files (as FMU export writes them)
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, error):
            raise
        raise error(f"cannot write {what} to {target}: {exc.strerror or exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def save_figure(fig: Any, file: str | PathLike, what: str, dpi: int = 120, error: type | None = None) -> Path:
    """``fig.savefig`` through :func:`atomic_write`; the format follows the suffix (default PNG)."""
    target = Path(file)
    with atomic_write(target, what, error) as tmp:
        fig.savefig(tmp, dpi=dpi, format=target.suffix.lstrip(".").lower() or "png")
    return target

