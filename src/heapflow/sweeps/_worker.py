"""Dask worker preload of a local sweep cluster: Ctrl-C belongs to the client.

A terminal's Ctrl-C reaches every process of its process group, the local worker
processes included. They ignore it, so that only the client (the ``heapflow sweep``
process) reacts: it cancels the pending runs, writes what is done and then closes
the cluster, instead of every worker printing its own KeyboardInterrupt.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    """Called by distributed in each worker process at start-up."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
