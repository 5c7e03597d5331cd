"""Monte Carlo plots (PNG): attitude at firing with dispersion ellipses, |Δz| histogram, sensitivity.

Figures are made with ``matplotlib.figure.Figure`` and the Agg canvas, never ``pyplot``, so
no global figure state is touched and no display is needed.  Inputs are in degrees (the
edge unit); the sky plot follows ``outputs/sky.py`` (RA increasing to the left, unwrapped
about the mean and labelled in [0, 360), equal angular scale).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .png import save_png
from .sky import sky_axes, unwrap_ra

#: Most points drawn in a scatter (every k-th sample beyond it; the statistics use all).
MAX_SCATTER_POINTS = 20000


def plot_firing_scatter(path, *, ra_deg, dec_deg, ellipses: Mapping[int, tuple[np.ndarray, np.ndarray]],
                        mean_deg: tuple[float, float], target_deg: tuple[float, float] | None = None,
                        title: str = "") -> None:
    """Scatter of the spin axes at firing on the RA/Dec plane with k-sigma ellipses.

    Parameters
    ----------
    path : path-like
        PNG to write.
    ra_deg, dec_deg : array_like, shape (N,)
        Axes at firing.
    ellipses : mapping of int to (ra_deg, dec_deg)
        k -> the k-sigma ellipse as arrays of RA and Dec.
    mean_deg : (float, float)
        Mean (RA, Dec).
    target_deg : (float, float), optional
        Target (RA, Dec).
    title : str
    """
    ra_deg, dec_deg = np.asarray(ra_deg, dtype=float), np.asarray(dec_deg, dtype=float)
    step = max(1, -(-ra_deg.size // MAX_SCATTER_POINTS))
    ref = mean_deg[0]
    fig = Figure(figsize=(6.4, 5.6), layout="constrained")
    ax = fig.add_subplot()
    ax.scatter(unwrap_ra(ra_deg[::step], ref), dec_deg[::step], s=2, alpha=0.3, color="tab:blue", linewidths=0,
               label=f"samples ({ra_deg[::step].size} of {ra_deg.size} shown)", rasterized=True)
    styles = {1: "-", 2: "--", 3: ":"}
    for k, (e_ra, e_dec) in sorted(ellipses.items()):
        ax.plot(unwrap_ra(e_ra, ref), e_dec, styles.get(k, "-"), color="black", lw=1.2, label=f"{k}σ ellipse")
    ax.plot(*[unwrap_ra(mean_deg[0], ref), mean_deg[1]], "+", color="black", ms=12, mew=2, label="mean")
    if target_deg is not None:
        ax.plot(unwrap_ra(target_deg[0], ref), target_deg[1], "x", color="tab:red", ms=10, mew=2, label="target")
    shown_ra = np.concatenate([unwrap_ra(ra_deg[::step], ref)] + [unwrap_ra(e[0], ref) for e in ellipses.values()])
    shown_dec = np.concatenate([dec_deg[::step]] + [e[1] for e in ellipses.values()])
    sky_axes(ax, shown_ra, shown_dec, dec_reference_deg=mean_deg[1])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "spin axis at firing", fontsize=10)
    save_png(fig, path, dpi=120)


def plot_attitude_change_histogram(path, change_deg, *, title: str = "") -> None:
    """Histogram of the total attitude change |Δz| (deg) from injection to firing."""
    change_deg = np.asarray(change_deg, dtype=float)
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ax.hist(change_deg, bins=80, color="tab:blue", alpha=0.8)
    for q, style in ((0.5, "--"), (0.99, ":")):
        value = np.quantile(change_deg, q)
        ax.axvline(value, color="black", ls=style, lw=1.2, label=f"{q:.0%} quantile {value:.4g} deg")
    ax.set_xlabel("total attitude change |Δz| from injection to firing (deg)")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8, loc="upper right")  # "best" searches the patches: > 1 s (a warning) on a busy machine
    ax.grid(alpha=0.3)
    ax.set_title(title or "total attitude change", fontsize=10)
    save_png(fig, path, dpi=120)


def plot_sensitivity(path, names: Sequence[str], fractions: Sequence[float], *, title: str = "") -> None:
    """Horizontal bars of the one-at-a-time variance fraction of each dispersed input (%)."""
    order = np.argsort(fractions)
    fig = Figure(figsize=(6.4, 1.4 + 0.45 * max(len(names), 1)), layout="constrained")
    ax = fig.add_subplot()
    values = 100.0 * np.asarray(fractions, dtype=float)[order]
    bars = ax.barh([names[i] for i in order], values, color="tab:orange")
    ax.bar_label(bars, labels=[f"{v:.3g} %" for v in values], fontsize=8, padding=3)
    ax.set_xlabel("share of the pointing variance (%),\none input dispersed at a time")
    ax.set_xlim(0.0, max(105.0, values.max() * 1.15 if values.size else 105.0))
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(title or "what drives the pointing error", fontsize=10)
    save_png(fig, path, dpi=120)
