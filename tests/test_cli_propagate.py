"""End-to-end command line: propagate / summary / plot / scenarios on every built-in, and every bad input."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.store.run_file import read_run
from gtoattitude.scenarios.loader import builtin_names, builtin_text


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, err, pattern):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # a one-line reason, no traceback
    assert pattern in lines[0], lines[0]


@pytest.mark.parametrize("name", ["density-storm", "gto-ariane", "marecs-a"])
def test_each_builtin_end_to_end(tmp_path, capsys, name):
    out_file = tmp_path / f"{name}.h5"
    code, out, _ = _run(["propagate", name, "-o", out_file, "--revolutions", 2, "--samples", 3, "--seed", 5], capsys)
    assert code == 0 and f"wrote {out_file}: 2 passes x 3 member(s)" in out
    run = read_run(out_file)
    assert run.attrs["scenario_name"] == name and run.attrs["seed"] == 5
    assert run.attrs["scenario_toml"] == builtin_text(name)
    assert np.isfinite(run.records["spin_axis_after"]).all()
    code, out, _ = _run(["summary", out_file], capsys)
    assert code == 0 and f"scenario   {name}" in out and "final state:" in out


# a run's plots are outputs/run_plots.py's whatever the scenario: the fast loop draws marecs-a's here and
# density-storm's in tests/test_plots_every_command.py (the same 2 passes x 3 members); the rest in the full suite
@pytest.mark.parametrize("name", ["marecs-a", pytest.param("density-storm", marks=pytest.mark.slow),
                                  pytest.param("gto-ariane", marks=pytest.mark.slow)])
def test_each_builtin_run_is_plotted(tmp_path, capsys, name):
    out_file = tmp_path / f"{name}.h5"
    assert _run(["propagate", name, "-o", out_file, "--revolutions", 2, "--samples", 3, "--seed", 5], capsys)[0] == 0
    code, out, _ = _run(["plot", out_file, "-o", tmp_path / "plots", "--quiet"], capsys)
    assert code == 0 and len(list((tmp_path / "plots").glob("*.png"))) == 7  # with torque_budget.png


def test_default_output_name_and_quiet(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(["propagate", "marecs-a", "--quiet", "--seed", 1], capsys)
    assert code == 0 and out == "" and err == ""
    assert read_run(tmp_path / "marecs-a-propagate.h5").n_passes == 3  # the scenario's own revolutions


def test_progress_bar_goes_to_stderr(tmp_path, capsys, monkeypatch):
    import tqdm

    from gtoattitude.cli import _progress

    monkeypatch.setattr(tqdm, "tqdm", lambda **kw: _FakeBar(kw))
    monkeypatch.setattr(_progress, "_is_terminal", lambda stream: True)  # a bar on a terminal only
    code, out, err = _run(["propagate", "marecs-a", "-o", tmp_path / "x.h5", "--revolutions", 2], capsys)
    assert code == 0 and _FakeBar.seen["file"] is sys.stderr and _FakeBar.seen["total"] == 2

    # shown only after SHOW_AFTER_S = 1 s of work (tests/conftest.py sets it out of reach)
    assert _FakeBar.updates == 2 and _FakeBar.seen["delay"] == _progress.SHOW_AFTER_S


class _FakeBar:
    seen: dict = {}
    updates = 0

    def __init__(self, kw):
        _FakeBar.seen, _FakeBar.updates = kw, 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, k):
        _FakeBar.updates += k


def test_same_seed_same_file_contents(tmp_path, capsys):
    paths = []
    for tag in ("a", "b"):
        path = tmp_path / f"{tag}.h5"
        _run(["propagate", "density-storm", "-o", path, "--revolutions", 2, "--samples", 4, "--seed", 9,
              "--quiet", "--record", "default,density_factor"], capsys)
        paths.append(path)
    a, b = (read_run(p) for p in paths)
    for name in a.records:
        np.testing.assert_array_equal(a.records[name], b.records[name])
    assert np.unique(a.records["density_factor"][0]).size == 4  # variability really acts


def test_toml_path_works(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text(builtin_text("marecs-a").replace('name = "marecs-a"', 'name = "mine"'))
    code, _, _ = _run(["propagate", path, "-o", tmp_path / "m.h5", "--revolutions", 1, "--quiet"], capsys)
    assert code == 0 and read_run(tmp_path / "m.h5").attrs["scenario_source"] == str(path)


def test_scenarios_listing_and_show(capsys):
    code, out, _ = _run(["scenarios"], capsys)
    assert code == 0
    lines = out.strip().splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    assert "Table 3" in lines[builtin_names().index("marecs-a")]
    code, out, _ = _run(["scenario", "show", "gto-ariane"], capsys)
    assert code == 0 and out == builtin_text("gto-ariane")
    code, out, _ = _run(["scenario", "check", "density-storm"], capsys)
    assert code == 0 and "ok" in out


# ------------------------------------------------------------------ bad input: exit 2, one line, no file


def _no_h5(folder):
    return [p.name for p in folder.iterdir() if p.suffix in (".h5", ".tmp") or p.name.startswith(".")]


def test_malformed_toml(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[orbit\n")
    code, _, err = _run(["propagate", path, "-o", tmp_path / "x.h5"], capsys)
    _one_line_error(code, err, "malformed TOML")
    assert _no_h5(tmp_path) == []


def test_schema_error_names_key_and_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(builtin_text("gto-ariane").replace("f107_sfu = 150.0", "f107_sfu = 900.0"))
    code, _, err = _run(["propagate", path, "-o", tmp_path / "x.h5"], capsys)
    _one_line_error(code, err, "key 'atmosphere.f107_sfu': must be in [60, 400] sfu, got 900.0")
    assert "line " in err and _no_h5(tmp_path) == []


def test_ap_out_of_range(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(builtin_text("gto-ariane").replace("ap = 15.0", "ap = 500.0"))
    code, _, err = _run(["propagate", path, "-o", tmp_path / "x.h5"], capsys)
    _one_line_error(code, err, "key 'atmosphere.ap': must be in [0, 400], got 500.0")


def test_unknown_scenario(tmp_path, capsys):
    code, _, err = _run(["propagate", "marecs-b", "-o", tmp_path / "x.h5"], capsys)
    _one_line_error(code, err, "unknown scenario 'marecs-b'")
    code, _, err = _run(["scenario", "show", "nope"], capsys)
    _one_line_error(code, err, "unknown scenario 'nope'")


@pytest.mark.parametrize(("flag", "value", "message"), [
    ("--revolutions", -1, "--revolutions must be >= 0, got -1"),
    ("--samples", 0, "--samples must be >= 1, got 0"),
    ("--seed", -4, "--seed must be an integer in [0, 2**63 - 1], got -4"),
    # the files store the seed as int64
    ("--seed", 10**27, "--seed must be an integer in [0, 2**63 - 1], got 1000000000000000000000000000"),
])
def test_bad_numbers(tmp_path, capsys, flag, value, message):
    code, _, err = _run(["propagate", "marecs-a", "-o", tmp_path / "x.h5", flag, value], capsys)
    _one_line_error(code, err, message)
    assert _no_h5(tmp_path) == []


def test_unwritable_output_paths(tmp_path, capsys):
    code, _, err = _run(["propagate", "marecs-a", "-o", tmp_path / "no" / "x.h5"], capsys)
    _one_line_error(code, err, "does not exist")
    code, _, err = _run(["propagate", "marecs-a", "-o", tmp_path], capsys)
    _one_line_error(code, err, "is a folder")


def test_existing_output_needs_overwrite(tmp_path, capsys):
    target = tmp_path / "x.h5"
    target.write_bytes(b"keep me")
    code, _, err = _run(["propagate", "marecs-a", "-o", target, "--quiet"], capsys)
    _one_line_error(code, err, "exists; use --overwrite")
    assert target.read_bytes() == b"keep me"
    code, _, _ = _run(["propagate", "marecs-a", "-o", target, "--quiet", "--overwrite"], capsys)
    assert code == 0 and read_run(target).n_passes == 3


@pytest.mark.parametrize("where", ["propagation", "writing"])
def test_ctrl_c_leaves_no_file(tmp_path, capsys, monkeypatch, where):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    if where == "propagation":
        monkeypatch.setattr("gtoattitude.scenarios.build.propagate_ensemble", interrupt)
    else:
        monkeypatch.setattr("gtoattitude.store.run_file._write_state", interrupt)
    code, _, err = _run(["propagate", "marecs-a", "-o", tmp_path / "x.h5", "--quiet"], capsys)
    assert code == 130 and "interrupted" in err
    assert list(tmp_path.iterdir()) == []


def test_summary_and_plot_refusals(tmp_path, capsys):
    code, _, err = _run(["summary", tmp_path / "none.h5"], capsys)
    _one_line_error(code, err, "does not exist")
    (tmp_path / "text.h5").write_text("hello")
    code, _, err = _run(["plot", tmp_path / "text.h5"], capsys)
    _one_line_error(code, err, "is not an HDF5 file")
    _run(["propagate", "marecs-a", "-o", tmp_path / "r.h5", "--quiet", "--revolutions", 1], capsys)
    assert _run(["plot", tmp_path / "r.h5", "--quiet"], capsys)[0] == 0
    code, _, err = _run(["plot", tmp_path / "r.h5"], capsys)
    _one_line_error(code, err, "exists; use --overwrite")
    code, _, err = _run(["plot", tmp_path / "z.h5"], capsys)
    _one_line_error(code, err, "does not exist")
    _run(["propagate", "marecs-a", "-o", tmp_path / "zero.h5", "--quiet", "--revolutions", 0], capsys)
    code, _, err = _run(["plot", tmp_path / "zero.h5"], capsys)
    _one_line_error(code, err, "no passes to plot")


# ------------------------------------------------------------------ checkpoints and --resume


@pytest.fixture
def small_chunks(monkeypatch):
    """Chunks of one block (1024 members) so a 2500-member run has 3 chunks and takes well under a second."""
    monkeypatch.setattr("gtoattitude.store.run_resume.CHUNK_MEMBER_PASSES", 1)


_RESUMABLE = ["propagate", "density-storm", "--revolutions", 2, "--samples", 2500, "--seed", 3, "--quiet"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted ``_RESUMABLE`` run in chunks of one block (as :func:`small_chunks`), run once for the module:
    the file each interrupted and resumed run below must equal bit for bit."""
    path = tmp_path_factory.mktemp("reference") / "ref.h5"
    with pytest.MonkeyPatch.context() as m:
        m.setattr("gtoattitude.store.run_resume.CHUNK_MEMBER_PASSES", 1)
        assert main([str(a) for a in [*_RESUMABLE, "-o", path]]) == 0
    assert not path.with_name("ref.h5.partial").exists()  # removed once the run file is written
    return path


def _interrupt_after(monkeypatch, k):
    """Ctrl-C once k chunks are checkpointed (as the next one is about to be)."""
    from gtoattitude.store import run_file as hdf5

    real, calls = hdf5.append_chunk, []

    def append(*args):
        calls.append(1)
        if len(calls) > k:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(hdf5, "append_chunk", append)


def _assert_same_run(path_a, path_b):
    a, b = read_run(path_a), read_run(path_b)
    assert {k: v for k, v in a.attrs.items() if k != "created_utc"} == \
           {k: v for k, v in b.attrs.items() if k != "created_utc"}
    for group in ("records", "initial", "final"):
        ga, gb = getattr(a, group), getattr(b, group)
        assert ga.keys() == gb.keys()
        for name in ga:
            np.testing.assert_array_equal(ga[name], gb[name])  # bit-identical
            assert ga[name].dtype == gb[name].dtype


@pytest.mark.parametrize("k", [1, 2])
def test_interrupted_then_resumed_equals_uninterrupted(tmp_path, capsys, monkeypatch, small_chunks, k, reference):
    target = tmp_path / "run.h5"
    with monkeypatch.context() as m:
        _interrupt_after(m, k)
        code, _, err = _run([*_RESUMABLE, "-o", target], capsys)
    assert code == 130 and not target.exists()
    assert err.strip() == (f"gtoattitude propagate: interrupted; {k} of 3 chunks are saved in {target}.partial; "
                           "run the same command with --resume to continue")
    resume = [a for a in _RESUMABLE if a not in ("--seed", 3)]  # the seed comes from the partial file
    code, _, err = _run([*resume, "-o", target, "--resume"], capsys)
    assert code == 0 and err == "" and not (tmp_path / "run.h5.partial").exists()
    _assert_same_run(reference, target)


def test_multi_chunk_file_equals_one_chunk_file(tmp_path, capsys, reference):
    # the chunks' arrays are written unchanged, so chunking does not change a single bit: one chunk of 2500 members
    # (the default chunking) against the reference's three
    _run([*_RESUMABLE, "-o", tmp_path / "one.h5"], capsys)
    _assert_same_run(tmp_path / "one.h5", reference)


def test_torn_last_checkpoint_is_ignored(tmp_path, capsys, monkeypatch, small_chunks, reference):
    target = tmp_path / "run.h5"
    with monkeypatch.context() as m:
        _interrupt_after(m, 2)
        _run([*_RESUMABLE, "-o", target], capsys)
    partial = tmp_path / "run.h5.partial"
    data = partial.read_bytes()
    partial.write_bytes(data[: len(data) - 100])  # as if killed while appending chunk 2
    from gtoattitude.store.run_file import read_partial

    assert len(read_partial(partial).chunks) == 1
    assert _run([*_RESUMABLE, "-o", target, "--resume"], capsys)[0] == 0
    _assert_same_run(reference, target)


@pytest.fixture
def interrupted(tmp_path, capsys, monkeypatch, small_chunks):
    """A run.h5.partial holding 1 of 3 chunks of _RESUMABLE."""
    with monkeypatch.context() as m:
        _interrupt_after(m, 1)
        assert _run([*_RESUMABLE, "-o", tmp_path / "run.h5"], capsys)[0] == 130
    return tmp_path / "run.h5"


@pytest.mark.parametrize(("change", "message"), [
    (("--seed", 4), "(--seed 3, not 4)"),
    (("--samples", 2600), "(--samples 2500, not 2600)"),
    (("--revolutions", 3), "(--revolutions 2, not 3)"),
])
def test_resume_refuses_another_run(interrupted, capsys, change, message):
    argv = list(_RESUMABLE)
    argv[argv.index(change[0]) + 1] = change[1]
    code, _, err = _run([*argv, "-o", interrupted, "--resume"], capsys)
    _one_line_error(code, err, f"cannot resume {interrupted}.partial: it belongs to another run {message}; use "
                               "the original settings, or --overwrite to start again")


def test_resume_refuses_another_scenario_text(interrupted, capsys):
    path = interrupted.parent / "storm.toml"
    path.write_text(builtin_text("density-storm") + "\n# edited\n")
    from gtoattitude.scenarios.loader import builtin_data_path

    (path.parent / "storm-2003.csv").write_text(builtin_data_path("storm-2003.csv").read_text())
    argv = [path if a == "density-storm" else a for a in _RESUMABLE]
    code, _, err = _run([*argv, "-o", interrupted, "--resume"], capsys)
    _one_line_error(code, err, "(scenario 'density-storm' with another TOML text)")


def test_stale_partial_needs_resume_or_overwrite(interrupted, capsys):
    code, _, err = _run([*_RESUMABLE, "-o", interrupted], capsys)
    _one_line_error(code, err, f"an interrupted run left {interrupted}.partial; pass --resume to continue it or "
                               "--overwrite to start again")
    assert _run([*_RESUMABLE, "-o", interrupted, "--overwrite"], capsys)[0] == 0
    assert read_run(interrupted).n_members == 2500 and not interrupted.with_name("run.h5.partial").exists()


def test_resume_without_partial_and_garbage_partial(tmp_path, capsys):
    code, _, err = _run([*_RESUMABLE, "-o", tmp_path / "x.h5", "--resume"], capsys)
    _one_line_error(code, err, f"nothing to resume: there is no {tmp_path / 'x.h5'}.partial")
    (tmp_path / "x.h5.partial").write_bytes(b"not a checkpoint")
    code, _, err = _run([*_RESUMABLE, "-o", tmp_path / "x.h5", "--resume"], capsys)
    _one_line_error(code, err, "or not a gtoattitude partial run file; delete it or use --overwrite")


def test_one_chunk_run_leaves_no_partial_on_ctrl_c(tmp_path, capsys, monkeypatch):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("gtoattitude.scenarios.build.propagate_ensemble", interrupt)
    code, _, err = _run([*_RESUMABLE, "-o", tmp_path / "x.h5"], capsys)  # 2500 x 2 passes: one chunk
    assert code == 130 and err.strip() == "gtoattitude propagate: interrupted" and list(tmp_path.iterdir()) == []


@pytest.mark.slow  # test_interrupted_then_resumed_equals_uninterrupted keeps resume in the fast loop
def test_sigkill_then_resume(tmp_path, capsys):
    """A real process killed with SIGKILL once it has checkpointed a chunk; --resume finishes the run."""
    import os
    import signal
    import subprocess
    import time

    from gtoattitude.store.run_file import read_partial

    # 100 passes -> chunks of 1024 members; 3 chunks
    argv = ["propagate", "marecs-a", "--revolutions", 100, "--samples", 3072, "--seed", 8, "--quiet"]
    target = tmp_path / "run.h5"
    partial = tmp_path / "run.h5.partial"
    # this interpreter's gtoattitude, not whichever one the PATH finds first
    proc = subprocess.Popen([sys.executable, "-m", "gtoattitude", *map(str, argv), "-o", str(target)])
    # the wait ends at the first checkpoint; the deadline only bounds a hung child (with an empty
    # numba cache its first chunk compiles the kick kernel: 15 s quiet, over 40 s on a loaded machine)
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if partial.exists() and len(read_partial(partial).chunks) >= 1:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL and not target.exists()
    assert 1 <= len(read_partial(partial).chunks) < 3
    assert _run([*argv, "-o", target, "--resume"], capsys)[0] == 0
    assert _run([*argv, "-o", tmp_path / "ref.h5"], capsys)[0] == 0
    _assert_same_run(tmp_path / "ref.h5", target)


# ------------------------------------------------------------------ --record and [propagation] record


def test_record_defaults_one_satellite_every_field_ensemble_the_report_fields(tmp_path, capsys):
    from gtoattitude.propagator.loop.records import ENSEMBLE_RECORD, RECORD_FIELDS

    one, many = tmp_path / "one.h5", tmp_path / "many.h5"
    for path, samples in ((one, 1), (many, 3)):
        assert _run(["propagate", "marecs-a", "-o", path, "--revolutions", 2, "--samples", samples, "--seed", 4,
                     "--quiet"], capsys)[0] == 0
    single, ensemble = read_run(one), read_run(many)
    assert set(single.records) == set(RECORD_FIELDS)  # marecs-a has torques: spin_rate too
    assert set(ensemble.records) == set(ENSEMBLE_RECORD)
    assert ensemble.attrs["recorded_fields"] == ", ".join(f for f in RECORD_FIELDS if f in ENSEMBLE_RECORD)
    # recording fewer fields changes no value: member 0 of the ensemble is the single satellite
    # (no variability in marecs-a: every member flies the same passes)
    for name in ENSEMBLE_RECORD:
        np.testing.assert_array_equal(ensemble.records[name][:, :1], single.records[name])


def test_record_option_overrides_the_scenario_key(tmp_path, capsys):
    text = builtin_text("marecs-a").replace("[propagation]", '[propagation]\nrecord = ["altitude", "beta"]', 1)
    path = tmp_path / "mine.toml"
    path.write_text(text)
    out = tmp_path / "run.h5"
    assert _run(["propagate", path, "-o", out, "--revolutions", 2, "--samples", 2, "--seed", 1, "--quiet"],
                capsys)[0] == 0
    assert read_run(out).attrs["recorded_fields"] == "epoch, altitude, beta, status"
    assert _run(["propagate", path, "-o", out, "--revolutions", 2, "--samples", 2, "--seed", 1, "--quiet",
                 "--overwrite", "--record", "delta_z_norm, sun_aspect"], capsys)[0] == 0
    assert read_run(out).attrs["recorded_fields"] == "epoch, delta_z_norm, sun_aspect, status"


def test_record_unknown_field_in_the_scenario_names_the_file_and_line(tmp_path, capsys):
    text = builtin_text("marecs-a").replace("[propagation]", '[propagation]\nrecord = ["altitude", "rho"]', 1)
    path = tmp_path / "mine.toml"
    path.write_text(text)
    code, _, err = _run(["propagate", path, "-o", tmp_path / "run.h5", "--quiet"], capsys)
    _one_line_error(code, err, "mine.toml")
    assert "propagation.record" in err and "unknown field 'rho'" in err and not (tmp_path / "run.h5").exists()


def test_record_fields_names_sets_and_refusals():
    from gtoattitude.propagator.loop.records import ENSEMBLE_RECORD, RECORD_FIELDS, record_fields

    every = [f for f in RECORD_FIELDS if f != "spin_rate"]
    assert record_fields(None, n_members=1, torques=False) == every
    assert record_fields(None, n_members=1, torques=True) == list(RECORD_FIELDS)
    assert record_fields(["all"], n_members=5, torques=False) == every
    assert record_fields(None, n_members=5, torques=True) == [f for f in RECORD_FIELDS if f in ENSEMBLE_RECORD]
    assert record_fields([" beta", "default"], n_members=5, torques=False) == [
        f for f in RECORD_FIELDS if f in ENSEMBLE_RECORD + ("beta",)]
    with pytest.raises(ValueError, match=r"^x.toml:3: propagation.record: unknown field 'rho'; allowed: default, all, "
                                         r"epoch, "):
        record_fields(["rho"], n_members=1, torques=True, option="x.toml:3: propagation.record")
    with pytest.raises(ValueError, match=r"^--record: 'spin_rate' needs the torques"):
        record_fields(["spin_rate"], n_members=1, torques=False)


def test_products_add_the_fields_they_are_made_from(tmp_path, capsys):
    out = tmp_path / "run.h5"
    assert _run(["propagate", "marecs-a", "-o", out, "--revolutions", 2, "--samples", 2, "--seed", 1, "--quiet",
                 "--record", "delta_z_norm", "--aem", tmp_path / "run.aem", "--oem", tmp_path / "run.oem"],
                capsys)[0] == 0
    assert set(read_run(out).records) == {"epoch", "status", "delta_z_norm", "mean_elements", "spin_axis_before",
                                          "spin_axis_after", "angular_momentum"}
    assert (tmp_path / "run.aem").is_file() and (tmp_path / "run.oem").is_file()


def test_summary_and_plot_of_a_file_without_optional_fields(tmp_path, capsys):
    out = tmp_path / "run.h5"
    assert _run(["propagate", "marecs-a", "-o", out, "--revolutions", 2, "--samples", 2, "--seed", 1, "--quiet",
                 "--record", "delta_z_norm"], capsys)[0] == 0
    code, text, _ = _run(["summary", out], capsys)
    assert code == 0 and "|dz| p50" in text and "drift p50" not in text and "sum of |dz| deg" in text
    assert "not recorded in this file (propagate --record): spin_axis_after" in text
    code, text, _ = _run(["summary", out, "--per-pass"], capsys)
    assert code == 0 and "|dz| deg" in text and "h_p km" not in text
    assert "not recorded in this file (propagate --record): altitude, density, scale_height" in text
    code, _, err = _run(["plot", out, "-o", tmp_path / "plots", "--quiet"], capsys)
    assert code == 0
    assert {p.stem for p in (tmp_path / "plots").glob("*.png")} == {"delta_z", "torque_budget"}
    lines = err.strip().splitlines()
    assert len(lines) == 5 and ("gtoattitude plot: sun_aspect.png not drawn: the run file has no 'sun_aspect' field "
                                "(propagate --record sun_aspect)") in lines
    code, _, err = _run(["summary", out, "--csv", tmp_path / "run.csv"], capsys)
    assert code == 0
    assert (tmp_path / "run.csv").read_text().splitlines()[0] == ("pass [-],member [-],epoch [UTC],"
                                                                   "delta_z_norm [deg],status [-]")


def test_plot_refuses_a_file_with_none_of_the_figures_fields(tmp_path, capsys):
    out = tmp_path / "run.h5"
    assert _run(["propagate", "marecs-a", "-o", out, "--revolutions", 2, "--samples", 2, "--seed", 1, "--quiet",
                 "--record", "beta"], capsys)[0] == 0
    code, _, err = _run(["plot", out, "-o", tmp_path / "plots"], capsys)
    _one_line_error(code, err, "holds none of the fields the figures are drawn from")


def test_resume_refuses_another_record_list(tmp_path, capsys):
    from gtoattitude.scenarios.loader import load_scenario
    from gtoattitude.store.run_resume import check_same_run, run_header

    scenario = load_scenario("marecs-a")
    found = run_header(scenario.text, scenario.name, 1, 4, 2, 1024, ["epoch", "status"])
    wanted = run_header(scenario.text, scenario.name, 1, 4, 2, 1024, ["epoch", "delta_z_norm", "status"])
    with pytest.raises(ValueError, match=r"--record \['epoch', 'status'\], not \['epoch', 'delta_z_norm', 'status'\]"):
        check_same_run("run.h5.partial", found, wanted)
