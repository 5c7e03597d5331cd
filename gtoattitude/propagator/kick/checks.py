"""Input checks of the perigee kick: one fast pass over the ensemble, messages naming the first offender.

Part of the kick (``gtoattitude.propagator.kick.perigee_kick``): `validate` is the public boundary of
``kick_from_coefficients`` and ``perigee_kick``; `warn_if_inaccurate` the warning for
members whose error estimate exceeds WARN_TOL |Delta z| (beta too small for the Laplace
method).
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import types

from ..._jit import Kernel
from ..._jit import (
    kernel_math as math,  # math with float64 results on the plain path (_jit)
)
from ..._validation import as_finite, choice, in_range, positive, unit_vectors
from ...constants import R_EARTH
from ...models.generic_torque import TorqueCoefficients
from .result import METHODS

WARN_TOL = 1e-2  # -, error estimate / |Delta z| above which a warning is issued
ERROR_FLOOR = 1e-12
"""rad: an error estimate below it is negligible whatever |Delta z| (a pass far above the
atmosphere, after a burn, has |Delta z| ~ 1e-300 and a ratio error / |Delta z| of 1e+200)."""
MIN_PERIGEE_ALTITUDE = 100e3  # m, below it the pass is not free-molecular (and the orbit decays)
ROTATION_TOL = 1e-9  # -, max |A A^T - I| accepted for perigee_frame


def _frame_defects(frames):
    """(max |A A^T - I|, min det A) over frames of shape (m, 3, 3): one pass, no temporaries (`frame_defects`)."""
    worst, det_min = 0.0, np.inf
    for k in range(frames.shape[0]):
        A = frames[k]
        for i in range(3):
            for j in range(3):
                dot = A[i, 0] * A[j, 0] + A[i, 1] * A[j, 1] + A[i, 2] * A[j, 2]
                worst = max(worst, abs(dot - (1.0 if i == j else 0.0)))
        # det A = (xi_p x eta_p) . zeta_p
        det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
               + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
        det_min = min(det_min, det)
    return worst, det_min


def _unit_axes(z):
    """(z / |z| of shape (m, 3), True when every |z|^2 is finite and > 1e-24): one pass (`unit_axes`)."""
    out = np.empty(z.shape)
    ok = True
    for i in range(z.shape[0]):
        norm2 = z[i, 0] * z[i, 0] + z[i, 1] * z[i, 1] + z[i, 2] * z[i, 2]
        ok = ok and 1e-24 < norm2 < np.inf  # False for NaN
        inv = 1.0 / math.sqrt(norm2)
        out[i, 0], out[i, 1], out[i, 2] = z[i, 0] * inv, z[i, 1] * inv, z[i, 2] * inv
    return out, ok


THRESHOLD = 10_000  # frames or axes (of the call, or of the job: members x passes) from which "auto" compiles the
# checks: ~40 us a frame, ~3 us an axis as plain Python (~0.4 s) against ~0.5 s of loading from numba's cache,
# ~0.6 s of compiling each
_FRAMES_SIGNATURE = types.UniTuple(types.float64, 2)(types.Array(types.float64, 3, "A", readonly=True))
_AXES_SIGNATURE = types.Tuple((types.Array(types.float64, 2, "C"), types.boolean))(
    types.Array(types.float64, 2, "A", readonly=True))
_FRAMES = Kernel(_frame_defects, threshold=THRESHOLD, signatures={None: _FRAMES_SIGNATURE})
_AXES = Kernel(_unit_axes, threshold=THRESHOLD, signatures={None: _AXES_SIGNATURE})


def frame_defects(frames):
    """(max |A A^T - I|, min det A) over frames of shape (m, 3, 3), float64 (compiled or plain: `_FRAMES`)."""
    worst, det_min = _FRAMES.pick(frames.shape[0])(frames)
    return float(worst), float(det_min)


def unit_axes(z):
    """(z / |z| of shape (m, 3), True when every |z|^2 is finite and > 1e-24) for z (m, 3) float64."""
    out, ok = _AXES.pick(z.shape[0])(z)
    return out, bool(ok)


def within(arr: np.ndarray, low: float, high: float = np.inf, *, low_inclusive: bool = False) -> bool:
    """True when every element lies in (low, high) ([low, high) if ``low_inclusive``); False for NaN."""
    if arr.ndim == 0:
        x = float(arr)
        return (low <= x if low_inclusive else low < x) and x < high
    return bool((arr >= low if low_inclusive else arr > low).all() and (arr < high).all())


def validate(coeffs, a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu, method):
    """Validated float64 arrays (spin axis normalised): one fast pass, the messages from `reject`."""
    choice("method", method, METHODS)
    if not isinstance(coeffs, TorqueCoefficients):
        raise ValueError(f"coeffs must be a TorqueCoefficients record, got {type(coeffs).__name__}")
    args = (a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu)
    try:
        a, e, frame, rho_p, H_p, z, H, mu = (np.asarray(v, dtype=float) for v in args)
    except (TypeError, ValueError):
        return reject(*args)
    # range checks with NaN and infinity failing them (comparisons with NaN are False)
    ok = (within(a, 0.0) and within(e, 0.0, 1.0, low_inclusive=True) and within(rho_p, 0.0)
          and within(H_p, 0.0) and within(H, 0.0) and within(mu, 0.0)
          and z.shape[-1:] == (3,) and frame.shape[-2:] == (3, 3))
    if ok:
        z_unit, ok = unit_axes(z.reshape(-1, 3))
        ok = ok and within(a * (1.0 - e) - R_EARTH, MIN_PERIGEE_ALTITUDE, low_inclusive=True)
    if ok:
        worst, det_min = frame_defects(frame.reshape(-1, 3, 3))
        ok = worst <= ROTATION_TOL and det_min > 0.0
    if not ok:
        return reject(*args)
    return a, e, frame, rho_p, H_p, z_unit.reshape(z.shape), H, float(mu)


def reject(a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu):
    """The checks of `validate` one by one, raising ValueError with the message of the first failure."""
    a = positive("a", a, unit="m")
    e = in_range("e", e, 0.0, 1.0, high_inclusive=False)
    rho_p = positive("rho_p", rho_p, unit="kg/m^3")
    H_p = positive("H_p", H_p, unit="m")
    H = positive("angular_momentum", angular_momentum, unit="N m s")
    mu = float(positive("mu", mu, unit="m^3/s^2"))
    z = unit_vectors("spin_axis", spin_axis)
    frame = as_finite("perigee_frame", frame)
    if frame.shape[-2:] != (3, 3):
        raise ValueError(f"perigee_frame must have shape (..., 3, 3), got shape {frame.shape}")
    worst, det_min = frame_defects(frame.reshape(-1, 3, 3))
    if not (worst <= ROTATION_TOL and det_min > 0.0):
        raise ValueError(
            f"perigee_frame must be a rotation matrix (orthonormal rows xi_p, eta_p, zeta_p, det = +1): "
            f"max |A A^T - I| = {worst:.3g} (allowed {ROTATION_TOL:g}), min det = {det_min:.6g}"
        )
    in_range("perigee altitude a (1 - e) - R_EARTH", a * (1.0 - e) - R_EARTH, MIN_PERIGEE_ALTITUDE, unit="m")
    return a, e, frame, rho_p, H_p, z, H, mu


def inaccurate(err, dz_norm):
    """Members whose error estimate (rad) exceeds both WARN_TOL |Delta z| and ERROR_FLOOR."""
    return (err > WARN_TOL * dz_norm) & (err > ERROR_FLOOR)


def share_text(ratio: float) -> str:
    """error / |Delta z| as a percentage, bounded: "more than 100 %" past 1 (not 9.76e+224 %)."""
    return f"{100.0 * ratio:.3g} %" if ratio <= 1.0 else "more than 100 %"


def warn_if_inaccurate(err, dz_norm, beta, stacklevel):
    """UserWarning when some member's error estimate exceeds WARN_TOL |Delta z| (and ERROR_FLOOR)."""
    big = inaccurate(err, dz_norm)
    if big.any():
        k = int(np.flatnonzero(big)[0])
        worst = np.max(err[big] / np.maximum(dz_norm[big], 1e-300))
        warnings.warn(
            f"beta = {beta[k]:.4g} is too small for method='asymptotic': the estimated error of "
            f"Delta z reaches {share_text(worst)} of |Delta z| for {int(big.sum())} member(s) (> "
            f"{100.0 * WARN_TOL:g} %); use method='quadrature'",
            stacklevel=stacklevel,
        )
