"""Child processes of the tests: unique ROS domains, managed processes, event waits.

Every test that starts a process keeps DDS on this machine (the environment set in
``test/conftest.py``), uses a ROS_DOMAIN_ID from :func:`next_domain_id`, and ends every process
it started by pid (:class:`ManagedProcess`).
"""
import itertools
import os
import random
import sys
import time

import pytest

from flapping_ros.ros import processes

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: The Fast DDS profile every process of the tests uses: shared memory and UDP on 127.0.0.1.
FASTDDS_PROFILE = os.path.join(REPO, 'config', 'fastdds_localhost.xml')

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


def venv_bin(name):
    """Path of a console script installed next to this Python (the project's venv)."""
    return os.path.join(os.path.dirname(sys.executable), name)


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


def child_env(domain, base=None):
    """Environment for child ROS processes on ``domain``: DDS on localhost, unbuffered output."""
    env = dict(os.environ if base is None else base)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               FASTRTPS_DEFAULT_PROFILES_FILE=FASTDDS_PROFILE, PYTHONUNBUFFERED='1',
               RCUTILS_LOGGING_BUFFERED_STREAM='0')
    return env


def run_group(cmd, timeout, env=None):
    """``subprocess.run`` in a new process group, all of it killed when ``timeout`` [s] passes.

    A command that starts workers of its own (the paper's process pool, Dask) leaves none
    behind: on timeout the whole group gets SIGKILL, then ``subprocess.TimeoutExpired`` is
    raised as by ``subprocess.run``.
    """
    import signal
    import subprocess

    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


class ProcessGroup:
    """The processes one test or fixture starts; every one is killed (by pid) on exit.

    ``with ProcessGroup(env, cwd) as group: sim = group.start([...])``; ``group.started`` lists
    them in order (for :func:`with_process_tails`).
    """

    def __init__(self, env, cwd=None):
        self.env, self.cwd, self.started = env, cwd, []

    def start(self, cmd, env=None, cwd=None):
        """Start ``cmd`` (parts made strings) as a :class:`ManagedProcess`."""
        process = ManagedProcess([str(part) for part in cmd], env or self.env,
                                 cwd if cwd is not None else self.cwd)
        self.started.append(process)
        return process

    def __enter__(self):
        return self

    def kill_all(self):
        """Kill every process started (those already ended are left as they are)."""
        for process in self.started:
            process.kill()

    def __exit__(self, *exc_info):
        self.kill_all()
        return False
