"""Stale Fast DDS shared-memory files: SIGKILL leaves them, the cleanup removes only those.

Two real rigs (``sim`` in namespaces /a and /b) on one ROS domain. Which /dev/shm files each
owns is read from the kernel (/proc/locks: the flock'ed lock files, by inode), independently of
the cleanup's own criterion. Rig A is killed with SIGKILL: its files stay. The cleanup then
removes them, while rig B's files and locks survive and B keeps publishing to a subscriber in
this process. A ROS-free part checks the criterion on a scratch directory.
"""
import fcntl
import os
import signal
import time

import pytest
from helpers.proc_sockets import files_by_inode, flock_inodes
from helpers.processes import venv_bin

from flapping_ros.ros.shm_cleanup import MIN_AGE_S, remove_stale_files

SHM = '/dev/shm'


def _owned(pid):
    """{name: inode} of the files in /dev/shm process ``pid`` holds an flock on."""
    inodes = flock_inodes(pid)
    return {name: os.stat(os.path.join(SHM, name)).st_ino
            for name in files_by_inode(SHM, inodes)}


def _companions(lock_name):
    """The files that belong to a Fast DDS lock file (segment or port data, port mutex)."""
    base = lock_name[:-3]
    return [base, f'sem.{base}_mutex'] if '_port' in base else [base]


class _OdomCounter:
    def __init__(self, domain, topic):
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('shm_test_listener', context=self.context)
        self.count = 0
        self.node.create_subscription(Odometry, topic, self._on_message, 100, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_message(self, _):
        self.count += 1

    def wait_more(self, n, timeout=30.0):
        target, deadline = self.count + n, time.monotonic() + timeout
        while self.count < target:
            assert time.monotonic() < deadline, f'only {self.count} of {target} odom messages'
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.skipif(not os.path.isdir(SHM), reason='no /dev/shm')
def test_sigkill_leftovers_removed_and_live_rig_untouched(launch, ros_domain):
    rigs = {}
    for name in ('a', 'b'):
        rigs[name] = launch([venv_bin('sim'), '--ros-args', '-r', f'__ns:=/{name}',
                             '-p', 'publish_rate_hz:=200.0', '-p', 'publish_clock:=false'])
    counter = _OdomCounter(ros_domain, '/b/odom')
    try:
        for rig in rigs.values():
            rig.wait_for('rig ready', timeout=60)
        counter.wait_more(20, timeout=60)
        owned_a, owned_b = _owned(rigs['a'].pid), _owned(rigs['b'].pid)
        assert any('_port' in n for n in owned_a) and any('_port' not in n for n in owned_a), \
            f'rig A holds no Fast DDS segment and port locks: {sorted(owned_a)}'
        companions_a = {c: os.stat(os.path.join(SHM, c)).st_ino
                        for lock in owned_a for c in _companions(lock)
                        if os.path.exists(os.path.join(SHM, c))}

        rigs['a'].signal(signal.SIGKILL)
        rigs['a'].wait(10)
        left = [n for n in list(owned_a) + list(companions_a)
                if os.path.exists(os.path.join(SHM, n))]
        assert set(owned_a) <= set(left), 'SIGKILL left no lock files: nothing to test'

        # The cleanup leaves lock files younger than MIN_AGE_S alone: let A's age.
        newest = max(os.stat(os.path.join(SHM, n)).st_ctime for n in owned_a)
        time.sleep(max(0.0, newest + MIN_AGE_S + 0.1 - time.time()))
        result = remove_stale_files()

        for name in owned_a:
            assert not os.path.exists(os.path.join(SHM, name)), f'{name} of dead rig A remains'
            assert name in result.removed
        for name, inode in companions_a.items():
            path = os.path.join(SHM, name)
            # Gone, or created anew by a live process (a writer re-opening a dead port).
            assert not os.path.exists(path) or os.stat(path).st_ino != inode, name
        for name, inode in owned_b.items():
            assert os.stat(os.path.join(SHM, name)).st_ino == inode, f'{name} of live rig B'
            assert name not in result.removed
        assert set(owned_b) <= set(_owned(rigs['b'].pid)), 'rig B lost a lock'
        counter.wait_more(100)
        assert rigs['b'].proc.poll() is None, rigs['b'].output
    finally:
        counter.close()


def test_criterion_on_scratch_directory(tmp_path):
    """Unlocked lock file -> data, lock and mutex go; locked or young ones and strays stay."""
    def touch(name):
        path = tmp_path / name
        path.write_bytes(b'x')
        return path

    for base in ('fastrtps_0123456789abcdef', 'fastrtps_port7411'):
        touch(base)
        touch(base + '_el')
    touch('sem.fastrtps_port7411_mutex')
    touch('fastrtps_fedcba9876543210')                          # live: its lock is held
    held = os.open(touch('fastrtps_fedcba9876543210_el'), os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_EX)
    touch('fastrtps_port7413')                                   # no lock file: left alone
    touch('unrelated_el')
    try:
        result = remove_stale_files(str(tmp_path), min_age=0.0)
        young = remove_stale_files(str(tmp_path), min_age=3600.0)
    finally:
        os.close(held)
    assert sorted(result.removed) == sorted([
        'fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el', 'fastrtps_port7411',
        'fastrtps_port7411_el', 'sem.fastrtps_port7411_mutex'])
    assert result.in_use == 1 and young.removed == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        'fastrtps_fedcba9876543210', 'fastrtps_fedcba9876543210_el', 'fastrtps_port7413',
        'unrelated_el']
