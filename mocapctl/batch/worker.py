"""Dask preload of the local cluster's worker processes: SIGINT is the batch process's business.

A terminal's Ctrl-C goes to the whole process group, the workers included;
a worker that took it would die under its running take. Dask runs
``dask_setup`` on the worker's main thread as it starts, before any task.
(Ignoring SIGINT in the parent while the workers start would also carry
over, but would lose a Ctrl-C in those seconds; blocking it does not carry
over: multiprocessing's children unblock it.)
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
