"""glibc's malloc kept from serving the solver's batch arrays on fresh pages at every call.

glibc serves an allocation above its mmap threshold (128 KB at start, raised to the largest block
freed since) with new pages from the system, and hands the heap's free top back to it beyond the
trim threshold (twice that). A twelve-rod batch of 24 shapes allocates and frees 0.1-0.7 MB arrays
(Tᵀ H T, the factorisations) many times per call, and they kept arriving on fresh pages: 1600 page
faults per call, a tenth of its CPU time in the kernel. `keep_heap` serves allocations up to
`MMAP_THRESHOLD` from the heap and keeps at most `TRIM_THRESHOLD` of it free, which ends that (0
faults per call). It changes the whole process's allocator, so importing the package does not call
it: the `tensegrity` command does, once, before its subcommand runs (worker processes forked from it
inherit the setting); a program of its own that imports the solver may call it. glibc only, and a
malloc setting given in the environment (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, or a
`glibc.malloc.` tunable in GLIBC_TUNABLES) wins.
"""

from __future__ import annotations

import ctypes
import os
import sys

MMAP_THRESHOLD = 1 << 20  # bytes: allocations up to this size come from the heap
TRIM_THRESHOLD = 4 << 20  # bytes: free heap kept for reuse at most
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameter numbers (malloc.h)
_ENVIRONMENT = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def keep_heap() -> bool:
    """Set glibc's mmap and trim thresholds; True if they were set (glibc, no malloc setting in the
    environment)."""
    told = any(name in os.environ for name in _ENVIRONMENT) or "glibc.malloc." in os.environ.get("GLIBC_TUNABLES", "")
    if not sys.platform.startswith("linux") or told:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # no C library symbols here, or not glibc
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
