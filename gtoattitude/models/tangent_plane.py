"""Tangent-plane charts of the unit sphere: the filters' spin-axis error state.

The spin axis z is a unit vector (2 degrees of freedom).  The filters do not carry it as
(alpha, delta) — the right ascension is undefined at delta = +-90 deg and d(alpha) blows up as
1/cos(delta) near the poles — but as a 2-vector ``d`` in the tangent plane of a *reference*
unit vector z_ref, mapped to the sphere by the exponential map

    z(d) = cos|v| z_ref + sin|v| v/|v|,      v = B d = d_1 e_1 + d_2 e_2,

where B = [e_1 e_2] (3 x 2) is an orthonormal basis of the tangent plane at z_ref.  After each
filter step the reference is moved to the new estimate and ``d`` reset to zero
("re-centering"), so ``d`` stays small and the chart is never used near its own singularity
(|d| = pi, the antipode).  The covariance is carried over to the new chart by the Jacobian
of the chart change, :func:`chart_change`.

Basis convention (:func:`tangent_basis`): e_1 = East, e_2 = North (e_1 = Z x z / |Z x z|,
e_2 = z x e_1) when |z_3| < ``POLE_SWITCH``; near the celestial poles the helper axis Z is
replaced by X.  The switch is only a choice of coordinates: the chart-change Jacobian maps
the covariance exactly across it.

Symbols: z unit vector (3,), B tangent basis (3, 2), d tangent coordinates (2,) rad.
"""

from __future__ import annotations

import math

import numpy as np

from .vectors import cross

POLE_SWITCH = 0.98
"""|z_3| above which the tangent basis is built from the X axis instead of the pole Z."""


def tangent_basis(z) -> np.ndarray:
    """Orthonormal tangent basis B = [e_1 e_2] at unit vectors ``z``.

    Parameters
    ----------
    z : array_like, shape (..., 3), unit vectors

    Returns
    -------
    ndarray, shape (..., 3, 2)
        Columns e_1 (East), e_2 (North), both orthogonal to z, with e_1 x e_2 = z.

    Examples
    --------
    One basis per axis of a stack; at RA = 0, Dec = 0 East is +y and North is +z:

    >>> B = tangent_basis([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    >>> B.shape
    (2, 3, 2)
    >>> print(B[0].T)
    [[0. 1. 0.]
     [0. 0. 1.]]
    """
    z = np.asarray(z, dtype=float)
    if z.shape == (3,):
        return _tangent_basis_one(z)
    helper = np.where((np.abs(z[..., 2]) < POLE_SWITCH)[..., None], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    e1 = cross(helper, z)
    e1 /= np.sqrt(np.sum(e1 * e1, axis=-1, keepdims=True))
    e2 = cross(z, e1)
    return np.stack([e1, e2], axis=-1)


def _tangent_basis_one(z: np.ndarray) -> np.ndarray:
    """:func:`tangent_basis` of one unit vector (3,) in scalar arithmetic (the filters' per-step path;
    the stacked numpy version costs ~80 us per call on one vector)."""
    z0, z1, z2 = float(z[0]), float(z[1]), float(z[2])
    if abs(z2) < POLE_SWITCH:  # helper Z: e_1 = Z x z
        a0, a1, a2 = -z1, z0, 0.0
    else:  # helper X: e_1 = X x z
        a0, a1, a2 = 0.0, -z2, z1
    norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / norm, a1 / norm, a2 / norm
    return np.array([[a0, z1 * a2 - z2 * a1], [a1, z2 * a0 - z0 * a2], [a2, z0 * a1 - z1 * a0]])


def exp_map(z_ref, basis, d) -> np.ndarray:
    """Point on the sphere with tangent coordinates ``d`` in the chart (z_ref, basis).

    Parameters
    ----------
    z_ref : array_like, shape (..., 3), unit vectors
    basis : array_like, shape (..., 3, 2)
    d : array_like, shape (..., 2), rad

    Returns
    -------
    ndarray, shape (..., 3), unit vectors
        cos|d| z_ref + sin|d| (B d)/|d|; equals z_ref at d = 0.
    """
    d = np.asarray(d, dtype=float)
    if d.shape == (2,) and np.shape(z_ref) == (3,) and np.shape(basis) == (3, 2):  # one point (filters' path)
        return _exp_map_one(z_ref, basis, d)
    if d.ndim == 1 and not d.any():
        return np.array(z_ref, dtype=float)  # at d = 0: z_ref
    v = np.einsum("...ij,...j->...i", basis, d)
    r = np.linalg.norm(v, axis=-1, keepdims=True)
    # sin(r)/r = sinc(r/pi), regular at r = 0
    return np.cos(r) * np.asarray(z_ref, dtype=float) + np.sinc(r / np.pi) * v


def _exp_map_one(z_ref, basis, d: np.ndarray) -> np.ndarray:
    """:func:`exp_map` of one point d (2,) in scalar arithmetic: cos r z_ref + (sin r / r) B d, r = |B d|."""
    d0, d1 = d.tolist()
    if d0 == 0.0 and d1 == 0.0:
        return np.array(z_ref, dtype=float)  # at d = 0: z_ref (the filters' usual point)
    (b00, b01), (b10, b11), (b20, b21) = np.asarray(basis, dtype=float).tolist()
    v0, v1, v2 = b00 * d0 + b01 * d1, b10 * d0 + b11 * d1, b20 * d0 + b21 * d1
    r = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if r == 0.0:  # d underflows in B d
        return np.array(z_ref, dtype=float)
    z0, z1, z2 = np.asarray(z_ref, dtype=float).tolist()
    c, s = math.cos(r), math.sin(r) / r
    return np.array([c * z0 + s * v0, c * z1 + s * v1, c * z2 + s * v2])


def log_map(z_ref, basis, w) -> np.ndarray:
    """Tangent coordinates of unit vectors ``w`` in the chart (z_ref, basis); inverse of exp_map.

    Returns
    -------
    ndarray, shape (..., 2), rad
        d with |d| = angle between z_ref and w, in [0, pi).  Undefined at the antipode.

    Examples
    --------
    Three axes 0.1 rad East, 0.2 rad North and 0 rad from z_ref = x, in one call:

    >>> z = np.array([1.0, 0.0, 0.0])
    >>> B = tangent_basis(z)
    >>> d = np.array([[0.1, 0.0], [0.0, 0.2], [0.0, 0.0]])
    >>> print(np.round(log_map(z, B, exp_map(z, B, d)), 12))
    [[0.1 0. ]
     [0.  0.2]
     [0.  0. ]]
    """
    z_ref = np.asarray(z_ref, dtype=float)
    w = np.asarray(w, dtype=float)
    c = np.sum(w * z_ref, axis=-1, keepdims=True)
    u = w - c * z_ref
    s = np.linalg.norm(u, axis=-1, keepdims=True)
    r = np.arctan2(s, c)
    factor = np.where(s > 1e-300, r / np.where(s > 1e-300, s, 1.0), 1.0)
    return np.einsum("...ji,...j->...i", basis, factor * u)


def exp_map_jacobian(z_ref, basis, d) -> np.ndarray:
    """Derivative of :func:`exp_map` with respect to ``d``, shape (..., 3, 2).

    Notes
    -----
    With v = B d, r = |v|, v^ = v/r:
    dz/dv = -sin r z_ref v^T + (sin r / r)(I - v^ v^T) + cos r v^ v^T, and dz/dd = (dz/dv) B.
    At d = 0 this is B.
    """
    z_ref = np.asarray(z_ref, dtype=float)
    d = np.asarray(d, dtype=float)
    if d.shape == (2,) and z_ref.shape == (3,) and np.shape(basis) == (3, 2):  # one point (filters' path)
        return _exp_map_jacobian_one(z_ref, np.asarray(basis, dtype=float), d)
    if d.ndim == 1 and not d.any():
        return np.array(basis, dtype=float)  # at d = 0: B
    v = np.einsum("...ij,...j->...i", basis, d)
    r = np.linalg.norm(v, axis=-1)
    safe = np.where(r > 0.0, r, 1.0)
    vh = np.where((r > 0.0)[..., None], v / safe[..., None], 0.0)
    outer = vh[..., :, None] * vh[..., None, :]
    eye = np.eye(3)
    sinc = np.sinc(r / np.pi)[..., None, None]
    dz_dv = (-np.sin(r)[..., None, None] * z_ref[..., :, None] * vh[..., None, :]
             + sinc * (eye - outer) + np.cos(r)[..., None, None] * outer)
    return dz_dv @ basis


def _exp_map_jacobian_one(z_ref: np.ndarray, basis: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`exp_map_jacobian` at one d (2,), rearranged for a single point:
    dz/dd = (sin r / r) B + [(cos r - sin r / r) v^ - sin r z_ref] (v^^T B), v^ = v / r, in scalar arithmetic
    (numpy costs ~1 us per operation on these 3-vectors; the vectorised form above is the reference)."""
    d0, d1 = d.tolist()
    if d0 == 0.0 and d1 == 0.0:
        return np.array(basis, dtype=float)  # at d = 0: B (the filters' usual linearisation point)
    (b00, b01), (b10, b11), (b20, b21) = basis.tolist()
    v0, v1, v2 = b00 * d0 + b01 * d1, b10 * d0 + b11 * d1, b20 * d0 + b21 * d1
    r = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if r == 0.0:
        return basis.copy()
    v0, v1, v2 = v0 / r, v1 / r, v2 / r
    sin_r, cos_r = math.sin(r), math.cos(r)
    sinc, c = sin_r / r, cos_r - sin_r / r
    z0, z1, z2 = z_ref.tolist()
    w0, w1, w2 = c * v0 - sin_r * z0, c * v1 - sin_r * z1, c * v2 - sin_r * z2
    p0, p1 = v0 * b00 + v1 * b10 + v2 * b20, v0 * b01 + v1 * b11 + v2 * b21  # v^T B
    return np.array([[sinc * b00 + w0 * p0, sinc * b01 + w0 * p1],
                     [sinc * b10 + w1 * p0, sinc * b11 + w1 * p1],
                     [sinc * b20 + w2 * p0, sinc * b21 + w2 * p1]])


def log_map_jacobian(z_ref, basis, w) -> np.ndarray:
    """Derivative of :func:`log_map` with respect to the point ``w`` (tangent moves), (..., 2, 3).

    Notes
    -----
    With c = w.z_ref, u = w - c z_ref, s = |u|, u^ = u/s, r = atan2(s, c):
    dd/dw = B^T [ (r/s)(I - z_ref z_ref^T - u^ u^T) + c u^ u^T - s u^ z_ref^T ],
    valid for perturbations dw orthogonal to w.  At w = z_ref it is B^T.
    """
    z_ref = np.asarray(z_ref, dtype=float)
    w = np.asarray(w, dtype=float)
    c = np.sum(w * z_ref, axis=-1)
    u = w - c[..., None] * z_ref
    s = np.linalg.norm(u, axis=-1)
    r = np.arctan2(s, c)
    big = s > 1e-300
    safe = np.where(big, s, 1.0)
    uh = np.where(big[..., None], u / safe[..., None], 0.0)
    ratio = np.where(big, r / safe, 1.0)[..., None, None]
    outer_u = uh[..., :, None] * uh[..., None, :]
    proj = np.eye(3) - z_ref[..., :, None] * z_ref[..., None, :]
    inner = (ratio * (proj - outer_u) + c[..., None, None] * outer_u
             - s[..., None, None] * uh[..., :, None] * z_ref[..., None, :])
    return np.swapaxes(basis, -1, -2) @ inner


def chart_change(z_from, basis_from, d, z_to, basis_to) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates and Jacobian of a tangent point moved from one chart to another.

    Parameters
    ----------
    z_from, basis_from : chart in which the point has coordinates ``d`` (..., 2)
    z_to, basis_to : target chart

    Returns
    -------
    d_to : ndarray, shape (..., 2)
        log_{z_to}(exp_{z_from}(d)).
    jacobian : ndarray, shape (..., 2, 2)
        d(d_to)/d(d); a covariance P in the old chart becomes J P J^T.
    """
    w = exp_map(z_from, basis_from, d)
    d_to = log_map(z_to, basis_to, w)
    jac = log_map_jacobian(z_to, basis_to, w) @ exp_map_jacobian(z_from, basis_from, d)
    return d_to, jac


def recenter(z_ref, basis, d) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Move the chart to the point ``d``: new reference, its basis and the reset Jacobian.

    Returns
    -------
    z_new : ndarray, shape (..., 3)
        exp_{z_ref}(d); the tangent coordinates of the estimate become 0 there.
    basis_new : ndarray, shape (..., 3, 2)
        :func:`tangent_basis` at z_new.
    jacobian : ndarray, shape (..., 2, 2)
        B_new^T (dz/dd), mapping covariances of the old chart at d to the new chart at 0.
    """
    z_new = exp_map(z_ref, basis, d)
    basis_new = tangent_basis(z_new)
    jac = np.swapaxes(basis_new, -1, -2) @ exp_map_jacobian(z_ref, basis, d)
    return z_new, basis_new, jac
