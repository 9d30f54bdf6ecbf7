"""The package builds with colcon like any ament_python package, and its executables start."""
import os
import subprocess
import sys

import pytest
from helpers.processes import installed_env

pytestmark = pytest.mark.slow

EXECUTABLES = ('sim', 'record', 'replay', 'analyze', 'foxglove', 'flapping-ros')


def test_ament_index_marker_and_package_share(colcon_install):
    index = colcon_install / 'share' / 'ament_index' / 'resource_index'
    marker = index / 'packages' / 'flapping_ros'
    assert marker.is_file()
    assert (colcon_install / 'share' / 'flapping_ros' / 'package.xml').is_file()
    assert (colcon_install / 'share' / 'flapping_ros' / 'config' / 'aero_constants.yaml').is_file()
    share = colcon_install / 'share' / 'flapping_ros'
    assert (share / 'config' / 'fastdds_localhost.xml').is_file()
    assert (share / 'config' / 'foxglove_layout.json').is_file()
    for name in ('rig.launch.py', 'rig.launch.xml'):   # where `ros2 launch flapping_ros` looks
        assert (colcon_install / 'share' / 'flapping_ros' / 'launch' / name).is_file(), name


def test_executables_installed_where_ros2_run_looks(colcon_install):
    libexec = colcon_install / 'lib' / 'flapping_ros'
    for name in EXECUTABLES:
        path = libexec / name
        assert path.is_file(), f'{name} missing from {libexec}'
        assert os.access(path, os.X_OK), f'{name} is not executable'


def test_installed_package_is_found_through_the_ament_index(colcon_install):
    env = installed_env(colcon_install, os.environ)
    code = ('from ament_index_python.packages import get_package_share_directory as g; '
            'print(g("flapping_ros"))')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == str(colcon_install / 'share' / 'flapping_ros')


def test_installed_command_runs_from_the_install_tree(colcon_install):
    env = installed_env(colcon_install, os.environ)
    exe = colcon_install / 'lib' / 'flapping_ros' / 'flapping-ros'
    code = ('import flapping_ros, sys; print(flapping_ros.__file__)')
    where = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                           text=True, check=True, cwd=colcon_install).stdout.strip()
    assert where.startswith(str(colcon_install)), where
    result = subprocess.run([str(exe), 'solve', '-M', '1', '-A', '1', '--re-f', '10'], env=env,
                            capture_output=True, text=True, timeout=60, cwd=colcon_install)
    assert result.returncode == 0, result.stderr
    assert 'stationary state: stable' in result.stdout
    bad = subprocess.run([str(exe), 'solve', '-M', '0', '-A', '1', '--re-f', '10'], env=env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and 'error' in bad.stderr


def test_type_hint_marker_is_installed_next_to_the_package(colcon_install):
    # PEP 561: type checkers use the installed package's hints only if py.typed ships with it.
    markers = sorted(colcon_install.glob('lib/python*/site-packages/flapping_ros/py.typed'))
    assert len(markers) == 1, sorted(p.name for p in colcon_install.rglob('py.typed'))
    assert (markers[0].parent / '__init__.py').is_file()
