"""Linters for this package: ruff (pycodestyle, pyflakes, pydocstyle) at 99 columns."""
import pathlib
import subprocess
import sys

import pytest


@pytest.mark.linter
def test_ruff():
    """The package passes the workspace's ruff configuration (ruff.toml at the repo root)."""
    pkg = pathlib.Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache', str(pkg)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
