"""Compiled equivalent Keplerian pass of a co-rotating atmosphere: ``co_rotation.flow_pass`` member by member.

``_flow_pass_of`` is the array path ``co_rotation._flow_pass_arrays`` (the readable reference) on
float64 scalars, with its operations in its order: IEEE + - * / and the correctly rounded square
root, powers as products, sums over the three axes left to right as numpy's reductions of
length 3 -- so the same numbers bit for bit (tests/propagator/test_co_rotation.py).  It serves
one member (``co_rotation.flow_pass``, in CPython on Python floats) and, in the loop of a
``gtoattitude._jit.Kernel`` (plain or compiled, the same bits), an ensemble.  It takes Python's
``math``, not ``_jit.kernel_math``: for a valid pass no divisor is zero and no square root
negative (a pass with e' outside (0, 1), which the caller refuses, skips the beta' iteration),
and on Python floats the one-member call costs a third of what float64 scalars would.
Inputs: a (m), e, the perigee frame's rows xi_p and eta_p, H_p (m), the air's angular
velocity Omega (rad/s, inertial), mu (m^3/s^2).
"""

from __future__ import annotations

import numpy as np

import math

from ..._jit import Kernel, helper

_TWO_PI = 2.0 * np.pi


@helper
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@helper
def _flow_pass_of(a, e, x0, x1, x2, y0, y1, y2, w0, w1, w2, H_p, mu, iterations):
    """(a', e', xi' (3), eta' (3), zeta' (3), H_p', V^2 / v_p^2) of one member (``co_rotation`` docstring)."""
    r_p = a * (1.0 - e)
    v_p = math.sqrt(mu / a * (1.0 + e) / (1.0 - e))
    # relative flow at perigee: u_p = v_p eta_p - Omega x r_p
    c0, c1, c2 = _cross(w0, w1, w2, r_p * x0, r_p * x1, r_p * x2)
    u0, u1, u2 = v_p * y0 - c0, v_p * y1 - c1, v_p * y2 - c2
    V = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    n0, n1, n2 = u0 / V, u1 / V, u2 / V
    # du/dt = g - Omega x v; its part across eta' is V varpi (-xi')
    g = -(mu / (r_p * r_p))
    c0, c1, c2 = _cross(w0, w1, w2, v_p * y0, v_p * y1, v_p * y2)
    d0, d1, d2 = g * x0 - c0, g * x1 - c1, g * x2 - c2
    along = d0 * n0 + d1 * n1 + d2 * n2
    s0, s1, s2 = d0 - along * n0, d1 - along * n1, d2 - along * n2
    turn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    p0, p1, p2 = -s0 / turn, -s1 / turn, -s2 / turn
    z0, z1, z2 = _cross(p0, p1, p2, n0, n1, n2)
    varpi = turn / V
    r_p_new = math.sqrt(mu / (varpi * V))
    e_new = V * V * r_p_new / mu - 1.0
    a_new = r_p_new / (1.0 - e_new)
    ratio = V / v_p
    frame = p0, p1, p2, n0, n1, n2, z0, z1, z2
    if not (e_new > 0.0 and e_new < 1.0):  # not an ellipse: refused by the caller
        return a_new, e_new, *frame, math.nan, ratio * ratio
    # beta' matching int rho |u|^2 dt to O(1/beta) (``co_rotation._matched_beta``)
    beta = a * e / H_p
    w2s = w0 * w0 + w1 * w1 + w2 * w2
    norm = math.sqrt(w2s if w2s > 0.0 else 1.0)
    k0, k1, k2 = w0 / norm, w1 / norm, w2 / norm
    k_xi, k_eta = k0 * x0 + k1 * x1 + k2 * x2, k0 * y0 + k1 * y1 + k2 * y2
    s_e2 = 1.0 - e * e
    r1 = a * (1.0 - e)
    f0 = w2s * (r1 * r1) * (1.0 - k_xi * k_xi)
    f2 = 2.0 * w2s * a * a * ((1.0 - e) * e - s_e2 * (k_eta * k_eta) + (1.0 - e) * (k_xi * k_xi))
    h0, h1, h2 = _cross(x0, x1, x2, y0, y1, y2)
    cc = 2.0 * math.sqrt(mu * a * s_e2) * (w0 * h0 + w1 * h1 + w2 * h2)
    root_mu_a, t = math.sqrt(mu * a), math.sqrt(a * a * a / mu)
    G0 = root_mu_a * (1.0 + e) + t * (1.0 - e) * (f0 - cc)
    G2 = -root_mu_a * e + t * (e * (f0 - cc) + (1.0 - e) * f2)
    integral = math.sqrt(_TWO_PI / beta) * (G0 * (1.0 + 1.0 / (8.0 * beta)) + G2 / (2.0 * beta))
    g0, g2 = math.sqrt(mu * a_new) * (1.0 + e_new), -math.sqrt(mu * a_new) * e_new
    beta_new = beta
    for _ in range(iterations):
        q = (g0 * (1.0 + 1.0 / (8.0 * beta_new)) + g2 / (2.0 * beta_new)) / integral
        beta_new = _TWO_PI * (q * q)
    return a_new, e_new, *frame, a_new * e_new / beta_new, ratio * ratio


def _kernel(a, e, frame, H_p, omega, mu, iterations, out, out_frame):
    """Per member m: out[m] = (a', e', H_p', V^2 / v_p^2), out_frame[m] = A' (rows xi', eta', zeta')."""
    for m in range(a.shape[0]):
        r = _flow_pass_of(a[m], e[m], frame[m, 0, 0], frame[m, 0, 1], frame[m, 0, 2], frame[m, 1, 0], frame[m, 1, 1],
                          frame[m, 1, 2], omega[m, 0], omega[m, 1], omega[m, 2], H_p[m], mu, iterations)
        out[m, 0], out[m, 1], out[m, 2], out[m, 3] = r[0], r[1], r[11], r[12]
        for k in range(9):
            out_frame[m, k // 3, k % 3] = r[2 + k]


THRESHOLD = 2_000
"""Members (of the call, or member-passes of the job) from which "auto" compiles: ~40 us each as plain Python."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def flow_pass_members(a, e, frame, H_p, omega, mu: float, iterations: int, *, path=None):
    """(a', e', H_p', V^2 / v_p^2 (N, 4), A' (N, 3, 3)) of N members: inputs broadcast to (N,), (N, 3, 3), (N, 3)."""
    n = int(np.broadcast_shapes(np.shape(a), np.shape(e), np.shape(H_p), np.shape(frame)[:-2],
                                np.shape(omega)[:-1])[0])
    # writable C arrays whatever the inputs (one compiled signature: numba types read-only arrays apart)
    a, e, H_p = (_writable(x, (n,)) for x in (a, e, H_p))
    frame, omega = _writable(frame, (n, 3, 3)), _writable(omega, (n, 3))
    out, out_frame = np.empty((n, 4)), np.empty((n, 3, 3))
    _KERNEL.pick(n, path=path)(a, e, frame, H_p, omega, float(mu), int(iterations), out, out_frame)
    return out, out_frame


def _writable(x, shape):
    return np.require(np.broadcast_to(x, shape), dtype=np.float64, requirements=("C", "W"))
