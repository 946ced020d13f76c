"""The study directory: one file per finished scenario, written atomically.

Layout of ``DIR``::

    study.json                 manifest: study kind and its scenarios, in table order
    .lock                      held (flock) by the one runner working on DIR
    scenarios/<id>.json        one record per finished scenario (ok or error), with fingerprint
    timeseries/<id>.parquet    decimated time series of that scenario (ok only)
    results.csv, tables.md, figures/   rebuilt from the files above after every run

Every file is written to a temporary name in the same directory, flushed to disk and renamed
over its target (``os.replace`` is atomic on POSIX), so a run killed at any instant leaves each
file either complete or absent. The time series is renamed into place *before* its record, so a
record implies its time series. A scenario's file name is its id, so resuming can never
duplicate a scenario.
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from truckcool.errors import InputError
from truckcool.fileio import json_text, write_bytes
from truckcool.studies.task import Outcome

RECORD_FORMAT = 1


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` is never seen half-written (and fsynced).

    Parameters
    ----------
    path : pathlib.Path
        Target file.
    data : bytes
        The content.
    """
    write_bytes(path, data, fsync=True, suffix=".tmp")  # records are listed as *.json


@dataclass(frozen=True)
class StudyStore:
    """Reads and writes one study directory."""

    root: Path

    @property
    def scenarios_dir(self) -> Path:
        """Folder of the per-scenario JSON records, ``DIR/scenarios``."""
        return self.root / "scenarios"

    @property
    def timeseries_dir(self) -> Path:
        """Folder of the decimated time series, ``DIR/timeseries``."""
        return self.root / "timeseries"

    def record_path(self, scenario_id: str) -> Path:
        """Path of the JSON record of a scenario.

        Parameters
        ----------
        scenario_id : str
            The scenario's id.

        Returns
        -------
        pathlib.Path
            ``DIR/scenarios/<id>.json``.
        """
        return self.scenarios_dir / f"{scenario_id}.json"

    def timeseries_path(self, scenario_id: str) -> Path:
        """Path of the decimated time series of a scenario.

        Parameters
        ----------
        scenario_id : str
            The scenario's id.

        Returns
        -------
        pathlib.Path
            ``DIR/timeseries/<id>.parquet``.
        """
        return self.timeseries_dir / f"{scenario_id}.parquet"

    def prepare(self) -> None:
        """Create the layout; remove temporary files a killed run left behind."""
        for d in (self.root, self.scenarios_dir, self.timeseries_dir):
            d.mkdir(parents=True, exist_ok=True)
        for d in (self.root, self.scenarios_dir, self.timeseries_dir):
            for tmp in d.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the study directory for one runner at a time.

        An advisory ``flock`` on ``DIR/.lock``: the kernel drops it when the holder dies, even by
        SIGKILL, so a killed run never leaves the directory locked.
        """
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "a+") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "?"
                raise InputError(f"another run (pid {holder}) is using this study directory; "
                                 "wait for it or use another --out", path=self.root) from None
            fh.seek(0)
            fh.truncate()
            fh.write(f"{os.getpid()}\n")
            fh.flush()
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Write ``study.json`` atomically (the one JSON policy of :mod:`truckcool.fileio`).

        Parameters
        ----------
        manifest : dict
            The study's description (kind, scenarios, options).
        """
        write_atomic(self.root / "study.json",
                     (json_text(manifest, indent=1) + "\n").encode())

    def read_manifest(self) -> dict[str, Any]:
        """The content of ``study.json``, or an empty dict when the study has none yet.

        Returns
        -------
        dict
            The manifest as written by :meth:`write_manifest`.
        """
        path = self.root / "study.json"
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            raise InputError("no study.json: not a study directory (run `truckcool compare` "
                             "or `truckcool study ...` with --out first)", path=self.root) from None
        except json.JSONDecodeError as err:
            raise InputError(f"corrupt manifest: {err}", path=path) from None

    def write_outcome(self, outcome: Outcome, spec: dict[str, Any], label: str) -> dict[str, Any]:
        """Persist a finished scenario (time series first, then the record); return the record."""
        ts_file = None
        if outcome.timeseries is not None:
            tpath = self.timeseries_path(outcome.scenario_id)
            write_atomic(tpath, outcome.timeseries.to_parquet(index=False))
            ts_file = str(tpath.relative_to(self.root))
        record = {
            "format": RECORD_FORMAT, "scenario_id": outcome.scenario_id, "label": label,
            "spec": spec, "fingerprint": outcome.fingerprint, "status": outcome.status,
            "error": outcome.error, "traceback": outcome.traceback, "summary": outcome.summary,
            "timeseries": ts_file, "worker": outcome.worker, "started_utc": outcome.started_utc,
            "finished_utc": outcome.finished_utc, "task_wall_s": outcome.task_wall_s,
        }
        write_atomic(self.record_path(outcome.scenario_id),
                     (json_text(record, indent=1) + "\n").encode())
        if ts_file is None:  # a stale series of an earlier run must not be drawn
            self.timeseries_path(outcome.scenario_id).unlink(missing_ok=True)
        return record

    def read_record(self, scenario_id: str) -> dict[str, Any] | None:
        """The stored record, or ``None`` if absent or unreadable (then it is recomputed)."""
        try:
            return json.loads(self.record_path(scenario_id).read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def is_done(self, scenario_id: str, fingerprint: str) -> bool:
        """True if the scenario finished successfully with exactly these inputs."""
        rec = self.read_record(scenario_id)
        return bool(rec and rec.get("status") == "ok" and rec.get("fingerprint") == fingerprint)

    def records(self) -> Iterator[dict[str, Any]]:
        """Every stored record (any study, any fingerprint), in file-name order."""
        for path in sorted(self.scenarios_dir.glob("*.json")):
            rec = self.read_record(path.stem)
            if rec is not None:
                yield rec

    def read_timeseries(self, record: dict[str, Any]) -> pd.DataFrame | None:
        """The decimated time series of a record, or ``None``."""
        if not record.get("timeseries"):
            return None
        path = self.root / record["timeseries"]
        return pd.read_parquet(path) if path.exists() else None
