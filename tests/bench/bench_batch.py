"""``mocapctl batch`` against a shell loop of single commands, in the same run.

    python tests/bench/bench_batch.py [--takes 200] [--frames 2700] [--render-takes 50]
                                      [--render-frames 300] [--jobs 2] [--skip-render]

Generates CMU-sized takes (``tests/support/takes.py``: 31 joints and 7 End
Sites, 96 channels, 120 Hz; ``--frames`` frames, a different motion per
take), then for each job:

- convert: ``--takes`` BVH takes to TRC (``--from-units cm``);
- render: ``--render-takes`` takes of ``--render-frames`` frames to mp4;

once as a shell loop (``for f in in/*.bvh; do mocapctl convert "$f" ...;
done``, one process per take: the start-up a user pays today) and once as
``mocapctl batch ... --jobs N --quiet`` (a fresh batch: local Dask cluster
start included, the numba cache warm in both). The outputs of the two must
be byte-identical (checked). Printed: wall seconds, takes/s, the speed-up;
the mean seconds of a take inside its worker (from the manifest) and the
per-take overhead, i.e. what each way spends on a take beyond that work
(loop: wall / takes - work; batch: wall * jobs / takes - work); the peak
resident memory of each worker process and of the batch process (sampled
every 0.2 s with psutil). The machine is shared: timings are noisy, and
the loop competes with nothing of ours while it runs but with everyone
else's work. Goals (the issue): >= 8x for convert, >= 2x for render.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.cli import checkout_env
from tests.support.takes import cmu_like_bvh

MOCAPCTL = f"{shlex.quote(sys.executable)} -m mocapctl"


def _generate(folder: Path, n: int, frames: int) -> None:
    folder.mkdir(parents=True)
    for i in range(n):
        (folder / f"take{i:03d}.bvh").write_bytes(cmu_like_bvh(frames=frames, seed=i))


class PeakMemory:
    """Peak RSS of a process and of each of its descendants, sampled in a thread."""

    def __init__(self, pid: int):
        import psutil

        self.psutil = psutil
        self.root = psutil.Process(pid)
        self.peak: dict[int, int] = {}
        self.names: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                procs = [self.root] + self.root.children(recursive=True)
            except self.psutil.Error:
                return
            for p in procs:
                try:
                    rss = p.memory_info().rss
                    self.names.setdefault(p.pid, " ".join(p.cmdline()))
                except self.psutil.Error:
                    continue
                self.peak[p.pid] = max(self.peak.get(p.pid, 0), rss)
            self._stop.wait(0.2)

    def stop(self):
        self._stop.set()
        self._thread.join(5)

    def workers(self) -> list[int]:
        """Peak RSS of the Dask worker processes (multiprocessing's spawned children)."""
        return [rss for pid, rss in self.peak.items()
                if pid != self.root.pid and "spawn_main" in self.names.get(pid, "")]


def _shell_loop(inputs: Path, out: Path, command: str) -> float:
    out.mkdir()
    script = f'for f in {shlex.quote(str(inputs))}/*.bvh; do b=$(basename "$f" .bvh); {command}; done'
    t = time.perf_counter()
    subprocess.run(["bash", "-e", "-c", script], check=True, env=checkout_env(),
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def _batch(args: list[str]) -> tuple[float, PeakMemory]:
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "mocapctl", "batch", *args, "--quiet"], env=checkout_env())
    mem = PeakMemory(proc.pid)
    rc = proc.wait()
    wall = time.perf_counter() - t
    mem.stop()
    if rc != 0:
        raise SystemExit(f"batch exited {rc}")
    return wall, mem


def _same(a: Path, b: Path, ext: str) -> int:
    names = sorted(p.name for p in a.glob("*" + ext))
    if names != sorted(p.name for p in b.glob("*" + ext)):
        raise SystemExit(f"{a} and {b} hold different files")
    _, mismatch, errors = filecmp.cmpfiles(a, b, names, shallow=False)
    if mismatch or errors:
        raise SystemExit(f"outputs differ between the loop and batch: {mismatch + errors}")
    return len(names)


def _work(manifest: Path) -> float:
    """The median seconds of a take inside its worker (the first take of each process also
    pays that process's imports)."""
    return statistics.median(json.loads(line)["seconds"] for line in manifest.read_text().splitlines())


def job(name: str, root: Path, n: int, frames: int, jobs: int, ext: str, loop_cmd: str,
        batch_args: list[str]) -> dict:
    inputs = root / f"{name}-in"
    t = time.perf_counter()
    _generate(inputs, n, frames)
    print(f"\n{name}: {n} takes of {frames} frames generated in {time.perf_counter() - t:.1f} s", flush=True)
    loop_out, batch_out = root / f"{name}-loop", root / f"{name}-batch"
    loop = _shell_loop(inputs, loop_out, loop_cmd.format(out=shlex.quote(str(loop_out))))
    print(f"  shell loop   {loop:8.1f} s  {n / loop:7.2f} takes/s", flush=True)
    wall, mem = _batch([name, str(inputs / "*.bvh"),
                        "-o", str(batch_out / ("{stem}" + ext)), "--jobs", str(jobs), *batch_args])
    print(f"  batch -j{jobs}    {wall:8.1f} s  {n / wall:7.2f} takes/s   speed-up {loop / wall:.1f}x", flush=True)
    same = _same(loop_out, batch_out, ext)
    work = _work(batch_out / "mocapctl-batch.jsonl")
    workers = sorted(mem.workers())
    parent = mem.peak.get(mem.root.pid, 0)
    print(f"  outputs byte-identical: {same}/{n}")
    print(f"  work per take (median, in a worker) {work * 1000:.0f} ms; overhead per take: "
          f"loop {(loop / n - work) * 1000:.0f} ms, batch {(wall * jobs / n - work) * 1000:.0f} ms")
    print(f"  peak RSS: workers {', '.join(f'{w / 2**20:.0f}' for w in workers)} MiB; "
          f"batch process {parent / 2**20:.0f} MiB")
    return {"loop": loop, "batch": wall, "work": work, "workers": workers, "parent": parent}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--takes", type=int, default=200)
    ap.add_argument("--frames", type=int, default=2700)
    ap.add_argument("--render-takes", type=int, default=50)
    ap.add_argument("--render-frames", type=int, default=300)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--skip-convert", action="store_true")
    ap.add_argument("--skip-render", action="store_true")
    a = ap.parse_args()
    print(f"{os.cpu_count()} cores, load average {' '.join(f'{x:.1f}' for x in os.getloadavg())} at start")
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        root = Path(tmp)
        # warm the numba cache once, so that neither way pays a compile
        warm = root / "warm.bvh"
        warm.write_bytes(cmu_like_bvh(frames=30))
        env = checkout_env()
        subprocess.run([sys.executable, "-m", "mocapctl", "convert", str(warm), str(root / "w.trc"),
                        "--from-units", "cm"], check=True, env=env)
        subprocess.run([sys.executable, "-m", "mocapctl", "render", str(warm), "-o", str(root / "w.mp4"),
                        "--quiet"], check=True, env=env)
        results = {}
        if not a.skip_convert:
            results["convert"] = job("convert", root, a.takes, a.frames, a.jobs, ".trc",
                                     f'{MOCAPCTL} convert "$f" {{out}}/"$b".trc --from-units cm',
                                     ["--from-units", "cm"])
        if not a.skip_render:
            results["render"] = job("render", root, a.render_takes, a.render_frames, a.jobs, ".mp4",
                                    f'{MOCAPCTL} render "$f" -o {{out}}/"$b".mp4 --quiet', [])
    print(f"\nload average {' '.join(f'{x:.1f}' for x in os.getloadavg())} at the end "
          "(the machine is shared: timings are noisy)")
    for name, r in results.items():
        print(f"{name}: {r['loop'] / r['batch']:.1f}x")


if __name__ == "__main__":
    main()
