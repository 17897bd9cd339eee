"""Run the atheris fuzzer (tests/fuzz/fuzz_readers.py) on every reader for a fixed budget.

    python tests/fuzz/run_fuzz.py [--runs N] [--targets bvh,aoa,...] [--keep DIR]

Each target gets the seeds of tests/support/fuzz_targets.py as its starting
corpus, the format tokens there (``TOKENS``) as a libFuzzer dictionary, and
``-runs=N`` inputs (default 20000). Prints per target the inputs tried (from
libFuzzer's "Done N runs"), the distinct crashes found (saved under DIR,
default a temporary folder) and the seconds it took. Exit status 1 if any
target crashed. Crashes found here become regression tests in
tests/test_fuzz.py.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))  # run as a script: import this checkout (tests.support)


def _dictionary(path: Path) -> None:
    from tests.support.fuzz_targets import TOKENS

    with open(path, "w") as fp:
        for tok in TOKENS:
            fp.write('"' + "".join(chr(b) if 32 <= b < 127 and b not in (34, 92) else f"\\x{b:02x}"
                                   for b in tok) + '"\n')


def main() -> int:
    from tests.support.fuzz_targets import targets

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=20000)
    ap.add_argument("--targets", default=",".join(targets()))
    ap.add_argument("--keep", default=None, help="folder for corpora and crashes (default: temporary)")
    ap.add_argument("--max-len", type=int, default=8192)
    args = ap.parse_args()
    work = Path(args.keep or tempfile.mkdtemp(prefix="mocapctl-fuzz-"))
    all_targets = targets()
    dict_path = work / "tokens.dict"
    work.mkdir(parents=True, exist_ok=True)
    _dictionary(dict_path)
    total_crashes = 0
    print(f"{'target':<18}{'inputs':>10}{'crashes':>9}{'seconds':>9}   (work dir {work})")
    for name in args.targets.split(","):
        corpus = work / f"corpus-{name}"
        crashes = work / f"crashes-{name}"
        corpus.mkdir(exist_ok=True)
        for i, seed in enumerate(all_targets[name][2]):
            (corpus / f"seed{i}").write_bytes(seed)
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, str(HERE / "fuzz_readers.py"), name, str(crashes),
             f"-runs={args.runs}", f"-max_len={args.max_len}", f"-dict={dict_path}",
             "-print_final_stats=1", str(corpus)],
            capture_output=True, text=True, cwd=ROOT)
        took = time.monotonic() - t0
        done = re.findall(r"Done (\d+) runs", proc.stderr)
        stat = re.findall(r"stat::number_of_executed_units:\s*(\d+)", proc.stderr)
        inputs = int(done[-1]) if done else (int(stat[-1]) if stat else None)
        found = sorted(crashes.glob("*.txt")) if crashes.exists() else []
        total_crashes += len(found)
        if inputs is None:
            print(f"{name:<18}{'?':>10}{len(found):>9}{took:>9.1f}   fuzzer did not finish "
                  f"(exit {proc.returncode}):\n{proc.stderr[-2000:]}")
            total_crashes += 1
            continue
        print(f"{name:<18}{inputs:>10}{len(found):>9}{took:>9.1f}")
        for f in found:
            print(f"    {f.read_text().strip()[:160]}  ({f.with_suffix('.input')})")
    return 1 if total_crashes else 0


if __name__ == "__main__":
    sys.exit(main())
