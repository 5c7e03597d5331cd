"""A ``propagate`` run written in checkpointed chunks: chunk size, seed, resume, the final run file.

The members are propagated in chunks of :func:`chunk_members` (whole random-number blocks,
``scenarios.build.BLOCK_MEMBERS``), so results do not depend on the chunking
(``scenarios.build.propagate_chunks``).  A run of more than one chunk appends each finished chunk
to ``<output>.partial`` (``run_file.create_partial``/``append_chunk``); an interrupted run leaves
that file and raises :class:`RunInterrupted`, and ``resume=True`` continues it when it belongs
to the same run (:func:`run_header`: scenario text, seed, members, revolutions, chunk size,
recorded fields, package version).  The complete run is written atomically
(``run_file.write_run``) and the partial file removed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from . import run_file
from .checkpoint import partial_path
from .run_file import PartialRun, RunArrays

CHUNK_MEMBER_PASSES = 200_000
"""Member-passes per chunk: bounds the per-pass temporaries, paces the progress bar and the checkpoints."""

DEFAULT_SEED = 0
"""The seed of every command that draws random numbers when no seed is given (on resume, the
interrupted run's seed instead): a command repeated gives the same file."""


class RunInterrupted(Exception):
    """A checkpointed run stopped by KeyboardInterrupt: ``saved`` of ``total`` chunks are in ``partial``."""

    def __init__(self, partial: Path, saved: int, total: int):
        super().__init__(f"interrupted; {saved} of {total} chunks are saved in {partial}; run the same command "
                         "with --resume to continue")
        self.partial, self.saved, self.total = partial, saved, total


def chunk_members(n_revolutions: int, block: int) -> int:
    """Members per chunk: :data:`CHUNK_MEMBER_PASSES` / passes, in whole blocks of ``block``, at least one block."""
    return max(block, (CHUNK_MEMBER_PASSES // max(n_revolutions, 1)) // block * block)


def run_header(scenario_text: str, scenario_name: str, seed: int, n_members: int, n_revolutions: int, chunk: int,
               record=()) -> dict:
    """What must match for ``resume`` to continue a partial file."""
    from .. import __version__

    return {"scenario_sha256": hashlib.sha256(scenario_text.encode()).hexdigest(), "scenario_name": scenario_name,
            "seed": seed, "n_members": n_members, "n_revolutions": n_revolutions, "chunk_members": chunk,
            "record": list(record), "gtoattitude_version": __version__}


def check_same_run(partial, found: dict, wanted: dict) -> None:
    """Refuse to resume ``partial`` (header ``found``) for another run (header ``wanted``), naming what differs."""
    for key, what in (("scenario_sha256", "scenario text"), ("seed", "--seed"), ("n_members", "--samples"),
                      ("n_revolutions", "--revolutions"), ("chunk_members", "chunk size"), ("record", "--record"),
                      ("gtoattitude_version", "gtoattitude version")):
        if found.get(key) != wanted[key]:
            detail = (f"scenario {found.get('scenario_name')!r} with another TOML text" if key == "scenario_sha256"
                      else f"{what} {found.get(key)!r}, not {wanted[key]!r}")
            raise ValueError(f"cannot resume {partial}: it belongs to another run ({detail}); use the original "
                             "settings, or --overwrite to start again")


def open_partial(output, *, resume: bool, overwrite: bool) -> PartialRun | None:
    """The partial file of ``output`` to continue (``resume``), or None; refuses a stale one without ``overwrite``."""
    partial = partial_path(output)
    if resume:
        if not partial.exists():
            raise FileNotFoundError(f"nothing to resume: there is no {partial}")
        return run_file.read_partial(partial)
    if partial.exists() and not overwrite:
        raise FileExistsError(f"an interrupted run left {partial}; pass --resume to continue it or --overwrite "
                              "to start again")
    return None


def run_seed(seed: int | None, found: PartialRun | None) -> int:
    """The seed a run uses: ``seed`` if given, else the resumed run's, else :data:`DEFAULT_SEED`."""
    if seed is not None:
        return int(seed)
    resumed = None if found is None else found.header.get("seed")
    return DEFAULT_SEED if resumed is None else int(resumed)


@dataclass(frozen=True, slots=True)
class RunPlan:
    """How a run is cut and where it restarts: the seed, chunk size, chunk count, the chunks already done."""

    seed: int
    chunk: int
    n_chunks: int
    header: dict
    found: PartialRun | None

    @property
    def done(self) -> int:
        """Chunks already in the partial file being resumed."""
        return 0 if self.found is None else len(self.found.chunks)


_UNREAD = object()


def plan_run(output, *, scenario_text: str, scenario_name: str, n_members: int, n_revolutions: int,
             seed: int | None, record=(), resume: bool = False, overwrite: bool = False, found=_UNREAD) -> RunPlan:
    """The :class:`RunPlan` of a run to ``output``: refuses a stale partial file and a resume of another run.

    ``found``: what :func:`open_partial` returned for this run, when it was called already.
    """
    from ..scenarios.build import BLOCK_MEMBERS

    if found is _UNREAD:
        found = open_partial(output, resume=resume, overwrite=overwrite)
    used = run_seed(seed, found)
    chunk = chunk_members(n_revolutions, BLOCK_MEMBERS)
    header = run_header(scenario_text, scenario_name, used, n_members, n_revolutions, chunk, record)
    if found is not None:
        check_same_run(partial_path(output), found.header, header)
    return RunPlan(used, chunk, -(-n_members // chunk), header, found)


def propagate_run(setup, output, plan: RunPlan, *, scenario_text: str, scenario_name: str, scenario_source: str,
                  n_members: int, record: Sequence[str] | None = None, manoeuvres: Sequence[tuple] = (),
                  extra_attrs: dict | None = None, overwrite: bool = False,
                  progress: Callable[[int], object] | None = None) -> RunArrays:
    """Propagate ``n_members`` members of ``setup`` in the chunks of ``plan`` and write the run file ``output``.

    ``manoeuvres`` as ``scenarios.build.propagate_chunks``; ``extra_attrs`` go to the run file's
    root.  ``progress(n)`` is called with the passes of the chunks already done, then once per
    pass.  A run of several chunks checkpoints each into ``<output>.partial`` and, on
    KeyboardInterrupt, raises :class:`RunInterrupted` (a one-chunk run re-raises the interrupt).

    Returns
    -------
    RunArrays
        The run as written.
    """
    from ..scenarios.build import propagate_chunks

    partial = partial_path(output)
    # one-chunk runs have nothing to checkpoint: no partial file
    checkpoint = plan.found or (run_file.create_partial(partial, plan.header) if plan.n_chunks > 1 else None)
    parts = list(checkpoint.chunks) if checkpoint else []
    try:
        if progress is not None:
            progress(setup.n_revolutions * len(parts))
        for history in propagate_chunks(setup, n_members=n_members, seed=plan.seed, chunk_members=plan.chunk,
                                        progress=progress, first_chunk=len(parts), manoeuvres=manoeuvres,
                                        record=record):
            parts.append(RunArrays.from_history(history))
            if checkpoint:
                checkpoint = run_file.append_chunk(checkpoint, parts[-1])
        run_arrays = RunArrays.concatenate(parts)
        run_file.write_run(output, run_arrays, scenario_text=scenario_text, scenario_name=scenario_name,
                  scenario_source=scenario_source, seed=plan.seed, overwrite=overwrite, extra_attrs=extra_attrs)
    except KeyboardInterrupt:
        if not checkpoint:
            raise
        raise RunInterrupted(partial, len(checkpoint.chunks), plan.n_chunks) from None
    partial.unlink(missing_ok=True)  # done (with overwrite, also a stale one of a one-chunk run)
    return run_arrays
