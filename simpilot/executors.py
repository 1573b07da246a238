"""Where a batch's jobs run: one interface over local processes (embedded, the default), a Dask
LocalCluster (``--cluster local:N``) and an existing Dask cluster (``--scheduler tcp://HOST:PORT`` or the
``SIMPILOT_SCHEDULER`` variable).

A `Job` is a top-level function ``fn(shared, args, report)`` with its arguments: `shared` is what many
jobs have in common (a task and its designed pilot: sent once per job on the embedded pool, once per
cluster on Dask), `args` what is its own (a chunk's seed and size), and ``report(done)`` tells the
progress line how much of its `work` (replica-seconds) it has done. A job's result depends on its
arguments only, so every executor gives the same numbers to the last bit.

A worker that dies (killed, out of memory) loses nothing: the jobs it held run again, up to
`ALLOWED_FAILURES` times (the embedded pool is restarted; Dask re-runs them itself, with the same limit
by default). Ctrl-C or SIGTERM cancels every job, stops the embedded workers and raises `Interrupted`;
the results already handed to `on_result` are the caller's to keep. The embedded pool's workers die with
the process that started them, even when it is killed (Linux's parent-death signal, and a check of the
parent at start): no orphan keeps computing.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import contextvars
import ctypes
import functools
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
import time
import uuid
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

from threadpoolctl import threadpool_limits

from . import progress
from .catalogue import ENV_SCHEDULER
from . import loop as loop_module
from .errors import ConfigError, Interrupted, SimpilotError, SimulationError

#: times a job may lose its worker before the batch fails (Dask's `distributed.scheduler.allowed-failures`)
ALLOWED_FAILURES = 3
#: how often the client looks at its jobs, and a Dask worker reports a job's progress, s
POLL_S = 0.5
#: how long to wait for a scheduler to answer, s
CONNECT_TIMEOUT_S = 10
#: how long a stopped embedded pool's manager thread is waited for, s
STOP_TIMEOUT_S = 10


@dataclass(frozen=True)
class Job:
    fn: Callable[[Any, tuple, Callable[[float], None]], Any]
    shared: Any
    args: tuple
    work: float = 1.0
    label: str = ""  # what the job is, in its errors (a campaign point)


@dataclass
class _Progress:
    """Work done per job (a job that runs again starts from 0): the progress line shows the sum."""

    jobs: Sequence[Job]
    line: Any
    done: list[float] = field(default_factory=list)
    _finished: set[int] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.done = [0.0] * len(self.jobs)

    def report(self, i: int, done: float) -> None:
        if i not in self._finished:  # a finished job's late report is ignored
            self.done[i] = done

    def finished(self, i: int) -> None:
        self._finished.add(i)
        self.done[i] = self.jobs[i].work

    def show(self) -> None:
        self.line.update(sum(self.done) - self.line.n)


def failure(job: Job, exc: BaseException) -> SimpilotError:
    """A job's exception as the batch reports it: simpilot's own errors as they are (with the job's label), a
    bug in one line."""
    where = f"{job.label}: " if job.label else ""
    if isinstance(exc, SimpilotError):
        return type(exc)(f"{where}{exc}") if where else exc
    return SimulationError(f"{where}a batch job failed: {type(exc).__name__}: {exc}")


class Executor(ABC):
    """Runs jobs and gives their results in the jobs' order."""

    #: what it is, for the run's report (``embedded, 2 processes``; ``Dask LocalCluster, 2 workers``)
    description: str

    @property
    @abstractmethod
    def workers(self) -> int:
        """Jobs it runs at once now."""

    def local_replicas(self, sizes: Sequence[int]) -> int:
        """The most of a batch's chunks' replicas that run on this machine at once (its memory is checked for them;
        a chunk on another machine checks its own)."""
        return 0

    def run(self, jobs: Sequence[Job], desc: str, unit: str = "replica-s",
            on_result: Callable[[int, Any], None] | None = None, keep_going: bool = False) -> list:
        """Every job's result, in order. `on_result(i, result)` is called as each finishes (in the order they
        finish). A job raising a SimpilotError ends the batch with it, unless `keep_going`: then the error
        is that job's result."""
        if not jobs:
            return []
        results: dict[int, Any] = {}

        def finish(i: int, value: Any) -> None:
            results[i] = value
            if on_result is not None:
                on_result(i, value)

        with progress.bar(sum(j.work for j in jobs), desc, unit=unit) as line:
            self._run(list(jobs), _Progress(jobs, line), finish, keep_going)
        return [results[i] for i in range(len(jobs))]

    @abstractmethod
    def _run(self, jobs: list[Job], shown: _Progress, finish: Callable[[int, Any], None], keep_going: bool) -> None:
        ...

    def close(self) -> None:
        """Release what it started."""


def _settle(job: Job, exc: BaseException, keep_going: bool) -> SimpilotError:
    """A failed job's result under `keep_going`, else raised."""
    error = failure(job, exc)
    if keep_going and isinstance(exc, SimpilotError):
        return error
    raise error from None


# ---- the embedded pool: this machine's processes, forked (the blocks as they are here) ----

_SLOTS = None  # a worker's view of the shared progress array
#: the batch's jobs, inherited by the forked workers (a job is sent as its index: a large task or pilot pickled
#: into the pool's queue could fill its pipe, whose feeder thread a stopped pool then waits on for ever)
_JOBS: list[Job] = []
PR_SET_PDEATHSIG = 1  # prctl(2)


def _die_with(parent_pid: int) -> None:
    """SIGKILL this process when its parent dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)


def _as_worker() -> None:
    """This process runs a batch's jobs: one BLAS thread (each worker has its core; the same numbers anywhere), no
    progress lines of its own."""
    threadpool_limits(1, user_api="blas")
    progress.SILENT = True


def _init_worker(slots, parent_pid: int) -> None:
    """A pool process: Ctrl-C is its parent's to handle (it stops the workers), SIGTERM kills it, and so does its
    parent's death."""
    global _SLOTS
    _die_with(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    loop_module.HANDLE_SIGNALS = False
    _as_worker()
    _SLOTS = slots


def _in_pool(i: int):
    def report(done: float) -> None:
        _SLOTS[i] = done

    report(0.0)
    job = _JOBS[i]
    return job.fn(job.shared, job.args, report)


class Embedded(Executor):
    """The default: up to `processes` (default: this machine's cores) forked worker processes; a batch of one
    job runs in this process (a chunk of one: as a plain run, which handles Ctrl-C itself)."""

    def __init__(self, processes: int | None = None):
        self.processes = processes or os.cpu_count() or 1
        self.description = f"embedded, {self.processes} process{'es' if self.processes > 1 else ''}"

    @property
    def workers(self) -> int:
        return self.processes

    def local_replicas(self, sizes: Sequence[int]) -> int:
        return sum(sorted(sizes)[-self.processes:])

    def _run(self, jobs, shown, finish, keep_going):
        if len(jobs) == 1:
            def report(done: float) -> None:
                shown.report(0, done)
                shown.show()
            try:
                with threadpool_limits(1, user_api="blas"):
                    value = jobs[0].fn(jobs[0].shared, jobs[0].args, report)
            except SimpilotError as exc:
                value = _settle(jobs[0], exc, keep_going)
            finish(0, value)
            return
        global _JOBS
        context = multiprocessing.get_context("fork")
        try:
            slots = context.Array("d", len(jobs), lock=False)
        except OSError as exc:  # its arena is a file in the shared-memory folder
            raise SimulationError(f"cannot share the workers' progress ({exc.strerror or exc}: is the shared-memory "
                                  f"folder, {tempfile.gettempdir() if sys.platform != 'linux' else '/dev/shm'}, "
                                  "full?)") from None
        left = set(range(len(jobs)))
        for attempt in range(ALLOWED_FAILURES + 1):
            pool = concurrent.futures.ProcessPoolExecutor(min(self.processes, len(left)), mp_context=context,
                                                          initializer=_init_worker, initargs=(slots, os.getpid()))
            _JOBS = jobs  # the workers fork at the first submit and inherit them
            # a signal raising inside concurrent.futures.wait can leave a future's lock held, and the pool's manager
            # thread waits for it for ever at exit: signals are taken between polls instead
            with _signals_deferred() as arrived:
                try:
                    futures = {pool.submit(_in_pool, i): i for i in sorted(left)}
                    broken = self._collect(futures, jobs, slots, shown, finish, keep_going, left, arrived)
                except BaseException:
                    _stop(pool)
                    raise
                finally:
                    _JOBS = []
            pool.shutdown(wait=True)
            if not broken:
                return
            for i in left:
                slots[i] = 0.0
            if attempt < ALLOWED_FAILURES:
                print(f"simpilot: a worker process died (killed, or out of memory?): {len(left)} job(s) run again",
                      file=sys.stderr)
        raise SimulationError(f"worker processes died {ALLOWED_FAILURES + 1} times (killed, or out of memory?); "
                              f"{len(left)} of {len(jobs)} jobs did not finish")

    @staticmethod
    def _collect(futures, jobs, slots, shown, finish, keep_going, left, arrived: list[int]) -> bool:
        """Results as they come; True when the pool broke (a worker died) with jobs left; Interrupted when a signal
        `arrived`."""
        pending, broken = set(futures), False
        while pending and not broken:
            done, pending = concurrent.futures.wait(pending, timeout=POLL_S,
                                                    return_when=concurrent.futures.FIRST_COMPLETED)
            if arrived:
                raise Interrupted(arrived[0])
            for i in left:
                shown.report(i, slots[i])
            for fut in done:  # the jobs that finished before a worker died are kept
                i = futures[fut]
                try:
                    value = fut.result()
                except concurrent.futures.process.BrokenProcessPool:
                    broken = True
                    continue
                except SimpilotError as exc:
                    value = _settle(jobs[i], exc, keep_going)
                except Exception as exc:  # noqa: BLE001 (a bug in the job: one line)
                    raise failure(jobs[i], exc) from None
                left.discard(i)
                shown.finished(i)
                finish(i, value)
            shown.show()
        return broken


def _stop(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel what has not started and stop the workers now (Ctrl-C, an error), then wait for the pool's manager
    thread to see them gone and end: one left running races the interpreter's exit, which wakes it through a pipe
    it may be closing ("Bad file descriptor" at exit)."""
    processes = list(getattr(pool, "_processes", {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join()
    if manager is not None:
        manager.join(timeout=STOP_TIMEOUT_S)


# ---- Dask: a LocalCluster or an existing cluster's scheduler ----

def _identity(value):
    return value


@functools.cache
def package_versions() -> dict[str, str]:
    """simpilot's and the numerical packages' versions (the Python version aside)."""
    from .runner import versions

    return {k: v for k, v in versions().items() if k != "python"}


def _on_dask(fn, shared, args, index: int, topic: str, versions: dict[str, str]):
    """A job on a Dask worker: simpilot and the packages its numbers depend on as the client has them, progress as
    worker events (every `POLL_S`)."""
    here = package_versions()
    differ = sorted(k for k in versions if versions[k] != here.get(k))
    if differ:
        raise ConfigError("a Dask worker has other versions than the client: " + ", ".join(
            f"{k} {here.get(k)} (client {versions[k]})" for k in differ) + "; install the same on every worker")
    from distributed import get_worker

    _as_worker()
    worker, last = get_worker(), [0.0]

    def report(done: float) -> None:
        now = time.monotonic()
        if now - last[0] >= POLL_S:
            last[0] = now
            worker.log_event(topic, (index, done))

    return fn(shared, args, report)


class DaskExecutor(Executor):
    """Jobs as Dask tasks on `client`'s cluster (`cluster`: one this process started, closed with it)."""

    def __init__(self, client, description: str, cluster=None):
        self.client, self.cluster, self.description = client, cluster, description

    @classmethod
    def local(cls, n_workers: int) -> "DaskExecutor":
        """A LocalCluster on the loopback interface: `n_workers` processes of one thread each. Ctrl-C or SIGTERM
        while it starts waits for the start (a cluster cut half-way cannot be closed), stops it and raises
        `Interrupted`."""
        distributed = _import_distributed()
        import logging

        with _signals_deferred("stopping once the cluster has started") as arrived:
            cluster = distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                               host="127.0.0.1", dashboard_address="127.0.0.1:0",  # any free port
                                               silence_logs=logging.ERROR)
            try:
                client = distributed.Client(cluster)
            except BaseException:
                cluster.close()
                raise
            if arrived:
                client.close()
                cluster.close()
        if arrived:
            raise Interrupted(arrived[0])
        return cls(client, f"Dask LocalCluster, {n_workers} worker{'s' if n_workers > 1 else ''} at "
                           f"{cluster.scheduler_address}", cluster)

    @classmethod
    def remote(cls, address: str) -> "DaskExecutor":
        distributed = _import_distributed()
        try:
            client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        return cls(client, f"Dask scheduler {address}, {len(client.scheduler_info()['workers'])} workers")

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values()))

    def _run(self, jobs, shown, finish, keep_going):
        from distributed import wait
        from distributed.scheduler import KilledWorker

        client, token = self.client, uuid.uuid4().hex
        topic = f"simpilot-progress-{token}"
        client.subscribe_topic(topic, lambda event: shown.report(*event[1]))
        shared: dict[int, Any] = {}  # one task per distinct shared payload: kept by the scheduler, recomputable
        futures = {}
        with contextlib.ExitStack() as stack:
            arrived = stack.enter_context(_signals_deferred())  # taken between polls, as the embedded pool's
            stack.callback(client.unsubscribe_topic, topic)
            stack.callback(lambda: client.cancel(list(futures) + list(shared.values())))
            for i, job in enumerate(jobs):
                if id(job.shared) not in shared:
                    shared[id(job.shared)] = client.submit(_identity, job.shared, key=f"simpilot-shared-{token}-{i}",
                                                           pure=False)
                fut = client.submit(_on_dask, job.fn, shared[id(job.shared)], job.args, i, topic, package_versions(),
                                    key=f"simpilot-job-{token}-{i}", pure=False)
                futures[fut] = i
            pending = set(futures)
            while pending:
                try:
                    done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                if arrived:
                    raise Interrupted(arrived[0])
                for fut in done:
                    i = futures[fut]
                    try:
                        value = fut.result()
                    except SimpilotError as exc:
                        value = _settle(jobs[i], exc, keep_going)
                    except KilledWorker:
                        raise SimulationError(f"{jobs[i].label + ': ' if jobs[i].label else ''}a job lost its Dask "
                                              f"worker {ALLOWED_FAILURES + 1} times (killed, or out of memory?)") from None
                    except Exception as exc:  # noqa: BLE001 (a bug, or a worker without simpilot: one line)
                        raise failure(jobs[i], exc) from None
                    shown.finished(i)
                    finish(i, value)
                shown.show()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


@contextlib.contextmanager
def _signals_deferred(note: str = "") -> Iterator[list[int]]:
    """While open, SIGINT and SIGTERM are recorded (in the list it yields) instead of raising, the first one with
    `note` on stderr (main thread only)."""
    arrived: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield arrived
        return

    def record(signum, _frame) -> None:
        if not arrived and note:
            print(f"simpilot: {signal.Signals(signum).name}: {note}", file=sys.stderr)
        arrived.append(signum)

    previous = {sig: signal.signal(sig, record) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield arrived
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ConfigError("Dask is not installed: pip install distributed") from None
    return distributed


# ---- choosing one ----

_CURRENT: contextvars.ContextVar[Executor | None] = contextvars.ContextVar("simpilot_executor", default=None)


def current() -> Executor:
    """The executor batches run on: the one `using` set, else the embedded pool."""
    return _CURRENT.get() or Embedded()


@contextlib.contextmanager
def using(executor: Executor) -> Iterator[Executor]:
    token = _CURRENT.set(executor)
    try:
        yield executor
    finally:
        _CURRENT.reset(token)


#: a LocalCluster's workers are single-threaded and CPU-bound: past this many per core they only share the cores
WORKERS_PER_CORE = 4
#: the memory a worker process takes with simpilot loaded (measured: 136 MiB RSS), and a chunk's task and pilot
WORKER_BYTES = 256 * 2**20


def max_local_workers() -> tuple[int, str]:
    """The most LocalCluster workers this machine holds, and why: its cores and its available memory."""
    from .resources import available_memory_bytes, size_text

    cores, free = os.cpu_count() or 1, available_memory_bytes()
    most = max(1, min(WORKERS_PER_CORE * cores, free // WORKER_BYTES))
    return most, (f"{cores} core(s), {WORKERS_PER_CORE} single-threaded workers each at most; "
                  f"{size_text(free)} of memory available, {size_text(WORKER_BYTES)} per worker")


def parse_cluster(text: str) -> int:
    """``local:N`` -> N (workers of a LocalCluster on this machine, at most `max_local_workers`)."""
    kind, _, count = text.partition(":")
    if kind != "local" or not count.isdigit() or int(count) < 1:
        raise ConfigError(f"a cluster is local:N (a LocalCluster of N >= 1 workers), got {text!r}")
    most, why = max_local_workers()
    if int(count) > most:
        raise ConfigError(f"local:{int(count)}: this machine holds at most {most} workers ({why}); for more, run on "
                          "a Dask cluster's scheduler (--scheduler)")
    return int(count)


@contextlib.contextmanager
def opened(cluster: str | None = None, scheduler: str | None = None) -> Iterator[Executor]:
    """The executor the options name, in use while open, and closed after: `cluster` ``local:N``, or a `scheduler`
    address (default: the ``SIMPILOT_SCHEDULER`` variable), else the embedded pool."""
    if cluster and scheduler:
        raise ConfigError("--cluster and --scheduler exclude each other")
    scheduler = scheduler or (None if cluster else os.environ.get(ENV_SCHEDULER) or None)
    if cluster:
        executor: Executor = DaskExecutor.local(parse_cluster(cluster))
    elif scheduler:
        executor = DaskExecutor.remote(scheduler)
    else:
        executor = Embedded()
    try:
        with using(executor):
            yield executor
    finally:
        executor.close()
