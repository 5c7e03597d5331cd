"""Bad input that used to escape (issue 14): each is a one-line error before any work, leaves
nothing behind, and does not block the next run."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gtoattitude.cli import main


def _one_line_error(argv, capsys, pattern):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    assert pattern in lines[0], lines[0]
    return lines[0]


def _refuse_work(monkeypatch):
    """Make any propagation fail loudly: an error must come before it."""
    def work(*args, **kwargs):
        raise AssertionError("the run started before the input was refused")

    monkeypatch.setattr("gtoattitude.montecarlo.runner.compute_chunk", work)
    monkeypatch.setattr("gtoattitude.scenarios.build.propagate_chunks", work)


def test_unparseable_measurement_row_names_file_and_line(tmp_path, capsys):
    csv = tmp_path / "meas.csv"
    csv.write_text("time_s,aspect_deg\n0,abc\n")
    _one_line_error(["filter", "filter-tuning", "-o", tmp_path / "f.h5", "--measurements", csv], capsys,
                    f"{csv}:2: time_s and aspect_deg must be numbers, got '0,abc'")
    csv.write_text("time_s,aspect_deg\n0,nan\n")  # a number, but not a usable one: nothing left to filter
    _one_line_error(["filter", "filter-tuning", "-o", tmp_path / "f.h5", "--measurements", csv], capsys,
                    "none of its 1 rows is usable")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meas.csv"]


@pytest.mark.parametrize("row, message", [
    ("1981-12-20T05:00:00Z,es1,chord_width,abc", "line 4: value_deg must be a number, got 'abc'"),
    ("1981-12-20T05:00:00Z,es3,chord_width,20", "line 4: sensor must be one of es1, es2, sun, got 'es3'"),
    ("1981-12-20T05:00:00Z,es1,dihedral,400", "line 4: value_deg of a dihedral must be in [0, 360] deg, got '400'"),
    ("1981-12-20T04:00:00Z,sun,sun_aspect,80", "line 4: time 1981-12-20T04:00:00Z is before the previous row's"),
    ("1981-12-29T05:00:00Z,sun,sun_aspect,80", "line 4: time 795600.0 s from the scenario epoch is outside the "
                                               "propagated arc"),
])
def test_bad_telemetry_row_names_file_and_line(tmp_path, capsys, row, message):
    # the telemetry input of `filter`: every bad row stops the run (none is dropped), one line, nothing written
    csv = tmp_path / "tm.csv"
    csv.write_text("# marecs-a-ses telemetry\nutc,sensor,type,value_deg\n1981-12-20T04:30:00Z,sun,sun_aspect,80\n"
                   + row + "\n")
    _one_line_error(["filter", "marecs-a-ses", "-o", tmp_path / "f.h5", "--measurements", csv], capsys,
                    f"{csv}, {message}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tm.csv"]


@pytest.mark.parametrize("command", [["propagate", "marecs-a"], ["montecarlo", "marecs-a", "--samples", 10]])
def test_revolutions_beyond_memory(tmp_path, capsys, monkeypatch, command):
    _refuse_work(monkeypatch)
    monkeypatch.setattr("gtoattitude.cli._options.available_memory", lambda: 16 * 2**30)  # a 16-GiB machine
    # 1e9 passes need > 1e12 bytes (1024 B per pass alone, cli/_options.py)
    line = _one_line_error(command + ["--revolutions", 1_000_000_000, "-o", tmp_path / "x.h5"], capsys,
                           "--revolutions 1000000000 with")
    assert "more than the 16 GiB available; use fewer revolutions or samples" in line
    assert list(tmp_path.iterdir()) == []


def test_huge_seed_leaves_nothing_and_blocks_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seed = 10**27  # beyond int64, which the files store
    message = "--seed must be an integer in [0, 2**63 - 1], got 1000000000000000000000000000"
    for extra in ([], ["--resume"]):
        _one_line_error(["montecarlo", "marecs-a", "--samples", 10, "--seed", seed, "--quiet", *extra], capsys,
                        message)
    # typed as a float: argparse's own error, on one line too (its usage is in --help)
    with pytest.raises(SystemExit) as stop:
        main(["montecarlo", "marecs-a", "--samples", "10", "--seed", "1e27"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err == ("gtoattitude montecarlo: error: argument --seed: invalid int value: '1e27' "
                                            "(see gtoattitude montecarlo --help)\n")
    assert list(tmp_path.iterdir()) == []
    assert main(["montecarlo", "marecs-a", "--samples", "10", "--seed", "1", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marecs-a-montecarlo.h5"]


def test_unstorable_header_leaves_no_partial_file(tmp_path):
    from gtoattitude.store.montecarlo_file import create_run_file

    with pytest.raises(TypeError):
        create_run_file(tmp_path / "mc.h5.partial", header={"seed": 10**27}, columns={}, n_samples=4, block_size=2)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["montecarlo", "plan"])
def test_output_folder_is_refused_before_the_run(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("gtoattitude.firing.planning.solve_prebias", lambda *a, **k: pytest.fail("ran"))
    _refuse_work(monkeypatch)
    (tmp_path / "out").mkdir()
    _one_line_error([command, "marecs-a", "--samples", 100, "-o", "out", "--overwrite", "--quiet"], capsys,
                    "-o 'out' is a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_plot_and_summary_of_a_truncated_file(tmp_path, capsys):
    run = tmp_path / "run.h5"
    assert main(["propagate", "marecs-a", "-o", str(run), "--quiet", "--seed", "1"]) == 0
    cut = tmp_path / "cut.h5"
    cut.write_bytes(run.read_bytes()[: run.stat().st_size // 2])
    for command in ("plot", "summary"):
        _one_line_error([command, cut], capsys, "cut.h5' cannot be read: it is damaged or truncated")
    assert not (tmp_path / "cut-plots").exists()


def test_plot_of_a_run_that_reentered_at_the_first_pass(tmp_path, capsys):
    from gtoattitude.scenarios.loader import builtin_text

    toml = tmp_path / "low.toml"
    # MARECS-A's perigee is at 200 km: a re-entry altitude of 250 km stops it at pass 1
    toml.write_text(builtin_text("marecs-a").replace("reentry_altitude_km = 100.0", "reentry_altitude_km = 250.0"))
    assert main(["propagate", str(toml), "-o", str(tmp_path / "low.h5"), "--quiet", "--seed", "1"]) == 0
    _one_line_error(["plot", tmp_path / "low.h5"], capsys, "no member made a single pass (status at pass 1: reentered")
    assert not (tmp_path / "low-plots").exists()


def test_missing_dask(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    _refuse_work(monkeypatch)
    _one_line_error(["montecarlo", "marecs-a", "--samples", 10, "--dask-local", 1, "-o", tmp_path / "mc.h5",
                     "--quiet"], capsys, "the Dask engine needs Dask: pip install 'gtoattitude[dask]'")
    assert list(tmp_path.iterdir()) == []


def test_summary_into_a_pipe_closed_before_it_writes(tmp_path, capsys):
    """The reader is gone before the summary's first write (the child is still importing): no traceback."""
    run = tmp_path / "run.h5"
    assert main(["propagate", "marecs-a", "-o", str(run), "--quiet", "--seed", "1", "--revolutions", "3"]) == 0
    proc = subprocess.Popen([sys.executable, "-m", "gtoattitude", "summary", str(run)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) in (0, 141)  # 141 = 128 + SIGPIPE, the shell's code for it
    assert "Traceback" not in err and "BrokenPipe" not in err, err


@pytest.mark.slow  # 3000 revolutions to outgrow the pipe's buffer; the case above keeps the fast loop's check
def test_summary_into_a_closed_pipe(tmp_path, capsys):
    run = tmp_path / "run.h5"
    # 3000 rows of the per-pass table (~400 kB), more than a pipe buffers (64 kB on Linux)
    assert main(["propagate", "marecs-a", "-o", str(run), "--quiet", "--seed", "1", "--revolutions", "3000"]) == 0
    # a reader that leaves after the first line, as `| head -1` does
    proc = subprocess.Popen([sys.executable, "-m", "gtoattitude", "summary", str(run)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) in (0, 141)  # 141 = 128 + SIGPIPE, the shell's code for it
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_summary_is_printed_when_the_plots_fail(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("plotting failed")

    monkeypatch.setattr("gtoattitude.outputs.plan_report.write_run_plots", broken)
    code = main(["montecarlo", "marecs-a", "--samples", "10", "-o", str(tmp_path / "mc.h5"), "--quiet",
                 "--plots", str(tmp_path / "mc")])
    out, err = capsys.readouterr()
    assert code == 2 and err.strip() == "gtoattitude montecarlo: error: plotting failed"
    assert "gtoattitude Monte Carlo: scenario marecs-a, 10 samples" in out


def test_summary_of_an_unfinished_monte_carlo_run(tmp_path, capsys, monkeypatch):
    from gtoattitude.montecarlo import runner

    real = runner.compute_chunk
    calls = []

    def stop_after_one(*args):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(runner, "compute_chunk", stop_after_one)
    out = tmp_path / "mc.h5"
    assert main(["montecarlo", "marecs-a", "--samples", "64", "--block-size", "32", "--chunk-size", "32", "-o", str(out),
                 "--quiet"]) == 130
    assert capsys.readouterr().err == (f"gtoattitude montecarlo: interrupted; 1 of 2 blocks are saved in {out}.partial; "
                                       "run the same command with --resume to continue\n")
    for command in ("summary", "plot"):
        _one_line_error([command, tmp_path / "mc.h5.partial"], capsys,
                        "is an unfinished Monte Carlo run (1 of 2 blocks done); run the same command with --resume")


def test_plot_folder_that_is_a_file(tmp_path, capsys):
    run = tmp_path / "run.h5"
    assert main(["propagate", "marecs-a", "-o", str(run), "--quiet", "--seed", "1"]) == 0
    (tmp_path / "taken").write_text("")
    _one_line_error(["plot", run, "-o", tmp_path / "taken"], capsys, "is a file, not a folder")


def test_the_memory_bound_lets_the_benchmarked_runs_through(monkeypatch):
    from gtoattitude.cli import _options

    monkeypatch.setattr(_options, "available_memory", lambda: 16 * 2**30)
    # scripts/bench_propagate.py: 1e5 members x 100 revolutions (about 7.5 GiB here)
    _options.check_memory(100, 100_000)
    # scripts/bench_montecarlo.py: 20 revolutions, 2 workers of 65536-sample chunks
    _options.check_memory(20, 2 * 65536, member_pass_bytes=_options.MONTECARLO_MEMBER_PASS_BYTES)
    with pytest.raises(ValueError, match="--revolutions 1000 with 100000 member"):
        _options.check_memory(1000, 100_000)  # 75 GiB
