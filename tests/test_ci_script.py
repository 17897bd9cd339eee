""".ci/run says, before the tests, which numpy, numba and scipy they ran with: the libraries
whose last bits a float check may see (tests/support/checksums.py), so a CI log that fails
on one names them."""

from __future__ import annotations

import shlex
import subprocess
import sys

import numba
import numpy
import scipy

from tests.support.paths import ROOT


def test_ci_prints_the_numpy_numba_and_scipy_versions_before_pytest():
    lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    versions = [i for i, line in enumerate(lines) if not line.lstrip().startswith("#")
                and all(f"{m}.__version__" in line for m in ("numpy", "numba", "scipy"))]
    tests = [i for i, line in enumerate(lines) if not line.lstrip().startswith("#") and "pytest" in line.split()]
    assert versions, ".ci/run prints no line with the numpy, numba and scipy versions"
    assert tests and versions[0] < tests[-1], "the versions are printed after pytest runs"
    argv = shlex.split(lines[versions[0]])
    assert argv[:2] == ["python", "-c"], f"not one python -c command: {lines[versions[0]]!r}"
    done = subprocess.run([sys.executable, "-c", argv[2]], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = done.stdout.strip()
    assert len(out.splitlines()) == 1
    for name, module in (("numpy", numpy), ("numba", numba), ("scipy", scipy)):
        assert f"{name} {module.__version__}" in out, out
