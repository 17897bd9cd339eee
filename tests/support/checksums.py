"""Checksums of what ``convert`` and ``render`` write today, for every corpus file and the
sample data: the record that a new path (streaming) writes the same bytes as the old one.

``tests/data/output_checksums.json`` holds them; ``tests/test_output_checksums.py``
compares. A deliberate change to what a writer writes (precision, units, rates) moves
them: regenerate the file, look at the diff, and commit it with the change::

    python -m tests.support.checksums            # rewrites tests/data/output_checksums.json
    python -m tests.support.checksums --check    # what the test does, without pytest
    python -m tests.support.checksums --capture  # rewrites tests/data/capture_checksums.json

``--capture`` records what ``capture --device SCHEME:FILE`` writes for each input (the
file devices: a marker file read a block at a time must play the stream it played when
it was read whole; ``tests/test_capture_checksums.py`` compares).

Each case runs ``mocapctl`` in this process (``tests.support.cli.main_cli``) from the
input's folder with the input's bare name, so that a stream's ``source`` does not hold
where the corpus happens to be. Inputs that declare no unit of length get
``--from-units cm`` (a label only: no ``--units``), as writers that need one will ask.
Renders are checked by their pixels (a folder of PNGs, decoded), not by the bytes of a
PNG encoder.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tests.support.paths import CORPUS, DATA, ROOT

STORE = ROOT / "tests" / "data" / "output_checksums.json"
CAPTURE_STORE = ROOT / "tests" / "data" / "capture_checksums.json"
REGENERATE = "python -m tests.support.checksums"

MOTION_OUTPUTS = ("bvh", "trc", "aoa", "c3d", "csv", "ndjson")
MARKER_OUTPUTS = ("trc", "aoa", "c3d", "csv", "ndjson")
RENDER_ARGS = ("--size", "64x36", "--fps", "10", "-q")


@dataclass(frozen=True)
class Case:
    """One command on one input: ``key`` names it in the store."""

    key: str
    folder: Path
    input: str  # the input's name in ``folder`` (an AMC: its ASF is found beside it)
    output: str  # an extension, or "render" (a folder of PNGs)
    extra: tuple[str, ...] = ()


def inputs() -> list[Path]:
    """The corpus files (when the corpus is there) and the sample data, in a fixed order."""
    found = []
    if CORPUS.is_dir():
        for pattern in ("*.bvh", "*.amc", "*.trc", "*.c3d"):
            found += sorted(CORPUS.glob(pattern))
    return found + [DATA / "walk.bvh", DATA / "walk.aoa"]


def _origin(path: Path) -> str:
    return "data" if path.parent == DATA else "corpus"


def cases() -> list[Case]:
    out = []
    for path in inputs():
        motion = path.suffix.lower() in (".bvh", ".amc")
        for ext in MOTION_OUTPUTS if motion else MARKER_OUTPUTS:
            out.append(Case(f"{_origin(path)}/{path.name} -> {ext}", path.parent, path.name, ext))
        out.append(Case(f"{_origin(path)}/{path.name} -> render", path.parent, path.name, "render"))
    # inverse kinematics, frame by frame: markers solved against a hierarchy
    out.append(Case("data/walk.aoa -> bvh --hierarchy walk.bvh", DATA, "walk.aoa", "bvh",
                    ("--hierarchy", "walk.bvh")))
    return out


@contextmanager
def _cwd(folder: Path):
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def _pixels_digest(folder: Path) -> str:
    import imageio.v3 as iio

    h = hashlib.sha256()
    names = sorted(os.listdir(folder))
    for name in names:
        frame = iio.imread(folder / name)
        h.update(f"{name}:{frame.shape}".encode())
        h.update(frame.tobytes())
    return f"{len(names)} frames sha256:{h.hexdigest()}"


def run(case: Case) -> str:
    """The checksum of what ``case`` writes (an AssertionError if the command fails)."""
    import formats
    from tests.support.cli import main_cli

    with tempfile.TemporaryDirectory() as tmp, _cwd(case.folder):
        units = () if formats.open(case.input).read_header().units else ("--from-units", "cm")
        if case.output == "render":
            target = Path(tmp) / "frames"
            result = main_cli("render", case.input, "-o", str(target) + "/", *RENDER_ARGS)
        else:
            target = Path(tmp) / f"out.{case.output}"
            result = main_cli("convert", case.input, str(target), *units, *case.extra)
        if result.returncode != 0:
            raise AssertionError(f"{case.key}: exit {result.returncode}: {result.stderr.decode(errors='replace')}")
        if case.output == "render":
            return _pixels_digest(target)
        return "sha256:" + hashlib.sha256(target.read_bytes()).hexdigest()


def capture_cases() -> list[Case]:
    """``capture --device SCHEME:FILE`` of every input (an AMC through ``asf:``)."""
    out = []
    for path in inputs():
        scheme = {".amc": "asf"}.get(path.suffix.lower(), path.suffix.lower()[1:])
        out.append(Case(f"{_origin(path)}/{path.name} -> capture", path.parent, path.name, scheme))
    return out


def run_capture(case: Case) -> str:
    """The checksum of the stream ``capture`` writes for ``case`` (AssertionError if it fails)."""
    from tests.support.cli import main_cli

    with _cwd(case.folder):
        result = main_cli("capture", "--device", f"{case.output}:{case.input}")
    if result.returncode != 0:
        raise AssertionError(f"{case.key}: exit {result.returncode}: {result.stderr.decode(errors='replace')}")
    return "sha256:" + hashlib.sha256(result.stdout).hexdigest()


def load(store: Path = STORE) -> dict[str, str]:
    return json.loads(store.read_text(encoding="utf-8"))["checksums"] if store.exists() else {}


def main(argv: list[str]) -> int:
    check = "--check" in argv
    capture = "--capture" in argv
    store = CAPTURE_STORE if capture else STORE
    stored = load(store)
    found = {}
    bad = 0
    for case in capture_cases() if capture else cases():
        found[case.key] = run_capture(case) if capture else run(case)
        if check and stored.get(case.key) != found[case.key]:
            bad += 1
            print(f"differs: {case.key}: {stored.get(case.key)} -> {found[case.key]}")
    if check:
        print(f"{len(found) - bad} of {len(found)} as recorded")
        return 1 if bad else 0
    if not CORPUS.is_dir():  # keep the corpus entries of a store made with the corpus
        found = {**{k: v for k, v in stored.items() if k.startswith("corpus/")}, **found}
    what, again = ("capture streams", REGENERATE + " --capture") if capture else ("convert/render outputs", REGENERATE)
    doc = {"about": f"checksums of {what} (tests/support/checksums.py); regenerate: {again}",
           "checksums": dict(sorted(found.items()))}
    store.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {len(found)} checksums to {store.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
