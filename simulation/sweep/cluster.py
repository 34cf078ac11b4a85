"""The Dask cluster of `seca sweep`: a LocalCluster of worker processes behind TLS, or an existing scheduler.

Dask moves pickles: whoever can submit a task to a scheduler runs code as the user whose workers run it. So

- the :class:`~distributed.LocalCluster` that `seca sweep` starts listens on the loopback interface only and speaks
  mutual TLS with a key and a self-signed certificate made for this run in memory
  (:meth:`distributed.security.Security.temporary`): a local process that finds the port and does not hold this
  run's certificate cannot connect, let alone submit a task (tests/trust/test_sweep_cluster.py); it has one thread
  per worker process, HTTP servers without routes, a private scratch folder, workers that ignore a terminal's
  Ctrl-C (seca stops them), and no log lines below CRITICAL (a failure is seca's one line);
- an existing scheduler (``--scheduler tcp://host:8786``, or ``tls://`` with :class:`TlsFiles`) is trusted fully:
  seca sends it pickles and unpickles what it sends back. It is used as it is and left running; one that does not
  answer within :data:`SCHEDULER_TIMEOUT_S`, or answers with something that is not Dask, is one line.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dask
from distributed import Client, LocalCluster
from distributed.security import Security

from seca.errors import OptionError
from seca.files.output import OutputError
from seca.files.terminal import show

#: seconds `--scheduler` waits for the scheduler to answer before one line says it did not
SCHEDULER_TIMEOUT_S = 20
#: the address forms `--scheduler` takes: a protocol Dask connects over, a host name or address, a port
_SCHEDULER = re.compile(r"(tcp|tls)://([A-Za-z0-9_.\-]+|\[[0-9A-Fa-f:.]+\]):(\d{1,5})")
HIGHEST_PORT = 65535


@dataclass(frozen=True)
class TlsFiles:
    """The PEM files of ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key``: how seca proves itself to a
    ``tls://`` scheduler and checks the scheduler's certificate."""

    ca_file: Path
    cert: Path
    key: Path

    def security(self) -> Security:
        return Security(tls_ca_file=str(self.ca_file), tls_client_cert=str(self.cert),
                        tls_client_key=str(self.key), require_encryption=True)


def check_scheduler(address: str, tls: TlsFiles | None = None) -> str:
    """A scheduler address as Dask takes it (``tcp://host:8786``, ``tls://host:8786`` with ``tls``); refused with
    one line otherwise (the whole text: no trailing newline; a port of at most 65535)."""

    match = _SCHEDULER.fullmatch(address)
    if match is None or not 1 <= int(match.group(3)) <= HIGHEST_PORT:
        raise OptionError("--scheduler", "a Dask scheduler address tcp://HOST:PORT or tls://HOST:PORT, port 1 to "
                          f"{HIGHEST_PORT}", f"got {show(address)!r}")
    if (match.group(1) == "tls") != (tls is not None):
        raise OptionError("--scheduler", "tls:// together with --tls-ca-file, --tls-cert and --tls-key; tcp:// "
                          "without them", f"got {show(address)!r} {'with' if tls else 'without'} TLS files")
    return address


def check_tls_files(ca_file: Path | None, cert: Path | None, key: Path | None) -> TlsFiles | None:
    """The three TLS options, all given or none; each a readable regular file (one line otherwise)."""

    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if all(path is None for path in given.values()):
        return None
    for option, path in given.items():
        if path is None:
            raise OptionError(option, "--tls-ca-file, --tls-cert and --tls-key go together", "missing")
        if not (os.path.isfile(path) and os.access(path, os.R_OK)):
            raise OptionError(option, "a readable PEM file", f"{show(path)} is not a readable regular file")
    return TlsFiles(Path(ca_file), Path(cert), Path(key))  # type: ignore[arg-type]


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None, tls: TlsFiles | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: on an existing scheduler (used as it is, left running), or on a LocalCluster of
    ``workers`` processes with one thread each, on the loopback interface behind this run's TLS certificate,
    only errors logged (closed afterwards)."""

    if scheduler is not None:
        client = _connect(check_scheduler(scheduler, tls), None if tls is None else tls.security())
        try:
            yield client
        finally:
            client.close()
        return
    security = Security.temporary()  # this run's key and certificate, in memory only
    with _quiet_dask(), tempfile.TemporaryDirectory(prefix="seca-dask-") as scratch:
        # the HTTP servers Dask starts on every node (health, metrics, call stacks) serve no route; the workers'
        # scratch space is a private folder of this run (mkdtemp: 0700), not the shared /tmp/dask-scratch-space
        with dask.config.set({"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}), \
                _workers_ignore_ctrl_c():
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   protocol="tls://", security=security, dashboard_address="127.0.0.1:0",
                                   silence_logs=logging.CRITICAL, local_directory=scratch)
        try:
            with Client(cluster, security=security) as client:
                yield client
        finally:
            cluster.close()


def _connect(address: str, security: Security | None) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` within :data:`SCHEDULER_TIMEOUT_S`, else one line.

    Dask's own ``timeout`` covers a refused connection, not a peer that accepts and never answers (its handshake
    waits for ever): the client is made in a daemon thread that is abandoned after the deadline."""

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s", security=security)
        except BaseException as exc:  # a garbage peer makes Dask raise anything, MemoryError too
            box["error"] = exc

    thread = threading.Thread(target=connect, name="seca-sweep-connect", daemon=True)
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 2.0)
    if "client" in box:
        return box["client"]
    raise OutputError(f"--scheduler {show(address)}: {_failure(box.get('error'))}; is a Dask scheduler "
                      "listening there?")


def _failure(error: BaseException | None) -> str:
    """Why the connection failed, in words: no answer, a refusal, TLS, or a peer that does not speak Dask."""

    if error is None:
        reason = "no answer"
    elif isinstance(error, MemoryError | ValueError | TypeError | KeyError | IndexError) or (
            "msgpack" in type(error).__module__):
        reason = "the peer answered with bytes that are not Dask's protocol"
    else:
        reason = f"{type(error).__name__}: {show(error)[:120]}"
    return f"cannot connect after {SCHEDULER_TIMEOUT_S} s ({reason})"


@contextlib.contextmanager
def _workers_ignore_ctrl_c() -> Iterator[None]:
    """SIGINT ignored while the worker processes start, so that they inherit it ignored (Python keeps an ignored
    SIGINT): a terminal's Ctrl-C, sent to the whole process group, stops seca (one line) and seca stops the
    workers, instead of each worker printing its own KeyboardInterrupt traceback. Restored before the run."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Nothing below CRITICAL from distributed's loggers in this process and the workers: a failed task reaches
    seca as its exception (one line, exit 2), a lost connection or an interrupt as one line; the cluster's own
    ERROR records (a task's traceback, the keys an interrupted run forgot) would only repeat them in many lines."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)
