"""Coverage-guided fuzzing of the readers with atheris (libFuzzer for Python).

    python tests/fuzz/fuzz_readers.py TARGET CRASH_DIR [libFuzzer args...]

TARGET is one of tests/support/fuzz_targets.py's (bvh, aoa, trc, c3d, csv,
asf-amc, stream, stream-consumers). The readers are imported instrumented, so libFuzzer
steers mutations toward new branches of their code. An input that makes a
reader raise anything but its own typed error is a crash: its traceback's
last line and the input are saved to CRASH_DIR (one file per distinct
exception and place) and fuzzing goes on, so one run counts every kind of
crash it meets. Run it through tests/fuzz/run_fuzz.py, which gives each
target a seed corpus, a token dictionary and a fixed number of inputs, and
prints what was tried and found. Not collected by pytest (a dev tool;
atheris is not a dependency: ``pip install atheris``).
"""

from __future__ import annotations

import hashlib
import os
import sys
import traceback
from pathlib import Path

import atheris

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # run as a script: import this checkout

with atheris.instrument_imports(include=["formats", "mocapctl", "hal"]):
    from tests.support.fuzz_targets import targets  # noqa: E402
    import formats.aoa  # noqa: F401
    import formats.asf_amc  # noqa: F401
    import formats.bvh  # noqa: F401
    import formats.c3d  # noqa: F401
    import formats.csv  # noqa: F401
    import formats.trc  # noqa: F401
    import mocapctl.filters.fk  # noqa: F401
    import formats.stream  # noqa: F401
    import mocapctl.summary  # noqa: F401


def main() -> None:
    name, crash_dir = sys.argv[1], sys.argv[2]
    run, allowed, _ = targets()[name]
    os.makedirs(crash_dir, exist_ok=True)
    seen: set[str] = set()

    def one_input(data: bytes) -> None:
        try:
            run(data)
        except allowed:
            pass
        except Exception as e:  # noqa: BLE001 - what we are hunting: any other error
            tb = traceback.extract_tb(e.__traceback__)[-1]
            key = f"{type(e).__name__} at {os.path.basename(tb.filename)}:{tb.lineno}"
            if key in seen:
                return
            seen.add(key)
            digest = hashlib.sha1(data).hexdigest()[:12]
            base = os.path.join(crash_dir, f"{name}-{digest}")
            with open(base + ".input", "wb") as fp:
                fp.write(data)
            with open(base + ".txt", "w") as fp:
                fp.write(f"{key}: {e}\n")
            print(f"CRASH {name}: {key}: {str(e)[:200]}", file=sys.stderr, flush=True)

    atheris.Setup([sys.argv[0], *sys.argv[3:]], one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
