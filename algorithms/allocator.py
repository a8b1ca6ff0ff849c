"""Keep freed memory inside the process, so that large tensors do not page-fault anew.

glibc serves large blocks with ``mmap`` and hands them back to the kernel on ``free``; its
threshold adapts to a steady loop, but when work of mixed sizes runs between updates (an
environment step, a per-agent reference, evaluation) every update's multi-megabyte
activations are faulted in page by page again (compare ``python -m perf.learner
--agents 6 --learner keep_freed_memory=false`` with the same without the override: the
benchmark runs a per-agent loop between the batched steps; docs/performance.md gives figures).
In a training loop alone it changes nothing measurable. Raising the mmap and trim
thresholds keeps such blocks in the heap for reuse. Process-wide, and numerics are untouched.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def keep_freed_memory(threshold_bytes: int = 1 << 30) -> bool:
    """Ask glibc to keep blocks below ``threshold_bytes`` on free; False where it cannot
    (not Linux, not glibc), which only costs speed."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, threshold_bytes)) and bool(mallopt(_M_TRIM_THRESHOLD, threshold_bytes))
