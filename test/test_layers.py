"""The package's layers (issue 8, item 2): what each subpackage of flapping_ros may import.

Lowest first: util < model < rig, bag < recording, live_view < studies < paper < ros < cli. A
module imports only from its own layer or a lower one; rig and bag, recording and live_view are
side by side (neither imports the other). Only ros/ imports ROS libraries (rclpy, rosidl_*,
ament_index_python, rcl_interfaces, ``*_msgs`` / ``*_srvs`` ...), at module level or inside a
function. cli/ may import ros/ only
inside a function (the one that runs a node); nothing below cli/ imports cli/.

Two independent checks: every module outside ros/ is imported in a fresh interpreter with the
ROS libraries blocked in ``sys.modules``, and the source of every module is read with ``ast``
for module-level and function-level imports (which catches the imports an import run never
executes).
"""
import ast
import json
import os
import subprocess
import sys
import textwrap

import pytest

PACKAGE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                       'flapping_ros')
#: layer -> rank; a module may import from a layer of lower rank, or from its own layer.
#: live_view (the Foxglove view, ROS-free: foxglove SDK, bag, model) sits beside recording.
RANK = {'util': 0, 'model': 1, 'rig': 2, 'bag': 2, 'recording': 3, 'live_view': 3, 'studies': 4,
        'paper': 5, 'ros': 6, 'cli': 7}
#: Blocked by name in the import run, as issue 8 asks.
BLOCKED = ('rclpy', 'rosidl_runtime_py', 'ament_index_python')
_ROS_NAMES = {'rclpy', 'ament_index_python', 'rcl_interfaces', 'builtin_interfaces', 'std_srvs',
              'rpyutils', 'rmw', 'launch', 'launch_ros', 'rosbag2_py', 'tf2_ros', 'tf2_py'}


def is_ros_library(name):
    """True for a top-level module name of ROS 2 (``rosbags`` and ``mcap`` are not)."""
    return (name in _ROS_NAMES or name.startswith('rosidl_')
            or name.endswith(('_msgs', '_srvs', '_interfaces')))


def package_modules(root=PACKAGE):
    """``[(module name, layer or None for the top level, path)]`` of every .py under ``root``."""
    out = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != '__pycache__')
        for name in sorted(files):
            if not name.endswith('.py'):
                continue
            path = os.path.join(folder, name)
            parts = os.path.relpath(path, os.path.dirname(root))[:-3].split(os.sep)
            if parts[-1] == '__init__':
                parts.pop()
            layer = parts[1] if len(parts) > 1 and os.path.isdir(
                os.path.join(root, parts[1])) else None
            out.append(('.'.join(parts), layer, path))
    return out


def imports(source, module):
    """``[(imported module, line, lazy)]`` in ``source`` of ``module`` (a dotted name).

    ``module`` of a package's ``__init__.py`` ends in ``.__init__``. ``lazy`` is True inside a
    function (or lambda): the import runs only when it is called. ``from pkg import name`` gives
    ``pkg.name`` (the name may be a submodule); relative imports are resolved against
    ``module``; ``importlib.import_module('literal')`` and ``__import__('literal')`` count too.
    """
    found = []

    def visit(node, lazy):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                found.extend((alias.name, child.lineno, lazy) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ''
                if child.level:
                    base = '.'.join(module.split('.')[:-child.level] + ([base] if base else []))
                found.extend((base if alias.name == '*' else f'{base}.{alias.name}',
                              child.lineno, lazy) for alias in child.names)
            elif (isinstance(child, ast.Call) and child.args
                  and isinstance(child.args[0], ast.Constant)
                  and isinstance(child.args[0].value, str)
                  and ((isinstance(child.func, ast.Attribute)
                        and child.func.attr == 'import_module')
                       or (isinstance(child.func, ast.Name)
                           and child.func.id in ('import_module', '__import__')))):
                found.append((child.args[0].value, child.lineno, lazy))
            visit(child, lazy or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                    ast.Lambda)))

    visit(ast.parse(source), False)
    return found


def violations(modules, read=lambda path: open(path, encoding='utf-8').read()):
    """One line per import that breaks the layer rules, ``path:line: what is wrong``."""
    out = []
    unknown = sorted({layer for _, layer, _ in modules if layer is not None and layer not in RANK})
    out.extend(f'flapping_ros/{layer}/ is not a layer of test_layers.RANK: give it its place in '
               'the order' for layer in unknown)
    for module, layer, path in modules:
        if layer in unknown:
            continue
        name = module + '.__init__' if path.endswith('__init__.py') else module
        for target, line, lazy in imports(read(path), name):
            where = f'{os.path.relpath(path, os.path.dirname(PACKAGE))}:{line}'
            how = 'inside a function' if lazy else 'at module level'
            top, *rest = target.split('.')
            if is_ros_library(top):
                line = (f'{where}: imports {top} {how}; only flapping_ros/ros/ imports ROS '
                        'libraries')
                if layer != 'ros' and line not in out:    # once per import statement
                    out.append(line)
                continue
            if top != 'flapping_ros':
                continue
            if not rest or rest[0] == '__version__':
                continue
            target_layer = rest[0]
            if target_layer in unknown:
                continue
            if target_layer not in RANK:
                if layer is not None and target_layer != layer:
                    out.append(f'{where}: imports {target} (the top-level API) {how}; '
                               'import it from its own layer instead')
                continue
            if layer is None:               # the top-level API: anything below ros/
                if RANK[target_layer] >= RANK['ros']:
                    out.append(f'{where}: the top-level package imports {target} {how}')
                continue
            if layer == 'cli' and target_layer == 'ros':
                if not lazy:
                    out.append(f'{where}: imports {target} at module level; cli/ imports '
                               'ros/ only inside the function that runs a node')
                continue
            if target_layer == layer or RANK[target_layer] < RANK[layer]:
                continue
            out.append(f'{where}: {layer}/ imports {target} {how}; {layer}/ may import '
                       f'only from its own layer or below '
                       f'({", ".join(n for n, r in RANK.items() if r < RANK[layer])})')
    return out


def test_the_checker_finds_what_it_is_for():
    # The rules on a made-up tree, so that this test stays able to fail once the tree is clean.
    sources = {
        'model/a.py': 'import numpy\nfrom flapping_ros.util import errors\n'
                      'def f():\n    import rclpy\n',
        'rig/b.py': 'from flapping_ros.bag import format\n',
        'bag/c.py': 'from . import cdr\nfrom .. import model\n'
                    'def g():\n    from ament_index_python.packages import x\n',
        'cli/d.py': 'from flapping_ros.ros import qos\n'
                    'def main():\n    from flapping_ros.ros import sim_node\n'
                    '    importlib.import_module("flapping_ros.ros.replay_node")\n',
        'ros/e.py': 'import rclpy\nfrom std_msgs.msg import String\n'
                    'from flapping_ros.cli.options import x\n',
        'studies/f.py': 'class K:\n    from flapping_ros.paper import data\n',
        'util/g.py': 'import rosbags\nimport mcap\nfrom flapping_ros import __version__\n',
    }
    modules = [('flapping_ros.' + path[:-3].replace('/', '.'), path.split('/')[0],
                os.path.join(PACKAGE, path)) for path in sources]
    found = violations(modules, read=lambda p: sources[os.path.relpath(p, PACKAGE)])
    assert [line.split(': ', 1)[0] for line in found] == [
        'flapping_ros/model/a.py:4', 'flapping_ros/rig/b.py:1', 'flapping_ros/bag/c.py:4',
        'flapping_ros/cli/d.py:1', 'flapping_ros/ros/e.py:3', 'flapping_ros/studies/f.py:2'], \
        '\n'.join(found)
    assert 'only flapping_ros/ros/ imports ROS libraries' in found[0]
    assert 'rig/ imports flapping_ros.bag.format at module level' in found[1]
    assert 'cli/ imports ros/ only inside the function' in found[3]


def test_relative_imports_resolve_against_the_module():
    assert [t for t, _, _ in imports('from . import cdr\nfrom ..model import x\n',
                                     'flapping_ros.bag.format')] == [
        'flapping_ros.bag.cdr', 'flapping_ros.model.x']
    assert [t for t, _, _ in imports('from . import cdr\n', 'flapping_ros.bag.__init__')] == [
        'flapping_ros.bag.cdr']


def test_only_ros_imports_ros_libraries_and_imports_follow_the_layer_order():
    modules = package_modules()
    assert {layer for _, layer, _ in modules} >= set(RANK), 'a layer is missing'
    found = violations(modules)
    assert not found, 'imports against the layers:\n' + '\n'.join(found)


@pytest.mark.slow
def test_every_module_outside_ros_imports_with_the_ros_libraries_blocked():
    names = [module for module, layer, path in package_modules()
             if layer != 'ros' and not path.endswith('__main__.py')]
    assert len(names) > 40 and 'flapping_ros.cli.main' in names
    script = textwrap.dedent(f'''
        import importlib, importlib.abc, json, sys
        sys.path.insert(0, {os.path.dirname(PACKAGE)!r})
        for name in {BLOCKED!r}:
            sys.modules[name] = None
        ros_names = {sorted(_ROS_NAMES)!r}

        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                top = name.split('.')[0]
                if (top in ros_names or top.startswith('rosidl_')
                        or top.endswith(('_msgs', '_srvs', '_interfaces'))):
                    raise ImportError(f'{{name}} is blocked (a ROS library)')

        sys.meta_path.insert(0, Block())
        failed = []
        for name in {names!r}:
            try:
                importlib.import_module(name)
            except Exception as error:
                failed.append(f'{{name}}: {{type(error).__name__}}: {{error}}')
        print(json.dumps(failed))
    ''')
    env = dict(os.environ, MPLBACKEND='Agg')
    env.pop('PYTHONPATH', None)
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    failed = json.loads(result.stdout.strip().splitlines()[-1])
    assert not failed, 'modules that need a ROS library to import:\n' + '\n'.join(failed)
