"""Where a sweep's tasks run: in this process, in local worker processes, or on Dask.

Every executor has one method, ``imap_unordered(fn, tasks)``: it calls the module-level
function ``fn`` on each task and yields the results in completion order. At most
``window`` tasks are in flight at once, so a sweep of thousands of tasks never creates
thousands of futures (or pickled copies of its inputs) at once. Workers only compute and
return; the parent alone writes files. Executors are context managers: leaving the
``with`` block (normally, by an exception or by Ctrl-C) cancels what is still queued.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

EXECUTORS = ("serial", "processes", "dask")


class SerialExecutor:
    """Runs each task in this process, in order (the reference the others must match)."""

    name = "serial"

    def __init__(self, jobs: int = 1):
        self.jobs = 1

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def imap_unordered(self, fn: Callable, tasks: Iterable) -> Iterator:
        for task in tasks:
            yield fn(task)


def _worker_init() -> None:
    """Worker initialiser: Ctrl-C is the parent's to handle (it cancels the queue), and a
    worker whose parent died (``kill -9``) exits instead of idling forever."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent.pid,), daemon=True).start()


def _exit_with_parent(pid: int, period_s: float = 1.0) -> None:
    while os.getppid() == pid:
        time.sleep(period_s)
    os._exit(1)


class ProcessExecutor:
    """A ``concurrent.futures.ProcessPoolExecutor`` of ``jobs`` spawned processes.

    ``spawn`` (not ``fork``) so that workers never inherit the parent's threads (tqdm's
    monitor, Dask's event loop) or locks, and so that behaviour is the same on Linux,
    macOS and Windows; the price is ~1 s of start-up while workers import missionsim.
    """

    name = "processes"

    def __init__(self, jobs: int, window: int | None = None, start_method: str = "spawn"):
        self.jobs = max(1, int(jobs))
        self.window = window or 2 * self.jobs
        self.start_method = start_method
        self._pool: cf.ProcessPoolExecutor | None = None

    def __enter__(self) -> ProcessExecutor:
        ctx = multiprocessing.get_context(self.start_method)
        #: child processes that are not this pool's workers (never terminated here)
        self._others = set(multiprocessing.active_children())
        self._pool = cf.ProcessPoolExecutor(self.jobs, mp_context=ctx,
                                            initializer=_worker_init)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # NOTE: on Ctrl-C the running tasks are abandoned (their workers terminated, as
        # their results would be dropped anyway); otherwise wait only for the <= jobs
        # running ones (queued ones are cancelled).
        interrupted = exc_type is KeyboardInterrupt
        if interrupted:  # the pool's workers: the children started since __enter__
            for proc in set(multiprocessing.active_children()) - self._others:
                proc.terminate()
        self._pool.shutdown(wait=not interrupted, cancel_futures=True)
        self._pool = None

    def imap_unordered(self, fn: Callable, tasks: Iterable) -> Iterator:
        tasks = iter(tasks)
        pending: set[cf.Future] = set()
        try:
            _fill(pending, lambda t: self._pool.submit(fn, t), tasks, self.window)
            while pending:
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                _fill(pending, lambda t: self._pool.submit(fn, t), tasks, self.window)
        finally:
            for fut in pending:
                fut.cancel()


def _fill(pending: set, submit: Callable, tasks: Iterator, window: int) -> None:
    while len(pending) < window:
        task = next(tasks, _END)
        if task is _END:
            return
        pending.add(submit(task))


_END = object()


class DaskExecutor:
    """Tasks on a Dask ``distributed`` cluster.

    With ``scheduler`` (``tcp://host:port``) it connects to a running cluster, whose
    workers must have missionsim installed. Without it, it starts a
    ``distributed.LocalCluster`` of ``jobs`` single-threaded workers on the loopback
    interface only (``processes=False`` runs them as threads of this process: quick to
    start, used by the tests).
    """

    name = "dask"

    def __init__(self, jobs: int, scheduler: str | None = None, *, processes: bool = True,
                 window: int | None = None):
        self.jobs = max(1, int(jobs))
        self.scheduler = scheduler
        self.processes = processes
        self.window = window
        self._client = self._cluster = None

    def __enter__(self) -> DaskExecutor:
        from distributed import Client, LocalCluster

        if self.scheduler:
            self._client = Client(self.scheduler)
        else:
            # threads talk in-process (inproc://); processes over TCP on loopback only
            where = {"host": "127.0.0.1"} if self.processes else {}
            self._cluster = LocalCluster(n_workers=self.jobs, threads_per_worker=1,
                                         processes=self.processes, dashboard_address=None,
                                         silence_logs=logging.ERROR, **where)
            self._client = Client(self._cluster)
        problems = version_problems(environment(), self._client.run(environment))
        if problems:
            self.__exit__()
            raise RuntimeError("the Dask workers do not run this missionsim: "
                               + "; ".join(problems))
        return self

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def _threads(self) -> int:
        info = self._client.scheduler_info()
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def imap_unordered(self, fn: Callable, tasks: Iterable) -> Iterator:
        from distributed import as_completed

        window = self.window or 2 * self._threads()
        tasks = iter(tasks)
        pending: set = set()
        _fill(pending, lambda t: self._client.submit(fn, t, pure=False), tasks, window)
        queue = as_completed(list(pending))
        try:
            for fut in queue:
                pending.discard(fut)
                yield fut.result()
                fut.release()
                fresh: set = set()
                _fill(fresh, lambda t: self._client.submit(fn, t, pure=False), tasks,
                      window - len(pending))
                for new in fresh:
                    queue.add(new)
                pending |= fresh
        finally:
            for fut in pending:
                fut.cancel()


def environment() -> dict[str, str]:
    """What a worker must share with the client for the same seed to give the same rows:
    missionsim's version and a fingerprint of its source (:func:`source_fingerprint`: the
    version string does not change between commits), and the versions of the numerical
    packages it computes with; numba's with ``-nojit`` appended where
    ``NUMBA_DISABLE_JIT`` runs the kernels as Python (equal to rounding only,
    ``missionsim.jit``)."""
    import platform

    import numba
    import numpy
    import scipy
    import simpy

    from missionsim import __version__

    jit = "-nojit" if numba.config.DISABLE_JIT else ""
    return {"missionsim": __version__, "source": source_fingerprint(),
            "python": ".".join(platform.python_version_tuple()[:2]),
            "numpy": numpy.__version__, "scipy": scipy.__version__, "simpy": simpy.__version__,
            "numba": numba.__version__ + jit}


#: what a machine writes into the package as it runs (byte-code and numba's disk cache)
CACHE_SUFFIXES = (".pyc", ".nbi", ".nbc")


def package_files(root: Path) -> list[Path]:
    """Every file the package under ``root`` reads: its code and its data (the manoeuvre
    library, the thesis tables), in path order; caches written at run time left out."""
    return sorted(p for p in root.rglob("*") if p.is_file()
                  and "__pycache__" not in p.relative_to(root).parts
                  and p.suffix not in CACHE_SUFFIXES)


@functools.lru_cache(maxsize=1)
def source_fingerprint() -> str:
    """The first 16 hex digits of the SHA-256 of every file of the imported missionsim
    package (:func:`package_files`: relative path and bytes, in path order), code and data
    alike: equal on two machines exactly when they run the same code on the same data."""
    import hashlib

    import missionsim

    root = Path(missionsim.__file__).parent
    digest = hashlib.sha256()
    for path in package_files(root):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def version_problems(local: dict, workers: dict) -> list[str]:
    """One line per worker whose :func:`environment` differs from ``local``."""
    out = []
    for address, env in sorted(workers.items()):
        diff = [f"{k} {env.get(k)} (here {v})" for k, v in local.items() if env.get(k) != v]
        if diff:
            out.append(f"{address}: " + ", ".join(diff))
    return out


def make_executor(name: str, jobs: int, scheduler: str | None = None, **options):
    """The executor called ``name`` (one of ``EXECUTORS``)."""
    if name == "serial":
        return SerialExecutor()
    if name == "processes":
        return ProcessExecutor(jobs, **options)
    if name == "dask":
        return DaskExecutor(jobs, scheduler, **options)
    raise ValueError(f"unknown executor {name!r}; choose one of {', '.join(EXECUTORS)}")
