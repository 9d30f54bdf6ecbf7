"""Plain-text progress on stderr, and a process pool that reports as tasks finish.

No dependency beyond the standard library: on a terminal the bar is redrawn in place
(``\\r``); otherwise (logs, pipes, CI) one line is printed at most every 10 % or 5 s.
"""
import concurrent.futures
import multiprocessing
import os
import queue
import sys
import time


class Progress:
    """A text progress bar: ``label [#####.....]  12/48  25%  3.1 s, ~9 s left``."""

    def __init__(self, total, label, stream=None, enabled=True, width=28):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.done = 0
        self.start = time.monotonic()
        self._last_line = (-1.0, -1)
        self._tty = bool(getattr(self.stream, 'isatty', lambda: False)())
        self._draw(force=True)

    def _text(self):
        frac = min(self.done / self.total, 1.0)
        filled = int(round(frac * self.width))
        elapsed = time.monotonic() - self.start
        text = (f'{self.label} [{"#" * filled}{"." * (self.width - filled)}] '
                f'{self.done}/{self.total} {100 * frac:3.0f}% {elapsed:6.1f} s')
        if 0 < self.done < self.total:
            text += f', ~{elapsed * (self.total - self.done) / self.done:.0f} s left'
        return text

    def _draw(self, force=False):
        if not self.enabled:
            return
        if self._tty:
            self.stream.write('\r' + self._text().ljust(78))
            self.stream.flush()
            return
        now = time.monotonic()
        decile = int(10 * self.done / self.total)
        last_time, last_decile = self._last_line
        if force or decile > last_decile or now - last_time >= 5.0 or self.done >= self.total:
            self.stream.write(self._text() + '\n')
            self.stream.flush()
            self._last_line = (now, decile)

    def update(self, n=1):
        """Count ``n`` more units as done."""
        self.done = min(self.done + n, self.total)
        self._draw()

    def close(self):
        """Finish the bar (prints the final state once)."""
        if self.enabled:
            self.done = self.total
            if self._tty:
                self._draw()
                self.stream.write('\n')
                self.stream.flush()
            elif self._last_line[1] < 10:
                self._draw(force=True)
            self.enabled = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def default_workers():
    """Worker processes to use: every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def map_tasks(func, tasks, workers=1, progress=None, weights=None):
    """``[func(*task) for task in tasks]`` on ``workers`` processes, in task order.

    ``progress`` (a :class:`Progress`) advances by ``weights[i]`` (default 1) when task i ends.
    With ``workers == 1`` (the default) everything runs in this process (no pickling, easy
    debugging); ``None`` means every core. The pool uses the platform's default start
    method (fork, forkserver or spawn), so ``func`` and the tasks must be picklable, module-
    level names. Tasks are submitted in the given order: put the longest first for a
    balanced finish.
    """
    workers = default_workers() if workers is None else int(workers)
    weights = [1] * len(tasks) if weights is None else list(weights)
    results = [None] * len(tasks)
    if workers <= 1 or len(tasks) <= 1:
        for i, task in enumerate(tasks):
            results[i] = func(*task)
            if progress is not None:
                progress.update(weights[i])
        return results
    with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
        futures = {pool.submit(func, *task): i for i, task in enumerate(tasks)}
        for future in concurrent.futures.as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            if progress is not None:
                progress.update(weights[i])
    return results


def map_tasks_reporting(func, tasks, workers=1, progress=None):
    """Like :func:`map_tasks` for long tasks that report their own progress.

    ``func(*task, report)`` is called with ``report(n)`` that advances ``progress`` by ``n``
    (from a worker process, through a queue).
    """
    workers = default_workers() if workers is None else int(workers)

    def local_report(n=1):
        if progress is not None:
            progress.update(n)

    if workers <= 1 or len(tasks) <= 1:
        return [func(*task, local_report) for task in tasks]
    manager = multiprocessing.Manager()
    try:
        messages = manager.Queue()
        with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
            futures = [pool.submit(_call_with_queue, func, task, messages) for task in tasks]
            pending = set(futures)
            while pending:
                try:
                    local_report(messages.get(timeout=0.2))
                except queue.Empty:
                    pass
                pending = {f for f in pending if not f.done()}
            while True:
                try:
                    local_report(messages.get_nowait())
                except queue.Empty:
                    break
            return [f.result() for f in futures]
    finally:
        manager.shutdown()


def _call_with_queue(func, task, messages):
    return func(*task, messages.put)
