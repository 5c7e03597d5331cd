"""Laplace-method evaluation of the perigee-pass integral of Eq. (52), with its error estimate.

The change of spin angular momentum over one perigee pass is (Eqs. 50-52, with the factor
1/2 of the dynamic pressure kept; see docs/errata.md)

    Delta H = -1/2 rho_p sqrt(mu a) [W_xi xi_p + W_eta eta_p + W_zeta zeta_p],
    W = int B(E) w(E) / q(E) exp(-beta (1 - cos E)) dE,

    w = s_e cos E (z x eta_p) - sin E (z x xi_p)
      = (-z_zeta s_e cos E, -z_zeta sin E, z_xi s_e cos E + z_eta sin E)   (perigee frame),
    B = C0 p / f + C1 sqrt(p) + C2 f + C3 g                               (Eq. 51),
    p = 1 - e^2 cos^2 E,  q = 1 - e cos E,  g = z_eta s_e cos E - z_xi sin E (Eq. 49a),
    f = |w| = sqrt(p - g^2) (Eq. 49d).

Writing W = (z x eta_p) K1 - (z x xi_p) K2 and using the Laplace variable s = 2 sin(E/2)
(so 1 - cos E = s^2/2), K1 and K2 are integrals of power series in s against
exp(-beta s^2/2).  The Taylor coefficients A_k (of K1's integrand) and Q_k (K2's integrand
is s Q(s)) were derived with sympy (docs/design/asymptotic-kick.md) and are coded below in
closed form; each is linear in C0..C3.  Whole-line moments give the asymptotic series

    K1 = sqrt(2 pi / beta) [A_0 + A_2 / beta + 3 A_4 / beta^2 + ...],
    K2 = sqrt(2 pi / beta) [Q_1 / beta + 3 Q_3 / beta^2 + ...],

i.e. gamma_10 = A_0, gamma_11 = 2 A_2, gamma_21 = 2 Q_1 of Eq. (55).  The value keeps the
terms up to beta^(-3/2); the beta^(-5/2) terms serve as the error estimate (`whole_line`).

Face switch: the coefficient set changes where g(E) = 0 (Eq. 43b; see generic_torque).  The
series uses the set of the perigee side (sign of z_eta) over the whole line, and the part
beyond the switch point s* is corrected with the coefficient differences times incomplete
Gaussian moments int_{s*}^inf s^k exp(-beta s^2/2) ds (closed forms in erfc and exp).

Near-axial members (spin axis within a few Gaussian widths of the velocity direction) make
the series non-uniform (A_k ~ C0 / sin(lam_p)^(2k+1)).  Members whose estimate is too large,
or flagged by `near_axial`, are re-evaluated by `split_rule`, a fixed Gauss-Kronrod rule in
u = tan(E/2) split at the face switch and at the point of closest approach of v to z.
`series_part`, `switch_terms` and `finish_W` are the three steps of one member.

Implementation: every function here works on ONE member (float64 scalars, coefficient sets
as 4-tuples (C0, C1, C2, C3)), plain Python compiled by numba into the kernel that calls it
(``_jit.helper``; cached on disk next to this file); `kick_kernel` (behind ``kick.asymptotic_kick_arrays``) loops over the members in
blocks (scratch rows named by `Row`), with the branch-free steps inlined (``_inline``) into
loops that LLVM vectorises; it is compiled for the kind of orbit sharing the call has, or
runs as plain Python, as the switch of ``gtoattitude._jit`` says (`KICK_KERNEL`).  They do
not validate their inputs (``kick.kick_from_coefficients`` does).  Arithmetic is IEEE (no
fast-math, ``error_model="numpy"``: x/0 = inf; integer powers written as products), so a
member's numbers do not depend on the loop that computed them, nor on which path ran it.
``laplace_reference`` is the same method in plain numpy, one member at a time, for reading
and for the test of the kernel.  Cost: scripts/bench_kick.py and
docs/design/asymptotic-kick.md, section 7.

Symbols: lam_p, mu_p cone and clock angles (Eq. 48), sigma = sin(lam_p), X = z_xi^2,
s_e = sqrt(1 - e^2), beta = a e / H_p (Eq. 47), C0..C3 (m^3).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import types
from numba.extending import overload

from ... import _jit
from ..._jit import Kernel
from ..._jit import (
    kernel_math as math,  # math with float64 results on the plain path (_jit)
)

SERIES_SAFETY = 2.0  # estimate = 2 x (first omitted term + its progression guess); calibrated by
# tests/propagator/test_kick.py::test_error_estimate_bounds_error_on_random_grid (never below the error)
REFINE_TOL = 1e-3  # -, series error estimate / |W| above which the split rule replaces the series: the
# 0.1 % accuracy criterion itself (the estimate bounds the error: test_error_estimate_bounds_error_on_random_grid)
WINDOW_EXPONENT = 45.0  # pass window: beta (1 - cos E) <= 45, i.e. rho >= 2.9e-20 rho_p
WINDOW_MAX = 2.5  # rad, largest half-width of the window (`pass_window`)
GAUSS_NODES = 10  # Gauss-Legendre nodes per segment of split_rule, nested in its 21-node Kronrod rule
# the 5 positive Kronrod nodes added to the 10 Gauss nodes (and 0), on [-1, 1]: QUADPACK dqk21 (Piessens et al.
# 1983), as in scipy.integrate._quad_vec._quadrature_gk21; weights follow from exactness (`_kronrod_rule`)
KRONROD_EXTRA_NODES = (0.995657163025808080735527280689003, 0.930157491355708226001207180059508,
                       0.780817726586416897063717578345042, 0.562757134668604683339000099272694,
                       0.294392862701460198131126603103866)
AXIAL_REACH = 2.75  # members whose nearest branch point of f lies within AXIAL_REACH Gaussian widths are refined;
# beyond it the series and its estimate (with the branch-point term) serve (docs/design/asymptotic-kick.md sections
# 3 and 5; tests/propagator/test_kick.py::test_members_near_the_axial_reach_keep_an_honest_estimate)
BRANCH_POINT_SHARE = 2e-3  # -, estimate term BRANCH_POINT_SHARE |W| exp(-r^2/2) for a branch point r widths out:
# the series estimate misses that contribution (it fell to 0.24x the error at r ~ 3, mu_p ~ +-90 deg); the largest
# share needed in a survey was 4.4e-4 (docs/design/asymptotic-kick.md section 3)
ASIN_SERIES_MAX = 0.01  # `chord_angle` uses the arcsin series below it (kicks < 0.02 rad)
SWITCH_REACH = 5.0  # face switches with |s*| sqrt(beta/2) > SWITCH_REACH are ignored (erfc(5) = 1.5e-12)

#: the one-member steps: plain Python, compiled into `_kick_kernel` (``_jit.helper``); what its vectorised
#: member loop calls must be inlined (``_jit.inline``), or LLVM cannot vectorise it
_helper = _jit.helper
_inline = _jit.inline


def _kronrod_rule():
    """Nodes (21,) on [-1, 1] and weights (Kronrod (21,), Gauss (21,), zero at the Kronrod-only nodes).

    The Kronrod weights are those of the interpolatory rule on the 21 nodes (exact to degree 20,
    and by construction of the nodes to degree 31); the Gauss weights are numpy's leggauss(10).
    """
    gauss_x, gauss_w = np.polynomial.legendre.leggauss(GAUSS_NODES)
    extra = np.array(KRONROD_EXTRA_NODES)
    x = np.sort(np.concatenate([gauss_x, extra, -extra, [0.0]]))
    moments = np.zeros(x.size)
    moments[0] = 2.0  # int_-1^1 P_k = 2 delta_k0
    kronrod_w = np.linalg.solve(np.polynomial.legendre.legvander(x, x.size - 1).T, moments)
    gauss_on_x = np.zeros(x.size)
    gauss_on_x[np.searchsorted(x, gauss_x)] = gauss_w
    return x, kronrod_w, gauss_on_x


def _mapped_rule():
    """`_kronrod_rule` on [0, 1] after the smoothstep map m(t) = 3t^2 - 2t^3.

    Returns the node positions m(t) in [0, 1] and the weights m'(t) w (Kronrod, Gauss; the
    Gauss weights are zero at the Kronrod-only nodes), each of shape (21,).
    """
    x, kronrod_w, gauss_w = _kronrod_rule()
    t = 0.5 * (x + 1.0)
    jac = 0.5 * 6.0 * t * (1.0 - t)
    return t * t * (3.0 - 2.0 * t), jac * kronrod_w, jac * gauss_w


_RULE_NODES, _KRONROD_WEIGHTS, _GAUSS_WEIGHTS = _mapped_rule()


@_inline
def _series_even(C, z_xi, z_eta, sigma, e):
    """(A0, A2, A4, Q1, Q3): the even-order whole-line coefficients, each linear in C0..C3."""
    C0, C1, C2, C3 = C
    t = 1.0 - e  # 1 - e
    X = z_xi * z_xi
    s2 = sigma * sigma
    s4 = s2 * s2
    inv_s = 1.0 / sigma
    inv_s2 = inv_s * inv_s
    inv_t = 1.0 / t  # the divisions by functions of e below are multiplications by it (vectorised loops are
    # bound by divisions)
    inv_8t = 0.125 * inv_t
    inv_8t2 = inv_8t * inv_t
    e2 = e * e
    # A0 = gamma_10 = (1 + e) {C0 / sin(lam_p) + C1 + C2 sin(lam_p) + C3 z_eta}          (56a)
    A0 = (1.0 + e) * (C0 * inv_s + C1 + C2 * sigma + C3 * z_eta)
    # A2 = gamma_11 / 2 (sympy, docs/design/asymptotic-kick.md)
    A2 = (
        C0 * (-(3.0 * e - 1.0) * 0.125 * inv_s
              - (s2 * (1.0 + 2.0 * X) - 3.0 * X) * inv_s2 * inv_s2 * inv_s * (0.5 * inv_t))
        + C1 * (3.0 * e2 - 4.0 * e - 3.0) * inv_8t
        + C2 * (s4 * (3.0 * e2 - 4.0 * e - 7.0) + 4.0 * (s2 - X)) * inv_s2 * inv_s * inv_8t
        + C3 * z_eta * (1.0 + e) * (3.0 * e - 7.0) * inv_8t
    )
    # Q1 = gamma_21 / 2 = z_xi / (1 - e) [z_eta (C2 / sigma - C0 / sigma^3) - C3]
    Q1 = z_xi * inv_t * (z_eta * (C2 * inv_s - C0 * inv_s2 * inv_s) - C3)
    inv_d4 = inv_8t2 / (16.0 * (1.0 + e))  # 1 / (128 (1 - e)^2 (1 + e))
    s6 = s4 * s2
    s8 = s4 * s4
    P0 = (
        X * X * (-128.0 * s4 + 640.0 * s2 - 560.0)
        + X * (s6 * (-48.0 * e2 - 64.0 * e + 112.0) + s4 * (72.0 * e2 + 96.0 * e - 552.0) + 480.0 * s2)
        + s8 * ((((5.0 * e - 8.0) * e - 2.0) * e + 8.0) * e - 3.0)
        + s6 * (-24.0 * e2 - 32.0 * e + 56.0)
        - 48.0 * s4
    )
    P2 = (
        X * X * (80.0 - 64.0 * s2)
        + X * (s4 * (-24.0 * e2 - 32.0 * e + 56.0) - 96.0 * s2)
        + s8 * ((((5.0 * e - 8.0) * e - 50.0) * e - 56.0) * e - 19.0)
        + s6 * (24.0 * e2 + 32.0 * e + 8.0)
        + 16.0 * s4
    )
    inv_s7 = inv_s2 * inv_s2 * inv_s2 * inv_s
    A4 = (
        -(C0 * P0 * inv_s2 + C2 * P2) * inv_s7
        - C1 * ((((5.0 * e - 8.0) * e - 26.0) * e - 24.0) * e + 5.0)
    ) * inv_d4 - C3 * z_eta * (1.0 + e) * (5.0 * e2 - 18.0 * e - 19.0) * (0.0625 * inv_8t2)
    u = z_eta * z_xi * (16.0 * inv_d4)  # z_eta z_xi / (8 (1 - e)^2 (1 + e))
    Q3 = (
        u * C0 * (s4 * (3.0 * e2 + 4.0 * e - 7.0) + 8.0 * s2 * X + 12.0 * s2 - 20.0 * X) * inv_s7
        - u * C2 * (s4 * (3.0 * e2 + 4.0 * e + 1.0) + 4.0 * s2 - 4.0 * X) * inv_s2 * inv_s2 * inv_s
        + C3 * z_xi * (3.0 * e + 1.0) * inv_8t2
    )
    return A0, A2, A4, Q1, Q3


@_inline
def _series_odd(C, z_xi, z_eta, sigma, e):
    """(A1, A3, Q0, Q2): the coefficients that cancel on the whole line (face switch only)."""
    C0, C1, C2, C3 = C
    t = 1.0 - e
    s_e = math.sqrt(1.0 - e * e)
    X = z_xi * z_xi
    s2 = sigma * sigma
    s4 = s2 * s2
    inv_s = 1.0 / sigma
    inv_s3 = inv_s * inv_s * inv_s
    inv_t = 1.0 / t  # divisions by functions of e as multiplications (see _series_even)
    inv_2set = 0.5 * inv_t / s_e  # 1 / (2 s_e (1 - e))
    inv_2t2 = 0.5 * inv_t * inv_t
    A1 = s_e * z_xi * inv_t * (z_eta * (C2 * inv_s - C0 * inv_s3) - C3)
    v = z_eta * z_xi * inv_2set
    A3 = (
        v * C0 * ((e - 1.0) * s4 + 2.0 * s2 * X + 3.0 * s2 - 5.0 * X) * inv_s3 * inv_s3 * inv_s
        - v * C2 * ((1.0 + e) * s4 + s2 - X) * inv_s3 * inv_s * inv_s
        + C3 * z_xi * s_e * inv_2t2
    )
    Q0 = s_e * inv_t * (C0 * inv_s + C1 + C2 * sigma + C3 * z_eta)
    Q2 = (
        -C0 * (s2 * (1.0 + 2.0 * X) - 3.0 * X - t * s4) * inv_s3 * inv_s * inv_s * inv_2set
        - C1 * e * inv_2set
        - C2 * s_e * (X + (1.0 + e) * s4 - s2) * inv_s3 * inv_2t2 / (1.0 + e)
        - C3 * z_eta * s_e * inv_2t2
    )
    return A1, A3, Q0, Q2


@_inline
def whole_line(C, z_xi, z_eta, sigma, e, beta):
    """Asymptotic K1, K2 (value through beta^-3/2) and bounds dK1, dK2 of their truncation errors.

    Returns
    -------
    K1, K2 : float, m^3
        K = sqrt(2 pi/beta) [...] as in the module docstring.
    dK1, dK2 : float, m^3, >= 0
        |first omitted term| + (geometric-progression guess of it, T_2^2 / T_0): the second
        part keeps the estimate honest where the beta^-5/2 coefficient happens to cross zero.
    """
    A0, A2, A4, Q1, Q3 = _series_even(C, z_xi, z_eta, sigma, e)
    inv_b = 1.0 / beta
    root = math.sqrt(2.0 * math.pi * inv_b)
    K1 = root * (A0 + A2 * inv_b)
    K2 = root * Q1 * inv_b
    ratio = abs(A2 * inv_b) / max(abs(A0), 1e-300)  # |T_2 / T_0| of K1
    dK1 = root * (3.0 * abs(A4) * inv_b * inv_b + abs(A2 * inv_b) * ratio)
    dK2 = root * (3.0 * abs(Q3) * inv_b * inv_b + abs(Q1 * inv_b) * ratio)
    return K1, K2, dK1, dK2


@_helper
def incomplete_moments(x, beta):
    """(M_0, ..., M_4), M_k = int_x^inf s^k exp(-beta s^2/2) ds.

    M_0 = sqrt(pi/(2 beta)) erfc(x sqrt(beta/2)), M_1 = exp(-beta x^2/2)/beta and
    M_k = [(k-1) M_{k-2} + x^(k-1) exp(-beta x^2/2)] / beta (integration by parts).
    """
    g = math.exp(-0.5 * beta * x * x)
    M0 = math.sqrt(math.pi / (2.0 * beta)) * math.erfc(x * math.sqrt(0.5 * beta))
    M1 = g / beta
    M2 = (M0 + x * g) / beta
    M3 = (2.0 * M1 + x * x * g) / beta
    M4 = (3.0 * M2 + x * x * x * g) / beta
    return M0, M1, M2, M3, M4


@_helper
def face_switch_point(z_xi, z_eta, e):
    """Eccentric anomaly E* of the face switch g(E*) = 0 nearest perigee, rad, in (-pi/2, pi/2].

    tan E* = z_eta s_e / z_xi (Eq. 49a); E* = pi/2 where z_xi = 0 (no switch in the pass).
    """
    s_e = math.sqrt(1.0 - e * e)
    sign = -1.0 if z_xi < 0.0 else 1.0
    return math.atan2(z_eta * s_e * sign, abs(z_xi))


@_inline
def switch_in_reach(z_xi, z_eta, e, beta):
    """True where the face switch lies within |s*| sqrt(beta/2) < SWITCH_REACH of perigee.

    |s*| = 2 |sin(E*/2)| < r  <=>  |tan E*| = |z_eta| s_e / |z_xi| < tan(2 arcsin(r/2)), with
    r/2 capped at sin(0.75) (|E*| < 1.5 rad); tan(2 arcsin x) = 2 x sqrt(1 - x^2) / (1 - 2 x^2).
    """
    x = min(0.5 * SWITCH_REACH * math.sqrt(2.0 / beta), math.sin(0.75))
    tan_reach = 2.0 * x * math.sqrt(1.0 - x * x) / (1.0 - 2.0 * x * x)
    return abs(z_eta) * math.sqrt(1.0 - e * e) < abs(z_xi) * tan_reach


@_inline
def switch_distance(z_xi, z_eta, e, side_sign):
    """(x, d): the face switch at s = d x, x = |s*| >= 0, with d = +1 or -1 the side beyond it.

    side_sign is +1 where the perigee side uses the upper set (g >= 0 there), -1 otherwise.
    Branch-free; meaningful where z_xi != 0 (true wherever `switch_in_reach`).
    """
    s_e = math.sqrt(1.0 - e * e)
    # E* of `face_switch_point`, algebraically: tan E* = z_eta s_e / z_xi, |E*| < pi/2 (z_xi != 0 in reach)
    t = z_eta * s_e / z_xi
    cos_E = 1.0 / math.sqrt(1.0 + t * t)
    sin_E = t * cos_E
    # g'(E*) = -z_eta s_e sin E* - z_xi cos E*; the other side lies where side_sign g < 0
    g_prime = -z_eta * s_e * sin_E - z_xi * cos_E
    d = 1.0 if side_sign * g_prime < 0.0 else -1.0
    # s* = 2 sin(E*/2) = sin E* / cos(E*/2) = 2 sin E* / sqrt(2 (1 + cos E*)) (no cancellation at small E*)
    return d * 2.0 * sin_E / math.sqrt(2.0 * (1.0 + cos_E)), d  # x >= 0 up to rounding


@_inline
def face_switch_correction(delta_C, z_xi, z_eta, sigma, e, d, M):
    """Correction (dK1, dK2) for the other face set beyond the switch, and its error estimate.

    Parameters
    ----------
    delta_C : 4-tuple of float, m^3
        C_other - C_side.
    d : float
        Side of the switch (`switch_distance`).
    M : 5-tuple of float
        `incomplete_moments` (M_0 .. M_4) at x = |s*|.

    Returns
    -------
    dK1, dK2, err1, err2 : float, m^3
        Terms k = 0..3 of sum_k c_k int_other s^k exp(-beta s^2/2) ds, and the magnitudes
        of the k = 4 terms (the first omitted ones).
    """
    M0, M1, M2, M3, M4 = M
    A0, A2, A4, Q1, Q3 = _series_even(delta_C, z_xi, z_eta, sigma, e)
    A1, A3, Q0, Q2 = _series_odd(delta_C, z_xi, z_eta, sigma, e)
    # int_other s^k ... = d^k M_k(x)
    dK1 = A0 * M0 + d * A1 * M1 + A2 * M2 + d * A3 * M3
    dK2 = d * Q0 * M1 + Q1 * M2 + d * Q2 * M3
    return dK1, dK2, abs(A4 * M4), abs(Q3 * M4)


@_helper
def pass_window(beta):
    """Half-width E1 (rad) of the pass window beta (1 - cos E) <= WINDOW_EXPONENT, at most WINDOW_MAX.

    The cap keeps u = tan(E/2) of `_segment_rule` finite; it binds for beta < 25.0 only, where
    beta (1 - cos WINDOW_MAX) >= 40.5 still (beta >= WINDOW_EXPONENT/2 for the split rule).
    """
    return min(math.acos(max(1.0 - WINDOW_EXPONENT / beta, -1.0)), WINDOW_MAX)


@_inline
def integrand(c, s, z_xi, z_eta, z_zeta, e, s_e, C_upper, C_lower, weight):
    """B w / q times ``weight`` in perigee-frame components (3-tuple), m^3, at c = cos E, s = sin E.

    With weight = exp(-beta (1 - cos E)) (Eq. 46) this is the integrand of W (module docstring);
    the caller supplies it so that the node loop of `_segment_rule` stays branch-free and
    vectorises (the exponentials are taken one by one).  s_e = sqrt(1 - e^2).

    Notes
    -----
    The set of C0..C3 is chosen by the sign of g(E) (face switch: C_upper where g >= 0);
    where z is parallel to v (f = 0) the torque is zero by symmetry, as in `generic_torque`.
    """
    ec = e * c
    p = 1.0 - ec * ec
    g = z_eta * s_e * c - z_xi * s
    w0, w1, w2 = -z_zeta * s_e * c, -z_zeta * s, z_xi * s_e * c + z_eta * s
    f = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    up = g >= 0.0
    C0 = C_upper[0] if up else C_lower[0]
    C1 = C_upper[1] if up else C_lower[1]
    C2 = C_upper[2] if up else C_lower[2]
    C3 = C_upper[3] if up else C_lower[3]
    rest = C1 * math.sqrt(p) + C2 * f + C3 * g
    q = 1.0 - e * c
    # B / q = (C0 p + f rest) / (f q): one division
    B_over_q = (C0 * p + f * rest) / (f * q) if f > 0.0 else rest / q
    factor = B_over_q * weight
    return factor * w0, factor * w1, factor * w2


@_helper
def _segment_rule(ua, ub, z_xi, z_eta, z_zeta, e, s_e, beta, C_upper, C_lower, work):
    """Gauss-Kronrod (10, 21) rule over u = tan(E/2) in [ua, ub] after the smoothstep map (`_mapped_rule`).

    With u = tan(E/2): cos E = (1 - u^2)/(1 + u^2), sin E = 2u/(1 + u^2), dE = 2 du/(1 + u^2),
    so no node needs a sine or cosine (u is smooth and monotone in E for |E| < pi).  The map
    u = ua + (ub - ua)(3t^2 - 2t^3) has zero slope at both ends, so a kink or jump of the
    integrand at a segment end (face switch, axial crossing) becomes a smooth end point in t.
    Returns the 21-node Kronrod and the nested 10-node Gauss values (6 floats) from the same
    21 integrand evaluations.  ``work``: scratch (7, 21); the node loops vectorise except the
    exponentials.
    """
    h = ub - ua
    for k in range(_RULE_NODES.size):  # vectorised
        u = ua + h * _RULE_NODES[k]
        tau = 1.0 / (1.0 + u * u)
        c = (1.0 - u * u) * tau
        work[0, k], work[1, k], work[2, k], work[3, k] = c, 2.0 * u * tau, 2.0 * tau * h, -beta * (1.0 - c)
    for k in range(_RULE_NODES.size):
        work[3, k] = math.exp(work[3, k])  # exp(-beta (1 - cos E)), Eq. (46)
    for k in range(_RULE_NODES.size):  # vectorised
        v0, v1, v2 = integrand(work[0, k], work[1, k], z_xi, z_eta, z_zeta, e, s_e, C_upper, C_lower,
                               work[3, k] * work[2, k])  # times dE/dt
        work[4, k], work[5, k], work[6, k] = v0, v1, v2
    W0 = W1 = W2 = V0 = V1 = V2 = 0.0
    for k in range(_RULE_NODES.size):
        wk, wg = _KRONROD_WEIGHTS[k], _GAUSS_WEIGHTS[k]
        W0, W1, W2 = W0 + wk * work[4, k], W1 + wk * work[5, k], W2 + wk * work[6, k]
        V0, V1, V2 = V0 + wg * work[4, k], V1 + wg * work[5, k], V2 + wg * work[6, k]
    return W0, W1, W2, V0, V1, V2


@_helper
def closest_approach(z_xi, z_eta, e):
    """E0 (rad, in [-pi/2, pi/2]) where v(E) comes closest to the line of z: tan E0 = -s_e z_xi / z_eta.

    There the in-plane part h = z_xi s_e cos E + z_eta sin E of w vanishes and f = |z_zeta| sqrt(p).
    """
    s_e = math.sqrt(1.0 - e * e)
    sign = -1.0 if z_eta < 0.0 else 1.0
    return math.atan2(-s_e * z_xi * sign, abs(z_eta))


@_inline
def axial_distance2(z_xi, z_eta, z_zeta, e, beta):
    """(distance of the nearest branch point of f (Eq. 49d) from perigee, in Gaussian widths)^2.

    Near E0 (`closest_approach`), f^2 = z_zeta^2 p + h^2 with h ~ h'(E0) (E - E0): the branch
    points sit at E0 +- i |z_zeta| sqrt(p) / |h'|; in s = 2 sin(E/2) their squared distance
    from perigee is ~ 2 (1 - cos E0) + z_zeta^2 p / h'^2, in widths (beta/2) times that.
    Branch-free; inf or NaN (both compare False) where there is no closest approach near
    perigee.
    """
    s_e = math.sqrt(1.0 - e * e)
    # algebraic in t = tan E0 (|E0| <= pi/2): cos E0 = 1/sqrt(1 + t^2), s0^2 = 2 (1 - cos E0)
    t = -s_e * z_xi / (1e-300 if z_eta == 0.0 else z_eta)
    c = 1.0 / math.sqrt(1.0 + t * t)
    h_prime = c * (z_eta - s_e * z_xi * t)  # -z_xi s_e sin E0 + z_eta cos E0, sin E0 = t cos E0
    h2 = h_prime * h_prime  # h^2 + h'^2 = z_xi^2 s_e^2 + z_eta^2: h2 = 0 only for z = +-zeta_p (far from v)
    ec = e * c
    p = 1.0 - ec * ec
    # z_eta = 0 (E0 = +-pi/2, far from perigee) gives c = 0 and h2 = 0: inf (or 0/0 = NaN for z_zeta = 0)
    return 0.5 * beta * (2.0 * (1.0 - c) + z_zeta * z_zeta * p / h2)


@_inline
def near_axial(z_xi, z_eta, z_zeta, e, beta):
    """True where a branch point of f lies within AXIAL_REACH Gaussian widths of perigee (`axial_distance2`).

    Within reach, the Taylor series in s is either slowly convergent or (z_zeta = 0: f = |h|
    has a kink) blind to the singularity, so its error estimate cannot be trusted.
    """
    return axial_distance2(z_xi, z_eta, z_zeta, e, beta) < AXIAL_REACH * AXIAL_REACH


@_helper
def split_rule(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower, work):
    """W (perigee frame, m^3) by a split Gauss-Kronrod rule, and its error estimate.

    The window [-E1, E1] (`pass_window`) is cut at +-E1/3 and at the face switch E* and the
    closest approach E0 (`closest_approach`) where they fall inside it: up to five segments
    of 21 Kronrod nodes in u = tan(E/2), each with the smoothstep map of `_segment_rule`
    (segments of zero length, where E* or E0 lie outside the window, are skipped).

    ``work`` is `_segment_rule`'s scratch, shape (7, 21).

    Returns
    -------
    W_xi, W_eta, W_zeta : float, m^3
    err : float, m^3
        |W - W_Gauss|, W_Gauss from the nested GAUSS_NODES-node rule per segment: an over-estimate
        of the error of W wherever the rule converges.
    """
    E1 = pass_window(beta)
    s_e = math.sqrt(1.0 - e * e)
    edges = np.empty(6)
    edges[0], edges[1], edges[2], edges[3] = -E1, -E1 / 3.0, E1 / 3.0, E1
    edges[4] = min(max(face_switch_point(z_xi, z_eta, e), -E1), E1)
    edges[5] = min(max(closest_approach(z_xi, z_eta, e), -E1), E1)
    for i in range(1, 6):  # insertion sort of the six edges (np.sort would add ~1 s of compilation)
        x, k = edges[i], i
        while k > 0 and edges[k - 1] > x:
            edges[k] = edges[k - 1]
            k -= 1
        edges[k] = x
    W0 = W1 = W2 = 0.0
    V0 = V1 = V2 = 0.0
    for k in range(5):
        a, b = edges[k], edges[k + 1]
        if b > a:
            f0, f1, f2, c0, c1, c2 = _segment_rule(math.tan(0.5 * a), math.tan(0.5 * b), z_xi, z_eta, z_zeta, e, s_e,
                                                   beta, C_upper, C_lower, work)
            W0, W1, W2 = W0 + f0, W1 + f1, W2 + f2
            V0, V1, V2 = V0 + c0, V1 + c1, V2 + c2
    d0, d1, d2 = W0 - V0, W1 - V1, W2 - V2
    return W0, W1, W2, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@_inline
def series_part(z_xi, z_eta, z_zeta, e, beta, C_upper, C_lower):
    """First step of the asymptotic method for one member (branch-free: `kick_kernel` vectorises it).

    The series of the perigee side's set (sign of z_eta) over the whole line (`whole_line`).

    Returns
    -------
    K1, K2 : float, m^3
    bound : float, m^3
        Bound of |(z x eta_p) dK1| + |(z x xi_p) dK2| componentwise (before SERIES_SAFETY).
    switch : bool
        True where the sets differ and the switch is in reach (`switch_in_reach`): then
        `switch_terms` corrects K1, K2 and bound.
    """
    upper = z_eta >= 0.0
    # the perigee side's set, component by component (selects, no branches)
    side = (C_upper[0] if upper else C_lower[0], C_upper[1] if upper else C_lower[1],
            C_upper[2] if upper else C_lower[2], C_upper[3] if upper else C_lower[3])
    differ = ((C_upper[0] != C_lower[0]) | (C_upper[1] != C_lower[1]) | (C_upper[2] != C_lower[2])
              | (C_upper[3] != C_lower[3]))
    sigma = math.sqrt(max(1.0 - z_eta * z_eta, 1e-300))
    K1, K2, dK1, dK2 = whole_line(side, z_xi, z_eta, sigma, e, beta)
    b0, b1, b2 = z_zeta * dK1, z_zeta * dK2, abs(z_xi) * dK1 + abs(z_eta) * dK2
    bound = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    return K1, K2, bound, differ & switch_in_reach(z_xi, z_eta, e, beta)


@_inline
def switch_terms(z_xi, z_eta, z_zeta, e, C_upper, C_lower, d, M):
    """Face-switch correction (dK1, dK2) of one member and the bound of its own truncation error (m^3).

    `face_switch_correction` with DeltaC = C_other - C_side and the moments M = `incomplete_moments`
    at x; the bound |(z x eta_p) err1| + |(z x xi_p) err2| is added to `series_part`'s.
    """
    # DeltaC = C_other - C_side = +-(C_lower - C_upper) (exact: negation)
    sign = 1.0 if z_eta >= 0.0 else -1.0
    delta_C = (sign * (C_lower[0] - C_upper[0]), sign * (C_lower[1] - C_upper[1]),
               sign * (C_lower[2] - C_upper[2]), sign * (C_lower[3] - C_upper[3]))
    sigma = math.sqrt(max(1.0 - z_eta * z_eta, 1e-300))
    c1, c2, r1, r2 = face_switch_correction(delta_C, z_xi, z_eta, sigma, e, d, M)
    bound = r1 * math.sqrt(z_zeta * z_zeta + z_xi * z_xi) + r2 * math.sqrt(z_zeta * z_zeta + z_eta * z_eta)
    return c1, c2, bound


@_inline
def finish_W(z_xi, z_eta, z_zeta, e, beta, K1, K2, bound):
    """W (perigee frame, m^3) from K1, K2, its error estimate (m^3), and the refinement flag.

    W = (z x eta_p) K1 - (z x xi_p) K2.  The estimate is SERIES_SAFETY x bound plus
    BRANCH_POINT_SHARE |W| `branch_point_weight` for the branch point of f (`axial_distance2`),
    which the truncated series does not see.  The flag is True where the estimate exceeds
    REFINE_TOL |W| or the member is `near_axial`, and beta >= WINDOW_EXPONENT/2 (so that the
    window of `split_rule` stays inside the orbit; below, the series is kept).  Branch-free.
    """
    # W = (z x eta_p) K1 - (z x xi_p) K2 = (-z_zeta K1, -z_zeta K2, z_xi K1 + z_eta K2)
    W0, W1, W2 = -z_zeta * K1, -z_zeta * K2, z_xi * K1 + z_eta * K2
    norm_W = math.sqrt(W0 * W0 + W1 * W1 + W2 * W2)
    r2 = axial_distance2(z_xi, z_eta, z_zeta, e, beta)
    err = SERIES_SAFETY * bound + BRANCH_POINT_SHARE * branch_point_weight(r2) * norm_W
    refine = (beta >= 0.5 * WINDOW_EXPONENT) & ((err > REFINE_TOL * norm_W) | (r2 < AXIAL_REACH * AXIAL_REACH))
    return W0, W1, W2, err, refine


@_inline
def branch_point_weight(r2):
    """Upper bound of exp(-r2/2) (the Gaussian weight at the branch point), 0 for r2 = inf or NaN.

    1 / (1 + x + x^2/2 + ... + x^5/120) with x = r2/2 >= 0 (e^x exceeds its Taylor sums):
    branch-free, unlike math.exp, so the loop stays vectorised; 1.4x exp(-x) at r = 3 widths.
    """
    x = 0.5 * r2
    poly = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0)))))
    return 1.0 / poly if r2 < 1e300 else 0.0


@_inline
def new_axis(z0, z1, z2, dh0, dh1, dh2, H):
    """z+ = H+ / |H+| with H+ = H z + Delta H, and the chord |z+ - z| (unit vectors: angle = `chord_angle`)."""
    h0, h1, h2 = H * z0 + dh0, H * z1 + dh1, H * z2 + dh2
    inv = 1.0 / math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
    n0, n1, n2 = h0 * inv, h1 * inv, h2 * inv
    c0, c1, c2 = n0 - z0, n1 - z1, n2 - z2
    return n0, n1, n2, math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)


@_inline
def asin_series(x):
    """arcsin(x) for 0 <= x < ASIN_SERIES_MAX: x + x^3/6 + 3x^5/40 + 5x^7/112 (branch-free).

    The first omitted term, 35 x^9/1152, is below 3.1e-18 x there: under rounding.  The
    kicks of a perigee pass are small, and the polynomial vectorises (math.asin does not).
    """
    x2 = x * x
    return x * (1.0 + x2 * (1.0 / 6.0 + x2 * (3.0 / 40.0 + x2 * (5.0 / 112.0))))


@_inline
def chord_angle(chord):
    """Angle (rad) between unit vectors a chord ``chord`` apart: 2 arcsin(chord / 2) (`asin_series` when small)."""
    x = min(0.5 * chord, 1.0)
    return 2.0 * asin_series(x) if x < ASIN_SERIES_MAX else 2.0 * math.asin(x)


@_inline
def _update(W0, W1, W2, err, z0, z1, z2, A, scale, H):
    """Delta H (inertial, N m s), z+ and the chord of one member from W; the estimate in rad.

    Delta H = scale (W_xi xi_p + W_eta eta_p + W_zeta zeta_p), scale = -1/2 rho_p sqrt(mu a)
    (Eq. 52); A = (A00, ..., A22), the rows of Eq. (59b).
    """
    A00, A01, A02, A10, A11, A12, A20, A21, A22 = A
    dh0 = scale * (W0 * A00 + W1 * A10 + W2 * A20)
    dh1 = scale * (W0 * A01 + W1 * A11 + W2 * A21)
    dh2 = scale * (W0 * A02 + W1 * A12 + W2 * A22)
    n0, n1, n2, chord = new_axis(z0, z1, z2, dh0, dh1, dh2, H)
    return dh0, dh1, dh2, n0, n1, n2, chord, abs(scale) * err / H  # rad: |delta(Delta H)| / H


# Compiled member loops, compiled on their first call (not at import).  `_kick_kernel` has explicit
# signatures (`_kernel_signature`): one compilation per kind of shared orbit accepts float64 arrays of any
# layout, read-only views included.  They live in this file with everything they call because numba's
# cache does not see edits to other files.
_IN1, _IN2, _IN3 = (types.Array(types.float64, ndim, "A", readonly=True) for ndim in (1, 2, 3))
_OUT1, _OUT2 = types.Array(types.float64, 1, "C"), types.Array(types.float64, 2, "C")

BLOCK = 64  # members per block of `kick_kernel`: its scratch rows (2 x 46 x BLOCK doubles) stay in L1/L2


class Row(IntEnum):
    """Scratch rows of `kick_kernel`: one row of BLOCK members per quantity (structure of arrays).

    The groups are contiguous and in this order, which the kernel uses: the frame row-major
    (A00 + 3 r + c), the coefficients (CU0 + k, CL0 + k), Delta H and z+ (DH0 + k, N0 + k);
    the orbit group E .. H and the coefficient groups are skipped where shared
    (`_per_member_rows`); the rows up to BOUND (inputs and series) go with a member into
    the compacted face-switch block.  tests/propagator/test_laplace.py checks the layout.
    """

    # gathered inputs: spin axis z- (inertial), perigee frame A (Eq. 59b), orbit and body
    Z0, Z1, Z2 = 0, 1, 2
    A00, A01, A02, A10, A11, A12, A20, A21, A22 = 3, 4, 5, 6, 7, 8, 9, 10, 11
    E, BETA, SCALE, H = 12, 13, 14, 15  # e, beta (Eq. 47), -1/2 rho_p sqrt(mu a) (Eq. 52), H
    CU0, CU1, CU2, CU3, CL0, CL1, CL2, CL3 = 16, 17, 18, 19, 20, 21, 22, 23  # C_upper, C_lower
    # series (`series_part`): z in the perigee frame (Eq. 48a), K1, K2 and the bound of their error
    ZX, ZY, ZZ, K1, K2, BOUND = 24, 25, 26, 27, 28, 29
    # face switch: distance and side (`switch_distance`)
    X, D = 30, 31
    # results of `_update`: Delta H, z+, chord |z+ - z-|, error estimate (rad); then the angle
    DH0, DH1, DH2, N0, N1, N2, CHORD, ERR, ANGLE = 32, 33, 34, 35, 36, 37, 38, 39, 40
    # incomplete moments M_0 .. M_4 (`incomplete_moments`)
    M0, M1, M2, M3, M4 = 41, 42, 43, 44, 45


ROWS = len(Row)  # rows of one scratch block
_RESULT_ROWS = (Row.DH0, Row.DH1, Row.DH2, Row.N0, Row.N1, Row.N2, Row.CHORD, Row.ERR)


@_helper
def _gather(buf, start, count, spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, shared_only):
    """Copy members start .. start+count-1 into the scratch rows (structure of arrays), or with
    ``shared_only`` fill the rows of the inputs that all members share (once per call)."""
    frame_per_member = perigee_frame.shape[0] > 1
    orbit_per_member = max(a.shape[0], e.shape[0], rho_p.shape[0], H_p.shape[0], H.shape[0]) > 1
    coefficients_per_member = max(C_upper.shape[0], C_lower.shape[0]) > 1
    if not shared_only:
        for j in range(count):
            i = start + j
            buf[Row.Z0, j], buf[Row.Z1, j], buf[Row.Z2, j] = spin_axis[i, 0], spin_axis[i, 1], spin_axis[i, 2]
    if frame_per_member != shared_only:
        for j in range(count):
            A = perigee_frame[start + j if frame_per_member else 0]
            for r in range(3):
                for c in range(3):
                    buf[Row.A00 + 3 * r + c, j] = A[r, c]
    if orbit_per_member != shared_only:
        for j in range(count):
            i = start + j
            a_i = a[i if a.shape[0] > 1 else 0]
            e_i = e[i if e.shape[0] > 1 else 0]
            buf[Row.E, j] = e_i
            buf[Row.BETA, j] = a_i * e_i / H_p[i if H_p.shape[0] > 1 else 0]  # Eq. (47)
            buf[Row.SCALE, j] = -0.5 * rho_p[i if rho_p.shape[0] > 1 else 0] * math.sqrt(mu * a_i)  # Eq. (52)
            buf[Row.H, j] = H[i if H.shape[0] > 1 else 0]
    if coefficients_per_member != shared_only:
        for j in range(count):
            for k in range(4):
                buf[Row.CU0 + k, j] = C_upper[start + j if C_upper.shape[0] > 1 else 0, k]
                buf[Row.CL0 + k, j] = C_lower[start + j if C_lower.shape[0] > 1 else 0, k]


def _at(x, j):
    """x[j] of a scratch row, or x itself where all members share the value (compiled: `_at_overload`)."""
    return x if np.ndim(x) == 0 else x[j]


@overload(_at, inline="always")
def _at_overload(x, j):
    """`_at` in compiled code: one specialisation for a float, one for a row."""
    if isinstance(x, types.Float):
        return lambda x, j: x
    return lambda x, j: x[j]


@_helper
def _per_member_rows(perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower):
    """Scratch rows that differ from member to member (`_gather`'s groups), and those of `series_part`."""
    frame = perigee_frame.shape[0] > 1
    orbit = max(a.shape[0], e.shape[0], rho_p.shape[0], H_p.shape[0], H.shape[0]) > 1
    coefficients = max(C_upper.shape[0], C_lower.shape[0]) > 1
    rows = np.empty(Row.BOUND + 1, dtype=np.int64)
    count = 0
    for row in range(Row.BOUND + 1):
        if ((Row.A00 <= row <= Row.A22 and not frame) or (Row.E <= row <= Row.H and not orbit)
                or (Row.CU0 <= row <= Row.CL3 and not coefficients)):
            continue
        rows[count] = row
        count += 1
    return rows[:count]


def kick_kernel(spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, warn_tol,
                delta_h, z_new, dz_norm, err_out, path=None):
    """Asymptotic kick of n members (the loop behind ``kick.asymptotic_kick_arrays``), into given arrays.

    Inputs are trusted: spin_axis (n, 3) unit vectors; perigee_frame (m, 3, 3) rotations;
    a, e, rho_p, H_p, H (m,) and C_upper, C_lower (m, 4), each with m = n or m = 1 (shared),
    all float64 (any layout); mu, warn_tol floats.  Writes delta_h, z_new (n, 3) and dz_norm,
    err_out (n,) (meanings and units of ``kick.KickResult``; C-contiguous, shapes NOT checked).

    Returns
    -------
    inaccurate : int
        Number of members with err_out > warn_tol dz_norm (for the warning of ``kick``).
    non_finite : int
        Number of members with a NaN or infinity among the values written.

    Notes
    -----
    Runs `_kick_kernel` specialised for what the members share: e and beta = a e / H_p
    (Eq. 47) both shared, e only, or neither (`_shared_orbit`), compiled by numba or as plain
    Python with the same results bit for bit (`KICK_KERNEL`; ``path`` or the switch of
    ``gtoattitude._jit``; ``"auto"`` compiles from KICK_THRESHOLD members, so a small run
    compiles and loads nothing; compile cost in docs/design/asymptotic-kick.md, section 7).
    """
    shared = _shared_orbit(a, e, H_p)
    inaccurate, non_finite = KICK_KERNEL.pick(spin_axis.shape[0], type(shared), path)(
        spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, float(mu), float(warn_tol), delta_h, z_new,
        dz_norm, err_out, shared)
    return int(inaccurate), int(non_finite)


def _shared_orbit(a, e, H_p):
    """(e, beta) as floats where all members share them, e alone where only e is shared, else None."""
    if e.shape[0] != 1:
        return None
    e0 = float(e[0])
    if a.shape[0] == 1 and H_p.shape[0] == 1:
        return e0, float(a[0]) * e0 / float(H_p[0])  # Eq. (47): the same IEEE operations as `_gather`
    return e0


#: numba type of `_kick_kernel`'s last argument for each kind of `_shared_orbit` value
_SHARED_KINDS = {tuple: types.UniTuple(types.float64, 2), float: types.float64, type(None): types.none}


def _kernel_signature(kind):
    """`_kick_kernel`'s signature for one kind (Python type) of its ``shared`` argument: any array layout."""
    return types.UniTuple(types.int64, 2)(_IN2, _IN3, _IN1, _IN1, _IN1, _IN1, _IN1, _IN2, _IN2, types.float64,
                                          types.float64, _OUT2, _OUT2, _OUT1, _OUT1, _SHARED_KINDS[kind])


def _loop_e(shared, row):
    """e of the series loop: the shared float, or the scratch row (compiled: `_loop_e_overload`)."""
    return row if shared is None else (shared if isinstance(shared, float) else shared[0])


@overload(_loop_e, inline="always")
def _loop_e_overload(shared, row):
    """`_loop_e` in compiled code, resolved by the type of ``shared``."""
    if isinstance(shared, types.NoneType):
        return lambda shared, row: row
    if isinstance(shared, types.Float):
        return lambda shared, row: shared
    return lambda shared, row: shared[0]


def _loop_beta(shared, row):
    """beta of the series loop: the shared float, or the scratch row (compiled: `_loop_beta_overload`)."""
    return shared[1] if isinstance(shared, tuple) else row


@overload(_loop_beta, inline="always")
def _loop_beta_overload(shared, row):
    """`_loop_beta` in compiled code, resolved by the type of ``shared``."""
    if isinstance(shared, types.UniTuple):
        return lambda shared, row: shared[1]
    return lambda shared, row: row


def _kick_kernel(spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, warn_tol,
                 delta_h, z_new, dz_norm, err_out, shared):
    """`kick_kernel`, compiled or plain by `KICK_KERNEL`; ``shared`` is `_shared_orbit`'s value.

    Per block of BLOCK members, in scratch rows (`Row`, structure of arrays): `_gather`; a loop
    that LLVM vectorises (everything it calls is inlined and branch-free) of `series_part`,
    `finish_W` and `_update` for all members, with e and beta taken from ``shared`` where the
    members share them, so that LLVM hoists the terms that depend on them alone; for the
    members with a face switch in reach, compacted: `incomplete_moments` (erfc, exp: one by
    one), then a vectorised loop of `switch_terms`, `finish_W` and `_update`; `split_rule` for
    the members `finish_W` flags; the outputs, member by member.  A member's numbers do not
    depend on its block or loop (nor on ``shared``: the same values either way).
    """
    n = spin_axis.shape[0]
    scratch = np.empty((2, ROWS, BLOCK))
    buf, cbuf = scratch[0], scratch[1]  # cbuf: the same rows for the face-switch members, compacted
    flags = np.empty((3, BLOCK), dtype=np.bool_)
    switch, refine, crefine = flags[0], flags[1], flags[2]
    index = np.empty(BLOCK, dtype=np.int64)
    work = np.empty((7, _RULE_NODES.size))  # split_rule's
    # the shared inputs into every column of both blocks; start and flag as run-time values (literal
    # arguments would make numba compile a second specialisation of _gather, ~0.5 s)
    start, first, shared_only = n - n, min(BLOCK, n), n >= 0
    _gather(buf, start, first, spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, shared_only)
    _gather(cbuf, start, first, spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, shared_only)
    copied = _per_member_rows(perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower)
    inaccurate, non_finite = 0, 0
    for start in range(0, n, BLOCK):
        count = min(BLOCK, n - start)
        _gather(buf, start, count, spin_axis, perigee_frame, a, e, rho_p, H_p, H, C_upper, C_lower, mu, not shared_only)
        # (the loops write buf rows themselves: handing buf to an inlined function adds reference
        # counting, which stops the vectoriser)
        def series_loop(e_src, beta_src):
            """The vectorised loop (a closure, which numba inlines; sources: a float or buf's row)."""
            for j in range(count):
                z0, z1, z2 = buf[Row.Z0, j], buf[Row.Z1, j], buf[Row.Z2, j]
                A = (buf[Row.A00, j], buf[Row.A01, j], buf[Row.A02, j], buf[Row.A10, j], buf[Row.A11, j], buf[Row.A12, j],
                     buf[Row.A20, j], buf[Row.A21, j], buf[Row.A22, j])
                # perigee-frame components z_xi = z . xi_p, ... (Eq. 48a)
                zx = A[0] * z0 + A[1] * z1 + A[2] * z2
                zy = A[3] * z0 + A[4] * z1 + A[5] * z2
                zz = A[6] * z0 + A[7] * z1 + A[8] * z2
                e_j, beta_j = _at(e_src, j), _at(beta_src, j)
                K1, K2, bound, switch[j] = series_part(
                    zx, zy, zz, e_j, beta_j, (buf[Row.CU0, j], buf[Row.CU1, j], buf[Row.CU2, j], buf[Row.CU3, j]),
                    (buf[Row.CL0, j], buf[Row.CL1, j], buf[Row.CL2, j], buf[Row.CL3, j]))
                W0, W1, W2, err, refine[j] = finish_W(zx, zy, zz, e_j, beta_j, K1, K2, bound)
                (buf[Row.DH0, j], buf[Row.DH1, j], buf[Row.DH2, j], buf[Row.N0, j], buf[Row.N1, j], buf[Row.N2, j], buf[Row.CHORD, j],
                 buf[Row.ERR, j]) = _update(W0, W1, W2, err, z0, z1, z2, A, buf[Row.SCALE, j], buf[Row.H, j])
                buf[Row.ZX, j], buf[Row.ZY, j], buf[Row.ZZ, j] = zx, zy, zz
                buf[Row.K1, j], buf[Row.K2, j], buf[Row.BOUND, j] = K1, K2, bound

        # shared e (and beta) are constants of the loop: LLVM hoists what depends on them alone
        series_loop(_loop_e(shared, buf[Row.E]), _loop_beta(shared, buf[Row.BETA]))
        m = 0
        for j in range(count):  # compaction
            index[m] = j
            m += switch[j]
        for k in range(m):  # the member's own inputs and its series into column k of cbuf
            j = index[k]
            for row in copied:
                cbuf[row, k] = buf[row, j]
        for k in range(m):  # vectorised: the switch points
            cbuf[Row.X, k], cbuf[Row.D, k] = switch_distance(cbuf[Row.ZX, k], cbuf[Row.ZY, k], cbuf[Row.E, k],
                                                       1.0 if cbuf[Row.ZY, k] >= 0.0 else -1.0)
        for k in range(m):  # erfc, exp: one by one
            cbuf[Row.M0, k], cbuf[Row.M1, k], cbuf[Row.M2, k], cbuf[Row.M3, k], cbuf[Row.M4, k] = incomplete_moments(
                cbuf[Row.X, k], cbuf[Row.BETA, k])
        for k in range(m):  # vectorised
            z0, z1, z2 = cbuf[Row.Z0, k], cbuf[Row.Z1, k], cbuf[Row.Z2, k]
            A = (cbuf[Row.A00, k], cbuf[Row.A01, k], cbuf[Row.A02, k], cbuf[Row.A10, k], cbuf[Row.A11, k], cbuf[Row.A12, k],
                 cbuf[Row.A20, k], cbuf[Row.A21, k], cbuf[Row.A22, k])
            zx, zy, zz, e_k, beta_k = cbuf[Row.ZX, k], cbuf[Row.ZY, k], cbuf[Row.ZZ, k], cbuf[Row.E, k], cbuf[Row.BETA, k]
            c1, c2, extra = switch_terms(
                zx, zy, zz, e_k, (cbuf[Row.CU0, k], cbuf[Row.CU1, k], cbuf[Row.CU2, k], cbuf[Row.CU3, k]),
                (cbuf[Row.CL0, k], cbuf[Row.CL1, k], cbuf[Row.CL2, k], cbuf[Row.CL3, k]), cbuf[Row.D, k],
                (cbuf[Row.M0, k], cbuf[Row.M1, k], cbuf[Row.M2, k], cbuf[Row.M3, k], cbuf[Row.M4, k]))
            W0, W1, W2, err, crefine[k] = finish_W(zx, zy, zz, e_k, beta_k, cbuf[Row.K1, k] + c1, cbuf[Row.K2, k] + c2,
                                                   cbuf[Row.BOUND, k] + extra)
            (cbuf[Row.DH0, k], cbuf[Row.DH1, k], cbuf[Row.DH2, k], cbuf[Row.N0, k], cbuf[Row.N1, k], cbuf[Row.N2, k],
             cbuf[Row.CHORD, k], cbuf[Row.ERR, k]) = _update(W0, W1, W2, err, z0, z1, z2, A, cbuf[Row.SCALE, k], cbuf[Row.H, k])
        for k in range(m):  # back into the block
            j = index[k]
            refine[j] = crefine[k]
            for row in _RESULT_ROWS:
                buf[row, j] = cbuf[row, k]
        for j in range(count):
            if refine[j]:
                W0, W1, W2, err = split_rule(
                    buf[Row.ZX, j], buf[Row.ZY, j], buf[Row.ZZ, j], buf[Row.E, j], buf[Row.BETA, j],
                    (buf[Row.CU0, j], buf[Row.CU1, j], buf[Row.CU2, j], buf[Row.CU3, j]),
                    (buf[Row.CL0, j], buf[Row.CL1, j], buf[Row.CL2, j], buf[Row.CL3, j]), work)
                A = (buf[Row.A00, j], buf[Row.A01, j], buf[Row.A02, j], buf[Row.A10, j], buf[Row.A11, j], buf[Row.A12, j],
                     buf[Row.A20, j], buf[Row.A21, j], buf[Row.A22, j])
                (buf[Row.DH0, j], buf[Row.DH1, j], buf[Row.DH2, j], buf[Row.N0, j], buf[Row.N1, j], buf[Row.N2, j], buf[Row.CHORD, j],
                 buf[Row.ERR, j]) = _update(W0, W1, W2, err, buf[Row.Z0, j], buf[Row.Z1, j], buf[Row.Z2, j], A, buf[Row.SCALE, j],
                                         buf[Row.H, j])
        for j in range(count):  # vectorised: the arcsin series
            buf[Row.ANGLE, j] = 2.0 * asin_series(0.5 * buf[Row.CHORD, j])
        for j in range(count):
            if buf[Row.CHORD, j] >= 2.0 * ASIN_SERIES_MAX:  # large kicks (rare)
                buf[Row.ANGLE, j] = chord_angle(buf[Row.CHORD, j])
        for j in range(count):  # the outputs; integer counts (no floating-point reduction to reorder)
            i = start + j
            for k in range(3):
                delta_h[i, k] = buf[Row.DH0 + k, j]
                z_new[i, k] = buf[Row.N0 + k, j]
            angle, err = buf[Row.ANGLE, j], buf[Row.ERR, j]
            dz_norm[i] = angle
            err_out[i] = err
            inaccurate += err > warn_tol * angle
            # the outputs are bounded (unit vectors, small kicks): their sum is finite iff each is
            total = buf[Row.DH0, j] + buf[Row.DH1, j] + buf[Row.DH2, j] + buf[Row.N0, j] + buf[Row.N1, j] + buf[Row.N2, j] + angle + err
            non_finite += not abs(total) < np.inf
    return inaccurate, non_finite


KICK_THRESHOLD = 1_000  # members (of the call, or of the job: members x passes) from which "auto" compiles
# `_kick_kernel`: ~0.5 ms each as plain Python (~0.5 s) against ~0.5 s of loading from numba's cache in a fresh
# process, ~15 s of compiling once after an install (scripts/bench_kick.py --compile-time)
#: `_kick_kernel`, compiled per kind of ``shared`` (key: its Python type) or run as plain Python (`kick_kernel`)
KICK_KERNEL = Kernel(_kick_kernel, threshold=KICK_THRESHOLD,
                     signatures={kind: _kernel_signature(kind) for kind in _SHARED_KINDS})


def axis_update_kernel(spin_axis, delta_h, H):
    """(spin_axis_new, delta_z_norm) of n members from Delta H (`new_axis`, `chord_angle`); H has n or 1 entries.

    Plain Python (the quadrature path's update: its cost is the quadrature's).
    """
    n = spin_axis.shape[0]
    z_new, dz_norm = np.empty((n, 3)), np.empty(n)
    for i in range(n):
        z0, z1, z2 = spin_axis[i, 0], spin_axis[i, 1], spin_axis[i, 2]
        z_new[i, 0], z_new[i, 1], z_new[i, 2], chord = new_axis(z0, z1, z2, delta_h[i, 0], delta_h[i, 1],
                                                                delta_h[i, 2], H[i if H.shape[0] > 1 else 0])
        dz_norm[i] = chord_angle(chord)
    return z_new, dz_norm
