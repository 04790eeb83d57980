"""Executors for sweeps: anything implementing :class:`concurrent.futures.Executor`.

:func:`open_executor` builds the ones the CLI offers:

* ``process`` (default): a local :class:`~concurrent.futures.ProcessPoolExecutor`, one worker per
  core unless ``workers`` is given. Workers are started with ``spawn`` and single-threaded BLAS,
  so a worker computes exactly what this process would. Workers die with this process: on Linux
  each asks the kernel for SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``), elsewhere
  a thread in each worker exits it when its parent is gone; and leaving the ``with`` block on an
  exception (Ctrl-C, SIGTERM through :class:`Terminated`) kills the running workers instead of
  waiting for their points.
* ``dask``: a :class:`dask.distributed.Client` executor (``Client.get_executor``) on the
  scheduler at ``scheduler`` (``tcp://host:8786``), or on a fresh ``LocalCluster`` of
  ``workers`` single-threaded worker processes when no address is given.
* ``serial``: runs each point in this process when it is submitted (debugging, profiling).

Ray is not offered: its ``ray.util`` pool is not a ``concurrent.futures.Executor``, and Dask
already covers clusters; any Executor can be passed to :func:`run_sweep` directly.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
import time

__all__ = ["EXECUTORS", "SerialExecutor", "open_executor", "default_workers", "executor_workers",
           "Terminated", "watch_parent"]

EXECUTORS = ("process", "dask", "serial")
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                "NUMBA_NUM_THREADS")


class SerialExecutor(cf.Executor):
    """Runs the callable inside :meth:`submit` and returns a finished future."""

    def submit(self, fn, /, *args, **kwargs):
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - delivered through the future
            if isinstance(err, KeyboardInterrupt):
                raise
            future.set_exception(err)
        return future


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt (see sandfish.cli), so
    that an interrupted sweep writes its partial table and stops its workers either way."""


def _single_threaded_worker() -> None:
    for var in _THREAD_VARS:
        os.environ[var] = "1"


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_PARENT_POLL_S = 0.5


def _parent_watch(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_PARENT_POLL_S)
    os._exit(1)


def watch_parent(parent_pid: int) -> None:
    """Make this process die when ``parent_pid`` (its parent) does: the pool's initializer.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, then a check that the parent did not die before
    the call. Elsewhere (or if prctl fails): a daemon thread polls ``os.getppid()`` every 0.5 s.
    Linux sends the signal when the parent *thread* that started the worker ends: the pool
    starts workers in the thread that submits (``ProcessPoolExecutor`` with ``spawn``), so submit
    from a thread that outlives the pool (the main thread, as :func:`run_sweep` does).
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0:
            if os.getppid() != parent_pid:  # died before prctl took effect
                os._exit(1)
            return
    threading.Thread(target=_parent_watch, args=(parent_pid,), daemon=True,
                     name="sandfish-parent-watch").start()


def executor_workers(executor) -> int | None:
    """How many points ``executor`` runs at once: the process pool's size, 1 for the serial
    executor, None when unknown (a Dask cluster may grow)."""
    if isinstance(executor, SerialExecutor):
        return 1
    if isinstance(executor, cf.ProcessPoolExecutor):
        return executor._max_workers  # set by its constructor; no public accessor
    return None


def _kill_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes now (their running points are abandoned)."""
    kill = getattr(pool, "kill_workers", None)  # public from Python 3.14
    if kill is not None:
        kill()
        return
    for process in list((pool._processes or {}).values()):
        with contextlib.suppress(Exception):
            process.kill()


def _check_workers(workers):
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 4096:
        raise ValueError(f"workers must be an integer in [1, 4096], got {workers!r}")
    return workers


@contextlib.contextmanager
def open_executor(name: str = "process", *, workers: int | None = None,
                  scheduler: str | None = None):
    """Yield an Executor; shut it (and any cluster it started) down on exit."""
    if name not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
    if scheduler is not None and name != "dask":
        raise ValueError(f"scheduler is only used with executor dask, got executor {name!r}")
    n = _check_workers(workers)
    if name == "serial":
        yield SerialExecutor()
        return
    if name == "process":
        # spawn: a fresh interpreter per worker. Workers start when points are submitted and
        # inherit this environment, so the thread variables stay set while the pool lives.
        saved = {v: os.environ.get(v) for v in _THREAD_VARS}
        _single_threaded_worker()
        pool = cf.ProcessPoolExecutor(max_workers=n,
                                      mp_context=multiprocessing.get_context("spawn"),
                                      initializer=watch_parent, initargs=(os.getpid(),))
        try:
            yield pool
        except BaseException:
            _kill_workers(pool)  # Ctrl-C, SIGTERM, an error: do not wait for running points
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value
        return
    from dask.distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1,
                                                       processes=True, dashboard_address=None))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(scheduler, timeout="30s"))
        executor = client.get_executor(pure=False)
        try:
            yield executor
        finally:
            executor.shutdown(wait=False)
