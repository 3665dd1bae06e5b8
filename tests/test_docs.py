"""The guides are true: their commands parse, their links resolve, their scripts exist.

No flight is flown: ``trt`` command lines are handed to the CLI's argument parser only, and
benchmark command lines are checked against the options their script declares.
"""
import argparse
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

from trt_bringup import scenario
from trt_bringup.cli import build_parser

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
GUIDES = [README, ROOT / 'firmware' / 'README.md', ROOT / 'benchmarks' / 'README.md',
          ROOT / 'docker' / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]

FENCE = re.compile(r'^```(\w*)\n(.*?)^```', re.M | re.S)
CODE_SPAN = re.compile(r'`([^`\n]+)`')
LINK = re.compile(r'\[[^\]]*\]\(([^)\s]+)\)')
#: Words of a diary, not of a guide: who measured what when.
NARRATION = re.compile(r'\b(sessions?|this round|round \d+|of mine|a helper (read|ran|found)|'
                       r'agents?|we (measured|found|tried))\b', re.I)


def _shell_lines(path):
    """Command lines of the bash code blocks of ``path``, comments stripped."""
    lines = []
    for lang, body in FENCE.findall(path.read_text(encoding='utf-8')):
        if lang not in ('bash', 'sh', ''):
            continue
        for line in body.splitlines():
            line = line.split(' #', 1)[0].strip()
            if line and not line.startswith('#'):
                lines.append(line)
    return lines


def _table_commands(path, prefix, synopsis=False):
    """Code spans of the "Command" column of ``path``'s tables that start with ``prefix``.

    A table whose first column is "Command" lists synopses (``trt fly SCENARIO [--out DIR]``):
    those are returned with ``synopsis=True``, whole command lines otherwise.
    """
    found = []
    column = None
    for line in path.read_text(encoding='utf-8').splitlines():
        if not line.startswith('|'):
            column = None
            continue
        cells = [c.strip() for c in re.split(r'(?<!\\)\|', line.strip())[1:-1]]
        if column is None:
            column = cells.index('Command') if 'Command' in cells else -1
            continue
        if column < 0 or column >= len(cells) or set(cells[0]) <= set('-: '):
            continue
        if (column == 0) != synopsis:
            continue
        found += [span for span in CODE_SPAN.findall(cells[column]) if span.startswith(prefix)]
    return found


def _trt_commands():
    cmds = [line for line in _shell_lines(README) if line.startswith('trt ')]
    cmds += [line for line in _shell_lines(ROOT / 'firmware' / 'README.md')
             if line.startswith('trt ')]
    cmds += _table_commands(README, 'trt ')
    return sorted(set(cmds))


def _bench_commands():
    cmds = []
    for path in (README, ROOT / 'benchmarks' / 'README.md'):
        cmds += [line for line in _shell_lines(path) if line.startswith('python benchmarks/')]
        cmds += _table_commands(path, 'python benchmarks/')
    return sorted(set(cmds))


def _subcommand(parser, words):
    """The sub-parser of ``trt WORDS...`` (the leading lower-case words that name commands)."""
    for word in words:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            break
        parser = subs[0].choices[word]
    return parser


def test_the_readme_shows_commands():
    """The extraction finds the guide's commands (so the tests below test something)."""
    trt = _trt_commands()
    assert any(c.startswith('trt fly ') for c in trt)
    assert any(c.startswith('trt plot ') for c in trt)
    assert any(c.startswith('trt firmware ') for c in trt)
    assert len(_table_commands(README, 'trt ', synopsis=True)) >= 8
    assert len(_bench_commands()) >= 10


@pytest.mark.parametrize('line', _trt_commands())
def test_trt_commands_in_the_readme_parse(line):
    """Every ``trt ...`` command line of README.md is accepted by the CLI's parser."""
    argv = shlex.split(line)[1:]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:                     # --help and --version exit 0
        assert exc.code == 0, f'{line!r} is refused by the trt argument parser'
        return
    name = getattr(args, 'scenario', None)
    if name is not None and not name.endswith('.yaml'):
        assert name in scenario.builtin_names(), f'{line!r}: no built-in scenario {name!r}'


@pytest.mark.parametrize('synopsis', _table_commands(README, 'trt ', synopsis=True))
def test_trt_command_table_names_real_commands_and_options(synopsis):
    """Each row of README.md's command table names a sub-command and options it has."""
    names = []
    for word in synopsis.split()[1:]:
        if not re.fullmatch(r'[a-z]+', word):
            break
        names.append(word)
    sub = _subcommand(build_parser(), names)
    assert sub.prog.split()[1:] == names, f'{synopsis!r}: no such trt command'
    known = {o for a in sub._actions for o in a.option_strings}
    for opt in re.findall(r'--[a-z][a-z0-9-]*', synopsis):
        assert opt in known, f'{synopsis!r}: {sub.prog} has no {opt}'


@pytest.mark.parametrize('line', _bench_commands())
def test_benchmark_commands_name_real_scripts_and_options(line):
    """A ``python benchmarks/X.py ...`` line names a script that declares each option used."""
    path = line.split()[1]
    script = ROOT / path
    assert script.is_file(), f'{line!r}: no {path}'
    source = script.read_text(encoding='utf-8')
    for opt in re.findall(r'(?<![\w-])--[a-z][a-z0-9-]*', line):
        assert f"'{opt}'" in source, f'{line!r}: {path} declares no {opt}'


@pytest.mark.parametrize('path', GUIDES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_at_files(path):
    """Every relative link of the guides resolves to a file or directory of the repository."""
    text = path.read_text(encoding='utf-8')
    broken = []
    for target in LINK.findall(text):
        if re.match(r'[a-z]+:', target) or target.startswith('#'):
            continue
        if not (path.parent / target.split('#', 1)[0]).exists():
            broken.append(target)
    assert not broken, f'{path.relative_to(ROOT)}: broken links {broken}'


def test_readme_links_every_doc():
    """README.md's documentation list links every file of docs/ and the other guides."""
    links = set(LINK.findall(README.read_text(encoding='utf-8')))
    wanted = {str(p.relative_to(ROOT)) for p in GUIDES if p != README}
    assert not wanted - links, f'README.md does not link {sorted(wanted - links)}'


@pytest.mark.parametrize('path', GUIDES, ids=lambda p: str(p.relative_to(ROOT)))
def test_guides_speak_of_the_project(path):
    """The guides describe the software, not who measured what in which sitting."""
    hits = [m.group(0) for m in NARRATION.finditer(path.read_text(encoding='utf-8'))]
    assert not hits, f'{path.relative_to(ROOT)}: narration {hits}'


def test_firmware_readme_has_one_cycle_budget():
    """firmware/README.md keeps its current cycle table in one "Cycle budget" section."""
    text = (ROOT / 'firmware' / 'README.md').read_text(encoding='utf-8')
    assert text.count('## Cycle budget') == 1
    budget = text.split('## Cycle budget', 1)[1].split('\n## ', 1)[0]
    assert 'trt firmware cycles' in budget and '| whole loop |' in budget


def test_trt_parser_imports_nothing_heavy():
    """Building ``trt``'s parser imports neither ROS nor numba, SciPy, matplotlib or control.

    docs/CONVENTIONS.md ("Lazy imports"): ``trt --help`` and ``trt model`` stay fast.
    """
    code = ('import sys\nfrom trt_bringup.cli import build_parser\nbuild_parser()\n'
            "print(sorted(m for m in ('rclpy', 'numba', 'scipy', 'matplotlib', 'control') "
            'if m in sys.modules))')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '[]', proc.stdout
