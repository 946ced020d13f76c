"""A result is reused only if it was computed by the same code: the study fingerprint covers
the package's source and shipped data, not only its version (which an editable install never
changes)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import truckcool
from truckcool.studies.scenario import code_fingerprint

PACKAGE = Path(truckcool.__file__).resolve().parent

_RUN = """
import json, sys
import truckcool
from truckcool.studies import ExecutionConfig, Scenario, run_study
s = Scenario.make("selv-like", 35.0, "rb", duration_s=600)
run = run_study("compare", [s], sys.argv[1], execution=ExecutionConfig(jobs=1), progress=False)
print(json.dumps({"file": truckcool.__file__, "computed": run.computed, "skipped": run.skipped,
                  "fingerprint": run.records[0]["fingerprint"],
                  "t_cl1_max_c": run.records[0]["summary"]["t_cl1_max_c"]}))
"""


def _copy_package(dest: Path) -> Path:
    shutil.copytree(PACKAGE, dest / "truckcool", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _run_study_with(src: Path, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "PYTHONDONTWRITEBYTECODE": "1"}
    proc = subprocess.run([sys.executable, "-c", _RUN, str(out)], env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert Path(res["file"]).is_relative_to(src)  # the copy ran, not the installed package
    return res


def test_a_physics_edit_recomputes_the_scenario_instead_of_reusing_it(tmp_path):
    old = _copy_package(tmp_path / "old")
    new = _copy_package(tmp_path / "new")
    circuit = new / "truckcool" / "thermal" / "circuit.py"
    text = circuit.read_text()
    assert text.count("N_PHX = 4") == 1
    circuit.write_text(text.replace("N_PHX = 4", "N_PHX = 3"))  # one plate exchanger fewer

    out = tmp_path / "study"
    first = _run_study_with(old, out)
    again = _run_study_with(old, out)
    edited = _run_study_with(new, out)
    assert first["computed"] and again["skipped"] == first["computed"]  # same code: reused
    assert edited["computed"] == first["computed"] and not edited["skipped"]  # recomputed
    assert edited["fingerprint"] != first["fingerprint"]
    # and the recomputation matters: less exchanger area, a different coolant temperature
    assert edited["t_cl1_max_c"] != first["t_cl1_max_c"]


def test_code_fingerprint_covers_source_and_data_but_not_caches(tmp_path):
    pkg = _copy_package(tmp_path) / "truckcool"
    base = code_fingerprint(pkg)
    (pkg / "__pycache__").mkdir(exist_ok=True)
    (pkg / "__pycache__" / "x.cpython-311.pyc").write_bytes(b"junk")
    (pkg / "notes.txt").write_text("not code")
    code_fingerprint.cache_clear()
    assert code_fingerprint(pkg) == base
    data = sorted((pkg / "data").iterdir())[0]
    data.write_bytes(data.read_bytes() + b"\n")
    code_fingerprint.cache_clear()
    with_data = code_fingerprint(pkg)
    assert with_data != base
    (pkg / "thermal" / "circuit.py").rename(pkg / "thermal" / "circuit2.py")
    code_fingerprint.cache_clear()
    assert code_fingerprint(pkg) != with_data  # a moved module is different code
    code_fingerprint.cache_clear()


def test_a_worker_running_other_code_refuses_the_task():
    from truckcool.studies.inputs import StudyFiles, resolve_inputs
    from truckcool.studies.scenario import Scenario, fingerprint
    from truckcool.studies.task import Task, execute

    s = Scenario.make("selv-like", 35.0, "rb", duration_s=60)
    inputs = resolve_inputs(StudyFiles(), [s.cycle])[s.cycle]
    fp = fingerprint(s, inputs)
    stale = execute(Task(scenario=s, fingerprint=fp, code_sha256="0" * 64), inputs)
    assert stale.status == "error" and "runs other truckcool code" in stale.error
    assert stale.summary == {}
    same = execute(Task(scenario=s, fingerprint=fp, code_sha256=code_fingerprint()), inputs)
    assert same.status == "ok" and same.summary["duration_s"] > 0
