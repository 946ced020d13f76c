"""run.json in every output folder, and no silent overwrite of a folder made otherwise."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

import truckcool
from truckcool.cli.main import main
from truckcool.cli.outputs import prepare_simulate
from truckcool.errors import InputError
from truckcool.provenance import (
    check_output_dir,
    config_dict,
    first_difference,
    run_record,
    source_hash,
)
from truckcool.simulation.config import RunConfig, load_run_config

SHORT = ["--controller", "rb", "--duration", "60", "--no-html"]


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_source_hash_covers_code_and_data_but_not_bytecode(tmp_path):
    pkg = tmp_path / "truckcool"
    shutil.copytree(Path(truckcool.__file__).parent, pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    first = source_hash(pkg)
    assert first == source_hash(Path(truckcool.__file__).parent)  # content, not location
    (pkg / "__pycache__").mkdir(exist_ok=True)
    (pkg / "__pycache__" / "x.cpython-311.pyc").write_bytes(b"junk")
    assert source_hash(str(pkg)) == first
    (pkg / "data" / "fc_aux_heat.csv").write_text("changed\n")  # a data file
    assert source_hash(str(pkg / ".")) != first


def test_simulate_writes_run_json_and_summary_points_to_it(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", *SHORT, "--out", str(out)]) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["kind"] == "simulate"
    assert rec["command"] == ["truckcool", "simulate", *SHORT, "--out", str(out)]
    assert rec["truckcool"]["source_sha256"] == source_hash()
    assert rec["truckcool"]["version"]
    ident = rec["identity"]
    assert ident["cycle_sha256"] == "generated:selv-like" and ident["controller"] == "rb"
    assert ident["config"] == config_dict(RunConfig())  # every table, every key
    assert ident["config"]["rule_based"]["fan_on_c"] == 45.0
    assert {"python", "os", "machine", "numpy", "casadi"} <= set(rec["platform"])
    assert rec["created_utc"].endswith("+00:00")
    assert json.loads((out / "summary.json").read_text())["provenance"] == "run.json"


def test_simulate_refuses_a_folder_made_otherwise_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", *SHORT, "--out", str(out)]) == 0
    assert main(["simulate", *SHORT, "--out", str(out)]) == 0  # the same run: fine
    before = (out / "summary.json").read_bytes()
    capsys.readouterr()
    cfg = tmp_path / "hot.toml"
    cfg.write_text("[rule_based]\nfan_on_c = 47.0\n")
    assert main(["simulate", *SHORT, "--out", str(out), "--config", str(cfg)]) == 2
    err = _error(capsys)
    assert f"{out}:" in err and "config.rule_based.fan_on_c (45.0, now 47.0)" in err
    assert "--overwrite" in err
    assert (out / "summary.json").read_bytes() == before  # nothing touched
    assert main(["simulate", *SHORT, "--out", str(out), "--seed", "4"]) == 2
    assert "different seed (0, now 4)" in _error(capsys)
    assert main(["simulate", *SHORT, "--out", str(out), "--config", str(cfg),
                 "--overwrite"]) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["identity"]["config"]["rule_based"]["fan_on_c"] == 47.0


def test_results_without_run_json_are_not_replaced_silently(tmp_path, capsys):
    out = tmp_path / "old"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    assert main(["simulate", *SHORT, "--out", str(out)]) == 2
    assert "without run.json" in _error(capsys)
    assert (out / "summary.json").read_text() == "{}"


def test_cycle_file_hash_is_recorded(tmp_path, cycles_dir):
    out = tmp_path / "lh"
    assert main(["simulate", *SHORT, "--cycle", "vecto-long-haul", "--cycles-dir",
                 str(cycles_dir), "--out", str(out)]) == 0
    digest = hashlib.sha256((cycles_dir / "LongHaul.vdri").read_bytes()).hexdigest()
    assert json.loads((out / "run.json").read_text())["identity"]["cycle_sha256"] == digest


def test_default_folder_is_plain_for_the_default_run_else_hashed(tmp_path):
    plain, rec = prepare_simulate("selv-like", "selv-like", 40.0, "nmpc", RunConfig(), None,
                                  False)
    assert plain == Path("out/selv-like-40C-nmpc")
    cfg = tmp_path / "c.toml"
    cfg.write_text("[nmpc]\nk1 = 10.0\n")
    hashed, rec2 = prepare_simulate("selv-like", "selv-like", 40.0, "nmpc",
                                    load_run_config(cfg), None, False)
    assert hashed == Path(f"out/selv-like-40C-nmpc-{rec2['identity_sha256'][:8]}")
    short, rec3 = prepare_simulate("selv-like", "selv-like", 40.0, "nmpc", RunConfig(), None,
                                   False, duration_s=600.0)
    assert short.name.startswith("selv-like-40C-nmpc-") and short != hashed
    assert len({rec["identity_sha256"], rec2["identity_sha256"], rec3["identity_sha256"]}) == 3


def test_study_refuses_another_config_and_grows_with_new_scenarios(tmp_path, capsys):
    out = tmp_path / "study"
    base = ["compare", "--cycles", "selv-like", "--controllers", "rb", "--duration", "30",
            "--jobs", "1", "--no-progress", "--no-figures", "--no-html", "--out", str(out)]
    assert main([*base, "--ambients", "40"]) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["kind"] == "compare" and rec["identity"]["cycle_sha256"] == {
        "selv-like": "generated:selv-like"}
    assert main([*base, "--ambients", "35"]) == 0  # another ambient: a new slot, no clash
    cfg = tmp_path / "c.toml"
    cfg.write_text("[circuit]\nm_cl1_kg = 30.0\n")
    capsys.readouterr()
    assert main([*base, "--ambients", "40", "--config", str(cfg)]) == 2
    assert "different config.circuit.m_cl1_kg" in _error(capsys)
    run_json = (out / "run.json").read_bytes()
    # a refused execution option (the runner never starts) leaves the folder's run.json alone
    assert main([*base, "--ambients", "40", "--config", str(cfg), "--overwrite", "--jobs",
                 "0"]) == 2
    assert (out / "run.json").read_bytes() == run_json
    assert main([*base, "--ambients", "40", "--config", str(cfg), "--overwrite"]) == 0
    assert json.loads((out / "run.json").read_text())["identity"]["config"]["circuit"][
        "m_cl1_kg"] == 30.0


def test_a_refused_study_option_leaves_no_run_json(tmp_path):
    out = tmp_path / "study"
    assert main(["compare", "--cycles", "selv-like", "--jobs", "0", "--out", str(out),
                 "--no-progress"]) == 2
    assert not out.exists()


def test_identify_refuses_other_inputs_before_running(tmp_path, capsys):
    out = tmp_path / "id"
    out.mkdir()
    rec = run_record("identify", {"synthetic": {"seed": 0, "hours": 1.0, "noise_free": False}})
    (out / "run.json").write_text(json.dumps(rec))
    (out / "parameters.json").write_text("{}")
    assert main(["identify", "--synthetic", "--hours", "1", "--seed", "1", "--out",
                 str(out)]) == 2
    assert "different synthetic.seed (0, now 1)" in _error(capsys)
    assert not (out / "campaign.csv").exists()  # refused before the bench ran


def test_first_difference_compares_common_keys_and_numbers_as_floats():
    assert first_difference({"a": 40, "b": {"c": [1, 2]}}, {"a": 40.0, "b": {"c": [1, 2]},
                                                           "new": 1}) is None
    assert first_difference({"b": {"c": [1, 2]}}, {"b": {"c": [1, 3]}}) == "b.c[1]"
    assert first_difference({"x": True}, {"x": 1}) == "x"


def test_a_different_kind_is_refused(tmp_path):
    rec = run_record("simulate", {"a": 1})
    (tmp_path / "run.json").write_text(json.dumps(run_record("identify", {"a": 1})))
    with pytest.raises(InputError, match="holds 'identify' results"):
        check_output_dir(tmp_path, rec, marker="summary.json", overwrite=False)
    check_output_dir(tmp_path, rec, marker="summary.json", overwrite=True)
