"""Realtime pacing over a long capture: does the last frame leave on time?

    python tests/bench/bench_realtime.py [--seconds 60] [--rate 120]

Runs ``mocapctl capture -d synth:walk --loop --realtime --stats`` for
``--seconds`` at ``--rate`` Hz into a consumer process that timestamps every
line as it arrives, and reports:

- from ``--stats`` (capture's own clock, lateness after write+flush): mean,
  p99, max lateness, drift of the last frame, frames dropped;
- from the consumer (a second process: what a pipeline sees): the arrival
  of the last frame against ``first arrival + index / rate``, and the
  per-frame jitter of arrivals (p99, max of arrival minus schedule);
- baseline, in the same run: a naive pacer (``time.sleep(1 / rate)`` after
  each frame, what a hand-written loop does) writing the same records into
  the same consumer. Its last frame drifts by the sum of every oversleep;
  the ratio says how much the absolute schedule (``hal.pacing.Pacer``) saves.

The goal: the last frame within 5 ms of its scheduled time. Not collected
by pytest (no timed assertions in the suite).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys

import common  # noqa: F401  (puts the checkout on sys.path)
from tests.support.paths import ROOT

CONSUMER = r"""
import sys, time, orjson
rate = float(sys.argv[1])
inp = sys.stdin.buffer
inp.readline()  # header
arrivals = []
for line in inp:
    t = time.monotonic()
    rec = orjson.loads(line)
    if rec["type"] == "frame":
        arrivals.append((t, rec["time"]))
t0, time0 = arrivals[0]
late = sorted((t - t0) - (tm - time0) for t, tm in arrivals)
last = (arrivals[-1][0] - t0) - (arrivals[-1][1] - time0)
p99 = late[int(0.99 * (len(late) - 1))]
print(f"{len(arrivals)} {last} {p99} {late[-1]} {late[0]}")
"""

NAIVE = r"""
import sys, time, orjson
rate, n = float(sys.argv[1]), int(sys.argv[2])
out = sys.stdout.buffer
out.write(orjson.dumps({"type": "header"}) + b"\n"); out.flush()
for i in range(n):
    out.write(orjson.dumps({"type": "frame", "index": i, "time": i / rate,
                            "channels": [0.0] * 57}) + b"\n")
    out.flush()
    time.sleep(1.0 / rate)
out.write(b'{"type": "end"}\n'); out.flush()
"""


def consume(producer_argv, rate, env):
    prod = subprocess.Popen(producer_argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    cons = subprocess.run([sys.executable, "-c", CONSUMER, str(rate)], stdin=prod.stdout,
                          capture_output=True, text=True)
    prod.stdout.close()
    err = prod.stderr.read().decode()
    prod.wait()
    if cons.returncode:
        raise SystemExit(f"consumer failed: {cons.stderr}")
    n, last, p99, worst, early = cons.stdout.split()
    return int(n), float(last), float(p99), float(worst), float(early), err


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=120.0)
    args = ap.parse_args()
    n = int(args.seconds * args.rate)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    ms = 1000.0
    print(f"realtime capture: synth:walk at {args.rate:g} Hz for {args.seconds:g} s ({n} frames)")

    ours = consume([sys.executable, "-m", "mocapctl", "capture", "-d", f"synth:walk?rate={args.rate}",
                    "--loop", "--realtime", "-n", str(n), "--stats"], args.rate, env)
    got, last, p99, worst, early, err = ours
    stats = err.strip().splitlines()[-1] if err.strip() else "(no --stats line)"
    print(f"  capture --stats: {stats}")
    dropped = re.search(r"(\d+) dropped", stats)
    print(f"  consumer: {got} frames arrived; last frame {last * ms:+.3f} ms against the schedule "
          f"of the first arrival; arrival jitter p99 {p99 * ms:.3f} ms, max {worst * ms:.3f} ms, "
          f"earliest {early * ms:+.3f} ms")

    naive = consume([sys.executable, "-c", NAIVE, str(args.rate), str(n)], args.rate, env)
    n_got, n_last, n_p99, n_worst, _, _ = naive
    print(f"baseline (sleep(1/rate) per frame): {n_got} frames; last frame {n_last * ms:+.3f} ms; "
          f"jitter p99 {n_p99 * ms:.3f} ms, max {n_worst * ms:.3f} ms")
    ratio = abs(n_last) / abs(last) if last else float("inf")
    print(f"drift of the last frame: ours {abs(last) * ms:.3f} ms vs baseline {abs(n_last) * ms:.3f} ms "
          f"(baseline/ours = {ratio:.1f}x); goal <= 5 ms: {'met' if abs(last) <= 0.005 else 'NOT met'}"
          + (f"; dropped {dropped.group(1)}" if dropped else ""))


if __name__ == "__main__":
    main()
