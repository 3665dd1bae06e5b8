"""Launch files compile, name only executables that exist, and use the shared parameters."""
import importlib
import pathlib
import py_compile
import re

import numpy as np
import pytest
import yaml

PKG = pathlib.Path(__file__).resolve().parents[1]
SRC = PKG.parent
LAUNCH_FILES = sorted((PKG / 'launch').glob('*.launch.py'))
#: Console scripts this package needs in setup.py (requested from the lead; until they are
#: added, the test checks that the target function exists).
PENDING = {('trt_bringup', 'pilot'): 'trt_bringup.pilot_node:main',
           ('trt_bringup', 'recorder'): 'trt_bringup.recorder_node:main'}


def _console_scripts(package):
    setup = (SRC / package / 'setup.py').read_text()
    return set(re.findall(r"'([\w-]+)\s*=\s*[\w.]+:\w+'", setup))


def test_there_are_launch_files():
    assert any(p.name == 'sim.launch.py' for p in LAUNCH_FILES)


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_compiles(path, tmp_path):
    py_compile.compile(str(path), cfile=str(tmp_path / 'x.pyc'), doraise=True)


class _Stub:
    """Records its arguments (stands in for the launch classes, not installed here)."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config(_Stub):
    def perform(self, context):
        return context[self.args[0]]


def _launch_modules(monkeypatch):
    """``launch``, ``launch_ros`` and ``ament_index_python`` stand-ins in ``sys.modules``."""
    import sys
    import types

    def module(name, **attrs):
        mod = types.ModuleType(name)
        mod.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, mod)

    module('launch', LaunchDescription=lambda entities: list(entities))
    module('launch.actions', DeclareLaunchArgument=_Stub, OpaqueFunction=_Stub)
    module('launch.substitutions', LaunchConfiguration=_Config)
    module('launch_ros')
    module('launch_ros.actions', Node=_Stub)
    module('ament_index_python')
    module('ament_index_python.packages',
           get_package_share_directory=lambda pkg: str(PKG))


def launched(monkeypatch, **arguments):
    """``{name: Node stand-in}`` that sim.launch.py starts for these launch arguments.

    Runs the launch description against stand-ins of the launch classes: the declared
    defaults, overridden by ``arguments``, are what ``LaunchConfiguration.perform`` returns.
    """
    _launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location('sim_launch', PKG / 'launch' / 'sim.launch.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    entities = mod.generate_launch_description()
    defaults = {e.args[0]: e.kwargs['default_value'] for e in entities
                if isinstance(e, _Stub) and 'default_value' in e.kwargs}
    assert defaults['params_file'] == str(PKG / 'config' / 'sim.yaml')
    opaque = [e for e in entities if 'function' in e.kwargs]
    assert len(opaque) == 1
    nodes = opaque[0].kwargs['function'](dict(defaults, **arguments))
    return {n.kwargs['name']: n for n in nodes}


def test_executables_exist(monkeypatch):
    for name, node in launched(monkeypatch).items():
        package, executable = node.kwargs['package'], node.kwargs['executable']
        if executable in _console_scripts(package):
            continue
        target = PENDING.get((package, executable))
        assert target, f'{name}: {package} has no console script {executable!r}'
        module, func = target.split(':')
        assert callable(getattr(importlib.import_module(module), func))


def test_shared_params_cover_every_node(monkeypatch):
    params = yaml.safe_load((PKG / 'trt_bringup' / 'config' / 'sim.yaml').read_text())
    nodes = launched(monkeypatch)
    assert set(nodes) == {'plant', 'estimator', 'controller', 'setpoint_mapper', 'pilot',
                          'recorder'}
    for name, node in nodes.items():
        assert 'ros__parameters' in params[name], name
        assert node.kwargs['parameters'][0].args == ('params_file',), name   # the shared file
    topics = params['recorder']['ros__parameters']['topics']
    assert all('=' in t and t.count('/') >= 3 for t in topics)


@pytest.mark.parametrize('name', ['hover', 'altitude', 'attitude'])
def test_launched_plant_starts_where_trt_fly_starts(monkeypatch, name):
    """The scenario's initial state reaches the launched plant as it reaches ``trt fly``'s."""
    from trt_bringup import fly, scenario

    nodes = launched(monkeypatch, scenario=name)
    plant = nodes['plant'].kwargs['parameters'][1]
    scn = scenario.load(name)
    want = fly.run_parameters(scn)['plant']
    for key in ('initial_position', 'initial_attitude_deg'):
        assert plant[key] == want[key], key
    assert plant['initial_position'][2] == scn.initial_position_m[2]
    assert nodes['pilot'].kwargs['parameters'][1] == {'scenario': name}


@pytest.mark.parametrize('pilot', ['true', 'false'])
@pytest.mark.parametrize('record', ['true', 'False', '0', '1'])
def test_the_plant_waits_for_every_other_launched_node(monkeypatch, pilot, record):
    """Period 0 goes out once every other launched node hears the plant.

    No node is waited for that is not launched (the plant would wait for ever).
    """
    from trt_sim.plant_node import node_names

    nodes = launched(monkeypatch, pilot=pilot, record=record)
    assert ('pilot' in nodes) == (pilot == 'true')
    assert ('recorder' in nodes) == (record in ('true', '1'))
    plant = nodes['plant'].kwargs['parameters'][1]
    assert sorted(node_names(plant['wait_for_nodes'])) == sorted(set(nodes) - {'plant'})
    assert plant.get('start_paused', False) == ('recorder' in nodes)   # the recorder resumes it
    assert plant['start_timeout_s'] > 0                     # a failed node cannot hold it for ever
    if 'recorder' in nodes:
        recorder = nodes['recorder'].kwargs['parameters'][1]
        assert recorder['resume_plant'] == '/plant/step'
        assert sorted(node_names(recorder['wait_for_nodes'])) == sorted(set(nodes) - {'recorder'})


def test_a_bad_flag_is_refused(monkeypatch):
    with pytest.raises(ValueError, match='record'):
        launched(monkeypatch, record='yes')


def _resolve(value, arguments):
    """A stand-in's parameter value with the launch configurations filled in."""
    if isinstance(value, _Config):
        return arguments[value.args[0]]
    if isinstance(value, dict):
        return {k: _resolve(v, arguments) for k, v in value.items()}
    return value


class _Probe:
    """A node of the test's own on the graph's domain: waits for a service, for sim time."""

    def __init__(self, domain):
        import rclpy
        from graphtest import make_executor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self._rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=int(domain))
        self.node = rclpy.create_node('launch_test', context=self.ctx)
        self.executor = make_executor(self.ctx, self.node)
        self.t_s = -1.0
        self.node.create_subscription(
            Clock, '/clock', lambda m: setattr(self, 't_s', m.clock.sec + 1e-9 * m.clock.nanosec),
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def wait(self, done, procs, what, timeout_s=120.0):
        """Spin until ``done()``; fail if a process exits or ``timeout_s`` passes."""
        from graphtest import spin_until

        def dead():
            return any(p.poll() is not None for p in procs)
        assert spin_until(self.executor, lambda: done() or dead(), timeout_s), \
            f'timed out waiting for {what}'
        assert done(), f'a process exited waiting for {what}'

    def spin_for(self, seconds):
        """Spin (hearing /clock) for ``seconds`` of wall time."""
        from graphtest import spin_until

        spin_until(self.executor, lambda: False, seconds)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.ctx)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('late', ['recorder', 'estimator'])
def test_emulated_launch_records_from_period_0_whoever_starts_last(monkeypatch, tmp_path, late):
    """The launched processes, one of them 3 s after the rest: the bag still starts at 0.

    ``ros2 launch`` is not installed here, so the test starts what the launch description
    names as ``ros2 launch`` would (each executable with the shared file and its own
    parameters). ``recorder``: the launch's recorder comes last (it holds the plant until it
    hears everyone). ``estimator``: ``record:=false`` with a recorder started before the
    launch (as ``ros2 bag record`` would be), the estimator last: without the plant's wait,
    lockstep would resend period 0 until the estimator came, and the bag would hold it twice.
    """
    import os
    import signal
    import subprocess

    from domains import next_domain

    from trt_bringup import bagio, fly, plot_cli
    from trt_msgs.srv import Step

    arguments = {'params_file': str(PKG / 'trt_bringup' / 'config' / 'sim.yaml'),
                 'scenario': 'hover', 'output': str(tmp_path / 'bag'),
                 'record': 'true' if late == 'recorder' else 'false', 'pilot': 'true'}
    nodes = launched(monkeypatch, **arguments)
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    procs = {}
    logs = {}

    def start(name, cmd):
        logs[name] = open(tmp_path / f'{name}.log', 'w')  # noqa: SIM115
        procs[name] = subprocess.Popen(cmd, env=env, stdout=logs[name],
                                       stderr=subprocess.STDOUT,
                                       preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                        signal.SIG_DFL))

    def launch(name):
        cmd = [fly._executable(name), '--ros-args', '-r', f'__node:={name}']
        for i, entry in enumerate(nodes[name].kwargs['parameters']):
            entry = _resolve(entry, arguments)
            if isinstance(entry, dict):
                path = tmp_path / f'{name}-{i}.yaml'
                path.write_text(yaml.safe_dump({name: {'ros__parameters': entry}}))
                entry = str(path)
            cmd += ['--params-file', entry]
        start(name, cmd)

    probe = _Probe(env['ROS_DOMAIN_ID'])
    try:
        if late == 'estimator':                        # `ros2 bag record` before the launch
            start('observer', [fly._executable('recorder'), '-o', arguments['output'],
                               '--ros-args', '--params-file', arguments['params_file']])
        for name in nodes:
            if name != late:
                launch(name)
        step = probe.node.create_client(Step, '/plant/step')
        probe.wait(step.service_is_ready, procs.values(), 'the plant')
        probe.spin_for(3.0)                             # the rest is up and waiting
        assert probe.t_s < 0                            # nothing has flown yet
        launch(late)
        probe.wait(lambda: probe.t_s >= 1.0, procs.values(), '1 s of sim time')
    finally:
        probe.close()
        order = [n for n in procs if n not in ('recorder', 'observer')]
        for name in order + [n for n in ('recorder', 'observer') if n in procs]:
            if procs[name].poll() is None:
                procs[name].send_signal(signal.SIGINT)
            try:
                procs[name].wait(timeout=20)
            except subprocess.TimeoutExpired:
                procs[name].kill()
                procs[name].wait()
        for f in logs.values():
            f.close()
    log = {n: (tmp_path / f'{n}.log').read_text() for n in procs}
    series = bagio.read_bag(tmp_path / 'bag', topics=(*plot_cli.PLOT_TOPICS, '/trt/imu'))
    imu = series['/trt/imu']
    assert len(imu) > 30, {n: t[-2000:] for n, t in log.items()}       # it flew
    assert float(imu.t[0]) == 0.0                                       # from period 0
    assert plot_cli.late_topics(series) == {}
    np.testing.assert_allclose(np.diff(imu.t), 1 / 300, atol=1e-6)      # each period once
