"""``mocapctl batch`` under attack: its plan, its manifest and its output names (issue 23).

Most runs here are ``--jobs 1`` through the CLI edge in this process (no
cluster: the takes run one after another here), on takes of a few frames.
"""

from __future__ import annotations

import os
import tracemalloc
from pathlib import Path

from mocapctl.batch.takes import Source, plan
from tests.support.cli import main_cli
from tests.support.takes import cmu_like_bvh

FROM_UNITS = ["--from-units", "cm"]


def _takes(folder: Path, *names: str, frames: int = 5) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, name in enumerate(names):
        p = folder / name
        p.write_bytes(cmu_like_bvh(frames=frames, seed=i))
        paths.append(p)
    return paths


def _batch(*args: str):
    """``mocapctl batch convert ARGS --from-units cm --jobs 1`` in this process."""
    return main_cli("batch", "convert", *args, *FROM_UNITS, "--jobs", "1")


def _one_line(stderr: bytes) -> str:
    text = stderr.decode()
    assert text.count("\n") == 1 and text.endswith("\n"), text
    return text


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ---- 1. the manifest is no input and no output -------------------------------------------------

def test_a_manifest_that_names_an_input_or_a_planned_output_is_refused_before_any_take_runs(tmp_path):
    src = _takes(tmp_path / "in", "a.bvh", "b.bvh")
    pattern, template = str(tmp_path / "in" / "*.bvh"), str(tmp_path / "out" / "{stem}.trc")
    (tmp_path / "link.bvh").symlink_to(src[0])
    (tmp_path / "outlink").symlink_to(tmp_path / "out", target_is_directory=True)
    before = _snapshot(tmp_path / "in")
    cases = [
        (str(src[0]), "is an input of this run"),
        (str(tmp_path / "link.bvh"), "is an input of this run"),                # a symlink to an input
        (str(tmp_path / "out" / "b.trc"), "is the output of"),                   # an output still to be made
        (str(tmp_path / "outlink" / "b.trc"), "is the output of"),               # the same, through a symlink
    ]
    for manifest, text in cases:
        r = _batch(pattern, "-o", template, "--manifest", manifest)
        assert r.returncode == 2, (manifest, r.stderr)
        assert text in _one_line(r.stderr) and "--manifest" in r.stderr.decode()
        assert _snapshot(tmp_path / "in") == before
        assert not (tmp_path / "out").exists()
    listing = tmp_path / "todo.txt"
    listing.write_text(f"{src[1]}\n")
    r = main_cli("batch", "convert", "--from-list", str(listing), "-o", template, "--manifest", str(listing),
                 *FROM_UNITS, "--jobs", "1")
    assert r.returncode == 2 and "is the --from-list file" in _one_line(r.stderr)
    assert listing.read_text() == f"{src[1]}\n"
    # an output that exists already, replaced with --force: the manifest may not be it either
    made = _batch(pattern, "-o", template)
    assert made.returncode == 0, made.stderr
    outputs = _snapshot(tmp_path / "out")
    r = _batch(pattern, "-o", template, "--force", "--manifest", str(tmp_path / "outlink" / "a.trc"))
    assert r.returncode == 2 and "is the output of" in _one_line(r.stderr)
    assert _snapshot(tmp_path / "out") == outputs


# ---- 3. no output is an input; no two takes write one file -------------------------------------

def test_a_planned_output_that_is_an_input_of_the_same_run_is_refused_naming_both(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # where the manifest of '{parent}/...' would go
    src = _takes(tmp_path / "d", "a.bvh", "a_n.bvh")
    before = _snapshot(tmp_path / "d")
    r = main_cli("batch", "convert", str(tmp_path / "d" / "*.bvh"), "-o", "{parent}/{stem}_n.bvh", "--force",
                 "--jobs", "1")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert str(src[0]) in line and str(src[1]) in line and "is an input of this run" in line
    assert _snapshot(tmp_path / "d") == before


def test_two_takes_planned_to_one_file_through_a_symlinked_folder_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a, b = _takes(tmp_path / "d1", "a.bvh")[0], _takes(tmp_path / "d2", "a.bvh")[0]
    (tmp_path / "d1" / "out").mkdir()
    (tmp_path / "d2" / "out").symlink_to(tmp_path / "d1" / "out", target_is_directory=True)
    r = main_cli("batch", "convert", str(a), str(b), "-o", "{parent}/out/{stem}.trc", *FROM_UNITS, "--jobs", "1")
    assert r.returncode == 2 and "would both write" in _one_line(r.stderr), r.stderr
    assert not any((tmp_path / "d1" / "out").iterdir())


# ---- 16. a template's format specs ------------------------------------------------------------------

def test_a_template_whose_format_spec_or_conversion_cannot_name_a_file_is_exit_2_at_once(tmp_path):
    _takes(tmp_path / "in", "a.bvh")
    for field in ("{stem:d}", "{stem!z}", "{stem:,}", "{stem:=9}", "{stem:{ext}}"):
        r = _batch(str(tmp_path / "in" / "*.bvh"), "-o", str(tmp_path / "o" / f"{field}.trc"))
        assert r.returncode == 2, (field, r.stderr)
        line = _one_line(r.stderr)
        assert line.startswith("mocapctl: error: -o '") and field in line, line
        assert "internal" not in line and "Traceback" not in line
    assert not (tmp_path / "o").exists()


# ---- 22. bounded names ----------------------------------------------------

def test_a_template_naming_a_path_no_file_system_takes_is_refused_without_building_it(tmp_path):
    _takes(tmp_path / "in", "a.bvh")
    pattern = str(tmp_path / "in" / "*.bvh")
    tracemalloc.start()
    try:
        r = _batch(pattern, "-o", str(tmp_path / "o" / "{stem:>5000000}.trc"))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.returncode == 2 and "beyond the longest path (4096 bytes)" in _one_line(r.stderr)
    assert peak < 2_000_000, peak  # the 5 MB name was never made
    deep = "/".join(["{stem:>200}"] * 21)  # every name fits, the path (4,221 bytes) does not
    for template, text in ((str(tmp_path / "o" / "{stem:>300}.trc"), "beyond the longest file name (255 bytes)"),
                           (str(tmp_path / "o" / deep), "beyond the longest path (4096 bytes)")):
        r = _batch(pattern, "-o", template)
        assert r.returncode == 2 and text in _one_line(r.stderr), r.stderr
    assert not (tmp_path / "o").exists()
    ok = plan([Source("a.bvh", ".")], "o/{stem:>251}.trc")[0].output  # 255 bytes: the longest name
    assert len(os.path.basename(ok)) == 255


