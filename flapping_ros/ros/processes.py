"""A node started as a child process, its output collected line by line (demo and tests).

:class:`ManagedProcess` starts a command in a session of its own (so the whole process group
can be ended by its pid), reads its combined stdout/stderr in a thread, optionally echoes each
line with a prefix, and lets the caller wait for a line (an event, not a sleep), for the exit,
or end it: a signal first, SIGKILL if it does not exit.
"""
import os
import re
import subprocess
import threading
import time
from signal import SIGINT, SIGKILL, SIGTERM


class ProcessWaitTimeout(RuntimeError):
    """A line or an exit did not come in time (the message names the command and its tail)."""


class ManagedProcess:
    """A child process whose combined output is collected line by line, for event waits.

    Parameters
    ----------
    cmd : list
        The command (``str`` or path-like items).
    env : dict
        Its environment.
    cwd : str, optional
        Its working directory.
    echo : str, optional
        Print every output line as ``  [echo] line`` (the demo); None: silent.
    stdin : optional
        The child's stdin, as for ``subprocess.Popen`` (``subprocess.PIPE`` to send it
        commands through ``proc.stdin``); default: inherited.
    """

    echo = None

    def __init__(self, cmd, env, cwd=None, echo=None, stdin=None):
        self.cmd = [str(c) for c in cmd]
        self.echo = echo
        self.proc = subprocess.Popen(self.cmd, env=env, cwd=cwd, stdin=stdin,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, start_new_session=True)
        self.pid = self.proc.pid
        self.lines = []
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip('\n')
            with self._cond:
                self.lines.append(line)
                self._cond.notify_all()
            if self.echo is not None:
                print(f'  [{self.echo}] {line.rstrip()}', flush=True)
        with self._cond:
            self._cond.notify_all()

    @property
    def output(self):
        """Everything the process wrote so far, one string."""
        with self._cond:
            return '\n'.join(self.lines)

    def wait_for(self, pattern, timeout=20.0):
        """Block until a line matches ``pattern`` (a regex); returns the match.

        Raises
        ------
        ProcessWaitTimeout
            After ``timeout`` s, or when the process ended without such a line.
        """
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    match = regex.search(line)
                    if match:
                        return match
                seen = len(self.lines)
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    raise ProcessWaitTimeout(
                        f'{pattern!r} not seen from {self.cmd} within {timeout}s; '
                        f'output:\n{chr(10).join(self.lines[-40:])}')
                self._cond.wait(min(remaining, 0.5))

    def signal(self, sig):
        """Send ``sig`` to the process (by its pid) if it is still running."""
        if self.proc.poll() is None:
            os.kill(self.pid, sig)

    def wait(self, timeout):
        """Wait for the exit; returns the exit code (ProcessWaitTimeout after ``timeout`` s)."""
        return self._wait(timeout)

    def _wait(self, timeout):
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise ProcessWaitTimeout(f'{self.cmd} did not exit within {timeout}s') from None
        self._reader.join(timeout=5)
        return code

    def stop(self, sig=SIGINT, timeout=30.0):
        """Send ``sig`` and wait up to ``timeout`` s; if it does not exit, :meth:`kill` it.
        Returns the exit code."""
        self.signal(sig)
        try:
            return self._wait(timeout)
        except ProcessWaitTimeout:
            self.kill()
            self._reader.join(timeout=5)
            return self.proc.returncode

    def kill(self):
        """Terminate the process (and its process group) by pid, escalating to SIGKILL."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.pid, SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.pid, SIGKILL)
                self.proc.wait(5)
        else:
            try:  # children left in the group
                os.killpg(self.pid, SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
