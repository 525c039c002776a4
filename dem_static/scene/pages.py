"""Small memory pages for the arrays of a run (Linux transparent huge pages).

numpy asks the kernel for transparent huge pages (``madvise(MADV_HUGEPAGE)``) on every array
of 4 MB or more. A run creates most of its large arrays once and fills them once, so the
kernel's zeroing of 2 MB pages at first touch is system time that nothing later amortises;
on this project's 2-core test machine (THP mode ``madvise``) it was about half the CPU of
the assembly at 10^6 particles. Measured, ``python3 -m verification.bench_stages --sizes 1e6
--write``, two pairs on a quiet machine, huge pages on / off: run wall 57.7 / 51.4 s and
53.4 / 47.9 s, CPU 85.3 / 79.2 s and 79.1 / 73.3 s (tessellation 5.6 / 3.7 s, assembly
9.2 / 5.2 s), peak memory 3.73 / 3.67 GB (docs/meshing-speed.md). :func:`small_pages` turns the
advice off for the duration of a run and restores the caller's setting afterwards; where
numpy lacks the switch it does nothing.
"""

from __future__ import annotations

import contextlib
import functools

try:                                           # numpy >= 2
    from numpy._core.multiarray import _set_madvise_hugepage as _switch
except ImportError:                            # pragma: no cover - numpy 1.x or no switch
    try:
        from numpy.core.multiarray import _set_madvise_hugepage as _switch
    except ImportError:
        _switch = None


@contextlib.contextmanager
def small_pages():
    """Within the block numpy does not advise huge pages; the former setting is restored."""
    if _switch is None:                        # pragma: no cover
        yield
        return
    before = _switch(False)
    try:
        yield
    finally:
        _switch(before)


def with_small_pages(func):
    """Decorator: ``func`` runs inside :func:`small_pages`."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with small_pages():
            return func(*args, **kwargs)
    return wrapper
