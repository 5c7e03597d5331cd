"""The timing helper of the bench scripts: the best CPU time of a call, after one warm-up call."""

from __future__ import annotations

import time


def best_cpu_time(fn, repeat: int) -> float:
    """Least process CPU time, s, of ``repeat`` calls of ``fn()`` after one untimed call (compilation, caches)."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.process_time()
        fn()
        times.append(time.process_time() - start)
    return min(times)
