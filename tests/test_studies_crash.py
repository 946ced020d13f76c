"""Studies survive worker processes killed with SIGKILL mid-scenario, locally and on Dask:
the scenario is rerun (``ExecutionConfig.retry_crashed`` times), the others complete, and every
record is written exactly once. With ``retry_crashed=0`` the killed scenario is recorded failed
at the first death, which is what these tests fail on when recovery is off."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from collections import Counter
from pathlib import Path

import pytest

import _crash_task
from truckcool.simulation import run_case
from truckcool.studies import ExecutionConfig, Scenario, StudyStore, run_study
from truckcool.studies import runner as runner_module

DURATION_S = 600.0


def _scenarios(ambients_c, controllers=("rb", "pi")) -> list[Scenario]:
    return [Scenario.make("selv-like", a, c, duration_s=DURATION_S, label=f"{c} {a:g}")
            for a in ambients_c for c in controllers]


@pytest.fixture
def killable(tmp_path, monkeypatch):
    """Run studies through :func:`_crash_task.execute_killable`; returns the marks folder."""
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv(_crash_task.MARKS_ENV, str(marks))
    monkeypatch.setattr(runner_module, "execute", _crash_task.execute_killable)
    writes: Counter = Counter()
    original = StudyStore.write_outcome

    def counting(self, outcome, spec, label):
        writes[outcome.scenario_id] += 1
        return original(self, outcome, spec, label)

    monkeypatch.setattr(StudyStore, "write_outcome", counting)
    return marks, writes


def _check_written_once(out: Path, scenarios, writes: Counter) -> dict[str, dict]:
    ids = [s.scenario_id for s in scenarios]
    assert writes == Counter(ids)  # one write per scenario: nothing lost, nothing rewritten
    recs = list(StudyStore(out).records())
    assert sorted(r["scenario_id"] for r in recs) == sorted(ids)
    assert not list(out.rglob("*.tmp"))
    return {r["scenario_id"]: r for r in recs}


def test_local_workers_killed_mid_scenario_are_replaced_and_the_scenario_rerun(
        tmp_path, killable, monkeypatch):
    marks, writes = killable
    scenarios = _scenarios([30.0, 35.0, 40.0])
    doomed, unlucky = scenarios[0].scenario_id, scenarios[3].scenario_id
    # `doomed` kills its worker at every attempt, `unlucky` at its first one only
    monkeypatch.setenv(_crash_task.SELF_KILL_ENV, json.dumps({doomed: 99, unlucky: 1}))
    out = tmp_path / "study"
    run = run_study("compare", scenarios, out, execution=ExecutionConfig(jobs=2),
                    progress=False)
    recs = _check_written_once(out, scenarios, writes)
    n_attempts = {s.scenario_id: len(_crash_task.attempts(marks, s.scenario_id))
                  for s in scenarios}
    assert n_attempts[doomed] == 3 and n_attempts[unlucky] == 2  # default: 2 retries
    assert all(n == 1 for sid, n in n_attempts.items() if sid not in (doomed, unlucky))
    assert Counter(run.retried) == {doomed: 2, unlucky: 1}
    assert run.failed == [doomed]
    assert recs[doomed]["status"] == "error"
    assert recs[doomed]["error"] == "WorkerDied: worker process died (SIGKILL) 3 times"
    assert sorted(run.computed) == sorted(s.scenario_id for s in scenarios if s.scenario_id
                                          != doomed)
    # the rerun's result is the scenario's result, from a fresh worker process
    rec = recs[unlucky]
    killed_pid = _crash_task.attempts(marks, unlucky)[0]
    assert rec["status"] == "ok" and int(rec["worker"].rsplit(":", 1)[1]) != killed_pid
    s = scenarios[3]
    direct = run_case(s.cycle, s.ambient_c, s.controller, duration_s=DURATION_S).summary
    for key in ("energy_kwh", "t_cl1_mean_c", "t_cl1_max_c"):
        assert rec["summary"][key] == pytest.approx(direct[key], rel=1e-12), key
    # resuming (the cause gone) skips the finished ones and computes only the failed one
    monkeypatch.setenv(_crash_task.SELF_KILL_ENV, "{}")
    again = run_study("compare", scenarios, out, execution=ExecutionConfig(jobs=2),
                      progress=False)
    assert again.computed == [doomed] and len(again.skipped) == len(scenarios) - 1


def test_without_retries_a_killed_worker_fails_its_scenario_only(tmp_path, killable,
                                                                 monkeypatch):
    marks, writes = killable
    scenarios = _scenarios([30.0, 40.0])
    unlucky = scenarios[1].scenario_id
    monkeypatch.setenv(_crash_task.SELF_KILL_ENV, json.dumps({unlucky: 1}))
    out = tmp_path / "study"
    run = run_study("compare", scenarios, out,
                    execution=ExecutionConfig(jobs=2, retry_crashed=0), progress=False)
    recs = _check_written_once(out, scenarios, writes)
    assert run.failed == [unlucky] and run.retried == []
    assert recs[unlucky]["error"] == "WorkerDied: worker process died (SIGKILL) 1 time"
    assert all(r["status"] == "ok" for sid, r in recs.items() if sid != unlucky)


# ---------------------------------------------------------------- Dask

@pytest.fixture(scope="module")
def strict_cluster():
    """2 worker processes; the scheduler gives up on a task at its first lost worker
    (``allowed-failures`` 0), so that recovering from it is the study runner's job. One task
    at a time per worker (``worker-saturation`` 1), so a killed worker takes only the task it
    runs with it, not one queued behind it."""
    distributed = pytest.importorskip("distributed")
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                     dashboard_address=None) as cluster:
        yield cluster


def _kill_when_started(marks: Path, scenario_id: str, killed: list[int]) -> threading.Thread:
    """A thread that SIGKILLs the worker process running ``scenario_id``'s first attempt."""

    def watch() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            pids = _crash_task.attempts(marks, scenario_id)
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
                return
            time.sleep(0.01)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("retry_crashed", [2, 0])
def test_a_dask_worker_killed_mid_study(strict_cluster, tmp_path, killable, monkeypatch,
                                        retry_crashed):
    marks, writes = killable
    scenarios = _scenarios([30.0, 40.0])
    victim = scenarios[2].scenario_id
    # the victim's first attempt holds 5 s before simulating: the kill lands mid-task
    monkeypatch.setenv(_crash_task.HOLD_ENV, json.dumps({victim: 5.0}))
    from distributed import Client

    with Client(strict_cluster) as client:  # the workers started before this test's setenv
        client.wait_for_workers(2, timeout=60)  # one killed by an earlier test is back
        client.run(_crash_task.set_environ, {k: os.environ[k] for k in
                                             (_crash_task.MARKS_ENV, _crash_task.HOLD_ENV)})
    killed: list[int] = []
    watcher = _kill_when_started(marks, victim, killed)
    out = tmp_path / "study"
    run = run_study("compare", scenarios, out,
                    execution=ExecutionConfig(scheduler=strict_cluster.scheduler_address,
                                              retry_crashed=retry_crashed), progress=False)
    watcher.join(1)
    assert len(killed) == 1
    recs = _check_written_once(out, scenarios, writes)
    # Dask may also count a task queued on the dead worker as killed by it, or lose with it a
    # finished result not yet fetched: such collateral scenarios are handled like the victim
    if retry_crashed:
        assert victim in run.retried and run.failed == []
        assert all(r["status"] == "ok" for r in recs.values())
        assert int(recs[victim]["worker"].rsplit(":", 1)[1]) != killed[0]
        assert len(_crash_task.attempts(marks, victim)) == 2
    else:  # the old behaviour: the scenario is lost to the crash
        assert victim in run.failed and run.retried == []
        for sid, rec in recs.items():
            assert (rec["status"] == "ok") == (sid not in run.failed)
        for sid in run.failed:
            assert recs[sid]["error"] in (
                "WorkerDied: worker process died (Dask KilledWorker) 1 time",
                "WorkerDied: worker process died (Dask lost the task's data) 1 time")

def test_shared_inputs_survive_the_death_of_a_worker_holding_them(strict_cluster):
    """A cycle's content is shared once for all its scenarios; losing a worker that holds it
    must not lose it for the scenarios still to run (scattered data cannot be recomputed)."""
    from distributed import Client

    from truckcool.studies.executor import DaskPool

    with Client(strict_cluster) as client:
        client.wait_for_workers(2, timeout=60)
        pool = DaskPool(client, strict_cluster.scheduler_address)
        data = pool.share(-42)
        holders = client.who_has([data])[data.key]
        address, pid = next(iter(client.run(os.getpid, workers=list(holders)).items()))
        os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + 60
        while address in client.scheduler_info()["workers"]:
            assert time.monotonic() < deadline, "the scheduler never noticed the dead worker"
            time.sleep(0.05)
        assert pool.submit(abs, data).result(timeout=60) == 42

def test_negative_retries_are_an_input_error(tmp_path, capsys):
    from truckcool.cli.main import main

    assert main(["compare", "--out", str(tmp_path / "s"), "--retries", "-1", "--cycles",
                 "selv-like", "--no-progress"]) == 2
    assert "--retries -1: need 0 or more" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
