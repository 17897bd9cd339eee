"""One model of a take (issue 10): every filter takes every input and writes frames one way.

- An unseen marker is written as one ``null``, never ``[null,null,null]``, by every
  filter: ``mocapctl capture --device c3d:F | mocapctl smooth --cutoff 6`` and the
  same with gapfill, resample and normalise (a C3D made here with occlusions, the
  corpus take with its own, and an optical stream with unseen markers).
- A position that is neither null nor three numbers (``[null,1,2]``) is refused by
  every command, even ``trim``, which passes positions on untouched: exit 2, and the
  message names the line.
- Every filter command (trim, resample, smooth, gapfill, normalise, fk) reads any
  file ``formats.open`` reads as readily as a stream: ``mocapctl smooth --cutoff 6
  take.trc`` writes what ``mocapctl capture --device trc:take.trc | mocapctl smooth
  --cutoff 6`` writes, byte for byte; so for BVH, AOA, TRC, C3D, CSV,
  ``subject.asf?motion=take.amc`` and stream files.
"""

from __future__ import annotations

import io

import numpy as np
import orjson
import pytest

import formats
from formats.model import MarkerTake
from formats.stream import StreamReader
from mocapctl.cli import cli
from tests.support.cli import main_cli, main_pipe
from tests.support.paths import DATA
from tests.support.samples import AMC, ASF
from tests.support.streams import marker_header, read_back, stream_bytes

NAMES = ["LASI", "RASI", "LKNE", "RKNE", "C7"]
# the commands, with options that fit a 100 Hz take in millimetres
FILTERS = {
    "smooth": ["--cutoff", "6"],
    "gapfill": ["--max-gap", "10"],
    "resample": ["--fps", "30"],
    "normalise": ["--up", "z", "--from-units", "mm", "--units", "m"],
    "trim": ["--start", "3"],
    "fk": [],
}


def occluded_positions(frames: int = 200) -> np.ndarray:
    """Five markers moving smoothly (mm), with gaps: short (gapfill fills it), long,
    at the first frames, and one frame alone."""
    t = np.arange(frames)[:, None] / 100.0
    base = np.array([[100.0, 900.0, 0.0], [-100.0, 900.0, 0.0], [100.0, 500.0, 50.0],
                     [-100.0, 500.0, 50.0], [0.0, 1400.0, -30.0]])
    pos = base[None] + np.stack([300.0 * t, 20.0 * np.sin(6 * t), 10.0 * np.cos(4 * t)], axis=-1)
    pos[50:56, 1] = np.nan  # 6 frames: filled by gapfill --max-gap 10
    pos[80:140, 2] = np.nan  # 60 frames: too long, stays missing
    pos[0:4, 3] = np.nan  # at the take's start: stays missing
    pos[120, 0] = np.nan
    return pos


def occluded_take() -> MarkerTake:
    return MarkerTake(occluded_positions(), 100.0, list(NAMES), "mm")


def write_take(path, take=None) -> str:
    formats.open(path, writing=True).write(take if take is not None else occluded_take())
    return str(path)


def unseen_written_once(out: bytes) -> int:
    """Check every unseen marker of a stream is one ``null``; returns how many there are."""
    assert b"[null,null,null]" not in out
    count = 0
    reader = StreamReader(io.BytesIO(out), "<out>")  # refuses anything but null or [x, y, z]
    for frame in reader:
        count += sum(p is None for p in frame.get("positions") or ())
    assert reader.end is not None
    return count


# --------------------------------------------------------------------------- one null

@pytest.mark.parametrize("command", ["smooth", "gapfill", "resample", "normalise"])
def test_capture_of_an_occluded_c3d_into_a_filter_writes_each_unseen_marker_as_one_null(
        tmp_path, command):
    path = write_take(tmp_path / "take.c3d")
    res = main_pipe(f"capture --device 'c3d:{path}'", f"{command} {' '.join(FILTERS[command])}")
    assert res.returncode == 0, res.stderr.decode()
    unseen = unseen_written_once(res.stdout)
    _, frames, _, pos, _ = read_back(res.stdout)
    assert unseen == np.isnan(pos).any(axis=-1).sum() > 0  # the long gap and the first frames stay
    if command in ("smooth", "normalise"):  # gaps stay exactly where they were
        assert np.array_equal(np.isnan(pos).any(axis=-1), np.isnan(occluded_positions()).any(axis=-1))
    if command == "gapfill":
        assert np.isfinite(pos[50:56, 1]).all() and np.isnan(pos[80:140, 2]).all()


@pytest.mark.parametrize("command", ["smooth", "gapfill", "resample", "normalise", "trim", "fk"])
def test_an_optical_stream_with_unseen_markers_keeps_them_one_null(runner, command):
    data = stream_bytes(marker_header(NAMES, rate=100.0, count=200), positions=occluded_positions())
    assert unseen_written_once(data) == 71
    res = runner.invoke(cli, [command, *FILTERS[command]], input=data)
    assert res.exit_code == 0, res.output
    unseen = unseen_written_once(res.stdout_bytes)
    if command in ("smooth", "normalise", "fk"):  # every gap kept
        assert unseen == 71
    else:  # filled (gapfill), interpolated (resample), cut (trim): some stay
        assert 0 < unseen < 71


@pytest.mark.parametrize("command", ["smooth", "gapfill", "resample", "normalise"])
def test_the_corpus_c3d_with_occlusions_through_a_filter(corpus, command):
    path = corpus / "opensim_test_walking.c3d"
    args = {"smooth": "--cutoff 6", "gapfill": "--max-gap 10", "resample": "--fps 100",
            "normalise": "--up y --units m"}[command]
    res = main_pipe(f"capture --device 'c3d:{path}'", f"{command} {args}")
    assert res.returncode == 0, res.stderr.decode()
    assert unseen_written_once(res.stdout) > 1000  # markers unseen for long stretches


# --------------------------------------------------------------------------- [null, 1, 2]

def _bad_position_stream() -> bytes:
    lines = stream_bytes(marker_header(NAMES[:2], rate=100.0, count=5),
                         positions=np.ones((5, 2, 3))).splitlines(keepends=True)
    rec = orjson.loads(lines[3])  # frame 2, line 4
    rec["positions"][1] = [None, 1, 2]
    lines[3] = orjson.dumps(rec) + b"\n"
    return b"".join(lines)


@pytest.mark.parametrize("command", [*FILTERS, "info"])
def test_a_position_of_null_and_numbers_is_refused_with_its_line(command):
    args = [] if command == "info" else FILTERS[command]
    res = main_cli(command, *args, "-", input=_bad_position_stream())
    err = res.stderr.decode()
    assert res.returncode == 2, err
    assert err.startswith("mocapctl: error: <stdin>:4: position 1 must be null or [x, y, z] numbers"), err
    assert err.count("\n") == 1


def test_a_stream_file_with_a_bad_position_is_named_in_the_message(tmp_path):
    path = tmp_path / "bad.ndjson"
    path.write_bytes(_bad_position_stream())
    res = main_cli("trim", str(path))
    assert res.returncode == 2
    assert res.stderr.decode().startswith(f"mocapctl: error: {path}:4: position 1 must be null")


# --------------------------------------------------------------------------- every input

def _inputs(tmp_path) -> dict[str, str]:
    """One file of each kind formats.open reads, made here (the ASF/AMC leg of tests.support)."""
    (tmp_path / "leg.asf").write_text(ASF)
    (tmp_path / "leg.amc").write_text(AMC)
    take = occluded_take()
    stream = tmp_path / "take.ndjson"
    stream.write_bytes(stream_bytes(marker_header(NAMES, rate=100.0, count=200), positions=take.positions))
    return {
        "bvh": str(DATA / "walk.bvh"),
        "aoa": write_take(tmp_path / "take.aoa", MarkerTake(take.positions, 100.0, None, "mm")),
        "trc": write_take(tmp_path / "take.trc"),
        "c3d": write_take(tmp_path / "take.c3d"),
        "csv": write_take(tmp_path / "take.csv"),
        "asf": f"{tmp_path}/leg.asf?motion={tmp_path}/leg.amc",
        "stream": str(stream),
    }


def _as_stream(path: str) -> bytes:
    """The take in ``path`` as the stream ``capture`` would make of it (a stream: itself)."""
    f = formats.open(path)
    if f.is_stream:
        return open(path, "rb").read()
    out = io.BytesIO()
    formats.stream.write(f.read(), out, source=f.source)
    return out.getvalue()


@pytest.mark.parametrize("command", list(FILTERS))
def test_every_filter_reads_every_file_as_it_reads_its_stream(runner, tmp_path, command):
    for kind, path in _inputs(tmp_path).items():
        from_file = runner.invoke(cli, [command, *FILTERS[command], path])
        from_stream = runner.invoke(cli, [command, *FILTERS[command], "-"], input=_as_stream(path))
        assert (from_file.exit_code, type(from_file.exception)) == \
               (from_stream.exit_code, type(from_stream.exception)), (kind, from_file.output)
        if command == "gapfill" and kind in ("bvh", "asf"):  # joint angles, no positions
            assert "run `mocapctl fk` first" in str(from_file.exception)
            continue
        assert from_file.exit_code == 0, (kind, from_file.output)
        assert from_file.stdout_bytes == from_stream.stdout_bytes, kind


def test_fk_of_a_bvh_file_is_the_forward_kinematics_of_its_channels(runner):
    from hal.kinematics.reference import forward

    res = runner.invoke(cli, ["fk", "--drop-channels", str(DATA / "walk.bvh")])
    assert res.exit_code == 0, res.output
    head, frames, _, pos, end = read_back(res.stdout_bytes)
    motion = formats.open(DATA / "walk.bvh").read()
    assert head.skeleton == motion.skeleton and end["frames"] == 180
    assert all("channels" not in f for f in frames)
    np.testing.assert_allclose(pos, forward(motion.skeleton, motion.channels), rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_the_commands_of_the_issue_as_typed(shell, tmp_path):
    """``mocapctl smooth --cutoff 6 take.trc``, ``mocapctl fk walk.bvh``, ``mocapctl
    resample --fps 30 take.c3d``: real processes, each the same as capture piped in."""
    write_take(tmp_path / "take.trc")
    write_take(tmp_path / "take.c3d")
    (tmp_path / "walk.bvh").write_bytes((DATA / "walk.bvh").read_bytes())
    for command, device in [("smooth --cutoff 6 take.trc", "trc:take.trc"),
                            ("fk walk.bvh", "bvh:walk.bvh"),
                            ("resample --fps 30 take.c3d", "c3d:take.c3d")]:
        direct = shell(f"mocapctl {command}", cwd=tmp_path)
        assert direct.returncode == 0, direct.stderr.decode()
        name, *args = command.split()
        piped = shell(f"mocapctl capture --device {device} | mocapctl {name} {' '.join(args[:-1])}",
                      cwd=tmp_path)
        assert piped.returncode == 0 and direct.stdout == piped.stdout, command
        unseen_written_once(direct.stdout)


@pytest.mark.parametrize("command, file", [
    ("smooth --cutoff 6", "opensim_gait10dof18musc_walk.trc"),
    ("fk", "cmu_01_01_cgspeed_mb.bvh"),
    ("resample --fps 30", "opensim_test_walking.c3d"),
    ("trim --end 100", "ezc3d_FP_Type3.c3d"),
    ("normalise --up z", "opensim_dataWithEformat.trc"),
])
def test_a_corpus_file_given_to_a_filter_is_what_capture_would_pipe_in(corpus, command, file):
    path = corpus / file
    direct = main_pipe(f"{command} '{path}'")
    assert direct.returncode == 0, direct.stderr.decode()
    piped = main_pipe(f"capture --device '{path.suffix[1:]}:{path}'", command)
    assert piped.returncode == 0 and direct.stdout == piped.stdout
    unseen_written_once(direct.stdout)


def test_fk_of_the_cmu_asf_and_amc(runner, corpus):
    from hal.kinematics import forward

    path = f"{corpus}/cmu_01.asf?motion={corpus}/cmu_01_01.amc"
    res = runner.invoke(cli, ["fk", "--drop-channels", path])
    assert res.exit_code == 0, res.output
    head, frames, _, pos, end = read_back(res.stdout_bytes)
    motion = formats.open(path).read()
    assert len(frames) == end["frames"] == 2751 and head.skeleton == motion.skeleton
    np.testing.assert_allclose(pos, forward(motion.skeleton, motion.channels), rtol=1e-12, atol=1e-9)
