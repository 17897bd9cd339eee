"""Test helpers import one way: ``from tests.support.<module> import ...``; no test imports another.

Every import in tests/ (the test modules, tests/support/, the fuzz and bench
scripts, and Python source handed to a subprocess as a string) is read with
``ast``: none names a test module or conftest, and none reaches a helper
through a folder of tests/ on sys.path (``import targets``, ``from conftest
import ...``). Bench scripts may import their own folder's ``common`` and
each other (they run as ``python tests/bench/bench_x.py``).
"""

from __future__ import annotations

import ast
import re

import pytest

from tests.support.paths import ROOT

TESTS = ROOT / "tests"
SOURCES = sorted(p for p in TESTS.rglob("*.py") if "regressions" not in p.parts)
#: what a folder of tests/ holds, by the name it would import as if that folder were on sys.path
LOCAL = {folder: {p.stem for p in folder.glob("*.py")} | {p.name for p in folder.iterdir() if p.is_dir()}
         for folder in (TESTS, TESTS / "bench", TESTS / "fuzz", TESTS / "support")}


def imported(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, module) of every import statement, at any depth (lazy ones too)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):  # a relative one keeps its dots
            out.append((node.lineno, "." * node.level + (node.module or "")))
    return out


def embedded_sources(tree: ast.AST) -> list[ast.AST]:
    """The import lines of string constants (``python -c`` sources, templates to ``.format``)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and "import " in node.value:
            for i, line in enumerate(node.value.splitlines()):
                if re.match(r"\s*(from|import) ", line):
                    try:
                        one = ast.parse(line.strip())
                    except SyntaxError:  # prose that happens to start so
                        continue
                    out.append(ast.increment_lineno(one, node.lineno + i - 1))
    return out


def wrong(path, module: str) -> str | None:
    top = module.split(".")[0]
    if module.startswith("."):
        return "a relative import (write tests.support.<module>)"
    if top == "tests":
        if module == "tests.conftest" or module.startswith("tests.test_"):
            return "imports a test module"
        if module not in ("tests", "tests.support") and not module.startswith("tests.support."):
            return "a helper outside tests.support"
        return None
    if path.parent == TESTS / "bench" and top in LOCAL[TESTS / "bench"]:
        return None  # bench scripts: common and each other, from their own folder
    for folder, names in LOCAL.items():
        if top in names:
            return f"imports {top!r} through {folder.relative_to(ROOT)}/ on sys.path"
    return None


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(TESTS)))
def test_imports_of_test_code_run_one_way(path):
    tree = ast.parse(path.read_text(), str(path))
    bad = [f"{path.relative_to(ROOT)}:{line}: {module}: {why}"
           for t in [tree, *embedded_sources(tree)]
           for line, module in imported(t) if (why := wrong(path, module))]
    assert not bad, "\n".join(bad)


def test_the_check_sees_each_wrong_import():
    """The rule above is not vacuous: each way of reaching a helper it forbids is caught."""
    test_file = TESTS / "test_example.py"
    for module in ("tests.test_fk", "tests.conftest", "conftest", "test_fuzz", "streams", "paths",
                   "run_fuzz", "tests.paths", "tests.fuzz.run_fuzz", ".support"):
        assert wrong(test_file, module), module
    for module in ("tests.support.paths", "tests.support", "numpy", "formats.stream", "hal"):
        assert wrong(test_file, module) is None, module
    assert wrong(TESTS / "bench" / "bench_x.py", "common") is None
    assert wrong(test_file, "common")  # only a bench script may
    source = ('CODE = """\nimport sys\nsys.path.insert(0, {root!r})\n'
              + "from tests." + 'test_fk import mechanical\n"""')  # in pieces, not to trip the check itself
    found = [(line, m) for t in embedded_sources(ast.parse(source)) for line, m in imported(t)]
    assert found == [(2, "sys"), (4, "tests.test_fk")]
