"""store/run_resume.py: propagate's chunking, seed, checkpoint and resume, without the command line."""

import numpy as np
import pytest

from gtoattitude.scenarios.build import BLOCK_MEMBERS, build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store import run_file, run_resume
from gtoattitude.store.checkpoint import partial_path
from gtoattitude.store.run_resume import (RunInterrupted, check_same_run, chunk_members, plan_run, propagate_run,
                                          run_header)

N_MEMBERS = 2 * BLOCK_MEMBERS + 5  # three chunks of whole blocks when a chunk is one block


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("marecs-a")


@pytest.fixture(scope="module")
def setup(scenario):
    return build_setup(scenario, n_revolutions=2)


def _plan(scenario, output, **kw):
    return plan_run(output, scenario_text=scenario.text, scenario_name=scenario.name, n_members=N_MEMBERS,
                    n_revolutions=2, record=("epoch", "status", "spin_axis_after"), **kw)


def _run(scenario, setup, output, plan, **kw):
    return propagate_run(setup, output, plan, scenario_text=scenario.text, scenario_name=scenario.name,
                         scenario_source=scenario.source, n_members=N_MEMBERS,
                         record=("epoch", "status", "spin_axis_after"), **kw)


def test_chunk_members_is_whole_blocks_of_the_member_pass_budget():
    # 200 000 member-passes over 20 passes: 10 000 members, 9 whole blocks of 1024 = 9216
    assert chunk_members(20, 1024) == 9216
    assert chunk_members(10**6, 1024) == 1024  # at least one block
    assert chunk_members(0, 1024) == 195 * 1024  # no pass: the budget over one


def test_chunked_checkpointed_run_equals_one_piece(scenario, setup, tmp_path, monkeypatch):
    monkeypatch.setattr(run_resume, "CHUNK_MEMBER_PASSES", 1)  # one block a chunk
    plan = _plan(scenario, tmp_path / "a.h5", seed=7)
    assert (plan.seed, plan.chunk, plan.n_chunks, plan.done) == (7, BLOCK_MEMBERS, 3, 0)
    passes = []
    arrays = _run(scenario, setup, tmp_path / "a.h5", plan, progress=passes.append)
    assert sum(passes) == 3 * 2  # every pass of every chunk
    assert not partial_path(tmp_path / "a.h5").exists()
    # the same members propagated in one call (scenarios.build: results do not depend on the chunking)
    whole = run_scenario(setup, n_members=N_MEMBERS, seed=7, record=("epoch", "status", "spin_axis_after"))
    np.testing.assert_array_equal(arrays.records["spin_axis_after"], whole["spin_axis_after"])
    np.testing.assert_array_equal(run_file.read_run(tmp_path / "a.h5").records["spin_axis_after"],
                                  whole["spin_axis_after"])


def test_interrupted_run_resumes_to_the_same_file(scenario, setup, tmp_path, monkeypatch):
    monkeypatch.setattr(run_resume, "CHUNK_MEMBER_PASSES", 1)
    real, calls = run_file.append_chunk, []

    def append(*args):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args)

    output = tmp_path / "b.h5"
    with monkeypatch.context() as m:
        m.setattr(run_file, "append_chunk", append)
        with pytest.raises(RunInterrupted, match=r"1 of 3 chunks are saved in .*b.h5.partial") as info:
            _run(scenario, setup, output, _plan(scenario, output, seed=None))
    assert info.value.saved == 1 and not output.exists()
    with pytest.raises(FileExistsError, match="pass --resume to continue it or --overwrite"):
        _plan(scenario, output, seed=None)
    plan = _plan(scenario, output, seed=None, resume=True)
    assert plan.done == 1 and plan.seed == run_resume.DEFAULT_SEED
    resumed = _run(scenario, setup, output, plan)
    whole = run_scenario(setup, n_members=N_MEMBERS, seed=run_resume.DEFAULT_SEED,
                         record=("epoch", "status", "spin_axis_after"))
    np.testing.assert_array_equal(resumed.records["spin_axis_after"], whole["spin_axis_after"])


def test_resume_refuses_another_run_and_a_missing_partial(scenario, setup, tmp_path, monkeypatch):
    monkeypatch.setattr(run_resume, "CHUNK_MEMBER_PASSES", 1)
    with pytest.raises(FileNotFoundError, match="nothing to resume: there is no .*c.h5.partial"):
        _plan(scenario, tmp_path / "c.h5", seed=1, resume=True)
    found = run_header(scenario.text, scenario.name, 1, N_MEMBERS, 2, BLOCK_MEMBERS)
    with pytest.raises(ValueError, match=r"another run \(--seed 1, not 2\)"):
        check_same_run("c.h5.partial", found, {**found, "seed": 2})
    with pytest.raises(ValueError, match=r"scenario 'marecs-a' with another TOML text"):
        check_same_run("c.h5.partial", found, run_header(scenario.text + "\n", scenario.name, 1, N_MEMBERS, 2,
                                                         BLOCK_MEMBERS))
