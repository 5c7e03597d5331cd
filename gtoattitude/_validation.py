"""One place for input checks at the public boundary (STYLE.md section 5).

Every check raises ``ValueError`` whose message names the parameter, the offending value
(for arrays: how many members fail, and the first one) and the allowed range.
"""

from __future__ import annotations

import numpy as np


def first_offender(name: str, values: np.ndarray, bad: np.ndarray, allowed: str) -> ValueError:
    """The one-line error for the members ``bad`` of ``values``: how many, and the first one's index and value."""
    flat_bad = np.flatnonzero(bad)
    if values.ndim == 0:
        return ValueError(f"{name} must be {allowed}, got {values.item()!r}")
    first = np.unravel_index(flat_bad[0], values.shape)
    index = first[0] if len(first) == 1 else tuple(int(i) for i in first)
    return ValueError(
        f"{name} must be {allowed} for every member; {flat_bad.size} of {values.size} are not "
        f"(first: index {index}, {name} = {values[first].item()!r})"
    )


def as_finite(name: str, value) -> np.ndarray:
    """Return ``value`` as a float64 array, refusing NaN and infinities."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number or array of real numbers, got {value!r}") from exc
    bad = ~np.isfinite(arr)
    if bad.any():
        raise first_offender(name, arr, bad, "finite (no NaN or infinity)")
    return arr


def interval_text(low: float, high: float, *, low_inclusive: bool = True, high_inclusive: bool = True) -> str:
    """An interval in words, e.g. "[0, 1)" or "(0, inf)" (an infinite end is always open)."""
    lo = "[" if low_inclusive and np.isfinite(low) else "("
    hi = "]" if high_inclusive and np.isfinite(high) else ")"
    lo_txt = f"{low:g}" if np.isfinite(low) else "-inf"
    hi_txt = f"{high:g}" if np.isfinite(high) else "inf"
    return f"{lo}{lo_txt}, {hi_txt}{hi}"


def in_range(
    name: str,
    value,
    low: float = -np.inf,
    high: float = np.inf,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
) -> np.ndarray:
    """Return ``value`` as a finite float64 array after checking it lies in the stated interval.

    For an ensemble the message counts the offenders and names the first one:

    >>> in_range("e", [0.1, 0.73], 0.0, 1.0, high_inclusive=False)
    array([0.1 , 0.73])
    >>> in_range("e", [0.1, 0.73, 1.02, 1.5], 0.0, 1.0, high_inclusive=False)
    Traceback (most recent call last):
    ValueError: e must be in [0, 1) for every member; 2 of 4 are not (first: index 2, e = 1.02)
    """
    arr = as_finite(name, value)
    bad = np.zeros(arr.shape, dtype=bool)
    if np.isfinite(low):
        bad |= arr < low if low_inclusive else arr <= low
    if np.isfinite(high):
        bad |= arr > high if high_inclusive else arr >= high
    if bad.any():
        suffix = f" {unit}" if unit else ""
        interval = interval_text(low, high, low_inclusive=low_inclusive, high_inclusive=high_inclusive)
        raise first_offender(name, arr, bad, f"in {interval}{suffix}")
    return arr


def positive(name: str, value, *, unit: str = "") -> np.ndarray:
    """Return ``value`` as a finite array after checking it is strictly positive."""
    return in_range(name, value, 0.0, np.inf, low_inclusive=False, unit=unit)


def non_negative(name: str, value, *, unit: str = "") -> np.ndarray:
    """Return ``value`` as a finite array after checking it is zero or positive."""
    return in_range(name, value, 0.0, np.inf, unit=unit)


def unit_vectors(name: str, value) -> np.ndarray:
    """Return ``value`` (shape (..., 3)) normalised to unit length; refuse zero length and NaN.

    >>> unit_vectors("spin_axis", [[3.0, 0.0, 4.0], [0.0, 2.0, 0.0]])
    array([[0.6, 0. , 0.8],
           [0. , 1. , 0. ]])
    """
    arr = as_finite(name, value)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    norm = np.linalg.norm(arr, axis=-1)
    bad = norm <= 1e-12
    if bad.any():
        raise first_offender(f"|{name}|", norm, bad, "> 1e-12 (a direction needs a non-zero length)")
    return arr / norm[..., None]


def choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    """Return ``value`` after checking it is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}, got {value!r}")
    return value


def as_epochs(name: str, value, unit: str = "ns") -> np.ndarray:
    """``value`` as numpy.datetime64[unit] (UTC); refuse non-dates and NaT, naming ``name``."""
    try:
        arr = np.asarray(value, dtype=f"datetime64[{unit}]")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numpy.datetime64 UTC (or ISO 8601 strings), got {value!r}") from exc
    if np.isnat(arr).any():
        raise ValueError(f"{name} must not contain NaT, got {value!r}")
    return arr
