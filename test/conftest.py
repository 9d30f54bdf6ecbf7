"""Fixtures shared by the tests; the helpers they use live in ``test/helpers/``.

Importing this file sets the environment every test and every process they start inherits:
DDS kept on this machine (loopback and shared memory), the Agg backend, the venv on
AMENT_PREFIX_PATH.
"""
import os
import subprocess
import sys

import pytest
from helpers.live_recording import record_live_run
from helpers.processes import FASTDDS_PROFILE, REPO, ProcessGroup, child_env, next_domain_id

assert os.path.isfile(FASTDDS_PROFILE), f'missing {FASTDDS_PROFILE}'

# Everything the tests start (and rclpy in this process) keeps DDS on loopback / shared memory.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = FASTDDS_PROFILE
os.environ.setdefault('MPLBACKEND', 'Agg')
_venv = os.path.dirname(os.path.dirname(sys.executable))
if _venv not in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (_venv, os.environ.get('AMENT_PREFIX_PATH')) if p)


#: Fixtures that start ROS processes: a test using one must be marked ``ros``. (``launch`` and
#: ``ros_env`` also start processes that are not ROS, e.g. a study: no rule for them.)
ROS_FIXTURES = {'live_run'}


def pytest_collection_modifyitems(config, items):
    """Refuse a run whose marks contradict what the tests use (docs/testing.md, "Marks")."""
    wrong = []
    for item in items:
        marks = {mark.name for mark in item.iter_markers()}
        uses = ROS_FIXTURES.intersection(getattr(item, 'fixturenames', ()))
        if uses and 'ros' not in marks:
            wrong.append(f'{item.nodeid}: uses {", ".join(sorted(uses))} but is not marked ros')
        if 'live' in marks and 'ros' not in marks:
            wrong.append(f'{item.nodeid}: marked live but not ros')
        if 'live_run' in uses and not {'live', 'slow'} <= marks:
            wrong.append(f'{item.nodeid}: uses live_run but is not marked live and slow')
    if wrong:
        raise pytest.UsageError('marks that contradict the fixtures:\n' + '\n'.join(wrong))


@pytest.fixture
def ros_domain():
    """A unique ROS_DOMAIN_ID for this test (int)."""
    return next_domain_id()


@pytest.fixture
def ros_env(ros_domain):
    """Environment for child ROS processes: unique domain, DDS on localhost, unbuffered."""
    return child_env(ros_domain)


@pytest.fixture
def launch(ros_env):
    """``launch(cmd, env=None, cwd=None) -> ManagedProcess``; each is killed at teardown."""
    with ProcessGroup(ros_env) as group:
        yield group.start


@pytest.fixture(scope='session')
def live_run(tmp_path_factory):
    """The live rig and two recorders, run once per session (``helpers.live_recording``).

    A dict: ``root``, ``full`` and ``killed`` (bag directories, pathlib.Path), ``kill_ns``
    (wall time of the SIGKILL of recorder K, ns), ``recorder`` and ``sim`` (their output).
    Used by test/ros/test_record_live.py, test/ros/test_replay_live.py and
    test/bag/test_bag_salvage.py; a failure of the run fails each of them with its reason.
    """
    return record_live_run(tmp_path_factory.mktemp('live'))


@pytest.fixture(scope='session')
def colcon_install(tmp_path_factory):
    """Build this package with colcon in a temporary workspace, as a ROS user would.

    Returns the install prefix of the package (``<ws>/install/flapping_ros``, a pathlib.Path).
    The sources are copied (tracked files only), so the build writes nothing into the repo.
    """
    import shutil

    ws = tmp_path_factory.mktemp('colcon_ws')
    src = ws / 'src' / 'flapping_ros'
    files = subprocess.run(['git', 'ls-files', '--cached', '--others', '--exclude-standard'],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        if not os.path.exists(os.path.join(REPO, name)):
            continue
        target = src / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(os.path.join(REPO, name), target)
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    result = subprocess.run([colcon, 'build', '--base-paths', 'src'], cwd=ws,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    return ws / 'install' / 'flapping_ros'
