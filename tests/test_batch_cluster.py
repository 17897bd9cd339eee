"""``mocapctl batch`` under attack, its Dask side: who may connect to the local cluster, a take
that hangs, a worker killed under its take, a scheduler that is not one (issue 23: 8, 13, 16, 25).

Dask is slow to start: the tests of the engine share one local cluster (``local_engine``);
the others are real batch processes, each bounded in time.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import time
from pathlib import Path

import pytest

from mocapctl.files import atomic_output
from tests.support.batchruns import (batch_in_background, connect_client, temporaries, wait_until,
                                     worker_processes)
from tests.support.cli import main_cli, run_mocapctl
from tests.support.takes import bvh_takes

pytest.importorskip("distributed", reason="Dask distributed is the batch extra: pip install 'mocapctl[batch]' "
                                   "(the test extra has it)")

FROM_UNITS = ["--from-units", "cm"]
MANIFEST = "mocapctl-batch.jsonl"




def _hanging_input(folder: Path, name: str) -> Path:
    """An input whose take never ends: a FIFO no one writes (convert waits in its ``open``,
    its output's temporary already made)."""
    p = folder / name
    os.mkfifo(p)
    return p


def _records(out: Path) -> dict[str, dict]:
    """The manifest's records by output name (none yet: {}; a line being written: not yet)."""
    path = out / MANIFEST
    lines = path.read_text().splitlines(keepends=True) if path.exists() else []
    return {Path(r["output"]).name: r for r in (json.loads(line) for line in lines if line.endswith("\n"))}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---- 8: the local cluster lets in only who holds this run's certificate ------------------------

@pytest.fixture(scope="module")
def local_engine():
    from mocapctl.batch.engine import open_engine

    with open_engine(jobs=1) as engine:
        yield engine


@pytest.mark.xdist_group("local_cluster")  # one worker: they share local_engine, one Dask cluster
def test_the_local_cluster_speaks_tls_and_a_client_without_its_certificate_cannot_run_code(local_engine):
    from distributed.security import Security

    ours = local_engine.client.scheduler.address
    assert local_engine.client.submit(os.getpid).result(timeout=30) != os.getpid()  # the batch's own client works
    plain = "tcp://" + ours.split("://", 1)[1]
    for address, security in ((ours, None), (plain, None), (ours, Security.temporary())):  # another certificate
        start = time.monotonic()
        with pytest.raises(Exception):  # noqa: B017 - Dask's error differs by how the handshake fails
            client = connect_client(address, security)
            try:
                client.submit(os.getuid).result(timeout=10)  # what the attacker wanted
            finally:
                client.close(timeout=5)
        assert time.monotonic() - start < 15
    assert ours.startswith("tls://127.0.0.1:")


@pytest.mark.xdist_group("local_cluster")  # one worker: they share local_engine, one Dask cluster
def test_the_local_clusters_http_ports_serve_no_logs_or_call_stacks_without_dashboard(local_engine):
    # plain HTTP on 127.0.0.1, no certificate asked: any local user read the scheduler's logs and
    # the live call stacks of the running takes (/info/...), past the TLS of the cluster itself
    import urllib.error
    import urllib.request

    info = local_engine.client.scheduler_info()
    ports = [info["services"]["dashboard"]] + [w["services"]["dashboard"] for w in info["workers"].values()]
    worker = next(iter(info["workers"]))
    for port in ports:
        base = f"http://127.0.0.1:{port}"
        with urllib.request.urlopen(base + "/health", timeout=10) as r:
            assert r.status == 200
        for path in ("/info/main/logs.html", "/info/main/workers.html", "/json/identity.json",
                     "/info/call-stacks/" + urllib.parse.quote(worker, safe="") + ".html", "/metrics"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(base + path, timeout=10).close()
            assert e.value.code == 404, (port, path)


@pytest.mark.xdist_group("local_cluster")  # one worker: they share local_engine, one Dask cluster
def test_a_take_over_its_time_limit_has_its_worker_restarted_and_the_cluster_goes_on(local_engine):
    before = local_engine.submit(os.getpid).result(timeout=30)  # the one worker's process
    stuck = local_engine.submit(time.sleep, 3600)
    wait_until(lambda: any(local_engine.client.processing().values()), 30, "the sleeping task runs")
    assert local_engine.stop(stuck) is True
    assert local_engine.submit(os.getpid).result(timeout=60) != before  # the process that ran it is gone
    assert local_engine.submit(sum, [1, 2]).result(timeout=30) == 3


# ---- 16: a --scheduler that is not one -----------------------------------------------------------

def test_a_scheduler_address_that_is_not_one_is_usage_exit_2_at_once(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"], frames=40)
    for address in ("foo", "tcp://127.0.0.1:99999", "http://127.0.0.1:8786", "tcp://:8786"):
        start = time.monotonic()
        r = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / "{stem}.trc"),
                         *FROM_UNITS, "--scheduler", address, timeout=30)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.decode().splitlines()
        assert len(lines) == 1 and repr(address) in lines[0] and "tcp://HOST:PORT" in lines[0], lines
        assert time.monotonic() - start < 10
    assert not (tmp_path / "o").exists()


def test_a_scheduler_whose_host_is_no_host_name_or_ipv6_address_is_usage_exit_2(tmp_path):
    # a label longer than 63 bytes or an empty one, which the IDNA codec refuses, and brackets
    # that hold no IPv6 address: a usage error, never an internal error or a lookup
    bvh_takes(tmp_path / "in", ["a.bvh"], frames=40)
    for address in ("tcp://" + "a" * 70 + ".example:8786", "tcp://a..b:8786", "tls://[:]:8786", "[::g]:8786"):
        r = main_cli("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / "{stem}.trc"),
                     *FROM_UNITS, "--scheduler", address)
        assert r.returncode == 2, (address, r.stderr)
        lines = r.stderr.decode().splitlines()
        assert len(lines) == 1 and repr(address) in lines[0] and "internal" not in lines[0], lines
    assert not (tmp_path / "o").exists()


def test_a_scheduler_where_nothing_listens_fails_in_seconds_with_one_line_before_any_take_runs(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh", "b.bvh"], frames=40)
    address = f"tcp://127.0.0.1:{_free_port()}"
    start = time.monotonic()
    r = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / "{stem}.trc"),
                     *FROM_UNITS, "--scheduler", address, timeout=60)
    assert time.monotonic() - start < 15
    assert r.returncode == 1, r.stderr
    assert r.stderr.decode().splitlines() == [f"mocapctl: error: cannot reach the Dask scheduler at {address}: "
                                              "Connection refused"]
    assert not (tmp_path / "o").exists()  # no take ran, nothing was written


# ---- 13: a take that hangs ------------------------------------------------------------------------

def test_a_take_that_hangs_in_the_batch_process_fails_after_take_timeout_and_the_rest_run(tmp_path):
    """--jobs 1: every take runs in the batch process itself (here the hanging one first)."""
    src = tmp_path / "in"
    bvh_takes(src, ["b.bvh"], frames=40)
    hang = _hanging_input(src, "a.bvh")
    out = tmp_path / "out"
    start = time.monotonic()
    # 10 s: b, the first take to run through, imports (1.2 s at load 3; 2 s was too short beside another test)
    r = run_mocapctl("batch", "convert", str(hang), str(src / "b.bvh"), "-o", str(out / "{stem}.trc"),
                     *FROM_UNITS, "--jobs", "1", "--take-timeout", "10", timeout=60)
    assert time.monotonic() - start < 30
    assert r.returncode == 1, r.stderr
    records = _records(out)
    assert records["a.trc"]["status"] == "failed" and "longer than 10 s (--take-timeout)" in records["a.trc"]["error"]
    assert records["b.trc"]["status"] == "done" and (out / "b.trc").exists()
    assert b"Traceback" not in r.stderr and temporaries(out) == []


def test_take_timeout_is_a_finite_number_of_seconds_or_usage_exit_2(tmp_path):
    bvh_takes(tmp_path / "in", ["a.bvh"], frames=40)
    for value in ("nan", "inf", "1e300", "-1"):
        r = main_cli("batch", "convert", str(tmp_path / "in" / "a.bvh"), "-o", str(tmp_path / "o" / "{stem}.trc"),
                     *FROM_UNITS, "--jobs", "1", "--take-timeout", value)
        assert r.returncode == 2 and b"--take-timeout" in r.stderr, (value, r.stderr)
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_take_that_hangs_in_a_worker_fails_after_take_timeout_and_the_rest_run(tmp_path):
    src = tmp_path / "in"
    bvh_takes(src, ["a.bvh", "c.bvh", "d.bvh", "e.bvh"], frames=40)  # a: the first take, in the batch process
    hang = _hanging_input(src, "b.bvh")                  # b: in a worker, as c, d and e
    out = tmp_path / "out"
    inputs = [str(src / n) for n in ("a.bvh", "b.bvh", "c.bvh", "d.bvh", "e.bvh")]
    assert inputs[1] == str(hang)
    start = time.monotonic()
    r = run_mocapctl("batch", "convert", *inputs, "-o", str(out / "{stem}.trc"), *FROM_UNITS,
                     "--jobs", "2", "--take-timeout", "10", timeout=180)  # a fresh worker's first take imports
    assert time.monotonic() - start < 120
    assert r.returncode == 1, r.stderr
    records = _records(out)
    assert records["b.trc"]["status"] == "failed" and "longer than 10 s" in records["b.trc"]["error"]
    assert [records[n]["status"] for n in ("a.trc", "c.trc", "d.trc", "e.trc")] == ["done"] * 4, records
    assert b"Traceback" not in r.stderr and temporaries(out) == []


def test_one_sigterm_stops_a_batch_whose_take_hangs_promptly_with_its_manifest_and_no_temporary(tmp_path):
    src = tmp_path / "in"
    bvh_takes(src, ["a.bvh", "c.bvh"], frames=40)
    hang = _hanging_input(src, "b.bvh")
    out = tmp_path / "out"
    with batch_in_background("batch", "convert", str(src / "a.bvh"), str(hang), str(src / "c.bvh"),
                             "-o", str(out / "{stem}.trc"), *FROM_UNITS, "--jobs", "2") as proc:
        # the hanging take is in a worker when its temporary is there, and c is done when recorded
        wait_until(lambda: temporaries(out) and "c.trc" in _records(out), 120,
                   "b runs and c is done", proc)
        workers = worker_processes(proc.pid)
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)  # one SIGTERM, to the batch process only
        _, stderr = proc.communicate(timeout=60)
        assert time.monotonic() - start < 20, stderr
    assert proc.returncode == 143, stderr
    assert b"Traceback" not in stderr and b"interrupted" in stderr, stderr.decode()
    records = _records(out)
    assert sorted(records) == ["a.trc", "c.trc"] and all(r["status"] == "done" for r in records.values())
    assert temporaries(out) == []
    assert not [w for w in workers if w.is_running() and w.status() != "zombie"]


# ---- 25: a worker killed under its take -----------------------------------------------------------

def test_a_worker_killed_mid_take_has_its_take_retried_right_and_leaves_no_temporary(tmp_path):
    src = tmp_path / "in"
    bvh_takes(src, ["a.bvh"], frames=40)
    big = bvh_takes(tmp_path / "big", ["b.bvh"], frames=12000)[0]
    (src / "b.bvh").write_bytes(big.read_bytes())
    expected = tmp_path / "single.trc"
    assert main_cli("convert", str(big), str(expected), *FROM_UNITS).returncode == 0
    out = tmp_path / "out"
    with batch_in_background("batch", "convert", str(src / "*.bvh"), "-o", str(out / "{stem}.trc"),
                             *FROM_UNITS, "--jobs", "2") as proc:
        wait_until(lambda: (out / "a.trc").exists() and temporaries(out), 120, "b's temporary is made in a worker", proc)
        killed = worker_processes(proc.pid)
        assert killed
        for w in killed:
            w.kill()  # kill -9, under the take
        _, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    assert (out / "b.trc").read_bytes() == expected.read_bytes()
    assert {n: r["status"] for n, r in _records(out).items()} == {"a.trc": "done", "b.trc": "done"}
    assert temporaries(out) == []


# ---- no temporary outlives its run (4, the other half) ------------------------------------------------

def test_a_take_s_temporary_that_lost_the_race_to_its_output_is_removed_not_kept(tmp_path):
    from mocapctl.files import tagged_temporaries

    out = tmp_path / "o.trc"
    with tagged_temporaries("run1-0"):
        with pytest.raises(OSError, match="another command wrote it") as e:
            with atomic_output(out) as fp:
                fp.write(b"ours")
                out.write_bytes(b"theirs")  # another run published the same output meanwhile
    assert "kept" not in str(e.value)
    assert out.read_bytes() == b"theirs" and temporaries(tmp_path) == []


def test_a_run_removes_the_temporaries_of_its_own_takes_by_name_and_no_other(tmp_path):
    from mocapctl.files import remove_temporaries, tagged_temporaries

    names = [".mocapctl-run1-0-x1y2z3.trc", ".mocapctl-run1-12-abc.trc",  # this run's takes'
             ".mocapctl-run10-0-abc.trc", ".mocapctl-k2j3h4l5.trc", ".mocapctl-run2-0-q.trc", "run1-0.trc"]
    for n in names:
        (tmp_path / n).write_bytes(b"")
    (tmp_path / ".mocapctl-run1-3-frames").mkdir()  # a folder of PNGs' temporary
    (tmp_path / ".mocapctl-run1-3-frames" / "f0001.png").write_bytes(b"")
    removed = remove_temporaries(str(tmp_path), "run1")
    assert sorted(Path(p).name for p in removed) == [".mocapctl-run1-0-x1y2z3.trc", ".mocapctl-run1-12-abc.trc",
                                                     ".mocapctl-run1-3-frames"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names[2:])
    with tagged_temporaries("run3-7"), atomic_output(tmp_path / "n.trc") as fp:
        assert Path(fp.name).name.startswith(".mocapctl-run3-7-")


# ---- red team: a signal while the local cluster starts ---------------------------------------------

def test_a_sigterm_while_the_local_cluster_starts_stops_the_run_with_no_dask_traceback(tmp_path):
    src = tmp_path / "in"
    bvh_takes(src, [f"t{i}.bvh" for i in range(6)], frames=40)
    out = tmp_path / "out"
    with batch_in_background("batch", "convert", str(src / "*.bvh"), "-o", str(out / "{stem}.trc"), *FROM_UNITS,
                             "--jobs", "2") as proc:
        # the first take ran here; the cluster is starting when its first worker process is there
        wait_until(lambda: worker_processes(proc.pid), 120, "the cluster starts", proc)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    text = stderr.decode()
    assert "Traceback" not in text and "Exception ignored" not in text, text
    assert text.count("\n") == 1 and "interrupted" in text, text
    assert [r["status"] for r in _records(out).values()] == ["done"]
    assert temporaries(out) == []


def test_the_local_cluster_works_in_a_folder_of_its_own_not_a_shared_dask_scratch_space(tmp_path):
    # $TMPDIR/dask-scratch-space, Dask's default, made first by another user (world-writable):
    # who owns it can swap the workers' folders in it. The run's own folder goes with the run.
    tmp = tmp_path / "tmp"
    shared = tmp / "dask-scratch-space"
    shared.mkdir(parents=True)
    shared.chmod(0o777)
    src = tmp_path / "in"
    bvh_takes(src, ["a.bvh", "b.bvh", "c.bvh"], frames=40)
    out = tmp_path / "out"
    r = run_mocapctl("batch", "convert", str(src / "*.bvh"), "-o", str(out / "{stem}.trc"), *FROM_UNITS,
                     "--jobs", "2", timeout=180, env_extra={"TMPDIR": str(tmp)})
    assert r.returncode == 0, r.stderr
    assert [r["status"] for r in _records(out).values()] == ["done"] * 3
    assert list(shared.iterdir()) == [] and [p.name for p in tmp.iterdir()] == ["dask-scratch-space"]


@pytest.mark.slow
def test_a_scheduler_address_where_something_listens_and_never_answers_fails_in_bounded_time(tmp_path):
    # it passed the plain connect, then Dask's Client waited on it forever (its timeout did not hold)
    import threading

    bvh_takes(tmp_path / "in", ["a.bvh"], frames=40)
    server = socket.create_server(("127.0.0.1", 0))
    held, stop = [], threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            with contextlib.suppress(OSError):
                held.append(server.accept()[0])  # and never a byte

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        start = time.monotonic()
        r = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / "{stem}.trc"),
                         *FROM_UNITS, "--scheduler", address, timeout=120)
        seconds = time.monotonic() - start
    finally:
        stop.set()
        thread.join(5)
        for c in held:
            c.close()
        server.close()
    assert r.returncode == 1, r.stderr
    lines = r.stderr.decode().splitlines()
    assert len(lines) == 1 and address in lines[0] and "did not answer" in lines[0], lines
    assert seconds < 60
    assert not list((tmp_path / "o").glob("*.trc"))
