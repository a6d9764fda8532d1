"""The architecture, read from the code: file sizes, the import graph, the topic contract.

ROS-free and fast: every ``.py`` of the packages (``pneu_twin/``, ``pneu_control/``) and
of ``benchmarks/`` is parsed with :mod:`ast`, so docstrings and comments never count,
and nothing is imported.  Every failure lists each offending file (and line), so the
list is what to act on.  Lazy imports (``from x import y`` inside a function) are
imports: they count for the cycles and the layers like any other.
"""
from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# (directory, the module name of that directory); benchmarks are scripts, named apart
SOURCE_ROOTS = ((REPO / 'pneu_twin' / 'pneu_twin', 'pneu_twin'),
                (REPO / 'pneu_control' / 'pneu_control', 'pneu_control'),
                (REPO / 'benchmarks', 'benchmarks'))
MAX_LINES = 300
CONTRACT = REPO / 'pneu_control' / 'pneu_control' / 'contract.py'

# The layers.  A core is pure computation (no ROS graph of its own to run); it never
# imports what sits above it: the nodes, the composed graph, the commands, the CLI.
# ``pneu_twin.launcher`` is not above: since issue 13 it is the ROS-free process
# supervisor that a study (``study/doe_runner.py``) runs its graphs with; that it stays
# ROS-free is checked with the cores' imports (test_cores_are_ros_free).
CORES = ('pneu_twin.model', 'pneu_twin.analysis', 'pneu_twin.bag', 'pneu_twin.calibration',
         'pneu_twin.study', 'pneu_twin.engine', 'pneu_twin.view', 'pneu_twin.run',
         'pneu_control.logic', 'pneu_control.contract')
ABOVE_CORES = ('pneu_twin.composed', 'pneu_twin.commands', 'pneu_twin.cli')
# where a topic name or a message type name may be written
TOPIC_LITERAL = re.compile(r'^/pneu(/|$)|^/clock$')
TYPE_LITERAL = re.compile(r'\b(pneu_interfaces|rosgraph_msgs)/msg\b')
DYNAMIC_IMPORTS = ('import_module', '__import__')
ROS_PACKAGES = ('rclpy', 'pneu_interfaces', 'rosgraph_msgs', 'builtin_interfaces', 'std_msgs',
                'rcl_interfaces')


@dataclass(frozen=True)
class Source:
    path: Path
    module: str          # dotted name; a package's __init__ is the package
    is_package: bool
    tree: ast.Module
    lines: int

    @property
    def shown(self) -> str:
        return str(self.path.relative_to(REPO))


def _module_name(root: Path, base: str, path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(root).with_suffix('').parts)
    is_package = parts[-1] == '__init__'
    if is_package:
        parts = parts[:-1]
    return '.'.join([base, *parts]), is_package


@cache
def sources() -> tuple[Source, ...]:
    found = []
    for root, base in SOURCE_ROOTS:
        for path in sorted(root.rglob('*.py')):
            text = path.read_text()
            module, is_package = _module_name(root, base, path)
            found.append(Source(path, module, is_package, ast.parse(text, str(path)),
                                len(text.splitlines())))
    assert len(found) > 50, 'the source roots moved: no code found to check'
    return tuple(found)


def _imports(source: Source) -> Iterator[tuple[int, str]]:
    """(line, dotted name) of everything ``source`` imports, relative imports resolved.

    ``from a import b`` gives ``a.b`` (a module, a class or a function of ``a``: the
    graph keeps the longest prefix that is one of the project's modules).
    """
    package = source.module if source.is_package else source.module.rpartition('.')[0]
    for node in ast.walk(source.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')
                base = '.'.join(parts[:len(parts) - (node.level - 1)] + ([base] if base else []))
            for alias in node.names:
                yield node.lineno, f'{base}.{alias.name}'


@cache
def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported project module: first line}; only the project's modules."""
    modules = {s.module for s in sources()}
    graph: dict[str, dict[str, int]] = {}
    for source in sources():
        edges: dict[str, int] = {}
        for line, name in _imports(source):
            parts = name.split('.')
            target = next(('.'.join(parts[:n]) for n in range(len(parts), 0, -1)
                           if '.'.join(parts[:n]) in modules), None)
            if target is not None and target != source.module:
                edges[target] = min(line, edges.get(target, line))
        graph[source.module] = edges
    return graph


def _within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + '.') for p in prefixes)


def _is_node_module(module: str) -> bool:
    return module.rpartition('.')[2].endswith('_node')


def _docstrings(tree: ast.Module) -> set[int]:
    """ids of the docstring constants (module, classes, functions): words, not code."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                found.add(id(body[0].value))
    return found


def _strongly_connected(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Tarjan's components of more than one module (an import cycle each)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:   # recursion depth is the import depth: small
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def _fail_if(offences: list[str], what: str) -> None:
    """Fail with the whole list, one offence a line (no traceback: the list is the news)."""
    if offences:
        pytest.fail(f'{len(offences)} {what}:\n  ' + '\n  '.join(offences), pytrace=False)


def test_no_source_file_is_over_300_lines():
    long = [f'{s.shown}: {s.lines} lines' for s in sources() if s.lines > MAX_LINES]
    _fail_if(long, f'files over {MAX_LINES} lines')


def test_the_import_graph_has_no_cycles():
    graph = import_graph()
    by_module = {s.module: s for s in sources()}
    offences = []
    for cycle in _strongly_connected(graph):
        inside = [f'{by_module[m].shown}:{line} imports {t}' for m in cycle
                  for t, line in sorted(graph[m].items()) if t in cycle]
        offences.append(' <-> '.join(cycle) + '\n    ' + '\n    '.join(inside))
    _fail_if(offences, 'import cycles')


def test_cores_never_import_nodes_launchers_commands_or_the_cli():
    offences = [f'{s.shown}:{line} imports {target}'
                for s in sources() if _within(s.module, CORES)
                for target, line in sorted(import_graph()[s.module].items())
                if _within(target, ABOVE_CORES) or _is_node_module(target)]
    _fail_if(offences, 'upward imports')


def test_cores_are_ros_free():
    """A core imports no ROS package, nor a project module that does (so it runs on a
    machine with PyPI's numpy and scipy alone)."""
    ros_modules = {s.module for s in sources()
                   if any(_within(name, ROS_PACKAGES) for _, name in _imports(s))}
    offences = []
    for s in sources():
        if not _within(s.module, CORES):
            continue
        offences += [f'{s.shown}:{line} imports {name}' for line, name in _imports(s)
                     if _within(name, ROS_PACKAGES)]
        offences += [f'{s.shown}:{line} imports {target}, which imports ROS'
                     for target, line in sorted(import_graph()[s.module].items())
                     if target in ros_modules]
    _fail_if(sorted(set(offences)), 'ROS imports in the cores')


def test_no_import_hidden_behind_import_module():
    offences = []
    for s in sources():
        for node in ast.walk(s.tree):
            hidden = ((isinstance(node, ast.ImportFrom) and node.module == 'importlib'
                       and any(a.name in DYNAMIC_IMPORTS for a in node.names))
                      or (isinstance(node, ast.Attribute) and node.attr in DYNAMIC_IMPORTS)
                      or (isinstance(node, ast.Name) and node.id in DYNAMIC_IMPORTS))
            if hidden:
                offences.append((s.shown, node.lineno, ast.unparse(node)))
    shown = [f'{path}:{line}: {code}' for path, line, code in sorted(set(offences))]
    _fail_if(shown, 'dynamic imports')


def test_topic_and_message_type_names_are_spelled_only_in_the_contract():
    offences = []
    for s in sources():
        if s.path == CONTRACT:
            continue
        words = _docstrings(s.tree)
        for node in ast.walk(s.tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and id(node) not in words
                    and (TOPIC_LITERAL.search(node.value) or TYPE_LITERAL.search(node.value))):
                offences.append((s.shown, node.lineno, repr(node.value)))
    shown = [f'{path}:{line}: {value}' for path, line, value in sorted(offences)]
    _fail_if(shown, f'topic or type names outside {CONTRACT.relative_to(REPO)}')


# --- the check checks itself: each rule sees a planted offence ----------------------

def _planted(code: str, module: str = 'pneu_twin.model.planted') -> Source:
    return Source(REPO / 'planted.py', module, False, ast.parse(code), code.count('\n'))


def test_the_import_resolution_sees_relative_lazy_and_package_imports():
    source = _planted('from ..bag import cdr\n'
                      'def f():\n    from pneu_control.logic import p_law_voltage\n'
                      'import pneu_twin.analysis.step as step\n')
    names = {name for _, name in _imports(source)}
    assert {'pneu_twin.bag.cdr', 'pneu_twin.analysis.step'} <= names
    assert 'pneu_control.logic.p_law_voltage' in names            # lazy, in a function
    # the real graph holds a known edge
    assert 'pneu_twin.model.params' in import_graph()['pneu_twin.model.plant']


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = {'a': {'b': 1}, 'b': {'c': 1}, 'c': {'a': 1}, 'd': {'a': 1}}
    assert _strongly_connected(graph) == [['a', 'b', 'c']]


def test_docstrings_do_not_count_but_code_does():
    tree = ast.parse('"""/pneu/a/state"""\ndef f():\n    """/clock"""\n    return "/pneu/a/state"\n')
    strings = [n for n in ast.walk(tree) if isinstance(n, ast.Constant)]
    words = _docstrings(tree)
    assert [n.value for n in strings if id(n) not in words] == ['/pneu/a/state']


def test_a_lazy_ros_import_in_a_core_is_seen():
    source = _planted('def f():\n    from rclpy.node import Node\n    return Node\n')
    assert [name for _, name in _imports(source) if _within(name, ROS_PACKAGES)] == [
        'rclpy.node.Node']
    assert _within(source.module, CORES)
