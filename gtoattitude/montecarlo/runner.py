"""The Monte Carlo runner: blocks -> chunks -> engine -> one checkpointed HDF5 file.

A run is a :class:`MonteCarloProblem`: an ensemble model (what one member's inputs turn into,
see :class:`EnsembleModel`), the dispersions, a seed and a :class:`~.sampling.BlockPlan`.
:func:`compute_chunk` -- a module-level function, so any engine can ship it to a worker --
draws the inputs of each block from the block's own generator and propagates the block.
:func:`run_montecarlo` sends chunks to an engine and streams the results into the partial
file of :mod:`.checkpoint`, marking blocks done chunk by chunk; :func:`run_in_memory` does
the same without a file (the one-at-a-time sensitivity runs).

Because each block depends only on ``(seed, block)``, the file -- and every statistic
computed from it -- is the same for every engine, chunk size and resume history.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import json

import numpy as np

from .. import __version__
from ..models.variability import DensityVariability
from ..store.montecarlo_file import RunFileWriter
from ..store.checkpoint import finish, fingerprint, open_checkpoint
from .dispersions import SCALAR_INPUTS, DispersionSpec
from .engines import InProcessEngine
from .sampling import ATTITUDE_OFFSET, BlockPlan, block_generator, draw_inputs

#: Per-sample outputs every ensemble model returns: name -> (trailing shape, dtype, unit, meaning).
OUTPUT_FIELDS: dict[str, tuple[tuple[int, ...], str, str, str]] = {
    "z_initial": ((3,), "float64", "-", "unit spin axis at the start, EME2000"),
    "z_final": ((3,), "float64", "-", "unit spin axis after the last pass (at the firing apogee), EME2000"),
    "attitude_change": ((), "float64", "rad", "angle between z_initial and z_final"),
    "path_length": ((), "float64", "rad", "sum of the per-pass |delta z|"),
    "status": ((), "int8", "code", "status code after the last pass (propagator/loop/state.py)"),
}

_INDEX_UNITS = {"f107": "sfu (1e-22 W m^-2 Hz^-1)", "f107a": "sfu (1e-22 W m^-2 Hz^-1)", "ap": "2 nT (ap index)"}


def input_unit(name: str) -> str:
    """The SI unit of the input column ``name`` (``dispersions.SCALAR_INPUTS``; "-" for a dimensionless factor)."""
    if name == ATTITUDE_OFFSET:
        return "rad (East, North tangent-plane offset)"
    if name in _INDEX_UNITS:
        return _INDEX_UNITS[name]
    return SCALAR_INPUTS[name].unit


class EnsembleModel(Protocol):
    """What the runner needs from a physical model of the ensemble (picklable).

    ``evaluate(inputs, *, variability, rngs, block_sizes)`` maps the arrays of
    :func:`~.sampling.draw_inputs` for n members (the concatenation of whole blocks, block
    ``j`` of length ``block_sizes[j]`` drawing any further random numbers only from
    ``rngs[j]``) to the arrays of :data:`OUTPUT_FIELDS`.  The planner also uses
    ``initial_axis`` (nominal initial spin axis, (3,)), ``with_initial_axis(axis)`` and
    ``with_revolutions(n)`` (copies with another nominal axis / pass count).
    ``propagation.ScenarioEnsembleModel`` is the implementation for scenarios.
    """

    label: str
    n_revolutions: int
    initial_axis: np.ndarray

    def nominal_inputs(self) -> dict[str, float]:
        """Nominal value of every scalar input the model supports, by SI name, in SI (m, rad)."""
        ...

    def identity(self) -> dict:
        """JSON-serialisable description of everything that determines the results."""
        ...

    def evaluate(self, inputs: Mapping[str, np.ndarray], *, variability: DensityVariability | None,
                 rngs: list[np.random.Generator], block_sizes: list[int]) -> dict[str, np.ndarray]:
        """Outputs of :data:`OUTPUT_FIELDS` for the members described by ``inputs``."""
        ...


@dataclass(frozen=True, slots=True)
class MonteCarloProblem:
    """One Monte Carlo run: model, dispersions, seed and block plan.

    Parameters
    ----------
    model : EnsembleModel
    spec : DispersionSpec
    seed : int, >= 0
    plan : BlockPlan
    """

    model: EnsembleModel
    spec: DispersionSpec
    seed: int
    plan: BlockPlan

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**63:
            raise ValueError(f"seed must be an integer in [0, 2**63 - 1] (stored as int64), got {self.seed!r}")

    @property
    def header(self) -> dict:
        """Attributes identifying the run (stored in the file, checked on resume)."""
        description = {
            "model": self.model.identity(),
            "dispersions": self.spec.as_dict(),
            "n_samples": self.plan.n_samples,
            "block_size": self.plan.block_size,
        }
        extra = getattr(self.model, "dispersions_text", "")
        dispersions_file = {"dispersions_toml": extra,
                            "dispersions_source": str(getattr(self.model, "dispersions_source", ""))} if extra else {}
        return {
            "scenario": self.model.label,
            "fingerprint": fingerprint(description),
            "seed": int(self.seed),
            "n_samples": int(self.plan.n_samples),
            "block_size": int(self.plan.block_size),
            "n_revolutions": int(self.model.n_revolutions),
            "dispersed_inputs": ",".join(self.spec.names),
            "gtoattitude_version": __version__,
            "scenario_toml": str(getattr(self.model, "scenario_text", "")),
            "dispersions_json": json.dumps(self.spec.as_dict(), sort_keys=True, default=str),
            **dispersions_file,
        }

    @property
    def columns(self) -> dict[str, tuple[tuple[int, ...], str]]:
        """Dataset path -> (trailing shape, dtype) of every per-sample column of the file."""
        cols = {f"inputs/{name}": ((), "float64") for name in self.model.nominal_inputs()}
        cols[f"inputs/{ATTITUDE_OFFSET}"] = ((2,), "float64")
        cols.update({f"outputs/{name}": (shape, dtype) for name, (shape, dtype, *_) in OUTPUT_FIELDS.items()})
        return cols

    @property
    def units(self) -> dict[str, str]:
        """Dataset path -> ``units`` attribute of every per-sample column."""
        out = {name: input_unit(name.removeprefix("inputs/")) for name in self.columns if name.startswith("inputs/")}
        out.update({f"outputs/{name}": unit for name, (_, _, unit, _) in OUTPUT_FIELDS.items()})
        return out


@dataclass(frozen=True, slots=True)
class ChunkResult:
    """The per-sample arrays of a chunk (dataset path -> array), for ``blocks``."""

    blocks: tuple[int, ...]
    arrays: dict[str, np.ndarray]


def compute_chunk(problem: MonteCarloProblem, blocks: tuple[int, ...]) -> ChunkResult:
    """Draw and propagate the members of ``blocks`` (consecutive or not) of ``problem``.

    Each block's inputs come from its own generator (``sampling.block_generator``), which is
    then handed to the model for its further draws (pass-to-pass density), so the result of
    a block does not depend on which chunk it is in.
    """
    plan, nominal = problem.plan, problem.model.nominal_inputs()
    rngs, sizes, parts = [], [], []
    for block in blocks:
        rng = block_generator(problem.seed, block)
        n = plan.block_slice(block).stop - plan.block_slice(block).start
        parts.append(draw_inputs(problem.spec, nominal, n, rng))
        rngs.append(rng)
        sizes.append(n)
    inputs = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    outputs = problem.model.evaluate(inputs, variability=problem.spec.variability, rngs=rngs, block_sizes=sizes)
    arrays = {f"inputs/{name}": value for name, value in inputs.items()}
    arrays.update({f"outputs/{name}": np.asarray(outputs[name], dtype=OUTPUT_FIELDS[name][1]) for name in OUTPUT_FIELDS})
    return ChunkResult(tuple(blocks), arrays)


def _write_chunk(writer, plan: BlockPlan, result: ChunkResult) -> None:
    offset = 0
    for block in result.blocks:
        rows = plan.block_slice(block)
        n = rows.stop - rows.start
        writer.write(rows.start, {name: value[offset : offset + n] for name, value in result.arrays.items()})
        offset += n
    writer.mark_done(result.blocks)
    writer.flush()


def run_montecarlo(problem: MonteCarloProblem, output, *, engine=None, resume: bool = False,
                   overwrite: bool = False, progress: Callable[[int], object] | None = None) -> Path:
    """Run ``problem`` and write every sample into the HDF5 file ``output``.

    Parameters
    ----------
    problem : MonteCarloProblem
    output : path-like
        Final file; it appears (atomically) only when the run is complete.
    engine : InProcessEngine, ProcessEngine or DaskEngine, optional
        Where chunks are computed (default: in-process).  The caller closes it.
    resume : bool
        Continue the interrupted run that left ``<output>.partial``.
    overwrite : bool
        Replace an existing output or partial file.
    progress : callable, optional
        Called with the number of samples finished after each chunk (``tqdm.update``);
        an exception raised by it stops the run with the chunks so far checkpointed.

    Returns
    -------
    Path
        ``output``.

    Raises
    ------
    FileExistsError, FileNotFoundError, ValueError
        See :func:`.checkpoint.open_checkpoint`.
    """
    engine = InProcessEngine() if engine is None else engine
    plan = problem.plan
    checkpoint = open_checkpoint(output, header=problem.header, columns=problem.columns, n_samples=plan.n_samples,
                                 block_size=plan.block_size, resume=resume, overwrite=overwrite, units=problem.units)
    if progress is not None and resume:
        progress(int(sum(_block_len(plan, b) for b in np.flatnonzero(checkpoint.blocks_done))))
    with RunFileWriter(checkpoint.path) as writer:
        for result in engine.imap_unordered(compute_chunk, problem, plan.chunks(checkpoint.todo)):
            _write_chunk(writer, plan, result)
            if progress is not None:
                progress(sum(_block_len(plan, b) for b in result.blocks))
    return finish(checkpoint, output)


def _block_len(plan: BlockPlan, block: int) -> int:
    rows = plan.block_slice(int(block))
    return rows.stop - rows.start


def run_in_memory(problem: MonteCarloProblem, *, engine=None, progress: Callable[[int], object] | None = None
                  ) -> dict[str, np.ndarray]:
    """Run ``problem`` without a file; the per-sample arrays (dataset path -> array) in sample order.

    ``progress``, if given, is called with the number of samples finished after each chunk.
    """
    engine = InProcessEngine() if engine is None else engine
    plan = problem.plan
    out = {name: np.empty((plan.n_samples, *shape), dtype=dtype) for name, (shape, dtype) in problem.columns.items()}
    for result in engine.imap_unordered(compute_chunk, problem, plan.chunks(range(plan.n_blocks))):
        offset = 0
        for block in result.blocks:
            rows = plan.block_slice(block)
            n = rows.stop - rows.start
            for name, value in result.arrays.items():
                out[name][rows] = value[offset : offset + n]
            offset += n
        if progress is not None:
            progress(sum(_block_len(plan, b) for b in result.blocks))
    return out
