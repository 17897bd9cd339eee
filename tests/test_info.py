"""``mocapctl info``: what a file or stream holds."""

import orjson

from mocapctl.cli import cli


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
    assert "markers      2 (1 positions missing)" in text


def test_info_of_a_truncated_stream_summarises_then_fails(run_cli):
    data = b"\n".join(capture_lines()[:5]) + b"\n"
    res = run_cli("info", "-", input=data)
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


def test_info_of_an_unknown_extension_is_a_usage_error(runner, tmp_path):
    path = tmp_path / "take.xyz"
    path.write_text("hello\n")
    res = runner.invoke(cli, ["info", str(path)])
    assert res.exit_code == 2 and "cannot tell the format" in res.output
