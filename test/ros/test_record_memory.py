"""The recorder's memory: chunk-sized buffers are mmapped, not taken from the heap.

The slope itself is measured by benchmarks/bench_record_rss.py (a timed soak is no test); here
the mechanism: after serve_large_blocks_by_mmap, a freed 300 kB buffer leaves the heap as it
was (glibc's mallinfo2 counts its mmapped blocks), even after glibc's dynamic threshold has
been raised by freeing a large mmapped block.
"""
import ctypes
import subprocess
import sys

import pytest

SCRIPT = r'''
import ctypes, sys
from flapping_ros.ros.heap_limits import serve_large_blocks_by_mmap
libc = ctypes.CDLL(None)
class Info(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ('arena', 'ordblks', 'smblks', 'hblks', 'hblkhd',
                                              'usmblks', 'fsmblks', 'uordblks', 'fordblks',
                                              'keepcost')]
libc.mallinfo2.restype = Info
if sys.argv[1] == 'fixed':
    assert serve_large_blocks_by_mmap()
big = bytearray(4_000_000); del big        # glibc raises its threshold after this free
before = libc.mallinfo2().hblks
block = bytearray(300_000)
print(libc.mallinfo2().hblks - before)
'''


@pytest.mark.skipif(not hasattr(ctypes.CDLL(None), 'mallinfo2'), reason='not glibc >= 2.33')
def test_large_buffers_are_mmapped_only_with_the_fixed_threshold():
    def mmapped(mode):
        return int(subprocess.run([sys.executable, '-c', SCRIPT, mode], capture_output=True,
                                  text=True, check=True, timeout=60).stdout)
    assert mmapped('default') == 0      # the heap serves it: the growth this prevents
    assert mmapped('fixed') == 1
