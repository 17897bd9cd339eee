"""Start-up cost of ``mocapctl fk`` on a short stream, with a warm numba cache.

    python tests/bench/bench_fk_startup.py [--frames 100] [--runs 7]

Baselines in the same run: ``python -c pass``, ``import numpy``, ``import
numba``, and a trivial cached ``numba.njit`` function called once (what any
numba kernel costs before it runs). Each also without scipy: numba's first
call probes for BLAS by importing scipy.linalg when scipy is installed
(``numba/np/arraymath.py: _check_blas``), about 0.2 s; scipy is only a test
dependency of mocapctl, so an installed mocapctl normally runs without it.
Target: <= 0.7 s wall for the 100-frame stream. Medians of ``--runs``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

NO_SCIPY = "import sys; sys.modules['scipy'] = None\n"  # as if scipy were not installed


def timed(argv, env, runs, stdin_path=None):
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        with open(stdin_path or os.devnull, "rb") as fin:
            subprocess.run(argv, stdin=fin, stdout=subprocess.DEVNULL, check=True, env=env)
        walls.append(time.perf_counter() - t)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()

    from bench_fk import load_cmu, tile
    from bench_fk_pipeline import make_stream

    skel, cmu, _, _ = load_cmu()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        stream = Path(tmp) / "short.jsonl"
        stream.write_bytes(make_stream(skel, tile(cmu, args.frames)))
        trivial = Path(tmp) / "trivial_kernel.py"
        trivial.write_text(textwrap.dedent("""
            import numba
            @numba.njit(cache=True)
            def f(a):
                return a.sum()
        """))
        call_trivial = f"import sys; sys.path.insert(0, {tmp!r}); import numpy, trivial_kernel; trivial_kernel.f(numpy.zeros(3))"
        fk = "import sys; from mocapctl.cli import main; sys.argv = ['mocapctl', 'fk']; main()"
        cases = [
            ("python -c pass", [py, "-c", "pass"]),
            ("import numpy", [py, "-c", "import numpy"]),
            ("import numba", [py, "-c", "import numba"]),
            ("trivial cached njit, first call", [py, "-c", call_trivial]),
            ("trivial cached njit, first call, no scipy", [py, "-c", NO_SCIPY + call_trivial]),
            (f"mocapctl fk, {args.frames} frames", [py, "-m", "mocapctl", "fk"]),
            (f"mocapctl fk, {args.frames} frames, no scipy", [py, "-c", NO_SCIPY + fk]),
        ]
        timed(cases[-2][1], env, 1, stream)  # warm the numba cache
        print(f"medians of {args.runs} runs; load average {os.getloadavg()[0]:.2f}\n")
        print(f"  {'':45s} {'wall':>8s} {'CPU':>8s}")
        for name, argv in cases:
            wall, cpu = timed(argv, env, args.runs, stream)
            print(f"  {name:45s} {wall:7.3f}s {cpu:7.3f}s")
    print("\ntarget: mocapctl fk on 100 frames <= 0.7 s wall")


if __name__ == "__main__":
    main()
