"""Executors of a sweep's tasks: concurrent.futures, Dask and Ray.

`sweep` takes any `concurrent.futures.Executor` (a process pool, say), a
Dask ``distributed.Client`` as it is (its tasks go through
``client.get_executor``), or a `RayExecutor`.  Whatever runs them, tasks
only compute: the sweeping process writes every record.
"""

import concurrent.futures as cf
import os
import sys
from typing import NamedTuple

__all__ = ['RayExecutor', 'Pool', 'as_pool']


class Pool(NamedTuple):
    """An executor (None: this process) and the tasks it runs at once."""

    executor: cf.Executor
    workers: int

    @property
    def local(self):
        """Whether the tasks run here, one after the other."""
        return self.executor is None


class RayExecutor(cf.Executor):
    """Ray tasks as a `concurrent.futures.Executor`, for `sweep`.

    Each task is a Ray remote function call; its ``ObjectRef.future()``
    is the future.  Ray retries a task whose worker died (``max_retries``,
    3 by default for system failures), so a killed worker loses nothing;
    a task has no side effect, so running it twice is harmless.  With
    ``max_retries=0`` the sweep stops with `IncompleteSweepError` instead,
    every finished run kept; calling it again resumes.

    Parameters
    ----------
    **options
        Options of ``ray.remote`` for every task (``num_cpus``,
        ``max_retries``, ...).

    Examples
    --------
    >>> import ray                                    # doctest: +SKIP
    >>> ray.init()                                    # doctest: +SKIP
    >>> records = systems.sweep(loops, variants, timepts, v,
    ...                         executor=systems.RayExecutor(),
    ...                         store='study.db')     # doctest: +SKIP
    """

    def __init__(self, **options):
        import ray
        self._ray, self._options, self._remotes = ray, options, {}
        if not ray.is_initialized():
            ray.init()

    def submit(self, fn, /, *args, **kwargs):
        remote = self._remotes.get(fn)
        if remote is None:
            remote = self._remotes[fn] = (
                self._ray.remote(**self._options)(fn) if self._options
                else self._ray.remote(fn))
        ref = remote.remote(*args, **kwargs)
        future = ref.future()

        def cancel(done):
            if done.cancelled():
                self._ray.cancel(ref)

        future.add_done_callback(cancel)
        return future

    @property
    def workers(self):
        """CPUs of the Ray cluster.

        Raises
        ------
        ValueError
            Where Ray was shut down (``ray.shutdown()``) since.
        """
        if not self._ray.is_initialized():
            raise ValueError(
                "this RayExecutor's Ray is shut down (ray.shutdown()): call "
                "ray.init() and make a new systems.RayExecutor(), or give "
                "sweep another executor")
        return max(1, int(self._ray.cluster_resources().get('CPU', 1)))


def _dask_client(executor):
    distributed = sys.modules.get('distributed')
    return distributed is not None and isinstance(executor,
                                                  distributed.Client)


def _check_running(executor, client):
    """Refuse a Dask client that is closed (or closing, or not yet up)."""
    status = str(getattr(client.status, 'value', client.status))
    if status != 'running':
        raise ValueError(
            f"executor {type(executor).__name__} is a Dask client that is "
            f"not running (status {status!r}): give sweep a running "
            "distributed.Client (or executor=None to run here)")


def as_pool(executor):
    """The `Pool` that runs a sweep's tasks on `executor`.

    Parameters
    ----------
    executor : concurrent.futures.Executor, distributed.Client, RayExecutor
        or None
        None runs the tasks one after the other in this process.

    Raises
    ------
    TypeError
        For anything else, saying what is accepted.
    ValueError
        For a Dask client that is not running (closed, say) or a pool
        that is shut down, naming the executor.
    """
    if executor is None:
        return Pool(None, 1)
    if _dask_client(executor):
        _check_running(executor, executor)
        workers = sum(executor.nthreads().values())
        return Pool(executor.get_executor(pure=False), max(1, workers))
    if isinstance(executor, RayExecutor):
        return Pool(executor, executor.workers)
    if isinstance(executor, cf.Executor):
        client = getattr(executor, '_client', None)    # Dask's own executor
        if _dask_client(client):
            _check_running(executor, client)
            return Pool(executor, max(1, sum(client.nthreads().values())))
        # The pools of concurrent.futures say so there once shut down.
        if getattr(executor, '_shutdown', False) or \
                getattr(executor, '_shutdown_thread', False):
            raise ValueError(
                f"executor {type(executor).__name__} is shut down: give "
                "sweep a running pool (or executor=None to run here)")
        # The pools of concurrent.futures keep their size there.
        workers = getattr(executor, '_max_workers', None) or os.cpu_count()
        return Pool(executor, max(1, int(workers)))
    raise TypeError(
        f"executor must be a concurrent.futures.Executor (a process pool, "
        f"say), a dask.distributed Client or a systems.RayExecutor, got "
        f"{type(executor).__name__}")
