"""HDF5 batch files (``gtoattitude batch -o batch.h5``): the batch least-squares solution of an arc.

Written atomically (``store.paths.atomic_hdf5``).  Layout (angles in rad, times in s from the
root attribute ``epoch``; every dataset carries a ``units`` attribute):

* root attributes: ``format = "gtoattitude-batch"``, ``kind = "batch"``, ``format_version``,
  ``gtoattitude_version``, ``scenario_name``, ``scenario_source``, ``scenario_toml``, ``seed``
  (-1: none), ``epoch`` (ISO UTC), ``measurements_source`` ("simulated" or the telemetry CSV
  path), ``created_utc``, ``status`` (``estimation.batch.STATUS`` code), ``status_name``,
  ``message``, ``parameter_names`` ("d_1, d_2[, k], biases..., df_i..."), ``n_iterations``,
  ``condition_number``, ``chi2``, ``n_measurements``, ``n_edited``;
* ``/solution`` (the axis before the first pass): ``spin_axis`` (3,) EME2000, ``basis`` (3, 2)
  (East, North unit vectors at ``spin_axis``: the tangent basis of the covariance),
  ``covariance`` (n, n) (axis block in that basis, then k, biases, per-pass delta_f),
  ``axis_covariance`` (2, 2), ``sigma`` (n,), ``correlation`` (n, n), ``scale_factor`` and
  ``scale_factor_sigma`` (scalars; sigma 0 when k is not estimated), ``bias_names`` (B,),
  ``bias_values`` (B,) rad (estimated and held), ``bias_sigma`` (B,) rad (0 for held biases),
  ``singular_values``, ``weak_direction`` (column-scaled data Jacobian);
* ``/after_pass`` (the axis after each pass of the arc's kick model): ``time`` (P,) s,
  ``spin_axis`` (P, 3), ``basis`` (P, 3, 2), ``covariance`` (P, n, n) (axis block in ``basis``);
* ``/residuals``: per measurement row ``time``, ``kind`` (``measurements.KINDS`` codes),
  ``sensor`` (Earth-sensor index, -1: Sun sensor), ``value``, ``residual`` (measured minus
  fitted), ``sigma``, ``edited`` (bool); attributes per kind name K present:
  ``n_K``, ``n_edited_K``, ``mean_K`` and ``rms_K`` (rad, over the kept rows) and
  ``rms_normalised_K`` (residual/sigma, 1 for a consistent fit).

An unobservable arc (status 1) is stored with its infinite variances (no NaN is written).
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from .. import __version__
from .filter_file import put_dataset, read_tree
from .paths import atomic_hdf5

FORMAT_NAME = "gtoattitude-batch"
FORMAT_VERSION = 1


def write_batch_file(path, res, meas, *, pass_times, epoch, scenario_text: str, scenario_name: str,
                     scenario_source: str, seed: int | None, measurements_source: str = "simulated",
                     overwrite: bool = False) -> Path:
    """Write a batch solution to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
    res : estimation.batch.BatchResult
    meas : estimation.measurements.MeasurementSet
        The rows fitted (``res.residual`` and ``res.edited`` follow their order).
    pass_times : array_like, shape (P,), s from ``epoch``
        Times of the passes of the kick model (``res.axes_after`` follows them).
    epoch : numpy.datetime64, UTC
    scenario_text, scenario_name, scenario_source : str
    seed : int or None
    measurements_source : str
    overwrite : bool
    """
    from ..estimation.batch import STATUS
    from ..estimation.measurements import KIND_NAMES
    from ..models.tangent_plane import tangent_basis

    names = list(res.names)
    sigma = np.sqrt(np.abs(np.diag(res.covariance)))
    bias_names = list(res.biases)
    bias_sigma = [float(sigma[names.index(n)]) if n in names else 0.0 for n in bias_names]
    k_sigma = float(sigma[names.index("k")]) if "k" in names else 0.0
    pass_times = np.asarray(pass_times, dtype=float)
    with atomic_hdf5(path, overwrite=overwrite) as f:
        f.attrs.update({
            "format": FORMAT_NAME, "kind": "batch", "format_version": FORMAT_VERSION,
            "gtoattitude_version": __version__, "scenario_name": scenario_name, "scenario_source": scenario_source,
            "scenario_toml": scenario_text, "seed": -1 if seed is None else int(seed),
            "epoch": str(np.datetime_as_string(np.datetime64(epoch, "ms"), unit="ms")) + "Z",
            "measurements_source": measurements_source,
            "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
            "status": int(res.status), "status_name": STATUS[int(res.status)], "message": res.message,
            "parameter_names": ", ".join(names), "n_iterations": int(res.n_iterations),
            "condition_number": float(res.condition_number), "chi2": float(res.chi2),
            "n_measurements": len(meas), "n_edited": int(np.sum(res.edited)),
        })
        g = f.create_group("solution")
        put_dataset(g, "spin_axis", res.spin_axis0, "-")
        put_dataset(g, "basis", tangent_basis(res.spin_axis0), "- (columns: East, North at spin_axis)")
        put_dataset(g, "covariance", res.covariance, "rad^2 (axis block in basis), -, rad")
        put_dataset(g, "axis_covariance", res.covariance[:2, :2], "rad^2 (in basis)")
        put_dataset(g, "sigma", sigma, "rad, -, rad (parameter_names order)")
        put_dataset(g, "correlation", res.correlation, "-")
        put_dataset(g, "scale_factor", float(res.scale_factor), "-")
        put_dataset(g, "scale_factor_sigma", k_sigma, "- (0: not estimated)")
        put_dataset(g, "bias_names", np.array(bias_names, dtype="S"), "-")
        put_dataset(g, "bias_values", np.array([res.biases[n] for n in bias_names], dtype=float), "rad")
        put_dataset(g, "bias_sigma", np.array(bias_sigma), "rad (0: held, not estimated)")
        put_dataset(g, "singular_values", res.singular_values, "- (column-scaled data Jacobian)")
        put_dataset(g, "weak_direction", res.weak_direction, "- (column-scaled)")
        a = f.create_group("after_pass")
        put_dataset(a, "time", pass_times, "s")
        put_dataset(a, "spin_axis", res.axes_after.reshape(-1, 3), "-")
        put_dataset(a, "basis", tangent_basis(res.axes_after.reshape(-1, 3)), "- (columns: East, North at spin_axis)")
        put_dataset(a, "covariance", res.covariance_after, "rad^2 (axis block in basis), -, rad")
        r = f.create_group("residuals")
        for name, data, units in (("time", meas.times, "s"), ("kind", meas.kind, "code (measurements.KINDS)"),
                                  ("sensor", meas.sensor, "index (-1: Sun sensor)"), ("value", meas.value, "rad"),
                                  ("residual", res.residual, "rad"), ("sigma", meas.sigma, "rad"),
                                  ("edited", np.asarray(res.edited, bool), "bool")):
            put_dataset(r, name, data, units)
        for code in np.unique(meas.kind):
            rows = meas.kind == code
            kept = rows & ~np.asarray(res.edited, bool)
            label = KIND_NAMES[int(code)]
            y = res.residual[kept]
            r.attrs[f"n_{label}"] = int(rows.sum())
            r.attrs[f"n_edited_{label}"] = int((rows & res.edited).sum())
            r.attrs[f"mean_{label}"] = float(y.mean()) if y.size else 0.0
            r.attrs[f"rms_{label}"] = float(np.sqrt(np.mean(y * y))) if y.size else 0.0
            w = y / meas.sigma[kept]
            r.attrs[f"rms_normalised_{label}"] = float(np.sqrt(np.mean(w * w))) if w.size else 0.0
    return Path(path)


def read_batch_file(path) -> dict:
    """Read a batch file into nested dicts of arrays (``"attrs"``: attributes).

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a batch file (wrong ``format``).
    """
    return read_tree(path, FORMAT_NAME, "batch file")


def batch_summary_text(f: dict) -> str:
    """The summary of a batch file read by :func:`read_batch_file` (degrees; the file holds radians)."""
    from ..models.vectors import radec_from_unit

    a, s, r = f["attrs"], f["solution"], f["residuals"]
    deg = 180.0 / np.pi
    ra, dec = np.degrees(radec_from_unit(s["spin_axis"]))
    sig = np.sqrt(np.diag(s["axis_covariance"])) * deg
    lines = [
        f"scenario   {a['scenario_name']}  ({a['scenario_source']})",
        f"written by gtoattitude {a['gtoattitude_version']} on {a['created_utc']}, seed {a['seed']}",
        f"data       {a['measurements_source']}: {int(a['n_measurements'])} measurements, {int(a['n_edited'])} edited",
        f"batch: status {int(a['status'])} ({a['status_name']}{': ' + str(a['message']) if a['message'] else ''}), "
        f"{int(a['n_iterations'])} iterations, condition number {float(a['condition_number']):.3g}, chi2 "
        f"{float(a['chi2']):.1f}",
        f"axis before the first pass: RA {ra:.4f} deg, Dec {dec:.4f} deg, 1-sigma East {sig[0]:.4f} / North "
        f"{sig[1]:.4f} deg",
        f"FMF scale factor k {float(s['scale_factor']):.4f} +- {float(s['scale_factor_sigma']):.4f}",
    ]
    for name, value, sigma in zip(s["bias_names"], s["bias_values"], s["bias_sigma"]):
        if sigma > 0.0:
            lines.append(f"bias {name.decode()}: {value * deg:.5f} +- {sigma * deg:.5f} deg")
    for i, (t, z) in enumerate(zip(f["after_pass"]["time"], f["after_pass"]["spin_axis"])):
        ra, dec = np.degrees(radec_from_unit(z))
        sig = np.sqrt(np.diag(f["after_pass"]["covariance"][i])[:2]) * deg
        lines.append(f"after pass {i + 1} (t = {t:.0f} s): RA {ra:.4f} deg, Dec {dec:.4f} deg, 1-sigma East "
                     f"{sig[0]:.4f} / North {sig[1]:.4f} deg")
    for key in sorted(k for k in r["attrs"] if k.startswith("rms_normalised_")):
        label = key[len("rms_normalised_"):]
        lines.append(f"residuals {label}: {int(r['attrs'][f'n_{label}'])} rows, {int(r['attrs'][f'n_edited_{label}'])} "
                     f"edited, RMS {float(r['attrs'][f'rms_{label}']) * deg:.5f} deg, normalised RMS "
                     f"{float(r['attrs'][key]):.3f}")
    return "\n".join(lines)
