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
from functools import cache
from pathlib import Path

import casadi as ca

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
