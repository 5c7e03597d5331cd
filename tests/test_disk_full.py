"""A write the disk refuses, mid-run: one line, exit code 2, nothing unreadable left behind.

A full disk is made without root by a file-size limit: the command runs in a child process
with ``RLIMIT_FSIZE`` set (a write past it fails with ``EFBIG``, as one on a full disk fails
with ``ENOSPC``; ``SIGXFSZ`` is ignored so that the write returns the error instead of
killing the process).  Were HDF5 to meet the failed write itself, the result would be a
cascade of h5py tracebacks and a segmentation fault at exit (exit code -11): the store writes
HDF5 in memory, or reserves the space first (store/paths.py).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main

ROOT = Path(__file__).parents[1]
MC = ["montecarlo", "marecs-a", "--samples", "64", "--block-size", "8", "--chunk-size", "8", "--quiet"]
PLAN = ["plan", "marecs-a", "--firing-apogee", "2", "--target-ra-deg", "10", "--target-dec-deg", "-20",
        "--samples", "64", "--sensitivity-samples", "0", "--quiet"]


def run_limited(argv, folder: Path, limit: int, env: dict | None = None) -> subprocess.CompletedProcess:
    """``gtoattitude argv`` in ``folder`` with every file it writes limited to ``limit`` bytes."""
    def limit_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    environment = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "gtoattitude", *argv], cwd=folder, preexec_fn=limit_files,
                          capture_output=True, text=True, env=environment, timeout=600)


def one_line(result: subprocess.CompletedProcess, text: str) -> str:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0] and "Traceback" not in result.stderr, result.stderr
    return lines[0]


CASES = [  # the command, the file it names; 20 kB: the final file (or the Monte Carlo layout) does not fit
    (["propagate", "marecs-a", "--seed", "1", "--quiet"], "marecs-a-propagate.h5"),
    (["propagate", "marecs-a", "--seed", "1", "--quiet", "--samples", "4", "--revolutions", "40"],
     "marecs-a-propagate.h5"),
    (["batch", "marecs-a-ses", "--seed", "2", "-o", "b.h5"], "b.h5"),
    (["filter", "marecs-a-ses", "--seed", "2", "-o", "f.h5", "--quiet"], "f.h5"),
    (MC, "marecs-a-montecarlo.h5.partial"),
    (PLAN, "marecs-a-plan.h5.partial"),
    (["timeline", "marecs-a", "--days", "20", "-o", "t.csv"], "t.csv"),  # 7 kB: refused at 1 kB
]
LIMIT = {"timeline": 1_000}


SLOW = {"filter", "plan", "timeline"}
"""Commands whose disk-full case runs in the full suite only (each spawns a Python that runs the command)."""


@pytest.mark.parametrize("argv, named",
                         [pytest.param(*c, marks=pytest.mark.slow) if c[0][0] in SLOW else c for c in CASES],
                         ids=[" ".join(c[0][:2]) for c in CASES])
def test_write_refused_is_one_line(argv, named, tmp_path):
    result = run_limited(argv, tmp_path, LIMIT.get(argv[0], 20_000))
    line = one_line(result, f"{named}: File too large (free some space or write elsewhere)")
    assert line.startswith(f"gtoattitude {argv[0]}: error:")
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no temporary, no half-written file


def test_montecarlo_stopped_by_a_full_disk_resumes_to_the_same_file(tmp_path, monkeypatch):
    """The blocks written before the disk filled are kept; ``--resume`` finishes the run bit for bit."""
    result = run_limited(MC, tmp_path, 300_000)  # the whole file is 561 kB: some blocks fit
    one_line(result, "marecs-a-montecarlo.h5.partial: File too large (free some space and continue with --resume)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marecs-a-montecarlo.h5.partial"]
    with h5py.File(tmp_path / "marecs-a-montecarlo.h5.partial", "r") as f:
        done = f["run/blocks_done"][...]
    assert 0 < done.sum() < done.size, done  # stopped mid-run, with checkpoints
    monkeypatch.chdir(tmp_path)
    assert main(MC + ["--resume"]) == 0
    assert main(MC + ["-o", "whole.h5"]) == 0
    with h5py.File("marecs-a-montecarlo.h5", "r") as resumed, h5py.File("whole.h5", "r") as whole:
        for group in ("inputs", "outputs"):
            for name in whole[group]:
                np.testing.assert_array_equal(resumed[group][name][...], whole[group][name][...], err_msg=name)


def test_a_full_numba_cache_does_not_stop_the_run(tmp_path):
    """Compiled machine code that cannot be cached (a full disk) is dropped: the kernel still runs."""
    (tmp_path / "kernel_mod.py").write_text("def twice(x):\n    return 2.0 * x\n")
    code = ("import sys; sys.path.insert(0, '.'); from kernel_mod import twice; "
            "from gtoattitude._jit import _cached_njit; "
            "print(_cached_njit(twice, 'float64(float64)')(1.5), _cached_njit(twice)(2.5))")
    def limit_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (100, 100))  # numba's index and code files are larger

    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, preexec_fn=limit_files, capture_output=True,
                            text=True, env=env, timeout=300)
    assert result.returncode == 0 and result.stdout.split() == ["3.0", "5.0"], result.stderr
    cached = [p for p in (tmp_path / "cache").rglob("*") if p.is_file()]
    assert all(p.stat().st_size <= 100 for p in cached), cached  # it did try, and failed, to write the cache


@pytest.mark.slow  # the Monte Carlo case above keeps a resume after a full disk in the fast loop
def test_propagate_stopped_by_a_full_disk_resumes_to_the_same_file(tmp_path, monkeypatch):
    """The chunks checkpointed before the disk filled are kept; --resume (its seed from them) finishes bit for bit."""
    argv = ["propagate", "marecs-a", "--revolutions", "100", "--samples", "3072", "--quiet"]  # 3 chunks of 1024
    result = run_limited(argv + ["--seed", "8", "-o", "p.h5"], tmp_path, 200_000)  # the run file is 375 kB
    one_line(result, "p.h5.partial: File too large (free some space and continue with --resume)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.h5.partial"]
    monkeypatch.chdir(tmp_path)
    assert main(argv + ["-o", "p.h5", "--resume"]) == 0
    assert main(argv + ["--seed", "8", "-o", "whole.h5"]) == 0
    with h5py.File("p.h5", "r") as resumed, h5py.File("whole.h5", "r") as whole:
        assert resumed.attrs["seed"] == 8
        for name in whole["perigee"]:
            np.testing.assert_array_equal(resumed["perigee"][name][...], whole["perigee"][name][...], err_msg=name)


PLOTTED = [  # a result file of each kind, the first PNG its plot writes
    (["propagate", "marecs-a", "-o", "x.h5", "--quiet"], "x-plots/ra_dec.png"),
    (["filter", "marecs-a-ses", "-o", "x.h5", "--quiet"], "x-plots/ekf-axis-error.png"),
    (["montecarlo", "marecs-a", "--samples", "16", "-o", "x.h5", "--quiet"], "x-plots/x_scatter.png"),
]


@pytest.mark.parametrize("argv, first", [PLOTTED[0]] + [pytest.param(*c, marks=pytest.mark.slow) for c in PLOTTED[1:]],
                         ids=[c[0][0] for c in PLOTTED])
def test_plot_onto_a_full_disk_names_the_plot_not_the_input(argv, first, tmp_path, monkeypatch, capsys):
    """A refused PNG is a disk error on that PNG, not a "damaged" result file; no truncated PNG is left."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0
    result = run_limited(["plot", "x.h5"], tmp_path, 20_000)  # each PNG is larger
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if "error" in line]  # beside a progress line
    assert errors == [f"gtoattitude plot: error: {first}: File too large (free some space or write elsewhere)"]
    assert [p.name for p in (tmp_path / "x-plots").iterdir()] == []
    assert main(["summary", "x.h5"]) == 0
