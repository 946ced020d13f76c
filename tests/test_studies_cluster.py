"""Studies on a real Dask cluster (scheduler + 2 worker processes on localhost), and a run
killed with SIGKILL mid-way and resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.errors import InputError
from truckcool.studies import ExecutionConfig, StudyFiles, StudyStore, compare_scenarios, run_study

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as c:
        yield c


def test_compare_on_a_dask_cluster_matches_the_local_run(cluster, tmp_path, cycles_dir, capsys):
    args = ["--cycles", "vecto-long-haul,vecto-urban-delivery", "--ambients", "35",
            "--controllers", "rb,pi", "--duration", "600", "--cycles-dir", str(cycles_dir),
            "--no-progress", "--no-figures"]
    assert main(["compare", "--out", str(tmp_path / "dask"), "--scheduler",
                 cluster.scheduler_address, *args]) == 0
    assert "on Dask cluster at" in " ".join(capsys.readouterr().err.split())
    recs = list(StudyStore(tmp_path / "dask").records())
    assert len(recs) == 4 and all(r["status"] == "ok" for r in recs)
    from distributed import Client

    with Client(cluster) as client:
        worker_pids = set(client.run(os.getpid).values())
    ran_in = {int(r["worker"].rsplit(":", 1)[1]) for r in recs}
    assert len(worker_pids) == 2 and ran_in <= worker_pids  # the cluster's workers ran them
    # the same scenarios in this process give the same numbers
    assert main(["compare", "--out", str(tmp_path / "local"), "--jobs", "1", *args]) == 0
    a = pd.read_csv(tmp_path / "dask" / "results.csv").set_index("scenario_id")
    b = pd.read_csv(tmp_path / "local" / "results.csv").set_index("scenario_id")
    cols = ["energy_kwh", "t_cl1_mean_c", "t_cl1_max_c", "t_aux_max_c", "distance_km"]
    pd.testing.assert_frame_equal(a.loc[b.index, cols], b[cols], rtol=1e-12)


def test_run_study_resumes_on_the_cluster(cluster, tmp_path, cycles_dir):
    scenarios = compare_scenarios(["vecto-urban-delivery"], [30.0, 40.0], ["rb"], duration_s=300)
    files = StudyFiles(cycles_dir=cycles_dir)
    ex = ExecutionConfig(scheduler=cluster.scheduler_address)
    first = run_study("compare", scenarios, tmp_path, files=files, execution=ex, progress=False)
    again = run_study("compare", scenarios, tmp_path, files=files, execution=ex, progress=False)
    assert len(first.computed) == 2 and again.computed == [] and len(again.skipped) == 2


def test_an_unreachable_scheduler_is_an_input_error(tmp_path):
    ex = ExecutionConfig(scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0)
    with pytest.raises(InputError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        run_study("compare", compare_scenarios(["selv-like"], [30.0], ["rb"]), tmp_path / "s",
                  execution=ex, progress=False)
    assert not (tmp_path / "s").exists()  # nothing written


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def test_sigkill_mid_study_loses_and_duplicates_nothing(tmp_path, cycles_dir):
    """SIGKILL `truckcool compare` once the first scenarios are on disk; its workers leave,
    and the rerun computes exactly the missing scenarios and leaves finished files untouched."""
    out = tmp_path / "study"
    cmd = [sys.executable, "-m", "truckcool.cli.main", "compare", "--out", str(out),
           "--cycles", "vecto-long-haul,vecto-urban-delivery", "--ambients", "30,35,40",
           "--controllers", "rb,pi", "--cycles-dir", str(cycles_dir), "--jobs", "2",
           "--no-progress", "--no-figures"]
    n_total = 12
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, cwd=tmp_path)
    deadline = time.monotonic() + 120
    try:
        while not list((out / "scenarios").glob("*.json")):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no scenario finished within 120 s"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)  # the runner only, as an OOM killer would
        proc.wait()
        assert proc.returncode == -signal.SIGKILL
        survived = {p.name: (p.stat().st_mtime_ns, p.read_bytes())
                    for p in (out / "scenarios").glob("*.json")}
        workers = {int(json.loads(c)["worker"].rsplit(":", 1)[1]) for _, c in survived.values()}
        leave_by = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < leave_by:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), "pool workers outlived their runner"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the run's process group
        except ProcessLookupError:
            pass
        proc.wait()
        proc.stderr.close()
    assert 1 <= len(survived) < n_total
    for content in (c for _, c in survived.values()):
        rec = json.loads(content)  # every surviving record is complete
        assert rec["status"] == "ok" and (out / rec["timeseries"]).exists()

    rerun = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{n_total - len(survived)} computed" in " ".join(rerun.stderr.split())
    assert f"{len(survived)} already done" in " ".join(rerun.stderr.split())
    files = sorted((out / "scenarios").glob("*.json"))
    assert len(files) == n_total
    for name, (mtime, content) in survived.items():  # finished work was not recomputed
        p = out / "scenarios" / name
        assert p.stat().st_mtime_ns == mtime and p.read_bytes() == content
    df = pd.read_csv(out / "results.csv")
    assert len(df) == n_total and df["scenario_id"].is_unique and set(df["status"]) == {"ok"}
    assert not [p for p in out.rglob("*.tmp")]
