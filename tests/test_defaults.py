"""One set of defaults across the commands (README "Defaults"): output names, seed, resume.

* ``-o`` not given: ``<scenario stem>-<command>.h5`` (propagate, filter, batch, montecarlo, plan);
* ``--seed`` not given: 0, stored in the file, so a command repeated gives the same numbers;
* ``--resume`` without ``--seed``: the interrupted run's seed (propagate, montecarlo, plan).
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from gtoattitude.cli import build_parser, main
from gtoattitude.scenarios.loader import builtin_text

SPARSE = "sparse marecs-a"
"""Stands for the path of :func:`sparse_marecs` in a command line below."""
PLAN = ["--firing-apogee", "2", "--target-ra-deg", "10", "--target-dec-deg", "-20", "--samples", "64",
        "--sensitivity-samples", "0"]
COMMANDS = [  # command line without -o and --seed, the file it writes, a dataset that depends on the seed
    (["propagate", "density-storm", "--samples", "2", "--revolutions", "2", "--quiet"], "density-storm-propagate.h5",
     "perigee/density"),  # density-storm: variability drawn from the seed (an ensemble's default record)
    # filter on marecs-a (Sun sensor only): the defaults are the command's whatever the sensors; half the time of
    # marecs-a-ses's Earth sensors (the batch case below keeps those).  SPARSE: marecs-a's own text with one Sun-sensor
    # sample every 20 min instead of every minute (its name, so its default file name, unchanged): a twentieth of the
    # rows, 0.27 s of CPU a filter run instead of 0.86 s (measured), the same defaults
    (["filter", SPARSE, "--quiet"], "marecs-a-filter.h5", "measurements/aspect"),
    (["batch", "marecs-a-ses", "--passes", "1"], "marecs-a-ses-batch.h5", "residuals/value"),
    (["montecarlo", "marecs-a", "--samples", "16", "--quiet"], "marecs-a-montecarlo.h5", "outputs/z_final"),
    (["plan", "marecs-a", *PLAN, "--quiet"], "marecs-a-plan.h5", "outputs/z_final"),
]


def _seed_and_data(path, dataset):
    with h5py.File(path, "r") as f:
        return int(f.attrs["seed"]), f[dataset][...]


@pytest.fixture(scope="module")
def sparse_marecs(tmp_path_factory):
    """marecs-a.toml, the built-in's text with a ``[sensor]`` table sampling every 1200 s (default 60 s)."""
    text = builtin_text("marecs-a")
    assert "[sensor]" not in text  # the table appended is the only one
    path = tmp_path_factory.mktemp("scenario") / "marecs-a.toml"
    path.write_text(text + "\n[sensor]\nsample_interval_s = 1200.0\n")
    return path


@pytest.mark.parametrize("argv, name, dataset", COMMANDS, ids=[c[0][0] for c in COMMANDS])
def test_default_name_and_seed(argv, name, dataset, tmp_path, monkeypatch, capsys, sparse_marecs):
    argv = [str(sparse_marecs) if a == SPARSE else a for a in argv]
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0, capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    seed, first = _seed_and_data(name, dataset)
    assert seed == 0
    assert main(argv + ["-o", "again.h5"]) == 0  # repeated: the same draws
    np.testing.assert_array_equal(_seed_and_data("again.h5", dataset)[1], first)
    assert main(argv + ["-o", "other.h5", "--seed", "1"]) == 0  # another seed: other draws (the test can fail)
    assert not np.array_equal(_seed_and_data("other.h5", dataset)[1], first)


def test_help_states_the_defaults():
    """Every command that writes a result file says its default name and seed the same way."""
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    for command in ("propagate", "filter", "batch", "montecarlo", "plan"):
        options = {a.dest: a for a in commands[command]._actions}
        assert options["output"].default is None and f"<scenario name>-{command}.h5" in options["output"].help
        assert options["seed"].default is None and options["seed"].help.startswith("random seed (default 0")
        resumes = "resume" in options
        assert ("with --resume, the interrupted run's" in options["seed"].help) == resumes, command


def _interrupt_after_first_chunk(monkeypatch):
    import gtoattitude.montecarlo.runner as runner

    real, calls = runner.compute_chunk, []

    def chunk(*args, **kwargs):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "compute_chunk", chunk)
    return real


def test_montecarlo_resume_takes_the_seed_of_the_partial_file(tmp_path, monkeypatch, capsys):
    """As propagate does (tests/test_cli_propagate.py): --resume without --seed continues the run as it began."""
    import gtoattitude.montecarlo.runner as runner

    monkeypatch.chdir(tmp_path)
    argv = ["montecarlo", "marecs-a", "--samples", "32", "--block-size", "8", "--chunk-size", "8", "--quiet"]
    assert main(argv + ["--seed", "7", "-o", "whole.h5"]) == 0
    real = _interrupt_after_first_chunk(monkeypatch)
    assert main(argv + ["--seed", "7"]) == 130
    monkeypatch.setattr(runner, "compute_chunk", real)
    assert main(argv + ["--resume"]) == 0, capsys.readouterr().err
    seed, resumed = _seed_and_data("marecs-a-montecarlo.h5", "outputs/z_final")
    assert seed == 7
    np.testing.assert_array_equal(resumed, _seed_and_data("whole.h5", "outputs/z_final")[1])
