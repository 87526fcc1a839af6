"""The house's layout: imports run one way, rooms as docs/rooms.md lists them.

Read from the code itself (every import, those inside functions too,
found with `ast`), not from what the modules happen to import at run
time.
"""

import ast
import importlib
import pathlib
import re
import subprocess
import sys

import pytest

import systems

ROOT = pathlib.Path(__file__).resolve().parent.parent

#: The rooms of `systems`, from the bottom: each imports only rooms
#: before it (and `blocks`, which imports nothing of `systems`).
ROOMS = ('errors', 'lazy', 'loops', 'simulation', 'analysis', 'sweeps',
         'figures', 'requirements', 'studies', 'widgets', 'cli')


def _modules():
    """Every module of `blocks` and `systems`: dotted name -> path."""
    found = {}
    for package in ('blocks', 'systems'):
        for path in sorted((ROOT / package).rglob('*.py')):
            parts = path.relative_to(ROOT).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            found['.'.join(parts)] = path
    return found


MODULES = _modules()


def _resolve(module, path, node):
    """The modules an import node brings in (the toolbox's only)."""
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    else:
        if node.level:
            package = module.split('.')
            if path.name != '__init__.py':
                package = package[:-1]
            package = package[:len(package) - node.level + 1]
            base = '.'.join(package + ([node.module] if node.module
                                       else []))
        else:
            base = node.module
        names = [f'{base}.{alias.name}' if f'{base}.{alias.name}' in
                 MODULES else base for alias in node.names]
    targets = set()
    for name in names:
        while name and name not in MODULES:
            name = name.rpartition('.')[0]
        if name and name != module:
            targets.add(name)
    return targets


def import_graph():
    """Module -> the toolbox's modules it imports, anywhere in its code."""
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        graph[module] = set().union(*(
            _resolve(module, path, node) for node in ast.walk(tree)
            if isinstance(node, ast.Import | ast.ImportFrom)), set())
    return graph


def cycles(graph):
    """The import cycles of `graph` (Tarjan's strongly connected sets)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            members = []
            while True:
                w = stack.pop()
                on.discard(w)
                members.append(w)
                if w == v:
                    break
            if len(members) > 1 or v in graph.get(v, ()):
                found.append(sorted(members))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_one_that_imports_it_back():
    assert cycles(import_graph()) == []


def test_the_cycle_check_finds_a_cycle_hidden_in_a_function():
    graph = import_graph()
    graph['systems.errors'] = graph['systems.errors'] | {
        'systems.simulation.routes.choice'}      # an import in a function
    assert any('systems.errors' in cycle for cycle in cycles(graph))


def _room(module):
    parts = module.split('.')
    return parts[1] if parts[0] == 'systems' and len(parts) > 1 else None


def test_rooms_import_only_the_rooms_below_them():
    wrong = []
    for module, targets in import_graph().items():
        if module.startswith('blocks'):
            wrong += [(module, t) for t in targets if t.startswith('systems')]
            continue
        room = _room(module)
        if room is None:            # the face imports from every room
            continue
        for target in targets:
            other = _room(target)
            if other not in (None, room) and \
                    ROOMS.index(other) > ROOMS.index(room):
                wrong.append((module, target))
    assert wrong == []


def test_every_room_is_listed():
    tops = {path.stem if path.is_file() else path.name
            for path in (ROOT / 'systems').iterdir()
            if (path.suffix == '.py' and path.stem != '__init__')
            or (path / '__init__.py').is_file()}
    assert tops == set(ROOMS)


def _shadowing(package):
    """Public names of `package` that are also its modules, bound to
    another object."""
    module = importlib.import_module(package)
    path = MODULES[package]
    if path.name != '__init__.py':
        return []
    children = {p.stem if p.is_file() else p.name
                for p in path.parent.iterdir()
                if (p.suffix == '.py' and p.stem != '__init__')
                or (p / '__init__.py').is_file()}
    return [name for name in children if name in vars(module) and
            getattr(module, name) is not importlib.import_module(
                f'{package}.{name}')]


@pytest.mark.parametrize('package', sorted(
    m for m, p in MODULES.items() if p.name == '__init__.py'
    and m.startswith('systems')))
def test_no_name_shadows_a_module(package):
    assert _shadowing(package) == []


def test_no_public_name_of_the_face_is_a_room():
    assert set(systems.__all__) & set(ROOMS) == set()
    assert set(systems.__all__) <= set(dir(systems))


def test_importing_the_face_loads_no_engine():
    script = ("import sys, systems; print(sorted(m for m in ('control', "
              "'numpy', 'scipy', 'numba', 'matplotlib', 'blocks') "
              "if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', script], capture_output=True,
                         text=True, check=True, cwd=ROOT).stdout
    assert out.strip() == '[]'


def test_the_face_reads_rooms_as_attributes():
    assert systems.studies.paper.metrics_table.__name__ == 'metrics_table'
    assert callable(systems.widgets.payload_explorer)
    assert systems.analysis.metrics.identity_residual.__name__ == \
        'identity_residual'
    assert callable(systems.verify)       # the function, not a module
    with pytest.raises(AttributeError, match='no attribute'):
        systems.no_such_room  # noqa: B018


def _listed_rooms():
    """The table of rooms of docs/rooms.md (the site's page of rooms,
    before its first section): the first column's paths."""
    text = (ROOT / 'docs' / 'rooms.md').read_text()
    table = text.split('\n## ', 1)[0]
    return re.findall(r'^\| `systems/([\w/.]+)` \|', table, re.M)


def test_the_table_of_rooms_matches_the_tree():
    listed = _listed_rooms()
    packages = sorted(
        str(p.parent.relative_to(ROOT / 'systems')) + '/'
        for p in (ROOT / 'systems').rglob('__init__.py')
        if p.parent != ROOT / 'systems')
    modules = sorted(p.name for p in (ROOT / 'systems').glob('*.py')
                     if p.name != '__init__.py')
    assert sorted(listed) == sorted(packages + modules)
