"""``mocapctl info``: what a file or stream holds."""

import numpy as np
import orjson
import pytest

from formats.model import MarkerTake
from mocapctl.cli import cli
from tests.support.cli import main_cli
from tests.support.paths import DATA, corpus_files
from tests.support.samples import AMC, ASF


def capture(runner, uri):
    res = runner.invoke(cli, ["capture", "--device", uri])
    assert res.exit_code == 0
    return res.stdout_bytes


def test_info_of_a_stream_on_stdin(runner):
    data = capture(runner, "synth:walk?frames=120&rate=60")
    res = runner.invoke(cli, ["info", "-"], input=data)
    assert res.exit_code == 0, res.output
    text = res.output
    assert "frames       120 at 60 Hz" in text
    assert "duration     2 s" in text
    assert "joints       23 (5 End Sites), 57 channels" in text
    assert "ZXY (18 joints)" in text and "end          complete" in text


def test_info_json_is_for_machines(runner, tmp_path):
    path = tmp_path / "walk.ndjson"
    path.write_bytes(capture(runner, "synth:walk?frames=30&rate=30"))
    res = runner.invoke(cli, ["info", "--json", str(path)])
    s = orjson.loads(res.stdout_bytes)
    assert s["format"] == "stream" and s["source"] == "synth:walk?frames=30&rate=30"
    assert (s["frames"], s["frame_rate"], s["duration"], s["channels"]) == (30, 30.0, 1.0, 57)
    assert s["rotation_orders"] == {"ZXY": 18} and s["bounding_box"] is None


def test_info_sniffs_a_stream_whatever_its_extension(runner, tmp_path):
    path = tmp_path / "take.txt"
    path.write_bytes(capture(runner, "synth:walk?frames=3"))
    res = runner.invoke(cli, ["info", "--json", str(path)])
    assert res.exit_code == 0 and orjson.loads(res.stdout_bytes)["frames"] == 3


def test_info_gives_a_bounding_box_once_positions_exist(runner):
    header = {"type": "header", "version": 1, "kind": "optical", "frame_rate": 10.0,
              "frame_count": 2, "units": "mm", "skeleton": None, "markers": ["a", "b"]}
    frames = [{"type": "frame", "index": 0, "time": 0.0, "positions": [[0, 1, 2], None]},
              {"type": "frame", "index": 1, "time": 0.1, "positions": [[-1, 5, 2], [3, 0, 9]]}]
    data = b"".join(orjson.dumps(r) + b"\n" for r in [header, *frames,
                                                       {"type": "end", "frames": 2, "reason": "complete"}])
    s = orjson.loads(runner.invoke(cli, ["info", "--json", "-"], input=data).stdout_bytes)
    assert s["bounding_box"] == {"min": [-1.0, 0.0, 2.0], "max": [3.0, 5.0, 9.0]}
    assert s["markers"] == 2 and s["missing_positions"] == 1
    text = runner.invoke(cli, ["info", "-"], input=data).output
    assert "bounding box x -1 .. 3  y 0 .. 5  z 2 .. 9" in text
    assert "markers      2 (1 position missing)" in text


def test_info_of_a_truncated_stream_summarises_then_fails():
    data = b"\n".join(capture_lines()[:5]) + b"\n"
    res = main_cli("info", "-", input=data)
    assert res.returncode == 1
    assert b"frames       4 (header declared 10)" in res.stdout
    assert b"truncated" in res.stderr


def capture_lines():
    import subprocess
    import sys

    from tests.support.paths import ROOT

    out = subprocess.run([sys.executable, "-m", "mocapctl", "capture", "-d", "synth:walk?frames=10"],
                         capture_output=True, check=True, cwd=ROOT)
    return out.stdout.splitlines()


def test_info_of_an_unknown_extension_is_a_usage_error(tmp_path):
    path = tmp_path / "take.xyz"
    path.write_text("hello\n")
    res = main_cli("info", str(path))
    err = res.stderr.decode()
    assert res.returncode == 2, err
    assert err.startswith(f"mocapctl: error: {path}: cannot tell the format from the extension or "
                          "the contents") and err.count("\n") == 1, err
    assert "name it: FILE?format=NAME" in err


def test_info_of_a_file_whose_format_is_named_in_the_query(runner, tmp_path):
    path = tmp_path / "walk.xyz"
    path.write_bytes((DATA / "walk.aoa").read_bytes())
    res = runner.invoke(cli, ["info", "--json", f"{path}?format=aoa"])
    assert res.exit_code == 0, res.output
    assert orjson.loads(res.stdout_bytes)["format"] == "aoa"


def test_info_tells_a_file_with_an_unknown_extension_by_its_contents(runner, tmp_path):
    path = tmp_path / "walk.motion"
    path.write_bytes((DATA / "walk.bvh").read_bytes())
    s = orjson.loads(runner.invoke(cli, ["info", "--json", str(path)]).stdout_bytes)
    assert (s["format"], s["kind"], s["frames"], s["joints"]) == ("bvh", "mechanical", 180, 23)


def test_info_of_an_asf_with_its_motion_in_the_query(runner, tmp_path):
    (tmp_path / "leg.asf").write_text(ASF)
    (tmp_path / "walk.amc").write_text(AMC)
    skeleton_only = orjson.loads(runner.invoke(cli, ["info", "--json", str(tmp_path / "leg.asf")]).stdout_bytes)
    assert skeleton_only["frames"] == 0
    res = runner.invoke(cli, ["info", "--json", f"{tmp_path}/leg.asf?motion={tmp_path}/walk.amc"])
    assert res.exit_code == 0, res.output
    s = orjson.loads(res.stdout_bytes)
    assert (s["format"], s["kind"], s["frames"], s["frame_rate"]) == ("asf", "mechanical", 2, 120.0)
    assert s["source"] == f"{tmp_path}/leg.asf?motion={tmp_path}/walk.amc"
    assert s["joint_names"][:3] == ["root", "femur", "tibia"] and s["marker_names"] == []


def test_info_of_the_cmu_asf_and_amc(runner, corpus):
    res = runner.invoke(cli, ["info", f"{corpus}/cmu_01.asf?motion={corpus}/cmu_01_01.amc"])
    assert res.exit_code == 0, res.output
    assert "asf, mechanical" in res.output and "frames       2751 at 120 Hz" in res.output
    assert "joints       38 (7 End Sites), 96 channels" in res.output


def _c3d_with_names(path):
    from formats import c3d

    pos = np.arange(4 * 3 * 3, dtype=np.float64).reshape(4, 3, 3)
    pos[1, 2] = np.nan
    c3d.write(MarkerTake(pos, 100.0, ["LASI", "RASI", "C7"], "mm"), path)


def test_info_names_lists_the_markers_and_json_always_has_them(runner, tmp_path):
    path = tmp_path / "take.c3d"
    _c3d_with_names(path)
    res = runner.invoke(cli, ["info", "--names", str(path)])
    assert res.exit_code == 0, res.output
    assert res.output.endswith("joint names: none\nmarker names (3):\n  LASI\n  RASI\n  C7\n"), res.output
    assert "markers      3 (1 position missing)" in res.output
    plain = runner.invoke(cli, ["info", str(path)]).output
    assert "LASI" not in plain and "marker names" not in plain
    s = orjson.loads(runner.invoke(cli, ["info", "--json", str(path)]).stdout_bytes)
    assert s["marker_names"] == ["LASI", "RASI", "C7"] and s["joint_names"] == []


def test_info_names_of_a_skeleton_and_of_unnamed_markers(runner):
    bvh = runner.invoke(cli, ["info", "--names", str(DATA / "walk.bvh")]).output
    assert "joint names (23):\n  Hips\n  LeftHip\n" in bvh and bvh.endswith("marker names: none\n")
    aoa = runner.invoke(cli, ["info", "--names", str(DATA / "walk.aoa")]).output
    assert aoa.endswith("marker names: none in the file (23 unnamed)\n"), aoa
    assert orjson.loads(runner.invoke(cli, ["info", "--json", str(DATA / "walk.aoa")]).stdout_bytes)[
        "marker_names"] is None
    stream = capture(runner, "synth:walk?frames=3")
    s = orjson.loads(runner.invoke(cli, ["info", "--json", "-"], input=stream).stdout_bytes)
    assert len(s["joint_names"]) == 23 and s["joint_names"][0] == "Hips" and s["marker_names"] == []


def test_info_names_of_a_corpus_c3d(runner, corpus):
    res = runner.invoke(cli, ["info", "--names", str(corpus / "opensim_test_walking.c3d")])
    assert res.exit_code == 0, res.output
    names = res.output.split("marker names (40):\n")[1].split()
    assert len(names) == 40 and names[0] == "C7"


BLOCK_FORMATS = ("bvh", "c3d", "trc", "csv", "aoa")


@pytest.mark.parametrize("path", [DATA / "walk.bvh", DATA / "walk.aoa",
                                  *(p for ext in BLOCK_FORMATS for p in corpus_files(f"*.{ext}"))],
                         ids=lambda p: p.name)
def test_a_file_read_in_blocks_has_the_summary_of_one_read_whole(path, monkeypatch):
    """info reads BVH, C3D, TRC, AOA and CSV a block at a time (flat memory): the numbers are
    those of the take read whole, whatever the block size."""
    import formats
    from formats.model import Motion
    from mocapctl import summary

    monkeypatch.setattr(summary, "FILE_CHUNK", 7)
    blocks = summary.summarize(str(path))
    take = formats.open(path).read()
    make = summary.summarize_motion if isinstance(take, Motion) else summary.summarize_take
    whole = make(take, str(path), formats.open(path).properties.name)
    assert blocks == whole
