"""Atomic file output, the one mechanism every writer in truckcool uses.

A file appears under its final name only once it is complete: writers get a temporary name
beside the target (same folder, same suffix, so format inference by extension still works) and
the file is renamed onto the target on success (``os.replace`` is atomic on POSIX) or removed on
failure. A killed run therefore never leaves a half-written result behind.

The file gets the permissions an ordinary ``open(path, "w")`` would give it (``0o666`` less the
process umask, e.g. ``-rw-r--r--`` under umask 022), not ``mkstemp``'s private ``0o600``: study
results are meant to be shared.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows.

    Linux reports it in ``/proc/self/status`` (``Umask:`` line, since 4.7). Elsewhere it can
    only be read by setting it (``os.umask``) and restoring it; a lock keeps two threads of
    this module from interleaving that pair, though other code calling ``os.umask`` meanwhile
    could still see the temporary value.

    Returns
    -------
    int
        The umask, e.g. ``0o022``.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path, *, fsync: bool = False,
                suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary file name beside ``path``; rename it onto ``path`` on success.

    ``fsync`` flushes the file to disk before the rename (durable against power loss, for
    records a resumable study relies on). ``suffix`` of the temporary name defaults to the
    target's (so writers that infer the format from it work); a store that lists its records
    by suffix passes another one (e.g. ``".tmp"``) so a killed write is never taken for one.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file (its folder is created).
    fsync : bool
        Flush the file to disk before the rename (durable against power loss).
    suffix : str, optional
        Suffix of the temporary name (default: the target's).

    Yields
    ------
    str
        The temporary file name to write to.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=path.suffix if suffix is None else suffix)
    os.close(fd)
    try:
        yield tmp
        # mkstemp made it 0o600; give it the mode open() would have (after the writer, which
        # may have replaced the file)
        os.chmod(tmp, 0o666 & ~current_umask())
        if fsync:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes(path: str | Path, data: bytes, *, fsync: bool = False,
                suffix: str | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path` for the options).

    Parameters
    ----------
    path : str or pathlib.Path
        Target file (its folder is created).
    data : bytes
        The content.
    fsync : bool
        Flush the file to disk before the rename (durable against power loss).
    suffix : str, optional
        Suffix of the temporary name (see :func:`atomic_path`).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path, fsync=fsync, suffix=suffix) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, fsync: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file (its folder is created).
    text : str
        The content, written as UTF-8.
    fsync : bool
        Flush the file to disk before the rename (durable against power loss).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_bytes(path, text.encode("utf-8"), fsync=fsync)


def save_figure(fig, path: str | Path, **savefig_kw) -> Path:
    """Save a matplotlib figure atomically (and close it, if pyplot manages it).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        Target file (its folder is created).
    **savefig_kw
        Passed to ``Figure.savefig`` (``dpi``, ...).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, **savefig_kw)
    finally:
        import sys

        if "matplotlib.pyplot" in sys.modules:  # a pyplot figure: release it
            sys.modules["matplotlib.pyplot"].close(fig)
    return Path(path)


def json_safe(obj: Any) -> Any:
    """``obj`` with non-finite floats as ``None`` (JSON has none) and numpy scalars as Python's.

    Use before ``json.dumps(..., allow_nan=False)`` so every file is strict JSON.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, floats, numpy scalars, ...

    Returns
    -------
    object
        The same structure, JSON-ready.
    """
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float("inf") else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalar
        return json_safe(obj.item())
    return obj


def json_text(data: Any, *, indent: int | None = 2) -> str:
    """Strict JSON text of ``data``: the one JSON policy of truckcool (non-finite as null).

    Parameters
    ----------
    data : object
        What to serialise (see :func:`json_safe`).
    indent : int or None
        Indentation (None: one line).

    Returns
    -------
    str
        The JSON text.
    """
    return json.dumps(json_safe(data), indent=indent, allow_nan=False)


def write_json(path: str | Path, data: Any, *, indent: int | None = 2,
               fsync: bool = False) -> Path:
    """Write ``data`` as strict JSON (:func:`json_text`) to ``path`` atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file (its folder is created).
    data : object
        What to serialise.
    indent : int or None
        Indentation (None: one line).
    fsync : bool
        Flush the file to disk before the rename (durable against power loss).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_bytes(path, (json_text(data, indent=indent) + "\n").encode("utf-8"),
                       fsync=fsync)
