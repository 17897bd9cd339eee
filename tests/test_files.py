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
