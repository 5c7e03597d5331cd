"""HDF5 run files: round trip, layout attributes, compression, atomic writes, refusals."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import gtoattitude
from gtoattitude.store import run_file as hdf5
from gtoattitude.store.paths import check_output
from gtoattitude.store.run_file import EPOCH_UNITS, read_run
from gtoattitude.propagator.loop.revolutions import RECORD_FIELDS


def test_round_trip(tmp_path, single_history, marecs_scenario, writer):
    path = writer(tmp_path / "run.h5", single_history, marecs_scenario)
    run = read_run(path)
    assert set(run.records) == set(RECORD_FIELDS)
    for name, values in single_history.records.items():
        np.testing.assert_array_equal(run.records[name], values)  # bit-exact: HDF5 stores float64 as is
        assert run.units[name] == (EPOCH_UNITS if name == "epoch" else RECORD_FIELDS[name][2])
    assert run.records["epoch"].dtype == np.dtype("datetime64[ns]")
    assert run.attrs["scenario_toml"] == marecs_scenario.text
    assert run.attrs["gtoattitude_version"] == gtoattitude.__version__
    assert (run.n_passes, run.n_members) == (4, 1)
    np.testing.assert_array_equal(run.initial["spin_axis"], single_history.initial.spin_axis)
    np.testing.assert_array_equal(run.final["mean_elements"][:, 3], single_history.final.elements.raan)
    np.testing.assert_array_equal(run.final["epoch"], single_history.final.elements.epoch)


def test_datasets_are_chunked_and_compressed(tmp_path, ensemble_history, marecs_scenario, writer):
    path = writer(tmp_path / "run.h5", ensemble_history, marecs_scenario)
    with h5py.File(path) as f:
        ds = f["perigee/spin_axis_after"]
        assert ds.shape == (5, 64, 3) and ds.chunks == (5, 64, 3)
        assert ds.compression == "lzf" and ds.shuffle and ds.fletcher32  # store.run_file.RUN_COMPRESSION
        assert f["perigee/delta_z_norm"].attrs["units"] == "rad"
        assert f["perigee/mean_elements"].attrs["columns"] == "a, e, i, raan, argp, mean_anomaly"
        assert dict(f["status_codes"].attrs) == {"0": "active", "1": "reentered", "2": "end_epoch"}


def test_same_seed_gives_identical_contents(tmp_path, marecs_scenario, ensemble_history, writer):
    """Two files of the same run differ only in created_utc."""
    a = read_run(writer(tmp_path / "a.h5", ensemble_history, marecs_scenario))
    b = read_run(writer(tmp_path / "b.h5", ensemble_history, marecs_scenario))
    for name in a.records:
        np.testing.assert_array_equal(a.records[name], b.records[name])
    assert {k: v for k, v in a.attrs.items() if k != "created_utc"} == {
        k: v for k, v in b.attrs.items() if k != "created_utc"}


def test_zero_passes_round_trip(tmp_path, marecs_scenario, writer):
    from gtoattitude.scenarios.build import build_setup, run_scenario

    history = run_scenario(build_setup(marecs_scenario, n_revolutions=0), n_members=2, seed=1)
    run = read_run(writer(tmp_path / "zero.h5", history, marecs_scenario))
    assert run.n_passes == 0 and run.records["spin_axis_after"].shape == (0, 2, 3)


def test_error_mid_write_leaves_no_file(tmp_path, single_history, marecs_scenario, writer, monkeypatch):
    def boom(group, state, *compression):
        raise RuntimeError("disk full")

    monkeypatch.setattr(hdf5, "_write_state", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        writer(tmp_path / "run.h5", single_history, marecs_scenario)
    assert list(tmp_path.iterdir()) == []  # neither the target nor the temporary file


def test_interrupt_mid_write_keeps_the_old_file(tmp_path, single_history, marecs_scenario, writer, monkeypatch):
    target = tmp_path / "run.h5"
    target.write_bytes(b"old contents")

    def interrupt(group, state, *compression):
        raise KeyboardInterrupt

    monkeypatch.setattr(hdf5, "_write_state", interrupt)
    with pytest.raises(KeyboardInterrupt):
        writer(target, single_history, marecs_scenario, overwrite=True)
    assert target.read_bytes() == b"old contents"
    assert [p.name for p in tmp_path.iterdir()] == ["run.h5"]


def test_overwrite_replaces(tmp_path, single_history, marecs_scenario, writer):
    target = tmp_path / "run.h5"
    target.write_bytes(b"old")
    writer(target, single_history, marecs_scenario, overwrite=True)
    assert read_run(target).n_passes == 4


def test_output_path_refusals(tmp_path):
    existing = tmp_path / "run.h5"
    existing.write_bytes(b"x")
    with pytest.raises(FileExistsError, match="run.h5' exists; use --overwrite to replace it"):
        check_output(existing, overwrite=False)
    with pytest.raises(FileNotFoundError, match="folder .*missing' does not exist"):
        check_output(tmp_path / "missing" / "run.h5", overwrite=False)
    with pytest.raises(IsADirectoryError, match="is a folder; give a file name"):
        check_output(tmp_path, overwrite=True)


def test_read_refuses_other_files(tmp_path):
    text = tmp_path / "x.h5"
    text.write_text("not hdf5")
    with pytest.raises(ValueError, match="is not an HDF5 file"):
        read_run(text)
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(ValueError, match="is not a gtoattitude run file"):
        read_run(tmp_path / "other.h5")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_run(tmp_path / "nope.h5")
