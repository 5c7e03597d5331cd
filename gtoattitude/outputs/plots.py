"""PNG plots of a run file (``gtoattitude plot``): one figure per quantity, readable at a glance.

Figures: spin-axis RA/Dec track, |delta z| per pass, cumulative drift angle from the initial
axis, perigee altitude, Sun aspect angle, perigee density.  A single satellite is drawn as a
line with markers; an ensemble as its median with 5-95 % and 25-75 % percentile bands over
the members that made each pass.  matplotlib runs with the non-interactive Agg backend; each
PNG is written to a temporary file and moved into place, like the HDF5 file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from .hdf5 import RunFile, default_file_mode
from .report import active_mask, drift_angle, torque_budget

PLOT_NAMES = ("ra_dec", "delta_z", "drift", "perigee_altitude", "sun_aspect", "density", "torque_budget")
_BANDS = ((5.0, 95.0, 0.18), (25.0, 75.0, 0.35))
_COLOR = "#1f5fa8"


def _series(ax, passes, values, mask, label):
    """Line for one member, median + percentile bands for an ensemble (masked rows excluded)."""
    data = np.where(mask, values, np.nan)
    if data.shape[1] == 1:
        ax.plot(passes, data[:, 0], "o-", color=_COLOR, ms=4, lw=1.5, label=label)
        return
    ok = mask.any(axis=1)
    for lo, hi, alpha in _BANDS:
        band = np.full((len(passes), 2), np.nan)
        band[ok] = np.nanpercentile(data[ok], [lo, hi], axis=1).T
        ax.fill_between(passes, band[:, 0], band[:, 1], color=_COLOR, alpha=alpha, lw=0,
                        label=f"{lo:.0f}-{hi:.0f} %")
    median = np.full(len(passes), np.nan)
    median[ok] = np.nanmedian(data[ok], axis=1)
    ax.plot(passes, median, "-", color=_COLOR, lw=2, label=f"median of {data.shape[1]}")


def _figure(run: RunFile, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.8), dpi=110, layout="constrained")
    epochs = run.records["epoch"]
    span = f"{str(epochs.min())[:16]} .. {str(epochs.max())[:16]} UTC" if run.n_passes else ""
    ax.set_title(f"{run.attrs['scenario_name']}: {title}\n{span}", fontsize=11)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _pass_axis(ax, run):
    ax.set_xlabel("perigee pass")
    if run.n_passes <= 20:
        ax.set_xticks(np.arange(1, run.n_passes + 1))


def _ra_dec(run: RunFile, ax):
    z0 = run.initial["spin_axis"]
    ra = np.degrees(np.unwrap(run.records["ra"], axis=0))
    ra0 = np.mod(np.degrees(np.arctan2(z0[:, 1], z0[:, 0])), 360.0)
    # start the unwrapped track next to the initial RA
    ra += 360.0 * np.round((ra0[None] - ra[:1]) / 360.0)
    dec = np.degrees(run.records["dec"])
    dec0 = np.degrees(np.arcsin(np.clip(z0[:, 2], -1, 1)))
    track_ra = np.concatenate([ra0[None], ra])
    track_dec = np.concatenate([dec0[None], dec])
    if run.n_members == 1:
        ax.plot(track_ra[:, 0], track_dec[:, 0], "o-", color=_COLOR, ms=4, lw=1.5, label="after each pass")
    else:
        ax.plot(np.median(track_ra, axis=1), np.median(track_dec, axis=1), "-", color=_COLOR, lw=2,
                label="median track")
        ax.scatter(ra[-1], dec[-1], s=4, color="0.4", alpha=0.4, label="final axes")
    ax.plot(track_ra[0, 0], track_dec[0, 0], "s", color="green", ms=8, label="initial axis")
    ax.plot(np.median(track_ra[-1]), np.median(track_dec[-1]), "*", color="red", ms=12, label="final axis")
    ax.set_xlabel("right ascension of the spin axis (deg)")
    ax.set_ylabel("declination of the spin axis (deg)")
    ax.ticklabel_format(useOffset=False)
    ax.legend(fontsize=8)


def _quantity(name: str, run: RunFile):
    r = run.records
    table = {
        "delta_z": ("attitude change per pass |Δz|", "|Δz| (deg)", np.degrees(r["delta_z_norm"])),
        "drift": ("cumulative drift of the spin axis from its initial direction", "angle from initial axis (deg)",
                  np.degrees(drift_angle(run))),
        "perigee_altitude": ("geodetic altitude of the actual perigee", "perigee altitude (km)", r["altitude"] / 1e3),
        "sun_aspect": ("Sun aspect angle at perigee, arccos(z·s)", "Sun aspect angle (deg)",
                       np.degrees(r["sun_aspect"])),
        "density": ("density at perigee used by the kick", "ρ_p (kg/m³)", r["density"]),
    }
    return table[name]


def _torque_budget(run: RunFile, ax, passes) -> None:
    """Stacked bars of the per-pass |Δz| shares (deg); the FMF kick alone without torque records."""
    budget = torque_budget(run) or {"fmf_kick": np.median(run.records["delta_z_norm"], axis=1)}
    bottom = np.zeros(len(passes))
    for name, values in budget.items():
        deg = np.degrees(values)
        ax.bar(passes, deg, bottom=bottom, label=name.replace("_", " "), width=0.8)
        bottom += deg
    _pass_axis(ax, run)
    ax.set_ylabel("|Δz| per pass (deg), stacked")
    ax.legend(fontsize=8)


def plot_run(run: RunFile, folder, *, overwrite: bool = False) -> list[Path]:
    """Write the PNG figures of ``run`` into ``folder`` (created if missing); return their paths.

    Raises
    ------
    FileExistsError
        A target PNG exists and ``overwrite`` is False (checked before any figure is drawn).
    ValueError
        The run has no passes.
    """
    if run.n_passes == 0:
        raise ValueError("the run file has no passes to plot (it was written with --revolutions 0)")
    folder = Path(folder)
    targets = [folder / f"{name}.png" for name in PLOT_NAMES]
    existing = [t for t in targets if t.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"plot file {str(existing[0])!r} exists; use --overwrite to replace it")
    folder.mkdir(parents=True, exist_ok=True)
    import matplotlib.pyplot as plt

    passes = np.arange(1, run.n_passes + 1)
    mask = active_mask(run)
    for name, target in zip(PLOT_NAMES, targets):
        if name == "ra_dec":
            fig, ax = _figure(run, "spin-axis track (EME2000)")
            _ra_dec(run, ax)
        elif name == "torque_budget":
            fig, ax = _figure(run, "per-pass |Δz| of the FMF kick and of each torque (median over members)")
            _torque_budget(run, ax, passes)
        else:
            title, ylabel, values = _quantity(name, run)
            fig, ax = _figure(run, title)
            _series(ax, passes, values, mask, ylabel)
            _pass_axis(ax, run)
            ax.set_ylabel(ylabel)
            if name == "density":
                ax.set_yscale("log")
            if run.n_members > 1:
                ax.legend(fontsize=8)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".png")
        os.close(fd)
        try:
            fig.savefig(tmp)
            os.chmod(tmp, default_file_mode())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        finally:
            plt.close(fig)
    return targets
