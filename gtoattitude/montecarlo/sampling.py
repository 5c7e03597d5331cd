"""Reproducible sampling in fixed-size blocks, independent of chunking and workers.

The samples of a run are cut into blocks of ``block_size`` members (the last one may be
shorter).  Block ``b`` owns its own generator, spawned from one ``SeedSequence(seed)`` by
the spawn key ``(b,)``, and everything random about its members -- the dispersed inputs and
the propagator's pass-to-pass density draws -- comes from that generator in a fixed order.
A chunk is a whole number of blocks, so how blocks are grouped into chunks, and which
worker runs a chunk, cannot change a single number (STYLE.md section 6).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validation import in_range
from ..models.tangent_plane import exp_map, log_map, tangent_basis
from .dispersions import DispersionSpec

#: Default number of samples per block (members sharing one spawned generator).
DEFAULT_BLOCK_SIZE = 4096

#: Name of the sampled initial-attitude offsets, (n, 2) rad, in the block's input arrays.
ATTITUDE_OFFSET = "initial_attitude_offset"


@dataclass(frozen=True, slots=True)
class BlockPlan:
    """How ``n_samples`` samples are cut into blocks and grouped into chunks.

    Parameters
    ----------
    n_samples : int, >= 1
    block_size : int, >= 1
    blocks_per_chunk : int, >= 1
    """

    n_samples: int
    block_size: int = DEFAULT_BLOCK_SIZE
    blocks_per_chunk: int = 16

    def __post_init__(self):
        for name in ("n_samples", "block_size", "blocks_per_chunk"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"{name} must be an integer, got {value!r}")
            in_range(name, value, 1, np.inf)

    @classmethod
    def from_chunk_size(cls, n_samples: int, chunk_size: int, block_size: int = DEFAULT_BLOCK_SIZE) -> BlockPlan:
        """Plan whose chunks hold ``chunk_size`` samples, rounded up to whole blocks."""
        in_range("chunk_size", chunk_size, 1, np.inf)
        return cls(n_samples=n_samples, block_size=block_size, blocks_per_chunk=-(-int(chunk_size) // block_size))

    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return -(-self.n_samples // self.block_size)

    def block_slice(self, block: int) -> slice:
        """Sample indices of ``block``."""
        start = block * self.block_size
        return slice(start, min(start + self.block_size, self.n_samples))

    def chunks(self, blocks) -> list[tuple[int, ...]]:
        """Group ``blocks`` (ascending block indices) into chunks of ``blocks_per_chunk``."""
        blocks = list(blocks)
        return [tuple(blocks[i : i + self.blocks_per_chunk]) for i in range(0, len(blocks), self.blocks_per_chunk)]


def block_generator(seed: int, block: int) -> np.random.Generator:
    """Generator of block ``block``: PCG64 seeded by ``SeedSequence(seed, spawn_key=(block,))``.

    This is the ``block``-th child of ``SeedSequence(seed).spawn(...)``, so the stream of a
    block depends only on ``(seed, block)``.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(block,))))


def draw_inputs(spec: DispersionSpec, nominal: Mapping[str, float], n: int, rng: np.random.Generator) -> dict:
    """Dispersed inputs of ``n`` members, drawn from ``rng`` in the fixed order of ``spec``.

    Parameters
    ----------
    spec : DispersionSpec
    nominal : mapping of str to float
        Nominal value of every scalar input the model supports.
    n : int
        Number of members.
    rng : numpy.random.Generator

    Returns
    -------
    dict of str to ndarray
        One (n,) array per scalar input of ``nominal`` (dispersed or constant at nominal)
        and ``ATTITUDE_OFFSET`` (n, 2), rad (zeros without an attitude error).
    """
    inputs = {name: np.full(n, float(value)) for name, value in nominal.items()}
    for name, dist in spec.scalars:
        inputs[name] = dist.sample(n, rng)
    inputs[ATTITUDE_OFFSET] = spec.attitude.sample(n, rng) if spec.attitude is not None else np.zeros((n, 2))
    return inputs


def input_columns(nominal: Mapping[str, float]) -> tuple[str, ...]:
    """Names of the input arrays ``draw_inputs`` returns, in order."""
    return tuple(nominal) + (ATTITUDE_OFFSET,)



def apply_attitude_offset(axis, offsets) -> np.ndarray:
    """Initial spin axes from tangent-plane offsets about the nominal ``axis``.

    Parameters
    ----------
    axis : array_like, shape (3,), unit vector
        Nominal initial spin axis.
    offsets : array_like, shape (n, 2), rad
        (East, North) offsets in the tangent plane at ``axis`` (``models.tangent_plane``
        basis), mapped to the sphere by the exponential map.

    Returns
    -------
    ndarray, shape (n, 3), unit vectors
    """
    axis = np.asarray(axis, dtype=float)
    return exp_map(axis, tangent_basis(axis), np.asarray(offsets, dtype=float))


def attitude_offset_of(axis, z) -> np.ndarray:
    """Tangent-plane offsets (n, 2), rad, of unit vectors ``z`` about ``axis`` (inverse of the above)."""
    axis = np.asarray(axis, dtype=float)
    return log_map(axis, tangent_basis(axis), np.asarray(z, dtype=float))
