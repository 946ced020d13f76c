"""Test-only task function: :func:`truckcool.studies.task.execute` with a worker death on cue.

The crash tests put :func:`execute_killable` in place of ``execute`` in the study runner; the
worker processes import this module by name (they inherit the test's ``sys.path``) and read
their cue from the environment they inherit. Nothing in the package reads these variables.

* ``TRUCKCOOL_TEST_MARKS``: directory where every attempt leaves ``<id>.<attempt>.<pid>``, so
  a test can count attempts and learn which process runs a scenario;
* ``TRUCKCOOL_TEST_SELF_KILL``: JSON ``{scenario_id: n}``, the first ``n`` attempts of that
  scenario SIGKILL their own worker process while the simulation runs;
* ``TRUCKCOOL_TEST_HOLD``: JSON ``{scenario_id: seconds}``, the first attempt of that scenario
  waits that long before simulating (time for the test to kill it from outside).
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

from truckcool.studies.task import execute

MARKS_ENV = "TRUCKCOOL_TEST_MARKS"
SELF_KILL_ENV = "TRUCKCOOL_TEST_SELF_KILL"
HOLD_ENV = "TRUCKCOOL_TEST_HOLD"


def attempts(marks: Path, scenario_id: str) -> list[int]:
    """Process ids of the attempts at ``scenario_id`` so far, in attempt order."""
    found = [p.name.rsplit(".", 2)[1:] for p in marks.glob(f"{scenario_id}.*.*")]
    return [int(pid) for _, pid in sorted(found, key=lambda a: int(a[0]))]


def execute_killable(task, inputs):
    """``execute(task, inputs)``, dying or waiting first as the environment says."""
    marks = Path(os.environ[MARKS_ENV])
    sid = task.scenario.scenario_id
    attempt = len(attempts(marks, sid))  # attempts of one scenario never overlap in time
    (marks / f"{sid}.{attempt}.{os.getpid()}").touch()
    if attempt < json.loads(os.environ.get(SELF_KILL_ENV, "{}")).get(sid, 0):
        # killed from another thread while the simulation runs, as the OOM killer would
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGKILL)).start()
        execute(task, inputs)
        os.kill(os.getpid(), signal.SIGKILL)  # a scenario faster than the timer dies here
    if attempt == 0:
        time.sleep(json.loads(os.environ.get(HOLD_ENV, "{}")).get(sid, 0.0))
    return execute(task, inputs)


def set_environ(env: dict[str, str]) -> None:
    """Set ``env`` in this process (run on Dask workers started before the test set it)."""
    os.environ.update(env)
