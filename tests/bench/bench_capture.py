"""How much the HAL costs on the way from a BVH file to a stream, and how well realtime pacing keeps time.

    python tests/bench/bench_capture.py [--frames 20000] [--repeat 3] [--rt-seconds 3]

Throughput, best of ``--repeat``, on a 20,000-frame 96-channel file made by
tiling the corpus file cmu_01_01_cgspeed_mb.bvh, writing the stream into
memory:

- baseline: ``formats.bvh.Bvh.chunks`` straight into ``StreamWriter`` (one
  dict per row): the least any capture must do;
- ours: ``hal.open("bvh:...")`` -> ``hal.pump.pump`` (``frames()``, a record of
  each frame's arrays) -> ``StreamWriter`` (what ``mocapctl capture`` does), and the same
  with a callback and a buffer attached;
- the synth driver generating the walk (57 channels) the same way.

Realtime: a ``synth:walk`` take at 100 Hz for ``--rt-seconds``, paced with
``realtime=true``: lateness of each frame against its absolute schedule
(mean, 99th percentile, max) and the drift of the last frame (its wall time
minus the first frame's, against index / rate). Not collected by pytest.
"""

from __future__ import annotations

import argparse
import io
import os
import tempfile

from common import best  # (puts the checkout on sys.path)
from tests.support.paths import CORPUS
import numpy as np



def build(frames: int) -> bytes:
    src = (CORPUS / "cmu_01_01_cgspeed_mb.bvh").read_bytes()
    head, _, rest = src.partition(b"MOTION")
    lines = [ln for ln in rest.split(b"\n")[3:] if ln.strip()]
    reps = -(-frames // len(lines))
    data = b"\n".join((lines * reps)[:frames]) + b"\n"
    return head + b"MOTION\n" + f"Frames: {frames}\nFrame Time: .0083333\n".encode() + data


def header_for(skeleton, rate, count):
    from formats.stream import Header

    return Header(kind="mechanical", frame_rate=rate, source="bench", frame_count=count, skeleton=skeleton)


def baseline(path):
    from formats import bvh
    from formats.stream import StreamWriter

    reader = bvh.Bvh(path)
    h = reader.header()
    skel, ft, count = h.skeleton, 1 / h.frame_rate, h.frame_count
    w = StreamWriter(io.BytesIO(), header_for(skel, 1 / ft, count))
    i = 0
    for chunk in reader.chunks(256):
        for row in chunk.channels:
            w.write({"time": i * ft, "channels": row})
            i += 1
    w.end()


def ours(uri, callback=False, buffer=False):
    import hal
    from formats.stream import StreamWriter
    from hal.pump import pump

    with hal.open(uri) as dev:
        caps = dev.caps()
        if callback:
            dev.on_frame(lambda f: None)
        if buffer:
            dev.create_buffer()
        w = StreamWriter(io.BytesIO(), header_for(dev.skeleton, caps.frame_rate, caps.frame_count))
        pump(dev, w)  # as mocapctl capture writes it (mocapctl/capture.py)


def realtime(seconds: float):
    import hal

    rate = 100.0
    n = int(seconds * rate)
    with hal.open(f"synth:walk?frames={n}&rate={rate:g}&realtime=true") as dev:
        frames = list(dev.frames())
    late = np.array([f.latency for f in frames])
    wall = np.array([f.wall for f in frames])
    drift = (wall[-1] - wall[0]) - (n - 1) / rate
    return late, drift


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rt-seconds", type=float, default=3.0)
    args = ap.parse_args()

    data = build(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "long.bvh")
        with open(path, "wb") as fp:
            fp.write(data)
        baseline(path)  # warm the numba cache and imports
        ours(f"bvh:{path}")
        t_base = best(lambda: baseline(path), args.repeat)
        t_ours = best(lambda: ours(f"bvh:{path}"), args.repeat)
        t_full = best(lambda: ours(f"bvh:{path}", callback=True, buffer=True), args.repeat)
        t_synth = best(lambda: ours(f"synth:walk?frames={args.frames}"), args.repeat)

    n = args.frames
    print(f"{n} frames x 96 channels ({len(data) / 1e6:.1f} MB BVH) to an in-memory stream, best of {args.repeat}:")
    print(f"  baseline Bvh.chunks -> StreamWriter   {n / t_base:10.0f} frames/s   1.00x")
    print(f"  ours hal.open(bvh:) -> frames()        {n / t_ours:10.0f} frames/s   {t_base / t_ours:.2f}x")
    print(f"  ours + callback + buffer               {n / t_full:10.0f} frames/s   {t_base / t_full:.2f}x")
    print(f"  synth:walk (57 channels, generated)    {n / t_synth:10.0f} frames/s")

    late, drift = realtime(args.rt_seconds)
    print(f"realtime synth:walk at 100 Hz for {args.rt_seconds:g} s ({len(late)} frames):")
    print(f"  lateness vs absolute schedule: mean {late.mean() * 1e3:.2f} ms, "
          f"p99 {np.percentile(late, 99) * 1e3:.2f} ms, max {late.max() * 1e3:.2f} ms")
    print(f"  drift of the last frame (wall clock vs index/rate): {drift * 1e3:+.2f} ms")


if __name__ == "__main__":
    main()
