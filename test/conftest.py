"""Shared test set-up: DDS kept on this machine, unique ROS domains, managed child processes."""
import itertools
import os
import random
import subprocess
import sys
import time

import pytest

from flapping_ros.ros import processes

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The Fast DDS profile every process of the tests uses: shared memory and UDP on 127.0.0.1.
FASTDDS_PROFILE = os.path.join(REPO, 'config', 'fastdds_localhost.xml')
assert os.path.isfile(FASTDDS_PROFILE), f'missing {FASTDDS_PROFILE}'

# Everything the tests start (and rclpy in this process) keeps DDS on loopback / shared memory.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = FASTDDS_PROFILE
os.environ.setdefault('MPLBACKEND', 'Agg')
_venv = os.path.dirname(os.path.dirname(sys.executable))
if _venv not in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (_venv, os.environ.get('AMENT_PREFIX_PATH')) if p)

# Domain ids 1..100, starting at a random offset so that concurrent runs rarely collide.
_domains = itertools.count(random.Random(os.getpid()).randrange(100))


def wait_until(predicate, timeout, what):
    """Poll ``predicate`` every 10 ms until it is true; fail the test after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.01)


def with_process_tails(error, processes, lines=15):
    """``error`` (an AssertionError) re-raised with the last output lines of ``processes``."""
    tails = '\n'.join(f'--- {" ".join(p.cmd[:3])}:\n' + '\n'.join(p.lines[-lines:])
                      for p in processes)
    return AssertionError(f'{error}\n{tails}')


def next_domain_id():
    """A ROS_DOMAIN_ID for one test, not used by any other test of this run."""
    return 1 + next(_domains) % 100


class ManagedProcess(processes.ManagedProcess):
    """The package's managed child process (flapping_ros.ros.processes, also the demo's); a
    wait that times out fails the test."""

    def wait_for(self, pattern, timeout=20.0):
        """Block until a line matches ``pattern`` (regex); returns the match or fails the test."""
        try:
            return super().wait_for(pattern, timeout)
        except processes.ProcessWaitTimeout as error:
            pytest.fail(str(error))

    def wait(self, timeout):
        """Wait for exit; returns the exit code (fails the test on timeout)."""
        try:
            return super().wait(timeout)
        except processes.ProcessWaitTimeout as error:
            pytest.fail(str(error))


@pytest.fixture
def ros_domain():
    """A unique ROS_DOMAIN_ID for this test (int)."""
    return next_domain_id()


@pytest.fixture
def ros_env(ros_domain):
    """Environment for child ROS processes: unique domain, DDS on localhost, unbuffered."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = FASTDDS_PROFILE
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    return env


@pytest.fixture
def launch(ros_env):
    """``launch(cmd, env=None, cwd=None) -> ManagedProcess``; each is killed at teardown."""
    started = []

    def _launch(cmd, env=None, cwd=None):
        process = ManagedProcess([str(part) for part in cmd], env or ros_env, cwd)
        started.append(process)
        return process

    yield _launch
    for process in started:
        process.kill()


def venv_bin(name):
    """Path of a console script installed next to this Python (the project's venv)."""
    return os.path.join(os.path.dirname(sys.executable), name)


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


def installed_env(prefix, base_env):
    """Environment of a shell that sourced the colcon install (prefix paths prepended)."""
    env = dict(base_env)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (str(prefix), base_env.get('AMENT_PREFIX_PATH')) if p)
    version = f'python{sys.version_info.major}.{sys.version_info.minor}'
    site = prefix / 'lib' / version / 'site-packages'
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(site), base_env.get('PYTHONPATH')) if p)
    env['PATH'] = os.pathsep.join((os.path.dirname(sys.executable), base_env.get('PATH', '')))
    return env
