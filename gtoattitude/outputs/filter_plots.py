"""PNG figures of a filter file (``store/filter_file.py``).

``plot_filter_file(path, out_dir)`` writes, per filter method in the file:

* ``<method>-axis-error.png``: East and North axis error (deg) with the +-3 sigma bounds,
  filtered and smoothed (needs the simulated truth; otherwise the 3-sigma bounds alone);
* ``<method>-residuals.png``: innovations (deg) with +-3 sqrt(S), gated measurements marked;
* ``<method>-nees.png``: NEES per node with the 95 % chi^2(n) interval of one run (truth only);
* ``<method>-scale-factor.png``: k with +-3 sigma and the true value (when k is estimated).

Time axes are in hours from the scenario epoch (UTC, stated in the axis label); perigee
passes are drawn as vertical lines.  Figures are made with ``matplotlib.figure.Figure`` and
the Agg canvas, never ``pyplot``, so the caller's backend and figures are untouched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..store.filter_file import read_filter_file
from .png import save_png

HOUR = 3600.0


def _subplots(nrows: int = 1, *, figsize=(8, 4), sharex: bool = False):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=sharex)
    return fig, axes


def _time_label(f) -> str:
    epoch = f["attrs"].get("epoch")
    return f"time since {str(epoch)[:16].replace('T', ' ')} UTC (h)" if epoch else "time since the scenario epoch (h)"


def _passes(ax, f):
    for t in f.get("truth", {}).get("pass_times", []):
        ax.axvline(t / HOUR, color="0.7", lw=0.8, zorder=0)


def _save(fig, path: Path, written: list, overwrite: bool):
    written.append(save_png(fig, path, dpi=110, overwrite=overwrite))


def plot_filter_file(path, out_dir, *, overwrite: bool = False) -> list[Path]:
    """Write the figures of filter file ``path`` into folder ``out_dir`` (created if missing).

    Returns
    -------
    list of Path
        The PNG files written.
    """
    from scipy.stats import chi2

    f = read_filter_file(path)
    out = Path(out_dir)
    methods = [m.strip() for m in f["attrs"]["methods"].split(",")]
    state_names = [n.strip() for n in f["attrs"]["state_names"].split(",")]
    planned = [out / f"{m}-{kind}.png" for m in methods for kind, wanted in
               (("axis-error", True), ("residuals", True), ("nees", "error" in f[m]), ("scale-factor", "k" in state_names))
               if wanted]
    existing = [p for p in planned if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"plot file {str(existing[0])!r} exists; use --overwrite to replace it")
    out.mkdir(parents=True, exist_ok=True)
    names = [n.strip() for n in f["attrs"]["state_names"].split(",")]
    written: list[Path] = []
    for method in methods:
        g = f[method]
        t = g["time"] / HOUR
        sig = np.sqrt(np.einsum("kii->ki", g["covariance"]))
        has_truth = "error" in g
        fig, axes = _subplots(2, sharex=True, figsize=(8, 6))
        for c, (ax, label) in enumerate(zip(axes, ("East", "North"))):
            bound = 3 * np.degrees(sig[:, c])
            ax.fill_between(t, -bound, bound, color="C0", alpha=0.2, label="filter +-3 sigma")
            if has_truth:
                ax.plot(t, np.degrees(g["error"][:, c]), "C0", lw=1, label="filter error")
            if "smoothed" in g:
                s = g["smoothed"]
                s_sig = 3 * np.degrees(np.sqrt(s["covariance"][:, c, c]))
                ax.plot(t, s_sig, "C1--", lw=0.8, label="smoothed +-3 sigma")
                ax.plot(t, -s_sig, "C1--", lw=0.8)
                if "error" in s:
                    ax.plot(t, np.degrees(s["error"][:, c]), "C1", lw=1, label="smoothed error")
            _passes(ax, f)
            ax.set_ylabel(f"{label} error (deg)")
        axes[0].legend(fontsize=8, loc="upper right")
        axes[0].set_title(f"{method.upper()} spin-axis estimate error ({f['attrs']['scenario_name']})")
        axes[1].set_xlabel(_time_label(f))
        _save(fig, out / f"{method}-axis-error.png", written, overwrite)

        tm = f["measurements"]["time"] / HOUR
        flag = g["flag"]
        fig, ax = _subplots()
        bound = 3 * np.degrees(np.sqrt(g["innovation_variance"]))
        used = flag == 0
        ax.plot(tm[used], np.degrees(g["residual"][used]), ".", ms=2, color="C0", label="innovation")
        ax.plot(tm[flag == 1], np.degrees(g["residual"][flag == 1]), "x", color="C3", ms=5, label="gated")
        ax.plot(tm, bound, "k-", lw=0.6, label="+-3 sqrt(S)")
        ax.plot(tm, -bound, "k-", lw=0.6)
        _passes(ax, f)
        ax.set_ylim(-2 * bound.max(), 2 * bound.max())
        ax.set_xlabel(_time_label(f))
        ax.set_ylabel("residual (deg)")
        ax.set_title(f"{method.upper()} Sun aspect-angle innovations, {int(g['attrs']['n_gated'])} gated")
        ax.legend(fontsize=8, loc="upper right")
        _save(fig, out / f"{method}-residuals.png", written, overwrite)

        if has_truth:
            n = len(names)
            lo, hi = chi2.ppf(0.025, n), chi2.ppf(0.975, n)
            fig, ax = _subplots()
            ax.semilogy(t, np.maximum(g["nees"], 1e-6), "C0", lw=0.8, label="filter NEES")
            if "smoothed" in g and "nees" in g["smoothed"]:
                ax.semilogy(t, np.maximum(g["smoothed"]["nees"], 1e-6), "C1", lw=0.8, label="smoothed NEES")
            ax.axhline(lo, color="k", ls="--", lw=0.8, label=f"95 % chi^2({n}) interval")
            ax.axhline(hi, color="k", ls="--", lw=0.8)
            _passes(ax, f)
            ax.set_xlabel(_time_label(f))
            ax.set_ylabel("NEES")
            ax.set_title(f"{method.upper()} normalised estimation error squared (one run)")
            ax.legend(fontsize=8, loc="upper right")
            _save(fig, out / f"{method}-nees.png", written, overwrite)

        if "k" in names:
            ik = names.index("k")
            fig, ax = _subplots()
            k = g["scale_factor"]
            ax.fill_between(t, k - 3 * sig[:, ik], k + 3 * sig[:, ik], color="C0", alpha=0.2, label="+-3 sigma")
            ax.plot(t, k, "C0", label="estimate")
            if "truth" in f:
                ax.axhline(f["truth"]["attrs"]["scale_factor"], color="k", ls="--", label="truth")
            _passes(ax, f)
            ax.set_xlabel(_time_label(f))
            ax.set_ylabel("FMF scale factor k")
            ax.set_title(f"{method.upper()} FMF scale factor")
            ax.legend(fontsize=8, loc="upper right")
            _save(fig, out / f"{method}-scale-factor.png", written, overwrite)
    return written


def plot_cone_observability(epoch, times, sigma_along, sigma_across, out_path, *, error_along=None,
                            error_across=None, pass_times=(), title: str = "", overwrite: bool = False) -> Path:
    """Axis 1-sigma (and errors, when the truth is known) along and across the Sun cone, UTC axis.

    Parameters
    ----------
    epoch : numpy.datetime64
        UTC epoch of ``times``.
    times : array_like, shape (K,), s from ``epoch``
    sigma_along, sigma_across : array_like, shape (K,), rad
        From ``estimation.sensor_arcs.sigma_along_across`` (along: z x s; across: towards the Sun).
    out_path : str or Path
        PNG file to write.
    error_along, error_across : array_like, shape (K,), rad, optional
        Truth minus estimate in the same directions.
    pass_times : array_like, s
        Perigee passes (vertical lines).

    Returns
    -------
    Path
    """
    import matplotlib.dates as mdates

    t = np.datetime64(epoch, "ns") + (np.asarray(times, float) * 1e9).astype("timedelta64[ns]")
    t = t.astype("datetime64[ms]").astype(object)
    fig, axes = _subplots(2, sharex=True, figsize=(9, 6))
    for ax, sig, err, name in ((axes[0], sigma_along, error_along, "along the Sun cone"),
                               (axes[1], sigma_across, error_across, "across the Sun cone")):
        sig_deg = np.degrees(np.asarray(sig, float))
        ax.semilogy(t, sig_deg, color="C0", label="1 sigma")
        if err is not None:
            ax.semilogy(t, np.abs(np.degrees(np.asarray(err, float))), ".", ms=2, color="C3", label="|error|")
        for tp in pass_times:
            ax.axvline((np.datetime64(epoch, "ns") + np.timedelta64(int(tp * 1e9), "ns")).astype("datetime64[ms]")
                       .astype(object), color="0.7", lw=0.8, zorder=0)
        ax.set_ylabel(f"axis {name}, deg")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    locator = mdates.AutoDateLocator(maxticks=8)
    axes[1].xaxis.set_major_locator(locator)
    axes[1].xaxis.set_major_formatter(mdates.ConciseDateFormatter(locator))
    axes[1].set_xlabel("UTC")
    if title:
        axes[0].set_title(title)
    written: list = []
    _save(fig, Path(out_path), written, overwrite)
    return written[0]
