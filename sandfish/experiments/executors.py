"""Executors for sweeps: anything implementing :class:`concurrent.futures.Executor`.

:func:`open_executor` builds the ones the CLI offers:

* ``process`` (default): a local :class:`~concurrent.futures.ProcessPoolExecutor`, one worker per
  core unless ``workers`` is given. Workers are started with ``spawn`` and single-threaded BLAS,
  so a worker computes exactly what this process would.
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
import multiprocessing
import os

__all__ = ["EXECUTORS", "SerialExecutor", "open_executor", "default_workers"]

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


def _single_threaded_worker() -> None:
    for var in _THREAD_VARS:
        os.environ[var] = "1"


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
                                      mp_context=multiprocessing.get_context("spawn"))
        try:
            yield pool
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
