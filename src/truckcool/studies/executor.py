"""Where scenarios run: in this process, in local processes, or on a Dask cluster.

All three pools expose the same calls as :mod:`concurrent.futures`: ``submit(fn, *args)``
returning a future with ``result()``, and ``as_completed(futures)`` yielding futures as they
finish; plus ``share(obj)``, which lets a large argument common to many tasks (a cycle file's
content) travel to a Dask cluster once instead of once per task. The study runner is written
once against that interface; choosing a Dask cluster is one option (``--scheduler ADDRESS``).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol

from truckcool.errors import InputError


class Pool(Protocol):
    """The executor interface the study runner uses."""

    description: str

    def share(self, obj: Any) -> Any: ...

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any: ...

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]: ...

    def cancel(self, futures: Iterable[Any]) -> None: ...


class SerialPool:
    """Runs each task in this process, lazily, when :meth:`as_completed` reaches it.

    The one-process baseline of the benchmark; also keeps tracebacks simple when debugging.
    """

    description = "1 process (serial, in-process)"

    def __init__(self) -> None:
        self._pending: dict[cf.Future, tuple[Callable[..., Any], tuple]] = {}

    def share(self, obj: Any) -> Any:
        return obj

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        fut: cf.Future = cf.Future()
        self._pending[fut] = (fn, args)
        return fut

    def as_completed(self, futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
        for fut in list(futures):
            fn, args = self._pending.pop(fut)
            if fut.set_running_or_notify_cancel():
                try:
                    fut.set_result(fn(*args))
                except Exception as exc:  # noqa: BLE001 - surfaced through result()
                    fut.set_exception(exc)
            yield fut

    def cancel(self, futures: Iterable[cf.Future]) -> None:
        for fut in futures:
            fut.cancel()


def _exit_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """Worker initializer: leave when the submitting process is gone.

    A pool worker otherwise outlives a parent killed with SIGKILL, idle forever (it holds its
    own end of the task queue, so it never sees end-of-file).
    """

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(0)
            time.sleep(poll_s)

    threading.Thread(target=watch, name="truckcool-parent-watch", daemon=True).start()


class ProcessPool:
    """``concurrent.futures.ProcessPoolExecutor`` with ``spawn`` workers.

    ``spawn`` rather than ``fork``: the parent may hold threads (rich's refresh thread,
    CasADi/BLAS pools), and forking a threaded process can deadlock the child.
    """

    def __init__(self, executor: cf.ProcessPoolExecutor, jobs: int) -> None:
        self._executor = executor
        self.description = f"{jobs} local processes"

    def share(self, obj: Any) -> Any:
        return obj  # pickled per task over a local pipe: cheap

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        return self._executor.submit(fn, *args)

    def as_completed(self, futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
        return cf.as_completed(list(futures))

    def cancel(self, futures: Iterable[cf.Future]) -> None:
        for fut in futures:
            fut.cancel()


class DaskPool:
    """A ``dask.distributed.Client`` connected to a running scheduler."""

    def __init__(self, client: Any, address: str) -> None:
        self._client = client
        n = len(client.scheduler_info().get("workers", {}))
        self.description = f"Dask cluster at {address} ({n} workers)"

    def share(self, obj: Any) -> Any:
        # one copy on the cluster, referenced by every task that needs it
        return self._client.scatter(obj, broadcast=False, hash=False)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        # pure=False: two scenarios are never the same computation to Dask's cache; the
        # study runner, not Dask, decides what is already done.
        return self._client.submit(fn, *args, pure=False)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed

        return iter(as_completed(list(futures)))

    def cancel(self, futures: Iterable[Any]) -> None:
        self._client.cancel(list(futures))


def default_jobs() -> int:
    """Cores this process may use (``sched_getaffinity``, else ``cpu_count``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class ExecutionConfig:
    """How to run a study.

    Attributes
    ----------
    jobs : int or None
        Local worker processes; ``None`` means :func:`default_jobs`; 1 runs in this process.
        Ignored with ``scheduler``.
    scheduler : str or None
        Address of a Dask scheduler (``tcp://host:8786``); the cluster's workers run the tasks.
    connect_timeout_s : float
        How long to try reaching the scheduler before giving up.
    """

    jobs: int | None = None
    scheduler: str | None = None
    connect_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.jobs is not None and self.jobs < 1:
            raise InputError(f"--jobs {self.jobs}: need at least 1 process")


@contextmanager
def open_pool(config: ExecutionConfig, n_tasks: int) -> Iterator[Pool]:
    """Open the pool ``config`` asks for (never more local processes than tasks)."""
    if config.scheduler:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - dask[distributed] is a dependency
            raise InputError("--scheduler needs dask.distributed: pip install "
                             "'dask[distributed]'") from None
        try:
            client = Client(config.scheduler, timeout=f"{config.connect_timeout_s}s")
        except (OSError, TimeoutError) as err:
            raise InputError(f"cannot reach the Dask scheduler at {config.scheduler}: {err}; "
                             "start one (`dask scheduler` + `dask worker ADDRESS`) or drop "
                             "--scheduler") from None
        try:
            yield DaskPool(client, config.scheduler)
        finally:
            client.close()
        return
    jobs = min(config.jobs or default_jobs(), max(n_tasks, 1))
    if jobs == 1:
        yield SerialPool()
        return
    executor = cf.ProcessPoolExecutor(max_workers=jobs,
                                      mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_exit_with_parent, initargs=(os.getpid(),))
    try:
        yield ProcessPool(executor, jobs)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
