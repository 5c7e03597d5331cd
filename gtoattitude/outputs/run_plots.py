"""PNG plots of a run file (``gtoattitude plot``): one figure per quantity, readable at a glance.

Figures: spin-axis RA/Dec track, |delta z| per pass, cumulative drift angle from the initial
axis, perigee altitude, Sun aspect angle, perigee density.  A single satellite is drawn as a
line with markers; an ensemble as its median with 5-95 % and 25-75 % percentile bands over
the members that made each pass.  The axes follow ``outputs/sky.py`` (sky convention for
RA/Dec, dated pass axes, plain y ranges of a minimum span).  Figures are made with
``matplotlib.figure.Figure`` and the Agg canvas, never ``pyplot``, so the caller's backend and
figures are untouched; each PNG is written to a temporary file and moved into place, like
the HDF5 file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..models.vectors import radec_from_unit
from ..propagator.loop.state import STATUS
from .png import save_png
from ..store.run_file import RunFile
from .run_report import active_mask, recorded, torque_budget
from .sky import pass_axis, plain_y, sky_axes, unwrap_ra

PLOT_NAMES = ("ra_dec", "delta_z", "drift", "perigee_altitude", "sun_aspect", "density", "torque_budget")
PLOT_FIELDS = {"ra_dec": "spin_axis_after", "delta_z": "delta_z_norm", "drift": "spin_axis_after",
               "perigee_altitude": "altitude", "sun_aspect": "sun_aspect", "density": "density",
               "torque_budget": "delta_z_norm"}
"""The recorded field each figure is drawn from (``torque_budget`` also uses ``torque_delta_z`` when recorded)."""
_BANDS = ((5.0, 95.0, 0.18), (25.0, 75.0, 0.35))
_COLOR = "#1f5fa8"
MIN_SPAN = {"perigee_altitude": 10.0, "sun_aspect": 10.0}
"""Smallest y span of a plot, in its unit (km, deg): a 0.1-km change of a 200-km perigee is not a cliff."""


def _series(ax, passes, values, mask, label) -> np.ndarray:
    """Line for one member, median + percentile bands for an ensemble (masked rows excluded); the values drawn."""
    data = np.where(mask, values, np.nan)
    if data.shape[1] == 1:
        ax.plot(passes, data[:, 0], "o-", color=_COLOR, ms=4, lw=1.5, label=label)
        return data[:, 0]
    ok = mask.any(axis=1)
    drawn = []
    for lo, hi, alpha in _BANDS:
        band = np.full((len(passes), 2), np.nan)
        band[ok] = np.nanpercentile(data[ok], [lo, hi], axis=1).T
        ax.fill_between(passes, band[:, 0], band[:, 1], color=_COLOR, alpha=alpha, lw=0,
                        label=f"{lo:.0f}-{hi:.0f} %")
        drawn.append(band)
    median = np.full(len(passes), np.nan)
    median[ok] = np.nanmedian(data[ok], axis=1)
    ax.plot(passes, median, "-", color=_COLOR, lw=2, label=f"median of {data.shape[1]}")
    return np.concatenate([b.ravel() for b in drawn] + [median])


def _figure(run: RunFile, title: str):
    fig = Figure(figsize=(8, 4.8), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    epochs = run.records["epoch"]
    span = f"{str(epochs.min())[:16]} .. {str(epochs.max())[:16]} UTC" if run.n_passes else ""
    ax.set_title(f"{run.attrs['scenario_name']}: {title}\n{span}", fontsize=11)
    ax.grid(True, alpha=0.3)
    return fig, ax


def pass_epochs(run: RunFile, mask: np.ndarray) -> np.ndarray:
    """Epoch of each pass (P,): the median over the members that made it, NaT where none did."""
    ns = run.records["epoch"].astype("datetime64[ns]").astype(np.int64).astype(float)
    out = np.full(run.n_passes, np.datetime64("NaT"), dtype="datetime64[ns]")
    made = mask.any(axis=1)
    if made.any():
        median = np.nanmedian(np.where(mask[made], ns[made], np.nan), axis=1)
        out[made] = np.round(median).astype(np.int64).astype("datetime64[ns]")
    return out


def _ra_dec(run: RunFile, ax):
    ra0, dec0 = np.degrees(radec_from_unit(run.initial["spin_axis"]))
    ra0 = unwrap_ra(ra0, ra0[0])  # the initial axes in one piece about member 0's
    # each member's track continuous, starting next to its initial RA
    ra = np.degrees(np.unwrap(recorded(run, "ra"), axis=0))
    ra += 360.0 * np.round((ra0[None] - ra[:1]) / 360.0)
    dec = np.degrees(recorded(run, "dec"))
    track_ra = np.concatenate([ra0[None], ra])
    track_dec = np.concatenate([dec0[None], dec])
    if run.n_members == 1:
        ax.plot(track_ra[:, 0], track_dec[:, 0], "o-", color=_COLOR, ms=4, lw=1.5, label="after each pass")
        shown_ra, shown_dec = track_ra[:, 0], track_dec[:, 0]
    else:
        med_ra, med_dec = np.median(track_ra, axis=1), np.median(track_dec, axis=1)
        ax.plot(med_ra, med_dec, "-", color=_COLOR, lw=2, label="median track")
        ax.scatter(ra[-1], dec[-1], s=4, color="0.4", alpha=0.4, label="final axes")
        shown_ra, shown_dec = np.concatenate([med_ra, ra[-1]]), np.concatenate([med_dec, dec[-1]])
    ax.plot(track_ra[0, 0], track_dec[0, 0], "s", color="green", ms=8, label="initial axis")
    ax.plot(np.median(track_ra[-1]), np.median(track_dec[-1]), "*", color="red", ms=12, label="final axis")
    sky_axes(ax, shown_ra, shown_dec, dec_reference_deg=float(dec0[0]))
    ax.legend(fontsize=8)


_QUANTITIES = {
    "delta_z": ("attitude change per pass |Δz|", "|Δz| (deg)", "delta_z_norm", np.degrees),
    "drift": ("cumulative drift of the spin axis from its initial direction", "angle from initial axis (deg)",
              "drift", np.degrees),
    "perigee_altitude": ("geodetic altitude of the actual perigee", "perigee altitude (km)", "altitude",
                         lambda v: v / 1e3),
    "sun_aspect": ("Sun aspect angle at perigee, arccos(z·s)", "Sun aspect angle (deg)", "sun_aspect", np.degrees),
    "density": ("density at perigee used by the kick", "ρ_p (kg/m³)", "density", lambda v: v),
}


def _quantity(name: str, run: RunFile):
    title, ylabel, field, convert = _QUANTITIES[name]
    return title, ylabel, convert(recorded(run, field))


def missing_plots(run: RunFile) -> dict[str, str]:
    """``{figure: field}`` of the figures of :data:`PLOT_NAMES` that ``run`` lacks the field of."""
    return {name: field for name, field in PLOT_FIELDS.items() if field not in run.records}


def check_plottable(run: RunFile) -> np.ndarray:
    """The active mask of ``run``; refuses a run with no pass made by any member (nothing to draw)."""
    if run.n_passes == 0:
        raise ValueError("the run file has no passes to plot (it was written with --revolutions 0)")
    missing = missing_plots(run)
    if len(missing) == len(PLOT_NAMES):
        raise ValueError(f"the run file holds none of the fields the figures are drawn from (e.g. "
                         f"{next(iter(missing.values()))!r}): nothing to plot; propagate with --record default")
    mask = active_mask(run)
    if not mask.any():
        codes = np.unique(run.records["status"][0])
        why = ", ".join(STATUS.get(int(c), str(c)) for c in codes)
        raise ValueError(f"no member made a single pass (status at pass 1: {why}; e.g. a perigee below the "
                         f"scenario's reentry_altitude_km): nothing to plot; `gtoattitude summary` shows the run")
    return mask


def _torque_budget(run: RunFile, ax, passes, epochs) -> None:
    """Stacked bars of the per-pass |Δz| shares (deg); the FMF kick alone without torque records."""
    budget = torque_budget(run) or {"fmf_kick": np.median(run.records["delta_z_norm"], axis=1)}
    bottom = np.zeros(len(passes))
    for name, values in budget.items():
        deg = np.degrees(values)
        ax.bar(passes, deg, bottom=bottom, label=name.replace("_", " "), width=0.8)
        bottom += deg
    pass_axis(ax, epochs)
    ax.set_ylabel("|Δz| per pass (deg), stacked")
    ax.legend(fontsize=8)


def plot_run(run: RunFile, folder, *, overwrite: bool = False) -> list[Path]:
    """Write the PNG figures of ``run`` into ``folder`` (created if missing); return their paths.

    A figure whose field the file lacks (:func:`missing_plots`) is not drawn.

    Raises
    ------
    FileExistsError
        A target PNG exists and ``overwrite`` is False (checked before any figure is drawn).
    ValueError
        The run has no passes, or no member made any pass (checked before any figure is drawn).
    """
    mask = check_plottable(run)
    folder = Path(folder)
    missing = missing_plots(run)
    names = [name for name in PLOT_NAMES if name not in missing]
    targets = [folder / f"{name}.png" for name in names]
    existing = [t for t in targets if t.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"plot file {str(existing[0])!r} exists; use --overwrite to replace it")
    folder.mkdir(parents=True, exist_ok=True)
    passes = np.arange(1, run.n_passes + 1)
    epochs = pass_epochs(run, mask)
    for name, target in zip(names, targets):
        if name == "ra_dec":
            fig, ax = _figure(run, "spin-axis track (EME2000)")
            _ra_dec(run, ax)
        elif name == "torque_budget":
            fig, ax = _figure(run, "per-pass |Δz| of the FMF kick and of each torque (median over members)")
            _torque_budget(run, ax, passes, epochs)
        else:
            title, ylabel, values = _quantity(name, run)
            fig, ax = _figure(run, title)
            shown = _series(ax, passes, values, mask, ylabel)
            pass_axis(ax, epochs)
            ax.set_ylabel(ylabel)
            if name == "density":
                _decade_at_least(ax, shown)
            else:
                plain_y(ax, shown, min_span=MIN_SPAN.get(name, 0.0), from_zero=name in ("delta_z", "drift"))
            if run.n_members > 1:
                ax.legend(fontsize=8)
        save_png(fig, target)
    return targets


def _decade_at_least(ax, values) -> None:
    """Log y axis spanning at least one decade about the positive values."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0.0)]
    if v.size == 0:  # every kick of zero density: a linear axis at 0
        return
    ax.set_yscale("log")
    lo, hi = float(v.min()), float(v.max())
    if hi / lo < 10.0:
        middle = np.sqrt(lo * hi)
        lo, hi = middle / np.sqrt(10.0), middle * np.sqrt(10.0)
    ax.set_ylim(lo / 1.1, hi * 1.1)
