"""Atomic file output, the one mechanism every writer in truckcool uses.

A file appears under its final name only once it is complete: writers get a temporary name
beside the target (same folder, same suffix, so format inference by extension still works) and
the file is renamed onto the target on success (``os.replace`` is atomic on POSIX) or removed on
failure. A killed run therefore never leaves a half-written result behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def atomic_path(path: str | Path, *, fsync: bool = False,
                suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary file name beside ``path``; rename it onto ``path`` on success.

    ``fsync`` flushes the file to disk before the rename (durable against power loss, for
    records a resumable study relies on). ``suffix`` of the temporary name defaults to the
    target's (so writers that infer the format from it work); a store that lists its records
    by suffix passes another one (e.g. ``".tmp"``) so a killed write is never taken for one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=path.suffix if suffix is None else suffix)
    os.close(fd)
    try:
        yield tmp
        if fsync:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes(path: str | Path, data: bytes, *, fsync: bool = False,
                suffix: str | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path` for the options)."""
    with atomic_path(path, fsync=fsync, suffix=suffix) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, fsync: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"), fsync=fsync)


def save_figure(fig, path: str | Path, **savefig_kw) -> Path:
    """Save a matplotlib figure atomically (and close it, if pyplot manages it)."""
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
    """Strict JSON text of ``data``: the one JSON policy of truckcool (non-finite as null)."""
    return json.dumps(json_safe(data), indent=indent, allow_nan=False)


def write_json(path: str | Path, data: Any, *, indent: int | None = 2,
               fsync: bool = False) -> Path:
    """Write ``data`` as strict JSON (:func:`json_text`) to ``path`` atomically."""
    return write_bytes(path, (json_text(data, indent=indent) + "\n").encode("utf-8"),
                       fsync=fsync)
