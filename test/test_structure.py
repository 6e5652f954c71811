"""The package's structure, read from its source (no imports, no ROS).

* no import cycle among ``trajectory_planner`` modules, module-level and function-level imports
  alike (an import inside a function closes a cycle at run time just as well);
* the core (everything outside ``ros/`` and ``commands/``) does not import rclpy or ROS message
  packages; ``cli.py`` only inside functions (the subcommands that talk to ROS);
* no file under ``trajectory_planner/`` is longer than 600 lines;
* every rclpy Node subclass in ``ros/`` is defined at module level (not built inside a function).

Each checker works on any package directory; the ``test_checker_*`` tests run it on small
synthetic packages in tmp_path, once with the violation and once without.
"""
import ast
import pathlib
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = 'trajectory_planner'
MAX_LINES = 600
ROS_SUBPACKAGES = ('ros', 'commands')      # may import rclpy and messages


# -- the walker ---------------------------------------------------------------------------------
def package_modules(pkg_dir):
    """{dotted module name: path} of every .py file of the package at ``pkg_dir`` (a directory
    whose name is the package name); a package's ``__init__.py`` is the package's own name."""
    pkg_dir = pathlib.Path(pkg_dir)
    modules = {}
    for path in sorted(pkg_dir.rglob('*.py')):
        rel = path.relative_to(pkg_dir.parent).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts.pop()
        modules['.'.join(parts)] = path
    return modules


def _is_package(name, modules):
    return modules[name].name == '__init__.py'


def _with_parents(name, modules):
    """``name`` and the packages above it that are modules of ours: importing a.b.c runs a and
    a.b (their ``__init__``) first."""
    parts = name.split('.')
    return [n for n in ('.'.join(parts[:k]) for k in range(1, len(parts) + 1)) if n in modules]


def _resolve_from(module, node, modules):
    """The module a ``from ... import`` statement in ``module`` names (relative levels
    resolved)."""
    if not node.level:
        return node.module or ''
    base = module.split('.')
    if not _is_package(module, modules):
        base = base[:-1]                     # a plain module's level 1 is its package
    if node.level > 1:
        base = base[:len(base) - (node.level - 1)]
    return '.'.join(base + ([node.module] if node.module else []))


def _scoped_imports(tree):
    """(node, in_function) for every Import/ImportFrom of the tree."""
    out = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out.append((child, in_function))
            visit(child, in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
    visit(tree, False)
    return out


def _string_constants(tree):
    """{name: [str]} of the module-level assignments of a string or a list/tuple of strings."""
    out = {}
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            v = node.value
            items = v.elts if isinstance(v, (ast.List, ast.Tuple)) else [v]
            if all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in items):
                for t in targets:
                    if isinstance(t, ast.Name):
                        out[t.id] = [e.value for e in items]
    return out


def _dynamic_imports(tree, modules):
    """(names, line, in_function) of ``importlib.import_module(...)`` / ``__import__(...)``
    calls whose argument is known from the source: a string, a module-level string (list)
    constant or a loop variable over one, or an f-string with a constant 'pkg.sub.' prefix (all
    the modules under that prefix)."""
    constants = _string_constants(tree)
    loops = {}                                  # loop variable -> iterated constant name
    for node in ast.walk(tree):
        if (isinstance(node, ast.For) and isinstance(node.target, ast.Name)
                and isinstance(node.iter, ast.Name) and node.iter.id in constants):
            loops[node.target.id] = constants[node.iter.id]
    out = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Call) and child.args:
                f = child.func
                fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, 'id', None)
                if fname in ('import_module', '__import__'):
                    arg = child.args[0]
                    names = []
                    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                        names = [arg.value]
                    elif isinstance(arg, ast.Name):
                        names = loops.get(arg.id) or constants.get(arg.id) or []
                    elif (isinstance(arg, ast.JoinedStr) and arg.values
                          and isinstance(arg.values[0], ast.Constant)
                          and str(arg.values[0].value).endswith('.')):
                        prefix = arg.values[0].value
                        names = [m for m in modules if m.startswith(prefix)
                                 and '.' not in m[len(prefix):]]
                    out.extend((n, child.lineno, in_function) for n in names)
            visit(child, in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
    visit(tree, False)
    return out


def imported_names(module, path, modules):
    """[(imported dotted name, line, in_function)] of every import statement of a module, with
    relative imports resolved; ``from x import y`` names ``x.y`` when that is a submodule of ours,
    else ``x``; ``importlib.import_module`` calls whose argument the source gives count too.
    Names outside the package are kept (the ROS check needs them)."""
    tree = ast.parse(pathlib.Path(path).read_text(), filename=str(path))
    out = _dynamic_imports(tree, modules)
    for node, in_function in _scoped_imports(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                out.append((alias.name, node.lineno, in_function))
        else:
            target = _resolve_from(module, node, modules)
            subs = [f'{target}.{a.name}' for a in node.names if f'{target}.{a.name}' in modules]
            if len(subs) < len(node.names):          # an attribute of target: target runs first
                out.append((target, node.lineno, in_function))
            out.extend((sub, node.lineno, in_function) for sub in subs)
    return out


def import_graph(pkg_dir):
    """{module: {imported module of the package: (line, in_function)}}: what each module runs
    when it is imported or its functions are called (package ``__init__``s included)."""
    modules = package_modules(pkg_dir)
    graph = {}
    for module, path in modules.items():
        edges = graph.setdefault(module, {})
        for name, line, in_function in imported_names(module, path, modules):
            for target in _with_parents(name, modules):
                # a package above the importer is already running its __init__: only a name
                # taken from it (not one of its submodules) depends on it
                implied_ancestor = target != name and module.startswith(target + '.')
                if target != module and target not in edges and not implied_ancestor:
                    edges[target] = (line, in_function)
    return graph, modules


def import_cycles(pkg_dir):
    """The import cycles of the package: one list of 'a:line -> b' steps per strongly connected
    component of more than one module (Tarjan), each shown as one cycle through it."""
    graph, modules = import_graph(pkg_dir)
    index, low, stack, on_stack, sccs = {}, {}, [], set(), []

    def strongconnect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                sccs.append(set(scc))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    cycles = []
    for scc in sccs:
        start = min(scc)
        # breadth-first from start back to start inside the component: the shortest cycle
        prev, frontier, seen = {}, [start], {start}
        while frontier and start not in prev:
            nxt = []
            for v in frontier:
                for w in sorted(graph[v]):
                    if w in scc and w == start and start not in prev:
                        prev[start] = v
                    elif w in scc and w not in seen:
                        seen.add(w)
                        prev[w] = v
                        nxt.append(w)
            frontier = nxt
        path, v = [start], prev[start]
        while v != start:
            path.append(v)
            v = prev[v]
        path.append(start)
        path.reverse()
        steps = []
        for a, b in zip(path, path[1:]):
            line, in_function = graph[a][b]
            where = modules[a].relative_to(pathlib.Path(pkg_dir).parent)
            steps.append(f'{a} ({where}:{line}{", in a function" if in_function else ""}) -> {b}')
        cycles.append(steps)
    return cycles


def is_ros_package(name):
    """rclpy, builtin_interfaces, rosidl*, and message/service/interface packages."""
    top = name.split('.')[0]
    return (top in ('rclpy', 'builtin_interfaces') or top.startswith('rosidl')
            or top.endswith(('_msgs', '_srvs', '_interfaces')))


def ros_imports_in_core(pkg_dir):
    """['path:line imports name'] for ROS imports in core modules (outside ``ros/`` and
    ``commands/``); in ``cli.py`` only module-level ones count."""
    modules = package_modules(pkg_dir)
    pkg = pathlib.Path(pkg_dir).name
    bad = {}
    for module, path in modules.items():
        parts = module.split('.')
        if len(parts) > 1 and parts[1] in ROS_SUBPACKAGES:
            continue
        for name, line, in_function in imported_names(module, path, modules):
            if name.split('.')[0] == pkg or not is_ros_package(name):
                continue
            if module == f'{pkg}.cli' and in_function:
                continue
            where = path.relative_to(pathlib.Path(pkg_dir).parent)
            # one entry per statement (``from x import y`` names x and x.y): the first, x
            bad.setdefault((str(where), line), f'{where}:{line} imports {name}' + (
                ' (inside a function)' if in_function else ' (module level)'))
    return [bad[k] for k in sorted(bad)]


def long_files(pkg_dir, limit=MAX_LINES):
    """['path: N lines'] of the files under ``pkg_dir`` (any kind) longer than ``limit``."""
    out = []
    for path in sorted(pathlib.Path(pkg_dir).rglob('*')):
        if path.is_file() and '__pycache__' not in path.parts and path.suffix != '.pyc':
            n = len(path.read_bytes().splitlines())
            if n > limit:
                out.append(f'{path.relative_to(pathlib.Path(pkg_dir).parent)}: {n} lines')
    return out


def _base_names(cls):
    names = []
    for b in cls.bases:
        if isinstance(b, ast.Name):
            names.append(b.id)
        elif isinstance(b, ast.Attribute):
            names.append(b.attr)
    return names


def _class_statements(tree):
    """[(ClassDef, inside a function)] of a module's tree."""
    classes = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                classes.append((child, in_function))
            visit(child, in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
    visit(tree, False)
    return classes


def nested_node_classes(ros_dir):
    """['path:line class X'] for Node subclasses (``Node``, ``rclpy.node.Node``, or a class of
    the same module derived from one) whose class statement is inside a function."""
    out = []
    for path in sorted(pathlib.Path(ros_dir).glob('*.py')):
        classes = _class_statements(ast.parse(path.read_text(), filename=str(path)))
        node_classes = {'Node'}
        changed = True
        while changed:                  # classes derived from Node subclasses of this module
            changed = False
            for cls, _ in classes:
                if cls.name not in node_classes and node_classes & set(_base_names(cls)):
                    node_classes.add(cls.name)
                    changed = True
        for cls, in_function in classes:
            if in_function and node_classes & set(_base_names(cls)):
                out.append(f'{path.relative_to(pathlib.Path(ros_dir).parent.parent)}:'
                           f'{cls.lineno} class {cls.name}')
    return out


# -- the package --------------------------------------------------------------------------------
PKG_DIR = ROOT / PACKAGE


def test_no_import_cycles():
    cycles = import_cycles(PKG_DIR)
    assert not cycles, 'import cycles:\n' + '\n'.join('  ' + '\n    '.join(c) for c in cycles)


def test_core_does_not_import_ros():
    bad = ros_imports_in_core(PKG_DIR)
    assert not bad, 'ROS imports in the core:\n' + '\n'.join(bad)


def test_no_file_over_600_lines():
    bad = long_files(PKG_DIR)
    assert not bad, f'files over {MAX_LINES} lines:\n' + '\n'.join(bad)


def test_node_classes_are_defined_at_module_level():
    bad = nested_node_classes(PKG_DIR / 'ros')
    assert not bad, 'Node subclasses built inside a function:\n' + '\n'.join(bad)


def test_the_walker_sees_the_package():
    # the checks above would pass vacuously on an empty or misread tree
    graph, modules = import_graph(PKG_DIR)
    assert {f'{PACKAGE}.profiles', f'{PACKAGE}.ros.planner', f'{PACKAGE}.cli'} <= set(modules)
    assert f'{PACKAGE}.errors' in graph[f'{PACKAGE}.profiles.trapezoid']
    assert any(is_ros_package(n) for n, _, _ in imported_names(
        f'{PACKAGE}.ros.planner', modules[f'{PACKAGE}.ros.planner'], modules))


# -- the checkers on synthetic packages ---------------------------------------------------------
def make_package(tmp_path, files):
    """Write {relative path: source} under tmp_path/pkg; returns the package directory."""
    root = tmp_path / 'pkg'
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    for d in [root] + [p for p in root.rglob('*') if p.is_dir()]:
        (d / '__init__.py').touch()
    return root


def cycle_members(pkg_dir):
    return [sorted({step.split(' ')[0] for step in c}) for c in import_cycles(pkg_dir)]


def test_checker_finds_a_module_level_cycle(tmp_path):
    pkg = make_package(tmp_path, {'a.py': 'from . import b\n', 'b.py': 'from .a import x\n',
                                  'c.py': 'import pkg.a\n'})
    assert cycle_members(pkg) == [['pkg.a', 'pkg.b']]
    (pkg / 'b.py').write_text('import os\n')
    assert cycle_members(pkg) == []


def test_checker_finds_a_cycle_through_a_function_level_import(tmp_path):
    pkg = make_package(tmp_path, {
        'spec.py': 'def load():\n    from .task_space import plan\n    return plan\n',
        'task_space.py': 'from .spec import load\n'})
    (cycle,) = import_cycles(pkg)
    assert cycle_members(pkg) == [['pkg.spec', 'pkg.task_space']]
    assert any('in a function' in step for step in cycle)
    (pkg / 'spec.py').write_text('def load():\n    return None\n')
    assert import_cycles(pkg) == []


def test_checker_resolves_relative_and_submodule_imports(tmp_path):
    pkg = make_package(tmp_path, {
        'core/__init__.py': 'CONST = 1\n',
        'core/x.py': 'from .. import top\n',              # level 2: pkg.top
        'core/y.py': 'VALUE = 2\n',
        'top.py': 'from .core import CONST\n',             # an attribute: pkg.core only
        'other.py': 'from .core import y\n'})              # a submodule: pkg.core.y
    graph, _ = import_graph(pkg)
    assert set(graph['pkg.core.x']) == {'pkg.top'}
    assert set(graph['pkg.top']) == {'pkg.core'}
    assert set(graph['pkg.other']) == {'pkg.core', 'pkg.core.y'}
    assert cycle_members(pkg) == []
    # pkg.core's __init__ importing x closes core -> core.x -> top -> core
    (pkg / 'core' / '__init__.py').write_text('from . import x\nCONST = 1\n')
    assert cycle_members(pkg) == [['pkg.core', 'pkg.core.x', 'pkg.top']]


def test_checker_counts_the_package_init_of_a_submodule_import(tmp_path):
    # a imports sub.m, which runs sub/__init__, which imports a
    pkg = make_package(tmp_path, {'a.py': 'import pkg.sub.m\n', 'sub/__init__.py':
                                  'from pkg import a\n', 'sub/m.py': 'X = 1\n'})
    assert cycle_members(pkg) == [['pkg.a', 'pkg.sub']]
    (pkg / 'sub' / '__init__.py').write_text('')
    assert cycle_members(pkg) == []


def test_checker_follows_import_module_with_names_from_the_source(tmp_path):
    pkg = make_package(tmp_path, {
        'spec.py': '''
            import importlib
            PLUGINS = ['pkg.task_space']

            def load():
                for mod in PLUGINS:
                    importlib.import_module(mod)
            ''',
        'task_space.py': 'def register():\n    from . import spec\n',
        'cli.py': 'import importlib\n\ndef command(name):\n'
                  '    return importlib.import_module(f"pkg.commands.{name}")\n',
        'commands/send.py': 'X = 1\n',
        'other.py': 'import importlib\nimportlib.import_module("pkg.cli")\n'})
    graph, _ = import_graph(pkg)
    assert 'pkg.task_space' in graph['pkg.spec']
    assert 'pkg.commands.send' in graph['pkg.cli']
    assert 'pkg.cli' in graph['pkg.other']
    assert cycle_members(pkg) == [['pkg.spec', 'pkg.task_space']]
    (pkg / 'task_space.py').write_text('def register():\n    return None\n')
    assert cycle_members(pkg) == []


def test_checker_finds_ros_imports_in_the_core(tmp_path):
    pkg = make_package(tmp_path, {
        'profiles.py': 'import numpy\n',
        'timing.py': 'def f():\n    from std_msgs.msg import String\n',
        'bag.py': 'import rclpy.serialization\n',
        'spec.py': 'from builtin_interfaces.msg import Time\n',
        'cli.py': 'import argparse\n\ndef demo():\n    import rclpy\n',
        'ros/node.py': 'import rclpy\nfrom sensor_msgs.msg import JointState\n',
        'commands/send.py': 'from std_srvs.srv import Trigger\n'})
    bad = ros_imports_in_core(pkg)
    assert [b.split(':')[0] for b in bad] == ['pkg/bag.py', 'pkg/spec.py', 'pkg/timing.py']
    (pkg / 'cli.py').write_text('import rclpy\n')           # module level: not allowed there
    assert 'pkg/cli.py:1 imports rclpy (module level)' in ros_imports_in_core(pkg)
    for rel in ('timing.py', 'bag.py', 'spec.py', 'cli.py'):
        (pkg / rel).write_text('import numpy\n')
    assert ros_imports_in_core(pkg) == []


@pytest.mark.parametrize('name, ros', [
    ('rclpy', True), ('rclpy.node', True), ('std_msgs.msg', True), ('std_srvs.srv', True),
    ('rcl_interfaces.msg', True), ('builtin_interfaces.msg', True), ('rosidl_runtime_py', True),
    ('numpy', False), ('scipy.interpolate', False), ('yaml', False), ('mcap.reader', False),
    ('rosbags.highlevel', False)])
def test_ros_package_names(name, ros):
    assert is_ros_package(name) is ros


def test_checker_finds_long_files(tmp_path):
    pkg = make_package(tmp_path, {'ok.py': 'x = 1\n' * MAX_LINES,
                                  'robots/arm.yaml': 'a: 1\n' * (MAX_LINES + 1)})
    assert long_files(pkg) == [f'pkg/robots/arm.yaml: {MAX_LINES + 1} lines']
    (pkg / 'robots' / 'arm.yaml').write_text('a: 1\n')
    assert long_files(pkg) == []


def test_checker_finds_node_classes_built_in_functions(tmp_path):
    pkg = make_package(tmp_path, {
        'ros/planner.py': '''
            from rclpy.node import Node

            def _make_node_class():
                class PlannerNode(Node):
                    pass
                return PlannerNode
            ''',
        'ros/sim.py': '''
            import rclpy.node

            class Base(rclpy.node.Node):
                pass

            def make():
                class Sim(Base):
                    pass
                class Helper:
                    pass
                return Sim, Helper
            ''',
        'ros/kin.py': '''
            from rclpy.node import Node

            class KinematicsNode(Node):
                class Options:
                    pass
            '''})
    bad = nested_node_classes(pkg / 'ros')
    assert bad == ['pkg/ros/planner.py:5 class PlannerNode', 'pkg/ros/sim.py:8 class Sim']
    (pkg / 'ros' / 'planner.py').write_text('from rclpy.node import Node\n\n\n'
                                           'class PlannerNode(Node):\n    pass\n')
    (pkg / 'ros' / 'sim.py').write_text('import rclpy.node\n\n\nclass Sim(rclpy.node.Node):\n'
                                       '    pass\n')
    assert nested_node_classes(pkg / 'ros') == []
