"""How fast formats.bvh reads a long BVH file, against baselines measured in the same run.

    python tests/bench/bench_bvh.py [--frames 20000] [--repeat 5]

Builds a 20,000-frame, 31-joint (96-channel) file by tiling the frames of the
corpus file cmu_01_01_cgspeed_mb.bvh (~19.5 MB), then times, best of
``--repeat``:

- ours: ``formats.bvh.loads`` (the whole file, header included; the numba
  kernel, compiled and cached before timing) and ``Bvh.chunks``;
- our pure-Python reference path (``MOCAPCTL_NO_JIT=1`` behaviour);
- plain numpy on the MOTION data alone: ``np.loadtxt``,
  ``np.array(data.split(), dtype=float)``, ``np.fromstring(text, sep=" ")``
  (these do none of our checks: per-line counts, line numbers, NaN refusal);
- a peer, the ``bvh`` package (20tab/bvh-python) on a slice of the file
  (too slow for all of it), with its frames converted to a float array.

Then times writing the same motion with ``%.6f``: ``bvh.dumps`` (the numba
formatting kernel) against ``np.savetxt`` and Python's ``%`` per row.

Prints MB/s and each one's ratio to ours. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import io
import time
import warnings

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import CORPUS
import numpy as np



def build(frames: int) -> bytes:
    src = (CORPUS / "cmu_01_01_cgspeed_mb.bvh").read_bytes()
    head, _, rest = src.partition(b"MOTION")
    lines = rest.split(b"\n")[3:]
    lines = [ln for ln in lines if ln.strip()]
    reps = -(-frames // len(lines))
    data = b"\n".join((lines * reps)[:frames]) + b"\n"
    return head + b"MOTION\n" + f"Frames: {frames}\nFrame Time: .0083333\n".encode() + data


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--peer-frames", type=int, default=1000)
    args = ap.parse_args()

    from formats import bvh
    from formats._text import parse_table_reference

    data = build(args.frames)
    mb = len(data) / 1e6
    motion_start = data.index(b"Frame Time")
    motion_start = data.index(b"\n", motion_start) + 1
    body = data[motion_start:]
    body_mb = len(body) / 1e6
    print(f"file: {args.frames} frames, 96 channels, {mb:.1f} MB ({body_mb:.1f} MB of MOTION data)")

    t0 = time.perf_counter()
    bvh.loads(build(10))  # compile or load the cached kernel
    print(f"first call (kernel compile or cache load): {time.perf_counter() - t0:.2f} s")

    rows = {}
    t, ours = best(lambda: bvh.loads(data), args.repeat)
    rows["ours: bvh.loads (whole file)"] = (mb, t)

    def chunked():
        return sum(c.frame_count for c in bvh.Bvh(io.BytesIO(data)).chunks(4096))
    t, n = best(chunked, args.repeat)
    assert n == args.frames
    rows["ours: bvh.Bvh.chunks(4096)"] = (mb, t)

    t, ref = best(lambda: parse_table_reference(body, 96, args.frames, "x")[0], 1)
    assert ref.tobytes() == ours.channels.tobytes()
    rows["ours, reference path (no JIT)"] = (body_mb, t)

    t, lt = best(lambda: np.loadtxt(io.BytesIO(body)), min(args.repeat, 2))
    assert np.array_equal(lt, ours.channels)
    rows["np.loadtxt (MOTION data only)"] = (body_mb, t)

    t, sp = best(lambda: np.array(body.split(), dtype=np.float64), args.repeat)
    assert sp.tobytes() == ours.channels.tobytes()
    rows["np.array(bytes.split(), float)"] = (body_mb, t)

    text = body.decode()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        t, fs = best(lambda: np.fromstring(text, sep=" "), args.repeat)
    assert fs.tobytes() == ours.channels.tobytes()
    rows["np.fromstring(sep=' ')"] = (body_mb, t)

    try:
        import bvh as peer  # 20tab/bvh-python, bench-only
    except ImportError:
        print("peer 'bvh' not installed (pip install bvh); skipped")
    else:
        small = build(args.peer_frames).decode()
        small_mb = len(small) / 1e6

        def run_peer():
            m = peer.Bvh(small)
            return np.array(m.frames, dtype=np.float64)
        t, pv = best(run_peer, 1)
        assert np.array_equal(pv, bvh.loads(small).channels)
        rows[f"peer bvh 0.3 ({args.peer_frames}-frame slice)"] = (small_mb, t)

    report("reading", rows, "ours: bvh.loads (whole file)")

    # writing the same motion, %.6f
    motion = ours
    rows = {}
    t, text = best(lambda: bvh.dumps(motion), args.repeat)
    out_mb = len(text) / 1e6
    rows["ours: bvh.dumps (kernel)"] = (out_mb, t)

    t, _ = best(lambda: np.savetxt(io.BytesIO(), motion.channels, fmt="%.6f"), min(args.repeat, 2))
    rows["np.savetxt(fmt='%.6f') (data only)"] = (out_mb, t)
    line = " ".join(["%.6f"] * motion.channels.shape[1]) + "\n"
    t, _ = best(lambda: "".join(line % tuple(r) for r in motion.channels.tolist()), min(args.repeat, 2))
    rows["Python '%.6f' % row (data only)"] = (out_mb, t)
    report("writing", rows, "ours: bvh.dumps (kernel)")


def report(title, rows, ours_key):
    size, t = rows[ours_key]
    ours_rate = size / t
    print(f"\n{title:38s} {'MB':>6s} {'s':>8s} {'MB/s':>8s} {'ours/x':>8s}")
    for label, (size, t) in rows.items():
        rate = size / t
        print(f"{label:38s} {size:6.1f} {t:8.4f} {rate:8.1f} {ours_rate / rate:8.2f}")


if __name__ == "__main__":
    main()
