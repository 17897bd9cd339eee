"""Throughput of the stream filters, frames per second, against the codec's pass-through.

    python tests/bench/bench_filters.py [--frames 100000]

The take: 31 joints (a CMU-like tree: root with 6 channels, 30 joints with 3,
96 channels) with world positions from forward kinematics, so every frame
carries channels and positions, as after `mocapctl fk`; 0.5% of the position
values missing in runs of 1-8 frames (for gapfill). The baseline, measured
in the same run: StreamReader -> StreamWriter with no processing. Each filter
runs under the same driver, reading the same file, writing to a sink. A
second table times the maths alone on arrays already in memory.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from formats.model import Joint, Skeleton  # noqa: E402
from hal.kinematics.reference import forward  # noqa: E402
from mocapctl.filters.driver import run  # noqa: E402
from formats.stream import Header, StreamReader, StreamWriter  # noqa: E402


class Sink:
    def __init__(self):
        self.bytes = 0

    def write(self, b):
        self.bytes += len(b)

    def flush(self):
        pass


def skeleton() -> Skeleton:
    rot = ("Zrotation", "Xrotation", "Yrotation")
    joints = [Joint("Hips", -1, (0.0, 0.0, 0.0), ("Xposition", "Yposition", "Zposition") + rot)]
    chains = [("LeftLeg", 5), ("RightLeg", 5), ("Spine", 8), ("LeftArm", 6), ("RightArm", 6)]
    for name, n in chains:
        parent = 0 if not name.endswith("Arm") else 1 + 5 + 5 + 5  # arms hang off the 6th spine joint
        for k in range(n):
            joints.append(Joint(f"{name}{k}" if k < n - 1 else f"{name}Foot", parent,
                                (3.0 if "Left" in name else -3.0 if "Right" in name else 0.0, -8.0 if "Leg" in name else 6.0, 0.5),
                                rot))
            parent = len(joints) - 1
    assert len(joints) == 31 and sum(len(j.channels) for j in joints) == 96
    return Skeleton(tuple(joints))


def make_take(path: Path, frames: int):
    skel = skeleton()
    rng = np.random.default_rng(0)
    t = np.arange(frames) / 120.0
    amp = rng.uniform(5, 40, skel.channel_count)
    freq = rng.uniform(0.3, 3.0, skel.channel_count)
    ch = amp * np.sin(2 * np.pi * freq * t[:, None] + rng.uniform(0, 6, skel.channel_count))
    ch[:, 0] += 150 * t
    ch[:, 1] += 95
    header = Header(kind="mechanical", frame_rate=120.0, source="bench", frame_count=frames,
                    units="cm", skeleton=skel)
    with open(path, "wb") as fp:
        w = StreamWriter(fp, header)
        for s in range(0, frames, 10_000):
            c = ch[s:s + 10_000]
            pos = forward(skel, c)
            holes = rng.random(pos.shape[:2]) < 0.0008
            for f, j in zip(*np.nonzero(holes)):
                pos[f:f + rng.integers(1, 9), j] = np.nan
            for i in range(len(c)):
                w.write({"time": (s + i) / 120.0, "channels": c[i], "positions": pos[i]})
        w.end("complete")
    return skel, ch


def timed(fn, repeat=1):
    """CPU seconds of this process (the machine is shared: wall time would measure the neighbours)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def through(path, make):
    def go():
        with open(path, "rb") as fp:
            reader = StreamReader(fp, str(path))
            run(make(reader.header), reader, Sink())
    return go


def passthrough(path):
    def go():
        with open(path, "rb") as fp:
            reader = StreamReader(fp, str(path))
            w = StreamWriter(Sink(), reader.header)
            for f in reader:
                w.write(f)
            w.end(reader.end_reason)
    return go


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=100_000)
    args = ap.parse_args()
    from mocapctl.filters.gapfill import GapFill, fill_gaps
    from mocapctl.filters.normalise import Normalise
    from mocapctl.filters.resample import Resample, resample_motion
    from mocapctl.filters.smooth import Smooth, smooth_array
    from mocapctl.filters.trim import Trim
    from formats.model import Motion

    smooth_array(np.zeros((10, 1)), 6.0, 120.0)  # compile the kernel outside the timing
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "take.stream"
        t0 = time.perf_counter()
        skel, ch = make_take(path, args.frames)
        n = args.frames
        print(f"take: {n} frames, 31 joints, 96 channels + positions, "
              f"{os.path.getsize(path) / 1e6:.0f} MB (made in {time.perf_counter() - t0:.1f} s)")
        base = timed(passthrough(path))
        rows = [("pass-through (read+write)", base)]
        filters = [
            ("trim --start 10 --end -10", lambda h: Trim(h, 10, -10)),
            ("resample --fps 100", lambda h: Resample(h, 100.0)),
            ("smooth --cutoff 6", lambda h: Smooth(h, 6.0)),
            ("gapfill --max-gap 10", lambda h: GapFill(h, 10)),
            ("normalise --up z --units m", lambda h: Normalise(h, up="z", units="m")),
            ("normalise --floor --root-motion", lambda h: Normalise(h, floor=True, root_motion=True)),
        ]
        for name, make in filters:
            rows.append((name, timed(through(path, make))))
        print(f"\n{'stream filter':34s} {'cpu s':>8s} {'frames/s':>10s} {'x pass-through time':>20s}")
        for name, sec in rows:
            print(f"{name:34s} {sec:8.2f} {n / sec:10.0f} {sec / base:20.2f}")

        pos = forward(skel, ch)
        holes = pos.copy()
        holes[::997, 3] = np.nan
        motion = Motion(skel, ch, 1 / 120.0)
        maths = [
            ("resample_motion (channels)", lambda: resample_motion(motion, 100.0)),
            ("smooth_array (channels+positions)", lambda: smooth_array(np.concatenate([ch, pos.reshape(n, -1)], 1), 6.0, 120.0)),
            ("fill_gaps (positions)", lambda: fill_gaps(holes, 10)),
        ]
        print(f"\n{'maths alone, arrays in memory':34s} {'cpu s':>8s} {'frames/s':>10s} {'x pass-through time':>20s}")
        for name, fn in maths:
            sec = timed(fn)
            print(f"{name:34s} {sec:8.2f} {n / sec:10.0f} {sec / base:20.2f}")


if __name__ == "__main__":
    main()
