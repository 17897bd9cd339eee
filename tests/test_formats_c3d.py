"""formats.c3d: C3D points through the c3d library's parameter parser and a bulk numpy decoder."""

import io
import struct
import sys
import warnings

import c3d as c3d_library
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formats import FormatError, MissingLibraryError
from formats import c3d as ourc3d
from formats.model import MarkerTake
from formats.units import normalise
from tests.support.c3d_files import number_frames_from_zero, points, vicon_cmu_style, write_c3d
from tests.support.cli import main_cli
from tests.support.paths import corpus_files


def library_points(path):
    """Positions the c3d library's own frame-by-frame reader gives, NaN where residual < 0."""
    with open(path, "rb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = c3d_library.Reader(fp)
        frames = [pts.copy() for _, pts, _ in reader.read_frames()]
    pts = np.stack(frames).astype(np.float64)
    xyz = pts[..., :3]
    xyz[pts[..., 3] < 0] = np.nan
    return xyz


@pytest.mark.parametrize("path", corpus_files("*.c3d"), ids=lambda p: p.name)
def test_every_corpus_c3d_reads_as_the_library_reads_it(path):
    take = ourc3d.read(path)
    np.testing.assert_array_equal(take.positions, library_points(path))
    assert take.units == "mm" and take.frame_rate == 250.0
    assert len(take.names) == take.marker_count


def test_walking_corpus(corpus):
    take = ourc3d.read(corpus / "opensim_test_walking.c3d")
    assert (take.frame_count, take.marker_count) == (806, 40)
    assert take.names[:2] == ["C7", "T10"]
    assert take.metadata["first_frame"] == 1
    assert take.metadata["analog_channels"] == 12 and "not read" in take.metadata["note"]
    # Points the cameras did not see (negative residual) are NaN, not zeros.
    assert np.isnan(take.positions[..., 0]).sum() == 10455


def test_first_frame_number_is_kept(corpus):
    take = ourc3d.read(corpus / "ezc3d_FP_Type3.c3d")
    assert (take.frame_count, take.marker_count, take.metadata["first_frame"]) == (2, 34, 1166)


def random_take(frames=5, markers=3, seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.normal(0, 300, (frames, markers, 3)).astype(np.float32).astype(np.float64)
    pos[0, 1] = np.nan
    return MarkerTake(pos, 100.0, ["LASI", "RASI", "C7"][:markers], "m", {"first_frame": 7})


def test_write_then_read_round_trips_float32_exactly():
    take = random_take()
    buf = io.BytesIO()
    ourc3d.write(take, buf)
    back = ourc3d.read(io.BytesIO(buf.getvalue()))
    np.testing.assert_array_equal(back.positions, take.positions)
    assert back.names == take.names and back.units == "m" and back.frame_rate == 100.0
    assert back.metadata["first_frame"] == 7


@pytest.mark.parametrize("path", corpus_files("*.c3d"), ids=lambda p: p.name)
def test_corpus_round_trips_through_our_writer(path, tmp_path):
    take = ourc3d.read(path)
    ourc3d.write(take, tmp_path / "out.c3d")
    back = ourc3d.read(tmp_path / "out.c3d")
    np.testing.assert_array_equal(back.positions, take.positions)
    assert back.names == take.names and back.metadata["first_frame"] == take.metadata["first_frame"]


def test_bad_input_names_file_and_byte_offset():
    with pytest.raises(FormatError, match=r"^x.c3d@10: only 10 bytes"):
        ourc3d.read(io.BytesIO(b"\x02P" + b"\0" * 8), name="x.c3d")
    with pytest.raises(FormatError, match=r"^x.c3d@1: byte 1 is 0x00, not 0x50"):
        ourc3d.read(io.BytesIO(b"\0" * 600), name="x.c3d")
    buf = io.BytesIO()
    ourc3d.write(random_take(), buf)
    cut = buf.getvalue()[:-512]
    with pytest.raises(FormatError, match=r"^x.c3d@\d+: 5 frames of 48 bytes from byte \d+ need"):
        ourc3d.read(io.BytesIO(cut), name="x.c3d")


def _valid_bytes() -> bytes:
    buf = io.BytesIO()
    ourc3d.write(random_take(frames=3, markers=2), buf)
    return buf.getvalue()


VALID = _valid_bytes()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_files_raise_only_format_error(data):
    raw = bytearray(VALID)
    for _ in range(data.draw(st.integers(1, 6))):
        # Most of what can go wrong is in the header and the parameter section.
        at = data.draw(st.integers(0, min(len(raw), 1600) - 1))
        kind = data.draw(st.sampled_from(["byte", "word", "cut"]))
        if kind == "byte":
            raw[at] = data.draw(st.integers(0, 255))
        elif kind == "word":
            raw[at:at + 2] = struct.pack("<h", data.draw(st.integers(-32768, 32767)))
        else:
            del raw[at:]
        if len(raw) < 2:
            break
    try:
        take = ourc3d.read(io.BytesIO(bytes(raw)), name="fuzz.c3d")
    except FormatError as err:
        assert str(err).startswith("fuzz.c3d") and "\n" not in str(err)
    else:
        assert take.positions.ndim == 3


def test_integer_c3d_is_scaled_by_point_scale_as_the_library_reads_it(tmp_path):
    # Integer C3D files store x, y, z as int16 times POINT:SCALE; our writer writes floats,
    # so this one is written by the library's Writer directly.
    rng = np.random.default_rng(5)
    frames, markers = 6, 3
    pts = np.zeros((frames, markers, 5), np.float32)
    pts[..., :3] = np.round(rng.normal(0, 200, (frames, markers, 3)))
    pts[2, 1, 3] = -1  # not seen
    writer = c3d_library.Writer(point_rate=50.0, point_scale=0.5, point_units="mm  ")
    writer.set_point_labels(["A", "B", "C"])
    writer.add_frames([(pts[i], np.zeros((0, 0))) for i in range(frames)])
    path = tmp_path / "int.c3d"
    with open(path, "wb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        writer.write(fp)
    take = ourc3d.read(path)
    np.testing.assert_array_equal(take.positions, library_points(path))
    assert np.isnan(take.positions[2, 1]).all() and not np.isnan(take.positions[2, 0]).any()
    np.testing.assert_allclose(take.positions[0], pts[0, :, :3], atol=0.5)


@pytest.mark.parametrize("up, screen", [("z", ("+X", "+Z")), ("-y", ("+X", "-Y")), ("x", ("+Y", "+X")),
                                        (None, None)])
def test_the_writer_declares_the_takes_up_axis_in_y_screen(tmp_path, up, screen):
    import c3d as lib

    pos = np.zeros((3, 2, 3))
    pos[..., "xyz".index((up or "y").lstrip("-"))] = -500.0 if (up or "").startswith("-") else 500.0
    path = tmp_path / "t.c3d"
    ourc3d.write(MarkerTake(pos, 100.0, ["a", "b"], "mm", up=up), path)
    with open(path, "rb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the library: "No analog data found in file."
        reader = lib.Reader(fp)
        got = tuple(reader.get(f"POINT:{k}").string_value.strip() if reader.get(f"POINT:{k}") else None
                    for k in ("X_SCREEN", "Y_SCREEN"))
    assert got == (screen or (None, None))
    assert ourc3d.read(path).up == up  # and reads back as it was (the markers agree with its sign)


def test_a_lab_c3d_keeps_its_z_up_through_convert(corpus, tmp_path):
    from mocapctl.convert import Options, convert

    out = tmp_path / "out.c3d"
    convert(corpus / "opensim_test_walking.c3d", out, Options())
    assert ourc3d.read(out).up == "z"


# ------------------------------------------------ C3D files as other exporters write them

def test_a_cmu_database_header_reads_with_the_parameters_analog_rate_and_a_note(tmp_path):
    path = tmp_path / "01_01_like.c3d"
    pos = vicon_cmu_style(path)
    with open(path, "rb") as fp, warnings.catch_warnings(), \
            pytest.raises(AssertionError, match=r"inconsistent analog rate! 1 header != 600.0 analog-fps"):
        warnings.simplefilter("ignore")
        c3d_library.Reader(fp)  # what 01_01.c3d meets in the library: the header is CMU's
    take = ourc3d.read(path)
    np.testing.assert_array_equal(take.positions, pos)
    assert (take.frame_rate, take.units, take.metadata["first_frame"]) == (120.0, "mm", 40)
    assert take.names == ["LBWT", "RBWT", "C7"]
    assert take.metadata["notes"] == [
        "the header's analog samples per frame (1) disagree with ANALOG:RATE / POINT:RATE "
        "(600 / 120 = 5): taking the parameters' word"]
    chunks = list(ourc3d.read_chunks(path, size=3))
    np.testing.assert_array_equal(np.concatenate([c.positions for c in chunks]), pos)
    assert chunks[0].metadata["notes"] == take.metadata["notes"] and "notes" not in chunks[1].metadata


def test_mocapctl_info_reads_a_cmu_database_header_and_says_what_it_took(tmp_path):
    path = tmp_path / "01_01_like.c3d"
    vicon_cmu_style(path)
    r = main_cli("info", str(path))
    assert r.returncode == 0, r.stderr
    assert b"4 at 120 Hz" in r.stdout and b"taking the parameters' word" in r.stdout


def test_point_units_written_once_per_point_declare_the_units(tmp_path):
    # Optotrak writes POINT:UNITS as 4 x 54 characters: "mm  " for each of its 54 points.
    path = tmp_path / "optotrak_like.c3d"
    pos = points(3, 4)
    write_c3d(path, pos, ["a", "b", "c", "d"], rate=30.0, units_per_point=True)
    with open(path, "rb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert c3d_library.Reader(fp).get("POINT:UNITS").dimensions == [4, 4]
    take = ourc3d.read(path)
    assert take.units == "mm" and "units_declared" not in take.metadata
    np.testing.assert_array_equal(take.positions, pos)


def test_point_frames_is_a_count_of_frames_not_the_last_frame_number(tmp_path):
    # A header that numbers its frames from 0 (read_NOTworking2.c3d: 0 to 669, POINT:FRAMES
    # 670): the library takes POINT:FRAMES for the last frame's number, 671 frames.
    path = tmp_path / "from_zero.c3d"
    pos = points(5, 2)
    write_c3d(path, pos, ["a", "b"], rate=25.0)
    number_frames_from_zero(path)
    take = ourc3d.read(path)
    assert take.frame_count == 5 and take.metadata["first_frame"] == 0
    np.testing.assert_array_equal(take.positions, pos)


def test_a_c3d_of_rotations_only_is_refused_in_one_line(corpus):
    r = main_cli("info", str(corpus / "ezc3d" / "C3DRotationExample.c3d"))
    assert r.returncode == 2
    assert r.stderr.decode().endswith("C3DRotationExample.c3d@512: no points (POINT:USED 0), only rotations "
                                      "(ROTATION:USED 21): mocapctl reads a C3D file's points\n")
    assert r.stderr.count(b"\n") == 1


def test_reading_c3d_without_the_c3d_package_is_one_line_and_exit_1(tmp_path, monkeypatch):
    path = tmp_path / "t.c3d"
    ourc3d.write(random_take(), path)
    monkeypatch.setitem(sys.modules, "c3d", None)  # import c3d now raises ImportError
    with pytest.raises(MissingLibraryError) as e:
        ourc3d.read(path)
    assert e.value.exit_code == 1
    r = main_cli("info", str(path))
    assert (r.returncode, r.stderr) == (1, b"mocapctl: error: C3D files need the Python package 'c3d': "
                                           b"pip install c3d\n")


# ------------------------------------------------ every corpus C3D as ezc3d reads it

#: the corpus's C3D files that hold points (C3DRotationExample holds only rotations: refused above)
EZC3D_CORPUS = [p for p in corpus_files("*.c3d") + corpus_files("ezc3d/*.c3d")
                if p.name != "C3DRotationExample.c3d"]


def ezc3d_take(path):
    """What ezc3d 1.7.2 reads: ``(positions (F, M, 3) with NaN where it marks a point not
    seen (a negative residual), POINT:RATE, labels, the set of POINT:UNITS)``."""
    ezc3d = pytest.importorskip("ezc3d", reason="ezc3d is the reference reader here: pip install ezc3d "
                                                "(it is in mocapctl's test extra)")
    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    labels = list(point["LABELS"]["value"]) if "LABELS" in point else []
    for k in range(2, 100):
        if f"LABELS{k}" not in point:
            break
        labels += list(point[f"LABELS{k}"]["value"])
    xyz = np.transpose(c["data"]["points"][:3], (2, 1, 0))
    units = {u.strip() for u in point["UNITS"]["value"]} if "UNITS" in point else set()
    return xyz, float(point["RATE"]["value"][0]), [s.strip() for s in labels[:xyz.shape[1]]], units


@pytest.mark.parametrize("path", EZC3D_CORPUS, ids=lambda p: p.name)
def test_every_corpus_c3d_reads_as_ezc3d_reads_it(path):
    xyz, rate, labels, units = ezc3d_take(path)
    take = ourc3d.read(path)
    # float files: the same float32 values; integer files: int16 * POINT:SCALE, which ezc3d
    # multiplies in float32 arithmetic and we in float64: within 1e-7 of each value
    np.testing.assert_allclose(take.positions, xyz, rtol=1e-7, atol=0, equal_nan=True)
    assert take.names[:len(labels)] == labels
    assert take.units == (normalise(units.pop()) if units else None) and not units
    if rate:
        assert take.frame_rate == rate
    else:  # Kistler.c3d: no points and POINT:RATE 0; the header's 60 Hz (ANALOG:RATE 600 / 10 a frame)
        assert take.marker_count == 0 and take.frame_rate == struct.unpack("<f", path.read_bytes()[20:24])[0]
    chunks = list(ourc3d.read_chunks(path, size=256))  # read in blocks: the same take
    np.testing.assert_array_equal(np.concatenate([c.positions for c in chunks]), take.positions)
    assert chunks[0].frame_rate == take.frame_rate and chunks[0].names == take.names


def test_a_point_rate_of_0_takes_the_headers_rate(tmp_path):
    # ezc3d's rule: POINT:RATE 0 in a file with points is a parameter left unset
    path = tmp_path / "rate0.c3d"
    pos = points(3, 2)
    write_c3d(path, pos, ["a", "b"], rate=50.0)
    raw = path.read_bytes()
    with open(path, "rb") as fp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        group = next(i for i, g in c3d_library.Reader(fp).group_listed() if g.name == "POINT")
    # a parameter: name length, group id, name, offset to the next, type (4: float), 0 dimensions, value
    at = raw.find(bytes([4, group]) + b"RATE", 512) + 6
    assert raw[at + 2:at + 4] == bytes([4, 0]) and struct.unpack_from("<f", raw, at + 4)[0] == 50.0
    path.write_bytes(raw[:at + 4] + struct.pack("<f", 0.0) + raw[at + 8:])
    take = ourc3d.read(path)
    assert take.frame_rate == 50.0 and take.metadata["notes"] == ["POINT:RATE is 0: taking the header's 50 Hz"]
    np.testing.assert_array_equal(take.positions, pos)
