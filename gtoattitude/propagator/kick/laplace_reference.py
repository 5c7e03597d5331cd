"""Plain per-member reference of the compiled asymptotic kick (``laplace.kick_kernel``), in readable numpy.

The same method as the kernel (docs/design/asymptotic-kick.md), written for one member at a
time and for reading, not speed (~0.1 ms per member, ~1 ms with the split rule):

1. the whole-line Laplace series of the perigee side's face set (design note sections 2-3;
   ``laplace`` module docstring): K1 = sqrt(2 pi/beta) (A0 + A2/beta),
   K2 = sqrt(2 pi/beta) Q1/beta, with the beta^(-5/2) terms as the truncation estimate;
2. the face-switch correction (design note section 4): the coefficient differences times the
   incomplete Gaussian moments beyond the switch point s* = 2 sin(E*/2);
3. the error estimate with the branch-point term, and the split Gauss-Kronrod rule in
   u = tan(E/2) (design note section 5) where the estimate exceeds REFINE_TOL |W| or a branch
   point of f lies within AXIAL_REACH Gaussian widths;
4. Delta H = -1/2 rho_p sqrt(mu a) A^T W (Eq. 52 with the factor 1/2, docs/errata.md) and
   z+ = (H z + Delta H) / |H z + Delta H|.

The Taylor coefficients A_k, Q_k are the kernel's closed forms (``laplace._series_even`` and
``_series_odd`` run as plain Python), which tests/propagator/test_laplace.py checks against a
Cauchy-integral FFT; everything else is written out again here in the direct form: the
switch point and the point of closest approach from atan2 (the kernel: algebraic forms), the
side beyond the switch as the sign of s* (the kernel: the sign of g'(E*)), arcsin (the
kernel: its series), vector algebra with numpy.  tests/propagator/test_laplace_reference.py
checks that kernel and reference agree on random members.

Symbols as in ``laplace``: z_xi, z_eta, z_zeta the spin axis in the perigee frame (Eq. 48a),
s_e = sqrt(1 - e^2), beta = a e / H_p (Eq. 47), C = (C0, C1, C2, C3) (m^3).
"""

from __future__ import annotations

import math

import numpy as np

from ...constants import MU_EARTH
from . import laplace


def kick_member(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower, mu=MU_EARTH):
    """Asymptotic kick of one member: (Delta H (3,) N m s, z+ (3,), |Delta z| rad, error estimate rad).

    Parameters as one row of ``kick.asymptotic_kick_arrays``: unit spin axis z- (3,),
    perigee frame A (3, 3) (rows xi_p, eta_p, zeta_p, Eq. 59b), a (m), e, rho_p (kg/m^3),
    H_p (m), H (N m s), C_upper and C_lower (4,) m^3, mu (m^3/s^2).  No validation.
    """
    z = np.asarray(spin_axis, dtype=float)
    frame = np.asarray(perigee_frame, dtype=float)
    beta = a * e / H_p  # Eq. (47)
    z_xi, z_eta, z_zeta = frame @ z  # Eq. (48a)
    W, err_W = perigee_W(z_xi, z_eta, z_zeta, e, beta, tuple(C_upper), tuple(C_lower))
    scale = -0.5 * rho_p * math.sqrt(mu * a)  # Delta H = scale (W_xi xi_p + W_eta eta_p + W_zeta zeta_p), Eq. (52)
    delta_h = scale * (W @ frame)
    h_new = angular_momentum * z + delta_h
    z_new = h_new / np.linalg.norm(h_new)
    delta_z_norm = 2.0 * math.asin(min(0.5 * np.linalg.norm(z_new - z), 1.0))
    return delta_h, z_new, delta_z_norm, abs(scale) * err_W / angular_momentum


def perigee_W(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """W = Delta H / (-1/2 rho_p sqrt(mu a)) in the perigee frame (3,) m^3, and its error estimate (m^3)."""
    K1, K2, bound = whole_line_series(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower)
    correction = face_switch_correction(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower)
    if correction is not None:
        K1, K2, bound = K1 + correction[0], K2 + correction[1], bound + correction[2]
    # W = (z x eta_p) K1 - (z x xi_p) K2, in perigee-frame components
    W = np.array([-z_zeta * K1, -z_zeta * K2, z_xi * K1 + z_eta * K2])
    r2 = branch_point_distance2(z_xi, z_eta, z_zeta, e, beta)
    err = laplace.SERIES_SAFETY * bound + laplace.BRANCH_POINT_SHARE * branch_point_weight(r2) * np.linalg.norm(W)
    refine = err > laplace.REFINE_TOL * np.linalg.norm(W) or r2 < laplace.AXIAL_REACH**2
    if refine and beta >= 0.5 * laplace.WINDOW_EXPONENT:  # below, the window would leave the orbit
        return split_rule(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower)
    return W, err


def _side_sets(z_eta, C_upper, C_lower):
    """(the perigee side's set, the other set): C_upper where g(0) = z_eta s_e >= 0 (Eq. 43b)."""
    return (C_upper, C_lower) if z_eta >= 0.0 else (C_lower, C_upper)


def whole_line_series(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """(K1, K2, bound) of the perigee side's set over the whole line, m^3.

    bound = |(z x eta_p) dK1 + ...| componentwise, with dK the first omitted term plus its
    geometric-progression guess (``laplace.whole_line``), before SERIES_SAFETY.
    """
    side, _ = _side_sets(z_eta, C_upper, C_lower)
    sigma = math.sqrt(max(1.0 - z_eta**2, 1e-300))  # sin(lam_p)
    A0, A2, A4, Q1, Q3 = laplace._series_even(side, z_xi, z_eta, sigma, e)
    root = math.sqrt(2.0 * math.pi / beta)
    # whole-line moments: int s^2k exp(-beta s^2/2) ds = sqrt(2 pi/beta) (2k-1)!! / beta^k
    K1 = root * (A0 + A2 / beta)
    K2 = root * Q1 / beta
    ratio = abs(A2 / beta) / max(abs(A0), 1e-300)
    dK1 = root * (3.0 * abs(A4) / beta**2 + abs(A2 / beta) * ratio)
    dK2 = root * (3.0 * abs(Q3) / beta**2 + abs(Q1 / beta) * ratio)
    bound = math.hypot(z_zeta * dK1, z_zeta * dK2, abs(z_xi) * dK1 + abs(z_eta) * dK2)
    return K1, K2, bound


def face_switch_correction(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """(dK1, dK2, dbound) for the other face set beyond the switch, or None where none is in reach.

    The switch g(E*) = 0 has tan E* = z_eta s_e / z_xi (Eq. 49a); the other set applies beyond
    s* = 2 sin(E*/2), on the far side from perigee, so int_other s^k = d^k M_k(|s*|) with
    d = sign(s*) and M_k(x) = int_x^inf s^k exp(-beta s^2/2) ds.
    """
    side, other = _side_sets(z_eta, C_upper, C_lower)
    if side == other or z_xi == 0.0:
        return None
    E_star = math.atan(z_eta * math.sqrt(1.0 - e * e) / z_xi)
    s_star = 2.0 * math.sin(0.5 * E_star)
    x, d = abs(s_star), math.copysign(1.0, s_star)
    if x * math.sqrt(0.5 * beta) >= laplace.SWITCH_REACH or abs(E_star) >= 1.5:  # erfc(5) = 1.5e-12; window
        return None
    M = incomplete_moments(x, beta)
    delta_C = tuple(o - s for o, s in zip(other, side))
    sigma = math.sqrt(max(1.0 - z_eta**2, 1e-300))
    A0, A2, A4, Q1, Q3 = laplace._series_even(delta_C, z_xi, z_eta, sigma, e)
    A1, A3, Q0, Q2 = laplace._series_odd(delta_C, z_xi, z_eta, sigma, e)
    dK1 = A0 * M[0] + d * A1 * M[1] + A2 * M[2] + d * A3 * M[3]
    dK2 = d * Q0 * M[1] + Q1 * M[2] + d * Q2 * M[3]
    # the k = 4 terms, the first omitted ones, times |z x eta_p| and |z x xi_p|
    dbound = abs(A4 * M[4]) * math.hypot(z_zeta, z_xi) + abs(Q3 * M[4]) * math.hypot(z_zeta, z_eta)
    return dK1, dK2, dbound


def incomplete_moments(x, beta):
    """M_k = int_x^inf s^k exp(-beta s^2/2) ds, k = 0..4 (erfc, then integration by parts)."""
    g = math.exp(-0.5 * beta * x * x)
    M = [math.sqrt(math.pi / (2.0 * beta)) * math.erfc(x * math.sqrt(0.5 * beta)), g / beta]
    for k in range(2, 5):
        M.append(((k - 1) * M[k - 2] + x ** (k - 1) * g) / beta)
    return M


def branch_point_distance2(z_xi, z_eta, z_zeta, e, beta):
    """(distance of the nearest branch point of f from perigee in Gaussian widths)^2 (``laplace.axial_distance2``).

    At the closest approach E0 of v to z (tan E0 = -s_e z_xi / z_eta, |E0| <= pi/2) the
    in-plane part h of w vanishes; the branch points sit at E0 +- i |z_zeta| sqrt(p) / |h'|.
    Infinite where there is none near perigee (z_eta = 0).
    """
    if z_eta == 0.0:
        return math.inf
    s_e = math.sqrt(1.0 - e * e)
    E0 = math.atan(-s_e * z_xi / z_eta)
    h_prime = -z_xi * s_e * math.sin(E0) + z_eta * math.cos(E0)
    p = 1.0 - (e * math.cos(E0)) ** 2
    return 0.5 * beta * (2.0 * (1.0 - math.cos(E0)) + z_zeta**2 * p / h_prime**2)


def branch_point_weight(r2):
    """The kernel's bound of exp(-r2/2): 1 / sum_{k<=5} (r2/2)^k / k! (``laplace.branch_point_weight``)."""
    if not r2 < 1e300:
        return 0.0
    x = 0.5 * r2
    return 1.0 / sum(x**k / math.factorial(k) for k in range(6))


def integrand(E, z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """B w / q exp(-beta (1 - cos E)) at eccentric anomalies E (n,), perigee frame (n, 3), m^3.

    w = s_e cos E (z x eta_p) - sin E (z x xi_p), f = |w|, g = z_eta s_e cos E - z_xi sin E
    (Eq. 49), p = 1 - e^2 cos^2 E, q = 1 - e cos E, B = C0 p/f + C1 sqrt(p) + C2 f + C3 g
    (Eq. 51) with the set chosen by the sign of g; zero where f = 0 (z along v).
    """
    c, s = np.cos(E), np.sin(E)
    s_e = math.sqrt(1.0 - e * e)
    p, q = 1.0 - (e * c) ** 2, 1.0 - e * c
    g = z_eta * s_e * c - z_xi * s
    w = np.stack([-z_zeta * s_e * c, -z_zeta * s, z_xi * s_e * c + z_eta * s], axis=-1)
    f = np.linalg.norm(w, axis=-1)
    C0, C1, C2, C3 = np.where(g >= 0.0, np.asarray(C_upper)[:, None], np.asarray(C_lower)[:, None])
    B = np.where(f > 0.0, C0 * p / np.where(f > 0.0, f, 1.0), 0.0) + C1 * np.sqrt(p) + C2 * f + C3 * g
    return (B / q * np.exp(-beta * (1.0 - c)))[:, None] * w


def split_rule(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """W (3,) and |W_Kronrod - W_Gauss| by the Gauss-Kronrod (10, 21) rule on up to five segments.

    The window |E| <= E1 (``laplace.pass_window``) is cut at +-E1/3, at the face switch E* and
    at the closest approach E0; on each segment the nodes are placed in u = tan(E/2) after the
    smoothstep map of ``laplace._mapped_rule`` (nodes t, weights m'(t) w), dE = 2 du / (1 + u^2).
    """
    E1 = min(math.acos(max(1.0 - laplace.WINDOW_EXPONENT / beta, -1.0)), laplace.WINDOW_MAX)
    s_e = math.sqrt(1.0 - e * e)
    E_star = math.atan2(z_eta * s_e * (-1.0 if z_xi < 0.0 else 1.0), abs(z_xi))  # face switch, in (-pi/2, pi/2]
    E_zero = math.atan2(-s_e * z_xi * (-1.0 if z_eta < 0.0 else 1.0), abs(z_eta))  # closest approach
    edges = np.sort(np.clip([-E1, -E1 / 3.0, E1 / 3.0, E1, E_star, E_zero], -E1, E1))
    W_kronrod, W_gauss = np.zeros(3), np.zeros(3)
    nodes, kronrod_w, gauss_w = laplace._RULE_NODES, laplace._KRONROD_WEIGHTS, laplace._GAUSS_WEIGHTS
    for lo, hi in zip(edges[:-1], edges[1:]):
        if hi <= lo:
            continue
        ua, ub = math.tan(0.5 * lo), math.tan(0.5 * hi)
        u = ua + (ub - ua) * nodes
        values = integrand(2.0 * np.arctan(u), z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower)
        values *= (2.0 * (ub - ua) / (1.0 + u * u))[:, None]
        W_kronrod += kronrod_w @ values
        W_gauss += gauss_w @ values
    return W_kronrod, float(np.linalg.norm(W_kronrod - W_gauss))
