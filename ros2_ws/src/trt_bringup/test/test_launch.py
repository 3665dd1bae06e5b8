"""Launch files compile, name only executables that exist, and use the shared parameters."""
import ast
import importlib
import pathlib
import py_compile
import re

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


def _nodes(path):
    """(package, executable, name) of every ``Node(...)`` call in a launch file."""
    out = []
    for call in ast.walk(ast.parse(path.read_text())):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node':
            kw = {k.arg: k.value.value for k in call.keywords
                  if isinstance(k.value, ast.Constant)}
            out.append((kw['package'], kw['executable'], kw.get('name')))
    return out


def test_there_are_launch_files():
    assert any(p.name == 'sim.launch.py' for p in LAUNCH_FILES)


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_compiles(path, tmp_path):
    py_compile.compile(str(path), cfile=str(tmp_path / 'x.pyc'), doraise=True)


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_executables_exist(path):
    for package, executable, _name in _nodes(path):
        if executable in _console_scripts(package):
            continue
        target = PENDING.get((package, executable))
        assert target, f'{path.name}: {package} has no console script {executable!r}'
        module, func = target.split(':')
        assert callable(getattr(importlib.import_module(module), func))


def test_shared_params_cover_every_node():
    params = yaml.safe_load((PKG / 'trt_bringup' / 'config' / 'sim.yaml').read_text())
    for path in LAUNCH_FILES:
        for _pkg, _exe, name in _nodes(path):
            assert 'ros__parameters' in params[name], name
    topics = params['recorder']['ros__parameters']['topics']
    assert all('=' in t and t.count('/') >= 3 for t in topics)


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
    module('launch.conditions', IfCondition=_Stub)
    module('launch.substitutions', LaunchConfiguration=_Config)
    module('launch_ros')
    module('launch_ros.actions', Node=_Stub)
    module('ament_index_python')
    module('ament_index_python.packages',
           get_package_share_directory=lambda pkg: str(PKG))


@pytest.mark.parametrize('name', ['hover', 'altitude', 'attitude'])
def test_launched_plant_starts_where_trt_fly_starts(monkeypatch, name):
    """The scenario's initial state reaches the launched plant as it reaches ``trt fly``'s."""
    from trt_bringup import fly, scenario

    _launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location('sim_launch', PKG / 'launch' / 'sim.launch.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    entities = mod.generate_launch_description()
    defaults = {e.args[0]: e.kwargs['default_value'] for e in entities
                if isinstance(e, _Stub) and 'default_value' in e.kwargs}
    assert defaults['params_file'] == str(PKG / 'config' / 'sim.yaml')
    opaque = [e for e in entities if 'function' in e.kwargs]
    nodes = {n.kwargs['name']: n for n in opaque[0].kwargs['function'](
        dict(defaults, scenario=name))}
    assert set(nodes) == {'plant', 'estimator', 'controller', 'setpoint_mapper', 'pilot',
                          'recorder'}
    plant = nodes['plant'].kwargs['parameters'][1]
    scn = scenario.load(name)
    want = fly.run_parameters(scn)['plant']
    for key in ('initial_position', 'initial_attitude_deg'):
        assert plant[key] == want[key], key
    assert plant['initial_position'][2] == scn.initial_position_m[2]
    assert nodes['pilot'].kwargs['parameters'][1] == {'scenario': name}
