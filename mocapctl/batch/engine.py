"""The engine: Dask distributed, behind ``concurrent.futures`` futures.

By default a ``LocalCluster`` on 127.0.0.1 with one single-threaded worker
process per job, its scheduler, nannies and workers speaking TLS with a
certificate made for this run only (``Security.temporary()``: mutual TLS,
so a process that does not hold it -- another user's ``distributed.Client``
-- cannot connect, let alone run code as the batch user). With
``scheduler`` an existing cluster (its workers need mocapctl installed and
must see the same paths; its security is its owner's: the Client takes
Dask's configuration, ``distributed.comm.tls.*``). The runner sees only
:meth:`Engine.submit` (a ``concurrent.futures.Future`` per take),
:meth:`Engine.stop` (a take over its time limit) and the number of takes
that run at once (the workers' threads), so local and cluster runs take one
path. Dask is the ``batch`` extra and is imported only here, only when a
batch has work to do.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import os
import re
import shutil
import signal
import socket
import tempfile
from dataclasses import dataclass, field
from typing import Iterator

from hal.registry import is_host
from mocapctl import signals
from mocapctl.batch.errors import BatchError, BatchUsageError, MissingEngineError

CONNECT_TIMEOUT = 10.0  # seconds to reach a scheduler (after a plain connect that answered)
ANSWER_TIMEOUT = 30.0   # seconds for a scheduler that accepted the connection to answer as one
WORKERS_TIMEOUT = 60.0  # seconds to wait for a first worker on an existing cluster
STOP_TIMEOUT = 20.0     # seconds for a nanny to restart the worker of a take over its time limit
CLOSE_TIMEOUT = 10.0    # seconds for the local cluster to shut down
START_GRACE = 30.0      # seconds a signal waits for the local cluster to finish starting
HEALTH_ROUTE = "distributed.http.health"  # the one HTTP route of a cluster without a dashboard
WORKER_SETUP = "mocapctl.batch.worker"  # preloaded by each local worker: it ignores SIGINT
_ADDRESS = re.compile(r"(?:(?P<scheme>tcp|tls)://)?(?P<host>\[[0-9a-fA-F:.]+\]|[^\s/:\[\]]+):(?P<port>[0-9]{1,5})")


def check_scheduler(address: str) -> tuple[str, int]:
    """(host, port) of a ``--scheduler`` address, ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or
    ``HOST:PORT`` (tcp, as Dask reads it); BatchUsageError (exit 2) for anything else."""
    m = _ADDRESS.fullmatch(address)
    host = m["host"].strip("[]") if m else ""
    if m is None or not 0 < int(m["port"]) < 65536 or not is_host(host, bracketed=m["host"].startswith("[")):
        raise BatchUsageError(f"--scheduler {address!r} is not a Dask scheduler's address "
                              "(tcp://HOST:PORT or tls://HOST:PORT)")
    return host, int(m["port"])


def probe(address: str) -> None:
    """A plain TCP connect, bounded: an address where nothing listens fails at once, before
    Dask's client would retry it for its whole timeout."""
    host, port = check_scheduler(address)
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT):
            pass
    except OSError as e:
        reason = "timed out" if isinstance(e, TimeoutError) else (e.strerror or str(e))
        raise BatchError(f"cannot reach the Dask scheduler at {address}: {reason}") from None


@dataclass
class Engine:
    client: object          # the distributed.Client
    slots: int              # takes running at once: the workers' threads
    dashboard: str | None   # the dashboard's URL, when there is one
    address: str = ""       # the scheduler's
    _dask: dict = field(default_factory=dict)  # concurrent future -> Dask future

    def submit(self, fn, *args) -> cf.Future:
        """``fn(*args)`` on a worker, as a concurrent.futures.Future."""
        future = self.client.submit(fn, *args, pure=False)
        out: cf.Future = cf.Future()
        out.set_running_or_notify_cancel()

        def cascade(f) -> None:
            if out.done():
                return
            try:
                out.set_result(f.result())
            except BaseException as e:  # noqa: BLE001 - the worker's failure, or a cancel
                with contextlib.suppress(cf.InvalidStateError):
                    out.set_exception(e)

        future.add_done_callback(cascade)
        self._dask[out] = future
        return out

    def forget(self, future: cf.Future) -> None:
        self._dask.pop(future, None)

    def cancel(self, futures) -> None:
        """Abandon takes: cancelled on the scheduler (a running one's thread runs on until its
        worker goes: the local cluster's go when it closes)."""
        dask_futures = [self._dask.pop(f) for f in futures if f in self._dask]
        with contextlib.suppress(Exception):
            self.client.cancel(dask_futures, force=True)

    def stop(self, future: cf.Future) -> bool:
        """Cancel a running take and restart the worker process that runs it (its thread cannot
        be stopped otherwise); True if a worker was restarted. On a cluster of someone else's,
        a worker without a nanny cannot be restarted: the take is only cancelled."""
        dask_future = self._dask.pop(future, None)
        if dask_future is None:
            return False
        try:
            running = self.client.processing()
        except Exception:  # noqa: BLE001 - a scheduler that does not answer: the take is only cancelled
            running = {}
        workers = [w for w, keys in running.items() if dask_future.key in keys]
        with contextlib.suppress(Exception):
            self.client.cancel([dask_future], force=True)
        if not workers:
            return False
        try:
            status = self.client.restart_workers(workers, timeout=STOP_TIMEOUT, raise_for_error=False)
        except Exception:  # noqa: BLE001 - the take is failed either way; the run goes on
            return False
        return all(v == "OK" for v in status.values())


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


def _security(distributed):
    """A certificate and key made for this run (mutual TLS); it needs ``cryptography``."""
    try:
        return distributed.security.Security.temporary()
    except ImportError as e:
        raise MissingEngineError(e.name or "cryptography") from None


def _client(distributed, address: str):
    """``distributed.Client(address)``; one that fails to connect is marked closed, or its
    ``__del__`` would wait 20 s for a scheduler it never reached and print a traceback."""
    client = distributed.Client.__new__(distributed.Client)
    try:
        client.__init__(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except BaseException:
        client.status = "closed"
        raise
    return client


def _connect(distributed, scheduler: str):
    probe(scheduler)
    try:
        # Dask's own timeout does not hold for a peer that accepts and never answers (it
        # waited forever): the whole connect is bounded here
        with signals.time_limit(ANSWER_TIMEOUT):
            client = _client(distributed, scheduler)
    except signals.TimeLimit:
        raise BatchError(f"cannot connect to the Dask scheduler at {scheduler}: something listens there "
                         f"but did not answer as a Dask scheduler within {ANSWER_TIMEOUT:g} s") from None
    except TypeError as e:  # Dask's word for a tls:// address with no TLS configured
        if "ssl_context" not in str(e):
            raise
        raise BatchError(f"the Dask scheduler at {scheduler} speaks TLS: give mocapctl its certificates "
                         "in Dask's configuration (distributed.comm.tls.*, docs/batch.md)") from None
    except (OSError, ValueError) as e:
        raise BatchError(f"cannot connect to the Dask scheduler at {scheduler}: "
                         f"{type(e).__name__}: {e}".rstrip(": ")) from None
    try:
        client.wait_for_workers(1, timeout=WORKERS_TIMEOUT)
    except (TimeoutError, OSError):
        client.close()
        raise BatchError(f"the Dask scheduler at {scheduler} has no worker "
                         f"(waited {WORKERS_TIMEOUT:g} s)") from None
    return client


@contextlib.contextmanager
def open_engine(jobs: int | None = None, scheduler: str | None = None,
                dashboard: bool = False) -> Iterator[Engine]:
    distributed = _distributed()
    cluster = scratch = None
    try:
        if scheduler:
            client = _connect(distributed, scheduler)
        else:
            scratch = tempfile.mkdtemp(prefix="mocapctl-batch-dask-")
            cluster, client = _local_cluster(distributed, jobs or os.cpu_count() or 1, dashboard, scratch)
        try:
            link = None
            if dashboard:
                with contextlib.suppress(Exception):  # no dashboard is no reason to fail the batch
                    if client.run_on_scheduler(_has_bokeh) and "dashboard" in client.scheduler_info()["services"]:
                        link = client.dashboard_link
            slots = sum(client.nthreads().values()) or 1
            yield Engine(client, slots, link, client.scheduler.address)
        finally:
            client.close(timeout=CLOSE_TIMEOUT)
    finally:
        if cluster is not None:
            cluster.close(timeout=CLOSE_TIMEOUT)
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _local_cluster(distributed, n: int, dashboard: bool, scratch: str):
    """(cluster, client) of ``n`` worker processes on 127.0.0.1, speaking TLS.

    The scheduler and the workers serve HTTP even without a dashboard (on
    127.0.0.1, on a free port: not 8787, which another cluster may hold), in
    plain text to anyone on the machine: without a dashboard only ``/health``
    (Dask's default routes show its logs and the running takes' call stacks). The
    processes' working folders are in ``scratch``, this run's own (mode 0700), not
    Dask's default ``$TMPDIR/dask-scratch-space``, which any local user can make
    first and then swap the folders in it. A signal while Dask starts its processes
    waits until they are up (at most START_GRACE s): raised inside, it left a
    half-made cluster that Dask's exit hook then failed to close, printing its
    tracebacks.
    """
    import dask

    config = {"temporary-directory": scratch}
    if not dashboard:  # plain HTTP, no certificate: only /health, not the logs and call stacks of /info
        config.update({"distributed.scheduler.http.routes": [HEALTH_ROUTE],
                       "distributed.worker.http.routes": [HEALTH_ROUTE]})
    with signals.deferred(grace=START_GRACE) as starting, dask.config.set(config):
        cluster = distributed.LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            protocol="tls", security=_security(distributed), local_directory=scratch,
            scheduler_kwargs={"dashboard": dashboard, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.CRITICAL, preload=[WORKER_SETUP])  # its errors reach us as failed takes
        client = distributed.Client(cluster, set_as_default=False)
    if starting.signum is not None:
        client.close(timeout=CLOSE_TIMEOUT)
        cluster.close(timeout=CLOSE_TIMEOUT)
        raise KeyboardInterrupt() if starting.signum == signal.SIGINT else signals.Terminated(starting.signum)
    return cluster, client
