"""Small hostile inputs: bounded resources, exit 2 with a clear line (issue 12, cases 7-10)."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

from formats.stream import StreamError, StreamReader, StreamWriter
from tests.support import memory
from tests.support.cli import main_cli, one_line
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")


# ------------------------------------------------------------------ 7: gapfill

def test_gapfill_allocates_nothing_per_pair_of_markers():
    """12,000 markers, 3 frames (277 KB) asked for 3.4 GB: (m, m) arrays made up front even
    without --rigid auto. Here 2,000 markers (192 MB before; a test must not take 3.4 GB)."""
    from mocapctl.filters.gapfill import GapFill
    from tests.support.streams import marker_header

    header = marker_header([f"m{i}" for i in range(2_000)])
    with memory.traced() as mem:
        GapFill(header)
    assert mem.peak < 50 * 2**20, mem.peak


def test_gapfill_rigid_auto_refuses_more_markers_than_it_can_pair():
    from mocapctl.filters.driver import FilterError
    from mocapctl.filters.gapfill import MAX_AUTO_MARKERS, GapFill
    from tests.support.streams import marker_header

    with pytest.raises(FilterError, match=f"at most {MAX_AUTO_MARKERS} markers; this take has 2000000"):
        GapFill(marker_header([f"m{i}" for i in range(2_000_000)]), rigid_auto=True)


def test_gapfill_rigid_auto_gives_the_same_result_in_blocks(monkeypatch):
    """The block-wise pass (bounded memory) is the frame-by-frame pass: same fills."""
    from mocapctl.filters import gapfill
    from tests.support.streams import marker_header

    rng = np.random.default_rng(3)
    base = rng.normal(size=(6, 3)) * 100
    frames = np.stack([base + [t, 0, 0] for t in range(60)])
    frames[40:43, 2] = np.nan
    header = marker_header([f"m{i}" for i in range(6)])
    whole = gapfill.GapFill(header, rigid_auto=True)
    a = frames.copy()
    whole._rigid_auto(a)
    monkeypatch.setattr(gapfill, "AUTO_BLOCK_VALUES", 36 * 7)  # 7 frames a block
    blocks = gapfill.GapFill(header, rigid_auto=True)
    b = frames.copy()
    blocks._rigid_auto(b)
    assert np.isfinite(a[40:43, 2]).all()
    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------ 8: C3D frame count

def test_a_c3d_without_points_claiming_2_to_the_32_frames_is_refused():
    from formats import c3d
    from formats.errors import FormatError

    info = {"point_used": 0, "analog_used": 0, "analog_per_frame": 0, "rate": 100.0,
            "first_frame": 1, "frames": 2**32 - 1, "is_float": True, "data_start": 2048,
            "labels": [], "units": "", "y_screen": "", "processor": "INTEL", "float32": "<f4", "int16": "<i2",
            "is_dec": False, "scale": -1.0, "analog_rate": 0.0, "analog_unsigned": False}
    with pytest.raises(FormatError, match="claims 4294967295 frames, but with no points"):
        c3d._decode_points(b"\0" * 3072, info, "empty.c3d")
    info["frames"] = 10  # a few empty frames are a take
    assert c3d._decode_points(b"\0" * 3072, info, "empty.c3d").frame_count == 10


# ------------------------------------------------------------------ 9, 10: numbers far out of range

def _stream(rate: str) -> bytes:
    r = main_cli("capture", "-d", f"bvh:{WALK}", "-n", "3")
    return r.stdout.replace(b'"frame_rate":60.0', b'"frame_rate":' + rate.encode())


@pytest.mark.parametrize("rate", ["1e308", "5e-324"])
@pytest.mark.parametrize("command", [["smooth", "--cutoff", "6"], ["convert", "-", "OUT.c3d"], ["info", "-"]])
def test_an_absurd_stream_frame_rate_is_exit_2_naming_the_line(tmp_path, rate, command):
    command = [c.replace("OUT", str(tmp_path / "x")) for c in command]
    r = main_cli(*command, input=_stream(rate))
    assert r.returncode == 2, r.stderr
    assert one_line(r).startswith("mocapctl: error: <stdin>:1: header 'frame_rate'")
    assert not os.path.exists(tmp_path / "x.c3d")


def test_a_tiny_bvh_frame_time_never_becomes_a_null_frame_rate(tmp_path):
    f = tmp_path / "t.bvh"
    import re

    f.write_text(re.sub(r"Frame Time:.*", "Frame Time: 1e-320", open(WALK).read()))
    assert "1e-320" in f.read_text()
    r = main_cli("capture", "-d", f"bvh:{f}")
    assert r.returncode == 2 and "cannot be written to a stream" in one_line(r) and str(f) in one_line(r)
    assert r.stdout == b""  # no header with "frame_rate": null


def test_the_stream_writer_never_writes_a_header_its_reader_refuses():
    from tests.support.streams import marker_header

    with pytest.raises(StreamError, match="a frame rate of inf Hz cannot be written"):
        StreamWriter(io.BytesIO(), marker_header(["a"], rate=float("inf")))
    ok = io.BytesIO()
    StreamWriter(ok, marker_header(["a"])).end()
    assert StreamReader(io.BytesIO(ok.getvalue())).header.frame_rate == 100.0


def test_trim_from_1e309_seconds_is_a_usage_error():
    r = main_cli("trim", "--from", "1e309s", WALK)
    assert r.returncode == 2 and "out of range" in r.stderr.decode()


def test_a_huge_line_limit_from_the_environment_is_a_clear_error(monkeypatch):
    monkeypatch.setenv("MOCAPCTL_MAX_LINE_BYTES", "1" + "0" * 23)
    r = main_cli("info", "-", input=_stream("60.0"))
    assert r.returncode == 2 and "MOCAPCTL_MAX_LINE_BYTES must be a positive number of bytes, at most" in one_line(r)


def test_a_closed_stdout_is_an_error_not_a_silent_success():
    import subprocess

    from tests.support.cli import checkout_env, mocapctl_argv

    for args in (["info", WALK], ["capture", "-d", f"bvh:{WALK}", "-n", "2"]):
        r = subprocess.run(mocapctl_argv(*args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           env=checkout_env(), close_fds=True, pass_fds=(),
                           preexec_fn=lambda: os.close(1))
        assert r.returncode == 1, (args, r.stderr.decode())
        err = r.stderr.decode()
        assert "Traceback" not in err and "<stdout>: standard output is closed" in err, err


def test_render_size_100000_is_a_usage_error(tmp_path):
    r = main_cli("render", WALK, "-o", str(tmp_path / "x.png"), "--size", "100000x100000")
    assert r.returncode == 2 and "at most 8192" in r.stderr.decode()


def test_render_of_a_value_of_1e308_is_exit_2_naming_the_file(tmp_path):
    text = open(WALK).read()
    head, _, rows = text.partition("Frame Time:")
    first, rest = rows.split("\n", 1)[1].split("\n", 1)
    f = tmp_path / "far.bvh"
    f.write_text(head + "Frame Time:" + rows.split("\n", 1)[0] + "\n" + " ".join(["1e308", *first.split()[1:]])
                 + "\n" + rest)
    r = main_cli("render", str(f), "-o", str(tmp_path / "x.png"))
    assert r.returncode == 2, r.stderr
    line = one_line(r)  # no overflow warnings before it
    assert line.startswith(f"mocapctl: error: {f}: ") and "1e+308 from the origin" in line
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("ext, field", [("c3d", "POINT:RATE"), ("trc", "DataRate"), ("aoa", "hz =")])
def test_a_take_without_a_rate_is_refused_by_every_marker_writer(tmp_path, ext, field):
    """A one-row CSV has no time step, so no rate: no writer writes a file its reader refuses."""
    src = tmp_path / "one.csv"
    src.write_text("time,a_x,a_y,a_z\n0,1,2,3\n")
    out = tmp_path / f"one.{ext}"
    r = main_cli("convert", str(src), str(out), "--from-units", "mm")
    assert r.returncode == 2, r.stderr
    assert one_line(r) == (f"mocapctl: error: {out}: cannot write {field} 0.0: the take's frame rate must be "
                           "positive (a one-row CSV has none: give it, e.g. 'take.csv?rate=120')")
    assert not out.exists()
    r = main_cli("convert", f"{src}?rate=120", str(out), "--from-units", "mm")
    assert r.returncode == 0, r.stderr
    import formats

    back = formats.open(out).read()
    assert back.frame_rate == 120.0 and np.allclose(back.positions[0, 0], [1, 2, 3])


def _chain_asf(depth: int) -> str:
    bones = "".join(f"  begin\n     id {i + 1}\n     name b{i}\n     direction 0 1 0\n     length 1.0\n"
                    f"     axis 0 0 0  XYZ\n    dof rx\n  end\n" for i in range(depth))
    links = "".join(f"    {'root' if i == 0 else f'b{i - 1}'} b{i}\n" for i in range(depth))
    return (":version 1.10\n:name CHAIN\n:units\n  mass 1.0\n  length 1.0\n  angle deg\n:root\n"
            "   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n"
            f":bonedata\n{bones}:hierarchy\n  begin\n{links}  end\n")


def test_an_asf_chain_2000_bones_deep_reads_without_recursion_error(tmp_path):
    from formats import asf_amc

    f = tmp_path / "chain.asf"
    f.write_text(_chain_asf(2000))
    skel = asf_amc.skeleton(asf_amc.read_asf(str(f)))
    assert len(skel) == 2002 and skel.joints[-1].parent == 2000  # root, 2000 bones, the End
    r = main_cli("info", str(f))
    assert r.returncode == 0, r.stderr


def test_a_marker_stream_whose_frames_carry_only_empty_channels_is_refused():
    data = (b'{"type":"header","version":1,"kind":"optical","frame_rate":60,"markers":["a"]}\n'
            b'{"type":"frame","index":0,"time":0,"channels":[]}\n'
            b'{"type":"end","frames":1,"reason":"complete"}\n')
    r = main_cli("smooth", "--cutoff", "6", input=data)
    assert r.returncode == 2
    assert one_line(r) == ("mocapctl: error: <stdin>:2: frame has 'channels' but no 'positions', "
                           "and the header has no skeleton")
