"""Paths: no command overwrites one of its own inputs, and odd file names just work.

``mocapctl.files.atomic_output`` / ``atomic_path`` take ``inputs=``; every
command that writes a file passes what it reads, so even ``--force``
refuses to replace an input (through a symlink too): the input is left
as it was, nothing else is written, exit 1.
"""

from __future__ import annotations

import os
import shutil

import orjson
import pytest
from tests.support.cli import main_cli

from tests.support.paths import DATA
from tests.support.samples import AMC, ASF

REFUSED = "refusing to overwrite an input file"


@pytest.fixture
def folder(tmp_path):
    """A folder with spaces and non-ASCII letters in its name, holding walk.bvh and a stream."""
    d = tmp_path / "mo cap ü ✓ тест"
    d.mkdir()
    shutil.copy(DATA / "walk.bvh", d / "wälk take.bvh")
    shutil.copy(DATA / "walk.aoa", d / "wälk take.aoa")
    (d / "sübject.asf").write_text(ASF)
    (d / "täke.amc").write_text(AMC)
    (d / "sübject_01.amc").write_text(AMC)  # its ASF, found beside it by name: sübject.asf
    r = main_cli("capture", "-d", f"bvh:{d / 'wälk take.bvh'}", "-n", "5", "-o", str(d / "täke.ndjson"))
    assert r.returncode == 0, r.stderr
    return d


def _refused(r, folder, before: dict):
    assert r.returncode == 1
    assert REFUSED in r.stderr.decode()
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # untouched, nothing new


@pytest.mark.parametrize("args", [
    ["capture", "-d", "bvh:{d}/wälk take.bvh", "-n", "3", "-o", "{d}/wälk take.bvh", "--force"],
    ["capture", "-d", "aoa:{d}/wälk take.aoa?hierarchy={d}/wälk take.bvh", "-n", "3",
     "-o", "{d}/wälk take.bvh", "--force"],
    ["fk", "{d}/täke.ndjson", "-o", "{d}/täke.ndjson", "--force"],
    ["trim", "--start", "1", "{d}/täke.ndjson", "-o", "{d}/täke.ndjson", "--force"],
    ["convert", "{d}/täke.ndjson", "{d}/täke.ndjson", "--force"],
    ["convert", "{d}/wälk take.bvh", "{d}/wälk take.bvh", "--force"],
    ["convert", "{d}/wälk take.aoa", "{d}/wälk take.bvh", "--hierarchy", "{d}/wälk take.bvh", "--force"],
    ["convert", "{d}/sübject.asf?motion=täke.amc", "{d}/täke.amc", "--to", "bvh", "--force"],
    ["smooth", "--cutoff", "6", "{d}/sübject.asf?motion=täke.amc", "-o", "{d}/täke.amc", "--force"],
    ["capture", "-d", "asf:{d}/sübject.asf?motion=täke.amc", "-n", "1", "-o", "{d}/täke.amc", "--force"],
    ["capture", "-d", "asf:{d}/sübject_01.amc", "-n", "1", "-o", "{d}/sübject.asf", "--force"],
    ["convert", "{d}/sübject_01.amc", "{d}/sübject.asf", "--to", "stream", "--force"],
    ["trim", "--start", "1", "{d}/wälk take.bvh", "-o", "{d}/wälk take.bvh", "--force"],
], ids=["capture-device-file", "capture-hierarchy", "fk", "filter", "convert-stream", "convert-bvh",
        "convert-hierarchy", "convert-amc-motion", "filter-amc-motion", "capture-amc-motion",
        "capture-asf-beside-amc", "convert-asf-beside-amc", "filter-file"])
def test_no_command_overwrites_its_input_even_with_force(folder, args):
    # capture did: `capture -d bvh:take.bvh -o take.bvh --force` replaced the take with a stream
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    r = main_cli(*[a.format(d=folder) for a in args])
    _refused(r, folder, before)


def test_an_input_reached_through_a_symlink_is_still_an_input(folder):
    link = folder / "link.ndjson"
    os.symlink(folder / "täke.ndjson", link)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    _refused(main_cli("fk", str(folder / "täke.ndjson"), "-o", str(link), "--force"), folder, before)


def test_names_with_spaces_and_unicode_work_through_every_step(folder):
    d = folder
    steps = [
        ("fk", str(d / "täke.ndjson"), "-o", str(d / "pös ✓.ndjson")),
        ("trim", "--start", "1", str(d / "pös ✓.ndjson"), "-o", str(d / "trïm.ndjson")),
        ("convert", str(d / "trïm.ndjson"), str(d / "öut été.aoa")),
        ("convert", str(d / "täke.ndjson"), str(d / "öut été.bvh")),
    ]
    for args in steps:
        r = main_cli(*args)
        assert r.returncode == 0, (args, r.stderr)
    r = main_cli("info", "--json", str(d / "öut été.aoa"))
    assert r.returncode == 0 and orjson.loads(r.stdout)["frames"] == 4
    r = main_cli("info", "--json", str(d / "öut été.bvh"))
    assert orjson.loads(r.stdout)["frames"] == 5
    assert not [p for p in os.listdir(d) if p.startswith(".mocapctl-")]


def test_a_shell_pipeline_with_quoted_unicode_paths(shell, folder):
    res = shell(f'mocapctl capture -d "bvh:{folder}/wälk take.bvh" -n 4 | mocapctl fk '
                f'| mocapctl render - -o "{folder}/pïc ✓.png" --size 32x24 && ls "{folder}"')
    assert res.returncode == 0, res.stderr
    assert "pïc ✓.png" in res.stdout.decode()
