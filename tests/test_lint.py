"""Linters for the cross-package tests and the benchmarks (the packages carry their own)."""
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.linter
def test_ruff_tests_and_benchmarks():
    """tests/ and benchmarks/ pass the workspace's ruff configuration."""
    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           str(ROOT / 'tests'), str(ROOT / 'benchmarks')],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.linter
def test_shell_scripts_parse():
    """The set-up and test scripts are valid bash."""
    for script in ('scripts/setup', 'scripts/test', 'scripts/env.sh', '.ci/run',
                   'docker/entrypoint.sh'):
        proc = subprocess.run(['bash', '-n', str(ROOT / script)], capture_output=True, text=True)
        assert proc.returncode == 0, f'{script}: {proc.stderr}'
