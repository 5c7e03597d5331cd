"""Compiled orbit parts of the solar-pressure and magnetic impulses: one loop over the passes.

``between_passes.revolution_integrals_reference`` (numpy over all passes and nodes at once) is
the readable reference; this loop computes the same integrals per pass without its
(passes, 2048, 3) temporaries and its per-call ppigrf evaluation:

* **W = int P nu dt** (``solar_pressure.pressure_impulse``): the midpoint rule in time with
  K = ``n_shadow_nodes`` nodes over the arc, grouped in cells of :data:`CELL` nodes.  A cell
  whose centre is farther from the Earth's shadow than the satellite can move in half a cell
  (the clearance below, 1-Lipschitz in the position, against v_perigee x half the cell's
  time plus :data:`CLEARANCE_MARGIN`) is lit at every node (nu = 1), and its nodes' P(d) are
  replaced by CELL x P at the centre (P varies by < 1e-3 over a revolution: the change is
  < 1e-7 of W, 1.3e-8 measured for MARECS-A, tests/propagator/test_integrals_kernel.py); a cell
  as deep in the umbra adds nothing (nu = 0 at every node); every other cell is summed node by
  node with the conical (or cylindrical) shadow, on the nodes of the reference.  Clearance:
  a line from the satellite r to a point of the Sun's disc meets the Earth's ball only if
  r . s < R_E and |r_perp| < R_lit = (R_E + t R_sun) / (1 - t), t = (R_E + r_apogee) /
  (d_sun - R_sun - r_apogee) (the line's transverse offset is affine along it), so
  max(r . s - R_E, |r_perp| - R_lit) > 0 is lit in both shadow models.
* **int B dt, int B B^T dt** (``between_passes.field_integrals``): the same Gauss-Legendre
  nodes in the true anomaly; the IGRF-14 field at each node (Schmidt semi-normalised Legendre
  functions by the recursion of ppigrf's ``get_legendre`` to degree 13, Gauss coefficients of
  ``models.magnetic`` at the node's 10-day coefficient date, the Earth-fixed frame R3(GMST) P
  of ``models/earth.py`` at the node's epoch).

Agreement with the reference: rounding for the field (1e-13 relative) and < 1e-7 relative for
W (tests/propagator/test_integrals_kernel.py).  Kepler's equation at the nodes by Newton from the
neighbouring node's E (``_kepler_from``), the full solve where that does not converge.  A ``gtoattitude._jit.Kernel``: plain and
compiled give the same bits.  Positions EME2000, epochs UTC (int64 ns), SI.
"""

from __future__ import annotations

import numpy as np

from ..._jit import Kernel, helper
from ..._jit import kernel_math as math
from ...constants import AU, R_EARTH, R_SUN
from ..orbit.luni_solar_kernel import _precession

CELL = 16
"""Shadow nodes per cell of the lit-cell shortcut (n_shadow_nodes not a multiple: cells of 1 node)."""
CLEARANCE_MARGIN = 10e3
"""m added to the motion bound of a cell (rounding of the conical model's angles: < 1 m)."""
_TWO_PI = 2.0 * np.pi
_NS_PER_DAY = 86_400_000_000_000
_J2000_NS = int(np.datetime64("2000-01-01T12:00:00", "ns").astype(np.int64))
_RE_KM = 6371.2  # ppigrf's RE, km (the IGRF reference radius)
_N_MAX = 13


@helper
def _e_minus_sin_e(E):
    """``kepler._e_minus_sin_e`` on one value."""
    if abs(E) < 0.5:
        E2 = E * E
        series = E * E2 / 6.0
        term = series
        for k in range(1, 8):
            term = -term * E2 / ((2 * k + 2) * (2 * k + 3))
            series = series + term
        return series
    return E - math.sin(E)


@helper
def _kepler(M, e):
    """``kepler.solve_kepler`` on one value (Newton from the right of the root, same stopping rule)."""
    M_red = M - _TWO_PI * np.rint(M / _TWO_PI)
    m = abs(M_red)
    one_minus_e = 1.0 - e
    E = min(m + e, math.pi)
    for _ in range(60):
        s = math.sin(0.5 * E)
        step = (one_minus_e * E + e * _e_minus_sin_e(E) - m) / (one_minus_e + 2.0 * e * (s * s))
        E = E - step
        if not abs(step) > 1e-15 * max(1.0, E):
            break
    if M_red < 0.0:
        E = -E
    return E + (M - M_red)


@helper
def _shadow(rx, ry, rz, sx, sy, sz, conical):
    """``sun.shadow_function`` at one position r with the Sun at s (m, EME2000)."""
    if not conical:
        d = math.sqrt(sx * sx + sy * sy + sz * sz)
        ux, uy, uz = sx / d, sy / d, sz / d
        along = rx * ux + ry * uy + rz * uz
        px, py, pz = rx - along * ux, ry - along * uy, rz - along * uz
        if along < 0.0 and math.sqrt(px * px + py * py + pz * pz) < R_EARTH:
            return 0.0
        return 1.0
    tx, ty, tz = sx - rx, sy - ry, sz - rz
    d_sun = math.sqrt(tx * tx + ty * ty + tz * tz)
    d_body = math.sqrt(rx * rx + ry * ry + rz * rz)
    a = math.asin(R_SUN / d_sun)
    b = math.asin(min(R_EARTH / d_body, 1.0))
    cos_c = (-rx * tx - ry * ty - rz * tz) / (d_body * d_sun)
    c = math.acos(min(max(cos_c, -1.0), 1.0))
    if c >= a + b:
        return 1.0
    if c <= a - b:
        return 1.0 - (b / a) * (b / a)
    if c <= b - a:
        return 0.0
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(a * a - x * x, 0.0))
    area = (a * a * math.acos(min(max(x / a, -1.0), 1.0)) + b * b * math.acos(min(max((c - x) / b, -1.0), 1.0))
            - c * y)
    return min(max(1.0 - area / (math.pi * a * a), 0.0), 1.0)


@helper
def _kepler_from(M, e, E0):
    """E solving M = E - e sin E by Newton from the guess E0 (a neighbouring node's E, advanced to first
    order); ``_kepler`` if 12 steps do not converge.  g and g' in ``_kepler``'s cancellation-free form."""
    one_minus_e = 1.0 - e
    E = E0
    for _ in range(12):
        s = math.sin(0.5 * E)
        step = (one_minus_e * E + e * _e_minus_sin_e(E) - M) / (one_minus_e + 2.0 * e * (s * s))
        E = E - step
        if not abs(step) > 1e-15 * max(1.0, abs(E)):
            return E
    return _kepler(M, e)


@helper
def _pressure_sum(a, e, A, sun, arc, T, n_nodes, cell, conical, mu, pressure_1au):
    """Sum over the arc's K time nodes of P(d) nu (the midpoint rule of ``pressure_impulse`` without T / K)."""
    eta = math.sqrt(1.0 - e * e)
    sx, sy, sz = sun[0], sun[1], sun[2]
    d_sun = math.sqrt(sx * sx + sy * sy + sz * sz)
    ux, uy, uz = sx / d_sun, sy / d_sun, sz / d_sun
    r_apogee = a * (1.0 + e)
    t = (R_EARTH + r_apogee) / (d_sun - R_SUN - r_apogee)
    r_lit = (R_EARTH + t * R_SUN) / (1.0 - t)
    v_max = math.sqrt(mu * (1.0 + e) / (a * (1.0 - e)))
    half_time = 0.5 * cell * arc * T / n_nodes
    r_perigee = a * (1.0 - e)
    total = 0.0
    E = 0.0
    M_previous = 0.0
    for c in range(n_nodes // cell):
        M = -_TWO_PI * arc * (c * cell + 0.5 * cell) / n_nodes
        E = _kepler(M, e) if c == 0 else _kepler_from(M, e, E + (M - M_previous) / (1.0 - e * math.cos(E)))
        M_previous = M
        x, y = a * (math.cos(E) - e), a * eta * math.sin(E)
        rx, ry, rz = x * A[0, 0] + y * A[1, 0], x * A[0, 1] + y * A[1, 1], x * A[0, 2] + y * A[1, 2]
        along = rx * ux + ry * uy + rz * uz
        px, py, pz = rx - along * ux, ry - along * uy, rz - along * uz
        perp = math.sqrt(px * px + py * py + pz * pz)
        # the farthest the satellite gets from r within half a cell: at most the speed at the least radius
        # it can reach in that time (at most v_perigee x the time closer) times the time
        r_least = max(r_perigee, math.sqrt(rx * rx + ry * ry + rz * rz) - v_max * half_time)
        bound = 1.01 * math.sqrt(mu * (2.0 / r_least - 1.0 / a)) * half_time + CLEARANCE_MARGIN
        if max(along - R_EARTH, perp - r_lit) > bound:  # lit at every node of the cell (module notes)
            dx, dy, dz = sx - rx, sy - ry, sz - rz
            ratio = AU / math.sqrt(dx * dx + dy * dy + dz * dz)
            total += cell * (pressure_1au * (ratio * ratio))
            continue
        # in the umbra at every node: each line to the Sun's disc crosses the plane r . s = 0 within
        # perp + t R_sun of the axis, t = x / (x + d_sun - R_sun), x = -r . s > 0 (module notes)
        if min(-along, R_EARTH - perp - (-along) / (-along + d_sun - R_SUN) * R_SUN) > bound:
            continue
        E_node = E
        M_node = M
        for k in range(c * cell, (c + 1) * cell):
            M_k = -_TWO_PI * arc * (k + 0.5) / n_nodes
            E_node = _kepler_from(M_k, e, E_node + (M_k - M_node) / (1.0 - e * math.cos(E_node)))
            M_node = M_k
            x, y = a * (math.cos(E_node) - e), a * eta * math.sin(E_node)
            rx, ry, rz = x * A[0, 0] + y * A[1, 0], x * A[0, 1] + y * A[1, 1], x * A[0, 2] + y * A[1, 2]
            nu = _shadow(rx, ry, rz, sx, sy, sz, conical)
            dx, dy, dz = sx - rx, sy - ry, sz - rz
            ratio = AU / math.sqrt(dx * dx + dy * dy + dz * dz)
            total += pressure_1au * (ratio * ratio) * nu
    return total


@helper
def _earth_fixed(epoch):
    """(T, GMST) of a UTC epoch in ns: Julian centuries from J2000.0 and ``models.earth.gmst``, rad."""
    ns = epoch - _J2000_NS
    days = ns // _NS_PER_DAY
    fraction = np.float64(ns - days * _NS_PER_DAY) / _NS_PER_DAY
    T = (np.float64(days) + fraction) / 36525.0
    seconds = 67310.54841 + 86400.0 * fraction + T * (8640184.812866 + T * (0.093104 - 6.2e-6 * T))
    return T, (seconds % 86400.0) * (_TWO_PI / 86400.0)


@helper
def _igrf(rx, ry, rz, epoch, g, h, S, P, dP):
    """IGRF field (T, EME2000) at r (m, EME2000) and a UTC epoch (ns), Gauss coefficients g, h (nT, [n, m])."""
    T, theta = _earth_fixed(epoch)
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = _precession(T)
    qx, qy, qz = p00 * rx + p01 * ry + p02 * rz, p10 * rx + p11 * ry + p12 * rz, p20 * rx + p21 * ry + p22 * rz
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = c * qx + s * qy, c * qy - s * qx, qz
    rn = math.sqrt(x * x + y * y + z * z)
    colat = math.acos(min(max(z / rn, -1.0), 1.0))
    lon = math.atan2(y, x)
    st, ct = math.sin(colat), math.cos(colat)
    # Legendre functions (Gauss normalisation; Schmidt's factors S below), ppigrf's recursion
    P[0, 0], dP[0, 0] = 1.0, 0.0
    for n in range(1, _N_MAX + 1):
        for m in range(n + 1):
            if n == m:
                P[n, n] = st * P[n - 1, m - 1]
                dP[n, n] = st * dP[n - 1, m - 1] + ct * P[n - 1, n - 1]
            elif n == 1:
                P[n, m] = ct * P[n - 1, m]
                dP[n, m] = ct * dP[n - 1, m] - st * P[n - 1, m]
            else:
                K = ((n - 1) * (n - 1) - m * m) / ((2.0 * n - 1.0) * (2.0 * n - 3.0))
                P[n, m] = ct * P[n - 1, m] - K * P[n - 2, m]
                dP[n, m] = ct * dP[n - 1, m] - st * P[n - 1, m] - K * dP[n - 2, m]
    ratio = _RE_KM / (rn / 1e3)
    power = ratio * ratio  # (RE / r)^(n + 2) from n = 0
    br, bt, bp = 0.0, 0.0, 0.0
    c1, s1 = math.cos(lon), math.sin(lon)
    for n in range(1, _N_MAX + 1):
        power = power * ratio
        sr, st_sum, sp = 0.0, 0.0, 0.0
        cm, sm = 1.0, 0.0  # cos(m lon), sin(m lon) by the angle-addition recurrence
        for m in range(n + 1):
            if m > 0:
                cm, sm = cm * c1 - sm * s1, sm * c1 + cm * s1
            pnm, dpnm = S[n, m] * P[n, m], S[n, m] * dP[n, m]
            gc = g[n, m] * cm + h[n, m] * sm
            sr += pnm * gc
            st_sum += dpnm * gc
            if m > 0:
                p_over_s = pnm / st if st != 0.0 else dpnm * ct
                sp += m * p_over_s * (-g[n, m] * sm + h[n, m] * cm)
        br += power * (n + 1) * sr
        bt -= power * st_sum
        bp -= power * sp
    cp, sph = c1, s1
    ex = br * st * cp + bt * ct * cp - bp * sph
    ey = br * st * sph + bt * ct * sph + bp * cp
    ez = br * ct - bt * st
    # Earth-fixed -> EME2000: P^T R3(GMST)^T
    qx, qy, qz = c * ex - s * ey, s * ex + c * ey, ez
    return (1e-9 * (p00 * qx + p10 * qy + p20 * qz), 1e-9 * (p01 * qx + p11 * qy + p21 * qz),
            1e-9 * (p02 * qx + p12 * qy + p22 * qz))


def _kernel(a, e, frame, epoch, arc, f1, sun, srp_on, n_shadow, cell, conical, field_on, x, w, date0, step_ns,
            g, h, S, mu, pressure_1au, W, B1, B2):
    """Per pass p: W[p] (SRP on) and int B dt, int B B^T dt (field on) over the arc ending at the perigee."""
    P = np.zeros((_N_MAX + 1, _N_MAX + 1))
    dP = np.zeros((_N_MAX + 1, _N_MAX + 1))
    for p in range(a.shape[0]):
        n = math.sqrt(mu / (a[p] * a[p] * a[p]))
        A = frame[p]
        if srp_on:
            T = _TWO_PI / n
            W[p] = arc[p] * T * _pressure_sum(a[p], e[p], A, sun[p], arc[p], T, n_shadow, cell, conical, mu,
                                              pressure_1au) / n_shadow
        if field_on:
            ep = e[p]
            beta = ep / (1.0 + math.sqrt(1.0 - ep * ep))
            eta = math.sqrt(1.0 - ep * ep)
            semi_latus = a[p] * (1.0 - ep * ep)
            h_orbit = math.sqrt(mu * semi_latus)
            half = -0.5 * f1[p]
            for k in range(x.shape[0]):
                f = half * (x[k] - 1.0)
                E = f - 2.0 * math.atan2(beta * math.sin(f), 1.0 + beta * math.cos(f))
                M = E - ep * math.sin(E)
                xx, yy = a[p] * (math.cos(E) - ep), a[p] * eta * math.sin(E)
                rx, ry, rz = xx * A[0, 0] + yy * A[1, 0], xx * A[0, 1] + yy * A[1, 1], xx * A[0, 2] + yy * A[1, 2]
                node_epoch = epoch[p] + np.int64(np.rint(M / n * 1e9))
                d = (node_epoch - date0 + step_ns // 2) // step_ns
                bx, by, bz = _igrf(rx, ry, rz, node_epoch, g[d], h[d], S, P, dP)
                weight = (half * w[k]) * ((rx * rx + ry * ry + rz * rz) / h_orbit)
                B1[p, 0] += weight * bx
                B1[p, 1] += weight * by
                B1[p, 2] += weight * bz
                B2[p, 0, 0] += weight * bx * bx
                B2[p, 0, 1] += weight * bx * by
                B2[p, 0, 2] += weight * bx * bz
                B2[p, 1, 1] += weight * by * by
                B2[p, 1, 2] += weight * by * bz
                B2[p, 2, 2] += weight * bz * bz
            B2[p, 1, 0] = B2[p, 0, 1]
            B2[p, 2, 0] = B2[p, 0, 2]
            B2[p, 2, 1] = B2[p, 1, 2]


THRESHOLD = 20
"""Passes (of the call, or member-passes of the job) from which "auto" compiles: ~30 ms a pass as plain
Python (~300 Kepler solves and shadow tests, 48 IGRF evaluations) against ~0.5 s of loading from numba's
cache (a 3-pass ``propagate marecs-a`` compiles nothing)."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def _schmidt() -> np.ndarray:
    """Schmidt semi-normalisation factors S[n, m] (ppigrf's ``get_legendre``)."""
    S = np.zeros((_N_MAX + 1, _N_MAX + 1))
    S[0, 0] = 1.0
    for n in range(1, _N_MAX + 1):
        for m in range(n + 1):
            S[n, m] = S[n - 1, 0] * (2.0 * n - 1) / n if m == 0 else S[n, m - 1] * np.sqrt(
                (n - m + 1) * (int(m == 1) + 1.0) / (n + m))
    return S


_S = _schmidt()


def coefficient_table(first_ns: int, last_ns: int):
    """(date0 ns, step ns, g, h (D, 14, 14) nT) of IGRF-14 on the 10-day dates serving [first, last] (UTC ns).

    ``models.magnetic``'s coefficients (ppigrf's table and time interpolation) at each date of
    its ``COEFFICIENT_STEP_DAYS`` grid from that of ``first`` to that of ``last``; refuses epochs
    outside the IGRF range as ``magnetic._coefficient_dates`` does.
    """
    import pandas as pd

    from ...models import magnetic

    ends = magnetic._coefficient_dates(np.array([first_ns, last_ns], dtype="datetime64[ns]"))
    step = np.timedelta64(magnetic.COEFFICIENT_STEP_DAYS, "D").astype("timedelta64[ns]")
    dates = np.arange(ends[0], ends[1] + step, step)
    _, _, keys, _, unit, _ = magnetic._igrf_table()
    g, h = np.zeros((dates.size, _N_MAX + 1, _N_MAX + 1)), np.zeros((dates.size, _N_MAX + 1, _N_MAX + 1))
    for d, date in enumerate(dates):
        gh = magnetic._igrf_coefficients(int(pd.DatetimeIndex([magnetic._to_datetime(date)]).as_unit(unit).asi8[0]))[0]
        for j, (n, m) in enumerate(keys):
            g[d, n, m], h[d, n, m] = gh[j], gh[len(keys) + j]
    date0 = int(magnetic.IGRF_RANGE[0].astype(np.int64))
    first_index = (int(dates[0].astype(np.int64)) - date0) // int(step.astype(np.int64))
    # the kernel indexes the table by (epoch - date0') // step with date0' the grid date of row 0
    return date0 + first_index * int(step.astype(np.int64)), int(step.astype(np.int64)), g, h


def pass_integrals(a, e, frame, epoch, arc, f1, sun, *, srp: bool, n_shadow: int, conical: bool, field: bool,
                   n_field: int, period, mu: float, path=None):
    """(W (P,), int B dt (P, 3), int B B^T dt (P, 3, 3)) of P passes; zeros for what is off.

    a, e (P,) osculating; frame (P, 3, 3) perigee frames; epoch (P,) datetime64[ns] perigee
    epochs; arc (P,) revolutions; f1 (P,) true anomaly where the arc starts (rad, < 0); sun (P, 3)
    Sun positions at the middle of the arc (m).  ``period`` (P,) s: the arc's start lies
    within arc x period before the perigee (for the coefficient dates).  Inputs trusted.
    """
    from ...models.solar_pressure import PRESSURE_1AU

    a, e, arc, f1 = (np.array(v, dtype=np.float64, order="C").reshape(-1) for v in (a, e, arc, f1))
    n_passes = a.shape[0]
    frame = np.array(frame, dtype=np.float64, order="C").reshape(n_passes, 3, 3)
    sun = np.array(np.broadcast_to(sun, (n_passes, 3)), dtype=np.float64, order="C")
    ns = np.ascontiguousarray(np.asarray(epoch, dtype="datetime64[ns]").astype(np.int64)).reshape(-1)
    x, w = np.polynomial.legendre.leggauss(int(n_field))
    if field and n_passes:
        span = np.asarray(arc * period, dtype=float)
        first = int((ns - np.round(span * 1e9).astype(np.int64)).min()) - 10**9
        date0, step, g, h = coefficient_table(first, int(ns.max()))
    else:
        date0, step, g, h = 0, 1, np.zeros((1, _N_MAX + 1, _N_MAX + 1)), np.zeros((1, _N_MAX + 1, _N_MAX + 1))
    cell = CELL if int(n_shadow) % CELL == 0 else 1
    W, B1, B2 = np.zeros(n_passes), np.zeros((n_passes, 3)), np.zeros((n_passes, 3, 3))
    work = n_passes if (srp or field) else 0
    _KERNEL.pick(work, path=path)(a, e, frame, ns, arc, f1, sun, bool(srp), int(n_shadow), cell, bool(conical),
                                  bool(field), x, w, np.int64(date0), np.int64(step), g, h, _S, float(mu),
                                  float(PRESSURE_1AU), W, B1, B2)
    return W, B1, B2
