"""A study over controller-model variants compiles the NMPC once (issue 13, item 2)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, sys
from pathlib import Path
from truckcool.studies import ExecutionConfig, Scenario, StudyFiles, run_study
out, config = Path(sys.argv[1]), sys.argv[2]
variants = [{}, {"controller_circuit.r_aux_cl_k_per_w": 6.0e-4},
            {"controller_circuit.r_aux_cl_k_per_w": 9.0e-4, "controller_circuit.m_oil_kg": 3.0}]
runs = [Scenario.make("selv-like", 35.0, "nmpc", duration_s=120, params=v) for v in variants]
res = run_study("variants", runs, out, files=StudyFiles(params_file=config),
                execution=ExecutionConfig(jobs=1), progress=False)
energies = [json.loads(p.read_text())["summary"]["energy_kwh"]
            for p in sorted((out / "scenarios").glob("*.json"))]
print(json.dumps({"failed": res.failed, "energies": energies}))
"""


@pytest.mark.skipif(os.environ.get("TRUCKCOOL_NO_COMPILE", "") not in ("", "0")
                    or not (shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")),
                    reason="needs a C compiler")
def test_three_controller_models_in_a_study_compile_the_nmpc_once(tmp_path):
    config = tmp_path / "small.toml"  # a small horizon keeps the one compile short
    config.write_text("[nmpc]\nprediction_horizon = 3\ncontrol_horizon = 2\n"
                      "prediction_substeps = 1\n"  # hot: the model decides how hard to cool
                      "[simulation]\ninitial_state_c = [75.0, 72.0, 70.0, 56.0, 54.0]\n")
    cache = tmp_path / "cache"
    env = {**os.environ, "TRUCKCOOL_CACHE_DIR": str(cache)}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "study"), str(config)],
                          env=env, capture_output=True, text=True, timeout=900, check=True)
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["failed"] == []
    assert len(set(result["energies"])) == 3  # three different controller models ran
    log = (cache / "compile.log").read_text().splitlines()
    nmpc = [line for line in log if "nmpc_" in line]
    names = {n for line in nmpc for n in line.split() if n.startswith("nmpc_")}
    # each of the NMPC's compiled functions exactly once, for all three variants together
    assert len(nmpc) == len(names) >= 3
