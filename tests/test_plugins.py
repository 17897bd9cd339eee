"""One broken plugin breaks nothing else (issue 12, case 11).

A fake distribution (a ``.dist-info`` folder with ``entry_points.txt`` on
``sys.path``) registers a driver whose module raises at import, a command
entry point that is not a click command, and one that calls ``sys.exit(7)``
at import. Each gets a placeholder entry with its error; the rest works.
"""

from __future__ import annotations

import os

import orjson
import pytest

from tests.support.cli import run_mocapctl
from tests.support.paths import ROOT

ENTRY_POINTS = """\
[mocapctl.drivers]
boom = fakeplug_boom:Device
notadevice = fakeplug_cmds:not_a_command

[mocapctl.commands]
notcmd = fakeplug_cmds:not_a_command
exits = fakeplug_exit:cmd
"""


@pytest.fixture
def plugins(tmp_path):
    info = tmp_path / "fakeplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fakeplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    (tmp_path / "fakeplug_boom.py").write_text("raise RuntimeError('driver exploded\\x1b[2J')\n")
    (tmp_path / "fakeplug_cmds.py").write_text("not_a_command = 42\n")
    (tmp_path / "fakeplug_exit.py").write_text("import sys\nsys.exit(7)\n")
    return {"PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}


def test_devices_lists_the_others_and_the_broken_driver_with_its_error(plugins):
    r = run_mocapctl("devices", "--json", env_extra=plugins)
    assert r.returncode == 0, r.stderr.decode()
    found = {d["scheme"]: d for d in orjson.loads(r.stdout)}
    assert {"bvh", "synth", "boom", "notadevice"} <= set(found)
    assert found["bvh"]["error"] is None
    assert "RuntimeError: driver exploded" in found["boom"]["error"]
    assert "\x1b" not in found["boom"]["error"]  # escaped
    assert "not a device driver" in found["notadevice"]["error"]
    text = run_mocapctl("devices", env_extra=plugins)
    assert text.returncode == 0 and b"unavailable: boom: the driver" in text.stdout


def test_capture_from_a_broken_driver_is_one_line_and_exit_1(plugins):
    r = run_mocapctl("capture", "-d", "boom:x", env_extra=plugins)
    assert r.returncode == 1
    assert r.stderr.decode().startswith("mocapctl: error: boom: the driver fakeplug_boom:Device failed "
                                        "to load: RuntimeError: driver exploded")
    ok = run_mocapctl("capture", "-d", "synth:walk", "-n", "2", env_extra=plugins)
    assert ok.returncode == 0, ok.stderr.decode()


def test_help_lists_broken_commands_as_placeholders(plugins):
    r = run_mocapctl("--help", env_extra=plugins)
    out = r.stdout.decode()
    assert r.returncode == 0, r.stderr.decode()
    assert "capture" in out and "notcmd" in out and "exits" in out
    assert "plugin failed to load" in out
    run = run_mocapctl("exits", env_extra=plugins)
    assert run.returncode == 1 and b"it called sys.exit(7)" in run.stderr
    run = run_mocapctl("notcmd", env_extra=plugins)
    assert run.returncode == 1 and b"is a int, not a click command" in run.stderr
    assert run_mocapctl("info", str(ROOT / "data" / "walk.bvh"), env_extra=plugins).returncode == 0
