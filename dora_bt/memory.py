"""The process's memory allocator, set for a mission's large per-frame arrays.

A camera frame makes a few dozen arrays of 0.3-8 MB on its way through the world and
perception (the render's depth in float64, the depth noise, hole filling, the plane fits).
glibc's malloc serves a block above its mmap threshold (128 KB at the start, rising as
such blocks are freed, to 32 MB at most) with fresh pages from the kernel, and returns
them on free: every such array pays a page fault and the zeroing of each 4 KB page it
touches, and on the 2-core virtual machines the missions run on that cost more than the
arithmetic (:func:`dora_bt.perception.fill_speckle_holes` on a 640x480 frame: 29 ms, 10 ms
with the blocks kept). :func:`keep_large_buffers` has malloc serve blocks up to
``MMAP_THRESHOLD`` from its heap and keep up to ``TRIM_THRESHOLD`` of freed heap for reuse.

Nothing computed changes: where a block comes from is not what is in it. The price is a
resident size that stays near its peak (the heap is returned to the system above
``TRIM_THRESHOLD`` of free memory only). Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import sys

MMAP_THRESHOLD = 32 << 20  # bytes: glibc's largest (DEFAULT_MMAP_THRESHOLD_MAX on 64-bit)
TRIM_THRESHOLD = 128 << 20  # bytes of free heap kept before any is returned to the system
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's <malloc.h>

_set = False


def keep_large_buffers() -> bool:
    """Set malloc as the module docstring says, once per process. Returns whether it is
    set (False where the C library is not glibc)."""
    global _set
    if _set:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
        gnu = ctypes.CDLL(None).gnu_get_libc_version  # glibc's own: musl's mallopt does nothing
    except (OSError, AttributeError):
        return False
    del gnu
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    _set = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
    return _set
