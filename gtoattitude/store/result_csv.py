"""The table of every result file as CSV (``gtoattitude summary FILE --csv OUT``), units in the header.

One table a kind, one row per step of the file's main result:

==========  =========================================================================================
run         one row per pass and member: epoch, spin axis after the pass, |Delta z|, Sun aspect,
            perigee altitude, density, |H|, status
filter      one row per filter and node (initial, measurement, pass): time, axis, 1-sigma East and
            North, FMF scale factor
batch       the solved axis before the first pass, then one row per pass: time, axis, 1-sigma
            East and North
montecarlo  one row per sample: every dispersed input under its TOML name and in its unit
            (``perigee_altitude_km`` in km; the file holds ``inputs/perigee_altitude`` in m),
            tangent offsets East/North, the initial and final axes, the attitude change, the
            path length, the status
plan        one row per term of the pointing budget at ignition: 1 sigma, share of the variance
campaign    one row per burn of a campaign plan: pointing budget, Delta v, propellant and orbit
            dispersion (unit in each column name)
==========  =========================================================================================

Angles go out in degrees (the files hold radians), axes as right ascension and declination
(EME2000), epochs as ISO 8601 UTC.  The header is ``name [unit]`` (``store.csv_tables``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.vectors import radec_from_unit
from ..scenarios.records import DISPERSED_INPUTS
from .csv_tables import write_csv

DEG = 180.0 / np.pi


def _radec(z):
    ra, dec = radec_from_unit(np.asarray(z, dtype=float))
    return np.degrees(ra), np.degrees(dec)


_RUN_COLUMNS = (("delta_z_norm", "delta_z_norm", "deg", lambda v: v * DEG),
                ("sun_aspect", "sun_aspect", "deg", lambda v: v * DEG),
                ("perigee_altitude", "altitude", "km", lambda v: v / 1e3), ("density", "density", "kg/m^3", None),
                ("angular_momentum", "angular_momentum", "N m s", None))
"""Run-table columns after RA/Dec: column, record, unit, conversion from the record's SI unit."""


def run_table(run) -> tuple[list, list]:
    """(columns, rows) of a ``store.run_file.RunFile``; the columns of records the file lacks are left out."""
    rec = run.records
    epochs = np.asarray(rec["epoch"], dtype="datetime64[us]")
    series = []
    if "spin_axis_after" in rec:
        ra, dec = _radec(rec["spin_axis_after"])
        series += [("ra_after", "deg", ra), ("dec_after", "deg", dec)]
    series += [(column, unit, np.asarray(rec[name]) if convert is None else convert(np.asarray(rec[name])))
               for column, name, unit, convert in _RUN_COLUMNS if name in rec]
    columns = [("pass", "-"), ("member", "-"), ("epoch", "UTC")] + [(c, u) for c, u, _ in series] + [("status", "-")]
    rows = []
    for k in range(epochs.shape[0]):
        for n in range(epochs.shape[1]):
            rows.append([k, n, str(epochs[k, n])] + [float(values[k, n]) for _, _, values in series]
                        + [int(rec["status"][k, n])])
    return columns, rows


def _sigmas(covariance) -> np.ndarray:
    """1-sigma East and North (deg) of covariances (..., n, n) whose first 2 x 2 block is the axis's, rad^2."""
    c = np.asarray(covariance, dtype=float)
    return np.sqrt(np.stack([c[..., 0, 0], c[..., 1, 1]], axis=-1)) * DEG


def filter_table(tree: dict) -> tuple[list, list]:
    """(columns, rows) of a filter file read by ``store.filter_file.read_filter_file``."""
    columns = [("filter", "-"), ("node", "-"), ("time", "s"), ("kind", "-"), ("ra", "deg"), ("dec", "deg"),
               ("sigma_east", "deg"), ("sigma_north", "deg"), ("scale_factor", "-")]
    kinds = {0: "initial", 1: "measurement", 2: "pass"}
    rows = []
    for method in str(tree["attrs"]["methods"]).split(", "):
        g = tree[method]
        ra, dec = _radec(g["spin_axis"])
        sig = _sigmas(g["covariance"])
        for j in range(len(g["time"])):
            rows.append([method, j, float(g["time"][j]), kinds.get(int(g["kind"][j]), str(int(g["kind"][j]))),
                         float(ra[j]), float(dec[j]), float(sig[j, 0]), float(sig[j, 1]),
                         float(np.asarray(g["scale_factor"])[j])])
    return columns, rows


def batch_table(tree: dict) -> tuple[list, list]:
    """(columns, rows) of a batch file read by ``store.batch_file.read_batch_file``."""
    columns = [("state", "-"), ("time", "s"), ("ra", "deg"), ("dec", "deg"), ("sigma_east", "deg"),
               ("sigma_north", "deg")]
    s, after = tree["solution"], tree["after_pass"]
    ra, dec = _radec(s["spin_axis"])
    sig = _sigmas(s["axis_covariance"])
    rows = [["before the first pass", None, float(ra), float(dec), float(sig[0]), float(sig[1])]]
    ra, dec = _radec(after["spin_axis"])
    sig = _sigmas(after["covariance"])
    rows += [[f"after pass {i + 1}", float(t), float(ra[i]), float(dec[i]), float(sig[i, 0]), float(sig[i, 1])]
             for i, t in enumerate(after["time"])]
    return columns, rows


def montecarlo_table(path) -> tuple[list, list]:
    """(columns, rows) of a Monte Carlo (or plan) file's samples."""
    import h5py

    names, cells = [("sample", "-")], []
    with h5py.File(path, "r") as f:
        n = int(f.attrs["n_samples"])
        cells.append(np.arange(n))
        for group in ("inputs", "outputs"):
            for key, ds in f[group].items():
                data, unit = ds[()], str(ds.attrs.get("units", "-"))
                if group == "inputs" and key in DISPERSED_INPUTS:  # SI -> the TOML's name and unit
                    given = DISPERSED_INPUTS[key]
                    names.append((given.toml_name, given.key.unit or "-"))
                    cells.append(given.to_user(data))
                elif data.ndim == 2 and data.shape[1] == 3:  # unit axes
                    ra, dec = _radec(data)
                    names += [(f"{key}_ra", "deg"), (f"{key}_dec", "deg")]
                    cells += [ra, dec]
                elif data.ndim == 2 and data.shape[1] == 2:  # tangent-plane offsets, rad
                    names += [(f"{key}_east", "deg"), (f"{key}_north", "deg")]
                    cells += [data[:, 0] * DEG, data[:, 1] * DEG]
                elif unit == "rad":
                    names.append((key, "deg"))
                    cells.append(data * DEG)
                else:
                    names.append((key, "-" if unit == "code" else unit))
                    cells.append(data)
    rows = [[c[i].item() if isinstance(c[i], np.generic) else c[i] for c in cells] for i in range(n)]
    return names, rows


def plan_table(plan_group: dict) -> tuple[list, list]:
    """(columns, rows) of a plan file's ``/plan`` datasets (``store.montecarlo_file.read_plan_group``)."""
    terms = [str(t) for t in np.atleast_1d(plan_group["budget_term"])]
    sigma = np.atleast_1d(plan_group["budget_sigma"]) * DEG
    share = np.atleast_1d(plan_group["budget_share"])
    columns = [("term", "-"), ("sigma_1", "deg"), ("share_of_variance", "-")]
    return columns, [[t, float(s), float(f)] for t, s, f in zip(terms, sigma, share)]


def write_result_csv(path, source) -> Path:
    """Write the table of result file ``source`` (any kind, module table) to CSV ``path``."""
    from .kinds import reading, result_kind

    kind = result_kind(source)
    with reading(source):
        if kind == "run":
            from .run_file import read_run

            table = run_table(read_run(source))
        elif kind == "filter":
            from .filter_file import read_filter_file

            table = filter_table(read_filter_file(source))
        elif kind == "batch":
            from .batch_file import read_batch_file

            table = batch_table(read_batch_file(source))
        elif kind == "montecarlo":
            table = montecarlo_table(source)
        elif kind == "campaign":
            from .campaign_file import read_campaign_plan

            budget = read_campaign_plan(source).budget
            table = [(key, "-") for key in budget[0]], [list(row.values()) for row in budget]
        else:
            from .montecarlo_file import read_plan_group

            table = plan_table(read_plan_group(source)[1])
    return write_csv(path, *table)
