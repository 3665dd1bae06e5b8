"""package.xml, requirements.txt and docs/PACKAGING.md against what the sources import.

Each workspace package's run-time imports (read with ``ast``, tests excluded) must be declared
in its package.xml: a ROS package by its name, a third-party Python module by the rosdep key of
its row in docs/PACKAGING.md, or, where the row has no apt key, by a ``<!-- pip: DIST -->``
comment; its distribution must be in requirements.txt. Nothing may be declared that nothing
imports, and requirements.txt may list nothing that nothing imports (or runs, for the tools).
"""

import re
import xml.etree.ElementTree as ET

import pytest
from source_imports import (
    ROOT,
    SRC,
    external_imports,
    imports,
    local_test_modules,
    package_test_files,
    packages,
    python_packages,
    runtime_files,
)

DOC = ROOT / 'docs' / 'PACKAGING.md'
REQUIREMENTS = ROOT / 'requirements.txt'
#: Tools in requirements.txt that nothing imports: distribution -> (file, text that uses it).
TOOL_USES = {'ruff': ('tests/test_lint.py', "'-m', 'ruff'"),
             'pytest-timeout': ('pytest.ini', 'timeout ='),
             'MAVProxy': ('tests/firmware/test_ground_station.py', "'mavproxy.py'")}
#: Test files outside the packages (no package.xml; their imports need only requirements.txt).
OTHER_TEST_DIRS = ('tests', 'benchmarks')
PIP_COMMENT = re.compile(r'<!--\s*pip:\s*([A-Za-z0-9][A-Za-z0-9._-]*)')


def normalise(dist):
    """PEP 503 name: lower case, runs of ``-_.`` as one ``-``."""
    return re.sub(r'[-_.]+', '-', dist).lower()


def requirements():
    """Normalised distribution names of requirements.txt -> the line."""
    out = {}
    for line in REQUIREMENTS.read_text(encoding='utf-8').splitlines():
        text = line.split('#', 1)[0].strip()
        if text:
            out[normalise(re.match(r'[A-Za-z0-9][A-Za-z0-9._-]*', text).group(0))] = line
    return out


def table():
    """docs/PACKAGING.md's dependency table: import name -> row dict."""
    rows = {}
    for line in DOC.read_text(encoding='utf-8').splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) != 6 or not cells[0].startswith('`'):
            continue
        name, dist, key, source, users, _why = cells
        rows[name.strip('`')] = dict(
            dist=dist.strip('`'), key=None if key == 'none' else key.strip('`'),
            source=source, users=users)
    return rows


def row_for(module, rows):
    """The table row of ``module`` (longest import-name prefix), or None.

    A namespace package's name alone (``backports`` of ``from backports import zstd``) finds
    the row of the module under it.
    """
    parts = module.split('.')
    for n in range(len(parts), 0, -1):
        if '.'.join(parts[:n]) in rows:
            return '.'.join(parts[:n])
    return next((name for name in rows if name.startswith(module + '.')), None)


def declared(pkg_dir):
    """package.xml of ``pkg_dir``: ``{'exec': set, 'test': set, 'pip': set}`` of names."""
    root = ET.parse(pkg_dir / 'package.xml').getroot()
    tags = {'exec': ('exec_depend', 'depend'), 'test': ('test_depend',),
            'build': ('build_depend', 'buildtool_depend', 'depend')}
    out = {kind: {e.text.strip() for t in names for e in root.iter(t)}
           for kind, names in tags.items()}
    text = (pkg_dir / 'package.xml').read_text(encoding='utf-8')
    out['pip'] = {normalise(m) for m in PIP_COMMENT.findall(text)}
    return out


def runtime_imports(pkg_dir):
    """Third-party and ROS imports of a package's run-time files."""
    return external_imports(runtime_files(pkg_dir))


def imports_of_tests(pkg_dir):
    """Third-party and ROS imports of a package's tests (test helpers left out)."""
    return external_imports(package_test_files(pkg_dir),
                            skip=local_test_modules(pkg_dir / 'test'))


def missing_declarations(pkg, imps, allowed_keys, allowed_pip, rows, what):
    """Readable errors for the imports in ``imps`` that package.xml does not declare."""
    errors = []
    reqs = requirements()
    for imp in imps:
        name = row_for(imp.module, rows)
        if name is None:                                 # a ROS package: declared by its name
            if imp.top not in allowed_keys:
                errors.append(f'{pkg}: {imp.where()} imports {imp.top}, which package.xml does '
                              f'not declare: a ROS package -> <{what}>{imp.top}</{what}>; a '
                              f'Python distribution -> a row in docs/PACKAGING.md')
            continue
        row = rows[name]
        if row['source'] == 'stdlib':
            continue
        if normalise(row['dist']) not in reqs:
            errors.append(f'{pkg}: {imp.where()} imports {name}: {row["dist"]} is not in '
                          f'requirements.txt')
        if row['source'] == 'rosdep':
            if row['key'] not in allowed_keys:
                errors.append(f'{pkg}: {imp.where()} imports {name}: package.xml needs '
                              f'<{what}>{row["key"]}</{what}>')
        elif normalise(row['dist']) not in allowed_pip:
            errors.append(f'{pkg}: {imp.where()} imports {name}: package.xml needs '
                          f'<!-- pip: {row["dist"]} (requirements.txt; ...) -->')
    return errors


@pytest.mark.linter
@pytest.mark.parametrize('pkg', sorted(python_packages()))
def test_runtime_imports_declared(pkg):
    """Every run-time import of a package is in its package.xml (and requirements.txt)."""
    pkg_dir = packages()[pkg]
    dec = declared(pkg_dir)
    errors = missing_declarations(pkg, runtime_imports(pkg_dir), dec['exec'], dec['pip'],
                                  table(), 'exec_depend')
    assert not errors, '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.parametrize('pkg', sorted(python_packages()))
def test_test_imports_declared(pkg):
    """What a package's tests import is a test_depend (or a run-time dependency already)."""
    pkg_dir = packages()[pkg]
    dec = declared(pkg_dir)
    errors = missing_declarations(pkg, imports_of_tests(pkg_dir), dec['exec'] | dec['test'],
                                  dec['pip'], table(), 'test_depend')
    assert not errors, '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.parametrize('pkg', sorted(python_packages()))
def test_declared_dependencies_used(pkg):
    """Nothing in a package.xml that its code (exec) or its tests (test) do not import."""
    pkg_dir = packages()[pkg]
    dec, rows = declared(pkg_dir), table()

    def names(imps):
        out = set()
        for imp in imps:
            name = row_for(imp.module, rows)
            if name is None:
                out.add(imp.top)
            else:
                out |= {rows[name]['key'], normalise(rows[name]['dist'])} - {None}
        return out

    run, test = names(runtime_imports(pkg_dir)), names(imports_of_tests(pkg_dir))
    workspace = {imp.top for path in runtime_files(pkg_dir) for imp in imports(path)}
    run |= workspace & set(packages())
    errors = [f'{pkg}: package.xml <exec_depend>{d}</exec_depend>: nothing in {pkg} imports '
              f'it at run time' for d in sorted(dec['exec'] - run)]
    errors += [f'{pkg}: package.xml <test_depend>{d}</test_depend>: no test of {pkg} imports '
               f'it' for d in sorted(dec['test'] - test - run)]
    tools = {normalise(d) for d in TOOL_USES}
    errors += [f'{pkg}: package.xml <!-- pip: {d} -->: nothing in {pkg} imports it'
               for d in sorted(dec['pip'] - run - test - tools)]
    assert not errors, '\n'.join(errors)


def all_test_imports():
    """Imports of every test and benchmark file (the packages' and the repository's)."""
    imps = []
    for pkg_dir in python_packages().values():
        imps += imports_of_tests(pkg_dir)
    for d in OTHER_TEST_DIRS:
        imps += external_imports(sorted((ROOT / d).rglob('*.py')),
                                 skip=local_test_modules(ROOT / d))
    return imps


@pytest.mark.linter
def test_table_rows_true():
    """Each row's "Run time" users are the packages that import it; tests and tools too."""
    rows = table()
    users = {name: set() for name in rows}
    for pkg, pkg_dir in python_packages().items():
        for imp in runtime_imports(pkg_dir):
            name = row_for(imp.module, rows)
            if name is not None:
                users[name].add(pkg)
    tested = {row_for(imp.module, rows) for imp in all_test_imports()}
    errors = []
    for name, row in rows.items():
        if row['source'] not in ('rosdep', 'pip', 'stdlib'):
            errors.append(f'{name}: "From" is rosdep, pip or stdlib, not {row["source"]!r}')
        if row['source'] == 'rosdep' and row['key'] is None:
            errors.append(f'{name}: From rosdep needs a rosdep key')
        if row['users'] not in ('tests', 'tool') and row['key'] and row['source'] != 'rosdep':
            errors.append(f'{name}: it has the rosdep key {row["key"]}: the packages declare '
                          f'it by the key (From rosdep)')
        if row['users'] == 'tests':
            if users[name] or name not in tested:
                errors.append(f'{name}: marked tests; imported at run time by '
                              f'{sorted(users[name])}, by tests: {name in tested}')
        elif row['users'] == 'tool':
            file, text = TOOL_USES.get(row['dist'], (None, None))
            if users[name] or file is None or text not in (ROOT / file).read_text():
                errors.append(f'{name}: marked tool; tests/test_packaging.py TOOL_USES must '
                              f'name where it is used, and nothing may import it')
        else:
            listed = {u.strip() for u in row['users'].split(',')}
            if listed != users[name]:
                errors.append(f'{name}: the table says run time {sorted(listed)}, the sources '
                              f'import it in {sorted(users[name])}')
    assert not errors, '\n'.join(errors)


@pytest.mark.linter
def test_requirements_all_used():
    """Every requirements.txt entry is a row of the table (so imported, or a named tool)."""
    dists = {normalise(r['dist']) for r in table().values() if r['source'] != 'stdlib'}
    reqs = requirements()
    errors = [f'requirements.txt: {line.strip()!r}: nothing imports it (no row in '
              f'docs/PACKAGING.md): remove it, or add the row' for d, line in reqs.items()
              if d not in dists]
    errors += [f'docs/PACKAGING.md: {d} is not in requirements.txt' for d in sorted(dists)
               if d not in reqs]
    assert not errors, '\n'.join(errors)


@pytest.mark.linter
def test_every_import_has_a_home():
    """Every third-party import of the tests and benchmarks is in a requirements file."""
    reqs = set(requirements())
    bench = (ROOT / 'requirements-bench.txt').read_text(encoding='utf-8')
    reqs |= {normalise(m) for m in re.findall(r'(?m)^[A-Za-z0-9][A-Za-z0-9._-]*', bench)}
    ros = set().union(*(declared(d)['exec'] | declared(d)['test'] for d in packages().values()))
    rows = table()
    errors = []
    for imp in all_test_imports():
        name = row_for(imp.module, rows)
        if name is None and imp.top in ros:
            continue                                     # a ROS package some package declares
        if name is not None and rows[name]['source'] == 'stdlib':
            continue
        dist = rows[name]['dist'] if name else imp.top
        if normalise(dist) not in reqs:
            errors.append(f'{imp.where()} imports {imp.module}: not a declared ROS package, '
                          f'and {dist} is in no requirements file')
    assert not errors, '\n'.join(errors)


def test_table_parses():
    """The table is there and read as expected (a guard for the tests above)."""
    rows = table()
    assert rows['yaml']['dist'] == 'PyYAML' and rows['yaml']['key'] == 'python3-yaml'
    assert rows['serial']['dist'] == 'pyserial'
    assert row_for('backports.zstd', rows) == 'backports.zstd'
    assert row_for('numpy.linalg', rows) == 'numpy'
    assert row_for('backports', rows) == 'backports.zstd'
    assert row_for('pandas', rows) is None
    assert len(rows) >= 15


def test_scanner_sees_lazy_and_relative_imports(tmp_path):
    """A lazy import counts, a TYPE_CHECKING one does not, a relative one is resolved."""
    lazy = [i for i in imports(SRC / 'trt_sim' / 'trt_sim' / 'dynamics.py')
            if i.module == 'control']
    assert lazy and not lazy[0].top_level                 # nlsys() imports it lazily
    f = tmp_path / 'probe.py'
    f.write_text('from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pandas\n'
                 'from . import params\n\n\nclass C:\n    import scipy\n\n\n'
                 'def g():\n    import bokeh\n')
    names = {(i.module, i.top_level) for i in imports(f, module='trt_sim.probe')}
    assert {('trt_sim.params', True), ('scipy', True), ('bokeh', False)} <= names
    assert not any(m == 'pandas' for m, _ in names)


@pytest.mark.linter
def test_msgs_dependencies():
    """trt_msgs: each package its .msg/.srv fields use is a <depend> and a CMake DEPENDENCY."""
    pkg_dir = SRC / 'trt_msgs'
    used = set()
    for f in sorted(pkg_dir.glob('msg/*.msg')) + sorted(pkg_dir.glob('srv/*.srv')):
        for line in f.read_text(encoding='utf-8').splitlines():
            m = re.match(r'\s*([a-z][a-z0-9_]*)/[A-Z]\w*', line)
            if m:
                used.add(m.group(1))
    assert used, 'no package-qualified field types found'
    dec = declared(pkg_dir)
    cmake = (pkg_dir / 'CMakeLists.txt').read_text(encoding='utf-8')
    deps = set(re.search(r'DEPENDENCIES([^)]*)\)', cmake).group(1).split())
    assert used <= dec['exec'] & dec['build'], (used, dec)
    assert used == deps, (used, deps)
