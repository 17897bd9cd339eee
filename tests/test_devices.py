"""``mocapctl devices`` and the start-up cost of the CLI."""

import subprocess
import sys

import orjson
import pytest

from mocapctl.cli import cli
from tests.support.paths import ROOT

HEAVY = ("numpy", "numba", "imageio", "trimesh")


def test_devices_lists_every_driver_with_its_options(runner):
    res = runner.invoke(cli, ["devices"])
    assert res.exit_code == 0
    for scheme in ("bvh", "aoa", "synth"):
        assert f"{scheme}  (builtin)" in res.output
    assert "hierarchy=str" in res.output and "frames=int (default 240)" in res.output


def test_devices_json(runner):
    found = {d["scheme"]: d for d in orjson.loads(runner.invoke(cli, ["devices", "--json"]).stdout_bytes)}
    assert found["aoa"]["kind"] == "optical" and found["synth"]["realtime_capable"] is True
    assert {o["name"] for o in found["bvh"]["options"]} >= {"realtime", "loop", "limit"}


def imported_modules(*args):
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "mocapctl", *args],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-2000:]
    mods = set()
    for line in res.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            mods.add(line.rsplit("|", 1)[1].strip())
    assert mods, "no -X importtime output"
    return mods


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["capture", "--help"],
                                  ["info", "--help"], ["devices", "--help"]])
def test_help_and_version_import_nothing_heavy(args):
    mods = imported_modules(*args)
    heavy = sorted(m for m in mods if m.split(".")[0] in HEAVY)
    assert heavy == []
