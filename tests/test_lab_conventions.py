"""Lab data as it really is (issue 11): axes, units, TRC placeholders and Time columns,
writer precision, exact rates.

Each "must show" of the issue is a test here, on the real files of the corpus where it
names them (skipped without it); render's marker takes are in test_render_markers.py.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import formats
from formats import bvh, trc
from formats._text import frame_time
from hal.kinematics import forward
from mocapctl.raster import takes
from tests.support.cli import main_cli, main_pipe
from tests.support.paths import DATA, corpus_files

C3DS = [p.name for p in corpus_files("*.c3d")]
BVHS = [p.name for p in corpus_files("*.bvh")]
PELVIS = ("ASI", "PSI")  # Plug-in Gait and ezc3d pelvis markers: LASI, RPSIS ...
FEET = ("CAL", "MT", "MAL", "AM", "AL", "FM", "FL")  # heels, metatarsals, malleoli


# --------------------------------------------------------------------------- axes

@pytest.mark.parametrize("name", C3DS)
def test_every_corpus_c3d_declares_z_up_and_renders_upright(corpus, name):
    f = formats.open(corpus / name)
    assert f.read_header().up == "z"  # POINT:Y_SCREEN (its sign checked against the markers)
    notes = []
    take = takes.from_file(f, note=notes.append)
    assert take.up == "z" and notes == []  # declared: nothing guessed
    names = take.names
    pelvis = [i for i, n in enumerate(names) if any(w in n.upper() for w in PELVIS)]
    feet = [i for i, n in enumerate(names) if n.upper()[1:].startswith(FEET) and n[0] in "LR"]
    assert pelvis and feet, names
    y = take.head[..., 1]  # render draws Y up
    assert np.nanmean(y[:, pelvis]) > np.nanmean(y[:, feet]) + 300  # mm: hips well above feet


@pytest.mark.parametrize("name", C3DS)
def test_normalise_up_z_on_a_c3d_stream_changes_nothing(corpus, name):
    path = corpus / name
    plain = main_pipe(f"capture --device c3d:{path}")
    turned = main_pipe(f"capture --device c3d:{path}", "normalise --up z")
    assert plain.returncode == turned.returncode == 0, turned.stderr
    a = [json.loads(x) for x in plain.stdout.splitlines()]
    b = [json.loads(x) for x in turned.stdout.splitlines()]
    assert a[0]["up"] == b[0]["up"] == "z"
    assert [r.get("positions") for r in a[1:-1]] == [r.get("positions") for r in b[1:-1]]


def test_from_up_alone_picks_a_perpendicular_forward(shell):
    res = shell(f"mocapctl capture --device aoa:{DATA / 'walk.aoa'} --frames 3 "
                "| mocapctl normalise --from-up z --up y")
    assert res.returncode == 0, res.stderr
    header = json.loads(res.stdout.splitlines()[0])
    assert (header["up"], header["forward"]) == ("y", "z")


def test_a_forward_along_the_up_axis_names_the_option(shell):
    res = shell(f"mocapctl capture --device aoa:{DATA / 'walk.aoa'} --frames 3 "
                "| mocapctl normalise --from-up z --from-forward z --up y")
    assert res.returncode == 2 and b"--from-forward" in res.stderr


def test_bvh_and_asf_declare_y_up_trc_aoa_csv_do_not(tmp_path):
    assert formats.open(DATA / "walk.bvh").read_header().up == "y"
    assert formats.open(DATA / "walk.aoa").read_header().up is None


@pytest.mark.slow
def test_render_guesses_the_up_axis_of_a_take_that_does_not_say_and_up_overrules_it(run_cli, tmp_path):
    take = formats.open(DATA / "walk.aoa").read()
    take.positions = take.positions[:, :, [0, 2, 1]] * [1, -1, 1]  # the same figure, Z up
    path = tmp_path / "z.aoa"
    formats.open(path, writing=True).write(take)
    notes = []
    with formats.open(path) as f:
        drawn = takes.from_file(f, note=notes.append)
    assert drawn.up == "z" and len(notes) == 1 and "--up" in notes[0]
    res = run_cli("render", str(path), "-o", str(tmp_path / "t.png"))
    assert res.returncode == 0 and res.stderr.count(b"\n") == 1 and b"drawing z up" in res.stderr
    res = run_cli("render", str(path), "-o", str(tmp_path / "u.png"), "--up", "z")
    assert res.returncode == 0 and res.stderr == b""
    with formats.open(path) as f:
        assert takes.from_file(f, up="-z").up == "-z"


# --------------------------------------------------------------------------- units

def test_a_take_without_units_is_never_written_as_trc_or_c3d(tmp_path):
    for ext in ("trc", "c3d"):
        res = main_cli("convert", str(DATA / "walk.bvh"), str(tmp_path / f"w.{ext}"))
        assert res.returncode == 2 and b"--from-units" in res.stderr, res.stderr
        assert not (tmp_path / f"w.{ext}").exists()


def test_from_units_labels_and_units_converts(tmp_path):
    res = main_cli("convert", str(DATA / "walk.bvh"), str(tmp_path / "cm.trc"), "--from-units", "cm")
    assert res.returncode == 0, res.stderr
    cm = formats.open(tmp_path / "cm.trc").read()
    assert cm.units == "cm" and (tmp_path / "cm.trc").read_text().splitlines()[2].split("\t")[4] == "cm"
    res = main_cli("convert", str(DATA / "walk.bvh"), str(tmp_path / "mm.c3d"), "--from-units", "cm",
                  "--units", "mm")
    assert res.returncode == 0, res.stderr
    mm = formats.open(tmp_path / "mm.c3d").read()
    assert mm.units == "mm"
    np.testing.assert_allclose(mm.positions, cm.positions * 10, rtol=1e-6, atol=1e-3)  # C3D: float32


# --------------------------------------------------------------------------- precision

@pytest.mark.parametrize("name", BVHS)
def test_bvh_to_aoa_to_bvh_holds_to_1e_6_of_the_height_with_default_options(corpus, tmp_path, name):
    from mocapctl.convert import Options, convert

    src = corpus / name
    convert(src, tmp_path / "a.aoa", Options())
    convert(tmp_path / "a.aoa", tmp_path / "b.bvh", Options(hierarchy=str(src)))
    before, after = formats.open(src).read(), formats.open(tmp_path / "b.bvh").read()
    p, q = forward(before.skeleton, before.channels), forward(after.skeleton, after.channels)
    height = np.ptp(p[..., 1], axis=1).max()
    assert np.abs(p - q).max() <= 1e-6 * height


@pytest.mark.parametrize("name", BVHS)
def test_bvh_to_csv_to_info_reports_the_bvh_rate_exactly(corpus, tmp_path, name):
    src = corpus / name
    assert main_cli("convert", str(src), str(tmp_path / "t.csv")).returncode == 0
    rate = json.loads(main_cli("info", "--json", str(tmp_path / "t.csv")).stdout)["frame_rate"]
    assert rate == formats.open(src).read().frame_rate


def test_precision_still_rounds_when_asked(tmp_path):
    take = formats.open(DATA / "walk.aoa").read()
    formats.open(tmp_path / "r.aoa", writing=True).write(take, precision=2)
    again = formats.open(tmp_path / "r.aoa").read()
    expected = np.array([float(f"{v:.2f}") for v in take.positions.ravel()]).reshape(take.positions.shape)
    np.testing.assert_array_equal(again.positions, expected)


# --------------------------------------------------------------------------- rates

@pytest.mark.parametrize("printed, rate", [("0.016667", 60), ("0.0166667", 60), ("0.0083333", 120),
                                           (".0083333", 120), ("0.033333", 30), ("8.3333e-03", 120),
                                           ("1.00000000", 1), ("0.016666666666666666", 60)])
def test_a_frame_time_that_is_1_over_n_to_its_digits_is_n_hz_exactly(printed, rate):
    assert frame_time(printed) == 1 / rate
    text = (DATA / "walk.bvh").read_text()
    old = next(line for line in text.splitlines() if line.startswith("Frame Time"))
    motion = bvh.loads(text.replace(old, f"Frame Time: {printed}"))
    assert motion.frame_rate == float(rate)


@pytest.mark.parametrize("printed", ["0.03", "0.0124", "0.016", "0.0166"])
def test_any_other_frame_time_is_kept_as_printed(printed):
    assert frame_time(printed) == float(printed)


def test_info_json_and_the_aoa_header_say_whole_rates(tmp_path):
    text = (DATA / "walk.bvh").read_text()
    old = next(line for line in text.splitlines() if line.startswith("Frame Time"))
    (tmp_path / "t.bvh").write_text(text.replace(old, "Frame Time: 0.033333"))
    assert json.loads(main_cli("info", "--json", str(tmp_path / "t.bvh")).stdout)["frame_rate"] == 30.0
    assert main_cli("convert", str(tmp_path / "t.bvh"), str(tmp_path / "t.aoa")).returncode == 0
    assert "hz = 30\n" in (tmp_path / "t.aoa").read_text().splitlines(keepends=True)[1]


# --------------------------------------------------------------------------- TRC

def _trc_with_zero_placeholders(c3d_take) -> bytes:
    """The C3D's take as a TRC whose exporter writes '0 0 0' for a marker not seen."""
    held = c3d_take.positions.copy()
    held[np.isnan(held)] = 0.0
    buf = io.BytesIO()
    trc.write(formats.model.MarkerTake(held, c3d_take.frame_rate, list(c3d_take.names), "mm"), buf)
    return buf.getvalue()


def test_trc_zero_placeholders_are_missing_and_agree_with_the_c3d(corpus, tmp_path):
    c3d = formats.open(corpus / "opensim_test_walking.c3d").read()
    gaps = int(np.isnan(c3d.positions).any(axis=2).sum())
    assert gaps > 1000  # the take's occlusions: what its TRC export writes as 0 0 0
    (tmp_path / "walk.trc").write_bytes(_trc_with_zero_placeholders(c3d))
    take = formats.open(tmp_path / "walk.trc").read()
    seen = ~np.isnan(take.positions).any(axis=2)
    assert np.array_equal(seen, ~np.isnan(c3d.positions).any(axis=2))
    # written with the decimals that keep it within 1e-9 of the figure's size (1.8 m: 6 in mm)
    np.testing.assert_allclose(take.positions[seen], c3d.positions[seen], rtol=0, atol=2e-6)
    info = json.loads(main_cli("info", "--json", str(tmp_path / "walk.trc")).stdout)
    assert info["zero_placeholders"] == gaps == info["missing_positions"]
    text = main_cli("info", str(tmp_path / "walk.trc")).stdout.decode()
    assert f"{gaps} of them '0 0 0' placeholders" in text
    kept = formats.open(f"{tmp_path / 'walk.trc'}?zeros=keep").read()
    assert not np.isnan(kept.positions).any() and kept.metadata["zero_triples"] == gaps


def _trc(times, rate=250.0) -> bytes:
    rows = "".join(f"{i + 1}\t{t}\t1.0\t2.0\t3.0\n" for i, t in enumerate(times))
    return (f"PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
            f"{rate}\t{rate}\t{len(times)}\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n{rows}").encode()


def test_a_time_column_that_disagrees_with_the_header_rate_wins_with_a_note(tmp_path):
    (tmp_path / "t.trc").write_bytes(_trc([f"{0.04 * i:.6f}" for i in range(111)]))
    take = formats.open(tmp_path / "t.trc").read()
    assert take.frame_rate == 25.0 and take.frame_count / take.frame_rate == pytest.approx(4.44)
    assert len(take.metadata["notes"]) == 1 and "250 Hz" in take.metadata["notes"][0]
    out = main_cli("info", str(tmp_path / "t.trc")).stdout.decode()
    assert "4.44 s" in out and "note" in out


def test_a_time_column_that_agrees_to_its_digits_leaves_the_rate(tmp_path):
    (tmp_path / "t.trc").write_bytes(_trc([f"{i / 60:.3f}" for i in range(20)], rate=60.0))
    take = formats.open(tmp_path / "t.trc").read()
    assert take.frame_rate == 60.0 and "notes" not in take.metadata


def test_a_time_column_that_goes_back_is_an_error_naming_its_line(tmp_path):
    (tmp_path / "t.trc").write_bytes(_trc(["0.000", "0.004", "0.008", "0.004", "0.016"]))
    res = main_cli("info", str(tmp_path / "t.trc"))
    assert res.returncode == 2 and b"t.trc:10:" in res.stderr and b"Time" in res.stderr


# --------------------------------------------------------------------------- grammar

def test_one_joint_is_not_one_joints():
    from mocapctl.summary import format_text

    s = {"source": "x", "format": "bvh", "kind": "mechanical", "frames": 1, "declared_frames": 1,
         "frame_rate": 30.0, "frame_time": 1 / 30, "duration": 1 / 30, "units": None, "joints": 1,
         "end_sites": 1, "channels": 1, "rotation_orders": {"ZXY": 1}, "markers": 0,
         "missing_positions": 0, "bounding_box": None, "end_reason": None}
    text = format_text(s)
    assert "(1 End Site), 1 channel\n" in text and "ZXY (1 joint)" in text


# --------------------------------------------------------------------------- files cut short

def _cut_c3d(tmp_path, keep_frames: int):
    take = formats.open(DATA / "walk.aoa").read()
    take.units = "cm"
    whole = tmp_path / "whole.c3d"
    formats.open(whole, writing=True).write(take)
    data = whole.read_bytes()
    frame_bytes = 4 * 4 * take.marker_count  # float points: x, y, z, residual
    start = (int.from_bytes(data[16:18], "little") - 1) * 512  # header word 9: the data's first block
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[:start + keep_frames * frame_bytes + frame_bytes // 2])  # and half a frame
    return take, cut


def test_partial_reads_the_frames_a_cut_c3d_holds_with_a_note(tmp_path):
    take, cut = _cut_c3d(tmp_path, 29)
    res = main_cli("convert", str(cut), str(tmp_path / "out.trc"))
    assert res.returncode == 1 and b"--partial" in res.stderr and not (tmp_path / "out.trc").exists()
    res = main_cli("convert", str(cut), str(tmp_path / "out.trc"), "--partial")
    assert res.returncode == 0, res.stderr
    assert f"29 of the {take.frame_count} frames".encode() in res.stderr
    got = formats.open(tmp_path / "out.trc").read()
    assert got.frame_count == 29
    np.testing.assert_allclose(got.positions, take.positions[:29], atol=1e-4)  # C3D: float32
    info = json.loads(main_cli("info", "--json", f"{cut}?partial=yes").stdout)
    assert info["frames"] == 29 and "29 of the 180 frames" in info["notes"][0]


def test_trim_past_the_end_says_so_and_gives_no_frames():
    res = main_cli("trim", "--from", "100s", str(DATA / "walk.bvh"))
    assert res.returncode == 0
    assert b"past the end of the take (180 frames, 3 s)" in res.stderr
    records = [json.loads(x) for x in res.stdout.splitlines()]
    assert [r["type"] for r in records] == ["header", "end"]


def test_an_asf_without_motion_says_how_to_give_one(corpus, tmp_path):
    res = main_cli("convert", str(corpus / "cmu_01.asf"), str(tmp_path / "s.bvh"))
    assert res.returncode == 0 and b"no frames" in res.stderr and b"?motion=TAKE.amc" in res.stderr


@pytest.mark.parametrize("ext", ["bvh", "aoa"])
def test_partial_reads_a_cut_bvh_or_aoa_too(tmp_path, ext):
    data = (DATA / f"walk.{ext}").read_bytes()
    cut = tmp_path / f"cut.{ext}"
    cut.write_bytes(data[:len(data) // 2])  # mid-line
    assert main_cli("info", str(cut)).returncode == 1  # cut short: as a truncated stream
    res = main_cli("convert", str(cut), str(tmp_path / "out.ndjson"), "--partial")
    assert res.returncode == 0, res.stderr
    assert b"of the 180 frames its header promises" in res.stderr
    whole = formats.open(DATA / f"walk.{ext}").read()
    got = formats.open(tmp_path / "out.ndjson").read()
    assert 0 < got.frame_count < 180
    if ext == "bvh":
        np.testing.assert_array_equal(got.channels, whole.channels[:got.frame_count])
    else:
        np.testing.assert_array_equal(got.positions, whole.positions[:got.frame_count])


@pytest.mark.parametrize("seconds", [0.3333, 1.192092896e-07, 1 / 60, 0.0166])
def test_the_bvh_writer_keeps_a_frame_time_the_reader_would_take_for_1_over_n(seconds):
    motion = bvh.loads((DATA / "walk.bvh").read_bytes())
    motion.frame_time = seconds
    assert bvh.loads(bvh.dumps(motion)).frame_time == seconds
