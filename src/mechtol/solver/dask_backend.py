"""Running blocks of work on a Dask cluster (the optional ``distributed`` extra).

:func:`map_tasks` sends a function and its shared context (the positions'
solutions and what to summarise) to the workers, then the tasks (batches of
Monte Carlo blocks, of one position or of several), and gathers the results in
task order. Workers receive the solutions' Model without its compiled form (its
CasADi graph is rebuilt on the worker, once per model, from the declarations)
and the same seeds, so the merged numbers are those of a local run.

Dask itself is imported only when a cluster is asked for: it is an optional
dependency.

Dask sets ``MALLOC_TRIM_THRESHOLD_`` in the workers it starts; measured here it made
no difference to these chunks of work, so mechtol leaves it as Dask sets it.
"""

from __future__ import annotations

import logging

from ..errors import MechtolError

__all__ = ["map_tasks", "client"]

logger = logging.getLogger(__name__)

_clients: dict = {}

#: seconds to wait for a scheduler given by address
CONNECT_TIMEOUT = 10


def client(scheduler: str | None = None):
    """A Dask client: connected to ``scheduler`` (an address), else to a local cluster of 2 workers.

    Made once per process and scheduler, and reused.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise MechtolError("the dask backend needs the distributed extra: pip install 'mechtol[distributed]'") from None
    key = scheduler or "local"
    if key not in _clients:
        if scheduler:
            try:
                _clients[key] = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as err:       # unreachable, refused, not a scheduler
                raise MechtolError(f"cannot connect to the Dask scheduler at {scheduler!r}: {err}") from None
        else:
            # one core each: the compiled solver's own threads would oversubscribe the machine
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   env={"MECHTOL_THREADS": "1"})
            _clients[key] = Client(cluster)
    return _clients[key]


def map_tasks(fn, context, tasks, *, scheduler=None, progress=None, total=None, size=len, solved=len):
    """``[fn(context, task) for task in tasks]``, computed on the cluster, returned in task order.

    ``context`` is sent to every worker once; ``progress(done, total, failed)`` is called as
    tasks finish, in order, with ``size(task)`` samples done and ``solved(result)`` of them solved.
    """
    c = client(scheduler)
    # unique keys: a second run of the same model must not race the first one's release of its data
    shared = c.scatter(context, broadcast=True, hash=False)
    futures = [c.submit(fn, shared, task, pure=False) for task in tasks]
    results, done, failed = [], 0, 0
    for future, task in zip(futures, tasks):
        part = future.result()
        results.append(part)
        done += size(task)
        failed += size(task) - solved(part)
        if progress is not None:
            progress(done, total, failed)
    return results
