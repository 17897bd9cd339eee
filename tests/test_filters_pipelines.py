"""The filters behind real devices: capture | fk | gapfill | smooth | resample | normalise | trim,
on corpus takes and on an AOA take made with missing markers."""

import numpy as np

from tests.support.streams import read_back
from formats.model import MarkerTake
from hal.kinematics.reference import forward


def test_a_corpus_bvh_through_the_whole_chain(corpus, shell):
    from formats import bvh

    src = corpus / "cmu_01_01_cgspeed_mb.bvh"
    res = shell(f"mocapctl capture --device bvh:{src} --frames 601 | mocapctl fk | mocapctl smooth --cutoff 6 "
                "| mocapctl resample --fps 60 | mocapctl normalise --up z --from-units cm --units m --floor "
                "| mocapctl trim --from 1s")
    assert res.returncode == 0, res.stderr
    h, frames, ch, pos, end = read_back(res.stdout)
    assert (h.frame_rate, h.units, h.kind, h.up) == (60.0, "m", "mechanical", "z")
    # Frame Time .0083333 is 120 Hz (1/120 to the digits printed): 601 frames span 5 s, so 301
    # frames at 60 Hz, 241 from 1 s on
    assert len(frames) == h.frame_count == 241 and end["reason"] == "stopped"  # --frames stopped the capture
    motion = bvh.read(src)
    # positions (smoothed, resampled, turned) still agree with FK of the channels to a few millimetres
    assert np.abs(forward(h.skeleton, ch) - pos).max() < 0.01
    # frame k of the output is near input frame 2k + 120, turned to z-up and in metres
    orig = 0.01 * forward(motion.skeleton, motion.channels[120:601:2])[:, :, [0, 2, 1]] * [1, -1, 1]
    moved = pos - orig  # only the floor shift, plus smoothing
    assert np.abs(moved[..., :2]).max() < 0.05
    assert np.ptp(np.median(moved[..., 2], axis=1)) < 0.01


def test_an_optical_take_with_missing_markers_is_filled_and_smoothed(corpus, shell, tmp_path):
    from formats import aoa, bvh

    motion = bvh.read(corpus / "pymo_AV_8Walk_xyz.bvh")
    truth = forward(motion.skeleton, motion.channels[:600])
    rng = np.random.default_rng(9)
    holes = truth.copy()
    for _ in range(60):
        m, s, n = rng.integers(0, truth.shape[1]), rng.integers(5, 580), rng.integers(1, 9)
        holes[s:s + n, m] = np.nan
    holes[100:160, 3] = np.nan  # too long for --max-gap 10
    aoa.write(MarkerTake(holes, motion.frame_rate, None, "cm"), tmp_path / "holes.aoa", precision=None)
    res = shell(f"mocapctl capture --device aoa:{tmp_path}/holes.aoa | mocapctl gapfill --max-gap 10 "
                "| mocapctl smooth --cutoff 8")
    assert res.returncode == 0, res.stderr
    assert b"longer than 10 frames" in res.stderr
    h, frames, _, pos, _ = read_back(res.stdout)
    assert len(frames) == 600 and h.kind == "optical"
    assert np.isnan(pos[100:160, 3]).all()  # the long gap stays a gap, through smooth too
    from mocapctl.filters.gapfill import fill_gaps

    ok = np.isfinite(pos).all(axis=-1)
    assert np.array_equal(ok, np.isfinite(fill_gaps(holes, 10)[0]).all(axis=-1))
    assert np.abs(pos[ok] - truth[ok]).max() < 2.0  # cm: filled and smoothed, near the truth


def test_trim_ends_an_endless_live_stream(shell):
    res = shell("mocapctl capture --device synth:walk --loop | mocapctl trim --start 10 --end 110 --batch 16")
    assert res.returncode == 0, res.stderr
    h, frames, _, _, end = read_back(res.stdout)
    assert len(frames) == 100 and end["reason"] == "stopped" and h.frame_count is None


COMMANDS = ["gapfill", "smooth --cutoff 5", "resample --fps 24", "normalise --up z", "trim --end 5"]


def test_every_filter_reads_a_stream_file_and_writes_one(shell, tmp_path):
    root = shell("pwd").stdout.decode().strip()
    steps = [f"mocapctl capture --device bvh:{root}/data/walk.bvh | mocapctl fk -o {tmp_path}/fk.stream"]
    steps += [f"mocapctl {c} {tmp_path}/fk.stream -o {tmp_path}/out{i}.stream" for i, c in enumerate(COMMANDS)]
    res = shell(" && ".join(steps))
    assert res.returncode == 0, res.stderr
    for i, _ in enumerate(COMMANDS):
        h, frames, _, _, end = read_back((tmp_path / f"out{i}.stream").read_bytes())
        assert end["reason"] == "complete" and len(frames) == h.frame_count
    again = shell(f"mocapctl trim --end 5 {tmp_path}/fk.stream -o {tmp_path}/out4.stream")
    assert again.returncode == 1 and b"exists" in again.stderr  # no --force: the file is kept


def test_filters_pass_on_what_the_inputs_end_record_counts(tmp_path):
    """A realtime capture's end record counts the frames it dropped, and says why it stopped:
    every filter that ran to the end of its input repeats both (it did not see those frames
    either); a filter that stopped early itself (trim) does not."""
    import orjson

    from tests.support.cli import main_cli
    from tests.support.paths import DATA

    cap = main_cli("capture", "-d", f"bvh:{DATA / 'walk.bvh'}", "-n", "20")
    lines = cap.stdout.splitlines()
    end = orjson.loads(lines[-1])
    assert end["reason"] == "stopped" and "dropped" not in end
    end.update(dropped=7, detail="client-timeout")
    stream = b"\n".join(lines[:-1] + [orjson.dumps(end)]) + b"\n"
    for command in (["fk"], ["smooth", "--cutoff", "6"], ["resample", "--fps", "30"], ["gapfill"],
                    ["normalise", "--up", "z"], ["trim", "--from", "1"]):
        r = main_cli(*command, input=stream)
        if command == ["fk"]:
            stream = r.stdout  # positions, for gapfill
        assert r.returncode == 0, (command, r.stderr)
        out = orjson.loads(r.stdout.splitlines()[-1])
        assert (out["reason"], out["dropped"], out["detail"]) == ("stopped", 7, "client-timeout"), command
    r = main_cli("trim", "--end", "5", "--batch", "1", input=stream)  # stops before the end came
    out = orjson.loads(r.stdout.splitlines()[-1])
    assert out == {"type": "end", "frames": 5, "reason": "stopped"}
