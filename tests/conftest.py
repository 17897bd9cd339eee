"""Shared fixtures: the real-world corpus, a CliRunner, subprocess pipelines."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import CORPUS, DATA, ROOT  # noqa: F401 (tests import them from here)


def corpus_files(pattern: str) -> list[Path]:
    """Corpus files matching ``pattern`` (empty when the corpus is absent)."""
    return sorted(CORPUS.glob(pattern)) if CORPUS.is_dir() else []


@pytest.fixture
def corpus() -> Path:
    """``../shared/corpus`` (or $MOCAPCTL_CORPUS); the test is skipped when it is absent."""
    if not CORPUS.is_dir():
        pytest.skip(f"real-world corpus not found at {CORPUS}")
    return CORPUS


@pytest.fixture
def runner():
    from click.testing import CliRunner

    return CliRunner()


def mocapctl_argv(*args: str) -> list[str]:
    """argv that runs this checkout's mocapctl in a subprocess."""
    return [sys.executable, "-m", "mocapctl", *args]


@pytest.fixture
def run_cli():
    """Run ``mocapctl ARGS`` as a real process: ``run_cli("info", "-", input=b"...")``."""

    def run(*args: str, input: bytes | None = None, timeout: float = 120, **kw):
        env = dict(os.environ)
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        return subprocess.run(mocapctl_argv(*args), input=input, capture_output=True,
                              timeout=timeout, env=env, **kw)

    return run


@pytest.fixture
def shell():
    """Run a shell pipeline in which ``mocapctl`` is this checkout's CLI."""

    def run(command: str, timeout: float = 180, cwd=None):
        env = dict(os.environ)
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        prelude = f'mocapctl() {{ "{sys.executable}" -m mocapctl "$@"; }}\n'
        return subprocess.run(["bash", "-o", "pipefail", "-c", prelude + command],
                              capture_output=True, timeout=timeout, env=env, cwd=cwd or ROOT)

    return run
