"""A fixed grid over NRLMSIS's three indices and tricubic interpolation on it.

The per-member space weather of a dispersed ensemble (F10.7, F10.7a, Ap of each member)
makes every NRLMSIS point a full MSIS evaluation.  Where many members share one point (one
shared orbit, or the reference perigee of ``density_sampling = "reference"``), the
atmosphere evaluates MSIS at the nodes of this grid around the members' indices and
interpolates ln rho and ln H per member (``NRLMSISAtmosphere``, ``member_indices = "table"``);
``perigee_table`` stacks such grids over altitude for members with their own perigees.

Grid (fixed, the same for every run, so a member's value depends only on its own indices
and the point, never on which other members share the call):

* F10.7 and F10.7a: nodes every ``F107_STEP`` = 20 sfu over [60, 400] sfu (18 nodes);
* Ap: nodes uniform in u = sqrt(Ap), step 1, over [0, 400] (Ap = 0, 1, 4, 9, ..., 400;
  21 nodes), because MSIS's geomagnetic term bends most at small Ap.

Interpolation: along each axis the cubic Lagrange polynomial through the 4 nodes around the
value (cells at the grid's ends use the 4 end nodes), in the tensor product over the three
axes (64 nodes per member), contracted axis by axis in a fixed order (elementwise numpy, so
a member's result does not depend on the array it is computed in).  The interpolation
error against direct MSIS calls is measured in tests/models/test_index_grid.py (NRLMSIS 2.1,
150-600 km, F10.7 and F10.7a 60-350 sfu with |F10.7 - F10.7a| <= 100 sfu, Ap 0-100: at most
0.17 % in rho and 0.1 % in H; one index at a time, at most 0.05 % in both).
"""

from __future__ import annotations

import numpy as np

#: Node spacing of the F10.7 and F10.7a axes, sfu.
F107_STEP = 20.0
#: F10.7 / F10.7a nodes, sfu.
F107_NODES = np.arange(60.0, 400.0 + F107_STEP / 2, F107_STEP)
#: Ap nodes: u = sqrt(Ap) = 0, 1, ..., 20.
AP_NODES = np.arange(21.0) ** 2
#: Node counts of the three axes (F10.7, F10.7a, Ap).
GRID_SHAPE = (F107_NODES.size, F107_NODES.size, AP_NODES.size)

_STENCIL = np.arange(4)


def cubic_stencil(u: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """First stencil node j0 (int, shape of u) and the 4 cubic Lagrange weights (..., 4) at u.

    ``u`` is the coordinate in units of the node step from node 0 (in [0, n - 1]) of an axis of
    ``n`` >= 4 uniform nodes; the stencil is the 4 nodes around u (the 4 end nodes at the ends).
    """
    cell = np.clip(np.floor(u), 0, n - 2)
    j0 = np.clip(cell - 1, 0, n - 4)
    s = u - j0  # in [0, 3]
    s1, s2, s3 = s - 1.0, s - 2.0, s - 3.0
    weights = np.stack([-(s1 * s2 * s3) / 6.0, s * s2 * s3 / 2.0, -(s * s1 * s3) / 2.0, s * s1 * s2 / 6.0], axis=-1)
    return j0.astype(np.int64), weights


def grid_coordinates(f107, f107a, ap) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Stencil starts (3 int arrays) and weights (3 arrays (..., 4)) of index values on the grid.

    Values must lie on the grid ([60, 400] sfu, [0, 400]); ``NRLMSISAtmosphere`` checks them.
    """
    coords = ((np.asarray(f107) - F107_NODES[0]) / F107_STEP, (np.asarray(f107a) - F107_NODES[0]) / F107_STEP,
              np.sqrt(np.asarray(ap)))
    starts, weights = zip(*(cubic_stencil(u, n) for u, n in zip(coords, GRID_SHAPE)))
    return starts, weights


def stencil_nodes(starts) -> np.ndarray:
    """Flat node ids (into ``GRID_SHAPE``) of every node some stencil needs, sorted, unique."""
    used = np.zeros(int(np.prod(GRID_SHAPE)), dtype=bool)  # marks instead of a sort: O(members)
    used[np.ravel_multi_index(starts, GRID_SHAPE).ravel()] = True
    corners = np.unravel_index(np.flatnonzero(used), GRID_SHAPE)
    offsets = np.stack(np.meshgrid(_STENCIL, _STENCIL, _STENCIL, indexing="ij"), axis=-1).reshape(-1, 3)
    used[np.ravel_multi_index([c[:, None] + offsets[None, :, axis] for axis, c in enumerate(corners)],
                              GRID_SHAPE).ravel()] = True
    return np.flatnonzero(used)


def node_values(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F10.7, F10.7a (sfu) and Ap of flat node ids."""
    i, j, k = np.unravel_index(nodes, GRID_SHAPE)
    return F107_NODES[i], F107_NODES[j], AP_NODES[k]


def interpolate(table: np.ndarray, starts, weights, offset=0) -> np.ndarray:
    """Tricubic value of ``table`` (flat over ``GRID_SHAPE``, defined at the stencils' nodes).

    ``starts``, ``weights``: from :func:`grid_coordinates` for values of shape S; returns S.
    ``offset`` (int or int array of shape S): where the grid starts in ``table``, for a stack
    of grids flattened into one (grid j of the stack: j times the grid's size).
    Contracted Ap first, then F10.7a, then F10.7, each sum in node order.
    """
    (i0, j0, k0), (wi, wj, wk) = starts, weights
    n_j, n_k = GRID_SHAPE[1], GRID_SHAPE[2]
    base = (i0 * n_j + j0) * n_k + k0 + offset
    wi, wj, wk = (np.moveaxis(w, -1, 0).copy() for w in (wi, wj, wk))  # (4, *S), each row contiguous
    out = 0.0
    for a in range(4):
        row = 0.0
        for b in range(4):
            at = base + (a * n_j + b) * n_k
            line = wk[0] * table[at] + wk[1] * table[at + 1] + wk[2] * table[at + 2] + wk[3] * table[at + 3]
            row = row + wj[b] * line
        out = out + wi[a] * row
    return out
