"""Piecewise-constant true spin axis between perigee passes, and its error against an estimate.

Between passes the axis is inertially fixed (``models/sun_sensor.py`` states the assumption);
at pass i it jumps by the kick with the true multiplier k_true f_i (FMF scale factor times
the density factor of that pass).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_finite, unit_vectors
from .kick_map import KickMap, apply_kick
from ..models.tangent_plane import log_map, tangent_basis


def kicked_axes(kicks: KickMap, spin_axis0, multipliers) -> tuple[np.ndarray, np.ndarray]:
    """True axes before and after every pass.

    Parameters
    ----------
    kicks : KickMap
    spin_axis0 : array_like, shape (3,)
        Axis before the first pass.
    multipliers : array_like, shape (P,)
        k_true f_i of each pass.

    Returns
    -------
    before, after : ndarray, shape (P, 3)
    """
    z = unit_vectors("spin_axis0", np.asarray(spin_axis0, dtype=float).reshape(3))
    mult = as_finite("multipliers", multipliers).reshape(-1)
    before = np.empty((mult.size, 3))
    after = np.empty((mult.size, 3))
    for i, m in enumerate(mult):
        before[i] = z
        z = apply_kick(kicks, i, z, m)[0]
        after[i] = z
    return before, after


def axis_at(times, pass_times, spin_axis0, after) -> np.ndarray:
    """The piecewise-constant axis at ``times`` (M,): after the last pass with t_p <= t."""
    times = np.asarray(times, dtype=float).reshape(-1)
    table = np.vstack([np.asarray(spin_axis0, dtype=float).reshape(1, 3), np.asarray(after).reshape(-1, 3)])
    return table[np.searchsorted(np.asarray(pass_times, dtype=float), times, side="right")]


def axis_error(estimate, truth) -> np.ndarray:
    """Truth minus estimate in the East/North tangent basis of the estimate, shape (..., 2), rad."""
    estimate = np.asarray(estimate, dtype=float)
    return log_map(estimate, tangent_basis(estimate), np.asarray(truth, dtype=float))
