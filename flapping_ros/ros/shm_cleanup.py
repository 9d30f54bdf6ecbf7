"""Remove the shared-memory files that dead Fast DDS processes left in /dev/shm (no rclpy here).

Fast DDS's shared-memory transport (2.x, the version in ROS 2 Jazzy) keeps, per process, in
``/dev/shm``:

* a segment ``fastrtps_<16 hex digits>`` (the process's outgoing samples) with a lock file
  ``fastrtps_<...>_el``;
* per port it listens on, a port segment ``fastrtps_port<N>``, a lock file ``fastrtps_port<N>_el``
  (exclusive listener) or ``fastrtps_port<N>_sl`` (shared listeners), and the named semaphore
  ``sem.fastrtps_port<N>_mutex``.

The owner keeps an ``flock`` on each lock file for as long as the segment or port is open; the
kernel drops it when the process dies, however it dies. A process ended by SIGKILL cannot remove
its files, so they stay. The criterion used here is the one of Fast DDS's own ``fastdds shm
clean`` (which is not in the PyPI wheels): a lock file nobody holds an ``flock`` on belongs to a
dead owner. It is made race-free: the lock is taken (``LOCK_EX | LOCK_NB``) and *held* while the
files are removed, so a process that opens the same port at that instant finds it locked and
uses another one (Fast DDS treats a locked port as in use); lock files younger than
:data:`MIN_AGE_S` are left alone (a live process creates a lock file and locks it microseconds
later). Files without a lock file are never touched; nor is anything whose lock is held.
"""
import dataclasses
import fcntl
import os
import re
import sys
import time

SHM_DIR = '/dev/shm'
#: Lock files younger than this [s] are not considered (their owner may be about to lock them).
MIN_AGE_S = 2.0
_SEGMENT_LOCK = re.compile(r'^(fastrtps_[0-9a-z]{16})_(el|sl)$')
_PORT_LOCK = re.compile(r'^(fastrtps_port\d{1,5})_(el|sl)$')


@dataclasses.dataclass
class CleanupResult:
    """What :func:`remove_stale_files` did.

    Attributes
    ----------
    removed : list of str
        Names (in the directory) of the files removed.
    in_use : int
        Segments and ports whose lock is held by a live process (left alone).
    """

    removed: list = dataclasses.field(default_factory=list)
    in_use: int = 0


def _lock_groups(names):
    """{base name: (kind, [lock file names])} for the Fast DDS lock files among ``names``."""
    groups = {}
    for name in names:
        for kind, pattern in (('segment', _SEGMENT_LOCK), ('port', _PORT_LOCK)):
            match = pattern.match(name)
            if match:
                groups.setdefault(match.group(1), (kind, []))[1].append(name)
    return groups


def _take_lock(path, now, min_age):
    """An fd holding LOCK_EX on ``path`` if nobody else holds a lock on it, else None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if now - info.st_ctime < min_age:
            raise BlockingIOError
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        if os.stat(path, follow_symlinks=False).st_ino != info.st_ino:  # replaced meanwhile
            raise BlockingIOError
    except OSError:
        os.close(fd)
        return None
    return fd


def _unlink(directory, name, removed):
    try:
        os.unlink(os.path.join(directory, name))
    except FileNotFoundError:
        return
    except OSError:
        return
    removed.append(name)


def remove_stale_files(directory=SHM_DIR, min_age=MIN_AGE_S):
    """Remove the Fast DDS shared-memory files of dead processes from ``directory``.

    Parameters
    ----------
    directory : str
        The shared-memory directory (default ``/dev/shm``).
    min_age : float
        Lock files changed less than this many seconds ago are left alone [s].

    Returns
    -------
    CleanupResult
        The files removed and the number of segments / ports still in use. Errors (no such
        directory, no permission) leave the files concerned in place; nothing is raised.
    """
    result = CleanupResult()
    try:
        names = os.listdir(directory)
    except OSError:
        return result
    now = time.time()
    for base, (kind, locks) in sorted(_lock_groups(names).items()):
        held = []
        for lock in sorted(locks):
            fd = _take_lock(os.path.join(directory, lock), now, min_age)
            if fd is None:
                break
            held.append(fd)
        try:
            if len(held) < len(locks):
                result.in_use += 1
                continue
            # Data first, lock files last (and still locked): whoever gets a lock after us
            # finds no stale data to attach to.
            _unlink(directory, base, result.removed)
            if kind == 'port':
                _unlink(directory, f'sem.{base}_mutex', result.removed)
            for lock in sorted(locks):
                _unlink(directory, lock, result.removed)
        finally:
            for fd in held:
                os.close(fd)
    return result


def main(argv=None):
    """``python -m flapping_ros.ros.shm_cleanup [DIR]``: remove stale files, print one line."""
    argv = list(sys.argv[1:] if argv is None else argv)
    directory = argv[0] if argv else SHM_DIR
    result = remove_stale_files(directory)
    print(f'shm_cleanup: removed {len(result.removed)} files of dead Fast DDS processes from '
          f'{directory}; {result.in_use} segments/ports in use left alone')
    return 0


if __name__ == '__main__':
    sys.exit(main())
