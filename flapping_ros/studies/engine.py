"""Where large studies run: in this process, on a local Dask cluster, or on a given scheduler.

Determinism: a study splits its work into chunks whose boundaries depend only on the inputs
(never on the worker count), draws every random number in the calling process from a seeded
generator, and reassembles the results in chunk order. So the numbers are identical for any
number of workers and for an external scheduler (the tests check 1 and 2 workers and a
separately started cluster).

The local cluster listens on 127.0.0.1 only and its dashboard is off (``dashboard_address=None``;
the scheduler's small HTTP endpoint for health and metrics, which Dask always starts, is put on
127.0.0.1 at a free port): nothing binds a non-loopback address.

Shutdown: the local cluster is started when the first tasks are sent (a command that ends
early, e.g. on bad input, starts no worker processes) and closed on exit from the ``with``
block. While it runs, SIGTERM (``kill``, ``timeout``, a process manager) raises SystemExit(143)
in the main thread, so the block's exit closes the workers too: the default SIGTERM action
ended the process at once, left the workers' multiprocessing semaphores behind and the
resource tracker printed "There appear to be N leaked semaphore objects to clean up at
shutdown". Worker processes log only CRITICAL messages: a task's exception reaches the
caller through its future, and a worker that was still registering when the cluster closed
printed a CommClosedError traceback.
"""
import logging
import re
import signal
import threading

from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.progress import Progress

#: The scheduler always serves a small HTTP endpoint (health, metrics) even with the dashboard
#: off; by default on port 8787. Pin it to loopback on a free port (no clash, no warning).
LOCAL_SCHEDULER_HTTP = {'dashboard': False, 'dashboard_address': '127.0.0.1:0'}
#: Seconds to wait for a scheduler given with ``--scheduler`` before giving up.
CONNECT_TIMEOUT = 3.0
#: Exit status after SIGTERM (128 + 15, as the shell reports a process ended by it).
SIGTERM_EXIT = 128 + signal.SIGTERM
_ADDRESS = re.compile(r'^tcp://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.\-]+):([0-9]{1,5})$')


def check_scheduler_address(address):
    """Return ``address`` if it reads ``tcp://HOST:PORT``, else raise FlappingInputError."""
    match = _ADDRESS.match(str(address))
    if not match or not 0 < int(match.group(2)) < 65536:
        raise FlappingInputError(
            f'--scheduler expects tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786), got {address!r}')
    return str(address)


def chunked(items, size):
    """Consecutive slices of ``items`` of ``size`` (the last may be shorter); no worker count."""
    size = max(1, int(size))
    return [items[i:i + size] for i in range(0, len(items), size)]


class Engine:
    """Runs ``func(*task)`` for many tasks and returns the results in task order.

    Parameters
    ----------
    workers : int
        Worker processes of a local Dask cluster; 1 (default) runs everything in this process
        without Dask.
    scheduler : str or None
        ``tcp://HOST:PORT`` of a running Dask scheduler; overrides ``workers``.
    progress : bool
        Draw a text progress bar on stderr (default False).

    Use as a context manager: a given scheduler is connected on entry, a local cluster is
    started when tasks are first sent (or :attr:`client` is read); both are closed on exit.
    """

    def __init__(self, workers=1, scheduler=None, progress=False):
        workers = int(workers)
        if workers < 1:
            raise FlappingInputError(f'workers must be >= 1, got {workers}')
        self.workers = workers
        self.scheduler = None if scheduler is None else check_scheduler_address(scheduler)
        self.progress = bool(progress)
        self._client = None
        self._cluster = None
        self._previous_sigterm = None

    @property
    def description(self):
        """Where the work runs, for reports."""
        if self.scheduler:
            return f'Dask scheduler {self.scheduler}'
        if self.workers > 1:
            return f'local Dask cluster, {self.workers} workers on 127.0.0.1'
        return 'this process'

    def __enter__(self):
        if self.scheduler is not None:
            self._client = _connect(self.scheduler)
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def client(self):
        """The distributed Client (the local cluster is started on first use); None: 1 worker."""
        if self._client is None and self.scheduler is None and self.workers > 1:
            self._start_local_cluster()
        return self._client

    def _start_local_cluster(self):
        from distributed import Client, LocalCluster

        self._terminate_as_exit()
        self._cluster = LocalCluster(
            n_workers=self.workers, threads_per_worker=1, processes=True,
            host='127.0.0.1', dashboard_address=None, silence_logs=logging.CRITICAL,
            scheduler_kwargs=LOCAL_SCHEDULER_HTTP)
        self._client = Client(self._cluster)

    def _terminate_as_exit(self):
        """SIGTERM -> SystemExit(143) while the cluster runs (main thread, default action only)."""
        if threading.current_thread() is not threading.main_thread() or \
                signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return

        def terminate(signum, frame):
            raise SystemExit(SIGTERM_EXIT)

        self._previous_sigterm = signal.signal(signal.SIGTERM, terminate)

    def close(self):
        """Close the client and the local cluster (an external scheduler keeps running)."""
        try:
            if self._client is not None:
                self._client.close()
                self._client = None
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None
        finally:
            previous, self._previous_sigterm = self._previous_sigterm, None
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)

    def map(self, func, tasks, label='tasks'):
        """``[func(*task) for task in tasks]``, in task order, with an optional progress bar."""
        tasks = list(tasks)
        client = self.client if len(tasks) > 1 else self._client  # (starts the cluster)
        bar = Progress(len(tasks), label, enabled=self.progress)
        try:
            if client is None:
                results = []
                for task in tasks:
                    results.append(func(*task))
                    bar.update()
                return results
            from distributed import as_completed

            futures = [client.submit(func, *task, pure=False) for task in tasks]
            for _ in as_completed(futures):
                bar.update()
            return [future.result() for future in futures]
        finally:
            bar.close()


def _connect(address):
    """A distributed Client for ``address``; one FlappingInputError line if unreachable."""
    from distributed import Client

    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as error:
        reason = ' '.join(str(error).split())[:160] or type(error).__name__
        raise FlappingInputError(
            f'cannot reach the Dask scheduler at {address} ({reason}); start it '
            f'(dask scheduler --host 127.0.0.1) or drop --scheduler to use a local cluster') \
            from None
