"""Freed memory kept by the C allocator for the next step's large arrays.

A step over 10^6 cells allocates and frees arrays of hundreds of megabytes
(link vectors (E, 3) and lengths (E,), forces, positions). glibc's malloc
maps each of them fresh from the kernel and unmaps it when freed, so every
step touches new pages: their page faults made the compiled link-vector loop
cost 3.2 times as much per link at 10^6 cells as at 10^5 (118 against 35 ms
for 6.7·10^6 links; docs/performance.md). With mapping off
(``M_MMAP_MAX`` 0), a trim threshold of 2 GiB and a top pad of 1 GiB
(``mallopt``), freed blocks stay in the heap for the next step and the loop
costs the same per link at both sizes. The results do not change, only where
the memory comes from; the process keeps up to the trim threshold of freed
memory instead of returning it.

This is set once, the first time a graph of :data:`MIN_LINKS` links is
measured, and only where the C library is glibc; elsewhere nothing is done.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

#: Graphs with at least this many links set the pad (10^5 cells have ~6.6·10^5).
MIN_LINKS = 2_000_000
#: Bytes of freed memory the allocator keeps at the top of its heap.
TOP_PAD_BYTES = 1 << 30
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_MAX = -1, -2, -4  # glibc's malloc.h

_state: bool | None = None  # None: not tried; True: set; False: not glibc / refused


def keep_freed_memory() -> bool:
    """Keep freed memory in glibc's heap (see the module), once; whether it is set."""
    global _state
    if _state is None:
        libc = glibc()
        _state = False
        if libc is not None:
            mallopt = libc.mallopt
            mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
            _state = bool(mallopt(_M_MMAP_MAX, 0)
                          and mallopt(_M_TRIM_THRESHOLD, 2 * TOP_PAD_BYTES)
                          and mallopt(_M_TOP_PAD, TOP_PAD_BYTES))
    return _state


def glibc() -> ctypes.CDLL | None:
    """The process's C library where it is glibc with ``mallopt``, else None."""
    if not sys.platform.startswith("linux"):
        return None
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    if libc is None or not hasattr(libc, "gnu_get_libc_version") or not hasattr(libc, "mallopt"):
        return None
    return libc
