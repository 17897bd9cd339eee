"""The engine: Dask distributed behind ``concurrent.futures.Executor`` (``Client.get_executor()``).

By default a ``LocalCluster`` on 127.0.0.1 with one single-threaded worker
process per job; with ``scheduler`` an existing cluster (its workers need
mocapctl installed and must see the same paths). The runner sees only an
Executor and the number of takes that run at once (the workers' threads),
so local and cluster runs take one path. Dask is the ``batch`` extra and is
imported only here, only when a batch has work to do.
"""

from __future__ import annotations

import contextlib
import logging
import os
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Iterator

from mocapctl.batch.errors import BatchError, MissingEngineError

CONNECT_TIMEOUT = 30.0  # seconds to reach a scheduler
WORKERS_TIMEOUT = 60.0  # seconds to wait for a first worker on an existing cluster
WORKER_SETUP = "mocapctl.batch.worker"  # preloaded by each local worker: it ignores SIGINT


@dataclass
class Engine:
    executor: Executor
    slots: int              # takes running at once: the workers' threads
    dashboard: str | None   # the dashboard's URL, when there is one
    client: object          # the distributed.Client (for the worker memory figures of the bench)


def _has_bokeh() -> bool:
    """On the scheduler: is the package the dashboard needs there? (Without it Dask serves
    a page that says so.)"""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def _distributed():
    try:
        import distributed
    except ImportError as e:
        raise MissingEngineError(e.name or "distributed") from None
    return distributed


@contextlib.contextmanager
def open_engine(jobs: int | None = None, scheduler: str | None = None,
                dashboard: bool = False) -> Iterator[Engine]:
    distributed = _distributed()
    cluster = None
    try:
        if scheduler:
            try:
                client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
            except OSError as e:
                raise BatchError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
            try:
                client.wait_for_workers(1, timeout=WORKERS_TIMEOUT)
            except TimeoutError:
                client.close()
                raise BatchError(f"the Dask scheduler at {scheduler} has no worker "
                                 f"(waited {WORKERS_TIMEOUT:g} s)") from None
        else:
            n = jobs or os.cpu_count() or 1
            # the scheduler serves HTTP (health, metrics) even without a dashboard: on
            # 127.0.0.1, on a free port (not 8787, which another cluster may hold)
            cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                scheduler_kwargs={"dashboard": dashboard, "dashboard_address": "127.0.0.1:0"},
                silence_logs=logging.ERROR, preload=[WORKER_SETUP])
            client = distributed.Client(cluster, set_as_default=False)
        link = None
        if dashboard:
            with contextlib.suppress(Exception):  # no dashboard is no reason to fail the batch
                if client.run_on_scheduler(_has_bokeh) and "dashboard" in client.scheduler_info()["services"]:
                    link = client.dashboard_link
        slots = sum(client.nthreads().values()) or 1
        try:
            yield Engine(client.get_executor(), slots, link, client)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
