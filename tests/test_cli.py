"""The ``trt`` console script: help, version, JSON output and clear errors on bad input."""
import json
import shutil
import subprocess

import pytest

import trt_bringup


def _trt(*args):
    exe = shutil.which('trt')
    assert exe, 'trt is not on PATH: source scripts/env.sh after scripts/setup'
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)


def test_installed_under_lib_for_ros2_run():
    """The console script sits in lib/<package>/ (where `ros2 run` looks), not only bin/."""
    assert shutil.which('trt').endswith('lib/trt_bringup/trt')


def test_help_lists_usage():
    proc = _trt('--help')
    assert proc.returncode == 0
    assert 'usage: trt' in proc.stdout and '--json' in proc.stdout


def test_version():
    proc = _trt('--version')
    assert proc.returncode == 0
    assert proc.stdout.strip() == f'trt {trt_bringup.__version__}'


@pytest.mark.parametrize('where', ['before', 'after'])
def test_json_is_one_object(where):
    args = ['--json', 'info'] if where == 'before' else ['info', '--json']
    proc = _trt(*args)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    info = json.loads(lines[0])
    assert info['trt_version'] == trt_bringup.__version__
    assert info['ros_automatic_discovery_range'] == 'LOCALHOST'


def test_text_output_is_not_json():
    proc = _trt('info')
    assert proc.returncode == 0
    assert proc.stdout.startswith('trt_version: ')


def test_unknown_subcommand_fails_clearly():
    proc = _trt('frobnicate')
    assert proc.returncode == 2
    assert "invalid choice: 'frobnicate'" in proc.stderr


def test_bad_option_fails_clearly():
    proc = _trt('info', '--no-such-option')
    assert proc.returncode == 2
    assert 'unrecognized arguments: --no-such-option' in proc.stderr


def test_no_subcommand_fails_clearly():
    proc = _trt()
    assert proc.returncode == 2
    assert 'required: COMMAND' in proc.stderr


def test_ros2_run_stand_in_starts_the_installed_executable():
    """`ros2 run PKG EXE` (the wheel install's stand-in) runs install/PKG/lib/PKG/EXE."""
    ros2 = shutil.which('ros2')
    proc = subprocess.run([ros2, 'run', 'trt_sim', 'plant', '--ros-args', '-p', 'mode:=bogus'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "mode: expected 'lockstep' or 'realtime', got 'bogus'" in proc.stderr
    missing = subprocess.run([ros2, 'run', 'trt_sim', 'nope'], capture_output=True, text=True)
    assert missing.returncode == 2 and "no executable 'nope'" in missing.stderr


def test_text_output_prints_records_and_empty_values_readably():
    """Nested results read as lines, not Python reprs (a metric's mode changes, say)."""
    from trt_bringup.cli import format_text

    text = format_text({'controller': {
        'changes': [{'t_s': 0.33, 'mode': 'active'}, {'t_s': 12.0, 'mode': 'failsafe'}],
        'failsafe_entries_t_s': [], 'modes': {}, 'peak': [1.5, 2.0]}})
    assert text.splitlines() == ['controller:', '  changes:', '    - t_s 0.33, mode active',
                                 '    - t_s 12, mode failsafe', '  failsafe_entries_t_s: (none)',
                                 '  modes: (none)', '  peak: 1.5 2']
    assert '{' not in text and '[' not in text


def _summary(complete, warnings=()):
    return {'scenario': 'hover', 'out_dir': 'runs/x', 'sim_time_s': 1.0, 'wall_time_s': 0.5,
            'realtime_factor': 2.0, 'metrics': {}, 'complete': complete,
            'warnings': list(warnings)}


@pytest.mark.parametrize('as_json', [False, True])
def test_a_run_report_prints_warns_and_sets_the_exit_status(monkeypatch, capsys, as_json):
    """``trt fly``'s Report: the table or one JSON object, warnings on stderr, 1 if incomplete."""
    from trt_bringup import cli
    from trt_bringup import fly as fly_mod

    argv = ['fly', 'hover', '--out', 'unused'] + (['--json'] if as_json else [])
    monkeypatch.setattr(fly_mod, 'fly', lambda *a, **k: _summary(True))
    assert cli.main(argv) == 0
    out, err = capsys.readouterr()
    assert (json.loads(out)['complete'] if as_json else 'x2.00 real time' in out) and not err
    monkeypatch.setattr(fly_mod, 'fly', lambda *a, **k: _summary(False, ['bag ends early']))
    assert cli.main(argv) == 1
    out, err = capsys.readouterr()
    assert err == 'trt fly: warning: bag ends early\n'
    assert json.loads(out)['warnings'] == ['bag ends early'] if as_json else 'complete' in out


def test_a_run_that_fails_is_one_error_line_and_status_1(monkeypatch, capsys):
    from trt_bringup import cli
    from trt_bringup import fly as fly_mod

    def fail(*args, **kwargs):
        raise RuntimeError('estimator exited with -9')
    monkeypatch.setattr(fly_mod, 'fly', fail)
    assert cli.main(['fly', 'hover']) == 1
    out, err = capsys.readouterr()
    assert err == 'trt fly: error: estimator exited with -9\n' and out == ''
