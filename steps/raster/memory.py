"""Keep glibc from handing the rasterizer's large buffers back to the kernel after every render.

Every Numba render allocates a few tens of MB of NumPy arrays (the splat table, the tile entries,
per-entry gradients, the images) and frees them when the step ends. glibc serves blocks above its
mmap threshold (128 KiB at first, raised dynamically up to 32 MiB) with fresh ``mmap`` pages and
trims freed heap tops above its trim threshold, so the next render page-faults all of that memory
in again: about a thousand faults per forward+backward at 200k Gaussians and 320x240, a fifth of
the step on the 2-core development VM. Raising both thresholds keeps the freed blocks in the heap,
where the next render reuses them.

This changes the allocator of the whole process (memory freed below the trim threshold is kept
for reuse instead of being returned to the OS), so it happens once, on the first Numba render,
and ``GAUSSNAV_RASTER_MALLOPT=0`` turns it off. Other C libraries than glibc are left alone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import logging
import os
import platform

_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 256 << 20  # blocks below this come from the heap
TRIM_THRESHOLD_BYTES = 1 << 30  # free heap top kept for reuse before trimming

_log = logging.getLogger(__name__)


@functools.cache
def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds once per process; True if they are raised."""
    if os.environ.get("GAUSSNAV_RASTER_MALLOPT", "1") == "0":
        return False
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        ok = (libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
              and libc.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1)
    except (OSError, AttributeError):
        ok = False
    if not ok:
        _log.debug("mallopt is unavailable; renders will page-fault their buffers in again")
    return ok
