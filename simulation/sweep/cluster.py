"""The Dask cluster of `seca sweep`: a LocalCluster of worker processes, or an existing scheduler.

A :class:`~distributed.LocalCluster` has one thread per worker process, listens on the loopback interface only and
logs errors only; an existing scheduler (``--scheduler tcp://host:8786``) is used as it is and left running, and
one that does not answer within :data:`SCHEDULER_TIMEOUT_S` is one line.
"""

from __future__ import annotations

import contextlib
import logging
import re
import threading
from collections.abc import Iterator
from typing import Any

from distributed import Client, LocalCluster

from seca.errors import OptionError
from seca.files.output import OutputError
from seca.files.terminal import show

#: seconds `--scheduler` waits for the scheduler to answer before one line says it did not
SCHEDULER_TIMEOUT_S = 20
_SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[A-Za-z0-9_.\-\[\]:]+(:\d{1,5})?$")


def check_scheduler(address: str) -> str:
    """A scheduler address as Dask takes it (``tcp://host:8786``); refused with one line otherwise."""

    if not _SCHEDULER.match(address):
        raise OptionError("--scheduler", "a Dask scheduler address such as tcp://host:8786",
                          f"got {show(address)!r}")
    return address


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None) -> Iterator[Any]:
    """A ``distributed.Client``: on an existing scheduler (used as it is, left running), or on a LocalCluster of
    ``workers`` processes with one thread each on the loopback interface, only errors logged (closed afterwards)."""

    if scheduler is not None:
        client = _connect(check_scheduler(scheduler))
        try:
            yield client
        finally:
            client.close()
        return
    with _quiet_dask():
        # loopback only; the scheduler's HTTP server (health, metrics) on a free port: the default 8787 may be taken
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()


def _connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` within :data:`SCHEDULER_TIMEOUT_S`, else one line.

    Dask's own ``timeout`` covers a refused connection, not a peer that accepts and never answers (its handshake
    waits for ever): the client is made in a daemon thread that is abandoned after the deadline."""

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except Exception as exc:
            box["error"] = exc

    thread = threading.Thread(target=connect, name="seca-sweep-connect", daemon=True)
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 2.0)
    if "client" in box:
        return box["client"]
    reason = f"{type(box['error']).__name__}: {show(box['error'])[:120]}" if "error" in box else "no answer"
    raise OutputError(f"--scheduler {show(address)}: cannot connect after {SCHEDULER_TIMEOUT_S} s ({reason}); is a "
                      "Dask scheduler listening there?")


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Only errors from distributed's loggers in this process (start-up and shut-down chatter stays out)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)
