"""`mocapctl serve` on loopback: a 120 Hz synth device to several tcp:// clients.

    python tests/bench/bench_network.py [--seconds 30] [--clients 4] [--baseline-seconds 10]

A real `mocapctl serve --device 'synth:walk?rate=120&loop=true' --listen
tcp://127.0.0.1:0` process, and each client a process of its own that opens
the served stream with the `tcp://` device (`hal.open`, the stream codec
included) and, for every frame, takes its latency: the time the frame was
decoded minus the server's `t_wall` (the moment it was written to that
client's socket; same machine, same clock). The source is a take of
`(seconds + 5) * 120` frames, so each client reads to the end record. Per
client: frames, frames dropped from its queue (its end record's `dropped`),
frames missing (gaps in `source_index`, which also counts frames the source
itself skipped to stay on its clock), latency p50 / p99 / max, and its CPU
time per second of stream. The server's CPU, and its own counts (stderr).

Baseline, measured in the same run: one client alone for
`--baseline-seconds`. Then `--clients` clients for `--seconds`, plus one
*stalled* client that connects and never reads, which must cost the others
nothing (their losses 0). The goal (issue 13): p99 <= 2 ms on loopback.

The machine is shared (2 cores, up to seven engineers running test suites
at once): the latency tail is what the scheduler gives a process, not only
what the server costs; run it a few times and read the spread.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time

import common  # noqa: F401  (puts the checkout on sys.path)

from tests.support.cli import checkout_env, mocapctl_argv
from tests.support.net import read_lines

HERE = os.path.abspath(__file__)
START = 5.0  # seconds of stream before the clients have (surely) all joined


def client(url: str) -> None:
    """One client: read the served stream to its end, print its figures as JSON."""
    import numpy as np

    import hal

    lat, last, frames, missing = [], None, 0, 0
    cpu0, t0 = time.process_time(), time.monotonic()
    with hal.open(url) as dev:
        for frame in dev.frames():
            frames += 1
            lat.append(frame.latency)
            s = frame.source_index
            if last is not None and s > last + 1:
                missing += s - last - 1
            last = s
        end = dev.end_record or {}
    cpu = time.process_time() - cpu0
    a = np.array(lat) * 1e3
    print(json.dumps({"frames": frames, "missing": missing, "dropped": end.get("dropped"),
                      "p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
                      "max": float(a.max()), "cpu_per_s": cpu / (time.monotonic() - t0)}), flush=True)


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(clients: int, seconds: float, stalled: bool) -> tuple[list[dict], float]:
    frames = int(round((seconds + START) * 120))  # the clients join during the first seconds
    server = subprocess.Popen(mocapctl_argv("serve", "--device", f"synth:walk?rate=120&frames={frames}",
                                            "--listen", "tcp://127.0.0.1:0", "--print-address",
                                            "--client-timeout", str(seconds + 30)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env())
    try:
        url = read_lines(server.stdout, 1, 60)[0].decode()
        host, port = url[len("tcp://"):].rsplit(":", 1)
        sleeper = None
        if stalled:
            sleeper = socket.socket()
            sleeper.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sleeper.connect((host, int(port)))
        cpu0, t0 = _cpu_seconds(server.pid), time.monotonic()
        procs = [subprocess.Popen([sys.executable, HERE, "--client", url],
                                  stdout=subprocess.PIPE, env=checkout_env()) for _ in range(clients)]
        results = []
        for p in procs:
            out, _ = p.communicate(timeout=seconds + 120)
            results.append(json.loads(out.decode().strip().splitlines()[-1]))
        server_cpu = (_cpu_seconds(server.pid) - cpu0) / (time.monotonic() - t0)
        if sleeper is not None:
            sleeper.close()
    finally:
        server.send_signal(signal.SIGINT)  # it says what each client got and lost, and the source
        try:
            _, err = server.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            _, err = server.communicate(timeout=10)
    log = err.decode(errors="replace").splitlines()
    queue_drops = [int(line.split(" frames sent, ")[1].split()[0]) for line in log if " frames sent, " in line]
    skipped = [line for line in log if line.startswith("serve: source:")]
    return results, server_cpu, queue_drops, skipped[-1][len("serve: "):] if skipped else "source: ?"


def show(title: str, run_result) -> None:
    results, server_cpu, queue_drops, source = run_result
    print(title)
    for i, r in enumerate(results):
        print(f"  client {i + 1}: {r['frames']:5d} frames, {r['dropped']} dropped, {r['missing']} missing; latency p50 {r['p50']:.3f} ms, "
              f"p99 {r['p99']:.3f} ms, max {r['max']:.3f} ms; CPU {r['cpu_per_s'] * 100:.1f} % of a core")
    print(f"  server: CPU {server_cpu * 100:.1f} % of a core; dropped from each client's queue: "
          f"{queue_drops}; {source}")
    print("  (dropped: from that client's queue, its end record; missing: gaps in source_index, which"
          " also counts the frames the source skipped)")


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--client":
        client(sys.argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--baseline-seconds", type=float, default=10.0)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores, shared)")
    base = run(1, args.baseline_seconds, stalled=False)
    show(f"baseline: 1 client, {args.baseline_seconds:g} s of 120 Hz synth:walk", base)
    res = run(args.clients, args.seconds, stalled=True)
    show(f"{args.clients} clients and 1 stalled one, {args.seconds:g} s", res)
    worst = max(r["p99"] for r in res[0])
    print(f"dropped from the reading clients' queues: {sorted(res[2])[:args.clients]} (goal 0; the "
          f"stalled client's is the largest); worst p99 {worst:.3f} ms (goal <= 2 ms; baseline "
          f"{base[0][0]['p99']:.3f} ms)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
