"""Run a list of scenarios into a study directory: skip what is done, persist as it finishes.

A scenario counts as done when its record exists with status ``ok`` and the same fingerprint
(spec, parameter-file content, package version, cycle-file content). Everything else (absent,
failed, or computed from other inputs) is submitted, longest first so the last task to finish
is a short one. Each outcome is written the moment it arrives, so killing the runner loses at
most the scenarios still running.

A scenario whose worker process died (SIGKILL, e.g. by the out-of-memory killer, a crash in
native code, a lost Dask worker) is submitted again, up to ``ExecutionConfig.retry_crashed``
times, then recorded as failed with the reason (``worker process died (SIGKILL) 3 times``).
Every scenario's record is written exactly once per run, when its final outcome is known.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from truckcool.errors import InputError
from truckcool.studies.executor import ExecutionConfig, WorkerDied, open_pool
from truckcool.studies.inputs import StudyFiles, resolve_inputs
from truckcool.studies.scenario import Scenario, ScenarioInputs, code_fingerprint, fingerprint
from truckcool.studies.store import StudyStore
from truckcool.studies.task import Task, execute, failed_outcome


@dataclass
class StudyRun:
    """What a run did.

    Attributes
    ----------
    computed, skipped, failed : list of str
        Scenario ids run now (successfully), found done, and failed now.
    retried : list of str
        Scenario ids submitted again because their worker process died, once per retry.
    records : list of dict
        The stored record of every scenario of the study, in study order (``None`` entries
        cannot occur after a completed run; an interrupted run raises instead).
    pool : str
        Description of where the tasks ran.
    """

    computed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    retried: list[str] = field(default_factory=list)
    records: list[dict[str, Any]] = field(default_factory=list)
    pool: str = ""


def _progress(console: Console | None, enabled: bool) -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                    TextColumn("{task.fields[last]}"),
                    console=console or Console(stderr=True), disable=not enabled)


def run_study(kind: str, scenarios: Sequence[Scenario], out_dir: Path, *,
              files: StudyFiles | None = None, execution: ExecutionConfig | None = None,
              keep_timeseries: bool = True, progress: bool = True,
              console: Console | None = None, manifest_extra: dict[str, Any] | None = None
              ) -> StudyRun:
    """Run every scenario not yet done with the same inputs; persist each as it completes.

    Parameters
    ----------
    kind : str
        Study kind written to the manifest (``compare``, ``horizons``, ``weights``); the
        report uses it to choose its tables.
    scenarios : sequence of Scenario
        In table order; ids must be unique.
    out_dir : Path
        Study directory (created).
    files, execution : optional
        File inputs and where to run (defaults: package parameters, ``TRUCKCOOL_CYCLES_DIR``,
        one local process per core).
    keep_timeseries : bool
        Save the decimated time series of each scenario (needed for the T_cl1 figures).
    progress : bool
        Show a rich progress bar with ETA on stderr.
    console : rich.console.Console, optional
        Where the progress bar and messages go (default: stderr).
    manifest_extra : dict, optional
        Additional manifest entries (e.g. the matrix axes, for table order).

    Returns
    -------
    StudyRun
    """
    files = files or StudyFiles()
    execution = execution or ExecutionConfig()
    ids = [s.scenario_id for s in scenarios]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise InputError(f"scenario {dup} is listed twice")
    inputs = resolve_inputs(files, [s.cycle for s in scenarios])
    store = StudyStore(Path(out_dir))
    run = StudyRun()
    tasks = []
    for s in scenarios:
        fp = fingerprint(s, inputs[s.cycle])
        if store.is_done(s.scenario_id, fp):
            run.skipped.append(s.scenario_id)
        else:
            tasks.append(Task(scenario=s, fingerprint=fp, keep_timeseries=keep_timeseries,
                              code_sha256=code_fingerprint()))
    tasks.sort(key=lambda t: -t.scenario.estimated_cost())
    manifest = {"kind": kind, **(manifest_extra or {}),
                "scenarios": [{"scenario_id": s.scenario_id, "label": s.label, **s.spec()}
                              for s in scenarios]}
    # the pool opens before anything is written: an unreachable scheduler leaves no output
    with (open_pool(execution, len(tasks)) if tasks else nullcontext()) as pool, \
            store.lock(), _progress(console, progress) as bar:
        store.prepare()
        store.write_manifest(manifest)
        # a run that held the lock before us may have finished some of them meanwhile
        done_now = [t for t in tasks if store.is_done(t.scenario.scenario_id, t.fingerprint)]
        run.skipped += [t.scenario.scenario_id for t in done_now]
        tasks = [t for t in tasks if t not in done_now]
        bar_id = bar.add_task(kind, total=len(tasks), last="")
        if pool is not None and tasks:
            run.pool = pool.description
            _drain(pool, tasks, inputs, store, run, execution.retry_crashed,
                   lambda last, step=1: bar.update(bar_id, advance=step, last=last))
    run.records = [store.read_record(i) for i in ids]
    return run


def _drain(pool, tasks: list[Task], inputs: dict[str, ScenarioInputs], store: StudyStore,
           run: StudyRun, retry_crashed: int, advance) -> None:
    """Submit every task, persist each final outcome as it arrives; cancel the rest on interrupt.

    A task whose worker died goes back to the pool (up to ``retry_crashed`` times) instead of
    being written; each task leaves ``pending`` exactly once with its final outcome, so each
    record is written once.
    """
    shared = {cycle: pool.share(inp) for cycle, inp in inputs.items()
              if any(t.scenario.cycle == cycle for t in tasks)}
    pending = {pool.submit(execute, t, shared[t.scenario.cycle]): t for t in tasks}
    deaths: dict[str, list[str]] = {}
    try:
        while pending:
            for fut in pool.as_completed(list(pending)):
                task = pending.pop(fut)
                sid = task.scenario.scenario_id
                try:
                    outcome = fut.result()
                except Exception as exc:  # noqa: BLE001 - lost worker, cancelled future...
                    how = pool.crash(exc)
                    if how is not None:
                        died = deaths.setdefault(sid, [])
                        died.append(how)
                        if len(died) <= retry_crashed:
                            run.retried.append(sid)
                            cycle = task.scenario.cycle
                            # shared afresh: the copies may have died with the workers
                            shared[cycle] = pool.share(inputs[cycle])
                            pending[pool.submit(execute, task, shared[cycle])] = task
                            advance(f"{sid} retried: worker died ({how})", step=0)
                            continue
                        exc = WorkerDied(", ".join(dict.fromkeys(died)), times=len(died))
                    outcome = failed_outcome(task, exc)
                store.write_outcome(outcome, task.scenario.spec(), task.scenario.label)
                (run.computed if outcome.status == "ok" else run.failed).append(sid)
                advance(f"{sid} {'ok' if outcome.status == 'ok' else 'FAILED'}")
    except BaseException:
        pool.cancel(pending)
        raise
