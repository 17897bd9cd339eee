"""Imports run one way: formats <- hal <- mocapctl, and inside mocapctl library <- commands/.

Lazy imports inside functions count too: every ``import``/``from`` line is read,
wherever it stands (docs/architecture.md).
"""

from __future__ import annotations

import re

import pytest

from tests.support.paths import ROOT

IMPORT = re.compile(r"^\s*(?:from|import)\s+([A-Za-z_][\w.]*)", re.M)


def _imports(folder: str):
    for path in sorted((ROOT / folder).rglob("*.py")):
        for m in IMPORT.finditer(path.read_text(encoding="utf-8")):
            line = path.read_text(encoding="utf-8").count("\n", 0, m.start()) + 1
            yield path.relative_to(ROOT), line, m.group(1)


@pytest.mark.parametrize("folder, forbidden", [
    ("formats", ("hal", "mocapctl")),
    ("hal", ("mocapctl",)),
])
def test_a_layer_never_imports_the_layers_above_it(folder, forbidden):
    upward = [f"{path}:{line}: {mod}" for path, line, mod in _imports(folder)
              if mod.split(".")[0] in forbidden]
    assert upward == [], "imports running up the layers:\n" + "\n".join(upward)


def test_mocapctl_library_modules_never_import_the_commands():
    upward = [f"{path}:{line}: {mod}" for path, line, mod in _imports("mocapctl")
              if mod.startswith("mocapctl.commands") and "commands" not in path.parts
              and path.name not in ("cli.py",)]
    assert upward == [], "library modules importing commands:\n" + "\n".join(upward)


def test_the_checker_sees_a_lazy_import(tmp_path):
    """The pattern catches an import indented inside a function, as the issue asks."""
    text = "def f():\n    from hal.device import Device\n    import mocapctl.files\n"
    assert [m.group(1) for m in IMPORT.finditer(text)] == ["hal.device", "mocapctl.files"]


#: the modules of mocapctl's library that know click: the CLI's edge and what its commands share
CLICK_EDGE = {"cli.py", "messages.py", "options.py", "signals.py"}


def test_only_the_cli_edge_and_the_commands_know_click():
    """``mocapctl batch`` runs a command through ``messages.run`` and learns its options in
    ``commands/batch.py``: no library package (batch/, raster/, filters/ ...) imports click."""
    knowing = [f"{path}:{line}" for path, line, mod in _imports("mocapctl")
               if mod.split(".")[0] == "click" and "commands" not in path.parts
               and not (len(path.parts) == 2 and path.name in CLICK_EDGE)]
    assert knowing == [], "library modules importing click:\n" + "\n".join(knowing)


#: who outside tests/ imports the plain-numpy FK (hal/kinematics/reference.py), and why: no one;
#: every caller runs the compiled kernels (hal.kinematics.forward, frame_positions)
REFERENCE_USERS: dict[str, str] = {}
REFERENCE_IMPORT = re.compile(r"^\s*(?:from\s+hal\.kinematics\.reference\s+import|import\s+hal\.kinematics\.reference"
                              r"|from\s+hal\.kinematics\s+import\s+(?:\([^)]*|[^\n]*)\breference\b)", re.M)


def test_the_fk_reference_is_imported_by_the_tests_alone():
    users = sorted({str(path.relative_to(ROOT)) for path in ROOT.rglob("*.py")
                    if path.relative_to(ROOT).parts[0] != "tests" and not path.relative_to(ROOT).parts[0].startswith(".")
                    and REFERENCE_IMPORT.search(path.read_text(encoding="utf-8"))})
    assert users == sorted(REFERENCE_USERS), "modules outside tests/ importing hal.kinematics.reference"


def test_the_reference_checker_sees_each_way_of_importing_it():
    for text in ("    from hal.kinematics.reference import forward\n", "import hal.kinematics.reference\n",
                 "from hal.kinematics import BLOCK, reference\n", "from hal.kinematics import (\n    forward, reference)\n"):
        assert REFERENCE_IMPORT.search(text), text
    assert not REFERENCE_IMPORT.search("from hal.kinematics import forward, frame_positions\n")
