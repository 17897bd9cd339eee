"""trc:, c3d: and asf: devices, and marker files through AOA and back."""

import io

import numpy as np
import orjson
import pytest

from formats import aoa, asf_amc, c3d, trc
from mocapctl.cli import cli
from tests.support.cli import main_cli
from formats.stream import StreamReader, positions_array


def read_stream(data: bytes):
    reader = StreamReader(io.BytesIO(data), "<capture>")
    frames = list(reader)
    return reader.header, frames


@pytest.mark.parametrize("scheme, name, reader", [
    ("trc", "opensim_gait10dof18musc_walk.trc", trc.read),
    ("c3d", "opensim_test_walking.c3d", c3d.read),
])
def test_capture_from_a_marker_file_streams_its_positions(runner, corpus, scheme, name, reader):
    res = runner.invoke(cli, ["capture", "--device", f"{scheme}:{corpus / name}"])
    assert res.exit_code == 0, res.output
    header, frames = read_stream(res.stdout_bytes)
    take = reader(corpus / name)
    assert header.kind == "optical" and header.units == "mm"
    assert header.markers == take.names and header.frame_rate == take.frame_rate
    np.testing.assert_array_equal(positions_array(frames, take.marker_count), take.positions)


def test_capture_asf_with_motion_streams_channels_that_fk_turns_into_the_pose(runner, corpus):
    uri = f"asf:{corpus / 'cmu_01.asf'}?motion=cmu_01_01.amc&units=m"
    res = runner.invoke(cli, ["capture", "--device", uri, "--frames", "50"])
    assert res.exit_code == 0, res.output
    header, frames = read_stream(res.stdout_bytes)
    ours = asf_amc.read(corpus / "cmu_01.asf", motion=corpus / "cmu_01_01.amc", units="m")
    assert header.kind == "mechanical" and header.units == "m" and header.frame_rate == 120.0
    got = np.array([f["channels"] for f in frames])
    np.testing.assert_allclose(got, ours.channels[:50], rtol=0, atol=1e-9)


def test_pipeline_asf_capture_into_fk(shell, corpus):
    res = shell(f"mocapctl capture --device 'asf:{corpus / 'cmu_01_01.amc'}?units=file' --frames 20"
                " | mocapctl fk | mocapctl info --json -")
    assert res.returncode == 0, res.stderr.decode()
    info = orjson.loads(res.stdout)
    assert (info["frames"], info["joints"], info["units"]) == (20, 38, None)


def test_device_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.trc"
    bad.write_text("PathFileType\t4\t(X/Y/Z)\tbad.trc\nDataRate\tNumMarkers\nx\t1\n")
    res = main_cli("capture", "--device", f"trc:{bad}")
    assert res.returncode == 2
    assert res.stderr.decode() == f"mocapctl: error: {bad}:3: DataRate 'x' is not a number\n"
    res = main_cli("capture", "--device", f"asf:{tmp_path / 'no.asf'}")
    assert res.returncode == 2 and b"no.asf: no such file" in res.stderr


@pytest.mark.parametrize("name, reader", [
    ("opensim_gait10dof18musc_walk.trc", trc.read),
    ("opensim_dataWithEformat.trc", trc.read),
    ("opensim_test_walking.c3d", c3d.read),
    ("ezc3d_FP_Type3.c3d", c3d.read),
])
def test_marker_positions_survive_aoa_and_back_to_trc(corpus, tmp_path, name, reader):
    take = reader(corpus / name)
    aoa.write(take, tmp_path / "t.aoa", precision=6)
    via_aoa = aoa.read(tmp_path / "t.aoa")
    via_aoa.names, via_aoa.units = take.names, take.units  # AOA holds neither
    trc.write(via_aoa, tmp_path / "t.trc", precision=6)
    back = trc.read(tmp_path / "t.trc")
    np.testing.assert_allclose(back.positions, take.positions, rtol=0, atol=1.01e-6)
    assert np.array_equal(np.isnan(back.positions), np.isnan(take.positions))
    assert back.frame_rate == pytest.approx(take.frame_rate)
