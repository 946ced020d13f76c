"""Compiling CasADi functions to native code, cached on disk, safely under concurrency.

Owns the one place where a symbolic function becomes machine code: generate C, compile it with
the system C compiler, load it with ``casadi.external``. Libraries live in :func:`cache_dir`
(``$TRUCKCOOL_CACHE_DIR``, default ``~/.cache/truckcool``) as ``<name>-<key>.so``; the key
hashes everything the machine code depends on: the generated C source, the compiler flags, the
compiler's identity (resolved path and first line of ``--version``), the CPU architecture and
the CasADi version. A changed model, compiler or CasADi therefore recompiles; an unchanged one
loads at once.

Concurrency (threads of a process, processes of a pool, Dask workers sharing a home directory):

* one compile per key: a per-key thread lock inside a process and an ``flock`` on
  ``<name>-<key>.lock`` across processes; whoever waited finds the library built and loads it;
* every compiler run writes a unique staging file (``mkstemp``) renamed onto the library
  (``os.replace`` is atomic), so no one ever loads a half-written library;
* a process that loaded a library holds a shared ``flock`` on ``<name>-<key>.use`` until it
  exits: the library is *in use* and no eviction or ``truckcool cache clear`` removes it;
* the cache is bounded (:func:`cache_limit_bytes`, ``$TRUCKCOOL_CACHE_MAX_MB``, default
  500 MB): after each compile the least recently used libraries not in use are removed until
  the total fits;
* :func:`compile_notice` registers a callback told before each compile (the CLI prints
  "compiling the NMPC solver..." with it);
* every compile appends a line to ``compile.log`` in the cache (time, host, pid, library,
  seconds), which ``truckcool cache info`` counts.

Falling back to CasADi's virtual machine (slower, same numbers; tests compare both):

* ``TRUCKCOOL_NO_COMPILE=1``: the user chose it; silent;
* no C compiler found (``$CC``, else ``gcc``, else ``cc``): one :class:`CompileWarning` per
  process, since every function is then several times slower;
* a compile that fails: one :class:`CompileWarning` per function name, with the compiler's
  first line of error output; the failure is remembered for the process (no retry per call).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import platform
import shlex
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import cache, lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from truckcool.errors import InputError
from truckcool.fileio import current_umask

_CFLAGS = ("-O2", "-fPIC", "-shared")

CACHE_MAX_MB_ENV = "TRUCKCOOL_CACHE_MAX_MB"
DEFAULT_CACHE_MAX_MB = 500.0
"""Default bound of the library cache, MB (10^6 bytes); a library is typically 20 kB-2 MB."""

COMPILE_LOG = "compile.log"
"""File in the cache to which every compile appends one line."""

_STALE_STAGING_S = 3600.0  # a staging file this old belongs to a killed compile


class CompileWarning(RuntimeWarning):
    """A CasADi function runs in CasADi's virtual machine because it could not be compiled."""


class _CompileError(Exception):
    """Compiling failed; the message is what the warning shows."""


def cache_dir() -> Path:
    """The library cache: ``$TRUCKCOOL_CACHE_DIR``, default ``~/.cache/truckcool``.

    Returns
    -------
    pathlib.Path
        The folder (not created here).
    """
    return Path(os.environ.get("TRUCKCOOL_CACHE_DIR", Path.home() / ".cache" / "truckcool"))


def cache_limit_bytes() -> int:
    """Size bound of the cache from ``$TRUCKCOOL_CACHE_MAX_MB`` (default 500 MB).

    Raises
    ------
    InputError
        The variable is not a non-negative number.

    Returns
    -------
    int
        The bound, bytes.
    """
    raw = os.environ.get(CACHE_MAX_MB_ENV, "").strip()
    if not raw:
        return int(DEFAULT_CACHE_MAX_MB * 1e6)
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not mb >= 0:  # also rejects nan
        raise InputError(f"{CACHE_MAX_MB_ENV}={raw!r}: need a size in MB >= 0 "
                         f"(e.g. {CACHE_MAX_MB_ENV}=500)")
    return int(mb * 1e6)


@dataclass(frozen=True)
class _Compiler:
    command: tuple[str, ...]  # resolved executable, then any words that came with $CC
    identity: str             # realpath and first line of --version


def _compile_disabled() -> bool:
    return os.environ.get("TRUCKCOOL_NO_COMPILE", "") not in ("", "0")


@cache
def _find_compiler(cc_env: str, path_env: str) -> _Compiler | None:
    words = shlex.split(cc_env)
    for cand in ([words] if words else []) + [["gcc"], ["cc"]]:
        exe = shutil.which(cand[0], path=path_env)
        if exe is None:
            continue
        try:
            out = subprocess.run([exe, *cand[1:], "--version"], capture_output=True, text=True,
                                 timeout=60)
            lines = (out.stdout or out.stderr).strip().splitlines()
            first = lines[0] if lines else ""
        except (OSError, subprocess.SubprocessError):
            first = ""
        return _Compiler((exe, *cand[1:]), f"{os.path.realpath(exe)} | {first}")
    return None


def _compiler() -> _Compiler | None:
    """The C compiler to use, or None (disabled or none found)."""
    if _compile_disabled():
        return None
    return _find_compiler(os.environ.get("CC", ""), os.environ.get("PATH", os.defpath))


_state_lock = threading.Lock()
_key_locks: dict[str, threading.Lock] = {}
_in_use: dict[str, int] = {}   # library path -> fd holding its shared .use lock until exit
_failed: set[str] = set()      # library paths whose compile failed in this process
_warned: set[str] = set()      # function names (or the no-compiler marker) warned about

_NO_COMPILER = "<no compiler>"


def _warn_once(name: str, message: str) -> None:
    with _state_lock:
        if name in _warned:
            return
        _warned.add(name)
    warnings.warn(message, CompileWarning, stacklevel=4)


def _key_lock(lib: Path) -> threading.Lock:
    with _state_lock:
        return _key_locks.setdefault(str(lib), threading.Lock())


def _locked_fd(path: Path, op: int) -> int | None:
    """Open ``path`` (created if absent) and ``flock`` it with ``op``; return the descriptor.

    With ``LOCK_NB`` returns None if someone else holds it. If the file was removed or replaced
    while we waited (an eviction deletes lock files while holding them), lock the new one, so
    that two holders never lock two different files of the same name.
    """
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, op)
        except BlockingIOError:
            os.close(fd)
            return None
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _source(fun: ca.Function) -> bytes:
    with tempfile.TemporaryDirectory(prefix="truckcool-gen-") as tmp:
        name = f"{fun.name()}.c"
        gen = ca.CodeGenerator(name, {"with_header": False})
        gen.add(fun)
        gen.generate(tmp + os.sep)
        return (Path(tmp) / name).read_bytes()


def _key(source: bytes, cc: _Compiler) -> str:
    h = hashlib.sha256()
    for part in (source, " ".join(_CFLAGS).encode(), " ".join(cc.command[1:]).encode(),
                 cc.identity.encode(), platform.machine().encode(), ca.__version__.encode()):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()[:16]


_compile_listeners: list[Callable[[str], None]] = []


@contextmanager
def compile_notice(callback: Callable[[str], None]) -> Iterator[None]:
    """Call ``callback(name)`` whenever a function is about to be compiled (not in the disk
    cache yet) inside the ``with`` block: the CLI tells the user why the first run waits.

    Parameters
    ----------
    callback : callable
        Gets the CasADi function's name; called in the compiling thread, before the compiler
        runs (a library another process is compiling, or one already cached, calls nothing).

    Yields
    ------
    None
        Inside the block the callback is registered; it is removed on leaving it (also on
        an exception).
    """
    with _state_lock:
        _compile_listeners.append(callback)
    try:
        yield
    finally:
        with _state_lock:
            _compile_listeners.remove(callback)


def compiled(fun: ca.Function) -> ca.Function:
    """``fun`` as native code (same name, inputs and outputs), or ``fun`` itself if it cannot be.

    See the module docstring for when it falls back to ``fun`` and what it warns.

    Parameters
    ----------
    fun : casadi.Function
        The function to compile.

    Returns
    -------
    casadi.Function
        The compiled function (loaded from the cache), or ``fun``.
    """
    lib = library(fun)
    return fun if lib is None else ca.external(fun.name(), str(lib))


def library(fun: ca.Function) -> Path | None:
    """Path of the cached shared library of ``fun`` (compiled if needed), or None.

    For callers that load the generated C entry point themselves (e.g. through ctypes, to avoid
    the per-call cost of ``casadi.external`` from Python). None without a compiler, with
    ``TRUCKCOOL_NO_COMPILE=1`` or when compiling failed (then with a :class:`CompileWarning`).
    The library stays in use, safe from eviction, for the life of this process.

    Parameters
    ----------
    fun : casadi.Function
        The function.

    Returns
    -------
    pathlib.Path or None
        The shared library.
    """
    cc = _compiler()
    if cc is None:
        if not _compile_disabled():
            _warn_once(_NO_COMPILER, "no C compiler found ($CC, gcc, cc): CasADi functions run "
                       "in CasADi's virtual machine, several times slower; install gcc or set "
                       "CC, or set TRUCKCOOL_NO_COMPILE=1 to choose the virtual machine quietly")
        return None
    name = fun.name()
    source = _source(fun)
    lib = cache_dir() / f"{name}-{_key(source, cc)}.so"
    with _key_lock(lib):
        if str(lib) in _in_use and lib.exists():
            return lib
        if str(lib) in _failed:
            return None
        try:
            _load_or_compile(name, lib, source, cc)
        except _CompileError as err:
            _failed.add(str(lib))
            _warn_once(name, f"compiling CasADi function '{name}' failed ({err}); it runs in "
                       "CasADi's virtual machine instead (same numbers, several times slower)")
            return None
    return lib


def _load_or_compile(name: str, lib: Path, source: bytes, cc: _Compiler) -> None:
    """Make ``lib`` exist and mark it in use by this process (shared lock on its .use file)."""
    root = lib.parent
    try:
        root.mkdir(parents=True, exist_ok=True)
        # blocks only while an eviction is removing this very library
        use_fd = _locked_fd(lib.with_suffix(".use"), fcntl.LOCK_SH)
    except OSError as err:
        raise _CompileError(f"cache {root} not usable: {err}") from None
    try:
        built = False
        if not lib.exists():
            build_fd = _locked_fd(lib.with_suffix(".lock"), fcntl.LOCK_EX)
            try:
                if not lib.exists():  # not built by whoever held the lock before us
                    with _state_lock:
                        listeners = list(_compile_listeners)
                    for listener in listeners:
                        listener(name)
                    _compile(name, lib, source, cc)
                    built = True
            finally:
                os.close(build_fd)
        os.utime(lib)  # least-recently-used order for eviction
        if built:
            evict(cache_limit_bytes())
    except OSError as err:
        os.close(use_fd)
        raise _CompileError(f"cache {root} not usable: {err}") from None
    except BaseException:
        os.close(use_fd)
        raise
    with _state_lock:
        old = _in_use.pop(str(lib), None)
        _in_use[str(lib)] = use_fd
    if old is not None:
        os.close(old)


def _compile(name: str, lib: Path, source: bytes, cc: _Compiler) -> None:
    t0 = time.perf_counter()
    fd, staging = tempfile.mkstemp(dir=lib.parent, prefix=f".{lib.stem}.", suffix=".so.tmp")
    os.close(fd)
    try:
        with tempfile.TemporaryDirectory(prefix="truckcool-cc-") as tmp:
            c_file = Path(tmp) / f"{name}.c"
            c_file.write_bytes(source)
            try:
                proc = subprocess.run([*cc.command, *_CFLAGS, str(c_file), "-o", staging, "-lm"],
                                      capture_output=True, text=True)
            except OSError as err:
                raise _CompileError(f"cannot run {cc.command[0]}: {err}") from None
        if proc.returncode != 0:
            lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
            first = lines[0] if lines else "no error output"
            raise _CompileError(f"{cc.command[0]} exit status {proc.returncode}: {first}")
        os.chmod(staging, 0o777 & ~current_umask())
        os.replace(staging, lib)
    finally:
        Path(staging).unlink(missing_ok=True)
    line = (f"{datetime.now(UTC).isoformat(timespec='milliseconds')} {socket.gethostname()} "
            f"pid={os.getpid()} {lib.name} {time.perf_counter() - t0:.3f}s\n")
    log = os.open(lib.parent / COMPILE_LOG, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(log, line.encode())  # one short O_APPEND write: lines never interleave
    finally:
        os.close(log)


def _remove_if_unused(lib: Path) -> bool:
    """Remove ``lib`` and its lock files unless a process uses or builds it; True if removed."""
    use_fd = _locked_fd(lib.with_suffix(".use"), fcntl.LOCK_EX | fcntl.LOCK_NB)
    if use_fd is None:
        return False
    try:
        build_fd = _locked_fd(lib.with_suffix(".lock"), fcntl.LOCK_EX | fcntl.LOCK_NB)
        if build_fd is None:
            return False
        try:
            lib.unlink(missing_ok=True)
            lib.with_suffix(".lock").unlink(missing_ok=True)
        finally:
            os.close(build_fd)
        lib.with_suffix(".use").unlink(missing_ok=True)
    finally:
        os.close(use_fd)
    return True


def _libraries(root: Path) -> list[tuple[float, int, Path]]:
    out = []
    for p in root.glob("*.so"):
        try:
            st = p.stat()
        except FileNotFoundError:  # removed meanwhile
            continue
        out.append((st.st_mtime, st.st_size, p))
    return sorted(out)


def _remove_stale_staging(root: Path) -> None:
    """Remove staging files of compiles killed long ago and lock files of failed compiles."""
    now = time.time()
    for p in root.glob(".*.so.tmp"):
        try:
            if now - p.stat().st_mtime > _STALE_STAGING_S:
                p.unlink()
        except FileNotFoundError:
            pass
    for lock in [*root.glob("*.use"), *root.glob("*.lock")]:
        lib = lock.with_suffix(".so")
        if not lib.exists():
            _remove_if_unused(lib)  # only if no process is building or using it


def evict(limit_bytes: int) -> list[Path]:
    """Remove least recently used libraries not in use until the cache holds ``limit_bytes``.

    Returns the removed libraries. Also removes staging files of compiles killed long ago.

    Parameters
    ----------
    limit_bytes : int
        Size the cache is brought down to, bytes.

    Returns
    -------
    list of pathlib.Path
        The removed libraries.
    """
    root = cache_dir()
    if not root.is_dir():
        return []
    _remove_stale_staging(root)
    libs = _libraries(root)
    total = sum(size for _, size, _ in libs)
    removed = []
    for _, size, lib in libs:  # oldest use first
        if total <= limit_bytes:
            break
        if _remove_if_unused(lib):
            total -= size
            removed.append(lib)
    return removed


@dataclass(frozen=True)
class CacheInfo:
    """State of the library cache (``truckcool cache info``).

    Attributes
    ----------
    directory : Path
    n_libraries : int
        Compiled libraries present.
    total_bytes, limit_bytes : int
        Their total size and the bound eviction keeps it under.
    n_compiles : int
        Compiles recorded in ``compile.log`` since the cache was created or cleared.
    """

    directory: Path
    n_libraries: int
    total_bytes: int
    limit_bytes: int
    n_compiles: int


def cache_info() -> CacheInfo:
    """Describe the cache (nothing is created).

    Returns
    -------
    CacheInfo
        Directory, libraries, size and limit.
    """
    root = cache_dir()
    libs = _libraries(root) if root.is_dir() else []
    try:
        n_compiles = sum(1 for _ in (root / COMPILE_LOG).open("rb"))
    except FileNotFoundError:
        n_compiles = 0
    return CacheInfo(directory=root, n_libraries=len(libs),
                     total_bytes=sum(size for _, size, _ in libs),
                     limit_bytes=cache_limit_bytes(), n_compiles=n_compiles)


def clear_cache() -> tuple[int, int]:
    """Remove every library not in use (and the compile log); return (removed, kept in use).

    Returns
    -------
    tuple of int
        (libraries removed, libraries kept because a process has them loaded).
    """
    root = cache_dir()
    if not root.is_dir():
        return 0, 0
    _remove_stale_staging(root)
    removed = kept = 0
    for _, _, lib in _libraries(root):
        if _remove_if_unused(lib):
            removed += 1
        else:
            kept += 1
    (root / COMPILE_LOG).unlink(missing_ok=True)
    return removed, kept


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

    Parameters
    ----------
    fun : casadi.Function
        The function.
    *args : array_like
        One (n_in_i, N) array per input (or one column, for a shared input).
    shared : tuple of int
        Indices of the inputs that are the same for every point.

    Returns
    -------
    list of numpy.ndarray
        One (n_out, N) array per output.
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
