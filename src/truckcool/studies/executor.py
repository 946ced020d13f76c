"""Where scenarios run: in this process, in local processes, or on a Dask cluster.

All three pools expose the same calls as :mod:`concurrent.futures`: ``submit(fn, *args)``
returning a future with ``result()``, and ``as_completed(futures)`` yielding futures as they
finish; plus ``share(obj)``, which lets a large argument common to many tasks (a cycle file's
content) travel to a Dask cluster once instead of once per task, and ``crash(exc)``, which
tells a task whose worker process died (to be retried) from a task that failed. The study
runner is written once against that interface; choosing a Dask cluster is one option
(``--scheduler ADDRESS``).

Worker deaths: the local :class:`ProcessPool` gives each worker its own pipe, so a worker
killed mid-scenario fails exactly that scenario with :class:`WorkerDied` and is replaced; on
Dask the scheduler reruns a task whose worker died up to ``allowed-failures`` times and then
reports ``KilledWorker``. Either way the runner resubmits up to
:attr:`ExecutionConfig.retry_crashed` times.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as mp_wait
from typing import Any, Protocol

from truckcool.errors import InputError


class Pool(Protocol):
    """The executor interface the study runner uses."""

    description: str

    def share(self, obj: Any) -> Any:
        """Make ``obj`` available to the workers once; tasks receive the returned handle.

        Parameters
        ----------
        obj : object
            Data every task needs (the study's inputs).

        Returns
        -------
        object
            What to pass to :meth:`submit` instead of ``obj``.
        """

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Start ``fn(*args)`` on a worker.

        Parameters
        ----------
        fn : callable
            The task function (picklable for process and Dask pools).
        *args
            Its arguments.

        Returns
        -------
        object
            A future of the pool's kind.
        """

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """The futures in the order they finish.

        Parameters
        ----------
        futures : iterable
            Futures returned by :meth:`submit`.

        Yields
        ------
        object
            Each future once it is done.
        """

    def cancel(self, futures: Iterable[Any]) -> None:
        """Cancel the futures that have not started.

        Parameters
        ----------
        futures : iterable
            Futures returned by :meth:`submit`.
        """

    def crash(self, exc: BaseException) -> str | None:
        """How the worker died if ``exc`` means the task's worker died, else None."""
        ...


class SerialPool:
    """Runs each task in this process, lazily, when :meth:`as_completed` reaches it.

    The one-process baseline of the benchmark; also keeps tracebacks simple when debugging.
    """

    description = "1 process (serial, in-process)"

    def __init__(self) -> None:
        self._pending: dict[cf.Future, tuple[Callable[..., Any], tuple]] = {}

    def share(self, obj: Any) -> Any:
        """See :meth:`Pool.share`."""
        return obj

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        """See :meth:`Pool.submit`."""
        fut: cf.Future = cf.Future()
        self._pending[fut] = (fn, args)
        return fut

    def as_completed(self, futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
        """See :meth:`Pool.as_completed`."""
        for fut in list(futures):
            fn, args = self._pending.pop(fut)
            if fut.set_running_or_notify_cancel():
                try:
                    fut.set_result(fn(*args))
                except Exception as exc:  # noqa: BLE001 - surfaced through result()
                    fut.set_exception(exc)
            yield fut

    def cancel(self, futures: Iterable[cf.Future]) -> None:
        """See :meth:`Pool.cancel`."""
        for fut in futures:
            fut.cancel()

    def crash(self, exc: BaseException) -> str | None:
        """See :meth:`Pool.crash`: a task that kills this process kills the study, so never."""
        return None  # a task that kills this process kills the study with it


def _exit_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """In a worker: leave when the submitting process is gone.

    A worker busy with a long scenario would otherwise outlive a parent killed with SIGKILL,
    running on for nothing (it notices the closed pipe only when it sends its result).
    """

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(0)
            time.sleep(poll_s)

    threading.Thread(target=watch, name="truckcool-parent-watch", daemon=True).start()


class WorkerDied(RuntimeError):
    """The worker process running a task died before answering (SIGKILL, a crash).

    Attributes
    ----------
    how : str
        The signal or exit status (``SIGKILL``, ``SIGSEGV``, ``exit status 1``).
    times : int or None
        How often the task's worker died (the runner's final verdict); None for one death.
    """

    def __init__(self, how: str, times: int | None = None) -> None:
        count = "" if times is None else f" {times} time{'s' if times != 1 else ''}"
        super().__init__(f"worker process died ({how}){count}")
        self.how = how
        self.times = times


def _describe_exit(exitcode: int | None) -> str:
    if exitcode is None:
        return "unknown exit"
    if exitcode < 0:
        try:
            return signal.Signals(-exitcode).name
        except ValueError:
            return f"signal {-exitcode}"
    return f"exit status {exitcode}"


def _worker_loop(conn: Connection, parent_pid: int) -> None:
    """Body of a :class:`ProcessPool` worker: run ``(fn, args)`` items until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _exit_with_parent(parent_pid)
    while True:
        try:
            item = conn.recv()
        except EOFError:
            return
        if item is None:
            return
        fn, args = item
        try:
            reply = (True, fn(*args))
        except BaseException as exc:  # noqa: BLE001 - surfaced through result()
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
            conn.send((False, RuntimeError(f"task result could not be sent back: "
                                           f"{type(exc).__name__}: {exc}")))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    future: cf.Future | None = None


class ProcessPool:
    """Local ``spawn`` worker processes, one task at a time each, surviving worker deaths.

    ``spawn`` rather than ``fork``: the parent may hold threads (rich's refresh thread,
    CasADi/BLAS pools), and forking a threaded process can deadlock the child.

    Unlike ``concurrent.futures.ProcessPoolExecutor``, whose whole pool breaks when one worker
    dies, each worker has its own pipe: when one dies (SIGKILL from the out-of-memory killer, a
    segfault in native code), exactly the task it was running fails with :class:`WorkerDied`,
    the other tasks keep running, and a fresh process replaces it. Retrying is the caller's
    decision (the study runner's ``retry_crashed``). Tasks run while :meth:`as_completed` is
    iterated.
    """

    def __init__(self, jobs: int) -> None:
        self._ctx = multiprocessing.get_context("spawn")
        self._jobs = jobs
        self._workers: list[_Worker] = []
        self._queue: deque[tuple[cf.Future, Callable[..., Any], tuple]] = deque()
        self.description = f"{jobs} local processes"

    def share(self, obj: Any) -> Any:
        """See :meth:`Pool.share`."""
        return obj  # pickled per task over a local pipe: cheap

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        """See :meth:`Pool.submit`."""
        fut: cf.Future = cf.Future()
        self._queue.append((fut, fn, args))
        return fut

    def crash(self, exc: BaseException) -> str | None:
        """How the worker died if ``exc`` says the task's worker died, else None."""
        return exc.how if isinstance(exc, WorkerDied) else None

    def _spawn(self) -> _Worker:
        ours, theirs = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker_loop, args=(theirs, os.getpid()),
                                 name="truckcool-worker", daemon=True)
        proc.start()
        theirs.close()
        worker = _Worker(proc, ours)
        self._workers.append(worker)
        return worker

    def _retire(self, worker: _Worker) -> str:
        """Forget a dead worker; return how it ended."""
        self._workers.remove(worker)
        worker.conn.close()
        worker.process.join(5)
        return _describe_exit(worker.process.exitcode)

    def _dispatch(self) -> None:
        """Give queued tasks to idle workers, starting workers up to ``jobs``."""
        while self._queue:
            idle = next((w for w in self._workers if w.future is None), None)
            if idle is None:
                if len(self._workers) >= self._jobs:
                    return
                idle = self._spawn()
            fut, fn, args = self._queue.popleft()
            if fut.cancelled():
                continue
            try:
                idle.conn.send((fn, args))
            except (BrokenPipeError, ConnectionResetError, EOFError):  # died while idle
                self._retire(idle)
                self._queue.appendleft((fut, fn, args))
                continue
            except Exception as exc:  # noqa: BLE001 - unpicklable task: nothing was sent
                fut.set_exception(exc)
                continue
            fut.set_running_or_notify_cancel()
            idle.future = fut

    def _collect(self, worker: _Worker) -> None:
        """The busy ``worker`` signalled: take its reply, or notice its death."""
        fut = worker.future
        try:
            if worker.conn.poll():
                ok, value = worker.conn.recv()
                worker.future = None
                if ok:
                    fut.set_result(value)
                else:
                    fut.set_exception(value)
                return
        except (EOFError, OSError):  # died, possibly half-way through its reply
            pass
        except Exception as exc:  # noqa: BLE001 - a reply that cannot be unpickled
            worker.future = None
            fut.set_exception(exc)
            return
        if worker.process.is_alive() and not worker.conn.closed:
            return  # woken without a reply (cannot happen with one task per worker)
        how = self._retire(worker)
        fut.set_exception(WorkerDied(how))

    def as_completed(self, futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
        """See :meth:`Pool.as_completed`."""
        remaining = set(futures)
        while remaining:
            for fut in [f for f in remaining if f.done()]:
                remaining.discard(fut)
                yield fut
            if not remaining:
                return
            self._dispatch()
            busy = [w for w in self._workers if w.future is not None]
            if not busy:
                if all(f.done() for f in remaining):
                    continue
                raise RuntimeError("tasks were waited for that this pool does not hold")
            ready = set(mp_wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker in busy:
                if worker.conn in ready or worker.process.sentinel in ready:
                    self._collect(worker)

    def cancel(self, futures: Iterable[cf.Future]) -> None:
        """See :meth:`Pool.cancel`."""
        for fut in futures:
            fut.cancel()  # queued ones; running ones end with close()

    def close(self) -> None:
        """Stop every worker: idle ones are told to leave, busy ones (an interrupt) terminated."""
        for worker in list(self._workers):
            try:
                if worker.future is None:
                    worker.conn.send(None)
                else:
                    worker.process.terminate()
            except OSError:
                pass
        for worker in self._workers:
            worker.process.join(10)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.conn.close()
        self._workers.clear()


class DaskPool:
    """A ``dask.distributed.Client`` connected to a running scheduler."""

    def __init__(self, client: Any, address: str) -> None:
        self._client = client
        n = len(client.scheduler_info().get("workers", {}))
        self.description = f"Dask cluster at {address} ({n} workers)"

    def share(self, obj: Any) -> Any:
        """See :meth:`Pool.share`."""
        # a copy on every worker, referenced by every task that needs it: with one copy only,
        # losing its worker would lose the input of every scenario not yet run (Dask cannot
        # recompute scattered data)
        return self._client.scatter(obj, broadcast=True, hash=False)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """See :meth:`Pool.submit`."""
        # pure=False: two scenarios are never the same computation to Dask's cache; the
        # study runner, not Dask, decides what is already done.
        return self._client.submit(fn, *args, pure=False)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """See :meth:`Pool.as_completed`."""
        from distributed import as_completed

        return iter(as_completed(list(futures)))

    def cancel(self, futures: Iterable[Any]) -> None:
        """See :meth:`Pool.cancel`."""
        self._client.cancel(list(futures))

    def crash(self, exc: BaseException) -> str | None:
        """``KilledWorker``: the scheduler saw the task's workers die more often than its
        ``distributed.scheduler.allowed-failures`` (it reran the task that often itself).
        A cancelled future the runner did not cancel: the cluster lost data the task needed
        with a dead worker (its input, or its finished result before it was fetched)."""
        from distributed import KilledWorker

        if isinstance(exc, KilledWorker):
            return "Dask KilledWorker"
        if isinstance(exc, cf.CancelledError):
            return "Dask lost the task's data"
        return None


def default_jobs() -> int:
    """Cores this process may use (``sched_getaffinity``, else ``cpu_count``).

    Returns
    -------
    int
        Number of cores, at least 1.
    """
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
    retry_crashed : int
        How many times a scenario whose worker process died (SIGKILL by the out-of-memory
        killer, a crash in native code, a Dask worker lost) is submitted again before it is
        recorded as failed. Other scenarios running at the time are not affected. 0 records
        it failed at the first death.
    """

    jobs: int | None = None
    scheduler: str | None = None
    connect_timeout_s: float = 10.0
    retry_crashed: int = 2

    def __post_init__(self) -> None:
        if self.jobs is not None and self.jobs < 1:
            raise InputError(f"--jobs {self.jobs}: need at least 1 process")
        if self.retry_crashed < 0:
            raise InputError(f"--retries {self.retry_crashed}: need 0 or more")


@contextmanager
def open_pool(config: ExecutionConfig, n_tasks: int) -> Iterator[Pool]:
    """Open the pool ``config`` asks for (never more local processes than tasks).

    Parameters
    ----------
    config : ExecutionConfig
        Where to run.
    n_tasks : int
        Number of tasks to run (bounds the local processes).

    Yields
    ------
    Pool
        The open pool; closed on leaving the block.
    """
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
    pool = ProcessPool(jobs)
    try:
        yield pool
    finally:
        pool.close()
