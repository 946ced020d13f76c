"""Compiling CasADi functions to native code, cached on disk.

Owns the one place where a symbolic function becomes machine code: generate C, compile it with
the system C compiler, load it with ``casadi.external``. The library is cached under
``$TRUCKCOOL_CACHE_DIR`` (default ``~/.cache/truckcool``) keyed by a hash of the generated source,
so a change of the model recompiles and an unchanged one loads at once; concurrent processes
write through a temporary file and an atomic rename. Without a compiler, or with
``TRUCKCOOL_NO_COMPILE=1``, the function runs in CasADi's virtual machine instead: slower,
same numbers (tests compare both).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import cache, lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

_CFLAGS = ("-O2", "-fPIC", "-shared")


def cache_dir() -> Path:
    return Path(os.environ.get("TRUCKCOOL_CACHE_DIR", Path.home() / ".cache" / "truckcool"))


@cache
def _compiler() -> str | None:
    if os.environ.get("TRUCKCOOL_NO_COMPILE", "") not in ("", "0"):
        return None
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def compiled(fun: ca.Function) -> ca.Function:
    """``fun`` as native code (same name, inputs and outputs), or ``fun`` itself if no compiler."""
    lib = library(fun)
    return fun if lib is None else ca.external(fun.name(), str(lib))


def library(fun: ca.Function) -> Path | None:
    """Path of the cached shared library of ``fun`` (compiled if needed); None without a compiler.

    For callers that load the generated C entry point themselves (e.g. through ctypes, to avoid
    the per-call cost of ``casadi.external`` from Python).
    """
    cc = _compiler()
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        src_name = f"{fun.name()}.c"
        gen = ca.CodeGenerator(src_name, {"with_header": False})
        gen.add(fun)
        gen.generate(tmp + os.sep)
        c_file = Path(tmp) / src_name
        source = c_file.read_bytes()
        digest = hashlib.sha256(source + " ".join(_CFLAGS).encode()).hexdigest()[:16]
        lib = cache_dir() / f"{fun.name()}-{digest}.so"
        if not lib.exists():
            lib.parent.mkdir(parents=True, exist_ok=True)
            part = Path(tmp) / "out.so"
            try:
                subprocess.run([cc, *_CFLAGS, str(c_file), "-o", str(part), "-lm"], check=True,
                               capture_output=True)
            except (OSError, subprocess.CalledProcessError):
                return None
            staged = lib.with_suffix(f".{os.getpid()}.tmp")
            shutil.copyfile(part, staged)
            os.replace(staged, lib)
    return lib


_DIRECT_BELOW = 256
_CHUNK = 4096


@lru_cache(maxsize=64)
def _mapped(fun: ca.Function, shared: tuple[int, ...]) -> ca.Function:
    return fun.map(f"{fun.name()}_map", "serial", _CHUNK, list(shared), [])


def evaluate_columns(fun: ca.Function, *args, shared: tuple[int, ...] = ()) -> list[np.ndarray]:
    """Evaluate ``fun`` at many points; each argument holds one point per column.

    Arguments whose index is in ``shared`` (e.g. a parameter vector) are the same for every
    point. CasADi's implicit column repetition evaluates point by point from Python's side;
    a ``map`` over fixed chunks is several times faster for long series (a 9.7 h day at 1 Hz).
    Returns one (n_out, N) array per output of ``fun``.
    """
    cols = [np.atleast_2d(np.asarray(a, dtype=float)) for a in args]
    n = max(c.shape[1] for i, c in enumerate(cols) if i not in shared)
    if n < _DIRECT_BELOW:
        res = fun(*cols)
        res = res if isinstance(res, tuple) else (res,)
        return [np.asarray(r, dtype=float).reshape(-1, n) for r in res]
    mapped = _mapped(fun, tuple(shared))
    pad = (-n) % _CHUNK
    padded = [c if i in shared else np.pad(c, ((0, 0), (0, pad)), mode="edge")
              for i, c in enumerate(cols)]
    pieces = []
    for start in range(0, n + pad, _CHUNK):
        chunk = [c if i in shared else c[:, start:start + _CHUNK] for i, c in enumerate(padded)]
        res = mapped(*chunk)
        pieces.append(res if isinstance(res, tuple) else (res,))
    return [np.hstack([np.asarray(p[j], dtype=float) for p in pieces])[:, :n]
            for j in range(len(pieces[0]))]
