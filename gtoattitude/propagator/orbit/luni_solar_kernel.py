"""Compiled stepping from mean perigee to mean perigee under J2 + Sun + Moon: ``luni_solar.next_perigee`` as one loop.

The chain of ``luni_solar.next_perigee_arrays`` (the readable numpy reference of the same
step, itself checked against ``next_perigee_reference``, which goes through the public,
checking functions) written on float64 scalars: the J2 mean-anomaly rate about the pole of
date, Brouwer's long-period shifts and the secular J2 step (``j2.long_period_step`` with
``exact_pole``), the Milankovitch vectors, the Sun (``models/sun.py``) and the Moon
(``models/moon.py``) series, their single-averaged rates (``luni_solar.third_body_rates``)
and the Strang splitting of ``luni_solar._step``.  One call steps each member once, or one
orbit through P passes one after the other (the shared orbit of a single satellite: 1000
passes cost one call instead of 1000 chains of ~2000 small numpy calls).

Same formulas in the same order as the reference; the numbers agree with it to rounding
(~1e-15 relative per step; tests/propagator/test_luni_solar_kernel.py over 300 passes),
not bit for bit (numpy's vectorised exp, arcsin and powers round differently from libm).
The kernel is a ``gtoattitude._jit.Kernel``: its plain path runs this source in CPython and
gives the compiled path's bits.

Times: epochs enter as int64 ns of UTC (datetime64[ns]); days from J2000.0 are split into
whole days and a fraction in integer arithmetic (``models.earth.days_since_j2000``), and the
Sun and Moon series take their argument from the epoch floored to microseconds, as there.
Elements: J2 (Kozai) mean, EME2000, SI and rad.
"""

from __future__ import annotations

import numpy as np

from ..._jit import Kernel, helper
from ..._jit import kernel_math as math
from ...constants import AU, J2_EARTH, MU_MOON, MU_SUN, OBLIQUITY_J2000, R_EARTH

_TWO_PI = 2.0 * np.pi
_ARCSEC = np.pi / (180.0 * 3600.0)
_DEG = np.pi / 180.0
_NS_PER_DAY = 86_400_000_000_000
_J2000_NS = int(np.datetime64("2000-01-01T12:00:00", "ns").astype(np.int64))
_J2000_US = int(np.datetime64("2000-01-01T12:00:00", "us").astype(np.int64))
_US_PER_DAY = 86400e6
_US_PER_CENTURY = 36525.0 * 86400e6
_COS_EPS0, _SIN_EPS0 = float(np.cos(OBLIQUITY_J2000)), float(np.sin(OBLIQUITY_J2000))


@helper
def _wrap(x):
    """Angle into [0, 2 pi) (``kepler._wrap``: Python's float modulo is numpy's)."""
    w = x % _TWO_PI
    if w >= _TWO_PI:
        return 0.0 * w
    return w


@helper
def _add_seconds(epoch_ns, dt):
    """epoch + dt s, rounded to the nearest ns (``kepler.seconds_to_timedelta``, half to even)."""
    return epoch_ns + np.int64(np.rint(dt * 1e9))


@helper
def _centuries_ns(epoch_ns):
    """Julian centuries from J2000.0 of a UTC epoch in ns (``j2._pole_of_date`` with ``exact``)."""
    ns = epoch_ns - _J2000_NS
    days = ns // _NS_PER_DAY
    rem = ns - days * _NS_PER_DAY
    return (np.float64(days) + np.float64(rem) / _NS_PER_DAY) / 36525.0


@helper
def _precession(T):
    """Entries of the IAU 1976 precession matrix (``models.earth.precession_entries``), row by row."""
    zeta = (2306.2181 + (0.30188 + 0.017998 * T) * T) * T * _ARCSEC
    theta = (2004.3109 - (0.42665 + 0.041833 * T) * T) * T * _ARCSEC
    z = (2306.2181 + (1.09468 + 0.018203 * T) * T) * T * _ARCSEC
    cz, sz = math.cos(zeta), math.sin(zeta)
    cZ, sZ = math.cos(z), math.sin(z)
    ct, st = math.cos(theta), math.sin(theta)
    ctcZ, ctsZ = ct * cZ, ct * sZ
    return (cz * ctcZ - sz * sZ, -sz * ctcZ - cz * sZ, -st * cZ,
            cz * ctsZ + sz * cZ, -sz * ctsZ + cz * cZ, -st * sZ,
            cz * st, -sz * st, ct)


@helper
def _true_equator(T):
    """Entries of N P, EME2000 -> true equator of date (``models.earth.true_equator_entries``), row by row."""
    F = (93.27191 + 483202.017538 * T) * _DEG
    D = (297.85036 + 445267.111480 * T) * _DEG
    node = (125.04452 - 1934.136261 * T) * _DEG
    arg1 = node  # (0, 0, 0, 0, 1): 18.6 years
    arg2 = 2.0 * F - 2.0 * D + 2.0 * node  # (0, 0, 2, -2, 2): half a year
    dpsi = ((-17.1996 - 0.01742 * T) * math.sin(arg1) + (-1.3187 - 0.00016 * T) * math.sin(arg2)) * _ARCSEC
    deps = ((9.2025 + 0.00089 * T) * math.cos(arg1) + (0.5736 - 0.00031 * T) * math.cos(arg2)) * _ARCSEC
    eps = (84381.448 + (-46.8150 + (-0.00059 + 0.001813 * T) * T) * T) * _ARCSEC
    ce, se = math.cos(eps), math.sin(eps)
    ct, st = math.cos(eps + deps), math.sin(eps + deps)
    cp, sp = math.cos(dpsi), math.sin(dpsi)
    n00, n01, n02 = cp, -sp * ce, -sp * se
    n10, n11, n12 = sp * ct, cp * ct * ce + st * se, cp * ct * se - st * ce
    n20, n21, n22 = sp * st, cp * st * ce - ct * se, cp * st * se + ct * ce
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = _precession(T)
    return (n00 * p00 + n01 * p10 + n02 * p20, n00 * p01 + n01 * p11 + n02 * p21, n00 * p02 + n01 * p12 + n02 * p22,
            n10 * p00 + n11 * p10 + n12 * p20, n10 * p01 + n11 * p11 + n12 * p21, n10 * p02 + n11 * p12 + n12 * p22,
            n20 * p00 + n21 * p10 + n22 * p20, n20 * p01 + n21 * p11 + n22 * p21, n20 * p02 + n21 * p12 + n22 * p22)


@helper
def _to_equator(i, raan, argp, P, back):
    """(i, Omega, omega) in x' = P x (or x = P^T x' if back): ``j2._to_equator_of_date``."""
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = P
    if back:
        p01, p10 = p10, p01
        p02, p20 = p20, p02
        p12, p21 = p21, p12
    ci, si, cO, sO, cw, sw = math.cos(i), math.sin(i), math.cos(raan), math.sin(raan), math.cos(argp), math.sin(argp)
    x, y, z = cw * cO - sw * sO * ci, cw * sO + sw * cO * ci, sw * si
    xi0, xi1, xi2 = p00 * x + p01 * y + p02 * z, p10 * x + p11 * y + p12 * z, p20 * x + p21 * y + p22 * z
    x, y, z = sO * si, -cO * si, ci
    z0, z1, z2 = p00 * x + p01 * y + p02 * z, p10 * x + p11 * y + p12 * z, p20 * x + p21 * y + p22 * z
    i_new = math.atan2(math.hypot(z0, z1), z2)
    raan_new = math.atan2(z0, -z1)
    c_node, s_node = math.cos(raan_new), math.sin(raan_new)
    along = xi0 * c_node + xi1 * s_node
    across = -xi0 * z2 * s_node + xi1 * z2 * c_node + xi2 * (z0 * s_node - z1 * c_node)
    return i_new, raan_new, math.atan2(across, along)


@helper
def _secular_rates(a, e, i, mu):
    """(dOmega/dt, domega/dt, dM/dt) of ``j2.secular_rates`` (J2 and R_EARTH of constants.py)."""
    cos_i = math.cos(i)
    c2 = cos_i * cos_i
    n = math.sqrt(mu / (a * a * a))
    eta2 = 1.0 - e * e
    eta = math.sqrt(eta2)
    p = a * eta2
    rp = R_EARTH / p
    k = 0.75 * n * J2_EARTH * (rp * rp)
    g = 0.5 * J2_EARTH * (rp * rp)
    g2 = g * g * n
    raan_rate = -2.0 * k * cos_i + 0.375 * g2 * cos_i * (
        (-5.0 + 12.0 * eta + 9.0 * eta2) + (-35.0 - 36.0 * eta - 5.0 * eta2) * c2)
    argp_rate = k * (5.0 * c2 - 1.0) + 0.09375 * g2 * (
        -35.0 + 24.0 * eta + 25.0 * eta2 + (90.0 - 192.0 * eta - 126.0 * eta2) * c2
        + (385.0 + 360.0 * eta + 45.0 * eta2) * c2 * c2)
    return raan_rate, argp_rate, n + k * eta * (3.0 * c2 - 1.0)


@helper
def _revolution_averages(e, eta, c, s2, two_w, gamma2p):
    """``j2._revolution_averages``: (de, di, dOmega, dlambda, e dM) averaged over one revolution."""
    beta = e / (1.0 + eta)
    X1 = -e
    X2 = beta * beta * (1.0 + 2.0 * eta)
    X3 = -(beta * beta * beta) * (1.0 + 3.0 * eta)
    K = 3.0 * X2 + 3.0 * e * X1 + e * X3
    X2_over_e = beta * (1.0 + 2.0 * eta) / (1.0 + eta)
    B_avg = 3.0 * s2 * ((beta + X1) + (-(beta * beta * beta) + X3 / 3.0))
    cos_2w, sin_2w = math.cos(two_w), math.sin(two_w)
    mean_de = -0.5 * (eta * eta) * gamma2p * s2 * cos_2w * (3.0 * X2_over_e + 3.0 * X1 + X3)
    mean_di = 0.5 * gamma2p * c * math.sqrt(s2) * cos_2w * K
    mean_draan = 0.5 * gamma2p * c * sin_2w * K
    mean_dlambda = sin_2w * gamma2p * (
        0.25 * (3.0 - 5.0 * c * c) * K + 0.5 * c * K + 0.25 * e * (eta * eta) / (1.0 + eta) * B_avg)
    mean_e_dM = -0.25 * gamma2p * (eta * eta * eta) * sin_2w * B_avg
    return mean_de, mean_di, mean_draan, mean_dlambda, mean_e_dM


@helper
def _long_period_terms(a, e, i, argp):
    """``j2._long_period_terms``: Kozai minus Brouwer mean elements (de, e dM, di, dOmega, dlambda)."""
    c = math.cos(i)
    c2 = c * c
    s2 = 1.0 - c2
    eta2 = 1.0 - e * e
    eta = math.sqrt(eta2)
    ra = R_EARTH / a
    gamma2p = 0.5 * J2_EARTH * (ra * ra) / (eta2 * eta2)
    q = 1.0 - 5.0 * c2
    Q = s2 * (1.0 - 15.0 * c2) / q
    cos_2w, sin_2w = math.cos(2.0 * argp), math.sin(2.0 * argp)
    g8 = 0.125 * gamma2p
    de = g8 * e * eta2 * Q * cos_2w
    di = -g8 * e * e * math.sqrt(s2) * c * (1.0 - 15.0 * c2) / q * cos_2w
    e_dM = g8 * e * eta2 * eta * Q * sin_2w
    d_raan = -g8 * e * e * c * (11.0 + 80.0 * c2 / q + 200.0 * c2 * c2 / (q * q)) * sin_2w
    d_lambda = (g8 * eta2 * eta * Q - 0.5 * g8 * (2.0 + e * e - 11.0 * (2.0 + 3.0 * e * e) * c2
                                                  - 40.0 * (2.0 + 5.0 * e * e) * c2 * c2 / q
                                                  - 400.0 * e * e * c2 * c2 * c2 / (q * q))) * sin_2w + d_raan
    a_de, a_di, a_draan, a_dlambda, a_e_dM = _revolution_averages(e, eta, c, s2, 2.0 * argp, gamma2p)
    return de + a_de, e_dM + a_e_dM, di + a_di, d_raan + a_draan, d_lambda + a_dlambda


@helper
def _lyddane(e, i, raan, argp, M, de, e_dM, di, d_raan, d_lambda):
    """``j2._lyddane``: (e, i, Omega, omega, M) plus the changes, regular as e -> 0 and i -> 0."""
    d1 = (e + de) * math.sin(M) + e_dM * math.cos(M)
    d2 = (e + de) * math.cos(M) - e_dM * math.sin(M)
    M_new = math.atan2(d1, d2)
    e_new = math.hypot(d1, d2)
    sin_half, cos_half = math.sin(0.5 * i), math.cos(0.5 * i)
    d3 = (sin_half + 0.5 * cos_half * di) * math.sin(raan) + sin_half * d_raan * math.cos(raan)
    d4 = (sin_half + 0.5 * cos_half * di) * math.cos(raan) - sin_half * d_raan * math.sin(raan)
    raan_new = math.atan2(d3, d4)
    i_new = 2.0 * math.asin(min(math.hypot(d3, d4), 1.0))
    argp_new = (M + argp + raan + d_lambda) - M_new - raan_new
    return e_new, i_new, raan_new, argp_new, M_new


@helper
def _shift_in_frame(a, e, i, raan, argp, M, sign):
    """``j2._shift_in_frame``: (e, i, Omega, omega, M) in the frame of date plus ``sign`` x the long-period terms."""
    de, e_dM, di, d_raan, d_lambda = _long_period_terms(a, e, i, argp)
    e2, i2, raan2, argp2, M2 = _lyddane(e, i, raan, argp, M, sign * de, sign * e_dM, sign * di, sign * d_raan,
                                        sign * d_lambda)
    d = M2 - M
    return e2, i2, raan2, argp2, M + math.atan2(math.sin(d), math.cos(d))  # keep the revolution count


@helper
def _long_period_step(a, e, i, raan, argp, M, epoch, dt, mu):
    """``j2.long_period_step`` with ``exact_pole``: (e, i, Omega, omega, M, epoch) dt s later."""
    P = _true_equator(_centuries_ns(_add_seconds(epoch, 0.5 * dt)))
    i, raan, argp = _to_equator(i, raan, argp, P, False)
    e, i, raan, argp, M = _shift_in_frame(a, e, i, raan, argp, M, -1.0)
    raan_rate, argp_rate, m_rate = _secular_rates(a, e, i, mu)
    e, i, raan, argp, M = _shift_in_frame(a, e, i, raan + raan_rate * dt, argp + argp_rate * dt, M + m_rate * dt,
                                          1.0)
    i, raan, argp = _to_equator(i, raan, argp, P, True)
    return e, i, _wrap(raan), _wrap(argp), _wrap(M), _add_seconds(epoch, dt)


@helper
def _sun_position(epoch):
    """Geocentric Sun position, m, EME2000 (``models.sun.sun_position``)."""
    us = epoch // 1000 - _J2000_US
    n = np.float64(us) / _US_PER_DAY
    L = (280.460 + 0.9856474 * n) * _DEG
    g = (357.528 + 0.9856003 * n) * _DEG
    lam = L + 1.915 * _DEG * math.sin(g) + 0.020 * _DEG * math.sin(2.0 * g)
    eps = (23.439 - 0.0000004 * n) * _DEG
    R = 1.00014 - 0.01671 * math.cos(g) - 0.00014 * math.cos(2.0 * g)
    sin_lam = math.sin(lam)
    x, y, z = R * math.cos(lam), R * math.cos(eps) * sin_lam, R * math.sin(eps) * sin_lam
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = _precession(n / 36525.0)
    return (AU * (p00 * x + p10 * y + p20 * z), AU * (p01 * x + p11 * y + p21 * z),
            AU * (p02 * x + p12 * y + p22 * z))


@helper
def _moon_position(epoch):
    """Geocentric Moon position, m, EME2000 (``models.moon.moon_position``; the caller checks the years)."""
    T = np.float64(epoch // 1000 - _J2000_US) / _US_PER_CENTURY
    L0 = (218.31617 + (481267.88088 - 1.3972) * T) * _DEG
    l = (134.96292 + 477198.86753 * T) * _DEG  # noqa: E741  (the theory's symbol)
    lp = (357.52543 + 35999.04944 * T) * _DEG
    F = (93.27283 + 483202.01873 * T) * _DEG
    D = (297.85027 + 445267.11135 * T) * _DEG
    dlam = (22640.0 * math.sin(l) + 769.0 * math.sin(2.0 * l) - 4586.0 * math.sin(l - 2.0 * D)
            + 2370.0 * math.sin(2.0 * D) - 668.0 * math.sin(lp) - 412.0 * math.sin(2.0 * F)
            - 212.0 * math.sin(2.0 * l - 2.0 * D) - 206.0 * math.sin(l + lp - 2.0 * D) + 192.0 * math.sin(l + 2.0 * D)
            - 165.0 * math.sin(lp - 2.0 * D) + 148.0 * math.sin(l - lp) - 125.0 * math.sin(D)
            - 110.0 * math.sin(l + lp) - 55.0 * math.sin(2.0 * F - 2.0 * D))
    lam = L0 + dlam * _ARCSEC
    beta = (18520.0 * math.sin(F + (dlam + 412.0 * math.sin(2.0 * F) + 541.0 * math.sin(lp)) * _ARCSEC)
            - 526.0 * math.sin(F - 2.0 * D) + 44.0 * math.sin(l + F - 2.0 * D) - 31.0 * math.sin(-l + F - 2.0 * D)
            - 25.0 * math.sin(-2.0 * l + F) - 23.0 * math.sin(lp + F - 2.0 * D) + 21.0 * math.sin(-l + F)
            + 11.0 * math.sin(-lp + F - 2.0 * D)) * _ARCSEC
    r = (385000.0 - 20905.0 * math.cos(l) - 3699.0 * math.cos(2.0 * D - l) - 2956.0 * math.cos(2.0 * D)
         - 570.0 * math.cos(2.0 * l) + 246.0 * math.cos(2.0 * l - 2.0 * D) - 205.0 * math.cos(lp - 2.0 * D)
         - 171.0 * math.cos(l + 2.0 * D) - 152.0 * math.cos(l + lp - 2.0 * D)) * 1e3
    x, y, z = r * math.cos(beta) * math.cos(lam), r * math.cos(beta) * math.sin(lam), r * math.sin(beta)
    return x, _COS_EPS0 * y - _SIN_EPS0 * z, _SIN_EPS0 * y + _COS_EPS0 * z


@helper
def _third_body(a, e0, e1, e2v, j0, j1, j2v, bx, by, bz, mu_body, mu):
    """``luni_solar.third_body_rates`` of one body: (de/dt (3), dj/dt (3), dM/dt)."""
    d = math.sqrt(bx * bx + by * by + bz * bz)
    hx, hy, hz = bx / d, by / d, bz / d
    u = e0 * hx + e1 * hy + e2v * hz
    w = j0 * hx + j1 * hy + j2v * hz
    e2 = e0 * e0 + e1 * e1 + e2v * e2v
    u2, w2 = u * u, w * w
    K2 = mu_body * a * a / (d * d * d)
    K3 = 15.0 / 16.0 * mu_body * (a * a * a) / (d * d * d * d)
    K4 = 3.0 / 64.0 * mu_body * (a * a * a * a) / (d * d * d * d * d)
    R2 = K2 * (0.25 - 1.5 * e2 + 3.75 * u2 - 0.75 * w2)
    R3 = K3 * u * (-1.0 + 8.0 * e2 - 35.0 / 3.0 * u2 + 5.0 * w2)
    R4 = K4 * (80.0 * e2 * e2 - 700.0 * e2 * u2 + 100.0 * e2 * w2 - 20.0 * e2 + 735.0 * u2 * u2
               - 490.0 * u2 * w2 + 70.0 * u2 + 35.0 * w2 * w2 - 30.0 * w2 + 3.0)
    a_dR_da = 2.0 * R2 + 3.0 * R3 + 4.0 * R4
    dR_de2 = -1.5 * K2 + 8.0 * K3 * u + K4 * (160.0 * e2 - 700.0 * u2 + 100.0 * w2 - 20.0)
    dR_du = (7.5 * K2 * u + K3 * (-1.0 + 8.0 * e2 - 35.0 * u2 + 5.0 * w2)
             + K4 * u * (-1400.0 * e2 + 2940.0 * u2 - 980.0 * w2 + 140.0))
    dR_dw = -1.5 * K2 * w + 10.0 * K3 * u * w + K4 * w * (200.0 * e2 - 980.0 * u2 + 140.0 * w2 - 60.0)
    ge0, ge1, ge2 = 2.0 * dR_de2 * e0 + dR_du * hx, 2.0 * dR_de2 * e1 + dR_du * hy, 2.0 * dR_de2 * e2v + dR_du * hz
    gj0, gj1, gj2 = dR_dw * hx, dR_dw * hy, dR_dw * hz
    scale = 1.0 / (math.sqrt(mu / (a * a * a)) * a * a)
    de0 = scale * ((j1 * ge2 - j2v * ge1) + (e1 * gj2 - e2v * gj1))
    de1 = scale * ((j2v * ge0 - j0 * ge2) + (e2v * gj0 - e0 * gj2))
    de2 = scale * ((j0 * ge1 - j1 * ge0) + (e0 * gj1 - e1 * gj0))
    dj0 = scale * ((j1 * gj2 - j2v * gj1) + (e1 * ge2 - e2v * ge1))
    dj1 = scale * ((j2v * gj0 - j0 * gj2) + (e2v * ge0 - e0 * ge2))
    dj2 = scale * ((j0 * gj1 - j1 * gj0) + (e0 * ge1 - e1 * ge0))
    inv_e2 = 1.0 / e2 if e2 > 0.0 else 0.0 * e2  # M is undefined for e = 0
    dR_de = (1.0 - e2) * inv_e2 * (e0 * ge0 + e1 * ge1 + e2v * ge2) - w * dR_dw
    return de0, de1, de2, dj0, dj1, dj2, -scale * (2.0 * a_dR_da + dR_de)


@helper
def _next_perigee(a, e, i, raan, argp, M, epoch, mu):
    """One step of ``luni_solar.next_perigee_arrays``: (e, i, Omega, omega, epoch, dt) at the next mean perigee."""
    remaining = _TWO_PI - M
    P0 = _true_equator(_centuries_ns(epoch))
    m_rate = _secular_rates(a, e, _to_equator(i, raan, argp, P0, False)[0], mu)[2]
    half = 0.5 * remaining / m_rate
    e, i, raan, argp, M, epoch = _long_period_step(a, e, i, raan, argp, M, epoch, half, mu)
    # Milankovitch vectors of the midpoint: e xi_p, sqrt(1 - e^2) zeta_p (luni_solar.milankovitch_vectors)
    ci, si, cO, sO, cw, sw = math.cos(i), math.sin(i), math.cos(raan), math.sin(raan), math.cos(argp), math.sin(argp)
    eta = math.sqrt(1.0 - e * e)
    e0, e1, e2 = e * (cw * cO - sw * sO * ci), e * (cw * sO + sw * cO * ci), e * (sw * si)
    j0, j1, j2 = eta * (sO * si), eta * (-cO * si), eta * ci
    sx, sy, sz = _sun_position(epoch)
    mx, my, mz = _moon_position(epoch)
    s = _third_body(a, e0, e1, e2, j0, j1, j2, sx, sy, sz, MU_SUN, mu)
    m = _third_body(a, e0, e1, e2, j0, j1, j2, mx, my, mz, MU_MOON, mu)
    dt = remaining / (m_rate + (s[6] + m[6]))
    # the Sun's and Moon's change at the midpoint (luni_solar._step), then J2 for the rest of dt
    e0, e1, e2 = e0 + (s[0] + m[0]) * dt, e1 + (s[1] + m[1]) * dt, e2 + (s[2] + m[2]) * dt
    j0, j1, j2 = j0 + (s[3] + m[3]) * dt, j1 + (s[4] + m[4]) * dt, j2 + (s[5] + m[5]) * dt
    jn = math.sqrt(j0 * j0 + j1 * j1 + j2 * j2)
    z0, z1, z2 = j0 / jn, j1 / jn, j2 / jn
    ez = e0 * z0 + e1 * z1 + e2 * z2
    e0, e1, e2 = e0 - ez * z0, e1 - ez * z1, e2 - ez * z2
    e = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    i = math.atan2(math.hypot(z0, z1), z2)
    raan = math.atan2(z0, -z1)
    n0, n1 = math.cos(raan), math.sin(raan)
    argp = math.atan2((n1 * e2) * z0 + (-(n0 * e2)) * z1 + (n0 * e1 - n1 * e0) * z2, n0 * e0 + n1 * e1)
    M = _wrap(M + (s[6] + m[6]) * dt)
    e, i, raan, argp, M, epoch = _long_period_step(a, e, i, _wrap(raan), _wrap(argp), M, epoch, dt - half, mu)
    return e, i, raan, argp, epoch, dt


def _kernel(a, e, i, raan, argp, M, epoch, mu, out, out_epoch, out_dt):
    """Each member's orbit through out.shape[0] passes: out[k, member] = (e, i, Omega, omega) at pass k + 1."""
    n_passes, n_members = out.shape[0], out.shape[1]
    for m in range(n_members):
        e_m, i_m, raan_m, argp_m, M_m, epoch_m = e[m], i[m], raan[m], argp[m], M[m], epoch[m]
        for k in range(n_passes):
            e_m, i_m, raan_m, argp_m, epoch_m, dt = _next_perigee(a[m], e_m, i_m, raan_m, argp_m, M_m, epoch_m, mu)
            M_m = 0.0 * dt
            out[k, m, 0], out[k, m, 1], out[k, m, 2], out[k, m, 3] = e_m, i_m, raan_m, argp_m
            out_epoch[k, m] = epoch_m
            out_dt[k, m] = dt


THRESHOLD = 2_000
"""Member-passes (of the call, or of the job) from which "auto" compiles: ~0.3 ms each as plain
Python (~0.6 s) against ~0.5 s of loading the kernel from numba's cache."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def perigee_steps(a, e, i, raan, argp, M, epoch, n_passes: int, *, mu: float, path=None):
    """(e, i, Omega, omega (P, N, 4), epochs (P, N) datetime64[ns], dt (P, N) s) of P passes of N orbits.

    Inputs (N,) mean elements (a constant: the third bodies do not change the mean a), epochs
    datetime64[ns] UTC; unchecked (``luni_solar.next_perigee`` checks).  ``path`` as
    ``gtoattitude._jit``'s switch.
    """
    a, e, i, raan, argp, M = (np.array(x, dtype=np.float64, order="C").reshape(-1) for x in (a, e, i, raan, argp, M))
    ns = np.ascontiguousarray(np.asarray(epoch, dtype="datetime64[ns]").astype(np.int64)).reshape(-1)
    n = a.shape[0]
    out, out_epoch, out_dt = np.empty((n_passes, n, 4)), np.empty((n_passes, n), np.int64), np.empty((n_passes, n))
    _KERNEL.pick(n * n_passes, path=path)(a, e, i, raan, argp, M, ns, float(mu), out, out_epoch, out_dt)
    return out, out_epoch.astype("datetime64[ns]"), out_dt
