"""Event times on a trajectory: sign changes of a function of time, bracketed on a grid and refined.

An event is where a smooth function g(t) of the orbit changes sign (g = r . v at perigee and
apogee, c - (a + b) at a shadow contact, mask - elevation at a station's AOS/LOS).  The search:

1. g on a time grid of step h (seconds from a reference epoch);
2. every local minimum of the sampled g that is positive, and every local maximum that is
   negative, is refined by a golden-section search bounded by its two neighbouring samples: if
   the refined extremum has the other sign, it becomes a grid point.  This finds an interval
   shorter than h (a grazing shadow, a low pass) as long as g has one extremum within two
   steps; intervals whose g has several extrema within 2 h can still be missed;
3. each sign change between two grid points is refined by bisection to ``XTOL`` seconds.

Steps 2 and 3 run on every bracket at once (one vectorised call of g per iteration), so the
cost is a few dozen calls of g on arrays, whatever the number of events.

The callers evaluate g on positions interpolated by a cubic Hermite spline through the
propagated osculating positions and velocities on the grid (:func:`position_spline`): its error
over a step h is at most h^4 / 384 max|r''''|, i.e. < 0.1 m for h = 30 s at a GTO perigee
(|r''''| ~ omega^4 r = 3.8e-5 m/s^4 at 250 km), which moves an event by < 1e-4 s.  The
brute-force scans of tests/propagator/test_timeline.py check the result on the propagated
states themselves.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.interpolate import CubicHermiteSpline

XTOL = 1e-3
"""Tolerance of the root and extremum searches, s."""

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def time_grid(duration: float, step: float) -> np.ndarray:
    """Seconds 0, step, 2 step, ... up to and including ``duration`` (the last step may be shorter)."""
    if not (np.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (np.isfinite(step) and 0.0 < step <= duration):
        raise ValueError(f"step must be in (0, {duration:g}] s, got {step!r}")
    t = np.arange(0.0, duration, step)
    return np.append(t, duration) if duration - t[-1] > 1e-9 * step else t


def position_spline(t: np.ndarray, r: np.ndarray, v: np.ndarray) -> CubicHermiteSpline:
    """Cubic Hermite spline of positions r (T, 3) with derivatives v (T, 3) at times t (T,): r(t), r'(t)."""
    return CubicHermiteSpline(t, r, v, axis=0)


def _values(g: Callable, t: np.ndarray) -> np.ndarray:
    values = np.asarray(g(t), dtype=float)
    if values.shape != t.shape or not np.all(np.isfinite(values)):
        raise ValueError(f"g must return finite values of shape {t.shape}")
    return values


def golden_minimum(g: Callable, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of the minimum of g on each bracket [lo_k, hi_k], by golden-section search to XTOL.

    g is vectorised and unimodal on each bracket; the best of the final points and the bracket's
    ends is returned, so a monotonic g gives its smaller end value.
    """
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    if lo.size == 0:
        return lo, lo.copy()
    x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    f1, f2 = _values(g, x1), _values(g, x2)
    n = int(np.ceil(np.log(max(float(np.max(hi - lo)), XTOL) / XTOL) / -np.log(_GOLDEN)))
    for _ in range(n):
        left = f1 < f2  # the minimum lies in [lo, x2]: x1 becomes the right interior point
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        new = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
        f_new = _values(g, new)
        x1, f1, x2, f2 = (np.where(left, new, x2), np.where(left, f_new, f2),
                          np.where(left, x1, new), np.where(left, f1, f_new))
    candidates = np.stack([x1, x2, lo, hi])
    values = np.stack([f1, f2, _values(g, lo), _values(g, hi)])
    k = np.argmin(values, axis=0)
    pick = np.arange(lo.size)
    return candidates[k, pick], values[k, pick]


def _refine_extrema(g: Callable, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The grid with the refined extrema of step 2 that have the sign opposite to their neighbours added."""
    inner = np.arange(1, len(t) - 1)
    v, before, after = values[inner], values[inner - 1], values[inner + 1]
    low = inner[(v <= before) & (v <= after) & (v >= 0.0)]
    high = inner[(v >= before) & (v >= after) & (v < 0.0)]
    extra_t, extra_v = [], []
    for k, sign in ((low, 1.0), (high, -1.0)):
        if k.size:
            x, f = golden_minimum(lambda s, sign=sign: sign * g(s), t[k - 1], t[k + 1])
            crossed = f < 0.0  # f = sign * g: g has the other sign there
            extra_t.append(x[crossed])
            extra_v.append(sign * f[crossed])
    if not extra_t or not sum(len(x) for x in extra_t):
        return t, values
    times = np.concatenate([t, *extra_t])
    order = np.argsort(times, kind="stable")
    return times[order], np.concatenate([values, *extra_v])[order]


def _bisect(g: Callable, a: np.ndarray, b: np.ndarray, negative_a: np.ndarray) -> np.ndarray:
    """The sign change of g in each bracket [a_k, b_k] (g(a_k) < 0 where negative_a_k), to XTOL."""
    if a.size == 0:
        return a
    n = int(np.ceil(np.log2(max(float(np.max(b - a)), XTOL) / XTOL)))
    for _ in range(n):
        m = 0.5 * (a + b)
        same = (_values(g, m) < 0.0) == negative_a
        a, b = np.where(same, m, a), np.where(same, b, m)
    return 0.5 * (a + b)


def negative_intervals(g: Callable, t: np.ndarray) -> np.ndarray:
    """Intervals of [t[0], t[-1]] where g < 0, shape (n, 2), s; the first and last may be cut at the grid's ends.

    Parameters
    ----------
    g : callable
        Vectorised: g(times (M,)) -> (M,), finite.
    t : ndarray (T,), s, increasing, T >= 3
        The grid (:func:`time_grid`); its step sets which short intervals are found (module notes).
    """
    t, values = _refine_extrema(g, t, _values(g, t))
    negative = values < 0.0
    k = np.flatnonzero(negative[1:] != negative[:-1])
    edges = _bisect(g, t[k], t[k + 1], negative[k])
    if negative[0]:
        edges = np.concatenate([[t[0]], edges])
    if negative[-1]:
        edges = np.concatenate([edges, [t[-1]]])
    return edges.reshape(-1, 2)


def interval_minima(g: Callable, t: np.ndarray, intervals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of the smallest g on each interval [a_k, b_k] (seconds, shape (n, 2)).

    The best sample of the grid ``t`` inside each interval (or its midpoint when none lies
    inside) is refined by a golden-section search between its neighbours, clipped to the interval.
    """
    intervals = np.asarray(intervals, dtype=float).reshape(-1, 2)
    if not len(intervals):
        return np.empty(0), np.empty(0)
    values = _values(g, t)
    best = np.empty(len(intervals))
    lo, hi = np.empty(len(intervals)), np.empty(len(intervals))
    step = np.max(np.diff(t))
    for n, (a, b) in enumerate(intervals):
        i, j = np.searchsorted(t, [a, b], side="left")
        if j > i:
            k = i + int(np.argmin(values[i:j]))
            best[n] = t[k]
        else:
            best[n] = 0.5 * (a + b)
        lo[n], hi[n] = max(a, best[n] - step), min(b, best[n] + step)
    return golden_minimum(g, lo, hi)
