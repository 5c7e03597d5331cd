"""Compiled per-member pass geometry: mean -> osculating, perigee frame, geodetic perigee, Sun and shadow.

The attitude-independent part of ``pass_geometry.next_pass_geometry`` after the step to the
mean perigee, for each member on its own orbit, as one loop over the members instead of
~300 numpy calls on (N,) arrays (each a pass over memory):

1. the osculating elements of the mean ones: ``j2.mean_to_osculating`` (Brouwer/Kozai
   short-period map about the year-binned pole of date, the energy-integral a) and, with the
   Sun and Moon, ``luni_solar.mean_to_osculating`` (their short-period part of 1/a at the J2
   osculating position); the perigee frame A (Eq. 59b);
2. the actual perigee r_p xi_p, its WGS 84 latitude, longitude and height (``models.earth``:
   R3(GMST) P of EME2000, Bowring's 4 iterations);
3. the Sun (``models.sun.sun_position``), its direction, the local solar time
   (``models.earth.local_solar_time``) and the conical shadow at the perigee
   (``models.sun.in_eclipse``).

The numpy functions named are the readable reference; the two agree to rounding
(tests/propagator/test_geometry_kernel.py), not bit for bit (numpy's vectorised powers and
inverse trigonometric functions round differently from libm).  A ``gtoattitude._jit.Kernel``:
plain and compiled give the same bits, and each member's result depends on its inputs alone.
Elements mean in, osculating out, EME2000; epochs UTC int64 ns; SI and rad (local solar time h).
"""

from __future__ import annotations

import numpy as np

from ..._jit import Kernel, helper
from ..._jit import kernel_math as math
from ...constants import FLATTENING_EARTH, J2_EARTH, MU_MOON, MU_SUN, OBLIQUITY_J2000, R_EARTH
from ..orbit.luni_solar_kernel import _lyddane, _moon_position, _precession, _revolution_averages, _sun_position, \
    _to_equator, _true_equator, _wrap
from ..torques.integrals_kernel import _earth_fixed, _kepler, _shadow

_NS_PER_DAY = 86_400_000_000_000
_J2000_NS = int(np.datetime64("2000-01-01T12:00:00", "ns").astype(np.int64))
_E2 = FLATTENING_EARTH * (2.0 - FLATTENING_EARTH)
_B = R_EARTH * (1.0 - FLATTENING_EARTH)
_EP2 = _E2 / (1.0 - _E2)
_TAN_EPS0 = float(np.tan(OBLIQUITY_J2000))
_COS_EPS0, _SIN_EPS0 = float(np.cos(OBLIQUITY_J2000)), float(np.sin(OBLIQUITY_J2000))
OUTPUTS = ("a", "e", "i", "raan", "argp", "mean_anomaly", "altitude", "latitude", "longitude", "local_solar_time",
           "sun_x", "sun_y", "sun_z", "eclipse")
"""Columns of the kernel's scalar output, in order (the perigee frame and the perigee position apart)."""


@helper
def _year_centuries(epoch):
    """Julian centuries of the whole Julian year from J2000 nearest to the epoch (``j2._pole_of_date`` without
    ``exact``: the pole there, ``_true_equator`` of this, is the same for every epoch of the year bin)."""
    ns = epoch - _J2000_NS
    days = ns // _NS_PER_DAY
    return np.rint(np.float64(days) / 365.25) * 365.25 / 36525.0


@helper
def _true_from_eccentric(E, e):
    b = e / (1.0 + math.sqrt(1.0 - e * e))
    return E + 2.0 * math.atan2(b * math.sin(E), 1.0 - b * math.cos(E))


@helper
def _short_period_angles(e, i, argp, M):
    """The parts of ``_short_period_from`` that do not depend on a (shared by two a's of one orbit)."""
    E = _kepler(M, e)
    f = _true_from_eccentric(E, e)
    c = math.cos(i)
    c2 = c * c
    s2 = 1.0 - c2
    eta2 = 1.0 - e * e
    eta = math.sqrt(eta2)
    cos_f, sin_f = math.cos(f), math.sin(f)
    a_r = (1.0 + e * cos_f) / eta2
    two_w = 2.0 * argp
    c2wf2 = math.cos(two_w + 2.0 * f)
    phi = f - M + e * sin_f
    sin_wf, sin_w3f = math.sin(two_w + f), math.sin(two_w + 3.0 * f)
    cos_wf, cos_w3f = math.cos(two_w + f), math.cos(two_w + 3.0 * f)
    S = 3.0 * math.sin(two_w + 2.0 * f) + 3.0 * e * sin_wf + e * sin_w3f
    C = 3.0 * c2wf2 + 3.0 * e * cos_wf + e * cos_w3f
    poly = 3.0 * cos_f + 3.0 * e * (cos_f * cos_f) + e * e * (cos_f * cos_f * cos_f)
    ar_eta2 = (a_r * eta) * (a_r * eta)
    B = 2.0 * (3.0 * c2 - 1.0) * (ar_eta2 + a_r + 1.0) * sin_f + 3.0 * s2 * (
        (-ar_eta2 - a_r + 1.0) * sin_wf + (ar_eta2 + a_r + 1.0 / 3.0) * sin_w3f)
    return c, c2, s2, eta2, eta, a_r, two_w, c2wf2, phi, S, C, poly, cos_wf, cos_w3f, B, math.sin(i)


@helper
def _short_period_from(a, e, i, raan, argp, M, angles):
    """``j2._short_period_map`` on one orbit (J2 and R_EARTH of constants.py) from its a-free ``angles``
    (``_short_period_angles``): osculating (a, e, i, Omega, omega, M)."""
    c, c2, s2, eta2, eta, a_r, two_w, c2wf2, phi, S, C, poly, cos_wf, cos_w3f, B, si = angles
    ra = R_EARTH / a
    gamma2 = 0.5 * J2_EARTH * (ra * ra)
    gamma2p = gamma2 / (eta2 * eta2)
    a_r3 = a_r * a_r * a_r
    da = a * gamma2 * ((3.0 * c2 - 1.0) * (a_r3 - 1.0 / (eta * eta * eta)) + 3.0 * s2 * a_r3 * c2wf2)
    de = 0.5 * eta2 * (
        gamma2 / (eta2 * eta2 * eta2) * ((3.0 * c2 - 1.0) * (e * eta + e / (1.0 + eta) + poly)
                                         + 3.0 * s2 * (e + poly) * c2wf2)
        - gamma2p * s2 * (3.0 * cos_wf + cos_w3f))
    di = 0.5 * gamma2p * c * math.sqrt(s2) * C
    d_lambda = 0.25 * gamma2p * (-6.0 * (1.0 - 5.0 * c2) * phi + (3.0 - 5.0 * c2) * S) - 0.5 * gamma2p * c * (
        6.0 * phi - S)
    e_dM = -0.25 * gamma2p * (eta * eta * eta) * B
    d_lambda = d_lambda + 0.25 * gamma2p * e * eta2 / (1.0 + eta) * B
    d_raan = -0.5 * gamma2p * c * (6.0 * phi - S)
    avg_de, avg_di, avg_draan, avg_dlambda, avg_e_dM = _revolution_averages(e, eta, c, s2, two_w, gamma2p)
    e_new, i_new, raan_new, argp_new, M_new = _lyddane(e, i, raan, argp, M, de - avg_de, e_dM - avg_e_dM,
                                                       di - avg_di, d_raan - avg_draan, d_lambda - avg_dlambda)
    # the energy-integral a (``j2._energy_semi_major_axis``, two refinements)
    a_osc = a + da
    E_osc = _kepler(M_new, e_new)
    f_osc = _true_from_eccentric(E_osc, e_new)
    sin_lat = math.sin(i_new) * math.sin(argp_new + f_osc)
    inv_mean = 1.0 / a + 2.0 * (0.5 * J2_EARTH * (R_EARTH * R_EARTH) / (a * a * a * eta2 * eta)
                                * (1.0 - 1.5 * (si * si)))
    for _ in range(2):
        r = a_osc * (1.0 - e_new * math.cos(E_osc))
        a_osc = 1.0 / (inv_mean - 2.0 * (-J2_EARTH * (R_EARTH * R_EARTH) / (r * r * r)
                                         * (1.5 * sin_lat * sin_lat - 0.5)))
    return a_osc, e_new, i_new, raan_new, argp_new, M_new


@helper
def _j2_osculating(a, e, equator, M, P, angles):
    """``j2.mean_to_osculating``: (a, e, i, Omega, omega, M) osculating, angles wrapped as ``KeplerElements``.

    ``equator``: (i, Omega, omega) on the equator of the year-binned pole ``P`` (``_to_equator``);
    ``angles``: ``_short_period_angles`` of them.
    """
    i1, raan1, argp1 = equator
    a2, e2, i2, raan2, argp2, M2 = _short_period_from(a, e, i1, raan1, argp1, M, angles)
    i3, raan3, argp3 = _to_equator(i2, raan2, argp2, P, True)
    return a2, e2, i3, _wrap(raan3), _wrap(argp3), _wrap(M2)


@helper
def _frame(i, raan, argp):
    """Rows xi_p, eta_p, zeta_p of the perigee frame (``kepler.perigee_frame``), 9 entries."""
    ci, si, cO, sO, cw, sw = math.cos(i), math.sin(i), math.cos(raan), math.sin(raan), math.cos(argp), math.sin(argp)
    return (cw * cO - sw * sO * ci, cw * sO + sw * cO * ci, sw * si,
            -sw * cO - cw * sO * ci, -sw * sO + cw * cO * ci, cw * si,
            sO * si, -cO * si, ci)


@helper
def _position(a, e, i, raan, argp, M):
    """Position (``kepler.state_vectors``' r), m, EME2000."""
    E = _kepler(M, e)
    x, y = a * (math.cos(E) - e), a * math.sqrt(1.0 - e * e) * math.sin(E)
    A = _frame(i, raan, argp)
    return x * A[0] + y * A[3], x * A[1] + y * A[4], x * A[2] + y * A[5]


@helper
def _third_body_r(a, e, i, raan, argp, rx, ry, rz, bx, by, bz, mu_body):
    """2 (<R_3> - R_3(r)) / mu * mu of one body (``luni_solar._short_period_inverse_a`` before / mu)."""
    A = _frame(i, raan, argp)
    eta = math.sqrt(1.0 - e * e)
    e0, e1, e2v = e * A[0], e * A[1], e * A[2]
    j0, j1, j2v = eta * A[6], eta * A[7], eta * A[8]
    d = math.sqrt(bx * bx + by * by + bz * bz)
    hx, hy, hz = bx / d, by / d, bz / d
    u, w = e0 * hx + e1 * hy + e2v * hz, j0 * hx + j1 * hy + j2v * hz
    ee = e0 * e0 + e1 * e1 + e2v * e2v
    u2, w2 = u * u, w * w
    mean_R = (mu_body * a * a / (d * d * d) * (0.25 - 1.5 * ee + 3.75 * u2 - 0.75 * w2)
              + 15.0 / 16.0 * mu_body * (a * a * a) / (d * d * d * d) * u * (-1.0 + 8.0 * ee - 35.0 / 3.0 * u2
                                                                            + 5.0 * w2)
              + 3.0 / 64.0 * mu_body * (a * a * a * a) / (d * d * d * d * d) * (
                  80.0 * ee * ee - 700.0 * ee * u2 + 100.0 * ee * w2 - 20.0 * ee + 735.0 * u2 * u2
                  - 490.0 * u2 * w2 + 70.0 * u2 + 35.0 * w2 * w2 - 30.0 * w2 + 3.0))
    qx, qy, qz = bx - rx, by - ry, bz - rz
    here = mu_body * (1.0 / math.sqrt(qx * qx + qy * qy + qz * qz) - 1.0 / d - (rx * bx + ry * by + rz * bz)
                      / (d * d * d))
    return 2.0 * (mean_R - here)


@helper
def _write_pass(m, t, oa, oe, oi, oraan, oargp, oM, sx, sy, sz, out, frame, r_perigee):
    """Row m of the outputs from the osculating elements at the pass (epoch t, UTC ns) and the Sun (m, EME2000):
    the perigee frame A, the actual perigee, its geodetic coordinates, the Sun's direction, local solar time
    and the shadow there."""
    A, px, py, pz = _perigee_point(oa, oe, oi, oraan, oargp)
    alt, lat, lon, hours = _earth_fixed_point(t, px, py, pz, sx, sy, sz)
    _store(m, A, px, py, pz, (oa, oe, oi, oraan, oargp, oM, alt, lat, lon, hours), sx, sy, sz, out, frame, r_perigee)


@helper
def _perigee_point(oa, oe, oi, oraan, oargp):
    """The perigee frame A (9 entries) and the actual perigee r_p xi_p, m, EME2000."""
    A = _frame(oi, oraan, oargp)
    rp = oa * (1.0 - oe)
    return A, rp * A[0], rp * A[1], rp * A[2]


@helper
def _earth_fixed_point(t, px, py, pz, sx, sy, sz):
    """(altitude, latitude, longitude, local solar time h) of the perigee p at epoch t with the Sun s."""
    # geodetic perigee: R3(GMST) P, then Bowring (``models.earth.ecef_to_geodetic``)
    T, theta = _earth_fixed(t)
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = _precession(T)
    qx, qy, qz = p00 * px + p01 * py + p02 * pz, p10 * px + p11 * py + p12 * pz, p20 * px + p21 * py + p22 * pz
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = c * qx + s * qy, c * qy - s * qx, qz
    p = math.hypot(x, y)
    u0, w0 = (1.0 - FLATTENING_EARTH) * p, z
    h = math.hypot(u0, w0)
    cos_b, sin_b = (u0 / h, w0 / h) if h != 0.0 else (1.0, 0.0)
    u, w, cos_lat, sin_lat = 0.0, 0.0, 1.0, 0.0
    for _ in range(4):
        u, w = p - _E2 * R_EARTH * (cos_b * cos_b * cos_b), z + _EP2 * _B * (sin_b * sin_b * sin_b)
        h = math.hypot(u, w)
        cos_lat, sin_lat = (u / h, w / h) if h != 0.0 else (1.0, 0.0)
        u1, w1 = cos_lat, (1.0 - FLATTENING_EARTH) * sin_lat
        h = math.hypot(u1, w1)
        cos_b, sin_b = (u1 / h, w1 / h) if h != 0.0 else (1.0, 0.0)
    lat = math.atan2(w, u)
    alt = p * cos_lat + z * sin_lat - R_EARTH * math.sqrt(1.0 - _E2 * (sin_lat * sin_lat))
    lon = math.atan2(y, x)
    # local solar time, from the Sun's RA on the J2000 ecliptic
    d = math.sqrt(sx * sx + sy * sy + sz * sz)
    ux, uy = sx / d, sy / d
    ra = math.atan2(uy, ux)
    dec = math.atan(math.sin(ra) * _TAN_EPS0)
    vx, vy, vz = math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)
    qx, qy = p00 * vx + p01 * vy + p02 * vz, p10 * vx + p11 * vy + p12 * vz
    sun_lon = math.atan2(c * qy - s * qx, c * qx + s * qy)
    hours = (12.0 + (lon - sun_lon) * (12.0 / math.pi)) % 24.0
    if hours >= 24.0:
        hours = 0.0 * hours
    return alt, lat, lon, hours


@helper
def _store(m, A, px, py, pz, row, sx, sy, sz, out, frame, r_perigee):
    """Row m: frame[m] = A, r_perigee[m] = p, out[m] = the 10 values ``row`` (``OUTPUTS`` a .. local_solar_time),
    the Sun's direction and the conical shadow at p."""
    for k in range(9):
        frame[m, k // 3, k % 3] = A[k]
    r_perigee[m, 0], r_perigee[m, 1], r_perigee[m, 2] = px, py, pz
    for k in range(10):
        out[m, k] = row[k]
    d = math.sqrt(sx * sx + sy * sy + sz * sz)
    out[m, 10], out[m, 11], out[m, 12] = sx / d, sy / d, sz / d
    out[m, 13] = 1.0 if _shadow(px, py, pz, sx, sy, sz, True) < 1.0 else 0.0


def _kernel(a, e, i, raan, argp, M, epoch, mu, luni_solar, j2, out, frame, r_perigee):
    """Per member m: out[m] (columns ``OUTPUTS``), frame[m] (3, 3), r_perigee[m] (3,)."""
    if a.shape[0] == 0:
        return
    year = _year_centuries(epoch[0])
    P = _true_equator(year)  # the year-binned pole, computed again only when a member's bin differs
    for m in range(a.shape[0]):
        t = epoch[m]
        sx, sy, sz = _sun_position(t)
        if j2 or luni_solar:
            if _year_centuries(t) != year:
                year = _year_centuries(t)
                P = _true_equator(year)
            equator = _to_equator(i[m], raan[m], argp[m], P, False)
            angles = _short_period_angles(e[m], equator[0], equator[2], M[m])
        if luni_solar:  # the J2 osculating position, the third bodies' short-period 1/a there, then J2 again
            oa, oe, oi, oraan, oargp, oM = _j2_osculating(a[m], e[m], equator, M[m], P, angles)
            rx, ry, rz = _position(oa, oe, oi, oraan, oargp, oM)
            mx, my, mz = _moon_position(t)
            correction = (_third_body_r(a[m], e[m], i[m], raan[m], argp[m], rx, ry, rz, sx, sy, sz, MU_SUN) / mu
                          + _third_body_r(a[m], e[m], i[m], raan[m], argp[m], rx, ry, rz, mx, my, mz, MU_MOON) / mu)
            oa, oe, oi, oraan, oargp, oM = _j2_osculating(1.0 / (1.0 / a[m] + correction), e[m], equator, M[m], P,
                                                          angles)
        elif j2:
            oa, oe, oi, oraan, oargp, oM = _j2_osculating(a[m], e[m], equator, M[m], P, angles)
        else:
            oa, oe, oi, oraan, oargp, oM = a[m], e[m], i[m], raan[m], argp[m], M[m]
        _write_pass(m, t, oa, oe, oi, oraan, oargp, oM, sx, sy, sz, out, frame, r_perigee)


THRESHOLD = 500
"""Member-passes (of the call, or of the job) from which "auto" compiles: ~1-2.5 ms each as plain Python
(with the Sun and Moon) against ~0.5 s of loading from numba's cache."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def member_geometry(a, e, i, raan, argp, M, epoch, *, mu: float, luni_solar: bool, j2: bool, path=None):
    """(columns of ``OUTPUTS`` (N, 14), perigee frames (N, 3, 3), perigee positions (N, 3)) of N mean orbits.

    Inputs (N,) J2 mean elements (EME2000) and datetime64[ns] UTC epochs; trusted (the caller
    checks the osculating result).  Sun x, y, z: the unit Sun direction; eclipse 1.0 / 0.0.
    """
    a, e, i, raan, argp, M = (np.array(x, dtype=np.float64, order="C").reshape(-1) for x in (a, e, i, raan, argp, M))
    ns = np.ascontiguousarray(np.asarray(epoch, dtype="datetime64[ns]").astype(np.int64)).reshape(-1)
    n = a.shape[0]
    out, frame, r_perigee = np.empty((n, len(OUTPUTS))), np.empty((n, 3, 3)), np.empty((n, 3))
    _KERNEL.pick(n, path=path)(a, e, i, raan, argp, M, ns, float(mu), bool(luni_solar), bool(j2), out, frame,
                               r_perigee)
    return out, frame, r_perigee
