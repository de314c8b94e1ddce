"""The Dask client that ``sweep`` and ``tune`` share: a local cluster or a scheduler address.

Ctrl-C is the user's word to the command, not to its workers. The terminal sends it to the whole
process group, so the local cluster's worker processes ignore SIGINT once they are up, and they
write to no terminal (their standard error is ``/dev/null`` from the start: what goes wrong in a
task reaches the command through Dask and is reported there). The command itself winds the
cluster down and says in one line what it kept.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import signal
import sys
from collections.abc import Iterator
from typing import Any

from vinenav.errors import InputError

_DASK_LOGGERS = ("distributed", "asyncio", "tornado")


def _local_worker_setup() -> None:
    """On a local worker (its main thread): Ctrl-C is the command's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _stderr_to_devnull() -> Iterator[None]:
    """File descriptor 2 on ``/dev/null`` inside the block (for the processes started in it)."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A ``dask.distributed.Client``: of a new local cluster of ``workers`` single-threaded
    processes when ``scheduler`` is None, else of the scheduler at that address. Both are closed
    when the block ends.

    Raises:
        InputError: the scheduler cannot be reached (field ``--scheduler``).
    """
    from dask.distributed import Client, LocalCluster

    cluster: Any = None
    client: Any = None
    try:
        if scheduler is None:
            with _stderr_to_devnull():  # the worker processes inherit it
                cluster = LocalCluster(  # type: ignore[no-untyped-call]
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",  # any free port: never a clash with another cluster
                )
            client = Client(cluster)  # type: ignore[no-untyped-call]
            client.run(_local_worker_setup)
        else:
            client = Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call]
        yield client
    except OSError as exc:
        if client is not None:
            raise  # not the connection: an error of the work, for the caller
        raise InputError(f"cannot reach the Dask scheduler ({exc})", field="--scheduler") from None
    except KeyboardInterrupt:
        _quiet()
        if cluster is None and scheduler is None:
            _abandon_half_started_cluster()
        raise
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def _quiet() -> None:
    """Dask's reports of the work an interrupt cancels are not printed (they describe it)."""
    for name in _DASK_LOGGERS:
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _abandon_half_started_cluster() -> None:
    """Ctrl-C while the local cluster was starting: stop the worker processes already started
    and leave Dask's exit-time closing of the unfinished cluster out (it would fail loudly)."""
    import multiprocessing

    from distributed.deploy import spec

    for child in multiprocessing.active_children():
        child.kill()
    atexit.unregister(spec.close_clusters)
