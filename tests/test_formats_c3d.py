"""formats.c3d: C3D points through the c3d library's parameter parser and a bulk numpy decoder."""

import io
import struct
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formats import FormatError
from formats import c3d as ourc3d
from formats.model import MarkerTake
from tests.support.paths import corpus_files

c3d_library = pytest.importorskip("c3d")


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
