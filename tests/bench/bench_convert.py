"""How fast inverse kinematics and ``mocapctl convert`` run, against baselines measured in the same run.

    python tests/bench/bench_convert.py [--frames 20000] [--repeat 3]

Uses the corpus file cmu_01_01_cgspeed_mb.bvh (31 joints + 7 End Sites, 96
channels), its frames tiled to ``--frames``. Times, best of ``--repeat``:

- ``hal.ik.solve`` on the FK markers of every joint (the work of AOA → BVH),
  with and without the residual check (one forward kinematics of the result);
- forward kinematics (``hal.kinematics.forward`` when it exists, else the
  numpy reference) — the BVH → AOA direction;
- baselines: parsing the same frames as an optical stream with our codec
  (``StreamReader`` + ``positions_array``) and with bare ``orjson.loads`` on
  each line (no checks at all): the per-stage target is the stream parse;
- a peer for the Kabsch step: scipy's ``Rotation.align_vectors``, one frame
  per call (it is not vectorised), on a slice;
- end-to-end pipelines as real processes: ``convert cmu.bvh - | convert -
  out.aoa`` and, when the ``capture`` and ``fk`` commands exist,
  ``capture --device bvh:... | fk | convert - out.aoa``.

Prints frames/s and ratios. Not collected by pytest (no test_ prefix).
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import time

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import CORPUS, ROOT
import numpy as np



CPU = {}  # name -> best CPU seconds of this process, for in-process rows


def best(fn, repeat, name=None):
    """Best wall-clock seconds of ``repeat`` runs (and the best CPU seconds, kept under ``name``)."""
    times, cpu = [], []
    out = None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    if name:
        CPU[name] = min(cpu)
    return min(times), out


def fk_function():
    import hal.kinematics as kin

    fast = getattr(kin, "forward", None)
    if fast is not None:
        return fast, "hal.kinematics.forward"
    from hal.kinematics.reference import forward

    return forward, "hal.kinematics.reference.forward"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--peer-frames", type=int, default=2000)
    args = ap.parse_args()

    from formats import bvh
    from formats.model import Motion
    from formats.rotations import kabsch
    from hal import ik
    from hal.kinematics.reference import forward as reference_forward
    from formats import stream
    from formats.stream import StreamReader, positions_array
    from mocapctl.convert.transform import fk_markers

    import orjson

    src = CORPUS / "cmu_01_01_cgspeed_mb.bvh"
    motion = bvh.read(str(src))
    reps = -(-args.frames // motion.frame_count)
    channels = np.concatenate([motion.channels] * reps)[:args.frames]
    motion = Motion(motion.skeleton, channels, motion.frame_time)
    skel = motion.skeleton
    frames = args.frames
    print(f"{src.name}: {len(skel)} joints ({sum(not j.end_site for j in skel.joints)} without End Sites), "
          f"{skel.channel_count} channels, tiled to {frames} frames")

    fk, fk_name = fk_function()
    fk(skel, channels[:10])  # compile or load a cached kernel
    rows = []

    t_fk, markers = best(lambda: fk(skel, channels), args.repeat, f"FK {fk_name}")
    rows.append((f"FK {fk_name}", frames / t_fk))
    if fk is not reference_forward:
        t_ref, _ = best(lambda: reference_forward(skel, channels), args.repeat,
                        "FK hal.kinematics.reference.forward")
        rows.append(("FK hal.kinematics.reference.forward", frames / t_ref))

    t_ik, result = best(lambda: ik.solve(skel, markers), args.repeat, "IK hal.ik.solve (with residual check)")
    rows.append(("IK hal.ik.solve (with residual check)", frames / t_ik))
    t_ik0, _ = best(lambda: ik.solve(skel, markers, check=False), args.repeat, "IK hal.ik.solve (check=False)")
    rows.append(("IK hal.ik.solve (check=False)", frames / t_ik0))
    err = np.abs(reference_forward(result.skeleton, result.channels) - markers).max()
    print(f"IK round trip: max marker error {err:.2e} ({err / ik.rest_height(skel):.1e} of the height)")

    # baselines: parse the optical stream of the same frames
    buf = io.BytesIO()
    stream.write(fk_markers(motion), buf)
    data = buf.getvalue()
    print(f"optical stream: {len(data) / 1e6:.1f} MB")

    def parse_ours():
        reader = StreamReader(io.BytesIO(data), "bench")
        return np.concatenate([positions_array(b, len(skel)) for b in reader.chunks(4096)])

    def parse_orjson():
        for line in io.BytesIO(data):
            orjson.loads(line)

    def parse_convert():  # what convert's File.read() of a stream does
        return stream.read(io.BytesIO(data), "bench").positions

    t_conv, _ = best(parse_convert, args.repeat, "stream parse, formats.stream.read (cyclic GC off)")
    t_ours, _ = best(parse_ours, args.repeat, "baseline: stream parse, StreamReader + positions_array")
    t_orjson, _ = best(parse_orjson, args.repeat, "baseline: stream parse, bare orjson.loads per line")
    rows.append(("stream parse, formats.stream.read (cyclic GC off)", frames / t_conv))
    rows.append(("baseline: stream parse, StreamReader + positions_array", frames / t_ours))
    rows.append(("baseline: stream parse, bare orjson.loads per line", frames / t_orjson))

    # peer for the Kabsch step: scipy, one frame per call
    try:
        from scipy.spatial.transform import Rotation
    except ImportError:
        Rotation = None
    if Rotation is not None:
        n = min(args.peer_frames, frames)
        rng = np.random.default_rng(0)
        a = rng.normal(size=(3, 3))
        truth = Rotation.random(n, random_state=1).as_matrix()
        b = np.einsum("fij,kj->fki", truth, a)
        t_ours_k, _ = best(lambda: kabsch(a, b), args.repeat)
        t_scipy, _ = best(lambda: [Rotation.align_vectors(b[f], a) for f in range(n)], 1)
        rows.append(("Kabsch, 3 vectors: formats.rotations.kabsch (vectorised)", n / t_ours_k))
        rows.append(("Kabsch, 3 vectors: scipy Rotation.align_vectors per frame", n / t_scipy))

    # end-to-end pipelines, real processes
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    mocapctl = f'"{sys.executable}" -m mocapctl'
    from mocapctl.commands import BUILTIN

    with tempfile.TemporaryDirectory() as tmp:
        big = os.path.join(tmp, "cmu.bvh")
        bvh.write(motion, big)
        pipes = [("convert cmu.bvh - | convert - out.aoa",
                  f"{mocapctl} convert {big} - | {mocapctl} convert - {tmp}/out.aoa --force"),
                 ("convert cmu.bvh out.aoa (one process)", f"{mocapctl} convert {big} {tmp}/one.aoa --force"),
                 ("convert out.aoa back.bvh --hierarchy cmu.bvh (IK)",
                  f"{mocapctl} convert {tmp}/one.aoa {tmp}/back.bvh --hierarchy {big} --force")]
        if "capture" in BUILTIN and "fk" in BUILTIN:
            pipes.insert(0, ("capture | fk | convert - out.aoa",
                             f"{mocapctl} capture --device bvh:{big} | {mocapctl} fk | "
                             f"{mocapctl} convert - {tmp}/cap.aoa --force"))
        else:
            print("capture/fk commands not on this branch: that pipeline is not measured")
        tiny = os.path.join(tmp, "tiny.bvh")
        bvh.write(Motion(skel, channels[:1], motion.frame_time), tiny)
        t0, _ = best(lambda: subprocess.run(["bash", "-c", f"{mocapctl} convert {tiny} {tmp}/tiny.aoa --force"],
                                             check=True, env=env), 1)
        print(f"fixed cost of one process (convert of a 1-frame BVH): {t0:.2f} s")
        for name, cmd in pipes:
            def run():
                subprocess.run(["bash", "-o", "pipefail", "-c", cmd], check=True, env=env,
                               stderr=subprocess.DEVNULL)
            t, _ = best(run, 1)
            rows.append((f"pipeline: {name}", frames / t))
            if t > t0:  # stages start in parallel: one start-up is the pipeline's fixed cost
                rows.append((f"  same, less one process start-up ({t0:.1f} s)", frames / (t - t0)))

    base = frames / t_orjson
    base_cpu = frames / CPU["baseline: stream parse, bare orjson.loads per line"]
    width = max(len(r[0]) for r in rows)
    print(f"\n{'':{width}}  {'frames/s':>10}  {'ratio':>7}  {'CPU f/s':>10}  {'ratio':>7}")
    print(f"{'':{width}}  {'(wall)':>10}  {'':>7}  {'(this proc)':>10}")
    for name, fps in rows:
        cpu = CPU.get(name)
        extra = f"  {frames / cpu:10.0f}  {frames / cpu / base_cpu:6.2f}x" if cpu else ""
        print(f"{name:{width}}  {fps:10.0f}  {fps / base:6.2f}x{extra}")
    print("ratios are against the bare orjson parse of the same frames (wall and CPU respectively)")


if __name__ == "__main__":
    main()
