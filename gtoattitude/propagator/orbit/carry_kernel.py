"""Compiled carry of osculating states to their nearest perigee: ``j2.carry_to_perigee_arrays``' RK4 as one loop.

The readable numpy reference, ``j2.carry_to_perigee_arrays``, steps every member at once:
~40 numpy calls per RK4 step, 200 steps, ~27 ms for a single state (a campaign's burn
converts one post-burn state at a time).  This loop makes the same steps member by member on
float64 scalars (point mass + J2 about the member's pole of date, classical RK4 in the
Sundman variable, the energy integral restored by the speed at the end): the two agree to
rounding (tests/propagator/test_j2.py), not bit for bit (numpy's powers of r round differently
from the products here).  A ``gtoattitude._jit.Kernel``: plain and compiled give the same bits.
Positions m, velocities m/s, EME2000; times s.
"""

from __future__ import annotations

import numpy as np

from ..._jit import Kernel, helper
from ..._jit import kernel_math as math


@helper
def _rhs(x, y, z, vx, vy, vz, px, py, pz, mu, k, n_a):
    """d/ds of (r, v, t): w v, w acc, w with w = |r| / (n a) (``carry_to_perigee_arrays``' rhs)."""
    rn = math.sqrt(x * x + y * y + z * z)
    sl = (x * px + y * py + z * pz) / rn
    rn3 = rn * rn * rn
    c = k / (rn3 * rn)
    f = (5.0 * sl * sl - 1.0) / rn
    ax = -mu * x / rn3 + c * (f * x - 2.0 * sl * px)
    ay = -mu * y / rn3 + c * (f * y - 2.0 * sl * py)
    az = -mu * z / rn3 + c * (f * z - 2.0 * sl * pz)
    w = rn / n_a
    return w * vx, w * vy, w * vz, w * ax, w * ay, w * az, w


@helper
def _energy(x, y, z, vx, vy, vz, px, py, pz, mu, j2_r2):
    """v^2/2 - mu/r - R, R/mu = -J2 R_E^2 / r^3 P2(sin phi): constant under J2 about a fixed pole."""
    rn = math.sqrt(x * x + y * y + z * z)
    sl = (x * px + y * py + z * pz) / rn
    return 0.5 * (vx * vx + vy * vy + vz * vz) - mu / rn - mu * (-j2_r2 / (rn * rn * rn) * (1.5 * sl * sl - 0.5))


def _kernel(r, v, h, n_a, pole, mu, k, j2_r2, steps, out_r, out_v, out_t):
    """Per member m: r, v after ``steps`` RK4 steps of h[m] in s, the time out_t[m] they took."""
    for m in range(r.shape[0]):
        x, y, z, vx, vy, vz, t = r[m, 0], r[m, 1], r[m, 2], v[m, 0], v[m, 1], v[m, 2], 0.0
        px, py, pz, hm, na = pole[m, 0], pole[m, 1], pole[m, 2], h[m], n_a[m]
        e0 = _energy(x, y, z, vx, vy, vz, px, py, pz, mu, j2_r2)
        for _ in range(steps):
            a1 = _rhs(x, y, z, vx, vy, vz, px, py, pz, mu, k, na)
            b = 0.5 * hm
            a2 = _rhs(x + b * a1[0], y + b * a1[1], z + b * a1[2], vx + b * a1[3], vy + b * a1[4], vz + b * a1[5],
                      px, py, pz, mu, k, na)
            a3 = _rhs(x + b * a2[0], y + b * a2[1], z + b * a2[2], vx + b * a2[3], vy + b * a2[4], vz + b * a2[5],
                      px, py, pz, mu, k, na)
            a4 = _rhs(x + hm * a3[0], y + hm * a3[1], z + hm * a3[2], vx + hm * a3[3], vy + hm * a3[4],
                      vz + hm * a3[5], px, py, pz, mu, k, na)
            g = hm / 6.0
            x = x + g * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
            y = y + g * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
            z = z + g * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
            vx = vx + g * (a1[3] + 2.0 * a2[3] + 2.0 * a3[3] + a4[3])
            vy = vy + g * (a1[4] + 2.0 * a2[4] + 2.0 * a3[4] + a4[4])
            vz = vz + g * (a1[5] + 2.0 * a2[5] + 2.0 * a3[5] + a4[5])
            t = t + g * (a1[6] + 2.0 * a2[6] + 2.0 * a3[6] + a4[6])
        # RK4's energy error restored by the speed (``carry_to_perigee_arrays``)
        s = math.sqrt(1.0 + (e0 - _energy(x, y, z, vx, vy, vz, px, py, pz, mu, j2_r2))
                      / (0.5 * (vx * vx + vy * vy + vz * vz)))
        out_r[m, 0], out_r[m, 1], out_r[m, 2] = x, y, z
        out_v[m, 0], out_v[m, 1], out_v[m, 2] = vx * s, vy * s, vz * s
        out_t[m] = t


THRESHOLD = 20_000
"""Member-steps (of the call, or member-passes of the job) from which "auto" compiles: ~21 us a step as plain
Python (~0.4 s; one state's 200 steps 4.2 ms, compiled 0.9 ms with its set-up) against ~0.5 s of loading
the kernel from numba's cache."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def carry_steps(r, v, h, n_a, pole, *, mu: float, k: float, j2_r2: float, steps: int, path=None):
    """(r (N, 3), v (N, 3), t (N,)) after ``steps`` RK4 steps of h (N,) in the Sundman variable (module docstring).

    ``n_a`` (N,): n a of each member's osculating ellipse; ``pole`` (N, 3): its pole of date;
    ``k`` = 1.5 J2 mu R_E^2, ``j2_r2`` = J2 R_E^2.  Inputs trusted (``j2.osculating_to_mean``'s).
    """
    r, v, pole = (np.ascontiguousarray(np.reshape(x, (-1, 3)), dtype=float) for x in (r, v, pole))
    h, n_a = (np.ascontiguousarray(np.reshape(x, -1), dtype=float) for x in (h, n_a))
    out_r, out_v, out_t = np.empty_like(r), np.empty_like(v), np.empty(r.shape[0])
    _KERNEL(r.shape[0] * steps, r, v, h, n_a, pole, float(mu), float(k), float(j2_r2), int(steps), out_r, out_v,
            out_t, path=path)
    return out_r, out_v, out_t
