"""How fast ``mocapctl render`` draws and encodes, against baselines measured in the same run.

    python tests/bench/bench_render.py [--frames 300] [--repeat 3] [--sizes 640x360,1280x720]

The clip: the first ``--frames`` frames of the corpus file
cmu_01_01_cgspeed_mb.bvh (31 joints, 120 Hz), forward kinematics done once
before timing. For each size, single process, best of ``--repeat``:

- raster: ``Renderer.render`` alone into a reused buffer (ssaa 1 and 2);
- end to end: the take -> frames -> background encoder thread -> ffmpeg
  (libx264, yuv420p, our preset) -> a finished .mp4, exactly what the
  command runs after opening its input (``takes.from_take`` over the file's
  take, forward kinematics included, then ``job.render_frames``);
- the encoding floor: the same writer fed the same number of constant frames
  (nothing drawn), with our x264 settings and with imageio-ffmpeg's defaults;
- matplotlib 3D, the way Python users do it: one ``Axes3D``, one line per
  bone updated in place with ``set_data_3d``, Agg canvas drawn and its RGBA
  buffer sent to the same encoder; and the variant that clears and re-plots
  every frame.

Prints frames per second and ratios: end to end / matplotlib (target >= 15)
and end to end / encoding floor (target >= 0.6). Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np
from common import best  # (puts the checkout on sys.path)
from tests.support.paths import CORPUS

CLIP = CORPUS / "cmu_01_01_cgspeed_mb.bvh"


def load(frames: int):
    from formats import bvh

    motion = bvh.read(str(CLIP))
    motion.channels = motion.channels[:frames]
    return motion, take_of(motion)


def take_of(motion):
    """The points render draws of ``motion`` the way the command makes them of a file held
    whole: its arrays, a chunk at a time, FK included."""
    from mocapctl.raster import takes

    return takes.from_take(motion, str(CLIP))


def bench_raster(take, width, height, ssaa, repeat):
    from mocapctl.raster import job

    opts = job.Options(width=width, height=height, ssaa=ssaa)
    r = job.renderer_for(take, opts)
    out = np.empty((height, width, 3), np.uint8)
    r.render(take.head[0], out)  # compile / load the cache before timing

    cpu = []

    def run():
        c = time.process_time()
        for p in take.head:
            r.render(p, out)
        cpu.append((time.process_time() - c) * 1000 / len(take.head))

    return len(take.head) / best(run, repeat), min(cpu)


def bench_end_to_end(motion, width, height, ssaa, repeat, folder):
    from mocapctl.raster import job, writers

    path = os.path.join(folder, f"e2e_{width}.mp4")
    n = [0]

    def run():
        take = take_of(motion)  # FK included: the command does it too
        opts = job.Options(width=width, height=height, ssaa=ssaa)
        fps = take.frame_rate
        renderer = job.renderer_for(take, opts)
        writer = writers.VideoWriter(path, fps, "mp4", size=(width, height))
        with writers.EncoderThread(writer, (height, width, 3)) as sink:
            n[0] = job.render_frames(take, renderer, opts, sink, fps)

    run()  # warm up
    return n[0] / best(run, repeat)


def bench_floor(frames, width, height, repeat, folder, fps, ours: bool):
    from mocapctl.raster import writers

    path = os.path.join(folder, f"floor_{width}.mp4")
    frame = np.full((height, width, 3), 200, np.uint8)

    def run():
        if ours:
            w = writers.VideoWriter(path, fps, "mp4", size=(width, height))
        else:  # imageio-ffmpeg's defaults (preset medium, quality 5 -> crf 25)
            import imageio.v3 as iio

            f = iio.imopen(path, "w", plugin="FFMPEG", legacy_mode=True)
            lw = f.legacy_get_writer(fps=fps, codec="libx264", pixelformat="yuv420p",
                                     macro_block_size=2, ffmpeg_log_level="error")

            class W:
                append = staticmethod(lw.append_data)

                @staticmethod
                def close():
                    lw.close()
                    f.close()
            w = W()
        for _ in range(frames):
            w.append(frame)
        w.close()

    return frames / best(run, repeat)


def bench_matplotlib(motion, positions, width, height, repeat, folder, fps, redraw: bool):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mocapctl.raster import writers

    sk = motion.skeleton
    bones = [(j, p) for j, p in enumerate(sk.parents) if p >= 0]
    lo = np.nanmin(positions, axis=(0, 1))
    hi = np.nanmax(positions, axis=(0, 1))
    path = os.path.join(folder, f"mpl_{width}.mp4")
    n = len(positions)

    def run():
        fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
        ax = fig.add_subplot(projection="3d")

        def setup():
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[2], hi[2])
            ax.set_zlim(lo[1], hi[1])

        setup()
        # BVH is Y-up; matplotlib's 3D axes are Z-up: plot (x, z, y)
        lines = [ax.plot([], [], [], lw=2)[0] for _ in bones]
        w = writers.VideoWriter(path, fps, "mp4", size=(width, height))
        for f in range(n):
            p = positions[f]
            if redraw:
                ax.cla()
                setup()
                for j, q in bones:
                    ax.plot([p[q, 0], p[j, 0]], [p[q, 2], p[j, 2]], [p[q, 1], p[j, 1]], lw=2)
            else:
                for line, (j, q) in zip(lines, bones):
                    line.set_data_3d([p[q, 0], p[j, 0]], [p[q, 2], p[j, 2]], [p[q, 1], p[j, 1]])
            fig.canvas.draw()
            rgba = np.asarray(fig.canvas.buffer_rgba())
            w.append(np.ascontiguousarray(rgba[..., :3]))
        w.close()
        plt.close(fig)

    return n / best(run, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="640x360,1280x720")
    ap.add_argument("--no-matplotlib", action="store_true")
    args = ap.parse_args()
    if not CLIP.is_file():
        sys.exit(f"bench_render: {CLIP} not found (set MOCAPCTL_CORPUS)")
    motion, take = load(args.frames)
    fps = take.frame_rate
    print(f"clip: {CLIP.name}, {len(take.head)} frames, {len(motion.skeleton.roots)} root, "
          f"{take.count} points (joints + End Sites), {fps:.0f} Hz; best of {args.repeat}, the "
          f"measurements interleaved; cpus: {os.cpu_count()}; load avg before: {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as folder:
        for size in args.sizes.split(","):
            w, h = (int(v) for v in size.split("x"))
            runs: dict[str, list[float]] = {}
            cpu_ms: list[float] = []
            for _ in range(args.repeat):  # one of each per round, so each sees the same machine load
                fps1, cpu1 = bench_raster(take, w, h, 1, 1)
                runs.setdefault("r1", []).append(fps1)
                cpu_ms.append(cpu1)
                runs.setdefault("r2", []).append(bench_raster(take, w, h, 2, 1)[0])
                runs.setdefault("floor", []).append(bench_floor(args.frames, w, h, 1, folder, fps, ours=True))
                runs.setdefault("e1", []).append(bench_end_to_end(motion, w, h, 1, 1, folder))
                runs.setdefault("e2", []).append(bench_end_to_end(motion, w, h, 2, 1, folder))
                runs.setdefault("floor_d", []).append(
                    bench_floor(args.frames, w, h, 1, folder, fps, ours=False))
            b = {k: max(v) for k, v in runs.items()}
            print(f"\n{w}x{h}")
            print(f"  raster alone, ssaa 1            {b['r1']:8.1f} fps   ({min(cpu_ms):.2f} ms CPU per frame,"
                  " FK not included)")
            print(f"  raster alone, ssaa 2            {b['r2']:8.1f} fps")
            print(f"  end to end mp4, ssaa 1          {b['e1']:8.1f} fps   (FK + draw + encode, file closed)")
            print(f"  end to end mp4, ssaa 2          {b['e2']:8.1f} fps")
            print(f"  encoding floor (our x264 opts)  {b['floor']:8.1f} fps   (constant frames, same writer)")
            print(f"  encoding floor (imageio dflt)   {b['floor_d']:8.1f} fps   (preset medium, crf 25)")
            if not args.no_matplotlib:
                m_fast = bench_matplotlib(motion, take.head, w, h, 1, folder, fps, redraw=False)
                m_slow = bench_matplotlib(motion, take.head[:60], w, h, 1, folder, fps, redraw=True)
                print(f"  matplotlib 3D, lines in place   {m_fast:8.1f} fps")
                print(f"  matplotlib 3D, redraw per frame {m_slow:8.1f} fps   (first 60 frames)")
                print(f"  ratio end to end / matplotlib   {b['e1'] / m_fast:8.1f}x  (ssaa 2: {b['e2'] / m_fast:.1f}x)"
                      "   target >= 15")
            print(f"  ratio end to end / floor        {b['e1'] / b['floor']:8.2f}x  "
                  f"(ssaa 2: {b['e2'] / b['floor']:.2f}x; vs imageio defaults {b['e1'] / b['floor_d']:.2f}x)"
                  "   target >= 0.6")
    print(f"\nload avg after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
