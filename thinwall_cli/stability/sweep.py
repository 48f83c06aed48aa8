"""Parallel sweeps over spindle speeds (joblib: loky locally, dask.distributed on a cluster).

Every speed is computed independently by the same deterministic code with BLAS pinned to
one thread, so the results are bit-identical for any worker count or backend. Results are
yielded as they complete, so the caller can flush them to disk and resume after a stop.
"""
from __future__ import annotations

from typing import Iterable, Iterator

from threadpoolctl import threadpool_limits

from .lobes import Boundary, KappaScan, SdofExact, boundary_at_speed, sdof_boundary

BACKENDS = ("loky", "dask")


def evaluate(model, rpm: float, scan: KappaScan) -> Boundary:
    """One speed, single-threaded BLAS (top-level, so workers can unpickle it)."""
    with threadpool_limits(limits=1):
        if isinstance(model, SdofExact):
            return sdof_boundary(model, rpm)
        return boundary_at_speed(model, rpm, scan)


def _indexed(model, index, rpm, scan):
    return index, evaluate(model, rpm, scan)


def sweep(model, speeds, indices: Iterable[int], scan: KappaScan, jobs: int = 1,
          backend: str = "loky", scheduler: str | None = None) -> Iterator[tuple[int, Boundary]]:
    """The boundaries at ``speeds[index]`` for ``index`` in ``indices``, as they complete.

    Parameters
    ----------
    model : StabilityModel or SdofExact
        Picklable; evaluated per speed with BLAS pinned to one thread.
    speeds : array_like
        Spindle speeds (rev/min).
    indices : iterable of int
        Which speeds to compute (a resumed sweep passes the missing ones).
    scan : KappaScan
        κ range (N/m) and search settings.
    jobs : int
        Worker processes (loky) or LocalCluster workers (dask).
    backend : {"loky", "dask"}
        ``dask`` runs on the dask.distributed scheduler at ``scheduler`` (an address such as
        ``tcp://host:8786``), or on a LocalCluster of ``jobs`` single-threaded worker
        processes when no address is given.

    Yields
    ------
    (int, Boundary)
        The index and its boundary, in completion order; bit-identical for any ``jobs`` and
        backend.
    """
    indices = list(indices)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "loky" and jobs == 1:
        for i in indices:
            yield _indexed(model, i, speeds[i], scan)
        return
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(_indexed)(model, i, speeds[i], scan) for i in indices)
    if backend == "loky":
        with parallel_config(backend="loky", inner_max_num_threads=1):
            yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(tasks)
        return
    from dask.distributed import Client, LocalCluster

    cluster = None if scheduler else LocalCluster(n_workers=jobs, threads_per_worker=1,
                                                   processes=True, dashboard_address=None)
    with Client(scheduler or cluster) as client:
        with parallel_config(backend="dask", client=client):
            yield from Parallel(n_jobs=-1, return_as="generator_unordered")(tasks)
    if cluster is not None:
        cluster.close()
