"""How many times ``info``, ``convert`` and ``render`` read their input: bytes read ÷ its size.

    python tests/bench/bench_reads.py [--keep DIR]

Runs each command as a real process under ``strace -f -y -e trace=read,pread64,readv,preadv``
(``-y`` names the file behind every descriptor) and adds up what the reads of the
input's own file returned; an input of two files (ASF and AMC) counts both. 1.00 is
one read of the whole input; a header read twice shows as a little over 1.

The inputs are ``data/walk.bvh``, ``data/walk.aoa`` and files this script writes
from them with ``mocapctl convert`` (in a temporary folder, or ``--keep DIR``):
a C3D, TRC, CSV and glTF of the walk, and a small ASF/AMC pair
(``tests.support.samples``). The checkout that runs is the one on PYTHONPATH
(old code: ``PYTHONPATH=/tmp/old-readonce python tests/bench/bench_reads.py``);
the inputs are written by the same code. Needs ``strace``. Not collected by
pytest (no test_ prefix).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import ROOT
from tests.support.samples import AMC, ASF

STRACE = shutil.which("strace") or "/usr/bin/strace"
#: ``PID read(3</abs/path>, ...) = N`` and the two halves of a call another thread interrupted
_CALL = re.compile(r"^(\d+)\s+(read|pread64|readv|preadv|preadv2)\((\d+)<([^>]*)>")
_UNFINISHED = re.compile(r"<unfinished \.\.\.>\s*$")
_RESUMED = re.compile(r"^(\d+)\s+<\.\.\. (read|pread64|readv|preadv|preadv2) resumed>")
_RESULT = re.compile(r"\)\s+=\s+(-?\d+)")


def mocapctl(*args, cwd, env, check=True):
    return subprocess.run([sys.executable, "-m", "mocapctl", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, check=check)


def bytes_read(log: str, paths: set[str]) -> int:
    """What the reads of ``paths`` returned, in the strace log ``log``."""
    total = 0
    pending: dict[str, str] = {}  # pid -> path of its unfinished read
    for line in log.splitlines():
        m = _CALL.match(line)
        if m:
            pid, path = m.group(1), m.group(4)
            if _UNFINISHED.search(line):
                pending[pid] = path
                continue
        else:
            m = _RESUMED.match(line)
            if not m or m.group(1) not in pending:
                continue
            path = pending.pop(m.group(1))
        result = _RESULT.search(line)
        if path in paths and result and int(result.group(1)) > 0:
            total += int(result.group(1))
    return total


def measure(args, inputs, cwd, env) -> tuple[float, str]:
    """``(bytes read from inputs / their size, how the command ended)`` of ``mocapctl args``."""
    with tempfile.NamedTemporaryFile("r", suffix=".strace") as log:
        run = subprocess.run([STRACE, "-f", "-y", "-s", "0", "-qq", "-e", "trace=read,pread64,readv,preadv,preadv2",
                              "-o", log.name, sys.executable, "-m", "mocapctl", *args],
                             cwd=cwd, env=env, capture_output=True, text=True)
        text = log.read()
    paths = {os.path.realpath(os.path.join(cwd, p)) for p in inputs}
    size = sum(os.path.getsize(p) for p in paths)
    ended = "ok" if run.returncode == 0 else f"exit {run.returncode}: {run.stderr.strip().splitlines()[-1:]}"
    return bytes_read(text, paths) / size, ended


def inputs(folder, env) -> None:
    """The files the rows read, written into ``folder``."""
    for name in ("walk.bvh", "walk.aoa"):
        shutil.copy(os.path.join(ROOT, "data", name), folder)
    for out in ("take.c3d", "take.trc", "take.csv", "take.gltf"):  # BVH does not say its units
        mocapctl("convert", "walk.bvh", out, "--from-units", "in", cwd=folder, env=env)
    with open(os.path.join(folder, "subject.asf"), "w") as fp:
        fp.write(ASF)
    with open(os.path.join(folder, "take.amc"), "w") as fp:
        fp.write(AMC)


ROWS = (  # (what mocapctl is asked, the files it reads)
    (("convert", "take.c3d", "out.trc"), ("take.c3d",)),
    (("info", "take.c3d"), ("take.c3d",)),
    (("convert", "walk.bvh", "out.trc", "--from-units", "in"), ("walk.bvh",)),
    (("convert", "walk.aoa", "out.trc", "--from-units", "in"), ("walk.aoa",)),
    (("convert", "walk.bvh", "out.c3d", "--from-units", "in"), ("walk.bvh",)),
    (("convert", "take.trc", "out.csv"), ("take.trc",)),
    (("convert", "take.gltf", "out.bvh"), ("take.gltf",)),
    (("convert", "take.trc", "out.csv", "--precision", "3"), ("take.trc",)),
    (("convert", "take.c3d", "out.c3d"), ("take.c3d",)),
    (("convert", "walk.aoa", "out.bvh", "--hierarchy", "walk.bvh"), ("walk.aoa",)),  # IK: two passes
    (("convert", "take.trc", "out.bvh", "--hierarchy", "walk.bvh"), ("take.trc",)),  # IK: two passes
    (("info", "walk.bvh"), ("walk.bvh",)),
    (("info", "walk.aoa"), ("walk.aoa",)),
    (("info", "take.trc"), ("take.trc",)),
    (("info", "take.csv"), ("take.csv",)),
    (("info", "subject.asf?motion=take.amc"), ("subject.asf", "take.amc")),
    (("info", "take.gltf"), ("take.gltf",)),
    (("render", "walk.aoa", "-o", "out.png", "--size", "64x36"), ("walk.aoa",)),
    (("render", "take.trc", "-o", "out.png", "--size", "64x36"), ("take.trc",)),
    (("render", "take.csv", "-o", "out.png", "--size", "64x36"), ("take.csv",)),  # no count declared: 3
    (("render", "take.c3d", "-o", "out.png", "--size", "64x36"), ("take.c3d",)),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", help="write the inputs into this folder and keep them")
    a = ap.parse_args()
    env = dict(os.environ)
    env.setdefault("PYTHONPATH", str(ROOT))
    print(f"code: {env['PYTHONPATH']}")
    folder = a.keep or tempfile.mkdtemp(prefix="bench_reads-")
    os.makedirs(folder, exist_ok=True)
    try:
        inputs(folder, env)
        print(f"{'command':<52}{'read / size':>12}")
        for args, files in ROWS:
            for out in ("out.trc", "out.csv", "out.c3d", "out.bvh", "out.png"):
                if os.path.exists(os.path.join(folder, out)):
                    os.remove(os.path.join(folder, out))
            ratio, ended = measure(args, files, folder, env)
            print(f"{' '.join(args):<52}{ratio:>11.2f}x" + ("" if ended == "ok" else f"  ({ended})"))
    finally:
        if not a.keep:
            shutil.rmtree(folder)


if __name__ == "__main__":
    main()
