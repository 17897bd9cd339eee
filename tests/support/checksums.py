"""Checksums of what ``convert`` and ``render`` write today, for every corpus file and the
sample data: the record that a new path (streaming) writes the same bytes as the old one.

``tests/data/output_checksums.json`` holds them; ``tests/test_output_checksums.py``
compares. A deliberate change to what a writer writes (precision, units, rates) moves
them: regenerate the file, look at the diff, and commit it with the change::

    python -m tests.support.checksums            # rewrites tests/data/output_checksums.json
    python -m tests.support.checksums --check    # what the test does, without pytest
    python -m tests.support.checksums --capture  # rewrites tests/data/capture_checksums.json
    python -m tests.support.checksums --only data/walk   # re-records only the keys holding
                                                         # "data/walk", keeps every other entry

(``--only`` combines with ``--capture`` and ``--check``.)

Bytes, or values within a tolerance. An entry is ``"sha256:…"`` (the output's bytes) wherever
every number in it is our own arithmetic: that is the check, bit for bit. Where a case's
floats come, in full precision, from a library whose last bit may change between its
versions or CPUs (``LIBRARY_FLOATS``: an AMC's channels go through numpy's ``sin``,
``cos``, ``arcsin`` and ``arctan2``, which numpy runs through SIMD code picked per CPU),
the entry is an object: ``structure``, the sha256 of the stream with every float replaced
by a placeholder (so every name, integer, ``null`` and the count and place of the floats
are still held exactly); ``floats``, their count; and ``digest``: the floats, in stream
order ``x_i``, fall into ``BUCKETS`` (256) buckets, each float's bucket and weight ``w_i``
(in [-1, 1)) fixed numbers of its index (``spread``: splitmix64, integers only), and a
bucket's digest is the exactly rounded ``sum w_i x_i`` over its floats (``math.fsum``). A
case matches when its structure and count are the recorded ones and every bucket's digest
is within ``RTOL`` (1e-12) times ``sum |w_i x_i|`` of the recorded one: what floats each
within 1e-12 relative of the recorded ones always give. A change of one value is caught
when it is more than 1e-12 of the summed magnitudes of its bucket (about 1/256 of the
stream's floats): on cmu_01_01.amc's stream, about 1e-8 degrees.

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
import math
import os
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tests.support.paths import CORPUS, DATA, ROOT

STORE = ROOT / "tests" / "data" / "output_checksums.json"
CAPTURE_STORE = ROOT / "tests" / "data" / "capture_checksums.json"
REGENERATE = "python -m tests.support.checksums"

#: the tolerance of the float values of a LIBRARY_FLOATS case: relative, of the digest's scale
RTOL = 1e-12
BUCKETS = 256
#: (input suffix, output): why those floats are a library's (the tests say so when they compare)
LIBRARY_FLOATS = {
    (".amc", "ndjson"): "an AMC's channels go through numpy's sin, cos, arcsin and arctan2",
    (".amc", "asf"): "an AMC's channels go through numpy's sin, cos, arcsin and arctan2",  # capture asf:
}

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


def library_floats(case: Case) -> str | None:
    """Why ``case``'s floats are compared within ``RTOL`` (None: its bytes are compared)."""
    return LIBRARY_FLOATS.get((Path(case.input).suffix.lower(), case.output))


def spread(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The bucket ``(n,) int64`` in ``0..BUCKETS-1`` and the weight ``(n,)`` in [-1, 1) of
    the indices ``0..n-1``: splitmix64 of the index (integer arithmetic only, the same on
    every machine and numpy), its low bits the bucket, its high 53 the weight."""
    with np.errstate(over="ignore"):
        z = np.arange(n, dtype=np.uint64) + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    bucket = (z % np.uint64(BUCKETS)).astype(np.int64)
    return bucket, (z >> np.uint64(11)).astype(np.float64) * 2.0 ** -52 - 1.0


def _sums(x: np.ndarray) -> tuple[list[float], list[float]]:
    """Per bucket, the exactly rounded ``sum w_i x_i`` and ``sum |w_i x_i|``."""
    bucket, w = spread(len(x))
    order = np.argsort(bucket, kind="stable")
    terms = (w * x)[order]
    cuts = np.searchsorted(bucket[order], np.arange(1, BUCKETS))
    parts = np.split(terms, cuts)
    return [math.fsum(p) for p in parts], [math.fsum(np.abs(p)) for p in parts]


def _floats_out(obj, found: list):
    """``obj`` with each float moved into ``found`` (replaced by a placeholder)."""
    if isinstance(obj, float):
        found.append(obj)
        return "<float>"
    if isinstance(obj, list):
        return [_floats_out(v, found) for v in obj]
    if isinstance(obj, dict):
        return {k: _floats_out(v, found) for k, v in obj.items()}
    return obj


def float_record(stream: bytes) -> dict:
    """A stream's record for a LIBRARY_FLOATS case (the module docstring says what it holds)."""
    structure = hashlib.sha256()
    found: list = []
    for line in stream.splitlines():
        structure.update(json.dumps(_floats_out(json.loads(line), found)).encode() + b"\n")
    digest, _ = _sums(np.array(found, dtype=np.float64))
    return {"structure": "sha256:" + structure.hexdigest(), "floats": len(found), "digest": digest,
            "_floats": found}  # kept for matches(), not stored


def matches(found, recorded) -> bool:
    """Whether what a case wrote is what was recorded: the same bytes, or (two float
    records) the same structure and every digest within ``RTOL`` of its scale."""
    if isinstance(found, str) or not isinstance(recorded, dict):
        return found == recorded
    if (found["structure"], found["floats"], len(found["digest"])) != (
            recorded["structure"], recorded["floats"], len(recorded["digest"])):
        return False
    _, scale = _sums(np.array(found["_floats"], dtype=np.float64))
    return all(abs(d - r) <= RTOL * s for d, r, s in zip(found["digest"], recorded["digest"], scale))


def _show(record) -> str:
    if not isinstance(record, dict):
        return str(record)
    return f"{record['floats']} floats, structure {record['structure']}, digest[0] {record['digest'][0]!r}"


def _pixels_digest(folder: Path) -> str:
    import imageio.v3 as iio

    h = hashlib.sha256()
    names = sorted(os.listdir(folder))
    for name in names:
        frame = iio.imread(folder / name)
        h.update(f"{name}:{frame.shape}".encode())
        h.update(frame.tobytes())
    return f"{len(names)} frames sha256:{h.hexdigest()}"


def run(case: Case) -> str | dict:
    """The checksum of what ``case`` writes (an AssertionError if the command fails); a
    float record (:func:`float_record`) for a LIBRARY_FLOATS case."""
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
        if library_floats(case):
            return float_record(target.read_bytes())
        return "sha256:" + hashlib.sha256(target.read_bytes()).hexdigest()


def capture_cases() -> list[Case]:
    """``capture --device SCHEME:FILE`` of every input (an AMC through ``asf:``)."""
    out = []
    for path in inputs():
        scheme = {".amc": "asf"}.get(path.suffix.lower(), path.suffix.lower()[1:])
        out.append(Case(f"{_origin(path)}/{path.name} -> capture", path.parent, path.name, scheme))
    return out


def run_capture(case: Case) -> str | dict:
    """The checksum of the stream ``capture`` writes for ``case`` (AssertionError if it fails);
    a float record for a LIBRARY_FLOATS case."""
    from tests.support.cli import main_cli

    with _cwd(case.folder):
        result = main_cli("capture", "--device", f"{case.output}:{case.input}")
    if result.returncode != 0:
        raise AssertionError(f"{case.key}: exit {result.returncode}: {result.stderr.decode(errors='replace')}")
    if library_floats(case):
        return float_record(result.stdout)
    return "sha256:" + hashlib.sha256(result.stdout).hexdigest()


def load(store: Path = STORE) -> dict[str, str | dict]:
    return json.loads(store.read_text(encoding="utf-8"))["checksums"] if store.exists() else {}


def main(argv: list[str]) -> int:
    check = "--check" in argv
    capture = "--capture" in argv
    only = argv[argv.index("--only") + 1] if "--only" in argv else None
    store = CAPTURE_STORE if capture else STORE
    stored = load(store)
    found = {}
    bad = 0
    for case in capture_cases() if capture else cases():
        if only is not None and only not in case.key:
            continue
        found[case.key] = run_capture(case) if capture else run(case)
        if check and not matches(found[case.key], stored.get(case.key)):
            bad += 1
            print(f"differs: {case.key}: {_show(stored.get(case.key))} -> {_show(found[case.key])}")
    if check:
        print(f"{len(found) - bad} of {len(found)} as recorded")
        return 1 if bad else 0
    if only is not None:  # every entry not re-recorded stays as it was
        found = {**stored, **found}
    elif not CORPUS.is_dir():  # keep the corpus entries of a store made with the corpus
        found = {**{k: v for k, v in stored.items() if k.startswith("corpus/")}, **found}
    what, again = ("capture streams", REGENERATE + " --capture") if capture else ("convert/render outputs", REGENERATE)
    found = {k: ({n: v for n, v in r.items() if not n.startswith("_")} if isinstance(r, dict) else r)
             for k, r in found.items()}
    doc = {"about": f"checksums of {what} (tests/support/checksums.py); regenerate: {again}",
           "checksums": dict(sorted(found.items()))}
    store.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {len(found)} checksums to {store.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
