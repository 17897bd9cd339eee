"""Limits measured: memory of a 5 GB stream through real pipelines, a 1 GB line, a 10,000-level chain.

    python tests/bench/bench_limits.py [--gigabytes 5] [--skip-line] [--skip-deep]

Nothing is written to disk: a generator process makes the stream on the
fly (synth:walk frames, 57 channels, ~1.3 KB a line, gapless indices) and
pipes it into

- ``mocapctl fk > /dev/null`` and
- ``mocapctl info -``,

each run under ``/usr/bin/time -v``, which reports the command's peak RSS.
Baseline (same run): ``mocapctl info -`` on a 10-frame stream, the cost of
starting the interpreter and importing numpy/numba. Bounded memory means the
5 GB figure is close to the baseline, not proportional to the input.

Also: a 1 GB line (no newline) into ``mocapctl info -`` (refused after
MAX_LINE_BYTES, 64 MB; peak RSS and seconds), and a 10,000-level BVH chain
through ``capture | fk | info -`` (seconds; no RecursionError). Not collected
by pytest.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import ROOT

GENERATOR = r"""
import sys, orjson
total = int(float(sys.argv[1]))
header, frame = sys.stdin.buffer.read().split(b"\n")[:2]
rec = orjson.loads(frame)
channels = orjson.dumps(rec["channels"])
out = sys.stdout.buffer
out.write(header + b"\n")
sent, i = len(header) + 1, 0
rate = 120.0
while sent < total:
    lines = b"".join(b'{"type":"frame","index":%d,"time":%r,"channels":%s}\n' % (j, j / rate, channels)
                     for j in range(i, i + 2000))
    out.write(lines)
    sent += len(lines)
    i += 2000
out.write(b'{"type":"end","frames":%d,"reason":"complete"}\n' % i)
sys.stderr.write(f"{i} {sent}\n")
"""


def mocapctl(*args):
    return [sys.executable, "-m", "mocapctl", *args]


def timed(argv, stdin=None, input_bytes=None, stdout=subprocess.DEVNULL):
    """Run argv under /usr/bin/time -v: (seconds, peak RSS in MB, exit status, stderr tail)."""
    t0 = time.monotonic()
    proc = subprocess.run(["/usr/bin/time", "-v", *argv], stdin=stdin, input=input_bytes,
                          stdout=stdout, stderr=subprocess.PIPE, env=ENV, cwd=ROOT)
    took = time.monotonic() - t0
    err = proc.stderr.decode(errors="replace")
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", err).group(1)) / 1024
    status = int(re.search(r"Exit status: (\d+)", err).group(1)) if "Exit status" in err else proc.returncode
    said = [ln for ln in err.splitlines() if ln.startswith("mocapctl:")]
    return took, rss, status, (said[-1] if said else "")


def through(command, gigabytes, template):
    gen = subprocess.Popen([sys.executable, "-c", GENERATOR, str(gigabytes * 1e9)],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    gen.stdin.write(template)
    gen.stdin.close()
    result = timed(mocapctl(*command), stdin=gen.stdout)
    gen.stdout.close()
    gen.wait()
    frames, sent = gen.stderr.read().split()
    return result, int(frames), int(sent)


ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gigabytes", type=float, default=5.0)
    ap.add_argument("--skip-line", action="store_true")
    ap.add_argument("--skip-deep", action="store_true")
    args = ap.parse_args()

    template = subprocess.run(mocapctl("capture", "-d", "synth:walk", "-n", "1"), capture_output=True,
                              env=ENV, check=True).stdout
    small = subprocess.run(mocapctl("capture", "-d", "synth:walk", "-n", "10"), capture_output=True,
                           env=ENV, check=True).stdout
    took, base_rss, status, _ = timed(mocapctl("info", "-"), input_bytes=small)
    print(f"baseline: info - on 10 frames: peak RSS {base_rss:.0f} MB ({took:.1f} s)")
    took, fk_base, status, _ = timed(mocapctl("fk"), input_bytes=small)
    print(f"baseline: fk on 10 frames: peak RSS {fk_base:.0f} MB ({took:.1f} s)")

    for command, base in ((["info", "-"], base_rss), (["fk"], fk_base)):
        (took, rss, status, tail), frames, sent = through(command, args.gigabytes, template)
        print(f"{' '.join(command):<8} {sent / 1e9:.2f} GB, {frames} frames generated on the fly: "
              f"exit {status}, peak RSS {rss:.0f} MB ({rss / base:.2f}x its 10-frame baseline), "
              f"{took:.0f} s ({sent / 1e6 / took:.0f} MB/s)")

    if not args.skip_line:
        header = template.split(b"\n")[0] + b"\n"
        gen = subprocess.Popen([sys.executable, "-c",
                                "import sys; o = sys.stdout.buffer; o.write(sys.argv[1].encode())\n"
                                "try:\n [o.write(b'x' * (1 << 20)) for _ in range(1024)]\n"
                                "except BrokenPipeError: pass", header.decode()],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        took, rss, status, tail = timed(mocapctl("info", "-"), stdin=gen.stdout)
        gen.stdout.close()
        gen.wait()
        print(f"1 GB line into info -: exit {status} ({tail!r}), peak RSS {rss:.0f} MB "
              f"({rss / base_rss:.2f}x baseline), {took:.1f} s")

    if not args.skip_deep:
        from tests.support.samples import chain_bvh

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "deep.bvh"
            path.write_bytes(chain_bvh(10_000, frames=10))
            t0 = time.monotonic()
            cap = subprocess.Popen(mocapctl("capture", "-d", f"bvh:{path}"), stdout=subprocess.PIPE, env=ENV)
            fk = subprocess.Popen(mocapctl("fk"), stdin=cap.stdout, stdout=subprocess.PIPE, env=ENV)
            cap.stdout.close()
            took_info, rss, status, tail = timed(mocapctl("info", "-"), stdin=fk.stdout,
                                                 stdout=subprocess.PIPE)
            fk.stdout.close()
            codes = cap.wait(), fk.wait(), status
            print(f"10,000-level chain, capture | fk | info -: exit {codes}, {time.monotonic() - t0:.1f} s, "
                  f"info peak RSS {rss:.0f} MB")


if __name__ == "__main__":
    main()
