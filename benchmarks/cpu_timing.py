"""The timing rule the bag benchmarks share: the least CPU time of this process over repeats."""
import time


def best(function, repeat):
    """Least CPU time [s] of this process over ``repeat`` calls (robust on a shared machine)."""
    times = []
    for _ in range(repeat):
        started = time.process_time()
        function()
        times.append(time.process_time() - started)
    return min(times)
