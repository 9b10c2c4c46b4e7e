"""Runners: how a batch of designs is evaluated (in this process, a local pool, Dask).

Every runner has ``evaluate(vectors, mode, *, generation, numerics, task, robust) -> list[dict]``: ``vectors``
of shape (n, n_full) (full design vectors, W included) -> n result rows (see
``problem.evaluate_rows``) in input order. Evaluation is deterministic, so all runners
give identical rows apart from ``eval_time_s``. ``prefetch`` with the same arguments starts a
batch that ``evaluate`` is asked for next, so that the workers evaluate it while the optimiser
writes the last one to disk (the pool and Dask; the serial runner evaluates when asked).

The batch is split into contiguous chunks of decreasing size (``_chunks``), so a slow chunk
does not leave the other workers idle for long; each chunk is one task.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import signal
import threading
import time
from typing import Callable

import numpy as np

from .problem import check_rows, evaluate_rows

LogFn = Callable[[str], None]


class WorkersLost(RuntimeError):
    """The worker processes kept dying (killed, out of memory, their environment removed); the
    run folder keeps every complete generation and resumes. The message is one line."""


def _chunks(n: int, workers: int, chunks_per_worker: int) -> list[tuple[int, int]]:
    """Spans (a, b) of ``n`` items for ``workers``, in decreasing sizes (guided self-scheduling):
    each chunk is the share ``1 / (chunks_per_worker * workers)`` of the items still unassigned, at
    least one item. The first chunks keep the per-chunk overhead small; the last, of a design or
    two, leave no worker waiting long for another's large last chunk (designs differ in cost: a
    feasible one settles more often). A design's result does not depend on its chunk or its worker."""
    spans, a = [], 0
    share = max(1, int(chunks_per_worker) * max(1, int(workers)))
    while a < n:
        size = max(1, -(-(n - a) // share))
        spans.append((a, a + size))
        a += size
    return spans


def _eval_chunk(
    vectors: np.ndarray,
    mode: str,
    generation: int,
    start: int,
    numerics=None,
    task=None,
    robust=None,
    defer_unique=False,
) -> list[dict]:
    return evaluate_rows(
        vectors,
        mode,
        generation=generation,
        start=start,
        numerics=numerics,
        task=task,
        robust=robust,
        defer_unique=defer_unique,
    )


def _check_chunk(rows: list[dict], numerics=None, task=None) -> list[dict]:
    return check_rows(rows, numerics=numerics, task=task)


PARENT_CHECK_S = 1.0  # s: how often a pool worker checks that the process that started it lives


def _exit_with_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_S)
        if os.getppid() != parent:  # the main process is gone (kill -9, SIGTERM): re-parented
            os._exit(1)


def _worker_init(parent: int) -> None:
    """Pool workers ignore SIGINT: a Ctrl-C reaches the whole process group, and the main
    process, not each worker, decides what happens (it stops the workers). A worker whose main
    process died without stopping it (kill -9, SIGTERM) exits within PARENT_CHECK_S instead of
    waiting for work forever."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    # ``parent`` is the pool's process id, passed in: a worker whose parent died while it was
    # starting already has another parent here
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True, name="gripperopt-parent-watch").start()


@contextlib.contextmanager
def _sigint_held():
    """SIGINT blocked in this thread while worker processes may be started: they inherit the
    mask, so a Ctrl-C during their start-up stays pending until :func:`_worker_init` ignores
    it (no KeyboardInterrupt traceback from a starting worker). Here the signal is delivered
    when the block ends, so nothing is lost."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    # multiprocessing's resource tracker, started with the pool's first lock, unblocks SIGINT
    # after starting itself: start it before blocking
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _batch_key(vectors: np.ndarray, *args) -> tuple:
    """What makes two evaluate calls the same batch (prefetch)."""
    return (vectors.shape, vectors.tobytes(), *args)


class _Job:
    """A batch in the pool: its chunks' spans, the futures in flight and the rows come back."""

    def __init__(self, call, spans: list[tuple[int, int]]):
        self.call, self.spans = call, spans
        self.done: dict[int, list[dict]] = {}
        self.futs: dict = {}
        self.pool: cf.ProcessPoolExecutor | None = None


def _warm() -> int:
    from ..sim import evaluate  # noqa: F401  (imports mujoco and the model builder)

    return os.getpid()


class SerialRunner:
    """Evaluates in this process, one design after another."""

    name = "serial"

    def __init__(self, *, log: LogFn | None = None):
        self.log = log
        self._ahead: tuple[tuple, object] | None = None  # a prefetched batch: (its arguments, its handle)

    def evaluate(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> list[dict]:
        return evaluate_rows(
            vectors,
            mode,
            generation=generation,
            start=0,
            numerics=numerics,
            task=task,
            robust=robust,
            defer_unique=defer_unique,
        )

    def check(self, rows: list[dict], *, generation: int = -1, numerics=None, task=None) -> list[dict]:
        """Runs the deferred uniqueness checks of ``rows`` (problem.check_rows); results in order."""
        return check_rows(rows, numerics=numerics, task=task)

    def prefetch(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> None:
        """Here nothing: the batch is evaluated when :meth:`evaluate` asks for it."""

    def _prefetched(self, key: tuple):
        """The handle of the prefetched batch if it is the one with arguments ``key`` (then taken),
        else None; a prefetched batch that is not is dropped (:meth:`_drop`)."""
        ahead, self._ahead = self._ahead, None
        if ahead is None:
            return None
        if ahead[0] == key:
            return ahead[1]
        self._drop(ahead[1])
        return None

    def _drop(self, handle) -> None:
        """Stops a prefetched batch nobody asked for (the pool and Dask)."""

    def describe(self) -> str:
        return "serial"

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self.abort()
        else:
            self.close()

    def abort(self) -> None:
        """Stops at once (Ctrl-C): work in flight is dropped."""
        self.close()


class LocalPoolRunner(SerialRunner):
    """A pool of ``workers`` processes (spawn start method) on this machine.

    A worker that dies mid-batch (``BrokenProcessPool``) is handled by rebuilding the
    pool and evaluating again the chunks that had not come back; the event goes to
    ``log`` (the run's log.txt). After ``max_rebuilds`` rebuilds in one batch the error
    is raised.
    """

    def __init__(
        self, workers: int | None = None, *, log: LogFn | None = None, chunks_per_worker: int = 2, max_rebuilds: int = 3
    ):
        super().__init__(log=log)
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError(f"workers = {workers} is not allowed; it must be at least 1")
        self.chunks_per_worker = chunks_per_worker
        self.max_rebuilds = max_rebuilds
        self.rebuilds = 0
        self._pool: cf.ProcessPoolExecutor | None = None

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"local:{self.workers}"

    def describe(self) -> str:
        return f"local pool, {self.workers} worker processes"

    def _get_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=mp.get_context("spawn"),
                initializer=_worker_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    def warm_up(self) -> None:
        """Starts the worker processes and imports the simulator in them (for timing)."""
        with _sigint_held():
            pool = self._get_pool()
            futs = [pool.submit(_warm) for _ in range(self.workers)]
        for f in futs:
            f.result()

    def evaluate(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> list[dict]:
        vectors = np.asarray(vectors, dtype=float)
        job = self._prefetched(_batch_key(vectors, mode, generation, numerics, task, robust, defer_unique))
        if job is not None:
            return self._collect(job, generation)
        return self._map(
            lambda a, b: (_eval_chunk, vectors[a:b], mode, generation, a, numerics, task, robust, defer_unique),
            len(vectors),
            generation,
        )

    def prefetch(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> None:
        """Sends the batch to the workers now; the next :meth:`evaluate` with the same arguments
        collects it (a different one drops it). Chunks are queued in order, so work sent after it
        (a check) waits for it."""
        vectors = np.asarray(vectors, dtype=float)
        key = _batch_key(vectors, mode, generation, numerics, task, robust, defer_unique)
        self._ahead = (
            key,
            self._submit(
                lambda a, b: (_eval_chunk, vectors[a:b], mode, generation, a, numerics, task, robust, defer_unique),
                len(vectors),
            ),
        )

    def _drop(self, job: "_Job") -> None:
        for fut in job.futs:
            fut.cancel()

    def check(self, rows: list[dict], *, generation: int = -1, numerics=None, task=None) -> list[dict]:
        """Runs the deferred uniqueness checks of ``rows`` in the workers; results in order."""
        return self._map(lambda a, b: (_check_chunk, rows[a:b], numerics, task), len(rows), generation)

    def _map(self, call, n: int, generation: int) -> list[dict]:
        """``n`` items in chunks, ``call(a, b)`` giving the function and arguments of items a..b-1;
        the rows of every chunk, in order. A worker that dies costs a rebuilt pool and the chunks
        that had not come back (class docstring)."""
        return self._collect(self._submit(call, n), generation)

    def _submit(self, call, n: int) -> "_Job":
        job = _Job(call, _chunks(n, self.workers, self.chunks_per_worker))
        self._send(job)
        return job

    def _send(self, job: "_Job") -> None:
        """Submits the job's chunks that have not come back."""
        job.futs = {}
        with _sigint_held():  # submit() starts the worker processes
            job.pool = self._get_pool()
            try:
                for k in range(len(job.spans)):
                    if k not in job.done:
                        job.futs[job.pool.submit(*job.call(*job.spans[k]))] = k
            except cf.process.BrokenProcessPool:  # a worker of an earlier batch died: _collect rebuilds
                pass

    def _collect(self, job: "_Job", generation: int) -> list[dict]:
        attempts = 0
        while len(job.done) < len(job.spans):
            try:
                for fut in cf.as_completed(job.futs):
                    job.done[job.futs[fut]] = fut.result()
                if len(job.done) < len(job.spans):  # some chunks could not be sent
                    raise cf.process.BrokenProcessPool("the pool broke while the batch was sent")
            except cf.process.BrokenProcessPool:
                if job.pool is self._pool:  # else another batch's collection rebuilt it already
                    attempts += 1
                    self.rebuilds += 1
                    lost = len(job.spans) - len(job.done)
                    msg = (
                        f"worker process died in generation {generation}; pool rebuilt, "
                        f"{lost} of {len(job.spans)} chunks evaluated again"
                    )
                    if self.log:
                        self.log(msg)
                    if self._pool is not None:
                        self._pool.shutdown(wait=False, cancel_futures=True)
                    self._pool = None
                    if attempts > self.max_rebuilds:
                        raise WorkersLost(f"{msg}; gave up after {self.max_rebuilds} rebuilds") from None
                self._send(job)
        return [row for k in range(len(job.spans)) for row in job.done[k]]

    def close(self) -> None:
        self._ahead = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """Stops the workers at once: they ignore SIGINT and would finish their chunks first."""
        pool, self._pool = self._pool, None
        self._ahead = None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.join(timeout=10)


class DaskRunner(SerialRunner):
    """A Dask cluster at ``address`` (``tcp://HOST:PORT``), or a ``Client`` passed in.

    One ``client.map`` over the chunks of a batch, then ``client.gather``; Dask
    re-runs the tasks of a worker that dies.
    """

    def __init__(self, address=None, *, client=None, log: LogFn | None = None, chunks_per_worker: int = 4):
        super().__init__(log=log)
        from dask.distributed import Client

        self.address = address
        self._own = client is None
        self.client = client if client is not None else Client(address)
        self.chunks_per_worker = chunks_per_worker

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"dask:{self.address or self.client.scheduler.address}"

    def describe(self) -> str:
        return f"dask scheduler {self.address or self.client.scheduler.address}"

    def evaluate(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> list[dict]:
        vectors = np.asarray(vectors, dtype=float)
        futs = self._prefetched(_batch_key(vectors, mode, generation, numerics, task, robust, defer_unique))
        if futs is None:
            futs = self._map(vectors, mode, generation, numerics, task, robust, defer_unique)
        return [row for part in self.client.gather(futs) for row in part]

    def prefetch(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics=None,
        task=None,
        robust=None,
        defer_unique: bool = False,
    ) -> None:
        """Sends the batch to the cluster now; the next :meth:`evaluate` with the same arguments
        gathers it (a different one cancels it)."""
        vectors = np.asarray(vectors, dtype=float)
        self._ahead = (
            _batch_key(vectors, mode, generation, numerics, task, robust, defer_unique),
            self._map(vectors, mode, generation, numerics, task, robust, defer_unique),
        )

    def _drop(self, futs: list) -> None:
        self.client.cancel(futs)

    def _map(self, vectors, mode, generation, numerics, task, robust, defer_unique) -> list:
        spans = self._spans(len(vectors))
        return self.client.map(
            _eval_chunk,
            [vectors[a:b] for a, b in spans],
            [mode] * len(spans),
            [generation] * len(spans),
            [a for a, _ in spans],
            [numerics] * len(spans),
            [task] * len(spans),
            [robust] * len(spans),
            [defer_unique] * len(spans),
            pure=False,
        )

    def check(self, rows: list[dict], *, generation: int = -1, numerics=None, task=None) -> list[dict]:
        """Runs the deferred uniqueness checks of ``rows`` on the cluster; results in order."""
        spans = self._spans(len(rows))
        futs = self.client.map(
            _check_chunk, [rows[a:b] for a, b in spans], [numerics] * len(spans), [task] * len(spans), pure=False
        )
        return [row for part in self.client.gather(futs) for row in part]

    def _spans(self, n: int) -> list[tuple[int, int]]:
        n_workers = max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values()))
        return _chunks(n, n_workers, self.chunks_per_worker)

    def close(self) -> None:
        if self._own:
            self.client.close()


def make_runner(spec: str, *, log: LogFn | None = None):
    """A runner from its name: ``serial``, ``local:N`` or ``dask:tcp://HOST:PORT``."""
    if spec == "serial":
        return SerialRunner(log=log)
    if spec.startswith("local:"):
        return LocalPoolRunner(int(spec.split(":", 1)[1]), log=log)
    if spec.startswith("dask:"):
        return DaskRunner(spec.split(":", 1)[1], log=log)
    raise ValueError(f"runner '{spec}' is not known; allowed: serial, local:N, dask:tcp://HOST:PORT")
