"""Where parallel work runs: a local process pool (``--jobs``) or a Dask cluster (``--scheduler``),
shared by many programs (batch.py) and by the runs of one program (plan/split.py)."""

from __future__ import annotations

from gcodetraj.errors import GcodetrajError


def pool_context():
    """forkserver (workers fork from a clean server with the compiler preloaded), else spawn."""
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["gcodetraj.api", "gcodetraj.batch", "gcodetraj.plan.coupled",
                                    "gcodetraj.verify", "gcodetraj.emit.table_csv"])
        return ctx
    return mp.get_context("spawn")


def dask_client(scheduler: str):
    """A client of the Dask scheduler at ``scheduler``; a clean error if Dask or it is missing."""
    try:
        import dask.config
        from dask.distributed import Client
    except ImportError:
        raise GcodetrajError("--scheduler needs Dask: pip install 'gcodetraj[dask]'") from None
    try:  # how long to try: Dask's distributed.comm.timeouts.connect (30 s unless configured)
        return Client(scheduler, timeout=dask.config.get("distributed.comm.timeouts.connect"))
    except (OSError, TimeoutError, ValueError) as e:
        raise GcodetrajError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
