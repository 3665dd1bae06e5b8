"""``trt fly`` on bad input and under faults: one-line errors, supervision, honest exits.

Each fault is injected for real: an alias-bomb file, a 50 MB scenario, a vehicle file with a
syntax error, bad numbers and output directories, a SIGKILL of the ``--processes`` parent, a
node killed from outside, a file-size limit that fails the recorder's writes (as a full disk
does), Ctrl-C while a node starts.
"""

import json
import os
import pathlib
import resource
import shutil
import signal
import subprocess
import sys
import time

import pytest

from trt_bringup import checks as checks_mod
from trt_bringup import cli
from trt_bringup import fly as fly_mod

TRT = shutil.which('trt')


def _bomb(path):
    """A "billion laughs" scenario of a few hundred bytes (10^9 strings once expanded)."""
    lines = ['duration_s: 10', 'segments: []',
             'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        p, c = chr(96 + i), chr(97 + i)
        lines.append(f'{c}: &{c} [' + ','.join([f'*{p}'] * 10) + ']')
    path.write_text('\n'.join(lines) + '\n')
    return path


def _big(path):
    """A valid-looking 50 MB scenario."""
    seg = '  - {channel: roll_deg, shape: sine, t0: 1, t1: 2, amplitude: 0.1}\n'
    with open(path, 'w') as fh:
        fh.write('duration_s: 10\nsegments:\n')
        fh.write(seg * (50_000_000 // len(seg)))
    return path


def _files(tmp_path):
    """The bad scenario files, by name: ``(path, words the error must contain)``."""
    big_int = tmp_path / 'bigint.yaml'
    big_int.write_text('duration_s: 1' + '0' * 400 + '\nsegments: []\n')
    syntax = tmp_path / 'syntax.yaml'
    syntax.write_text('duration_s: 10\nsegments:\n  - {channel: roll_deg, shape: sine\n t0: 1}\n')
    return {
        'alias bomb': (_bomb(tmp_path / 'bomb.yaml'), ['bomb.yaml: line ', 'aliases expanded']),
        '50 MB': (_big(tmp_path / 'big.yaml'), ['big.yaml: larger than 1,000,000 bytes']),
        'integer beyond float': (big_int, ['duration_s must be finite', '401 digits']),
        'syntax error': (syntax, ['syntax.yaml:4:4: not valid YAML']),
    }


BAD_OPTIONS = {
    'duration 1e300': (['--duration', '1e300'], '--duration must be at most 86400 s'),
    'duration inf': (['--duration', 'inf'], '--duration must be a finite number'),
    'duration nan': (['--duration', 'nan'], '--duration must be a finite number'),
    'duration negative': (['--duration', '-1'], '--duration must be a finite number'),
    'seed -1': (['--seed', '-1'], '--seed must be an integer from 0 to 2147483647, got -1'),
    'kill composed': (['--kill', 'estimator@1'], '--kill needs --processes'),
    'processes with dds': (['--processes', '--dds'], '--dds is for the composed graph'),
}


@pytest.fixture
def nothing_starts(monkeypatch):
    """Fail the test if a graph would start (composed or processes)."""
    def refuse(*args, **kwargs):
        raise AssertionError('a graph was started')
    monkeypatch.setattr(fly_mod, '_fly_composed', refuse)
    monkeypatch.setattr(fly_mod, '_fly_processes', refuse)


def _refused(capsys, argv, words, cwd):
    """``trt fly`` in-process: status 2, one error line with ``words``, nothing written."""
    before = sorted(p.name for p in cwd.iterdir())
    assert cli.main(['fly', *argv]) == 2
    out, err = capsys.readouterr()
    assert out == '' and err.count('\n') == 1 and err.startswith('trt fly: error: '), err
    assert len(err) < 400
    for w in words:
        assert w in err, err
    assert sorted(p.name for p in cwd.iterdir()) == before


@pytest.mark.parametrize('case', ['alias bomb', '50 MB', 'integer beyond float',
                                  'syntax error'])
def test_a_bad_scenario_file_is_refused_before_anything(tmp_path, monkeypatch, capsys,
                                                        nothing_starts, case):
    path, words = _files(tmp_path)[case]
    monkeypatch.chdir(tmp_path)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    _refused(capsys, [str(path), '--processes'], words, tmp_path)
    _refused(capsys, [str(path), '--out', str(tmp_path / 'run')], words, tmp_path)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100_000   # [kB]


@pytest.mark.parametrize('case', sorted(BAD_OPTIONS))
def test_bad_numbers_and_options_are_refused_before_anything(tmp_path, monkeypatch, capsys,
                                                             nothing_starts, case):
    args, message = BAD_OPTIONS[case]
    monkeypatch.chdir(tmp_path)
    _refused(capsys, ['hover', *args, '--out', str(tmp_path / 'run')], [message], tmp_path)
    _refused(capsys, ['hover', *args], [message], tmp_path)           # (default runs/...)


def test_bad_output_directories_are_refused_before_anything(tmp_path, monkeypatch, capsys,
                                                            nothing_starts):
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'afile').write_text('x')
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'old.txt').write_text('x')
    for out, words in ((tmp_path / 'afile', ['afile: exists and is not a directory']),
                       (tmp_path / 'afile' / 'sub', ['afile is not a directory']),
                       (pathlib.Path('/proc/trt-fly/run'),
                        ['--out /proc/trt-fly/run: cannot create or write /proc/trt-fly']),
                       (tmp_path / 'full', ['full exists and is not empty'])):
        _refused(capsys, ['hover', '--out', str(out)], words, tmp_path)
    assert not pathlib.Path('/proc/trt-fly').exists()


def test_an_output_directory_that_takes_no_file_is_refused_and_removed(tmp_path, monkeypatch):
    """A read-only place (the probe write fails): refused, and the directories made go again."""
    real = pathlib.Path.write_bytes

    def read_only(self, data):
        if self.name == '.trt-fly-write-check':
            raise OSError(30, 'Read-only file system', str(self))
        return real(self, data)
    monkeypatch.setattr(pathlib.Path, 'write_bytes', read_only)
    with pytest.raises(ValueError, match=r'cannot create or write .*: Read-only file system'):
        fly_mod.prepare_out_dir(tmp_path / 'a' / 'b')
    assert sorted(tmp_path.iterdir()) == []
    monkeypatch.setattr(pathlib.Path, 'write_bytes', real)
    assert fly_mod.prepare_out_dir(tmp_path / 'a' / 'b').is_dir()
    assert list((tmp_path / 'a' / 'b').iterdir()) == []


def test_the_seed_range_is_the_plants():
    from trt_sim.plant_node import PARAM_SPECS

    assert PARAM_SPECS['seed'][2] == fly_mod.SEED_RANGE


def test_the_command_line_says_the_same_in_one_line(tmp_path):
    """The installed ``trt``: exit 2, one line on stderr, nothing in the directory."""
    bomb = _bomb(tmp_path / 'bomb.yaml')
    for argv in ([str(bomb)], ['hover', '--duration', 'inf'], ['hover', '--seed', '-1']):
        proc = subprocess.run([TRT, 'fly', *argv, '--out', str(tmp_path / 'run')], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and proc.stdout == ''
        assert proc.stderr.count('\n') == 1 and proc.stderr.startswith('trt fly: error: ')
        assert sorted(p.name for p in tmp_path.iterdir()) == ['bomb.yaml']


def test_a_vehicle_file_with_a_syntax_error_is_one_line(tmp_path):
    """``trt lqr --vehicle`` and the plant node: exit 2, file, line and column, no traceback."""
    bad = tmp_path / 'vehicle.yaml'
    bad.write_text('mass: 1.2\ninertia: [[1, 0],\n  x: : 3\n')
    expected = f'vehicle file {bad}:3:6: not valid YAML: expected the node content'
    proc = subprocess.run([TRT, 'lqr', '--vehicle', str(bad)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith(f'trt lqr: error: {expected}')
    assert proc.stderr.count('\n') == 1
    proc = subprocess.run([shutil.which('plant'), '--ros-args', '-p',
                           f'vehicle_config:={bad}'], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith(f'plant: error: {expected}')
    assert 'Traceback' not in proc.stderr


# ------------------------------------------------------------------ processes and faults

def _children(pid):
    """Live (not zombie) child processes of ``pid``: ``{pid: executable name}``."""
    out = {}
    for d in pathlib.Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / 'stat').read_text()
            argv = (d / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        state, ppid = stat.rsplit(')', 1)[1].split()[:2]
        if int(ppid) == pid and state != 'Z':
            exe = next((a for a in argv if b'/lib/trt_' in a), argv[0])
            out[int(d.name)] = os.path.basename(exe.decode())
    return out


def _alive(pid):
    try:
        state = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


def _wait(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.1)


def _bag_bytes(out):
    return sum(p.stat().st_size for p in out.glob('bag/*.mcap'))


@pytest.mark.ros
def test_a_child_of_a_killed_parent_ends(tmp_path):
    """trt_common.child: a SIGKILLed parent's child gets SIGTERM from the kernel."""
    code = ('import subprocess, sys\n'
            'from trt_common import child\n'
            'p = subprocess.Popen(child.command(["sleep", "600"]), process_group=0)\n'
            'print(p.pid, flush=True)\n'
            'p.wait()\n')
    parent = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    pid = int(parent.stdout.readline())
    _wait(lambda: 'sleep' in pathlib.Path(f'/proc/{pid}/cmdline').read_text(), 30, 'the exec')
    assert _alive(pid)
    parent.kill()
    parent.wait()
    _wait(lambda: not _alive(pid), 30, 'the orphan to end')
    # A launcher whose parent is not the one named (it died first) does not start the command.
    late = subprocess.run([sys.executable, '-m', 'trt_common.child', '1', '15', 'echo', 'ran'],
                          capture_output=True, text=True, timeout=60)
    assert late.returncode == 128 + 15 and late.stdout == ''


@pytest.mark.ros
def test_sigkill_of_the_processes_parent_ends_every_node(ros_env, tmp_path):
    """``trt fly --processes`` killed by SIGKILL: its six nodes end; the bag closes and stays."""
    out = tmp_path / 'run'
    proc = subprocess.Popen([TRT, 'fly', 'hover', '--processes', '--duration', '600', '--out',
                             str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=ros_env)
    try:
        _wait(lambda: _bag_bytes(out) > 50_000, 240, 'the flight to be recorded')
        nodes = _children(proc.pid)
        assert sorted(nodes.values()) == sorted(fly_mod.NODES), nodes
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        _wait(lambda: not any(_alive(p) for p in nodes), 60, 'the nodes to end')
    finally:
        proc.kill()
        proc.wait()
    size = _bag_bytes(out)
    from trt_bringup import bagio
    from trt_bringup.bag_repair import needs_repair
    assert not needs_repair(out / 'bag')                   # the recorder closed it (SIGTERM)
    assert bagio.bag_info(out / 'bag', auto_repair=False)['message_count'] > 0
    time.sleep(1.0)                                        # (nothing left to write it)
    assert _bag_bytes(out) == size


@pytest.mark.ros
def test_a_node_killed_from_outside_is_a_warning_and_exit_1(ros_env, tmp_path):
    """SIGKILL of the setpoint mapper mid-run: the run goes on, says so, and exits 1.

    Killed once the bag holds the start of the flight (50 kB: well under a second of the
    30 s flown), so the kill falls inside the run however fast the machine.
    """
    out = tmp_path / 'run'
    proc = subprocess.Popen([TRT, 'fly', 'hover', '--processes', '--duration', '30', '--out',
                             str(out), '--json'], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ros_env)
    try:
        _wait(lambda: _bag_bytes(out) > 50_000, 240, 'the flight to be recorded')
        mapper = [p for p, exe in _children(proc.pid).items() if exe == 'setpoint_mapper']
        assert len(mapper) == 1
        os.kill(mapper[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 1, stderr
    summary = json.loads(stdout)
    assert not summary['complete']
    [died] = summary['run']['died']
    assert died['node'] == 'setpoint_mapper' and died['returncode'] == -signal.SIGKILL
    assert 0.0 < died['t_sim_s'] < 30.0
    warning = f"setpoint_mapper died at t = {died['t_sim_s']:.3f} s (SIGKILL)"
    assert warning in summary['warnings'][0]
    assert f'trt fly: warning: {warning}' in stderr and 'Traceback' not in stderr
    assert summary['sim_time_s'] == pytest.approx(30.0)            # the others flew on
    assert (out / 'summary.json').is_file() and (out / 'trajectory.csv').is_file()


def _limited(nbytes):
    """``preexec_fn``: files of at most ``nbytes`` (a write past it fails with EFBIG)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


@pytest.mark.ros
def test_a_full_disk_during_the_flight_ends_it_and_says_so(ros_env, tmp_path):
    """The bag's writes fail (a file-size limit: EFBIG, as ENOSPC on a full disk).

    The recorder stops writing and keeps the bag as it was; the run ends there. Its outputs
    come from that bag, with the recorder's failure as a warning; or, where the bag must be
    indexed first and that write fails too (the file is at the limit), the run is one error
    line naming both. Either way: status 1, no traceback, and the bag reads afterwards.
    """
    from trt_bringup import bagio

    out = tmp_path / 'run'
    proc = subprocess.run([TRT, 'fly', 'hover', '--duration', '60', '--out', str(out),
                           '--json'], capture_output=True, text=True, env=ros_env,
                          timeout=600, preexec_fn=_limited(6_000_000))
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert 'Traceback' not in proc.stderr
    recorder = 'cannot write the bag'
    if proc.stdout.strip():
        summary = json.loads(proc.stdout)
        [w] = [w for w in summary['warnings'] if w.startswith('the recorder stopped writing')]
        assert recorder in w and 'File too large' in w
        assert f'trt fly: warning: {w}' in proc.stderr
        assert not summary['complete'] and 0 < summary['sim_time_s'] < 60
    else:
        [line] = [ln for ln in proc.stderr.splitlines() if ln.startswith('trt fly: error: ')]
        assert 'File too large (EFBIG)' in line and f'the recorder stopped: {recorder}' in line
    info = bagio.bag_info(out / 'bag')                  # (indexed here, where it can be)
    assert info['message_count'] > 1000 and 1.0 < info['duration_s'] < 60


@pytest.mark.ros
def test_a_disk_too_full_for_the_outputs_is_one_error_line(ros_env, tmp_path):
    """Writes fail for the bag and then for the outputs: one error line naming both."""
    out = tmp_path / 'run'
    proc = subprocess.run([TRT, 'fly', 'hover', '--duration', '20', '--out', str(out)],
                          capture_output=True, text=True, env=ros_env, timeout=300,
                          preexec_fn=_limited(1_000_000))
    assert proc.returncode == 1
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith('trt fly: error: ')]
    assert len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith('trt fly: error: writing ') and 'File too large (EFBIG)' in \
        lines[0]
    assert f'what was written is in {out}' in lines[0]
    assert 'before that the recorder stopped: cannot write the bag' in lines[0]
    assert 'Traceback' not in proc.stderr
    assert (out / 'bag').is_dir() and not (out / 'summary.json').exists()


def _mapped(pid, name):
    try:
        return name in pathlib.Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


@pytest.mark.ros
def test_ctrl_c_while_a_node_starts_or_runs_is_quiet(ros_env):
    """SIGINT while a node imports: status 130; while it spins: status 0; never a traceback.

    Spinning is when it answers a service request (before, a Ctrl-C is held until it has
    started, and gives 130).
    """
    import rclpy

    exe = shutil.which('setpoint_mapper')

    def start():
        # (a shell that runs tests in the background makes its children ignore SIGINT)
        return subprocess.Popen([exe], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, env=ros_env,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))

    p = start()
    _wait(lambda: _mapped(p.pid, '_multiarray_umath'), 60, 'numpy to load')  # importing
    p.send_signal(signal.SIGINT)
    output, _ = p.communicate(timeout=60)
    assert p.returncode == 130 and 'Traceback' not in output, output
    from graphtest import make_executor
    from rcl_interfaces.srv import ListParameters

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        probe = rclpy.create_node('probe', context=ctx)
        ex = make_executor(ctx, probe)
        client = probe.create_client(ListParameters, '/setpoint_mapper/list_parameters')
        p = start()
        assert client.wait_for_service(timeout_sec=120)
        answer = client.call_async(ListParameters.Request())    # answered once it spins
        ex.spin_until_future_complete(answer, timeout_sec=120)
        assert answer.done()
        p.send_signal(signal.SIGINT)
        output, _ = p.communicate(timeout=60)
    finally:
        rclpy.try_shutdown(context=ctx)
    assert p.returncode == 0 and 'Traceback' not in output, output


# ------------------------------------------------------------------ honest summaries

@pytest.fixture
def domain(ros_env, monkeypatch):
    """The in-process graph on the test's own DDS domain."""
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    return ros_env


@pytest.mark.ros
def test_the_start_up_failsafe_is_reported_as_such_and_a_clean_run_is_complete(domain,
                                                                               tmp_path):
    """Every flight starts in failsafe (calibration): said with its duration, not a warning."""
    from trt_bringup.fly_cli import render_table
    from trt_control.thrust_drag_ekf import ekf_config_from

    summary = fly_mod.fly('hover', out_dir=tmp_path / 'run', duration=2.0)
    c = summary['metrics']['controller']
    # The EKF calibrates on calibrate_samples IMU samples (one per control period, 300 Hz);
    # the controller is in failsafe until its first valid estimate, one period before.
    startup = (ekf_config_from().calibrate_samples - 1) / 300
    assert c['startup'] == {'duration_s': pytest.approx(startup, abs=0.01),
                            'modes': ['failsafe'], 'ended': True,
                            'stale_periods': c['startup']['stale_periods']}
    assert c['failsafe_episodes'][0]['phase'] == 'start-up'
    assert c['failsafe_episodes'][0]['end_s'] == pytest.approx(startup, abs=0.01)
    assert c['failsafe_s'] == pytest.approx(startup, abs=0.01)    # the start counts in all
    assert c['in_flight']['failsafe_s'] == 0.0 and c['failsafe_entries_t_s'] == []
    assert summary['complete'] and summary['warnings'] == []
    assert summary['checks'] == checks_mod.thresholds()
    assert f'start-up {startup:.2f} s in failsafe (until the first attitude)' in render_table(
        summary)


@pytest.mark.ros
def test_clipped_setpoints_are_said_before_the_flight_and_in_the_summary(domain, tmp_path):
    """A 1000 m altitude step and a 1e308 deg roll: said at load time, in the summary, exit 1."""
    bad = tmp_path / 'clipped.yaml'
    bad.write_text('duration_s: 3\naltitude_hold: true\nsegments:\n'
                   '  - {channel: altitude_m, shape: step, t0: 1, t1: 2, amplitude: 1000}\n'
                   '  - {channel: roll_deg, shape: sine, t0: 1.5, t1: 2.5, amplitude: 1e308}\n')
    out = tmp_path / 'run'
    proc = subprocess.run([TRT, 'fly', str(bad), '--out', str(out)], capture_output=True,
                          text=True, env=domain, timeout=300)
    assert proc.returncode == 1, proc.stderr[-2000:]
    err = proc.stderr
    alt = ("setpoint clipped: altitude_m: the scenario asks for 1001 m at t = 1 s, beyond the "
           "altitude knob's full scale (receiver.altitude_range_m 10 m in controller.yaml): "
           'flown as 10 m')
    assert err.index(f'trt fly: warning: {alt}') < err.index('sim s')    # before the flight
    summary = json.loads((out / 'summary.json').read_text())
    assert alt in summary['warnings'] and not summary['complete']
    roll = [w for w in summary['warnings'] if w.startswith('setpoint clipped: roll_deg: ')]
    assert len(roll) == 2 and all('e+30' in w and 'flown as ' in w for w in roll), roll
    assert {w.split('flown as ')[1] for w in roll} == {'17.19 deg', '-17.19 deg'}
    assert {(c['channel'], c['limit']) for c in summary['setpoint_clips']} >= {
        ('altitude_m', 10.0)}


@pytest.mark.ros
def test_a_stale_input_episode_is_a_warning_with_its_reason(domain, tmp_path):
    """NaN attitude for 0.5 s: failsafe in flight (reason attitude), warned, not complete."""
    summary = fly_mod.fly('hover', out_dir=tmp_path / 'run', duration=3.0,
                          faults=['attitude:nan@1.5-2.0'])
    c = summary['metrics']['controller']
    assert c['startup']['ended'] and c['in_flight']['failsafe_s'] > 0.4
    assert c['in_flight']['failsafe_reasons_s'].keys() == {'attitude'}
    assert [e['phase'] for e in c['failsafe_episodes']] == ['start-up', 'in flight']
    [w] = [w for w in summary['warnings'] if w.startswith('failsafe in flight for ')]
    assert '(attitude ' in w and 'entered at t = 1.5' in w and 'control periods' in w
    assert not summary['complete']


def test_a_check_can_be_tightened_or_loosened_and_a_bad_one_starts_nothing(
        tmp_path, monkeypatch, capsys, nothing_starts):
    monkeypatch.chdir(tmp_path)
    _refused(capsys, ['hover', '--check', 'max_bank=3'], ['--check: unknown check max_bank'],
             tmp_path)
    _refused(capsys, ['hover', '--check', 'max_attitude_deg=-1'],
             ['--check max_attitude_deg: expected a finite number >= 0 [deg], got -1.0'],
             tmp_path)
    _refused(capsys, ['hover', '--check', 'max_attitude_deg'], ['expected NAME=VALUE'],
             tmp_path)


@pytest.mark.ros
def test_a_tightened_hover_check_fails_the_run(domain, tmp_path, capfd):
    """The hover altitude check, tightened below what a 2 s hover drifts: warned, exit 1."""
    argv = ['fly', 'hover', '--duration', '2', '--out', str(tmp_path / 'run'), '--json',
            '--check', 'max_hover_altitude_change_m=0.000001']
    status = cli.main(argv)
    out, err = capfd.readouterr()
    assert status == 1, err[-2000:]
    summary = json.loads(out)
    [w] = summary['warnings']
    assert w.startswith('the hover changed altitude by up to ') and \
        '(max_hover_altitude_change_m)' in w
    assert summary['checks']['max_hover_altitude_change_m'] == 1e-6
    assert f'trt fly: warning: {w}' in err
