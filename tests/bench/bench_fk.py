"""Forward-kinematics throughput: numba kernel vs the numpy reference vs a peer library.

    python tests/bench/bench_fk.py [--frames 20000,200000] [--peer-frames 300]

The skeleton and motion are the CMU take in the corpus
(cmu_01_01_cgspeed_mb.bvh: 31 joints with channels, 96 channels, plus its End
Sites), tiled to the frame counts asked for. Throughput is joint transforms
per second: frames x every entry of the skeleton (End Sites included, as the
kernel computes them). All timings in one run, best of ``--repeat``; ratios
are against the numpy reference. The peer is bvh-converter
(``pip install --no-deps bvh-converter``, pure Python + numpy), run on a
slice because it is slow; it is skipped when not installed.

Also times "parse + world positions" of the 20,000-frame file in-process
when ``formats.bvh`` is available (the target is <= 0.25 s).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import CORPUS
import numpy as np  # noqa: E402

CMU = CORPUS / "cmu_01_01_cgspeed_mb.bvh"


def load_cmu():
    """(skeleton, channels, header text) of the CMU file; formats.bvh when it exists."""
    text = CMU.read_text()
    head, motion = text.split("MOTION", 1)
    try:
        from formats import bvh

        m = bvh.read(CMU)
        return m.skeleton, m.channels, head, "formats.bvh"
    except ImportError:
        pass
    # formats.bvh has not landed: a minimal HIERARCHY reader, for this bench only
    from formats.model import Joint, Skeleton

    joints, stack, pending = [], [], None
    tokens = head.split()
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            pending = (tokens[i + 1], False)
            i += 2
        elif t == "End":
            pending = (joints[stack[-1]][0] + "_End", True)
            i += 2
        elif t == "{":
            joints.append([pending[0], stack[-1] if stack else -1, (0.0, 0.0, 0.0), (), pending[1]])
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]][2] = tuple(float(v) for v in tokens[i + 1:i + 4])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]][3] = tuple(tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:
            i += 1
    skel = Skeleton(tuple(Joint(*j) for j in joints))
    lines = motion.strip().splitlines()[2:]
    ch = np.array([[float(v) for v in line.split()] for line in lines])
    return skel, ch, head, "a minimal parser in this bench (formats.bvh not on this branch yet)"


def tile(ch: np.ndarray, frames: int) -> np.ndarray:
    reps = -(-frames // len(ch))
    return np.ascontiguousarray(np.tile(ch, (reps, 1))[:frames])


CPU = {}  # name -> best CPU seconds of the last best() call, for the table


def best(fn, repeat: int, name: str | None = None) -> float:
    """Best wall time of ``repeat`` runs (the best CPU time goes to CPU[name])."""
    times, cpus = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    if name:
        CPU[name] = min(cpus)
    return min(times)


def write_bvh(path: Path, head: str, ch: np.ndarray) -> None:
    with open(path, "w") as fp:
        fp.write(head + f"MOTION\nFrames: {len(ch)}\nFrame Time: 0.0083333\n")
        np.savetxt(fp, ch, fmt="%.6f")


def bench_peer(head: str, ch: np.ndarray, skeleton, repeat: int):
    try:
        from bvh_converter.bvhplayer_skeleton import process_bvhfile, process_bvhkeyframe
    except ImportError:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "slice.bvh"
        write_bvh(path, head, ch)
        import contextlib
        import io

        with contextlib.redirect_stdout(io.StringIO()):
            skel = process_bvhfile(str(path))

        def run():
            for i in range(skel.frames):
                process_bvhkeyframe(skel.keyframes[i], skel.root, skel.dt * i)

        dt = best(run, repeat)
        # sanity: the peer's world positions against ours (it ignores a root OFFSET; CMU's is 0)
        from hal.kinematics import forward

        ours = forward(skeleton, np.loadtxt(path, skiprows=head.count("\n") + 3))
        names = skeleton.names
        diff = 0.0
        stack = [skel.root]
        while stack:
            j = stack.pop()
            stack.extend(j.children)
            if j.name in names and j.worldpos:
                theirs = np.array([j.worldpos[skel.dt * i][:3] for i in range(skel.frames)])
                diff = max(diff, float(np.abs(theirs - ours[:, names.index(j.name)]).max()))
        return dt, diff


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", default="20000,200000")
    ap.add_argument("--peer-frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import numba

    from hal.kinematics import forward, reference

    skel, cmu, head, how = load_cmu()
    n = len(skel)
    print(f"skeleton: {CMU.name}, {sum(1 for j in skel.joints if j.channels)} joints with channels, "
          f"{n} entries with End Sites, {skel.channel_count} channels; read by {how}")
    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads available, "
          f"{os.cpu_count()} CPUs\n")
    forward(skel, cmu[:10], threads=False)  # compile or load from the cache
    forward(skel, cmu[:10], threads=True)
    threads = numba.get_num_threads()
    for frames in (int(f) for f in args.frames.split(",")):
        ch = tile(cmu, frames)
        out = np.empty((frames, n, 3))
        rows = []
        numba.set_num_threads(1)
        rows.append(("numba, 1 thread (serial kernel)",
                     best(lambda: forward(skel, ch, out=out, threads=False), args.repeat, "serial")))
        numba.set_num_threads(threads)
        rows.append((f"numba, {threads} threads (parallel kernel)",
                     best(lambda: forward(skel, ch, out=out, threads=True), args.repeat)))
        ref_frames = min(frames, 20000)
        ref = best(lambda: reference.forward(skel, ch[:ref_frames]), 1) * frames / ref_frames
        rows.append((f"numpy reference (timed on {ref_frames} frames, scaled)", ref))
        peer = bench_peer(head, ch[:args.peer_frames], skel, 1) if frames == 20000 else None
        if peer is not None:
            rows.append((f"bvh-converter (timed on {args.peer_frames} frames, scaled; "
                         f"max |diff| vs ours {peer[1]:.1e})", peer[0] * frames / args.peer_frames))
        assert np.allclose(forward(skel, ch[:2000]), reference.forward(skel, ch[:2000]),
                           rtol=1e-9, atol=1e-9)
        print(f"{frames} frames x {n} joints = {frames * n / 1e6:.2f} M joint transforms")
        for name, dt in rows:
            print(f"  {name:70s} {dt:9.4f} s  {frames * n / dt / 1e6:9.2f} M/s  "
                  f"x{ref / dt:8.1f} vs numpy")
        if peer is not None:
            scaled = peer[0] * frames / args.peer_frames
            print(f"  numba 1 thread vs bvh-converter: x{scaled / rows[0][1]:.0f}; "
                  f"{threads} threads vs bvh-converter: x{scaled / rows[1][1]:.0f}")
        cpu = CPU["serial"]
        print(f"  (1 thread by CPU time, which a loaded machine disturbs less: {cpu:.4f} s, "
              f"{frames * n / cpu / 1e6:.2f} M/s; load average {os.getloadavg()[0]:.2f})")
        print()

    try:
        from formats import bvh
    except ImportError:
        print("parse + world positions: formats.bvh not available on this branch, not timed")
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cmu_20000.bvh"
        write_bvh(path, head, tile(cmu, 20000))
        parse = best(lambda: bvh.read(path), args.repeat)
        both = best(lambda: forward(*(lambda m: (m.skeleton, m.channels))(bvh.read(path))), args.repeat)
        print(f"parse 20,000-frame file: {parse:.3f} s; parse + world positions: {both:.3f} s "
              f"(target <= 0.25 s)")


if __name__ == "__main__":
    main()
