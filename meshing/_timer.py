"""Wall time per meshing stage, accumulated in :data:`STAGES` (for benchmarks and profiles).

>>> from meshing import _timer
>>> _timer.reset()
>>> with _timer.stage("demo"):
...     pass
>>> sorted(_timer.STAGES)
['demo']
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager

STAGES: dict[str, float] = defaultdict(float)     # wall seconds
CPU: dict[str, float] = defaultdict(float)        # process CPU seconds


def reset() -> None:
    STAGES.clear()
    CPU.clear()


@contextmanager
def stage(name: str):
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        STAGES[name] += time.perf_counter() - t0
        CPU[name] += time.process_time() - c0
