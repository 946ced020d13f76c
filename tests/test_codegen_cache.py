"""The compiled-function cache under concurrency, failure and a size bound (truckcool.codegen).

Compiles are counted twice, independently: by a wrapper compiler that appends a line to a file
for every real compile it runs (``-o`` in its arguments), and by the cache's own compile log.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from truckcool import codegen
from truckcool.cli.main import main
from truckcool.codegen import CompileWarning, cache_info, compiled, library

GCC = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(GCC is None, reason="no C compiler on this machine")

X_PROBE = np.array([0.1, -0.7, 2.3])


def _probe(name: str, scale: float) -> ca.Function:
    """A small function unique by name and constant: its library is never in the cache yet."""
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [ca.sin(x) * scale + x ** 2, ca.sum1(ca.exp(-x)) * scale])


def _expected(scale: float) -> list[np.ndarray]:
    return [np.sin(X_PROBE) * scale + X_PROBE ** 2, np.array([np.exp(-X_PROBE).sum() * scale])]


def _counting_cc(folder: Path) -> tuple[Path, Path]:
    """A ``CC`` that runs the real compiler and records every compile (not ``--version``)."""
    count = folder / "compiles.txt"
    script = folder / "counting-cc"
    script.write_text(textwrap.dedent(f"""\
        #!/bin/sh
        case " $* " in *" -o "*) echo "$$" >> "{count}" ;; esac
        exec "{GCC}" "$@"
        """))
    script.chmod(0o755)
    return script, count


_PROCESS = """
import json, sys, time
from pathlib import Path
import casadi as ca, numpy as np
from truckcool.codegen import compiled
name, scale, go, ready = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
x = ca.SX.sym("x", 3)
f = ca.Function(name, [x], [ca.sin(x) * scale + x ** 2, ca.sum1(ca.exp(-x)) * scale])
ready.touch()
while not go.exists():
    time.sleep(0.001)
g = compiled(f)
out = g(np.array([0.1, -0.7, 2.3]))
print(json.dumps({"external": g.class_name() == "External",
                  "values": [np.asarray(o, dtype=float).ravel().tolist() for o in out]}))
"""


@needs_cc
def test_eight_threads_and_two_processes_compile_a_new_function_exactly_once(tmp_path,
                                                                             monkeypatch):
    cache = tmp_path / "cache"
    cc, count = _counting_cc(tmp_path)
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(cache))
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    name, scale = "race_probe", 2.5
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", _PROCESS, name, str(scale), str(go),
                               str(tmp_path / f"ready{i}")], stdout=subprocess.PIPE, text=True)
             for i in range(2)]
    fun = _probe(name, scale)
    barrier = threading.Barrier(8)
    results: list = [None] * 8

    def thread(i: int) -> None:
        barrier.wait()
        try:
            g = compiled(fun)
            results[i] = (g.class_name() == "External", [np.asarray(o, dtype=float).ravel()
                                               for o in g(X_PROBE)])
        except Exception as exc:  # noqa: BLE001 - reported by the assertion below
            results[i] = exc

    deadline = time.monotonic() + 120
    while not all((tmp_path / f"ready{i}").exists() for i in range(2)):
        assert time.monotonic() < deadline and all(p.poll() is None for p in procs)
        time.sleep(0.005)
    threads = [threading.Thread(target=thread, args=(i,)) for i in range(8)]
    go.touch()  # the processes start compiling...
    for t in threads:  # ...and so do the threads, released together by the barrier
        t.start()
    for t in threads:
        t.join(120)
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    for r in [json.loads(o) for o in outs]:
        results.append((r["external"], [np.array(v) for v in r["values"]]))

    expected = _expected(scale)
    vm = [np.asarray(o, dtype=float).ravel() for o in fun(X_PROBE)]
    assert len(results) == 10
    for res in results:
        assert not isinstance(res, Exception), res
        is_external, values = res
        assert is_external  # native code, not the VM fallback
        for got, want, ref in zip(values, expected, vm, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-13)
            np.testing.assert_allclose(got, ref, rtol=1e-13)
    assert len(count.read_text().splitlines()) == 1  # the compiler ran once for 10 callers
    assert len((cache / codegen.COMPILE_LOG).read_text().splitlines()) == 1
    assert [p.name for p in cache.glob("*.so")] == [library(fun).name]
    assert not list(cache.glob(".*.tmp"))  # no staging file left behind
    assert cache_info().n_compiles == 1 and cache_info().n_libraries == 1


def _failing_cc(folder: Path, message: str) -> Path:
    script = folder / "broken-cc"
    script.write_text(f"#!/bin/sh\necho '{message}' >&2\necho 'second line' >&2\nexit 3\n")
    script.chmod(0o755)
    return script


def _compile_recording(fun: ca.Function) -> tuple[ca.Function, list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")  # the once-only must come from codegen, not a filter
        g = compiled(fun)
    return g, [w for w in seen if issubclass(w.category, CompileWarning)]


def test_a_failing_compile_warns_once_per_function_and_uses_the_vm(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(_failing_cc(tmp_path, "broken-cc: fatal: licence expired")))
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    fun = _probe("fail_probe", 1.5)
    g, seen = _compile_recording(fun)
    assert g is fun  # the VM, with the same numbers
    assert len(seen) == 1
    msg = str(seen[0].message)
    assert "'fail_probe'" in msg and "licence expired" in msg and "second line" not in msg
    assert "exit status 3" in msg
    for out, want in zip(g(X_PROBE), _expected(1.5), strict=True):
        np.testing.assert_allclose(np.asarray(out, dtype=float).ravel(), want, rtol=1e-13)
    assert _compile_recording(fun)[1] == []  # once per function name
    assert len(_compile_recording(_probe("fail_probe_2", 1.5))[1]) == 1  # another name warns
    assert not list((tmp_path / "cache").glob("*.so"))
    assert codegen.clear_cache() == (0, 0)  # and its lock files go with a clear
    assert list((tmp_path / "cache").iterdir()) == []


def test_cc_false_warns_with_the_exit_status(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    fun = _probe("false_probe", 1.0)
    g, seen = _compile_recording(fun)
    assert g is fun and len(seen) == 1
    assert "exit status 1: no error output" in str(seen[0].message)


def test_no_compile_is_silent_and_no_compiler_warns_once(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("TRUCKCOOL_NO_COMPILE", "1")
    fun = _probe("quiet_probe", 1.0)
    g, seen = _compile_recording(fun)
    assert g is fun and seen == []
    # no compiler anywhere on PATH: said once per process (a subprocess, as it is per process)
    script = textwrap.dedent("""
        import warnings, casadi as ca
        from truckcool.codegen import CompileWarning, compiled
        x = ca.SX.sym("x")
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            for name in ("a_probe", "b_probe", "a_probe"):
                assert compiled(ca.Function(name, [x], [2 * x])).is_a("SXFunction")
        msgs = [str(w.message) for w in seen if issubclass(w.category, CompileWarning)]
        print(len(msgs), msgs[0])
        """)
    env = {**os.environ, "PATH": str(tmp_path), "CC": ""}
    env.pop("TRUCKCOOL_NO_COMPILE")
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout
    assert out.startswith("1 no C compiler found")


_COMPILE_IN_CHILD = """
import sys, casadi as ca
from truckcool.codegen import compiled
x = ca.SX.sym("x", 3)
for name, scale in zip(sys.argv[1::2], sys.argv[2::2]):
    assert compiled(ca.Function(name, [x], [ca.sin(x) * float(scale) + x ** 2,
                                            ca.sum1(ca.exp(-x)) * float(scale)])).class_name() == "External"
"""


@needs_cc
def test_eviction_removes_the_least_recently_used_library_never_one_in_use(tmp_path,
                                                                          monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(cache))
    monkeypatch.setenv("CC", GCC)
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    monkeypatch.delenv(codegen.CACHE_MAX_MB_ENV, raising=False)
    in_use = _probe("lru_in_use", 1.0)
    lib_in_use = library(in_use)  # loaded by this process: in use until it exits
    # two libraries compiled by a process that has exited: not in use
    subprocess.run([sys.executable, "-c", _COMPILE_IN_CHILD, "lru_old", "2.0", "lru_recent",
                    "3.0"], check=True, timeout=120)
    old, recent = (next(cache.glob(f"{n}-*.so")) for n in ("lru_old", "lru_recent"))
    now = time.time()
    os.utime(lib_in_use, (now - 300, now - 300))  # the oldest, but in use
    os.utime(old, (now - 200, now - 200))
    os.utime(recent, (now - 100, now - 100))
    sizes = {p: p.stat().st_size for p in (lib_in_use, old, recent)}
    # room for the three plus half of one more: the next compile must evict exactly one
    limit_mb = (sum(sizes.values()) + 0.5 * max(sizes.values())) / 1e6
    monkeypatch.setenv(codegen.CACHE_MAX_MB_ENV, f"{limit_mb:.6f}")
    newest = library(_probe("lru_newest", 4.0))
    assert lib_in_use.exists() and recent.exists() and newest.exists()
    assert not old.exists()  # the least recently used library not in use went
    assert not old.with_suffix(".use").exists() and not old.with_suffix(".lock").exists()
    assert cache_info().total_bytes <= cache_info().limit_bytes
    # a limit of 0 removes all it may: everything this process does not hold
    assert codegen.evict(0) == [recent]
    assert sorted(p.name for p in cache.glob("*.so")) == sorted([lib_in_use.name, newest.name])
    assert compiled(in_use)(X_PROBE)[0].shape == (3, 1)  # still loadable from the cache


@needs_cc
def test_cache_cli_info_and_clear(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "cache"
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(cache))
    monkeypatch.setenv("CC", GCC)
    monkeypatch.setenv(codegen.CACHE_MAX_MB_ENV, "250")
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    subprocess.run([sys.executable, "-c", _COMPILE_IN_CHILD, "cli_a", "1.0", "cli_b", "2.0"],
                   check=True, timeout=120)
    held = library(_probe("cli_held", 3.0))
    total = sum(p.stat().st_size for p in cache.glob("*.so"))
    assert main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert f"directory: {cache}" in out and "libraries: 3" in out
    assert f"size: {total / 1e6:.2f} MB" in out and "limit: 250.00 MB" in out
    assert "compiles logged: 3" in out
    assert main(["cache", "clear"]) == 0
    assert "removed 2 libraries" in capsys.readouterr().out  # cli_held is in use here
    assert [p.name for p in cache.glob("*.so")] == [held.name]
    monkeypatch.setenv(codegen.CACHE_MAX_MB_ENV, "-1")
    assert main(["cache", "info"]) == 2
    assert "TRUCKCOOL_CACHE_MAX_MB='-1'" in capsys.readouterr().err
