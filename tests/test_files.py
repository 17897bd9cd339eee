"""Output files: atomic, never over an input, with the permissions a plain open() gives."""

import os
import stat

import pytest

from mocapctl.files import OutputExistsError, atomic_dir, atomic_output, atomic_path


def mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


def test_new_outputs_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_output(tmp_path / "a.bvh") as fp:
            fp.write(b"x")
        with atomic_path(tmp_path / "b.mp4") as name:
            open(name, "wb").close()
        with atomic_dir(tmp_path / "frames") as folder:
            open(os.path.join(folder, "0.png"), "wb").close()
    finally:
        os.umask(old)
    assert mode(tmp_path / "a.bvh") == 0o644
    assert mode(tmp_path / "b.mp4") == 0o644
    assert mode(tmp_path / "frames") == 0o755


def test_a_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "take.aoa"
    target.write_bytes(b"old")
    os.chmod(target, 0o640)
    with atomic_output(target, force=True) as fp:
        fp.write(b"new")
    assert target.read_bytes() == b"new" and mode(target) == 0o640


def test_failure_leaves_neither_output_nor_temporary(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_output(tmp_path / "a.bvh") as fp:
            fp.write(b"half")
            raise RuntimeError("writer failed")
    assert list(tmp_path.iterdir()) == []


def test_existing_output_and_inputs_are_kept(tmp_path):
    src = tmp_path / "in.bvh"
    src.write_bytes(b"input")
    with pytest.raises(OutputExistsError, match="--force"):
        with atomic_output(src):
            pass
    with pytest.raises(OutputExistsError, match="input file"):
        with atomic_output(src, force=True, inputs=[str(src)]):
            pass
    assert src.read_bytes() == b"input"


# ------------------------------------------------------------------ issue 12: what an output name may be

import contextlib  # noqa: E402
import subprocess  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

from mocapctl import files  # noqa: E402
from tests.support.cli import run_mocapctl  # noqa: E402
from tests.support.paths import ROOT  # noqa: E402

WALK = str(ROOT / "data" / "walk.bvh")


def is_stream(data: bytes) -> bool:
    lines = data.splitlines()
    return lines[0].startswith(b'{"type":"header"') and lines[-1].startswith(b'{"type":"end"')


@pytest.fixture
def null_device(tmp_path):
    """A private null device node (``c 1 3``, what /dev/null is): the regression test must not
    turn the machine's /dev/null into a file when it fails. Needs root (as the bug did)."""
    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        with open(node, "wb") as fp:
            fp.write(b"x")
    except OSError as e:
        pytest.skip(f"cannot make a device node here: {e}")
    return node


@pytest.mark.parametrize("command", ["fk", "capture", "convert"])
def test_a_character_device_stays_one_even_with_force(null_device, command):
    """``fk -o /dev/null --force`` (as root) turned /dev/null into a regular file."""
    args = {"fk": ["fk", WALK, "-o", str(null_device), "--force"],
            "capture": ["capture", "-d", f"bvh:{WALK}", "-o", str(null_device), "--force"],
            "convert": ["convert", WALK, str(null_device), "--to", "bvh", "--force"]}[command]
    r = run_mocapctl(*args)
    assert r.returncode == 0, r.stderr.decode()
    assert stat.S_ISCHR(os.stat(null_device).st_mode)
    assert os.listdir(null_device.parent) == ["null"]
    r = run_mocapctl(*args[:-1])  # no --force needed: nothing is replaced
    assert r.returncode == 0, r.stderr.decode()


def test_dev_null_is_written_in_place():
    from mocapctl.files import written_in_place

    assert written_in_place("/dev/null") and written_in_place("/dev/stdout")
    assert not written_in_place(__file__)


def test_a_fifo_is_written_in_place_without_force(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()), daemon=True)
    reader.start()
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", str(fifo))
    if stat.S_ISFIFO(os.stat(fifo).st_mode):  # if nothing opened it, let the reader's open return
        with contextlib.suppress(OSError):
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    reader.join(60)
    assert r.returncode == 0, r.stderr.decode()
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and is_stream(got[0])
    assert sorted(os.listdir(tmp_path)) == ["pipe"]


def test_dev_stdout_is_written_in_place():
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", "/dev/stdout")
    assert r.returncode == 0, r.stderr.decode()
    assert is_stream(r.stdout)


def test_a_symlink_is_followed_and_its_target_replaced(tmp_path):
    target = tmp_path / "real" / "take.ndjson"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "take.ndjson"
    link.symlink_to(target)
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", str(link))
    assert r.returncode == 1 and "--force" in r.stderr.decode()  # the target exists
    assert target.read_bytes() == b"old"
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", str(link), "--force")
    assert r.returncode == 0, r.stderr.decode()
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert is_stream(target.read_bytes())
    assert not [n for n in os.listdir(target.parent) if n.startswith(".mocapctl-")]


def test_a_dangling_symlink_is_an_existing_output(tmp_path):
    link = tmp_path / "take.ndjson"
    target = tmp_path / "gone" / "take.ndjson"
    target.parent.mkdir()
    link.symlink_to(target)
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", str(link))
    assert r.returncode == 1 and "dangling symlink" in r.stderr.decode()
    assert link.is_symlink() and not target.exists()
    r = run_mocapctl("capture", "-d", f"bvh:{WALK}", "-n", "3", "-o", str(link), "--force")
    assert r.returncode == 0, r.stderr.decode()
    assert link.is_symlink() and is_stream(target.read_bytes())


def test_an_output_created_while_writing_is_not_replaced(tmp_path):
    """The "exists, use --force" check holds at the moment of publishing (no-replace rename)."""
    out = tmp_path / "take.ndjson"
    with pytest.raises(OutputExistsError, match="another command wrote it") as caught:
        with atomic_output(out) as fp:
            fp.write(b"ours")
            out.write_bytes(b"theirs")  # another command published first
    assert out.read_bytes() == b"theirs"
    kept = [n for n in os.listdir(tmp_path) if n.startswith(".mocapctl-")]
    assert len(kept) == 1 and kept[0] in str(caught.value)  # ours is kept, and named
    assert (tmp_path / kept[0]).read_bytes() == b"ours"


def test_publish_without_replace_refuses_an_existing_name_and_with_replace_replaces(tmp_path):
    (tmp_path / "a").write_bytes(b"a")
    (tmp_path / "b").write_bytes(b"b")
    with pytest.raises(OutputExistsError):
        files.publish(str(tmp_path / "a"), str(tmp_path / "b"))
    assert (tmp_path / "a").read_bytes() == b"a" and (tmp_path / "b").read_bytes() == b"b"
    files.publish(str(tmp_path / "a"), str(tmp_path / "b"), replace=True)
    assert os.listdir(tmp_path) == ["b"] and (tmp_path / "b").read_bytes() == b"a"


def test_two_captures_into_one_name_lose_no_take(tmp_path):
    """Two ``capture -o same.ndjson`` started 0.5 s apart: the first publishes, the second
    fails (exit 1) naming where its take was kept."""
    out = tmp_path / "same.ndjson"
    argv = ["-d", "synth:walk", "--loop", "--realtime"]
    from tests.support.cli import checkout_env, mocapctl_argv

    first = subprocess.Popen(mocapctl_argv("capture", *argv, "-n", "60", "-o", str(out)),
                             env=checkout_env(), stderr=subprocess.PIPE)
    time.sleep(0.5)
    second = run_mocapctl("capture", *argv, "-n", "240", "-o", str(out))
    first.communicate(timeout=120)
    assert first.returncode == 0
    assert second.returncode == 1, second.stderr.decode()
    err = second.stderr.decode()
    assert "another command wrote it" in err
    kept = [n for n in os.listdir(tmp_path) if n.startswith(".mocapctl-")]
    assert len(kept) == 1 and kept[0] in err
    ours, theirs = (tmp_path / kept[0]).read_bytes(), out.read_bytes()  # (realtime may drop a frame)
    assert b'"frame_count":240' in ours and ours.splitlines()[-1].startswith(b'{"type":"end"')
    assert b'"frame_count":60' in theirs and theirs.splitlines()[-1].startswith(b'{"type":"end"')


def test_outputs_are_fsynced_before_the_rename_and_their_folder_after(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: calls.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
                        or real_fsync(fd))
    monkeypatch.setattr(files, "publish", lambda tmp, path, replace=False: calls.append(("publish", path))
                        or real_replace(tmp, path))
    out = tmp_path / "take.bvh"
    with atomic_output(out) as fp:
        fp.write(b"x")
    kinds = [(k, os.path.basename(p)) for k, p in calls]
    assert kinds[0][0] == "fsync" and kinds[0][1].startswith(".mocapctl-")  # the file, by its temp name
    assert kinds[1] == ("publish", "take.bvh")
    assert kinds[2] == ("fsync", tmp_path.name)  # then its folder


def test_an_error_names_the_output_not_the_temporary(tmp_path):
    out = tmp_path / "take.aoa"
    with pytest.raises(OSError) as caught:
        with atomic_path(out) as tmp:
            open(os.path.join(tmp, "x"), "wb")  # the temporary is a file: ENOTDIR, naming it
    assert caught.value.filename.startswith(str(out))
    with pytest.raises(ValueError, match=r"take\.aoa: cannot write"):
        with atomic_path(out) as tmp:
            raise ValueError(f"{tmp}: cannot write hz = 0.0")
    assert os.listdir(tmp_path) == []
