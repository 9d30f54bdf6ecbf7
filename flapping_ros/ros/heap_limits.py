"""Keep a long-running process's heap from growing with large short-lived buffers (no ROS).

glibc's malloc serves a request of 128 kB or more with its own mmap, returned to the system
when freed, until the first such block is freed: then it raises that threshold (up to 32 MB)
and serves those sizes from the heap. The recorder allocates and frees a few buffers of about a
chunk (256 kB) for every chunk it writes (the chunk's bytes, their compressed copy); from the
heap they fragment it, and the heap grows by a few hundred kB a minute with the memory in use
constant (measured with mallinfo2: in use flat, free space in the heap growing). Fixing the
threshold keeps those buffers out of the heap.
"""
import ctypes

#: glibc's M_MMAP_THRESHOLD parameter number (malloc.h).
_M_MMAP_THRESHOLD = -3


def serve_large_blocks_by_mmap(threshold=128 * 1024):
    """Serve allocations of ``threshold`` bytes or more by mmap, for good (glibc's mallopt).

    Returns True if the C library took the setting (False where it has no ``mallopt``).
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, int(threshold)))
