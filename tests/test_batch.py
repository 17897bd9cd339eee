"""``mocapctl batch``: many takes through one command, locally or on a Dask cluster.

The batch runs are real processes (they start a Dask LocalCluster of at most
two workers: the machine has two cores); the single runs they are compared
with go through the CLI edge in this process.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import click
import pytest

from mocapctl.batch import manifest as mf
from mocapctl.commands.batch import file_command
from mocapctl.batch.errors import BatchUsageError, MissingEngineError
from mocapctl.batch.runner import run_job
from mocapctl.batch.takes import Source, expand, fields, plan, read_list, template_folder
from tests.support.cli import checkout_env, main_cli, run_mocapctl
from tests.support.takes import cmu_like_bvh

FROM_UNITS = ["--from-units", "cm"]  # a BVH declares no units; TRC wants them


def _takes(folder: Path, n: int, frames: int = 40) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        p = folder / f"take{i:02d}.bvh"
        p.write_bytes(cmu_like_bvh(frames=frames, seed=i))
        paths.append(p)
    return paths


def _single(tmp: Path, inputs, ext: str, *options: str) -> dict[str, bytes]:
    out = tmp / "single"
    out.mkdir()
    for p in inputs:
        r = main_cli("convert", str(p), str(out / (p.stem + ext)), *options)
        assert r.returncode == 0, r.stderr
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _manifest(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _outputs(folder: Path, ext: str) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.glob("*" + ext)}


# ---- the runs the issue asks for ----------------------------------------------------------------

def test_a_batch_convert_is_byte_identical_to_single_runs_and_a_rerun_skips_all(tmp_path):
    inputs = _takes(tmp_path / "in", 20)
    expected = _single(tmp_path, inputs, ".trc", *FROM_UNITS)
    r = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "out" / "{stem}.trc"),
                     *FROM_UNITS, "--jobs", "2", timeout=600)
    assert r.returncode == 0, r.stderr
    assert _outputs(tmp_path / "out", ".trc") == expected
    records = _manifest(tmp_path / "out" / mf.NAME)
    assert [rec["status"] for rec in records] == ["done"] * 20
    assert [Path(rec["output"]).name for rec in records] == sorted(expected)
    first = records[0]
    assert first["options"] == FROM_UNITS and first["command"] == "convert" and first["error"] is None
    assert first["size"] == len(expected["take00.trc"]) and first["seconds"] > 0
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.trc")}

    again = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o",
                         str(tmp_path / "out" / "{stem}.trc"), *FROM_UNITS, "--jobs", "2", timeout=600)
    assert again.returncode == 0, again.stderr
    assert b"0 done, 20 skipped, 0 failed" in again.stderr
    assert [rec["status"] for rec in _manifest(tmp_path / "out" / mf.NAME)] == ["skipped"] * 20
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.trc")} == mtimes


def test_one_corrupt_input_fails_alone_and_waits_for_retry_failed(tmp_path):
    inputs = _takes(tmp_path / "in", 4)
    inputs[1].write_bytes(b"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n")
    args = ["batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "out" / "{stem}.trc"),
            *FROM_UNITS, "--jobs", "2"]
    r = run_mocapctl(*args, timeout=600)
    assert r.returncode == 1, r.stderr
    assert sorted(p.name for p in (tmp_path / "out").glob("*.trc")) == ["take00.trc", "take02.trc", "take03.trc"]
    records = {Path(rec["input"]).name: rec for rec in _manifest(tmp_path / "out" / mf.NAME)}
    bad = records["take01.bvh"]
    assert bad["status"] == "failed" and bad["code"] == 2 and bad["size"] is None
    assert "take01.bvh:4:" in bad["error"] and "\n" not in bad["error"]
    assert all(records[f"take0{i}.bvh"]["status"] == "done" for i in (0, 2, 3))
    stderr = r.stderr.decode()
    assert "take01.bvh" in stderr and "3 done, 0 skipped, 1 failed" in stderr and mf.NAME in stderr
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".mocapctl-")]

    # a rerun does not try the failure again (it would fail again) but still says so
    again = run_mocapctl(*args, timeout=600)
    assert again.returncode == 1 and b"1 failed before, not retried" in again.stderr
    # mended, --retry-failed runs it (and only it: the others are there)
    inputs[1].write_bytes(cmu_like_bvh(frames=40, seed=1))
    fixed = run_mocapctl(*args, "--retry-failed", timeout=600)
    assert fixed.returncode == 0, fixed.stderr
    assert b"1 done, 3 skipped, 0 failed" in fixed.stderr
    assert len(list((tmp_path / "out").glob("*.trc"))) == 4


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask() -> str:
    exe = Path(sys.executable).with_name("dask")
    if not exe.exists():
        pytest.skip("the dask command is not installed (pip install 'mocapctl[batch]')")
    return str(exe)


def _wait_for_port(port: int, proc: subprocess.Popen, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"dask scheduler exited with {proc.returncode}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise AssertionError(f"no dask scheduler on 127.0.0.1:{port} after {seconds} s")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=20)


def test_a_batch_on_a_real_dask_scheduler_and_worker_gives_the_same_outputs(tmp_path):
    dask = _dask()
    inputs = _takes(tmp_path / "in", 6)
    expected = _single(tmp_path, inputs, ".trc", *FROM_UNITS)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = checkout_env()
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = []
    try:
        procs.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                      stderr=open(logs / "scheduler.log", "wb")))
        _wait_for_port(port, procs[0], 60)
        procs.append(subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=open(logs / "worker.log", "wb")))
        r = run_mocapctl("batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o",
                         str(tmp_path / "out" / "{stem}.trc"), *FROM_UNITS, "--scheduler", address, timeout=600)
        assert r.returncode == 0, r.stderr + (logs / "worker.log").read_bytes()[-2000:]
        assert _outputs(tmp_path / "out", ".trc") == expected
        assert [rec["status"] for rec in _manifest(tmp_path / "out" / mf.NAME)] == ["done"] * 6
    finally:
        for p in reversed(procs):
            _stop(p)


# ---- usage, without a cluster --------------------------------------------------------------------

def test_usage_errors_exit_2_before_any_take_runs(tmp_path):
    _takes(tmp_path / "in", 2, frames=3)
    pattern = str(tmp_path / "in" / "*.bvh")
    cases = [
        (["batch", "convert", pattern, "-o", str(tmp_path / "out.trc")], "names no field"),
        (["batch", "convert", pattern, "-o", str(tmp_path / "{base}.trc")], "unknown field {base}"),
        (["batch", "convert", str(tmp_path / "none" / "*.bvh"), "-o", "{stem}.trc"], "matches no file"),
        (["batch", "convert", pattern, "-o", str(tmp_path / "{stem}.trc"), "--no-such"], "no option '--no-such'"),
        (["batch", "convert", pattern, "-o", str(tmp_path / "{stem}.trc"), "--units", "parsecs"], "parsecs"),
        (["batch", "info", pattern, "-o", str(tmp_path / "{stem}.txt")], "writes no output"),
        (["batch", "capture", pattern, "-o", str(tmp_path / "{stem}.txt")], "not a file-to-file"),
        (["batch", "nothing", pattern, "-o", str(tmp_path / "{stem}.txt")], "no command 'nothing'"),
        (["batch", "convert", pattern, "-o", str(tmp_path / "x{ext}.trc")], "would both write"),
    ]
    for args, text in cases:
        r = main_cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert text in r.stderr.decode(), (args, r.stderr)
        assert b"\n" not in r.stderr.rstrip(b"\n"), r.stderr
    assert not (tmp_path / mf.NAME).exists()


def test_every_file_to_file_command_qualifies_by_its_shape():
    from mocapctl.cli import cli

    ctx = click.Context(cli)
    names = {}
    for name in cli.list_commands(ctx):
        try:
            fc = file_command(name, cli.get_command(ctx, name), "x:y")
        except BatchUsageError:
            continue
        names[name] = fc.output_option
    assert names["convert"] is None  # OUTPUT is its second argument
    assert names["render"] == names["fk"] == names["smooth"] == names["trim"] == names["retarget"] == "--output"
    assert not {"capture", "info", "devices", "batch"} & set(names)


def test_a_command_option_takes_its_values_along_and_the_rest_are_inputs():
    from mocapctl.commands.convert import convert
    from mocapctl.commands.render import render

    fc = file_command("convert", convert, "mocapctl.commands.convert:convert")
    inputs, options = fc.split(["a.bvh", "--from-units", "cm", "b.bvh", "--fps=30", "--partial", "--", "-x.bvh"])
    assert inputs == ["a.bvh", "b.bvh", "-x.bvh"]
    assert options == ["--from-units", "cm", "--fps=30", "--partial"]
    take = plan([Source("a.bvh", ".")], "out/{stem}.trc")[0]
    assert fc.argv(take, options, force=True) == ["a.bvh", "out/a.trc", *options, "--force"]
    rc = file_command("render", render, "mocapctl.commands.render:render")
    assert rc.argv(take, ["--size", "64x36"]) == ["a.bvh", "--output", "out/a.trc", "--size", "64x36"]
    with pytest.raises(BatchUsageError, match="needs a value"):
        fc.split(["a.bvh", "--from-units"])


def test_template_fields_and_the_tree_below_a_glob(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for p in ("cmu/01/01_01.bvh", "cmu/02/02_01.bvh", "cmu/top.bvh", "subject.asf", "subject.amc"):
        Path(p).parent.mkdir(parents=True, exist_ok=True)
        Path(p).write_text("x")
    sources = expand(["cmu/**/*.bvh", "subject.asf?motion=subject.amc"])
    assert [s.path for s in sources] == ["cmu/01/01_01.bvh", "cmu/02/02_01.bvh", "cmu/top.bvh",
                                         "subject.asf?motion=subject.amc"]
    assert fields(sources[0]) == {"stem": "01_01", "name": "01_01.bvh", "ext": "bvh", "parent": "cmu/01",
                                  "relpath": "01/01_01", "reldir": "01"}
    assert fields(sources[3])["stem"] == "subject"
    takes = plan(sources, "out/{relpath}.trc")
    assert [t.output for t in takes] == ["out/01/01_01.trc", "out/02/02_01.trc", "out/top.trc", "out/subject.trc"]
    assert [t.output for t in plan(sources[:2], "{parent}/{stem}.mp4")] == ["cmu/01/01_01.mp4", "cmu/02/02_01.mp4"]
    assert template_folder("out/{relpath}.trc") == "out" and template_folder("{parent}/{stem}.trc") == "."
    assert read_list("# todo\ncmu/top.bvh\n\n  subject.asf  \n") == ["cmu/top.bvh", "subject.asf"]
    with pytest.raises(BatchUsageError, match="no such file"):
        expand([], ["cmu/missing.bvh"])


def test_the_manifest_keeps_the_latest_record_of_each_output_and_survives_a_torn_line(tmp_path):
    path = str(tmp_path / mf.NAME)
    m = mf.Manifest(path)
    m.append(mf.record("convert", [], "a.bvh", str(tmp_path / "a.trc"), "failed", 0.1, "bad", 2))
    m.append(mf.record("convert", [], "b.bvh", str(tmp_path / "b.trc"), "done", 0.2))
    m.append(mf.record("convert", [], "a.bvh", str(tmp_path / "a.trc"), "done", 0.3))
    m.close()
    with open(path, "a") as fp:
        fp.write('{"input": "c.bvh", "outp')  # a run killed mid-line
    latest = mf.load(path)
    assert {Path(k).name: r["status"] for k, r in latest.items()} == {"a.trc": "done", "b.trc": "done"}
    m2 = mf.Manifest(path)
    m2.compact([str(tmp_path / "b.trc"), str(tmp_path / "a.trc")])
    assert [Path(r["output"]).name for r in _manifest(Path(path))] == ["b.trc", "a.trc"]


def test_without_dask_batch_says_which_extra_to_install(tmp_path, monkeypatch):
    from mocapctl.batch import engine

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(MissingEngineError, match=r"pip install 'mocapctl\[batch\]'") as e:
        with engine.open_engine(jobs=1):
            pass
    assert e.value.exit_code == 1


def test_help_lists_batch_and_imports_no_dask():
    code = ("import sys; from mocapctl.cli import main\n"
            "try: main(['batch', '--help'])\n"
            "except SystemExit: pass\n"
            "heavy = [m for m in ('distributed', 'dask', 'numpy', 'numba') if m in sys.modules]\n"
            "print('HEAVY', heavy)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, env=checkout_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    assert b"TEMPLATE" in r.stdout and b"HEAVY []" in r.stdout


# ---- one take, as a worker runs it ---------------------------------------------------------------

def test_a_take_on_a_worker_thread_installs_no_signal_handler_and_writes_what_the_command_writes(tmp_path):
    src = tmp_path / "a.bvh"
    src.write_bytes(cmu_like_bvh(frames=30, seed=3))
    r = main_cli("smooth", str(src), "--cutoff", "6", "-o", str(tmp_path / "single.ndjson"))
    assert r.returncode == 0, r.stderr
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    seen, result = [], {}

    def spy(*args):
        seen.append(args)
        raise AssertionError("signal.signal called off the main thread")

    real = signal.signal
    signal.signal = spy
    try:
        t = threading.Thread(target=lambda: result.update(run_job(
            "mocapctl.commands.smooth:smooth", [str(src), "--cutoff", "6", "-o", str(tmp_path / "take.ndjson")])))
        t.start()
        t.join(120)
    finally:
        signal.signal = real
    assert not seen and result["code"] == 0 and result["error"] is None, result
    assert (tmp_path / "take.ndjson").read_bytes() == (tmp_path / "single.ndjson").read_bytes()
    assert {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)} == before


def test_a_failed_take_is_its_exit_code_and_the_edge_s_one_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_bytes(b"HIERARCHY\nROOT x\n{\n\tOFFSET 0 0 z\x07q\n")
    out = run_job("mocapctl.commands.convert:convert", [str(bad), str(tmp_path / "bad.trc"), *FROM_UNITS])
    single = main_cli("convert", str(bad), str(tmp_path / "bad.trc"), *FROM_UNITS)
    assert out["code"] == single.returncode == 2
    assert single.stderr.decode().strip() == f"mocapctl: error: {out['error']}"
    assert "\\x07" in out["error"]
    usage = run_job("mocapctl.commands.smooth:smooth", [str(bad), "--cutoff", "x", "-o", str(tmp_path / "s.ndjson")])
    assert usage["code"] == 2 and "'x' is not a valid float" in usage["error"]
    assert not os.path.exists(tmp_path / "bad.trc")


@pytest.mark.slow
def test_ctrl_c_starts_nothing_new_lets_running_takes_finish_and_the_manifest_resumes(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it (workers included)."""
    n = 40
    _takes(tmp_path / "in", n, frames=200)
    out = tmp_path / "out"
    args = ["batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(out / "{stem}.trc"), *FROM_UNITS,
            "--jobs", "2"]
    from tests.support.cli import mocapctl_argv

    proc = subprocess.Popen(mocapctl_argv(*args), env=checkout_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:  # the parent's take and a worker's
            if (out / mf.NAME).exists() and len((out / mf.NAME).read_text().splitlines()) >= 3:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the batch ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(30)
    assert proc.returncode == 130, stderr
    assert b"interrupted" in stderr and b"Traceback" not in stderr, stderr
    records = _manifest(out / mf.NAME)
    written = sorted(p.name for p in out.glob("*.trc"))
    assert sorted(Path(r["output"]).name for r in records) == written  # every output recorded, no other
    assert all(r["status"] == "done" for r in records) and 3 <= len(records) < n
    assert not [p for p in out.iterdir() if p.name.startswith(".mocapctl-")]

    again = run_mocapctl(*args, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{n - len(records)} done, {len(records)} skipped, 0 failed".encode() in again.stderr
    assert len(list(out.glob("*.trc"))) == n


def test_the_progress_line_and_the_failures_on_stderr():
    import io

    from mocapctl.batch.progress import StderrReporter, summary_line
    from mocapctl.batch.runner import Summary
    from mocapctl.batch.takes import Job

    err = io.StringIO()
    rep = StderrReporter("convert", bar=True, stream=err)
    s = Summary(total=3, skipped=1, manifest="out/mocapctl-batch.jsonl")
    rep.started(s, 2)
    s.done = 1
    rep.finished(Job("a.bvh", "a.trc"), {"status": "done"}, s)
    s.failed = 1
    rep.finished(Job("b.bvh", "b.trc"), {"status": "failed", "error": "b.bvh:3: bad"}, s)
    rep.close()
    text = err.getvalue()
    assert "batch convert: 1/2 run, 0 failed" in text and "takes/s, ETA" in text
    assert "\rmocapctl batch: failed: b.bvh: b.bvh:3: bad\n" in text.replace("\x1b[K", "")
    assert text.endswith("\n")
    assert summary_line(s).startswith("3 takes: 1 done, 1 skipped, 1 failed in ")
    quiet = io.StringIO()
    rep = StderrReporter("convert", bar=False, stream=quiet)
    rep.started(s, 2)
    rep.finished(Job("a.bvh", "a.trc"), {"status": "done"}, s)
    rep.close()
    assert quiet.getvalue() == ""


def _batch_in_a_process(*args: str) -> tuple[int, bool, bytes]:
    """Run ``mocapctl ARGS`` through the CLI edge in a fresh interpreter: (exit code, whether
    Dask was imported, stderr)."""
    code = ("import sys; from mocapctl.cli import main\n"
            f"try: main({list(args)!r})\n"
            "except SystemExit as e: rc = e.code\n"
            "print('RC', rc, 'DASK', 'distributed' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, env=checkout_env(), timeout=600)
    words = r.stdout.split()
    return int(words[-3]), words[-1] == b"True", r.stderr


def test_jobs_1_and_a_rerun_with_nothing_to_do_start_no_cluster(tmp_path):
    inputs = _takes(tmp_path / "in", 3)
    expected = _single(tmp_path, inputs, ".trc", *FROM_UNITS)
    args = ["batch", "convert", str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "out" / "{stem}.trc"),
            *FROM_UNITS]
    rc, dask, err = _batch_in_a_process(*args, "--jobs", "1")
    assert (rc, dask) == (0, False), err
    assert _outputs(tmp_path / "out", ".trc") == expected
    rc, dask, err = _batch_in_a_process(*args, "--jobs", "2")
    assert (rc, dask) == (0, False), err
    assert b"0 done, 3 skipped" in err
