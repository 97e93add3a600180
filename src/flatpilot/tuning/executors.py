"""Where a swarm is evaluated: in this process, a process pool, or a ``dask.distributed`` cluster.

Every executor is a :class:`concurrent.futures.Executor`. :func:`map_chunks` splits the swarm's
rows into one chunk per worker, submits each, and stacks the answers in row order; since a
particle's cost does not depend on the other particles in its batch
(:mod:`flatpilot.tuning.evaluate`), every executor returns the same bits for the same swarm.

Executor specifications (:func:`open_executor`):

- ``"local"`` (default): :class:`InProcessExecutor`, the whole swarm as one batch here;
- ``"process"``: a :class:`~concurrent.futures.ProcessPoolExecutor` (spawned workers, one compiled
  thread each);
- ``"dask"``: a ``distributed.LocalCluster`` started for the run (extra ``distributed``);
- ``"dask://HOST:PORT"``: a running Dask scheduler (``tcp://HOST:PORT``);
- an :class:`~concurrent.futures.Executor` or a ``distributed.Client``: used as given, not shut down.

Examples
--------
>>> import numpy as np
>>> from flatpilot.tuning.executors import open_executor, map_chunks
>>> with open_executor("local") as pool:
...     map_chunks(pool, lambda rows: rows.sum(axis=1), np.arange(6.0).reshape(3, 2)).tolist()
[1.0, 5.0, 9.0]
"""

from __future__ import annotations

import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context

import numpy as np

from flatpilot.errors import InvalidInput, MissingDependency

__all__ = ["CONNECT_TIMEOUT", "InProcessExecutor", "open_executor", "check_executor_spec", "executor_workers",
           "map_chunks"]

_DASK_PREFIX = "dask://"

#: Seconds :func:`open_executor` waits for a ``dask://`` scheduler unless told otherwise.
CONNECT_TIMEOUT = 5.0


class InProcessExecutor(Executor):
    """Run each submitted call at once, in the caller's thread; the future is already done.

    Examples
    --------
    >>> InProcessExecutor().submit(pow, 2, 10).result()
    1024
    """

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future, as any executor does
            future.set_exception(exc)
        return future


def check_executor_spec(spec) -> str | Executor:
    """Validate an executor specification without starting anything; return it normalized.

    Parameters
    ----------
    spec : str, Executor or distributed.Client
        As :func:`open_executor` takes it.

    Raises
    ------
    InvalidInput
        For an unknown name or a malformed ``dask://HOST:PORT`` address.
    MissingDependency
        For a Dask specification when ``distributed`` is not installed (extra ``distributed``).
    """
    if spec is None:
        return "local"
    if isinstance(spec, Executor) or _is_dask_client(spec):
        return spec
    if spec in ("local", "process"):
        return spec
    if isinstance(spec, str) and (spec == "dask" or spec.startswith(_DASK_PREFIX)):
        _import_distributed()
        if spec != "dask":
            _dask_address(spec)
        return spec
    raise InvalidInput(f"executor: expected local, process, dask or dask://HOST:PORT, got {spec!r}")


@contextmanager
def open_executor(spec="local", workers: int | None = None, connect_timeout: float | None = None):
    """Open the executor of a specification (see the module docstring) and close it afterwards.

    Parameters
    ----------
    spec : str, Executor or distributed.Client
    workers : int, optional
        Worker processes of ``"process"`` and ``"dask"`` (default: the CPU count).
    connect_timeout : float, optional
        Seconds to wait for a ``dask://`` scheduler (default :data:`CONNECT_TIMEOUT`).

    Yields
    ------
    concurrent.futures.Executor

    Raises
    ------
    InvalidInput
        As :func:`check_executor_spec`, and when a scheduler cannot be reached (naming it).
    """
    spec = check_executor_spec(spec)
    if isinstance(spec, Executor):
        yield spec
    elif _is_dask_client(spec):
        yield spec.get_executor()
    elif spec == "local":
        yield InProcessExecutor()
    elif spec == "process":
        with ProcessPoolExecutor(_workers(workers), mp_context=get_context("spawn"),
                                 initializer=_one_compiled_thread) as pool:
            yield pool
    else:
        with _dask_client(spec, workers, connect_timeout) as client:
            yield client.get_executor()


def executor_workers(executor: Executor) -> int:
    """How many chunks to split a swarm into for ``executor`` (its worker or thread count).

    Parameters
    ----------
    executor : Executor
        An open executor.
    """
    if isinstance(executor, InProcessExecutor):
        return 1
    client = getattr(executor, "_client", None)
    if client is not None:
        return max(1, sum(client.nthreads().values()))
    return max(1, int(getattr(executor, "workers", None) or getattr(executor, "_max_workers", 1)))


def map_chunks(executor: Executor, fn, rows, chunks: int | None = None) -> np.ndarray:
    """``fn`` over contiguous chunks of ``rows``, results stacked in row order.

    Parameters
    ----------
    executor : concurrent.futures.Executor
    fn : callable
        ``fn(rows (M, ...)) -> (M, ...)``; picklable for process and Dask executors.
    rows : numpy.ndarray, shape (P, ...)
    chunks : int, optional
        Default :func:`executor_workers`.

    Returns
    -------
    numpy.ndarray, shape (P, ...)
    """
    parts = np.array_split(rows, min(chunks or executor_workers(executor), len(rows)))
    futures = [executor.submit(fn, part) for part in parts]
    return np.concatenate([f.result() for f in futures])


def _workers(workers):
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers: expected a positive integer, got {workers!r}")
    return workers


def _one_compiled_thread():
    import numba

    numba.set_num_threads(1)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise MissingDependency("executor: Dask needs the 'distributed' extra (pip install 'flatpilot[distributed]')") \
            from None
    return distributed


def _is_dask_client(obj) -> bool:
    return type(obj).__name__ == "Client" and hasattr(obj, "get_executor")


def _dask_address(spec):
    host, sep, port = spec[len(_DASK_PREFIX):].rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InvalidInput(f"executor: expected dask://HOST:PORT, got {spec!r}")
    return f"tcp://{host}:{port}"


@contextmanager
def _dask_client(spec, workers, connect_timeout):
    distributed = _import_distributed()
    if spec == "dask":
        with distributed.LocalCluster(n_workers=_workers(workers), threads_per_worker=1, dashboard_address=None) \
                as cluster, distributed.Client(cluster) as client:
            yield client
        return
    address = _dask_address(spec)
    try:
        client = distributed.Client(address, timeout=connect_timeout or CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise InvalidInput(f"executor: cannot reach the Dask scheduler at {address} ({exc})") from None
    with client:
        yield client
