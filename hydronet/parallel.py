"""Run independent tasks on one compiled System: in process, on worker processes or on Dask.

The System is a closed value: it is pickled once (its CasADi functions serialize exactly), sent
once per worker process (a pool initializer, or one broadcast ``scatter`` on a Dask cluster) and
unpickled once per worker, keyed by a content hash; each task then carries only its own small
inputs. Results come back in task order whatever finished first, so a computation gives the same
answer on any backend and any number of workers. Used by stability maps and transient ensembles.
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import multiprocessing as mp
import os
import pickle
from typing import Any, Callable, Sequence

__all__ = ["run_tasks", "system_blob", "worker_system"]

#: worker side: the unpickled System(s), by content hash (one kept per worker process)
_WORKER_SYSTEMS: dict[str, Any] = {}


def system_blob(system: Any) -> tuple[bytes, str]:
    """The pickled system and a short content hash of it."""
    blob = pickle.dumps(system, protocol=pickle.HIGHEST_PROTOCOL)
    return blob, hashlib.sha1(blob).hexdigest()[:16]


def worker_system(blob: bytes, key: str) -> Any:
    """The system of ``blob`` in this worker process, unpickled on first use."""
    system = _WORKER_SYSTEMS.get(key)
    if system is None:
        system = pickle.loads(blob)
        _WORKER_SYSTEMS.clear()
        _WORKER_SYSTEMS[key] = system
    return system


def _pool_init(blob: bytes, key: str) -> None:
    worker_system(blob, key)


def _pool_call(key: str, func: Callable[[Any, Any], Any], task: Any) -> Any:
    return func(_WORKER_SYSTEMS[key], task)


def _dask_call(blob: bytes, key: str, func: Callable[[Any, Any], Any], task: Any) -> Any:
    return func(worker_system(blob, key), task)


def run_tasks(system: Any, func: Callable[[Any, Any], Any], tasks: Sequence[Any], *, workers: int | None = 0,
              client: Any = None, start_method: str = "spawn",
              on_result: Callable[[int, Any], None] | None = None) -> tuple[list[Any], str, int]:
    """``[func(system, task) for task in tasks]`` on the chosen backend.

    Parameters
    ----------
    system : System
        Sent to the workers once.
    func : callable
        A module-level function ``func(system, task) -> result`` (it must pickle by name).
        Exceptions it raises propagate; catch them inside ``func`` to keep the other results.
    tasks : sequence
        Picklable task descriptions.
    workers : int or None
        0: in this process; N > 0: N worker processes; None: one per CPU core.
    client : distributed.Client, optional
        Run on this Dask cluster instead (``workers`` is ignored).
    start_method : str
        Multiprocessing start method of the pool ("spawn" is safe with CasADi threads).
    on_result : callable, optional
        Called as ``on_result(index, result)`` when each task finishes (progress bars).

    Returns
    -------
    results : list
        In task order.
    backend : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    n_workers : int
    """
    results: list[Any] = [None] * len(tasks)

    def done(i: int, r: Any) -> None:
        results[i] = r
        if on_result is not None:
            on_result(i, r)

    if client is not None:
        from distributed import as_completed
        blob, key = system_blob(system)
        n_workers = len(client.scheduler_info().get("workers", {}))
        remote_blob = client.scatter(blob, broadcast=True)
        futs = {client.submit(_dask_call, remote_blob, key, func, t, pure=False): i for i, t in enumerate(tasks)}
        for fut in as_completed(list(futs)):
            done(futs[fut], fut.result())
        return results, "dask", n_workers
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    n_workers = max(0, min(n_workers, len(tasks)))
    if n_workers == 0:
        for i, t in enumerate(tasks):
            done(i, func(system, t))
        return results, "serial", 0
    blob, key = system_blob(system)
    ctx = mp.get_context(start_method)
    with cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=_pool_init,
                                initargs=(blob, key)) as ex:
        futs = {ex.submit(_pool_call, key, func, t): i for i, t in enumerate(tasks)}
        for fut in cf.as_completed(futs):
            done(futs[fut], fut.result())
    return results, "processes", n_workers
