"""What the workspace's sources import, read with ``ast`` (nothing is imported or run).

Shared by the packaging test (package.xml and requirements.txt against the imports) and the
architecture test (docs/ARCHITECTURE.md's package graph and pure cores against the imports).

A package's *run-time* files are its ``.py`` files outside ``test/`` (the Python package, its
launch files) except ``setup.py``; its *test* files are those in ``test/``. An import inside a
function counts like one at module level (it runs when the function does); one under
``if TYPE_CHECKING:`` does not count at all.
"""

import ast
import dataclasses
import pathlib
import sys
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros2_ws' / 'src'
#: Modules a package loads from the repository at run time (not installed): name -> directory.
REPO_MODULES = {'trt_fw': ROOT / 'firmware' / 'tools'}


@dataclasses.dataclass(frozen=True)
class Import:
    """One imported module: dotted name, the file and line, and whether it runs at import."""

    module: str
    path: pathlib.Path
    lineno: int
    top_level: bool

    @property
    def top(self):
        """The top-level name (``numpy`` of ``numpy.linalg``)."""
        return self.module.split('.')[0]

    def where(self):
        """``pkg/file.py:LINE`` relative to the repository."""
        return f'{self.path.relative_to(ROOT)}:{self.lineno}'


def packages():
    """Workspace packages: name -> directory (those with a package.xml), sorted by name."""
    return {p.parent.name: p.parent for p in sorted(SRC.glob('*/package.xml'))}


def build_type(pkg_dir):
    """``ament_python`` or ``ament_cmake`` (package.xml's export)."""
    return ET.parse(pkg_dir / 'package.xml').findtext('export/build_type')


def python_packages():
    """The ament_python packages: name -> directory."""
    return {n: d for n, d in packages().items() if build_type(d) == 'ament_python'}


def runtime_files(pkg_dir):
    """The ``.py`` files a package runs (its modules and launch files), sorted."""
    return sorted(p for p in pkg_dir.rglob('*.py')
                  if 'test' not in p.relative_to(pkg_dir).parts[:-1] and p.name != 'setup.py')


def package_test_files(pkg_dir):
    """The ``.py`` files of a package's ``test/`` directory, sorted."""
    return sorted((pkg_dir / 'test').rglob('*.py'))


def module_name(path):
    """Dotted module name of a workspace package file (``trt_sim.dynamics``), else None."""
    rel = path.relative_to(SRC).with_suffix('').parts      # (pkg, pkg, mod) for modules
    if len(rel) >= 3 and rel[0] == rel[1]:
        parts = rel[1:-1] if rel[-1] == '__init__' else rel[1:]
        return '.'.join(parts)
    return None


def _is_type_checking(test):
    return (isinstance(test, ast.Name) and test.id == 'TYPE_CHECKING') or (
        isinstance(test, ast.Attribute) and test.attr == 'TYPE_CHECKING')


def imports(path, module=None):
    """Every module ``path`` imports (list of :class:`Import`), in source order.

    ``from a import b`` gives ``a`` and ``a.b`` (``b`` may be a module); relative imports are
    resolved against the file's package (``module``: the file's dotted name, by default
    :func:`module_name`'s).
    """
    tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
    here = module or (module_name(path) if path.is_relative_to(SRC) else None)
    package = here.rsplit('.', 1)[0] if here and path.name != '__init__.py' else here
    out = []

    def add(name, node, top):
        out.append(Import(name, path, node.lineno, top))

    def visit(node, top):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child, top)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node, top)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = (package or '').split('.')
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = '.'.join(p for p in (*anchor, base) if p)
            if base:
                add(base, node, top)
            for alias in node.names:
                if alias.name != '*':
                    add(f'{base}.{alias.name}' if base else alias.name, node, top)
        inner = top and not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef,
                                              ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(tree, True)
    return out


def is_stdlib(name):
    """True for a module of Python's standard library."""
    return name.split('.')[0] in sys.stdlib_module_names


def local_test_modules(*dirs):
    """Names of the test helper modules: the ``.py`` files under ``tests/`` and ``dirs``."""
    return {p.stem for d in (ROOT / 'tests', *dirs) for p in d.rglob('*.py')}


def external_imports(files, skip=()):
    """Imports in ``files`` of anything outside the standard library and the workspace.

    Modules of :data:`REPO_MODULES` are followed: what they import counts as the importer's.
    ``skip``: further top-level names to leave out (test helpers). Returns a list of
    :class:`Import`.
    """
    workspace = set(packages())
    out, seen = [], set()
    todo = list(files)
    while todo:
        path = todo.pop(0)
        if path in seen:
            continue
        seen.add(path)
        for imp in imports(path):
            if imp.top in REPO_MODULES:
                todo.append(REPO_MODULES[imp.top] / f'{imp.top}.py')
            elif not (is_stdlib(imp.module) or imp.top in workspace or imp.top in skip):
                out.append(imp)
    return out


def package_graph():
    """Workspace package -> set of the other workspace packages its run-time files import."""
    names = set(packages())
    graph = {}
    for name, pkg_dir in packages().items():
        deps = {imp.top for path in runtime_files(pkg_dir) for imp in imports(path)}
        graph[name] = (deps & names) - {name}
    return graph


def workspace_modules():
    """Dotted name -> file of every run-time module of the workspace's Python packages."""
    out = {}
    for pkg_dir in python_packages().values():
        for path in runtime_files(pkg_dir):
            name = module_name(path)
            if name is not None:
                out[name] = path
    return out
