"""Where large studies run: in this process, on a local Dask cluster, or on a given scheduler.

Determinism: a study splits its work into chunks whose boundaries depend only on the inputs
(never on the worker count), draws every random number in the calling process from a seeded
generator, and reassembles the results in chunk order. So the numbers are identical for any
number of workers and for an external scheduler (the tests check 1 and 2 workers and a
separately started cluster).

The local cluster listens on 127.0.0.1 only and its dashboard is off (``dashboard_address=None``;
the scheduler's small HTTP endpoint for health and metrics, which Dask always starts, is put on
127.0.0.1 at a free port): nothing binds a non-loopback address.
"""
import logging
import re

from flapping_ros.util.errors import FlappingInputError
from flapping_ros.util.progress import Progress

#: The scheduler always serves a small HTTP endpoint (health, metrics) even with the dashboard
#: off; by default on port 8787. Pin it to loopback on a free port (no clash, no warning).
LOCAL_SCHEDULER_HTTP = {'dashboard': False, 'dashboard_address': '127.0.0.1:0'}
#: Seconds to wait for a scheduler given with ``--scheduler`` before giving up.
CONNECT_TIMEOUT = 3.0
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

    Use as a context manager; the cluster (if any) is started on entry and closed on exit.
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
        elif self.workers > 1:
            from distributed import Client, LocalCluster

            self._cluster = LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                host='127.0.0.1', dashboard_address=None, silence_logs=logging.ERROR,
                scheduler_kwargs=LOCAL_SCHEDULER_HTTP)
            self._client = Client(self._cluster)
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Close the client and the local cluster (an external scheduler keeps running)."""
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def map(self, func, tasks, label='tasks'):
        """``[func(*task) for task in tasks]``, in task order, with an optional progress bar."""
        tasks = list(tasks)
        bar = Progress(len(tasks), label, enabled=self.progress)
        try:
            if self._client is None:
                results = []
                for task in tasks:
                    results.append(func(*task))
                    bar.update()
                return results
            from distributed import as_completed

            futures = [self._client.submit(func, *task, pure=False) for task in tasks]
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
