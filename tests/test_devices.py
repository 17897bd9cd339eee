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


def test_every_builtin_driver_is_listed_with_every_option_it_takes(runner):
    from hal.options import COMMON_OPTIONS
    from hal.registry import BUILTIN, driver_class

    text = runner.invoke(cli, ["devices"]).output
    found = {d["scheme"]: d for d in orjson.loads(runner.invoke(cli, ["devices", "--json"]).stdout_bytes)}
    assert set(found) >= set(BUILTIN) and len(BUILTIN) >= 6  # bvh asf aoa trc c3d synth, at least
    blocks: dict[str, list[str]] = {}  # the lines under each "scheme  (origin)" line
    under: list[str] = []
    for line in text.splitlines():
        if line.startswith(" "):
            under.append(line.strip())
        else:
            under = blocks[line] = []
    for scheme in BUILTIN:
        options = driver_class(scheme).all_options()
        assert options[:len(COMMON_OPTIONS)] == COMMON_OPTIONS and len(options) > len(COMMON_OPTIONS)
        assert found[scheme]["error"] is None
        assert [o["name"] for o in found[scheme]["options"]] == [o.name for o in options]
        assert [o["type"] for o in found[scheme]["options"]] == [o.type.__name__ for o in options]
        listed = [line.split("=")[0] for line in blocks[f"{scheme}  (builtin)"][3:]]
        assert listed == [o.name for o in options]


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
