"""The tests docs/reliability.md names as its proof exist (a function, or a name a factory
made): a guarantee whose test was renamed or removed would be a promise nothing checks."""

from __future__ import annotations

import re

from tests.support.paths import ROOT

REFERENCE = re.compile(r"(test_\w+\.py)?::(test_\w+)")


def named_tests(text: str) -> list[tuple[str, str]]:
    """(file, test) for each ``file.py::test`` in ``text``; a bare ``::test`` is of the last file named
    before it on the same line."""
    out = []
    for line in text.splitlines():
        last = None
        for m in REFERENCE.finditer(line):
            last = m.group(1) or last
            if last is not None:
                out.append((last, m.group(2)))
    return out


def test_named_tests_read_a_bare_reference_as_of_the_file_named_before_it():
    line = "| x | `test_a.py::test_one`, `::test_two[p]`, `test_b.py::test_three` |"
    assert named_tests(line) == [("test_a.py", "test_one"), ("test_a.py", "test_two"), ("test_b.py", "test_three")]


def test_every_test_the_reliability_page_names_exists():
    text = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    named = named_tests(text)
    assert len(named) > 100
    missing = []
    for file, test in named:
        path = ROOT / "tests" / file
        source = path.read_text(encoding="utf-8") if path.exists() else ""
        if not re.search(rf"^(?:(?:async )?def {test}\(|{test} = )", source, re.M):  # or made by a factory
            missing.append(f"{file}::{test}")
    assert not missing, missing
