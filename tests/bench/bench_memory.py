"""Peak memory (RSS) of ``convert`` and ``render`` against the length of the take.

    python tests/bench/bench_memory.py [--frames 10000,1000000] [--render-frames 10000,100000]
                                       [--folder DIR] [--keep] [--steps info,render]

Generates BVH takes shaped like the CMU library's (``tests.support.takes``: 31 joints
and 7 End Sites, 96 channels, 120 Hz; a 10,000-frame motion repeated, written with
``formats.bvh.Writer`` a chunk at a time), and for each length runs, as real processes:

- ``convert take.bvh take.trc --from-units cm`` (BVH → TRC), ``→ .aoa``, ``→ .c3d``;
- ``convert take.c3d take-from-c3d.trc`` (C3D → TRC, the C3D made by the step before);
- ``convert take.trc take-from-trc.c3d`` (TRC → C3D) and ``convert take.aoa take-from-aoa.trc``
  (AOA → TRC), on the TRC and AOA made by the steps before;
- ``capture --device aoa:take.aoa -o take.ndjson`` (the AOA file device);
- ``info take.bvh`` and ``info take.trc`` (the summary of a file, read a block at a time);
- ``convert take.c3d take-ik.bvh --hierarchy take.bvh`` and the same from ``take.aoa``
  (C3D → BVH, AOA → BVH: inverse kinematics of the markers forward kinematics made,
  against the take's own hierarchy: a first pass over the markers, then the solve a
  chunk at a time), and ``convert take.bvh take-xyz.bvh --rotation-order XYZ --fps 100``
  (angles re-expressed and resampled a chunk at a time);
- ``render take.bvh -o take.mp4 --size 32x18 --fps 2 -q`` (a tiny picture and two
  frames a second, so that the reading, framing and kinematics of every frame are what
  is measured, not the drawing of a million pictures), for ``--render-frames``.

Each figure is the child's peak resident set (``ru_maxrss`` of a wrapper that runs only
it). Prints MB and the ratio of every length to the first: the baseline, measured in the
same run. The machine is shared: times are noisy and not the point; peak RSS is steady.
Not collected by pytest (no test_ prefix). A 1,000,000-frame take is ~0.9 GB of BVH and
its outputs more: the folder needs a few GB free.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import common  # noqa: F401 - the checkout on sys.path

from tests.support.cli import checkout_env, mocapctl_argv

_PEAK = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
         "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")


def make_bvh(path: str, frames: int, block: int = 10_000) -> None:
    from formats import bvh
    from tests.support.takes import cmu_like_motion

    motion = cmu_like_motion(min(block, frames))
    with open(path, "wb") as fp:
        w = bvh.Writer(fp, motion, frames, precision=6, name=path)
        done = 0
        while done < frames:
            n = min(len(motion.channels), frames - done)
            w.write(motion if n == len(motion.channels) else
                    type(motion)(motion.skeleton, motion.channels[:n], motion.frame_time))
            done += n
        w.finish()


def peak_mb(*args: str) -> tuple[float, float]:
    """(peak RSS in MB, seconds) of ``mocapctl ARGS``; raises if it fails."""
    t = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _PEAK, *mocapctl_argv(*args)], capture_output=True,
                          env=checkout_env())
    if done.returncode != 0:
        raise SystemExit(f"mocapctl {' '.join(args)} failed: {done.stderr.decode(errors='replace')[-500:]}")
    return int(done.stdout.split()[-1]) / 1024.0, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", default="10000,1000000", help="take lengths for convert, comma-separated")
    ap.add_argument("--render-frames", default="10000,1000000", help="take lengths for render")
    ap.add_argument("--folder", help="where the takes go (default: a temporary folder)")
    ap.add_argument("--keep", action="store_true", help="keep the generated files")
    ap.add_argument("--steps", help="only the steps whose names contain one of these words, comma-separated "
                                    "(e.g. info,render; the BVH conversions, which make the others' inputs, "
                                    "always run)")
    args = ap.parse_args()
    lengths = [int(x) for x in args.frames.split(",") if x]
    render_lengths = [int(x) for x in args.render_frames.split(",") if x]
    folder = args.folder or tempfile.mkdtemp(prefix="mocapctl-bench-memory-")
    os.makedirs(folder, exist_ok=True)
    rows: dict[str, dict[int, tuple[float, float]]] = {}
    try:
        for n in sorted(set(lengths) | set(render_lengths)):
            src = os.path.join(folder, f"take{n}.bvh")
            t = time.perf_counter()
            make_bvh(src, n)
            print(f"{n:>9} frames: {os.path.getsize(src) / 1e6:.0f} MB of BVH "
                  f"({time.perf_counter() - t:.0f} s to make)", flush=True)
            out = os.path.join(folder, f"take{n}")
            steps = []
            if n in lengths:
                steps += [("convert BVH -> TRC", ("convert", src, out + ".trc", "--from-units", "cm")),
                          ("convert BVH -> AOA", ("convert", src, out + ".aoa", "--from-units", "cm")),
                          ("convert BVH -> C3D", ("convert", src, out + ".c3d", "--from-units", "cm")),
                          ("convert C3D -> TRC", ("convert", out + ".c3d", out + "-from-c3d.trc")),
                          ("convert TRC -> C3D", ("convert", out + ".trc", out + "-from-trc.c3d")),
                          ("convert AOA -> TRC", ("convert", out + ".aoa", out + "-from-aoa.trc", "--from-units", "cm")),
                          ("capture --device aoa:", ("capture", "--device", f"aoa:{out}.aoa", "-o",
                                                     out + ".ndjson")),
                          ("info BVH", ("info", src)),
                          ("info TRC", ("info", out + ".trc")),
                          ("convert C3D -> BVH (IK)", ("convert", out + ".c3d", out + "-ik.bvh",
                                                      "--hierarchy", src)),
                          ("convert AOA -> BVH (IK)", ("convert", out + ".aoa", out + "-ik.bvh",
                                                      "--hierarchy", src)),
                          ("convert --rotation-order --fps", ("convert", src, out + "-xyz.bvh",
                                                             "--rotation-order", "XYZ", "--fps", "100"))]
            if n in render_lengths:
                steps.append(("render (32x18, 2 fps)", ("render", src, "-o", out + ".mp4", "--size", "32x18",
                                                        "--fps", "2", "-q")))
            for name, argv in steps:
                if args.steps and not any(w.lower() in name.lower() for w in args.steps.split(",")):
                    if not name.startswith("convert BVH"):  # those make the inputs of the others
                        continue
                mb, secs = peak_mb(*argv, *(() if argv[0] == "info" else ("--force",)))
                rows.setdefault(name, {})[n] = (mb, secs)
                print(f"    {name:<32} {mb:8.0f} MB peak  ({secs:.0f} s)", flush=True)
            for ext in (".trc", ".aoa", "-from-c3d.trc", "-from-trc.c3d", "-from-aoa.trc", ".ndjson", "-ik.bvh",
                        "-xyz.bvh", ".mp4"):
                if not args.keep and os.path.exists(out + ext):
                    os.unlink(out + ext)
            if not args.keep:
                for leftover in (src, out + ".c3d"):
                    if os.path.exists(leftover):
                        os.unlink(leftover)
        print("\npeak RSS, MB (ratio to the shortest take)")
        for name, by_n in rows.items():
            base_n = min(by_n)
            base = by_n[base_n][0]
            cells = "  ".join(f"{n:>9}: {mb:6.0f} ({mb / base:.2f}x)" for n, (mb, _) in sorted(by_n.items()))
            print(f"  {name:<32} {cells}")
    finally:
        if not args.keep and not args.folder:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
