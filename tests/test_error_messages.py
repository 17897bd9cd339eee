"""Messages: input quoted briefly and escaped; errors name the file the user named (issue 12,
cases 12 and 13)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from formats.errors import QUOTE_LIMIT, quote
from tests.support.cli import main_cli, run_mocapctl, one_line
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")


def test_quote_bounds_and_escapes():
    assert quote("ab") == "'ab'"
    assert quote("x" * 1000) == "'" + "x" * QUOTE_LIMIT + "…'"
    assert quote("\x1b]0;pwn\x07\r") == "'\\x1b]0;pwn\\x07\\r'"


def test_quote_shows_a_json_value_of_any_depth_or_length_briefly():
    """str() of a list nested 1,000 deep (a glTF or bone map value) raised RecursionError inside
    the message that was to name it; one of a million items was made whole to show 60 characters."""
    deep = []
    for _ in range(1000):
        deep = [deep]
    assert quote(deep) == "'[[[[[...]]]]]'"
    assert quote(list(range(10**6))) == "'[0, 1, 2, 3, 4, 5, 6, 7, ...]'"
    assert quote([1.5, "a", None]) == "'" + str([1.5, "a", None]) + "'"  # small values as str() shows them


def test_a_file_that_is_not_bvh_is_not_quoted(tmp_path):
    secret = tmp_path / "shadow"
    secret.write_text("root:$6$secrethash:20228:0:99999:7:::\n")
    r = main_cli("capture", "--device", f"bvh:{secret}")
    assert r.returncode == 2
    line = one_line(r)
    assert "secrethash" not in line and "not a BVH file" in line


def test_a_100_kb_first_token_gives_a_short_line(tmp_path):
    f = tmp_path / "long.bvh"
    f.write_text("HIERARCHY\n" + "R" * 100_000 + "\n")
    r = main_cli("info", str(f))
    assert r.returncode == 2
    line = one_line(r)
    assert len(line) < 200 and "…" in line


def test_a_source_with_terminal_escapes_is_printed_escaped_by_info():
    import dataclasses

    from tests.support.streams import mech_header, stream_bytes

    header = dataclasses.replace(mech_header(), source="\x1b]0;evil\x07\rok")
    data = stream_bytes(header, channels=[[0.0] * header.channel_count])
    r = main_cli("info", "-", input=data)
    assert r.returncode == 0, r.stderr
    assert b"\x1b" not in r.stdout and b"\r" not in r.stdout and b"\\x1b]0;evil" in r.stdout


def test_every_error_line_is_bounded(tmp_path):
    from mocapctl.messages import MESSAGE_LIMIT, message

    assert len(message(ValueError("y" * 10_000))) == MESSAGE_LIMIT


def test_a_stream_into_a_file_named_for_another_format_is_refused(tmp_path):
    for command in (["capture", "-d", f"bvh:{WALK}"], ["fk", WALK]):
        r = main_cli(*command, "-o", str(tmp_path / "take.bvh"))
        assert r.returncode == 2
        assert "writes a frame stream" in one_line(r) and "mocapctl convert -" in one_line(r)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("path, says", [("/dev/zero", "is a device, not a file"),
                                        ("/tmp", "is a folder, not a file")])
def test_a_device_that_is_not_a_file_says_so(path, says):
    r = main_cli("capture", "-d", f"bvh:{path}")
    assert r.returncode == 2 and says in one_line(r)


def test_a_filter_names_stdin_not_stream():
    from tests.support.streams import mech_header, stream_bytes

    header = mech_header()
    data = stream_bytes(header, channels=[[0.0] * header.channel_count] * 3)
    data = data.replace(b'"channels":[0.0', b'"channels":["x"', 1)
    r = main_cli("smooth", "--cutoff", "6", input=data)
    assert r.returncode == 2
    assert "<stream>" not in one_line(r) and "<stdin>:2" in one_line(r)


def test_a_full_disk_names_the_output(tmp_path):
    """ENOSPC while a stream is written: the message names the output (not the temporary)."""
    import subprocess

    mnt = tmp_path / "disk"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        r = run_mocapctl("capture", "-d", "synth:walk", "-n", "2000", "-o", str(mnt / "take.ndjson"))
        assert r.returncode == 1
        assert one_line(r) == f"mocapctl: error: {mnt / 'take.ndjson'}: No space left on device"
        assert os.listdir(mnt) == []
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_an_output_that_is_a_folder_names_it(tmp_path):
    (tmp_path / "take.csv").mkdir()
    r = main_cli("convert", WALK, str(tmp_path / "take.csv"), "--force")
    assert r.returncode == 1
    assert one_line(r) == f"mocapctl: error: {tmp_path / 'take.csv'}: output is a folder"


def test_a_writer_error_names_the_output_not_its_temporary(tmp_path):
    from tests.support.streams import marker_header, stream_bytes

    empty = stream_bytes(marker_header(["a"]), positions=np.zeros((0, 1, 3)))
    r = main_cli("convert", "-", str(tmp_path / "x.c3d"), input=empty)
    assert r.returncode == 2
    assert "x.c3d" in one_line(r) and ".mocapctl-" not in one_line(r), one_line(r)
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------ issue 23: every OS error names its file

@pytest.mark.parametrize("command", [["capture", "-d", "synth:walk", "-n", "100", "-o", "/dev/full"],
                                     ["fk", WALK, "-o", "/dev/full"],
                                     ["convert", WALK, "/dev/full", "--to", "trc", "--from-units", "in"]])
def test_a_full_device_as_output_is_named(command):
    """-o /dev/full: before, "[Errno 28] No space left on device", naming nothing."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    r = main_cli(*command)
    assert r.returncode == 1
    assert one_line(r) == "mocapctl: error: /dev/full: No space left on device"


@pytest.mark.parametrize("command", [["capture", "-d", "synth:walk", "-n", "10", "-o", "{out}.ndjson"],
                                     ["fk", WALK, "-o", "{out}.ndjson"],
                                     ["convert", WALK, "{out}.trc", "--from-units", "in"]])
def test_a_dangling_symlink_into_a_missing_folder_names_the_output_not_a_temporary(tmp_path, command):
    """Before: "…/missing/.mocapctl-qib9jp1l.trc: No such file or directory", a name the user
    never gave. Now the output as named, where it points, and which folder is missing."""
    out = tmp_path / "take"
    args = [a.format(out=out) for a in command]
    link = args[-1] if command[0] != "convert" else args[2]
    os.symlink(tmp_path / "missing" / "take.out", link)
    r = main_cli(*args, "--force")
    assert r.returncode == 1
    assert one_line(r) == (f"mocapctl: error: {link}: it links to {tmp_path / 'missing' / 'take.out'}, "
                           f"and the folder {tmp_path / 'missing'} does not exist")
    assert sorted(os.listdir(tmp_path)) == [os.path.basename(link)]


def test_an_output_in_a_folder_that_does_not_exist_names_the_output(tmp_path):
    r = main_cli("convert", WALK, str(tmp_path / "nope" / "take.trc"), "--from-units", "in")
    assert r.returncode == 1
    assert one_line(r) == (f"mocapctl: error: {tmp_path / 'nope' / 'take.trc'}: the folder "
                           f"{tmp_path / 'nope'} does not exist")


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_listen_name_that_does_not_resolve_names_the_endpoint(scheme):
    """Before: "[Errno -2] Name or service not known" (and a warning line before it). .invalid
    never resolves (RFC 6761)."""
    r = run_mocapctl("serve", WALK, "--listen", f"{scheme}://nonexistent.invalid:0", timeout=60)
    assert r.returncode == 1 and r.stdout == b""
    line = one_line(r)
    assert line.startswith(f"mocapctl: error: cannot listen on {scheme}://nonexistent.invalid:0: the name "
                           "'nonexistent.invalid' does not resolve ("), line


def test_a_view_host_that_does_not_resolve_says_so():
    r = main_cli("view", WALK, "--host", "nonexistent.invalid")
    assert r.returncode == 1 and r.stdout == b""
    assert one_line(r).startswith("mocapctl: error: cannot listen on nonexistent.invalid port 0: the name "
                                  "'nonexistent.invalid' does not resolve (")


@pytest.mark.parametrize("scheme", ["tcp", "ws"])
def test_a_device_name_that_does_not_resolve_says_so_as_the_servers_do(scheme):
    """Before: 'cannot connect (Name or service not known)', where serve and the VMC endpoints
    said "the name ... does not resolve"."""
    r = main_cli("capture", "--device", f"{scheme}://nonexistent.invalid:1")
    assert r.returncode == 1
    assert one_line(r).startswith(f"mocapctl: error: {scheme}://nonexistent.invalid:1: the name "
                                  "'nonexistent.invalid' does not resolve (")


@pytest.mark.parametrize("args", [("capture", "--device", "tcp://a..b:1"), ("capture", "--device", "ws://a..b:1"),
                                  ("capture", "--device", "vmc://a..b:39539"), ("capture", "--device", "tcp://[::g]:1"),
                                  ("serve", WALK, "--listen", "tcp://a..b:0"), ("view", WALK, "--host", "a..b")],
                         ids=["tcp", "ws", "vmc", "tcp-ipv6", "serve", "view"])
def test_a_host_that_is_no_host_name_is_usage_exit_2(args):
    """'a..b' (an empty label) made the resolver's IDNA codec raise UnicodeError: an internal
    error in every command that takes a host (hal.registry.is_host, as batch's --scheduler)."""
    r = main_cli(*args)
    assert r.returncode == 2, r.stderr
    line = r.stderr.decode().strip().splitlines()[-1]
    assert "is no host name or address" in line and "internal error" not in r.stderr.decode(), r.stderr


# ------------------------------------------------------------------ issue 23: nothing but our one line

@pytest.mark.parametrize("name", ["v.mp4", "v.gif"])
def test_render_onto_a_full_disk_prints_only_its_one_line(tmp_path, name):
    """render -q of an mp4 onto a full disk: before, seven ffmpeg lines came first."""
    from tests.support.disks import small_disk

    with small_disk(tmp_path / "disk") as disk:
        r = run_mocapctl("render", WALK, "-o", str(disk / name), "-q", "--size", "640x360", "--ssaa", "1")
        assert r.returncode == 1
        line = one_line(r)
        assert line.startswith(f"mocapctl: error: {disk / name}: the encoder (ffmpeg) ")
        assert "No space left on device" in line and "the disk is full" in line, line
        assert os.listdir(disk) == []


def test_what_the_encoder_prints_reaches_only_our_message(tmp_path):
    """A stand-in ffmpeg that says seven things and exits 1: its last line is quoted in ours,
    none of them reaches stderr on its own (before: all seven did)."""
    import stat

    exe = tmp_path / "ffmpeg"
    exe.write_text("#!/bin/sh\nfor i in 1 2 3 4 5 6; do echo \"[out#0/mp4 @ 0x1] trouble $i\" >&2; done\n"
                   "echo '[out#0/mp4 @ 0x1] Error closing file: Input/output error' >&2\n"
                   "cat > /dev/null\nexit 1\n")
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    out = tmp_path / "v.mp4"
    r = run_mocapctl("render", WALK, "-o", str(out), "-q", "--size", "64x64",
                     env_extra={"IMAGEIO_FFMPEG_EXE": str(exe)})
    assert r.returncode == 1
    assert one_line(r) == (f"mocapctl: error: {out}: the encoder (ffmpeg) failed "
                           "(Error closing file: Input/output error)")
    assert not out.exists()


def serve_once(data: bytes):
    """A TCP server on 127.0.0.1 that sends ``data`` to its first client and hangs up; its port
    (the thread is a daemon, bounded by its own timeout)."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(60)

    def run():
        with server:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                conn.sendall(data)

    threading.Thread(target=run, daemon=True).start()
    return server.getsockname()[1]


@pytest.mark.parametrize("cut, detail", [(0, "the server went away without an end record"),
                                         (7, "the server went away without an end record: cut in the "
                                             "middle of a line")])
def test_a_served_stream_cut_short_says_truncated_once(cut, detail):
    """Before: "tcp://…:22: stream truncated after 21 frames (the server went away without an end
    record: tcp://…:22: stream truncated after 21 frames (no end record))"."""
    from tests.support.streams import mech_header, stream_bytes

    header = mech_header()
    lines = stream_bytes(header, channels=[[0.0] * header.channel_count] * 4).splitlines(keepends=True)
    frames = [line for line in lines if b'"type":"end"' not in line]  # the header and 4 frames
    data = b"".join(frames[:-1]) + (frames[-1][:cut] if cut else frames[-1])
    port = serve_once(data)
    r = main_cli("capture", "--device", f"tcp://127.0.0.1:{port}")
    assert r.returncode == 1
    held = 4 if not cut else 3  # line 5: the last frame's, whole or cut
    assert one_line(r) == (f"mocapctl: error: tcp://127.0.0.1:{port}:5: stream truncated after "
                           f"{held} frames ({detail})")
