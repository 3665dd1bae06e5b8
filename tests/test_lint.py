"""Linters: ruff over the packages, the cross-package tests and the benchmarks; shell syntax."""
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
def test_ruff_package_sources():
    """Every package (its sources with type hints, its tests) passes the ruff configuration."""
    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           str(ROOT / 'ros2_ws' / 'src')], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _ruff_codes(source, filename):
    """Rule codes ruff reports for ``source`` as if it were the repository file ``filename``."""
    import json

    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           '--output-format', 'json', '--stdin-filename', filename, '-'],
                          input=source, capture_output=True, text=True, cwd=ROOT)
    return sorted({d['code'] for d in json.loads(proc.stdout)})


@pytest.mark.linter
@pytest.mark.parametrize('package', ['trt_common', 'trt_sim', 'trt_control', 'trt_bridge',
                                     'trt_bringup'])
def test_a_package_function_without_type_hints_fails_ruff(package):
    """ANN is enforced on package sources: unannotated parameters and returns are findings."""
    source = '"""A module."""\n\n\ndef scale(x, k=2.0):\n    """Scale."""\n    return x * k\n'
    codes = _ruff_codes(source, f'ros2_ws/src/{package}/{package}/new_module.py')
    assert {'ANN001', 'ANN201'} <= set(codes), codes
    annotated = source.replace('scale(x, k=2.0)', 'scale(x: float, k: float = 2.0) -> float')
    assert _ruff_codes(annotated, f'ros2_ws/src/{package}/{package}/new_module.py') == []
    assert _ruff_codes(source, f'ros2_ws/src/{package}/test/test_new.py') == []


@pytest.mark.linter
def test_shell_scripts_parse():
    """The set-up and test scripts are valid bash."""
    for script in ('scripts/setup', 'scripts/test', 'scripts/env.sh', '.ci/run',
                   'docker/entrypoint.sh'):
        proc = subprocess.run(['bash', '-n', str(ROOT / script)], capture_output=True, text=True)
        assert proc.returncode == 0, f'{script}: {proc.stderr}'
