"""Signals and pipes: a pipeline stopped any way stops cleanly.

Real processes, real signals. Each test waits for a sign of progress (the
first output lines, a temporary file appearing) before it signals, never
for a fixed time, so a loaded machine only makes it slower. What is checked:

* a reader that goes away (``| head``) ends the writer quietly, exit 0;
* SIGINT / SIGTERM mid-stream: the stream gets an ``end`` record with
  reason ``interrupted`` and the exit status is 130 / 143; a filter whose
  input ended ``interrupted`` passes that reason on;
* a file being written is then complete or absent, and no temporary file
  (``.mocapctl-*``) is left behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import orjson
import pytest

from tests.support.cli import mocapctl_argv
from tests.support.paths import ROOT

ENV = dict(os.environ, PYTHONPATH=str(ROOT))
CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
WAIT = 120  # seconds: generous, for a loaded 2-core machine


def popen(*args, **kw):
    """mocapctl ARGS; stderr goes to a temporary file (read it with :func:`drain`)."""
    kw.setdefault("stdout", subprocess.PIPE)
    kw.setdefault("stderr", tempfile.TemporaryFile())
    proc = subprocess.Popen(mocapctl_argv(*args), env=ENV, cwd=ROOT, **kw)
    proc.err_file = kw["stderr"]
    return proc


def drain(proc) -> tuple[bytes, bytes]:
    """The rest of ``proc``'s stdout (after lines already read from it: not ``communicate``,
    which would skip what the file object has buffered) and its stderr, once it exited.
    A watchdog kills it after WAIT seconds."""
    watchdog = threading.Timer(WAIT, proc.kill)
    watchdog.start()
    try:
        rest = proc.stdout.read() if proc.stdout is not None else b""
        proc.wait()
    finally:
        watchdog.cancel()
    proc.err_file.seek(0)
    return rest, proc.err_file.read()


def finish(*procs):
    """Wait for every process; kill any still running after WAIT seconds (the test then fails)."""
    for p in procs:
        try:
            p.wait(WAIT)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def records(data: bytes) -> list[dict]:
    return [orjson.loads(line) for line in data.splitlines()]


def wait_for_file(folder, pattern_start: str, timeout: float = WAIT) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = [p for p in os.listdir(folder) if p.startswith(pattern_start)]
        if found:
            return found[0]
        time.sleep(0.05)
    raise AssertionError(f"no {pattern_start}* file appeared in {folder}")


def leftovers(folder) -> list[str]:
    return [p for p in os.listdir(folder) if p.startswith(".mocapctl-")]


# ------------------------------------------------------------------ pipes

def test_capture_and_fk_into_head_exit_quietly(shell):
    res = shell("mocapctl capture -d synth:walk --loop | mocapctl fk | head -n 5 >/dev/null && "
                "mocapctl capture -d synth:walk --loop --realtime | head -n 3 >/dev/null")
    assert res.returncode == 0, res.stderr  # pipefail: every process exited 0
    assert res.stderr == b""


def test_one_sigterm_stops_a_writer_whose_reader_stopped_reading():
    """Nobody reads the pipe, so it fills and capture blocks in a write: the end record can
    never be written. One SIGTERM still stops it (``signals.GRACE`` seconds later, as if
    signalled twice), exit 143 and one clean exit, no traceback."""
    import fcntl
    import termios

    r, w = os.pipe()
    cap = popen("capture", "-d", "synth:walk", "--loop", stdout=w)
    os.close(w)
    try:
        def queued() -> int:
            return int.from_bytes(fcntl.ioctl(r, termios.FIONREAD, b"\0\0\0\0"), sys.byteorder)

        last, still, deadline = -1, 0, time.monotonic() + WAIT
        while still < 10 and time.monotonic() < deadline:  # full: 0.5 s without growing
            time.sleep(0.05)
            now = queued()
            still = still + 1 if now == last and now > 0 else 0
            last = now
        assert still >= 10 and cap.poll() is None, "the pipe never filled"
        cap.send_signal(signal.SIGTERM)
        try:
            cap.wait(WAIT)
        except subprocess.TimeoutExpired:
            raise AssertionError("one SIGTERM did not stop a command blocked on a full pipe") from None
    finally:
        finish(cap)
        os.close(r)
    cap.err_file.seek(0)
    err = cap.err_file.read()
    assert cap.returncode == 143, err
    assert b"Traceback" not in err


# ------------------------------------------------------------------ fk

@pytest.mark.parametrize("sig, command", [(signal.SIGINT, ["fk"]), (signal.SIGTERM, ["fk"]),
                                          (signal.SIGTERM, ["trim", "--start", "1"])],
                         ids=["fk-SIGINT", "fk-SIGTERM", "filter-SIGTERM"])
def test_fk_signalled_mid_stream_ends_its_output_interrupted(sig, command):
    """fk, and a filter (through the filter driver) the same way."""
    cap = popen("capture", "-d", "synth:walk", "--loop", "--realtime")
    fk = popen(*command, stdin=cap.stdout)
    cap.stdout.close()
    try:
        head = [fk.stdout.readline() for _ in range(4)]  # the header and 3 frames
        fk.send_signal(sig)
        rest, err = drain(fk)
        cap.send_signal(signal.SIGINT)
    finally:
        finish(fk, cap)
    assert fk.returncode == CODES[sig], err
    recs = records(b"".join(head) + rest)
    frames = [r for r in recs if r["type"] == "frame"]
    assert recs[-1] == {"type": "end", "frames": len(frames), "reason": "interrupted"}
    assert all("positions" in f for f in frames) or command[0] != "fk"


def test_fk_passes_on_an_upstream_interruption():
    cap = popen("capture", "-d", "synth:walk", "--loop", "--realtime")
    fk = popen("fk", stdin=cap.stdout)
    cap.stdout.close()
    try:
        head = [fk.stdout.readline() for _ in range(3)]  # frames are flowing through both
        cap.send_signal(signal.SIGINT)
        rest, err = drain(fk)
    finally:
        finish(fk, cap)
    assert cap.returncode == 130
    assert fk.returncode == 0, err  # fk itself was not interrupted: its input ended so
    assert records(b"".join(head) + rest)[-1]["reason"] == "interrupted"


def test_fk_into_a_file_signalled_leaves_a_complete_stream_and_no_temporary(tmp_path):
    out = tmp_path / "positions.ndjson"
    cap = popen("capture", "-d", "synth:walk", "--loop", "--realtime")
    fk = popen("fk", "-o", str(out), stdin=cap.stdout)
    cap.stdout.close()
    try:
        part = tmp_path / wait_for_file(tmp_path, ".mocapctl-")
        deadline = time.monotonic() + WAIT
        while part.exists() and part.stat().st_size < 20_000 and time.monotonic() < deadline:
            time.sleep(0.05)  # a few frames written
        fk.send_signal(signal.SIGTERM)
        _, err = drain(fk)
        cap.send_signal(signal.SIGINT)
    finally:
        finish(fk, cap)
    assert fk.returncode == 143, err
    recs = records(out.read_bytes())
    assert recs[0]["type"] == "header" and recs[-1]["reason"] == "interrupted"
    assert recs[-1]["frames"] == len(recs) - 2 > 0
    assert leftovers(tmp_path) == []


# ------------------------------------------------------------------ convert

def _header_and_frames(n: int) -> bytes:
    r = subprocess.run(mocapctl_argv("capture", "-d", "synth:walk", "-n", str(n)), env=ENV, cwd=ROOT,
                       capture_output=True, check=True)
    return b"".join(r.stdout.splitlines(keepends=True)[:-1])  # no end record: more is "coming"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_convert_signalled_while_reading_writes_nothing(tmp_path, sig):
    out = tmp_path / "take.bvh"
    proc = popen("convert", "-", str(out), stdin=subprocess.PIPE)
    try:
        proc.stdin.write(_header_and_frames(20))
        proc.stdin.flush()  # the stream stays open: convert waits for more
        wait_for_file(tmp_path, ".mocapctl-")  # convert has begun its output
        proc.send_signal(sig)
        _, err = drain(proc)
    finally:
        proc.stdin.close()
        finish(proc)
    assert proc.returncode == CODES[sig], err
    assert os.listdir(tmp_path) == []  # no output, no temporary file


# ------------------------------------------------------------------ render

@pytest.fixture(scope="module")
def long_take(tmp_path_factory):
    path = tmp_path_factory.mktemp("render") / "walk.ndjson"
    subprocess.run(mocapctl_argv("capture", "-d", "synth:walk", "-n", "3000", "-o", str(path)),
                   env=ENV, cwd=ROOT, check=True, capture_output=True)
    return path


@pytest.mark.parametrize("sig", [signal.SIGTERM])  # SIGINT takes the same path (Terminated is a KeyboardInterrupt)
def test_render_signalled_while_encoding_leaves_no_video_and_no_temporary(tmp_path, long_take, sig):
    out = tmp_path / "walk.mp4"
    with open(long_take, "rb") as fp:
        proc = popen("render", "-", "-o", str(out), "--size", "64x48", stdin=fp)
        try:
            wait_for_file(tmp_path, ".mocapctl-")  # the stream is read; frames are being encoded
            proc.send_signal(sig)
            _, err = drain(proc)
        finally:
            finish(proc)
    assert proc.returncode == CODES[sig], err
    assert os.listdir(tmp_path) == []


def test_render_whose_producer_dies_reports_the_cut_and_writes_nothing(tmp_path):
    out = tmp_path / "walk.mp4"
    render = popen("render", "-", "-o", str(out), "--size", "64x48", stdin=subprocess.PIPE)
    try:
        data = _header_and_frames(30)
        render.stdin.write(data + data.splitlines(keepends=True)[-1][:25])  # then dies mid-line
        render.stdin.close()
        _, err = drain(render)
    finally:
        finish(render)
    assert render.returncode == 1, err
    assert b"stream truncated after 30 frames (cut in the middle of a line)" in err
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------ mocapctl.signals itself

def test_a_deferred_signal_only_sets_a_flag_between_records():
    from mocapctl.signals import deferred

    with deferred() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):  # the handler runs between bytecodes: give it some
            pass
        assert stop.signum == signal.SIGTERM and stop.exit_code == 143
    assert signal.getsignal(signal.SIGTERM) is not stop._handler  # restored on the way out


def test_a_signal_while_waiting_for_input_raises_at_once():
    from mocapctl.signals import Interrupted, deferred

    r, w = os.pipe()
    try:
        with deferred() as stop:
            timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT))
            timer.start()
            with pytest.raises(Interrupted):
                with stop.waiting():
                    os.read(r, 1)  # blocks: nothing is ever written
            timer.join()
        assert stop.signum == signal.SIGINT
    finally:
        os.close(r)
        os.close(w)


def _catches_sigterm(pid: int) -> bool:
    """Has the process installed a SIGTERM handler yet (``SigCgt`` in /proc/PID/status)?"""
    try:
        with open(f"/proc/{pid}/status") as fp:
            caught = next(line for line in fp if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return False
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_fk_signalled_before_its_input_began_writes_nothing_and_exits_143(tmp_path):
    out = tmp_path / "positions.ndjson"
    proc = popen("fk", "-o", str(out), stdin=subprocess.PIPE)
    try:
        deadline = time.monotonic() + WAIT
        while not _catches_sigterm(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.02)  # the CLI edge is up; fk is (about to be) waiting for a header
        proc.send_signal(signal.SIGTERM)
        _, err = drain(proc)
    finally:
        proc.stdin.close()
        finish(proc)
    assert proc.returncode == 143, err
    assert os.listdir(tmp_path) == []


def test_a_signal_while_orjson_is_imported_is_held_then_obeyed():
    """orjson's module init crashes the interpreter when an import inside it fails
    (ijl/orjson#310), as a KeyboardInterrupt landing there would: under load
    `fk` died of SIGSEGV when SIGTERM came at start-up. The CLI edge imports it
    with signals held; this sends SIGTERM exactly then."""
    probe = (
        "import builtins, os, signal, sys\n"
        "real = builtins.__import__\n"
        "def imp(name, *a, **k):\n"
        "    if name == 'orjson' and 'orjson' not in sys.modules:\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = imp\n"
        "from mocapctl.cli import main\n"
        "main(['--version'])\n")
    res = subprocess.run([sys.executable, "-c", probe], env=ENV, cwd=ROOT, capture_output=True, timeout=WAIT)
    assert res.returncode == 143, res.stderr
    assert b"Traceback" not in res.stderr


def test_a_signal_whose_exception_was_swallowed_still_stops_render(tmp_path, long_take):
    """Python drops an exception raised inside a finalizer (seen: SIGTERM's, inside
    numba's ObjectRef.__del__, and render then finished with exit 0). The signal is
    remembered, and render checks for it every frame: here frame 3 'receives' a
    SIGTERM whose exception is lost, and render still stops, writes nothing, exits 143."""
    out = tmp_path / "walk.mp4"
    probe = (
        "import signal, sys\n"
        "from mocapctl import signals\n"
        "from mocapctl.raster.renderer import Renderer\n"
        "draw = Renderer.render\n"
        "count = [0]\n"
        "def render(self, pos, buf):\n"
        "    count[0] += 1\n"
        "    if count[0] == 3:\n"
        "        signals.pending = signal.SIGTERM  # what the handler leaves when its raise is lost\n"
        "    return draw(self, pos, buf)\n"
        "Renderer.render = render\n"
        "from mocapctl.cli import main\n"
        f"main(['render', {str(long_take)!r}, '-o', {str(out)!r}, '--size', '64x48', '-q'])\n")
    res = subprocess.run([sys.executable, "-c", probe], env=ENV, cwd=ROOT, capture_output=True, timeout=WAIT)
    assert res.returncode == 143, res.stderr
    assert os.listdir(tmp_path) == []  # no video, no temporary


def test_check_raises_the_pending_signal_again(monkeypatch):
    from mocapctl import signals

    monkeypatch.setattr(signals, "pending", None)
    signals.check()  # nothing pending: nothing happens
    monkeypatch.setattr(signals, "pending", signal.SIGTERM)
    with pytest.raises(signals.Terminated):
        signals.check()
    monkeypatch.setattr(signals, "pending", signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        signals.check()


# ------------------------------------------------------------------ the other stopping signals (issue 12)

def test_sighup_ends_a_capture_into_a_file_like_sigterm(tmp_path):
    """A closed terminal or ssh session: the take is kept, ended "interrupted", exit 129."""
    out = tmp_path / "take.ndjson"
    cap = popen("capture", "-d", "synth:walk", "--loop", "--realtime", "-o", str(out))
    try:
        part = tmp_path / wait_for_file(tmp_path, ".mocapctl-")
        deadline = time.monotonic() + WAIT
        while part.exists() and part.stat().st_size < 20_000 and time.monotonic() < deadline:
            time.sleep(0.05)
        cap.send_signal(signal.SIGHUP)
        _, err = drain(cap)
    finally:
        finish(cap)
    assert cap.returncode == 129, err
    recs = records(out.read_bytes())
    assert recs[-1]["type"] == "end" and recs[-1]["reason"] == "interrupted"
    assert recs[-1]["frames"] == len(recs) - 2 > 0
    assert leftovers(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGQUIT, signal.SIGUSR1, signal.SIGUSR2, signal.SIGALRM])
def test_other_signals_leave_no_temporary_behind_fk_or_render(tmp_path, long_take, sig):
    fk_out, video = tmp_path / "fk.ndjson", tmp_path / "walk.mp4"
    cap = popen("capture", "-d", "synth:walk", "--loop", "--realtime")
    fk = popen("fk", "-o", str(fk_out), stdin=cap.stdout)
    cap.stdout.close()
    with open(long_take, "rb") as fp:
        render = popen("render", "-", "-o", str(video), "--size", "64x48", stdin=fp)
    try:
        names = set()
        deadline = time.monotonic() + WAIT
        while len(names) < 2 and time.monotonic() < deadline:  # both temporaries exist
            names = {n.rsplit(".", 1)[-1] for n in leftovers(tmp_path)}
            time.sleep(0.05)
        assert names == {"part", "mp4"}, names
        fk.send_signal(sig)
        render.send_signal(sig)
        _, fk_err = drain(fk)
        _, render_err = drain(render)
        cap.send_signal(signal.SIGINT)
    finally:
        finish(fk, render, cap)
    code = 128 + int(sig)
    assert (fk.returncode, render.returncode) == (code, code), (fk_err, render_err)
    assert leftovers(tmp_path) == []
    assert not video.exists()
    assert records(fk_out.read_bytes())[-1]["reason"] == "interrupted"  # fk's stream is ended


def test_a_signal_the_parent_ignores_stays_ignored():
    """``nohup`` ignores SIGHUP: mocapctl must not take that back."""
    code = ("import signal, sys\n"
            "signal.signal(signal.SIGHUP, signal.SIG_IGN)\n"
            "from mocapctl import signals\n"
            "signals.install_handlers()\n"
            "assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN\n"
            "with signals.deferred():\n"
            "    assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN\n"
            "assert signal.getsignal(signal.SIGUSR1) == signals.raise_signal\n")
    r = subprocess.run([sys.executable, "-c", code], env=ENV, cwd=ROOT, capture_output=True)
    assert r.returncode == 0, r.stderr.decode()


def test_deferred_outside_the_main_thread_installs_nothing():
    """For library callers (``batch`` runs commands in worker threads)."""
    before = {s: signal.getsignal(s) for s in signals_module().SIGNALS}
    seen = []

    def work():
        with signals_module().deferred() as stop:
            seen.append(({s: signal.getsignal(s) for s in before} == before, stop.signum))

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert seen == [(True, None)]


def signals_module():
    from mocapctl import signals

    return signals


def test_ctrl_c_in_the_first_milliseconds_is_an_exit_status_not_a_traceback():
    """SIGINT while the interpreter and click load (issue 12, case 14): at a spread of delays
    over start-up, never a traceback; 130 once Python handles SIGINT (before, the default
    action ends the process: -2). A signal inside CPython's own initialisation or runpy's
    search for and compiling of the package (no frame of a file of ours: mocapctl/, hal/,
    formats/), or inside site's reading of a ``.pth`` file (an editable install's: site
    prints "Error processing line" and goes on), makes CPython print an error we cannot
    catch: not counted. One with a frame of ours (``mocapctl/__main__.py``'s own imports)
    is ours to catch."""
    ours = [f'File "{ROOT / package}{os.sep}'.encode() for package in ("mocapctl", "hal", "formats")]
    codes, delay = [], 0.0
    for _ in range(60):  # delays growing until the command got far enough (a loaded machine starts slowly)
        proc = subprocess.Popen(mocapctl_argv("info", str(ROOT / "data" / "walk.bvh")), env=ENV,
                                cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=WAIT)
        delay = delay * 1.25 + 0.004
        if err.startswith((b"Fatal Python error: init_", b"Error processing line")) or (  # CPython's start, site, runpy
                b"Traceback" in err and not any(frame in err for frame in ours)):  # finding the package:
            continue                                                             # before any code of ours
        assert b"Traceback" not in err and b"KeyboardInterrupt" not in err, (delay, err.decode())
        assert proc.returncode in (0, 130, -signal.SIGINT), (delay, proc.returncode, err.decode())
        codes.append(proc.returncode)
        if proc.returncode == 0 or codes.count(130) >= 5:
            break
    assert 130 in codes, codes  # some of them landed inside mocapctl


def test_every_stopping_signal_is_held_while_an_encoder_starts():
    # a SIGUSR1 that came while ffmpeg was half started left it running with its stdin
    # open and render waiting on it (seen once in a full run): all of SIGNALS are held
    from mocapctl import signals

    with signals.held():
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    assert set(signals.SIGNALS) <= blocked
    assert not set(signals.SIGNALS) & signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_a_signal_python_could_not_raise_is_not_printed_as_an_ignored_exception(monkeypatch):
    # a SIGINT inside an import lock's callback printed "Exception ignored in ... Traceback"
    # before the command exited 130 (seen once in 600 starts): the signal is in pending, and
    # the exit status says it; any other unraisable exception still reaches the hook
    from types import SimpleNamespace

    from mocapctl import signals

    seen = []
    hook = signals.quiet_signals(seen.append)
    monkeypatch.setattr(signals, "pending", signal.SIGINT)
    hook(SimpleNamespace(exc_value=KeyboardInterrupt()))
    hook(SimpleNamespace(exc_value=signals.Terminated(signal.SIGTERM)))
    assert seen == []
    other = SimpleNamespace(exc_value=ValueError("a finalizer's own error"))
    hook(other)
    assert seen == [other]
    monkeypatch.setattr(signals, "pending", None)
    stray = SimpleNamespace(exc_value=KeyboardInterrupt())
    hook(stray)  # no signal of ours: not ours to hide
    assert seen == [other, stray]
