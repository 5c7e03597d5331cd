"""`summary FILE --csv OUT`: the table of every kind of result file, read back against the HDF5 datasets."""

import csv
from pathlib import Path

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"


def _table(path):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def _summary_csv(source, out, capsys):
    assert main(["summary", str(source), "--csv", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    return _table(out)


def _radec_deg(z):
    z = np.asarray(z, dtype=float)
    return np.degrees(np.arctan2(z[..., 1], z[..., 0])) % 360.0, np.degrees(np.arcsin(z[..., 2]))


def test_run_file_one_row_per_pass_and_member(tmp_path, capsys):
    run = tmp_path / "run.h5"
    assert main(["propagate", "marecs-a", "--revolutions", "3", "--samples", "2", "--seed", "1", "-o", str(run),
                 "--quiet"]) == 0
    header, rows = _summary_csv(run, tmp_path / "run.csv", capsys)
    assert header[:5] == ["pass [-]", "member [-]", "epoch [UTC]", "ra_after [deg]", "dec_after [deg]"]
    with h5py.File(run) as f:
        z, dz, alt = f["perigee/spin_axis_after"][()], f["perigee/delta_z_norm"][()], f["perigee/altitude"][()]
    assert len(rows) == 3 * 2
    ra, dec = _radec_deg(z)
    for row in rows:
        k, n = int(row[0]), int(row[1])
        assert float(row[3]) == pytest.approx(ra[k, n], abs=1e-12)
        assert float(row[4]) == pytest.approx(dec[k, n], abs=1e-12)
        assert float(row[header.index("delta_z_norm [deg]")]) == pytest.approx(np.degrees(dz[k, n]), rel=1e-15)
        assert float(row[header.index("perigee_altitude [km]")]) == pytest.approx(alt[k, n] / 1e3, rel=1e-15)


def test_montecarlo_and_plan_files(tmp_path, capsys):
    mc = tmp_path / "mc.h5"
    assert main(["montecarlo", "marecs-a", "--samples", "64", "--seed", "2", "-o", str(mc), "--quiet"]) == 0
    header, rows = _summary_csv(mc, tmp_path / "mc.csv", capsys)
    assert len(rows) == 64 and "z_final_ra [deg]" in header and "perigee_altitude_km [km]" in header
    with h5py.File(mc) as f:
        z, hp = f["outputs/z_final"][()], f["inputs/perigee_altitude"][()]  # SI: m
        assert f["inputs/perigee_altitude"].attrs["units"] == "m" and f["inputs/inclination"].attrs["units"] == "rad"
        i = f["inputs/inclination"][()]
        change = f["outputs/attitude_change"][()]
    ra, _ = _radec_deg(z)
    assert [float(r[header.index("z_final_ra [deg]")]) for r in rows] == pytest.approx(ra, abs=1e-12)
    # the CSV's edge: the TOML's names and units (km, deg), 1 km = 1e3 m and 1 deg = pi / 180 rad exactly
    assert [float(r[header.index("perigee_altitude_km [km]")]) for r in rows] == pytest.approx(hp / 1e3, rel=1e-15)
    assert [float(r[header.index("inclination_deg [deg]")]) for r in rows] == pytest.approx(np.degrees(i), rel=1e-15)
    assert [float(r[header.index("attitude_change [deg]")]) for r in rows] == pytest.approx(np.degrees(change),
                                                                                            rel=1e-15)
    plan = tmp_path / "plan.h5"
    assert main(["plan", str(EXAMPLE), "--samples", "200", "--sensitivity-samples", "64", "--seed", "3", "-o",
                 str(plan), "--quiet"]) == 0
    capsys.readouterr()
    header, rows = _summary_csv(plan, tmp_path / "plan.csv", capsys)
    from gtoattitude.firing.plan_file import load_plan
    from gtoattitude.firing.planning import budget_rows

    budget, _, _ = budget_rows(load_plan(plan))
    assert header == ["term [-]", "sigma_1 [deg]", "share_of_variance [-]"]
    assert [r[0] for r in rows] == [b[0] for b in budget]
    assert [float(r[1]) for r in rows] == pytest.approx([np.degrees(b[1]) for b in budget], rel=1e-15)


def test_filter_and_batch_files(tmp_path, capsys):
    out = tmp_path / "filter.h5"
    assert main(["filter", "filter-tuning", "-o", str(out), "--seed", "7", "--quiet"]) == 0
    header, rows = _summary_csv(out, tmp_path / "filter.csv", capsys)
    with h5py.File(out) as f:
        methods = f.attrs["methods"].split(", ")
        sizes = {m: f[f"{m}/time"].shape[0] for m in methods}
        z, cov = f[f"{methods[0]}/spin_axis"][()], f[f"{methods[0]}/covariance"][()]
    assert len(rows) == sum(sizes.values())
    first = [r for r in rows if r[0] == methods[0]]
    ra, _ = _radec_deg(z)
    assert [float(r[header.index("ra [deg]")]) for r in first] == pytest.approx(ra, abs=1e-12)
    assert [float(r[header.index("sigma_north [deg]")]) for r in first] == pytest.approx(
        np.degrees(np.sqrt(cov[:, 1, 1])), rel=1e-14)
    batch = tmp_path / "batch.h5"
    assert main(["batch", "marecs-a-ses", "--seed", "3", "--passes", "2", "-o", str(batch)]) == 0
    capsys.readouterr()
    header, rows = _summary_csv(batch, tmp_path / "batch.csv", capsys)
    with h5py.File(batch) as f:
        axis, c = f["solution/spin_axis"][()], f["solution/axis_covariance"][()]
        n_passes = f["after_pass/time"].shape[0]
    assert len(rows) == 1 + n_passes and rows[0][0] == "before the first pass"
    ra, dec = _radec_deg(axis)
    assert float(rows[0][2]) == pytest.approx(ra, abs=1e-12) and float(rows[0][3]) == pytest.approx(dec, abs=1e-12)
    assert float(rows[0][4]) == pytest.approx(np.degrees(np.sqrt(c[0, 0])), rel=1e-14)


def test_csv_path_checked_before_reading(tmp_path, capsys):
    (tmp_path / "taken.csv").write_text("")
    assert main(["summary", str(tmp_path / "missing.h5"), "--csv", str(tmp_path / "taken.csv")]) == 2
    assert "exists" in capsys.readouterr().err
