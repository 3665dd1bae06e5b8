"""docs/ARCHITECTURE.md kept true: the package graph, no cycles, pure cores without ROS.

The graph is derived from the sources (``ast``, run-time files only) and compared with the
doc's mermaid arrows; a cycle fails; each module of the doc's "Pure cores" list must reach no
rclpy and no message package, neither by its own imports (lazy ones included) nor through the
workspace modules it imports, and importing it in a fresh interpreter must not load rclpy.
"""

import json
import re
import subprocess
import sys

import pytest
from source_imports import ROOT, SRC, imports, package_graph, packages, workspace_modules

DOC = ROOT / 'docs' / 'ARCHITECTURE.md'
EDGE = re.compile(r'^\s*([A-Za-z_]\w*)\s*--+>\s*(?:\|[^|]*\|\s*)?([A-Za-z_]\w*)\s*;?\s*$')


def doc_section(title):
    """The text of the doc's ``## title`` section."""
    text = DOC.read_text(encoding='utf-8')
    m = re.search(rf'^## {re.escape(title)}\s*$(.*?)(?=^## |\Z)', text, re.M | re.S)
    assert m, f'docs/ARCHITECTURE.md has no "## {title}" section'
    return m.group(1)


def doc_edges():
    """The arrows of the doc's mermaid block: set of ``(importer, imported)``."""
    text = DOC.read_text(encoding='utf-8')
    blocks = re.findall(r'```mermaid\n(.*?)```', text, re.S)
    assert len(blocks) == 1, 'docs/ARCHITECTURE.md: one mermaid block expected'
    return {m.groups() for line in blocks[0].splitlines() if (m := EDGE.match(line))}


def derived_edges():
    """``(importer, imported)`` for every workspace package import in the run-time sources."""
    return {(a, b) for a, deps in package_graph().items() for b in deps}


def find_cycle(graph):
    """A cycle of ``graph`` (``{node: set of successors}``) as a list of nodes, or None."""
    state = {}

    def visit(node, path):
        state[node] = 'open'
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 'open':
                return [*path[path.index(nxt):], nxt]
            if nxt not in state:
                found = visit(nxt, [*path, nxt])
                if found:
                    return found
        state[node] = 'done'
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node, [node])
            if found:
                return found
    return None


def is_ros(module):
    """rclpy, launch, rosidl/rmw, or an interface package (``*_msgs``, ``*_srvs``, ...)."""
    top = module.split('.')[0]
    return (top in ('rclpy', 'launch', 'launch_ros') or top.startswith(('rosidl', 'rmw'))
            or top.endswith(('_msgs', '_srvs', '_interfaces')))


def pure_cores():
    """The doc's pure cores: dotted module names, in the doc's order."""
    items = re.findall(r'^- `([a-z_]+)/([a-z_]+)\.py`', doc_section('Pure cores'), re.M)
    return [f'{pkg}.{mod}' for pkg, mod in items]


def ros_reached(module, modules):
    """``[(ros module, chain of workspace modules, file:line)]`` reachable from ``module``."""
    found, seen, todo = [], set(), [(module, (module,))]
    while todo:
        name, chain = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parents = ['.'.join(name.split('.')[:n]) for n in range(1, name.count('.') + 1)]
        todo += [(p, (*chain, p)) for p in parents if p in modules]   # packages' __init__
        for imp in imports(modules[name]):
            if is_ros(imp.module):
                found.append((imp.module, chain, imp.where()))
            for target in (imp.module, imp.module.rsplit('.', 1)[0]):
                if target in modules and target != name:
                    todo.append((target, (*chain, target)))
                    break
    return found


def test_doc_graph_is_the_import_graph():
    """The mermaid arrows are exactly the package imports of the sources."""
    doc, code = doc_edges(), derived_edges()
    assert doc, 'no arrows read from the mermaid block'
    missing = sorted(code - doc)
    extra = sorted(doc - code)
    assert not missing and not extra, (
        f'docs/ARCHITECTURE.md misses the imports {missing} and shows {extra}, which the '
        f'sources do not have')


def test_no_import_cycle():
    """No package imports, through others, one that imports it."""
    cycle = find_cycle(package_graph())
    assert cycle is None, 'package import cycle: ' + ' -> '.join(cycle)


def test_common_is_the_bottom():
    """trt_common imports no other package of the workspace."""
    assert package_graph()['trt_common'] == set()


def test_cycle_finder():
    """The cycle finder finds a cycle and passes a layered graph (a guard for the test above)."""
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b', 'c'}, 'b': {'c'}, 'c': set()}) is None


def test_every_package_has_its_line():
    """The "Packages" section has one line per workspace package, and the graph all of them."""
    listed = re.findall(r'^- `(\w+)`:', doc_section('Packages'), re.M)
    assert sorted(listed) == sorted(packages()), listed
    nodes = {n for edge in doc_edges() for n in edge}
    assert nodes == set(packages()), nodes


def test_pure_cores_listed_exist():
    """Every module of the list is a module of the workspace."""
    cores, modules = pure_cores(), workspace_modules()
    assert len(cores) >= 20, cores
    assert not [c for c in cores if c not in modules]


@pytest.mark.parametrize('module', pure_cores())
def test_pure_core_reaches_no_ros(module):
    """The core's imports, and those of every workspace module they reach, name no ROS."""
    found = ros_reached(module, workspace_modules())
    assert not found, '\n'.join(f'{module} reaches {ros} at {where} through '
                                f'{" -> ".join(chain)}' for ros, chain, where in found)


def test_ros_reached_sees_a_node():
    """A node module reaches rclpy (a guard: the check above can fail)."""
    found = ros_reached('trt_sim.plant_node', workspace_modules())
    assert any(ros.startswith('rclpy') for ros, _, _ in found)
    chained = ros_reached('trt_control.node_common', workspace_modules())
    assert any(len(chain) > 1 for _, chain, _ in chained)    # through trt_common.node_params


def test_pure_cores_import_without_rclpy():
    """Imported one after another in a fresh interpreter, no core loads rclpy."""
    script = (
        'import importlib, json, sys\n'
        f'sys.path[:0] = {json.dumps([str(SRC / p) for p in packages()])}\n'
        'bad = []\n'
        'for name in sys.argv[1:]:\n'
        '    importlib.import_module(name)\n'
        '    if "rclpy" in sys.modules:\n'
        '        bad.append(name)\n'
        '        break\n'
        'print(json.dumps(bad))\n')
    proc = subprocess.run([sys.executable, '-c', script, *pure_cores()], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.splitlines()[-1]) == [], 'this core loads rclpy'
