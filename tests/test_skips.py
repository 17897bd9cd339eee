"""A broken install fails the tests; it never turns them into skips.

A test may skip for what the project does not require: an optional extra
(``distributed``, the batch extra), a reference library of the test extra
(``ezc3d``), an outside tool (Chromium, oscdump, node), the real-world corpus.
It never skips because one of our own modules (``formats``, ``hal``,
``mocapctl``, ``tests``) or a core dependency (pyproject.toml's
``dependencies``) does not import: those are imported plainly, and an
ImportError is a failure. Every test source (tests/, tests/support/, tests/fuzz/) is
read with ``ast``.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re

from tests.support.paths import ROOT

OWN = {"formats", "hal", "mocapctl", "tests"}
SOURCES = sorted(p for p in (ROOT / "tests").rglob("*.py") if "bench" not in p.parts)  # benches are no tests
IMPORT_ERRORS = {"ImportError", "ModuleNotFoundError"}


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def core_dependencies() -> set[str]:
    """pyproject.toml's ``dependencies``, as distribution names (normalised)."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    block = re.search(r"^dependencies = \[(.*?)^\]", text, re.M | re.S).group(1)
    return {_normal(re.match(r"[A-Za-z0-9._-]+", spec).group()) for spec in re.findall(r'"([^"]+)"', block)}


def required_modules() -> set[str]:
    """Top-level import names that must import: ours, and those of the core dependencies
    (by the installed distributions' own lists, and by their names as a fallback)."""
    core = core_dependencies()
    names = OWN | {d.replace("-", "_") for d in core}
    for module, dists in importlib.metadata.packages_distributions().items():
        if any(_normal(d) in core for d in dists):
            names.add(module)
    return names


def _imported_top(node: ast.AST) -> set[str]:
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Import):
            out |= {a.name.split(".")[0] for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
            out.add(n.module.split(".")[0])
    return out


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(k, ast.Name) and k.id in IMPORT_ERRORS for k in kinds)


def skips_on_import(tree: ast.AST, required: set[str]) -> list[tuple[int, str]]:
    """(line, what is wrong) for each skip on a module that must import, and each skip on an
    optional one that does not say why."""
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "importorskip" and node.args and isinstance(node.args[0], ast.Constant)):
            module = node.args[0].value
            if module.split(".")[0] in required:
                found.append((node.lineno, f"importorskip({module!r}): ours or a core dependency, import it"))
            elif not any(k.arg == "reason" for k in node.keywords):
                found.append((node.lineno, f"importorskip({module!r}) without a reason (what to install)"))
        elif isinstance(node, ast.Try) and any(_catches_import_error(h) for h in node.handlers if h.type):
            caught = {m for stmt in node.body for m in _imported_top(stmt)} & required
            if caught:
                found.append((node.lineno, f"an ImportError of {sorted(caught)} is caught: import it plainly"))
    return sorted(found)


def test_the_core_dependencies_are_read_from_pyproject():
    core = core_dependencies()
    assert {"numpy", "numba", "click", "c3d"} <= core
    assert "distributed" not in core and "ezc3d" not in core  # extras: they may skip
    assert {"c3d", "numpy", "formats"} <= required_modules()


def test_no_test_skips_when_our_modules_or_a_core_dependency_do_not_import():
    required = required_modules()
    wrong = [f"{path.relative_to(ROOT)}:{line}: {why}"
             for path in SOURCES for line, why in skips_on_import(ast.parse(path.read_text(encoding="utf-8")), required)]
    assert not wrong, "\n".join(wrong)


def test_the_check_sees_each_kind_of_skip():
    source = '''
import pytest
bvh = pytest.importorskip("formats.bvh")
lib = pytest.importorskip("c3d")
ref = pytest.importorskip("ezc3d")
ok = pytest.importorskip("ezc3d", reason="pip install ezc3d")
try:
    import numba
except ImportError:
    pytest.skip("no numba")
try:
    import distributed
except ModuleNotFoundError:
    pytest.skip("pip install 'mocapctl[batch]'")
'''
    lines = [line for line, _ in skips_on_import(ast.parse(source), required_modules())]
    assert lines == [3, 4, 5, 7]
