"""Shared fixtures: the real-world corpus, a CliRunner, subprocess pipelines.

Only fixtures live here; the helpers they are built on are in tests/support/.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.support.cli import run_mocapctl, run_shell
from tests.support.paths import CORPUS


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


@pytest.fixture
def run_cli():
    """Run ``mocapctl ARGS`` as a real process: ``run_cli("info", "-", input=b"...")``."""
    return run_mocapctl


@pytest.fixture
def shell():
    """Run a shell pipeline in which ``mocapctl`` is this checkout's CLI."""
    return run_shell
