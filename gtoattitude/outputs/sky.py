"""Axes of the plots: the sky convention for RA/Dec, dated pass axes, y ranges that do not exaggerate.

Every plot of the package draws through these helpers so that they agree:

* **RA/Dec** (:func:`sky_axes`): right ascension increases to the *left*, as on a sky chart
  seen from inside the celestial sphere; RA values are unwrapped about a reference (a cloud
  or track across RA = 0 stays in one piece) and labelled in [0, 360) deg; the axes are drawn
  at equal angular scale (1 deg of RA spans cos(Dec) deg of arc) when the RA and Dec extents
  are comparable (within :data:`EQUAL_ASPECT_MAX_RATIO`), since a track of 0.07 deg in RA and
  0.0005 deg in Dec drawn at equal scale would be a flat line.
* **Pass axes** (:func:`pass_axis`): integer pass numbers with the UTC date and time of each
  labelled pass under it.
* **Linear y axes** (:func:`plain_y`): plain tick labels (no offset such as ``+1.9987e2``)
  and a span of at least ``min_span``, so that a change of 0.01 % does not fill the plot.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator, ScalarFormatter

EQUAL_ASPECT_MAX_RATIO = 20.0
"""Largest ratio of the angular extents (RA cos Dec vs Dec) drawn at equal scale."""


def unwrap_ra(ra_deg, reference_deg: float) -> np.ndarray:
    """RA (deg) shifted by multiples of 360 to lie within 180 deg of ``reference_deg``."""
    ra = np.asarray(ra_deg, dtype=float)
    return reference_deg + (ra - reference_deg + 180.0) % 360.0 - 180.0


def _ra_label(x: float, _pos=None) -> str:
    value = round(x % 360.0, 9) % 360.0
    return f"{value:.6g}"


def sky_axes(ax, ra_unwrapped_deg, dec_deg, *, dec_reference_deg: float) -> None:
    """Sky convention on ``ax``: RA labels in [0, 360) increasing to the left, equal scale when comparable.

    Parameters
    ----------
    ax : matplotlib Axes
        Already holding the data, RA drawn unwrapped (:func:`unwrap_ra`).
    ra_unwrapped_deg, dec_deg : array_like
        All the points drawn, deg (for the extents).
    dec_reference_deg : float
        Declination at which 1 deg of RA is cos(Dec) deg of arc (the mean or the start).
    """
    ra = np.asarray(ra_unwrapped_deg, dtype=float)
    dec = np.asarray(dec_deg, dtype=float)
    ax.xaxis.set_major_formatter(FuncFormatter(_ra_label))
    ax.yaxis.set_major_formatter(ScalarFormatter(useOffset=False))
    ax.set_xlabel("right ascension of the spin axis (deg, EME2000; increasing to the left)")
    ax.set_ylabel("declination of the spin axis (deg)")
    cos_dec = max(np.cos(np.radians(dec_reference_deg)), 1e-3)
    extent_ra = float(np.ptp(ra[np.isfinite(ra)])) * cos_dec if np.isfinite(ra).any() else 0.0
    extent_dec = float(np.ptp(dec[np.isfinite(dec)])) if np.isfinite(dec).any() else 0.0
    small, large = sorted((extent_ra, extent_dec))
    if large > 0.0 and small * EQUAL_ASPECT_MAX_RATIO >= large:
        ax.set_aspect(1.0 / cos_dec, adjustable="datalim")
    if not ax.xaxis_inverted():
        ax.invert_xaxis()


def pass_axis(ax, epochs, *, max_ticks: int = 6) -> None:
    """Label the x axis (perigee pass 1..P) with pass numbers and their UTC dates.

    Parameters
    ----------
    ax : matplotlib Axes
        Plotted against pass numbers 1..P.
    epochs : array of datetime64, shape (P,)
        Epoch of each pass (UTC); NaT where no member made the pass.
    """
    epochs = np.asarray(epochs, dtype="datetime64[m]")
    years = sorted({str(e)[:4] for e in epochs if not np.isnat(e)})

    def label(x, _pos=None):
        k = int(round(x))
        if abs(x - k) > 1e-6 or not 1 <= k <= len(epochs):
            return ""
        e = epochs[k - 1]
        return f"{k}" if np.isnat(e) else f"{k}\n{str(e)[5:10]} {str(e)[11:16]}"

    ax.xaxis.set_major_locator(MaxNLocator(nbins=max_ticks, integer=True, min_n_ticks=1))
    ax.xaxis.set_major_formatter(FuncFormatter(label))
    span = years[0] if len(years) == 1 else f"{years[0]}-{years[-1]}" if years else ""
    ax.set_xlabel(f"perigee pass and its date (MM-DD hh:mm UTC{', ' + span if span else ''})")
    ax.set_xlim(0.5, len(epochs) + 0.5)


def plain_y(ax, values, *, min_span: float = 0.0, from_zero: bool = False) -> None:
    """Plain y tick labels and a y range of at least ``min_span`` about the data (or from 0)."""
    ax.yaxis.set_major_formatter(ScalarFormatter(useOffset=False))
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return
    lo, hi = float(v.min()), float(v.max())
    if from_zero:
        lo = min(lo, 0.0)
    if hi - lo < min_span:
        middle = 0.5 * (lo + hi)
        lo, hi = (0.0, max(min_span, hi)) if from_zero else (middle - 0.5 * min_span, middle + 0.5 * min_span)
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
    ax.set_ylim(lo - (0.0 if from_zero and lo == 0.0 else pad), hi + pad)
