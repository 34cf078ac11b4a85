"""The cluster `seca sweep` starts cannot be used by another local process: it speaks mutual TLS with this run's
certificate, so a probe that finds its port cannot connect, let alone run a task (issue 27). The same probe runs a
task on a cluster without TLS (the configuration before): it is able to fail. Also the address rules of
``--scheduler`` and the one line for a peer that does not speak Dask.
"""

from __future__ import annotations

import logging
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from distributed import LocalCluster

from seca.errors import OptionError
from seca.files.output import OutputError
from seca.simulation.sweep import cluster
from seca.simulation.sweep.cluster import check_scheduler, check_tls_files, dask_client

#: what a local attacker does: connect to the port by every route Dask offers (plain TCP, TLS without a
#: certificate, TLS with a certificate of its own, a bare TLS handshake), submit a task that writes a marker file
PROBE = r"""
import socket, ssl, sys
from distributed import Client
from distributed.security import Security
address, marker, wanted = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
host, port = address.split("://")[1].rsplit(":", 1)

def plant(path):
    open(path, "w").write("ran")
    return "ran"

routes = [("tcp", address.replace("tls://", "tcp://"), None), ("tls-none", address.replace("tcp://", "tls://"), None),
          ("tls-own", address.replace("tcp://", "tls://"), Security.temporary())]
for name, target, security in routes:
    if name not in wanted:
        continue
    try:
        client = Client(target, timeout="5s", security=security)
        print(name, "CONNECTED", client.submit(plant, marker, pure=False).result(timeout=20), flush=True)
        client.close()
    except Exception as exc:
        print(name, "refused", type(exc).__name__, flush=True)
context = ssl.create_default_context()
context.check_hostname = False
context.verify_mode = ssl.CERT_NONE
try:
    if "raw-tls" in wanted:
        with socket.create_connection((host, int(port)), timeout=5) as raw, context.wrap_socket(raw) as tls:
            tls.sendall(b"\x00" * 64)
            print("raw-tls", "ANSWERED" if tls.recv(16) else "closed", flush=True)
except Exception as exc:
    print("raw-tls", "refused", type(exc).__name__, flush=True)
"""
#: every route of the probe
ROUTES = "tcp,tls-none,tls-own,raw-tls"


def probe(address: str, marker: Path, routes: str = ROUTES) -> str:
    """Run the probe in another process (another interpreter, none of this run's secrets); its report."""
    done = subprocess.run([sys.executable, "-c", PROBE, address, str(marker), routes], capture_output=True,
                          text=True, timeout=240, check=False)
    return done.stdout


def test_another_process_cannot_run_a_task_on_the_local_cluster(tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    with dask_client(1, None) as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        assert client.submit(lambda x: x + 1, 1).result() == 2  # this run's own client works
        workers = list(client.scheduler_info()["workers"])
        report = probe(address, marker)
        worker_report = probe(workers[0], tmp_path / "worker-marker")
    assert "CONNECTED" not in report and "ANSWERED" not in report, report
    assert report.count("refused") + report.count("closed") == 4, report
    assert "CONNECTED" not in worker_report, worker_report  # a worker's own port is behind the same TLS
    assert not marker.exists() and not (tmp_path / "worker-marker").exists()


def test_the_probe_runs_its_task_on_a_cluster_without_tls(tmp_path: Path) -> None:
    """The check is able to fail: on a LocalCluster as seca started it before (loopback, no TLS), the same probe
    connects and its task writes the marker."""
    marker = tmp_path / "marker"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                      silence_logs=logging.ERROR) as insecure:
        report = probe(insecure.scheduler_address, marker, "tcp")  # TLS to a plain-TCP server may hang: not tried
    assert "tcp CONNECTED ran" in report, report
    assert marker.read_text() == "ran"


@pytest.mark.parametrize("address", ["tcp://host:99999", "tcp://host:0", "tcp://host:8786\n", "tcp://host",
                                     "tcp://h$(touch x):1", "inproc://x:1", "tcp://host:8786/path"])
def test_scheduler_addresses_outside_the_rule_are_refused(address: str) -> None:
    with pytest.raises(OptionError, match="tcp://HOST:PORT"):
        check_scheduler(address)


def test_tls_scheduler_needs_the_three_files_and_tcp_takes_none(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match="tls:// together with"):
        check_scheduler("tls://host:8786")
    pem = tmp_path / "a.pem"
    pem.write_text("x")
    files = check_tls_files(pem, pem, pem)
    assert files is not None
    assert check_scheduler("tls://host:8786", files) == "tls://host:8786"
    with pytest.raises(OptionError, match="tls:// together with"):
        check_scheduler("tcp://host:8786", files)
    with pytest.raises(OptionError, match="--tls-key"):
        check_tls_files(pem, pem, None)
    with pytest.raises(OptionError, match="a readable PEM file"):
        check_tls_files(pem, pem, tmp_path / "missing.pem")
    assert check_tls_files(None, None, None) is None


def test_a_peer_that_answers_garbage_is_one_line_naming_the_protocol(monkeypatch: pytest.MonkeyPatch) -> None:
    """A peer that sends bytes that are not Dask's (here a frame header announcing exabytes) is named as such;
    the message carries no allocation size (it was 'MemoryError: Unable to allocate 2.83 EiB')."""
    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT_S", 5)
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    port = listener.getsockname()[1]

    def answer() -> None:
        for _ in range(4):
            try:
                peer, _ = listener.accept()
            except OSError:
                return
            with peer:
                peer.sendall(b"\xff" * 64)

    threading.Thread(target=answer, daemon=True).start()
    try:
        with pytest.raises(OutputError) as caught, dask_client(1, f"tcp://127.0.0.1:{port}"):
            pass
    finally:
        listener.close()
    message = str(caught.value)
    assert "\n" not in message and "EiB" not in message
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect after 5 s" in message


def test_the_trust_of_scheduler_is_in_help() -> None:
    done = subprocess.run([sys.executable, "-m", "seca.cli.main", "sweep", "--help"], capture_output=True, text=True,
                          check=True)
    text = " ".join(done.stdout.split())
    assert "trusted fully" in text and "--tls-ca-file" in text


def test_a_tls_scheduler_is_reached_with_the_three_files(tmp_path: Path) -> None:
    """``--scheduler tls://... --tls-ca-file --tls-cert --tls-key``: seca connects to a TLS cluster with PEM files
    and runs a task there; without the files the same address is refused before any connection."""
    from distributed.security import Security

    security = Security.temporary()
    files = {"ca.pem": security.tls_ca_file, "cert.pem": security.tls_client_cert, "key.pem": security.tls_client_key}
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    tls = check_tls_files(tmp_path / "ca.pem", tmp_path / "cert.pem", tmp_path / "key.pem")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1", protocol="tls://",
                      security=security, dashboard_address=None, silence_logs=logging.ERROR) as secured:
        address = secured.scheduler_address
        with dask_client(1, address, tls) as client:
            assert client.submit(lambda x: 2 * x, 21).result(timeout=30) == 42
        with pytest.raises(OptionError, match="tls:// together with"), dask_client(1, address):
            pass


def test_the_cluster_http_servers_serve_nothing_and_scratch_is_private() -> None:
    """The HTTP servers Dask starts on the scheduler (health, metrics, call stacks of running tasks) answer 404 to
    every route: no local user reads the cluster's addresses or its tasks' stacks; the workers' scratch space is a
    private folder of this run."""
    import stat
    import urllib.error
    import urllib.request

    with dask_client(1, None) as client:
        port = client.scheduler_info()["services"]["dashboard"]
        for route in ("/json/identity.json", "/metrics", "/health", "/info/main/workers.html"):
            with pytest.raises(urllib.error.HTTPError) as caught:
                urllib.request.urlopen(f"http://127.0.0.1:{port}{route}", timeout=10)
            assert caught.value.code == 404, route
        folders = client.run(lambda dask_worker: dask_worker.local_directory)
    for folder in folders.values():
        scratch = next(p for p in Path(folder).parents if p.name.startswith("seca-dask-"))
        assert not scratch.exists() or stat.S_IMODE(scratch.stat().st_mode) == 0o700
