"""One program on many workers: the runs between programmed stops planned in parallel.

A programmed stop (M0, M1, M2, M6, G4, the end of a G61.1 block, a G61 corner) leaves the
machine at rest, so the plan after it does not depend on the plan before: plan/coupled.py
plans each run alone (``plan_run``), and here the runs go to a process pool (``--jobs N``) or
a Dask cluster (``--scheduler``). Consecutive runs are grouped into about BATCHES_PER_WORKER
batches a worker, of similar piece counts, and the results come back in program order, so the
trajectory is the same bytes as the serial plan.
"""

from __future__ import annotations

BATCHES_PER_WORKER = 4


def batches(runs: list, count: int) -> list[list]:
    """Consecutive runs in ``count`` groups at most, of about equal piece counts."""
    total = sum(len(r.pieces) for r in runs)
    out, done = [[]], 0
    for run in runs:
        if out[-1] and done >= total * len(out) / count:
            out.append([])
        out[-1].append(run)
        done += len(run.pieces)
    return out


def plan_batch(runs: list, config) -> list:
    from gcodetraj.plan.coupled import plan_run

    return [plan_run(run, config) for run in runs]


def pool_runs(workers: int, progress=None):
    """``map_runs`` for plan_coupled on a local process pool of ``workers``."""

    def map_runs(runs, config):
        from concurrent.futures import ProcessPoolExecutor

        from gcodetraj.workers import pool_context

        groups = batches(runs, workers * BATCHES_PER_WORKER)
        with ProcessPoolExecutor(max_workers=min(workers, len(groups)), mp_context=pool_context()) as pool:
            futures = [pool.submit(plan_batch, group, config) for group in groups]
            return _gather(groups, (f.result() for f in futures), progress)

    return map_runs


def dask_runs(scheduler: str, progress=None):
    """``map_runs`` for plan_coupled on the Dask cluster at ``scheduler`` (tcp://host:port)."""

    def map_runs(runs, config):
        from gcodetraj.workers import dask_client

        client = dask_client(scheduler)
        try:
            workers = max(len(client.scheduler_info().get("workers", {})), 1)
            groups = batches(runs, workers * BATCHES_PER_WORKER)
            futures = client.map(plan_batch, groups, config=config, pure=False)
            return _gather(groups, (f.result() for f in futures), progress)
        finally:
            client.close()

    return map_runs


def _gather(groups, results, progress) -> list:
    out, done = [], 0
    total = sum(len(r.pieces) for g in groups for r in g)
    for group, planned in zip(groups, results):
        out += planned
        done += sum(len(r.pieces) for r in group)
        if progress is not None:
            progress(done, total)
    return out

