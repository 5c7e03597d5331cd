"""Compiled per-member evaluation of Eq. (1) of ``perigee_table``: the tables' stencils contracted in one loop.

The readable numpy reference is ``perigee_table.contract_reference`` (~300 array operations
over the members, each a pass over memory: ~2.5 us per member); this loop does the same
multiply-adds member by member in the same order, so the two agree bit for bit
(tests/models/test_perigee_table.py), in ~0.3 us per member.  A ``gtoattitude._jit.Kernel``
(its own source in CPython gives the same bits, at ~0.3 ms per member); ``perigee_table``
runs the numpy reference as the plain path, which gives those bits faster.

Inputs (n members): the altitude stencil (j0 (n,) int, w_h (n, 4)), the time stencil (k0,
w_t), the index grid's stencil starts (3 x (n,) int) and weights (3 x (n, 4)), the changes
(n, 5): F10.7 - F10.7_0, F10.7a - F10.7a_0, sqrt(Ap) - sqrt(Ap_0), dphi, dlambda; the tables
T (2, altitude nodes x grid size), G (2, altitude nodes x tau nodes), S (2, 3, tau nodes),
g (2, 2, tau nodes) for q = ln rho, ln H.  Output (2, n).
"""

from __future__ import annotations

import numpy as np

from .._jit import Kernel
from .index_grid import GRID_SHAPE

_N_J, _N_K = GRID_SHAPE[1], GRID_SHAPE[2]
_GRID_SIZE = GRID_SHAPE[0] * GRID_SHAPE[1] * GRID_SHAPE[2]


def _kernel(j0, w_h, k0, w_t, i0, j0i, k0i, wi, wj, wk, changes, T, G, S, g, zero, out):
    n_tau = S.shape[2]
    for m in range(j0.shape[0]):
        for q in range(2):
            t = 0.0  # T: cubic in h times tricubic in the indices (index_grid.interpolate's order)
            for a in range(4):
                base = (j0[m] + a) * _GRID_SIZE + (i0[m] * _N_J + j0i[m]) * _N_K + k0i[m]
                v = 0.0
                for ai in range(4):
                    row = 0.0
                    for bj in range(4):
                        at = base + (ai * _N_J + bj) * _N_K
                        line = (wk[m, 0] * T[q, at] + wk[m, 1] * T[q, at + 1] + wk[m, 2] * T[q, at + 2]
                                + wk[m, 3] * T[q, at + 3])
                        row = row + wj[m, bj] * line
                    v = v + wi[m, ai] * row
                t = t + w_h[m, a] * v
            out_q = t
            for a in range(4):  # G(h, tau) - G(h, 0)
                row_g = (j0[m] + a) * n_tau
                along = 0.0
                for b in range(4):
                    along = along + w_t[m, b] * G[q, row_g + k0[m] + b]
                out_q = out_q + w_h[m, a] * (along - G[q, row_g + zero])
            for c in range(3):  # (S(tau) - S(0)) . (I - I0)
                at_tau = 0.0
                for b in range(4):
                    at_tau = at_tau + w_t[m, b] * S[q, c, k0[m] + b]
                out_q = out_q + (at_tau - S[q, c, zero]) * changes[m, c]
            for c in range(2):  # g(tau) . (dphi, dlambda)
                at_tau = 0.0
                for b in range(4):
                    at_tau = at_tau + w_t[m, b] * g[q, c, k0[m] + b]
                out_q = out_q + at_tau * changes[m, 3 + c]
            out[q, m] = out_q


THRESHOLD = 200_000
"""Members (of the call, or member-passes of the job) from which "auto" compiles: the numpy reference's
~2.2 us more per member (~0.4 s) against ~0.5 s of loading the kernel from numba's cache."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def contract(j0, w_h, k0, w_t, starts, weights, changes, T, G, S, g, *, path=None) -> np.ndarray:
    """(2, n) ln rho, ln H of Eq. (1) from the stencils and tables (module docstring); ``path`` as ``_jit``."""
    n = j0.shape[0]
    out = np.empty((2, n))
    ints = [np.ascontiguousarray(x, dtype=np.int64) for x in (j0, k0, *starts)]
    floats = [np.ascontiguousarray(x, dtype=np.float64) for x in (w_h, w_t, *weights, changes, T, G, S, g)]
    j0, k0, i0, j0i, k0i = ints
    w_h, w_t, wi, wj, wk, changes, T, G, S, g = floats
    zero = (S.shape[2] - 1) // 2
    with np.errstate(invalid="ignore", over="ignore"):
        _KERNEL(n, j0, w_h, k0, w_t, i0, j0i, k0i, wi, wj, wk, changes, T, G, S, g, zero, out, path=path)
    return out
