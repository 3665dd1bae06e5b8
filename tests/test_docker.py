"""docker/Dockerfile's structure, read as text (there is no Docker engine to build it here).

Dependency layers before the source (each package.xml and requirements.txt copied alone, then
rosdep and pip, then ``COPY .``), a user that is not root, a default command that ends (one
``trt fly`` of a built-in scenario with a bounded duration, writing under a volume) and no
fixed ROS_DOMAIN_ID. The entry point and the default command are also run here, outside
Docker, through the same script.
"""

import json
import math
import os
import pathlib
import re
import shlex
import subprocess

import pytest
from source_imports import ROOT, packages

DOCKER = ROOT / 'docker'
DOCKERFILE = DOCKER / 'Dockerfile'
ENTRYPOINT = DOCKER / 'entrypoint.sh'
#: What may be copied before the source: the files that declare dependencies.
DEPENDENCY_FILES = ('requirements.txt', 'docker/constraints.txt')


def instructions(text=None):
    """The Dockerfile as ``[(KEYWORD, arguments)]`` (continuations joined, comments dropped)."""
    lines = (DOCKERFILE.read_text(encoding='utf-8') if text is None else text).splitlines()
    out, buf = [], ''
    for line in lines:
        if not buf and (not line.strip() or line.lstrip().startswith('#')):
            continue
        if buf and line.lstrip().startswith('#'):       # a comment inside a continuation
            continue
        if line.rstrip().endswith('\\'):
            buf += line.rstrip()[:-1] + ' '
            continue
        full = (buf + line).strip()
        buf = ''
        keyword, _, args = full.partition(' ')
        out.append((keyword.upper(), args.strip()))
    return out


def copy_sources(args):
    """Sources of a COPY instruction (flags such as ``--chown`` left out)."""
    if args.startswith('['):
        parts = json.loads(args)
    else:
        parts = [p for p in shlex.split(args) if not p.startswith('--')]
    return parts[:-1]


def index_of(instrs, keyword, pred):
    """Index of the first instruction ``keyword`` whose arguments satisfy ``pred``, else -1."""
    return next((i for i, (k, a) in enumerate(instrs) if k == keyword and pred(a)), -1)


def source_copy(instrs):
    """Index of ``COPY . <dest>`` (the whole source)."""
    return index_of(instrs, 'COPY', lambda a: copy_sources(a) == ['.'])


def test_dependency_layers_precede_the_source():
    """Each package.xml and requirements.txt alone, rosdep, pip; only then ``COPY .``."""
    instrs = instructions()
    src = source_copy(instrs)
    assert src > 0, 'no COPY . <dest> (the source) in docker/Dockerfile'
    before = [s for k, a in instrs[:src] if k in ('COPY', 'ADD') for s in copy_sources(a)]
    wanted = [f'ros2_ws/src/{p}/package.xml' for p in packages()] + ['requirements.txt']
    missing = [w for w in wanted if w not in before]
    assert not missing, f'not copied before the source: {missing}'
    extra = [s for s in before if s not in wanted and s not in DEPENDENCY_FILES]
    assert not extra, f'copied before the source but not a dependency declaration: {extra}'
    rosdep = index_of(instrs, 'RUN', lambda a: 'rosdep install' in a and '--from-paths' in a)
    pip = index_of(instrs, 'RUN', lambda a: 'pip install' in a and '-r requirements.txt' in a)
    last_xml = max(i for i, (k, a) in enumerate(instrs)
                   if k == 'COPY' and any(s.endswith('package.xml') for s in copy_sources(a)))
    req = index_of(instrs, 'COPY', lambda a: 'requirements.txt' in copy_sources(a))
    assert last_xml < rosdep < src, 'rosdep install must follow the package.xml COPYs'
    assert req < pip < src, 'pip install -r requirements.txt must follow its COPY'
    setup = index_of(instrs, 'RUN', lambda a: 'scripts/setup' in a)
    assert setup > src, 'scripts/setup runs on the copied source'


def test_build_context_leaves_out_local_trees():
    """.dockerignore keeps a checkout's venv and build trees out of ``COPY .``.

    The image's own ``.venv`` is made before the source is copied: a checkout's would replace
    it.
    """
    ignored = set((ROOT / '.dockerignore').read_text(encoding='utf-8').split())
    for path in ('.venv', 'ros2_ws/build', 'ros2_ws/install', 'ros2_ws/log', 'runs'):
        assert path in ignored, path


def test_runs_as_a_user():
    """The last USER is not root, and the build's later steps (pip, setup) run as it."""
    instrs = instructions()
    users = [(i, a.split(':')[0]) for i, (k, a) in enumerate(instrs) if k == 'USER']
    assert users, 'no USER instruction: the container would run as root'
    last_i, user = users[-1]
    assert user not in ('root', '0'), user
    setup = index_of(instrs, 'RUN', lambda a: 'scripts/setup' in a)
    pip = index_of(instrs, 'RUN', lambda a: 'pip install' in a and '-r requirements.txt' in a)
    assert last_i < pip < setup
    for k, a in instrs:                 # the directories COPY makes are the user's to write in
        if k == 'COPY':
            assert f'--chown={user}:' in a or f'--chown={user} ' in a, f'COPY {a}'


def test_default_command_ends():
    """CMD: one ``trt fly`` of a built-in scenario with a finite duration, under a volume."""
    instrs = instructions()
    cmds = [a for k, a in instrs if k == 'CMD']
    assert len(cmds) == 1
    argv = json.loads(cmds[0])                      # exec form: no shell in between
    assert argv[:2] == ['trt', 'fly'], argv
    scenarios = {p.stem for p in
                 (ROOT / 'ros2_ws/src/trt_bringup/trt_bringup/config/scenarios').glob('*.yaml')}
    assert argv[2] in scenarios, (argv[2], scenarios)
    assert '--duration' in argv, 'a bounded duration, given explicitly'
    duration = float(argv[argv.index('--duration') + 1])
    assert 0 < duration < 600 and math.isfinite(duration)
    assert '--realtime' not in argv and '--processes' not in argv
    volumes = [v for k, a in instrs if k == 'VOLUME'
               for v in (json.loads(a) if a.startswith('[') else a.split())]
    workdir = [a for k, a in instrs if k == 'WORKDIR'][-1]
    out = argv[argv.index('--out') + 1] if '--out' in argv else workdir
    assert any(out == v or out.startswith(v.rstrip('/') + '/') for v in volumes), \
        f'the run writes to {out}, not under a VOLUME ({volumes})'


def test_no_fixed_domain():
    """Neither the Dockerfile nor the entry point sets ROS_DOMAIN_ID to a number."""
    for k, a in instructions():
        assert not (k in ('ENV', 'ARG') and 'ROS_DOMAIN_ID' in a), (k, a)
    for path in (DOCKERFILE, ENTRYPOINT):
        code = '\n'.join(line for line in path.read_text(encoding='utf-8').splitlines()
                         if not line.lstrip().startswith('#'))
        assert not re.search(r'ROS_DOMAIN_ID=\S', code), path
        assert not re.search(r'ROS_DOMAIN_ID:?[-=]\s*\d', code), path


def test_entrypoint_is_the_script():
    """ENTRYPOINT (exec form) is docker/entrypoint.sh, executable, copied with the source."""
    entry = json.loads(next(a for k, a in instructions() if k == 'ENTRYPOINT'))
    assert entry == ['/trt/docker/entrypoint.sh']
    assert os.access(ENTRYPOINT, os.X_OK)
    workdir = next(a for k, a in instructions() if k == 'WORKDIR')
    assert workdir == '/trt'                         # where COPY . puts docker/entrypoint.sh


def test_readme_says_not_built():
    """docker/README.md says plainly that the image has not been built."""
    text = (DOCKER / 'README.md').read_text(encoding='utf-8')
    assert 'has not been built' in text.split('\n\n')[1]


def test_parser_reads_forms():
    """The Dockerfile reader: continuations, comments inside them, both COPY forms."""
    instrs = instructions('FROM x\n# c\nRUN a \\\n  # inner\n  && b\nCOPY --chown=u:u a b ./\n'
                          'COPY ["c", "d/"]\nCMD ["x"]\n')
    assert instrs[1] == ('RUN', 'a    && b')
    assert copy_sources(instrs[2][1]) == ['a', 'b'] and copy_sources(instrs[3][1]) == ['c']
    assert source_copy(instructions('COPY --chown=a:a . /trt\n')) == 0


def entry(cmd, env, cwd):
    """Run ``cmd`` through docker/entrypoint.sh (as the image would, outside Docker)."""
    return subprocess.run([str(ENTRYPOINT), *cmd], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize('given', [None, '', '37'])
def test_entrypoint_passes_the_domain(given, tmp_path):
    """The caller's ROS_DOMAIN_ID reaches the command; none (or empty) stays unset."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    if given is not None:
        env['ROS_DOMAIN_ID'] = given
    proc = entry(['bash', '-c', 'echo "${ROS_DOMAIN_ID-unset} $ROS_AUTOMATIC_DISCOVERY_RANGE"'],
                 env, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [given or 'unset', 'LOCALHOST']


@pytest.mark.ros
def test_default_command_runs_and_ends(ros_env, tmp_path):
    """The image's CMD, through the entry point in an empty working directory: it ends, 0."""
    argv = json.loads(next(a for k, a in instructions() if k == 'CMD'))
    proc = entry(argv, ros_env, tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    runs = list((tmp_path / 'runs').iterdir())
    assert len(runs) == 1 and runs[0].name.startswith(argv[2] + '-')
    summary = json.loads((runs[0] / 'summary.json').read_text())
    assert summary['complete'] and summary['sim_time_s'] == pytest.approx(
        float(argv[argv.index('--duration') + 1]), abs=0.01)
    assert pathlib.Path(summary['out_dir']).parts[0] == 'runs'
