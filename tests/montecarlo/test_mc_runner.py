"""Runner, engines and checkpointing: the same numbers for every chunking, engine and resume."""

import dataclasses
import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest
from mc_standin import StandInModel

from gtoattitude.store.checkpoint import partial_path
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.montecarlo.engines import DaskEngine, EngineUnavailableError, ProcessEngine, make_engine
from gtoattitude.firing.planning import attitude_statistics, deterministic_final_axes
from gtoattitude.montecarlo.runner import MonteCarloProblem, run_in_memory, run_montecarlo
from gtoattitude.montecarlo.sampling import BlockPlan, block_generator
from gtoattitude.store.montecarlo_file import read_datasets

DISPERSIONS = {
    "density_multiplier": {"distribution": "lognormal", "sigma_ln": 0.3},
    "sigma_d": {"distribution": "truncated_normal", "sigma": 0.03, "low": 0.85, "high": 1.0},
    "angular_momentum_Nms": {"distribution": "normal", "sigma": 24.0},
    "initial_attitude": {"sigma_deg": 0.1},
    "density_variability": {"sigma_ln": 0.2, "correlation": 0.5},
}
N_SAMPLES = 2500  # 5 blocks of 512, the last one partial (452): exercises the short block
BLOCK = 512


def problem(blocks_per_chunk=1, seed=11, model=None, dispersions=DISPERSIONS, n=N_SAMPLES):
    model = StandInModel() if model is None else model
    spec = parse_dispersions(dispersions, model.nominal_inputs())
    return MonteCarloProblem(model, spec, seed, BlockPlan(n, BLOCK, blocks_per_chunk))


def file_contents(path):
    """Every dataset and attribute of an HDF5 file, for exact comparison."""
    out = {}
    with h5py.File(path, "r") as f:
        out["/attrs"] = dict(f.attrs)
        f.visititems(lambda name, obj: out.__setitem__(name, obj[...]) if isinstance(obj, h5py.Dataset) else None)
    return out


def assert_same_file(a, b):
    ca, cb = file_contents(a), file_contents(b)
    assert ca.keys() == cb.keys()
    assert ca["/attrs"] == cb["/attrs"]
    for key in ca:
        if key != "/attrs":
            np.testing.assert_array_equal(ca[key], cb[key], err_msg=key)  # bit-identical, no tolerance


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("ref") / "ref.h5"
    run_montecarlo(problem(blocks_per_chunk=1), path)
    return path


def test_block_generator_is_the_spawned_child():
    children = np.random.SeedSequence(11).spawn(4)
    for b in range(4):
        expected = np.random.Generator(np.random.PCG64(children[b])).random(3)
        np.testing.assert_array_equal(block_generator(11, b).random(3), expected)


def test_plan_blocks_and_chunks():
    plan = BlockPlan.from_chunk_size(10_000, 5000, 4096)  # 5000 rounds up to 2 blocks
    assert plan.n_blocks == 3 and plan.blocks_per_chunk == 2
    assert plan.block_slice(2) == slice(8192, 10_000)
    assert plan.chunks([0, 1, 2]) == [(0, 1), (2,)]
    with pytest.raises(ValueError, match=r"n_samples must be in \[1, inf\), got 0"):
        BlockPlan(0)


@pytest.mark.parametrize("blocks_per_chunk", [2, 3, 16])
def test_file_does_not_depend_on_chunk_size(tmp_path, reference, blocks_per_chunk):
    path = run_montecarlo(problem(blocks_per_chunk=blocks_per_chunk), tmp_path / "mc.h5")
    assert_same_file(reference, path)


def test_in_memory_run_equals_the_file(reference):
    arrays = run_in_memory(problem(blocks_per_chunk=4))
    stored = read_datasets(reference)
    assert arrays.keys() == stored.keys()
    for key in arrays:
        np.testing.assert_array_equal(arrays[key], stored[key])


def test_local_processes_give_the_same_file(tmp_path, reference):
    with ProcessEngine(2) as engine:
        path = run_montecarlo(problem(blocks_per_chunk=1), tmp_path / "mc.h5", engine=engine)
    assert_same_file(reference, path)


def test_dask_gives_the_same_file_and_statistics(tmp_path, reference):
    distributed = pytest.importorskip("distributed", reason="Dask is the optional extra gtoattitude[dask]")
    with distributed.Client(processes=False, n_workers=2, threads_per_worker=1, dashboard_address=None) as client:
        with DaskEngine(client=client) as engine:
            path = run_montecarlo(problem(blocks_per_chunk=2), tmp_path / "mc.h5", engine=engine)
    assert_same_file(reference, path)
    a = attitude_statistics(read_datasets(reference)["outputs/z_final"])
    b = attitude_statistics(read_datasets(path)["outputs/z_final"])
    assert np.array_equal(a.mean_axis, b.mean_axis) and np.array_equal(a.covariance, b.covariance)


def test_unreachable_scheduler_fails_fast_with_a_clear_message(tmp_path):
    pytest.importorskip("distributed", reason="Dask is the optional extra gtoattitude[dask]")
    start = time.monotonic()
    # port 9 (discard) on the loopback: nothing listens there
    with pytest.raises(EngineUnavailableError, match=r"Dask scheduler tcp://127.0.0.1:9 did not answer within 1 s"):
        make_engine(scheduler="tcp://127.0.0.1:9", timeout_s=1.0)
    assert time.monotonic() - start < 30.0  # the timeout, not a hang (generous: loaded CI machine)
    assert list(tmp_path.iterdir()) == []


def test_engine_options_are_exclusive():
    with pytest.raises(ValueError, match="choose one engine, got --workers and --scheduler"):
        make_engine(workers=2, scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ValueError, match=r"workers must be in \[1, 1024\], got 0"):
        make_engine(workers=0)


class Interrupt(Exception):
    pass


def interrupt_after(k):
    calls = []

    def progress(n):
        calls.append(n)
        if len(calls) == k:
            raise Interrupt

    return progress


def test_resume_after_an_interruption_equals_an_uninterrupted_run(tmp_path, reference):
    out = tmp_path / "mc.h5"
    with pytest.raises(Interrupt):
        run_montecarlo(problem(blocks_per_chunk=1), out, progress=interrupt_after(2))
    assert not out.exists() and partial_path(out).exists()  # nothing final until complete
    with h5py.File(partial_path(out)) as f:
        assert f["run/blocks_done"][...].sum() == 2
    # resume with another chunk size and engine: still the same file
    with ProcessEngine(2) as engine:
        run_montecarlo(problem(blocks_per_chunk=2), out, resume=True, engine=engine)
    assert not partial_path(out).exists()
    assert_same_file(reference, out)


def test_resume_refuses_another_seed_or_scenario(tmp_path):
    out = tmp_path / "mc.h5"
    with pytest.raises(Interrupt):
        run_montecarlo(problem(), out, progress=interrupt_after(1))
    with pytest.raises(ValueError, match=r"cannot resume .*another run \(seed is 11 there, 12 now\)"):
        run_montecarlo(problem(seed=12), out, resume=True)
    other = dataclasses.replace(StandInModel(), label="other")
    with pytest.raises(ValueError, match=r"another run \(scenario is 'stand-in' there, 'other' now\)"):
        run_montecarlo(problem(model=other), out, resume=True)
    changed = StandInModel(eps0=3e-3)
    with pytest.raises(ValueError, match="another run .the scenario, its dispersions or the run settings differ"):
        run_montecarlo(problem(model=changed), out, resume=True)
    with pytest.raises(FileExistsError, match="an interrupted run left .*pass --resume"):
        run_montecarlo(problem(), out)


def test_output_policy_errors(tmp_path, reference):
    with pytest.raises(FileNotFoundError, match="nothing to resume: there is no"):
        run_montecarlo(problem(), tmp_path / "new.h5", resume=True)
    with pytest.raises(FileExistsError, match="exists; pass --overwrite"):
        run_montecarlo(problem(), reference)
    with pytest.raises(FileNotFoundError, match="folder .* does not exist"):
        run_montecarlo(problem(), tmp_path / "missing" / "mc.h5")


def test_zero_dispersion_reproduces_the_deterministic_run():
    model = StandInModel()
    zero = {"density_multiplier": {"distribution": "lognormal", "sigma_ln": 0.0},
            "angular_momentum_Nms": {"distribution": "normal", "sigma": 0.0},
            "initial_attitude": {"sigma_deg": 0.0}}
    arrays = run_in_memory(problem(dispersions=zero, n=700))
    expected = deterministic_final_axes(model, model.initial_axis[None])[0]
    # every member is the deterministic run, hence so is the mean.  Tolerance: the
    # deterministic run enters through the tangent-plane chart, whose log map of the nominal
    # axis itself is ~1e-17 rad instead of 0 (round-off); a few ulp of a unit vector
    chart_roundoff = 1e-15
    np.testing.assert_allclose(arrays["outputs/z_final"], np.broadcast_to(expected, (700, 3)), rtol=0,
                               atol=chart_roundoff)
    assert np.all(arrays["outputs/z_final"] == arrays["outputs/z_final"][0])  # identical members
    stats = attitude_statistics(arrays["outputs/z_final"])
    # the mean of 700 equal vectors is their sum / 700 renormalised: a few 1e-15 of round-off
    mean_roundoff = 1e-14
    np.testing.assert_allclose(stats.mean_axis, expected, rtol=0, atol=mean_roundoff)
    assert np.all(np.abs(stats.covariance) < mean_roundoff**2)  # no spread beyond round-off


KILL_SCRIPT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {here!r})
    from test_mc_runner import problem
    from gtoattitude.montecarlo.runner import run_montecarlo
    def slow(n):
        print("chunk", flush=True)
        time.sleep(0.3)
    run_montecarlo(problem(blocks_per_chunk=1), {out!r}, progress=slow)
""")


@pytest.mark.slow  # a killed child process; the interrupted-and-resumed case above is the fast loop's
def test_resume_after_sigkill_equals_an_uninterrupted_run(tmp_path, reference):
    out = tmp_path / "mc.h5"
    script = KILL_SCRIPT.format(here=os.path.dirname(__file__), out=str(out))
    with subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True) as proc:
        for _ in range(2):  # let two chunks finish, then kill without any clean-up
            assert proc.stdout.readline().strip() == "chunk"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert not out.exists() and partial_path(out).exists()
    run_montecarlo(problem(blocks_per_chunk=3), out, resume=True)
    assert_same_file(reference, out)


def test_a_file_of_another_format_version_is_a_one_line_error(tmp_path, reference, capsys):
    """Version 1 held the inputs in the unit of their TOML names (km, deg): read as SI they would be wrong
    by 1e3 or 57, so summary (and a resume) refuse such a file, naming its version."""
    import shutil

    from gtoattitude.cli import main

    old = tmp_path / "old.h5"
    shutil.copy(reference, old)
    with h5py.File(old, "r+") as f:
        f.attrs["format_version"] = 1
    assert main(["summary", str(old)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a Monte Carlo file of format_version 1, this version reads 2" in err
    assert main(["summary", str(reference)]) == 0
