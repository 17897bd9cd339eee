"""``mocapctl fk`` as a pipeline stage: frames per second, against orjson parsing alone.

    python tests/bench/bench_fk_pipeline.py [--frames 20000] [--repeat 3]

Builds a stream of the CMU take (corpus cmu_01_01_cgspeed_mb.bvh, tiled to
``--frames``) and measures, in one run:

* baseline: ``orjson.loads`` of every line (what any stage must at least do),
  and ``orjson.loads`` + ``orjson.dumps`` of every line (a do-nothing filter);
* ``StreamReader`` iteration alone and reader + writer pass-through;
* the fk stage in-process (reader, kernel, writer: the ``ForwardKinematics`` filter
  under ``mocapctl.filters.driver.run``, what the command runs);
* ``mocapctl fk`` as a process (``< stream > /dev/null``; includes start-up);
* ``mocapctl capture --device bvh:FILE | mocapctl fk`` when ``capture`` exists.

Target: >= 20,000 frames/s per stage.
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import orjson  # noqa: E402

from bench_fk import CMU, load_cmu, tile, write_bvh  # noqa: E402


def _cpu() -> float:
    """CPU seconds of this process and its finished children (a loaded machine
    stretches wall time; CPU time much less)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def best(fn, repeat):
    """(best wall seconds, best CPU seconds) of ``repeat`` runs."""
    walls, cpus = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), _cpu()
        fn()
        walls.append(time.perf_counter() - t)
        cpus.append(_cpu() - c)
    return min(walls), min(cpus)


def make_stream(skel, ch, frame_rate=120.0) -> bytes:
    from formats.stream import Header, StreamWriter

    buf = io.BytesIO()
    w = StreamWriter(buf, Header(kind="mechanical", frame_rate=frame_rate, source=f"bvh:{CMU.name}",
                                 frame_count=len(ch), units=None, skeleton=skel))
    for i, row in enumerate(ch):
        w.write({"time": i / frame_rate, "channels": row.tolist()})
    w.end()
    return buf.getvalue()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from formats.stream import StreamReader, StreamWriter
    from mocapctl.filters.driver import run
    from mocapctl.filters.fk import ForwardKinematics

    skel, cmu, head, how = load_cmu()
    ch = tile(cmu, args.frames)
    data = make_stream(skel, ch)
    lines = data.splitlines(keepends=True)
    frames = args.frames
    print(f"stream: {frames} frames of {CMU.name} ({len(skel)} joints, {skel.channel_count} channels), "
          f"{len(data) / 1e6:.1f} MB; load average {os.getloadavg()[0]:.2f}\n")

    rows = []
    def parse_all():
        for x in lines:
            orjson.loads(x)

    def parse_dump_all():
        for x in lines:
            orjson.dumps(orjson.loads(x))

    def read_all():
        for _ in StreamReader(io.BytesIO(data)):
            pass

    rows.append(("baseline: orjson.loads per line", best(parse_all, args.repeat)))
    base = rows[0][1][1]
    rows.append(("baseline: orjson.loads + orjson.dumps per line (do-nothing filter)",
                 best(parse_dump_all, args.repeat)))
    rows.append(("StreamReader iteration", best(read_all, args.repeat)))

    def passthrough():
        r = StreamReader(io.BytesIO(data))
        w = StreamWriter(io.BytesIO(), r.header)
        for f in r:
            w.write(f)
        w.end()

    rows.append(("StreamReader + StreamWriter pass-through", best(passthrough, args.repeat)))

    def fk_stage():
        out = io.BytesIO()
        reader = StreamReader(io.BytesIO(data))
        run(ForwardKinematics(reader.header), reader, out)
        return out

    fk_stage()  # load the kernel
    rows.append(("fk stage in-process (reader + kernel + writer)", best(fk_stage, args.repeat)))
    check = StreamReader(io.BytesIO(fk_stage().getvalue()))
    got = np.array([f["positions"] for f in check][:100])
    from hal.kinematics import reference

    assert np.allclose(got, reference.forward(skel, ch[:100]), rtol=1e-9, atol=1e-9)

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    steady = []  # (name, seconds per frame once started): long run minus a 1-frame run
    with tempfile.TemporaryDirectory() as tmp:
        stream = Path(tmp) / "walk.jsonl"
        stream.write_bytes(data)
        one = Path(tmp) / "one.jsonl"
        one.write_bytes(make_stream(skel, ch[:1]))

        def process(path):
            return lambda: subprocess.run([sys.executable, "-m", "mocapctl", "fk", str(path)],
                                          stdout=subprocess.DEVNULL, check=True, env=env)

        rows.append(("mocapctl fk FILE > /dev/null (a process, start-up included)",
                     best(process(stream), args.repeat)))
        start = best(process(one), args.repeat)
        rows.append(("mocapctl fk on a 1-frame FILE (start-up alone)", start))
        steady.append(("mocapctl fk", rows[-2][1], start))
        has_capture = subprocess.run([sys.executable, "-m", "mocapctl", "capture", "--help"],
                                     capture_output=True, env=env).returncode == 0
        if has_capture:
            bvh = Path(tmp) / "walk.bvh"
            write_bvh(bvh, head, ch)

            def pipeline(limit=""):
                pipe = (f"'{sys.executable}' -m mocapctl capture --device 'bvh:{bvh}' {limit} | "
                        f"'{sys.executable}' -m mocapctl fk > /dev/null")
                return lambda: subprocess.run(["bash", "-o", "pipefail", "-c", pipe], check=True, env=env)

            rows.append(("mocapctl capture --device bvh:FILE | mocapctl fk (two processes)",
                         best(pipeline(), args.repeat)))
            start = best(pipeline("--frames 1"), args.repeat)
            rows.append(("the same with capture --frames 1 (start-up and parse alone)", start))
            steady.append(("capture | fk", rows[-2][1], start))
        else:
            print("(mocapctl capture is not on this branch: the capture | fk pipeline is not timed)\n")

    print(f"  {'':72s} {'wall':>7s}   {'frames/s':>9s}   {'CPU':>7s}   {'frames/s':>9s}   CPU ratio")
    for name, (wall, cpu) in rows:
        print(f"  {name:72s} {wall:7.3f} s {frames / wall:9.0f}   {cpu:7.3f} s {frames / cpu:9.0f}   "
              f"x{cpu / base:5.2f} of orjson.loads")
    print("\n(CPU of a pipeline is the sum over its processes; wall is what a user waits)")
    print("\nonce started (the long run minus the 1-frame run, same pipeline):")
    for name, (wall, cpu), (wall1, cpu1) in steady:
        print(f"  {name:20s} {frames / max(wall - wall1, 1e-9):9.0f} frames/s wall, "
              f"{frames / max(cpu - cpu1, 1e-9):9.0f} frames/s of CPU (target >= 20,000 per stage)")


if __name__ == "__main__":
    main()
