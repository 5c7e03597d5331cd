"""Earth oblateness (J2): secular rates, mean-element propagation, mean <-> osculating conversion.

The paper's kick (Eqs. 44-62) takes the orbit as a fixed ellipse during a perigee pass;
between passes the perigee frame A of Eq. (59b) turns because J2 rotates Omega and omega.
This module supplies that motion: first order in J2, plus the second-order pieces that set the
phasing of a GTO over many revolutions (the energy-integral mean a, Brouwer's J2^2 secular
rates of Omega and omega).

Pole of date: J2 acts about the Earth's figure axis, which is the true pole of date (IAU 1976
precession and the two largest IAU 1980 nutation terms, ``models/earth.py``), 0.1 deg from
EME2000's Z in 1981 and 0.14 deg in 2025.  The elements stay EME2000; each function here turns
(i, Omega, omega) into the true equator of date, applies J2 there and turns back (``_to_equator_of_date``).  About the J2000 pole instead,
the orbit normal of MARECS-A would precess about an axis 0.1 deg off: Omega 0.22 deg and i
0.0065 deg wrong after 60 days, i 0.20 deg after 1000 revolutions, and 12 ms per revolution of
timing (measured, docs/frames.md), far beyond the luni-solar check (i, Omega within 0.005 deg).  The pole is taken once per Julian year (``_pole_of_date``: within
10 arcsec; a propagation over dt adds the pole's motion, 20 arcsec per year of dt).

Mean elements ("mean" in ``KeplerElements.element_type``) are J2 mean elements in Kozai's
convention: osculating = mean + short-period part, where the short-period part has zero average
over one revolution of the mean anomaly, except for the mean semi-major axis, which is defined
by the energy integral (below).  Hence, to first order in J2, mean elements are the
one-revolution averages of the osculating elements (tested against an integrated orbit), and
they move with the secular rates of ``secular_rates``.  The long-period J2 terms (period: half
a revolution of omega, ~225 days for MARECS-A) are in ``propagate_with_long_period``, which the
Sun-and-Moon steps apply (``luni_solar``); ``propagate_mean_elements`` alone leaves them out.
For the MARECS-A GTO they change the mean perigee height by up to ~80 m (i = 10.6 deg) and
~620 m (i = 30 deg) (measured on a 512- and 713-revolution J2 integration, revolution
averages), and Omega by up to ~4e-5 rad; over 60 days of J2 alone they take the osculating Omega
at the passes from 0.0043 deg to 0.0002 deg of a Cowell integration, r_p from 36 m to 0.2 m.

Mean a from the energy integral: v^2/2 - mu/r - R is constant under J2 (R = -mu J2 R_E^2 / r^3
P2(sin phi) the disturbing function) and -mu/(2 a_osc) = v^2/2 - mu/r, so the mean a defined by
1/a_mean = 1/a_osc + 2 (R - <R>)/mu, <R> the average over M on the mean ellipse, is exact in
a_osc whatever the size of the short-period terms.  The first-order Brouwer delta a, at a GTO
perigee 86 km, left a remainder of 450 m in mean a and 1.1 s per revolution in the anomalistic
period; with the energy mean a and the first-order dM/dt the period of an integrated
MARECS-A or GTO orbit is matched to < 1 ms per revolution and the mean a lies 17.5 m below
the revolution average of the integrated a_osc.

Short-period terms (e, i, Omega, omega, M): Brouwer (1959) in Lyddane's (1963) arrangement,
regular as e -> 0 and i -> 0, as printed in Schaub & Junkins, "Analytical Mechanics of Space
Systems", Appendix F (Eqs. F.1-F.22), with three changes, each confirmed by numerical
integration (tests/propagator/test_j2.py):
1. only the short-period parts are kept (F.8's de1 and the sin 2 omega-only terms of
   F.10-F.13 are long-period and dropped);
2. the term + gamma2p e eta^2 / (4 (1 + eta)) B of Brouwer's delta(l + g + h) (B the bracket
   of F.12) is added to delta(M + omega + Omega) of F.11; without it the osculating omega of a
   GTO is wrong by ~1.3e-4 rad;
3. each term's average over M is subtracted (Brouwer's choice leaves cos/sin 2 omega offsets
   in e, i, Omega, lambda), which turns Brouwer's mean elements into Kozai-style averages.

Validity, measured against Cowell integrations (J2 about the pole of date) from osculating
states, MARECS-A and a 250 x 35 786 km, 6 deg GTO: pass epochs within 0.05 s after 100
revolutions, osculating perigee radius at every pass within 19.5 m (MARECS-A) and 7.9 m (GTO)
from a state at perigee, apogee or M = 100 deg.  Converted where it is, an apogee state gave
35 m (the second-order short-period e at perigee, J2 (R/r_p)^2 ~ 1e-3 of the 1.1e-3
first-order delta e, which this first-order map lacks); ``osculating_to_mean`` therefore
carries a state to its perigee first and converts there, where the map's error is the same
at every pass and is absorbed.  Omega and omega rates: 3e-4 and 1e-4 relative over 10 revolutions (the
drift of the unmodelled long-period terms).  Regular for e -> 0 and i -> 0; tested for e in
[0, 0.75] and i in [0, 60 deg], including i = 6 deg.  Retrograde orbits near i = pi are outside
the tested range.

Symbols: gamma2 = J2/2 (R/a)^2, gamma2p = gamma2/eta^4, eta = sqrt(1 - e^2), f true anomaly,
a_r = a/r = (1 + e cos f)/eta^2, c = cos i, s = sin i.
"""

from __future__ import annotations

import numpy as np

from ..._validation import as_finite
from ...constants import J2_EARTH, MU_EARTH, R_EARTH
from ...models.earth import days_since_j2000, rotate, true_equator_entries
from .carry_kernel import carry_steps
from .kepler import (KeplerElements, eccentric_to_true, elements_from_state, mean_motion, seconds_to_timedelta,
                    solve_kepler, state_vectors)

_INVERSE_TOL = 1e-13  # relative/angle change below which the osc -> mean iteration stops
_ENERGY_REFINEMENTS = 2  # a_osc from the energy integral: the second pass changes it by < 1 m at a GTO perigee
_CARRY_STEPS = 200  # RK4 steps from the start to the perigee (E from E0 to 0): 4 cm from apogee (measured)
_PERIGEE_TOL = 1e-3  # rad of E: a state this close to perigee is converted where it is
_INVERSE_MAX_ITER = 30  # contraction ~1e-2 per step for a GTO (measured): 7 steps reach 1e-14


def _require(elements: KeplerElements, element_type: str, caller: str, hint: str) -> None:
    if elements.element_type != element_type:
        raise ValueError(
            f"{caller} needs {element_type} elements, got element_type={elements.element_type!r}; {hint}"
        )


def secular_rates(a, e, i, *, mu: float = MU_EARTH, j2: float = J2_EARTH, r_earth: float = R_EARTH):
    """Secular J2 rates (dOmega/dt, domega/dt, dM/dt) of mean elements, rad/s.

    First order (Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., Sec. 9.6;
    Curtis, Orbital Mechanics for Engineering Students, Sec. 4.7), with n = sqrt(mu/a^3),
    p = a (1 - e^2):

    dOmega/dt = -3/2 n J2 (R/p)^2 cos i
    domega/dt =  3/4 n J2 (R/p)^2 (5 cos^2 i - 1)
    dM/dt     =  n [1 + 3/4 J2 (R/p)^2 sqrt(1 - e^2) (3 cos^2 i - 1)]

    plus, for Omega and omega, Brouwer's (1959) J2^2 secular terms, with gamma2' = J2/2 (R/p)^2,
    eta = sqrt(1 - e^2), theta = cos i:

    dOmega/dt += 3/8 n gamma2'^2 [(-5 + 12 eta + 9 eta^2) theta + (-35 - 36 eta - 5 eta^2) theta^3]
    domega/dt += 3/32 n gamma2'^2 [-35 + 24 eta + 25 eta^2 + (90 - 192 eta - 126 eta^2) theta^2
                                   + (385 + 360 eta + 45 eta^2) theta^4]

    (they reduce to SGP4's J2^2 rate terms at eta = 1).  They change the MARECS-A Omega and
    omega rates by 1.1e-3 and 1.4e-3 relative, i.e. 0.03 deg of Omega in 60 days; checked
    against a Cowell integration at i = 0, where no long-period term enters Omega + omega
    (agreement 1e-5 relative; tests/propagator/test_j2.py).  dM/dt stays first order: with the
    energy-integral mean a (module notes) it gives the anomalistic period of an integrated
    orbit within 1 ms (Brouwer's J2^2 term in dl/dt, 9 ms here, belongs with his own mean a).

    Parameters
    ----------
    a : array_like, m (mean semi-major axis)
    e : array_like, in [0, 1)
    i : array_like, rad
    mu, j2, r_earth : float
        Gravitational parameter, J2 and reference radius (defaults from constants.py).

    Returns
    -------
    (raan_rate, argp_rate, mean_anomaly_rate) : ndarrays broadcast together, rad/s
    """
    a = np.asarray(a, dtype=float)
    e = np.asarray(e, dtype=float)
    cos_i = np.cos(i)
    c2 = cos_i**2
    n = mean_motion(a, mu)
    eta2 = 1.0 - e * e
    eta = np.sqrt(eta2)
    p = a * eta2
    k = 0.75 * n * j2 * (r_earth / p) ** 2
    g2 = (0.5 * j2 * (r_earth / p) ** 2) ** 2 * n  # n gamma2'^2
    raan_rate = -2.0 * k * cos_i + 0.375 * g2 * cos_i * (
        (-5.0 + 12.0 * eta + 9.0 * eta2) + (-35.0 - 36.0 * eta - 5.0 * eta2) * c2)
    argp_rate = k * (5.0 * c2 - 1.0) + 0.09375 * g2 * (
        -35.0 + 24.0 * eta + 25.0 * eta2 + (90.0 - 192.0 * eta - 126.0 * eta2) * c2
        + (385.0 + 360.0 * eta + 45.0 * eta2) * c2 * c2)
    mean_anomaly_rate = n + k * eta * (3.0 * c2 - 1.0)
    return np.broadcast_arrays(raan_rate, argp_rate, mean_anomaly_rate)


def mean_anomaly_rate(elements: KeplerElements, *, mu: float = MU_EARTH, exact_pole: bool = False) -> np.ndarray:
    """Secular dM/dt of mean elements (``secular_rates``) with i measured from the pole of date, rad/s.

    The time from one mean perigee to the next is 2 pi / this.  Using the EME2000 inclination
    instead would mis-time a 1981 MARECS-A revolution by 12 ms (i off by 0.1 deg).
    ``exact_pole``: the pole at ``elements.epoch`` instead of the year-binned one (``_pole_of_date``).
    """
    _require(elements, "mean", "mean_anomaly_rate", "convert with j2.osculating_to_mean(elements) first")
    i = _to_equator_of_date(elements.i, elements.raan, elements.argp, _pole_of_date(elements.epoch, exact=exact_pole))[0]
    return secular_rates(elements.a, elements.e, i, mu=mu)[2]


def propagate_mean_elements(elements: KeplerElements, dt, *, mu: float = MU_EARTH,
                            exact_pole: bool = False) -> KeplerElements:
    """Advance mean elements by dt seconds with the secular J2 rates (a, e, i constant).

    Parameters
    ----------
    elements : KeplerElements, element_type "mean"
    dt : array_like, s (broadcasts against elements.shape)
    exact_pole : bool
        False: J2 about the pole of the start's year bin (``_pole_of_date``; one step or many
        give the same bits).  True: about the pole of date half-way through the step (for short
        steps taken one after the other, as ``luni_solar`` does: the orbit then follows the
        moving pole; the year bin is up to 10 arcsec off: 8 arcsec in mid-2024 moved Omega of
        the 6-deg GTO by 0.009 deg in 60 days, measured against a Cowell integration).

    Raises
    ------
    ValueError
        For osculating input (convert it with ``osculating_to_mean`` first: the secular rates
        applied to osculating angles and a mis-time the perigee by ~J2 (R/p)^2 per revolution)
        or non-finite dt.
    """
    _require(elements, "mean", "propagate_mean_elements", "convert with j2.osculating_to_mean(elements) first")
    dt = as_finite("dt", dt)
    return _secular_step(elements, dt, _step_pole(elements.epoch, dt, exact_pole), mu)


def _step_pole(epoch, dt, exact: bool):
    """The Earth's pole of date for a step of dt from ``epoch``: J2 turns the orbit about it.

    Within 10 arcsec: that of the start's year bin; ``exact``: that half-way (``_pole_of_date``).
    """
    return _pole_of_date(epoch + seconds_to_timedelta(0.5 * dt), exact=True) if exact else _pole_of_date(epoch)


def _secular_step(elements: KeplerElements, dt, P, mu: float) -> KeplerElements:
    """``propagate_mean_elements`` about the pole P (``_step_pole``), for checked mean elements and dt.

    Its output is in range by construction (i from atan2 of a non-negative sine, angles
    wrapped), so it is built without the checks (``KeplerElements._derived``).
    """
    a, e, dt = np.broadcast_arrays(elements.a, elements.e, dt)
    i, raan, argp = _to_equator_of_date(elements.i, elements.raan, elements.argp, P)
    raan, argp, M = _secular_in_frame(a, e, i, raan, argp, elements.mean_anomaly, dt, mu)
    i, raan, argp = _to_equator_of_date(i, raan, argp, P, back=True)
    return elements._derived(i=i, raan=raan, argp=argp, mean_anomaly=M, epoch=elements.epoch + seconds_to_timedelta(dt))


def _secular_in_frame(a, e, i, raan, argp, M, dt, mu: float):
    """(Omega, omega, M) dt later by the secular rates, the angles in the frame of the pole of date."""
    raan_rate, argp_rate, m_rate = secular_rates(a, e, i, mu=mu)
    return raan + raan_rate * dt, argp + argp_rate * dt, M + m_rate * dt


def _pole_of_date(epoch, *, exact: bool = False):
    """Entries of N P (EME2000 -> true equator of date, ``models.earth.true_equator_entries``) for J2.

    The true pole: IAU 1976 precession and the 18.6-year and half-year nutation terms (within
    0.3 arcsec of ERFA's IAU 1976/1980 pole; the mean pole alone is up to 9.9 arcsec off, which
    moved Omega of MARECS-A by 0.0034 deg and i by 5.5e-4 deg in 60 days, tests/propagator/test_j2.py).

    ``exact``: at ``epoch`` itself.  Otherwise:

    Taken at the nearest whole number of Julian years (365.25 days) from J2000.0: the pole
    moves 20 arcsec per year by precession and up to 7 arcsec in half a year by nutation, so
    this is within 13 arcsec of the pole of date, and it is one constant for every step that starts in the same year-long bin, so that
    propagating in one step or in many gives the same bits (resumed and continued runs equal
    one run, tests/propagator/test_revolutions.py).
    """
    days, fraction = days_since_j2000(epoch)
    if exact:
        return true_equator_entries((days + fraction) / 36525.0)
    return true_equator_entries(np.round(days / 365.25) * 365.25 / 36525.0)


def _to_equator_of_date(i, raan, argp, P, *, back: bool = False):
    """(i, Omega, omega) of the same orbit plane and perigee in the frame x' = P x (or x = P^T x' if back).

    Rotates the perigee-frame axes xi_p, eta_p, zeta_p (rows of A, Eq. 59b) and reads the angles
    off them: zeta = (sin Omega sin i, -cos Omega sin i, cos i), and omega is the angle from the
    node (cos Omega, sin Omega, 0) to xi_p about zeta, which keeps Omega + omega right as i -> 0.
    a, e and M do not change.  Exact to rounding (tests/propagator/test_j2.py).
    """
    ci, si, cO, sO, cw, sw = np.cos(i), np.sin(i), np.cos(raan), np.sin(raan), np.cos(argp), np.sin(argp)
    xi = rotate(P, cw * cO - sw * sO * ci, cw * sO + sw * cO * ci, sw * si, transpose=back)
    zeta = rotate(P, sO * si, -cO * si, ci, transpose=back)
    i_new = np.arctan2(np.hypot(zeta[0], zeta[1]), zeta[2])
    raan_new = np.arctan2(zeta[0], -zeta[1])
    c_node, s_node = np.cos(raan_new), np.sin(raan_new)
    # omega = atan2(xi . (zeta x node), xi . node), zeta x node = (-z2 s, z2 c, z0 s - z1 c)
    along = xi[0] * c_node + xi[1] * s_node
    across = -xi[0] * zeta[2] * s_node + xi[1] * zeta[2] * c_node + xi[2] * (zeta[0] * s_node - zeta[1] * c_node)
    return i_new, raan_new, np.arctan2(across, along)


def _revolution_averages(e, eta, c, s2, two_w, gamma2p):
    """Averages over M of the Brouwer short-period terms (de, di, dOmega, dlambda, e dM).

    Built from the Hansen-type averages over one revolution of the mean anomaly, with
    beta = e / (1 + eta) (checked by quadrature in tests/propagator/test_j2.py):
        X_k = <cos k f> = (-beta)^k (1 + k eta),   Y_k = <(a/r) cos k f> = (-beta)^k,
        <(a/r)^2 cos k f> = 0 for k >= 1, <(a/r)^3 cos k f> = 0 for k >= 2, odd terms in f average to 0.
    The averages are of the form const(e, i) * cos 2 omega or * sin 2 omega; delta a has none.
    """
    beta = e / (1.0 + eta)
    X1 = -e
    X2 = beta**2 * (1.0 + 2.0 * eta)
    X3 = -(beta**3) * (1.0 + 3.0 * eta)
    # <C> / cos 2w = <S> / sin 2w
    K = 3.0 * X2 + 3.0 * e * X1 + e * X3
    # X2 / e written without the division (regular at e = 0)
    X2_over_e = beta * (1.0 + 2.0 * eta) / (1.0 + eta)
    # <B> / sin 2w with Y1 = -beta, Y3 = -beta^3
    B_avg = 3.0 * s2 * ((beta + X1) + (-(beta**3) + X3 / 3.0))
    cos_2w, sin_2w = np.cos(two_w), np.sin(two_w)
    mean_de = -0.5 * eta**2 * gamma2p * s2 * cos_2w * (3.0 * X2_over_e + 3.0 * X1 + X3)
    mean_di = 0.5 * gamma2p * c * np.sqrt(s2) * cos_2w * K
    mean_draan = 0.5 * gamma2p * c * sin_2w * K
    mean_dlambda = sin_2w * gamma2p * (
        0.25 * (3.0 - 5.0 * c * c) * K + 0.5 * c * K + 0.25 * e * eta**2 / (1.0 + eta) * B_avg
    )
    mean_e_dM = -0.25 * gamma2p * eta**3 * sin_2w * B_avg
    return mean_de, mean_di, mean_draan, mean_dlambda, mean_e_dM


def _short_period_map(a, e, i, raan, argp, M, j2: float, r_earth: float):
    """First-order short-period J2 map (Schaub & Junkins F.1-F.22 without long-period terms).

    Maps mean -> osculating; returns (a, e, i, raan, argp, M) arrays.
    """
    E = solve_kepler(M, e)
    f = eccentric_to_true(E, e)
    c = np.cos(i)
    c2 = c * c
    s2 = 1.0 - c2
    eta2 = 1.0 - e * e
    eta = np.sqrt(eta2)
    gamma2 = 0.5 * j2 * (r_earth / a) ** 2  # (F.1)
    gamma2p = gamma2 / eta2**2  # (F.3)
    a_r = (1.0 + e * np.cos(f)) / eta2  # (F.6)
    cos_f = np.cos(f)
    two_w = 2.0 * argp
    c2wf2 = np.cos(two_w + 2.0 * f)
    # phi = f - M + e sin f: equation of the centre plus e sin f (zero mean over M)
    phi = f - M + e * np.sin(f)
    # S = 3 sin(2w + 2f) + 3 e sin(2w + f) + e sin(2w + 3f), C likewise with cosines
    S = 3.0 * np.sin(two_w + 2.0 * f) + 3.0 * e * np.sin(two_w + f) + e * np.sin(two_w + 3.0 * f)
    C = 3.0 * c2wf2 + 3.0 * e * np.cos(two_w + f) + e * np.cos(two_w + 3.0 * f)

    # (F.7)
    da = a * gamma2 * ((3.0 * c2 - 1.0) * (a_r**3 - 1.0 / eta**3) + 3.0 * s2 * a_r**3 * c2wf2)
    # (F.9) without its long-period part de1 (F.8)
    poly = 3.0 * cos_f + 3.0 * e * cos_f**2 + e * e * cos_f**3
    de = 0.5 * eta2 * (
        gamma2 / eta2**3 * ((3.0 * c2 - 1.0) * (e * eta + e / (1.0 + eta) + poly) + 3.0 * s2 * (e + poly) * c2wf2)
        - gamma2p * s2 * (3.0 * np.cos(two_w + f) + np.cos(two_w + 3.0 * f))
    )
    # (F.10) without the long-period -e de1 / (eta^2 tan i), which is singular at i = 0
    di = 0.5 * gamma2p * c * np.sqrt(s2) * C
    # (F.11) short-period part: delta(M + omega + Omega); the B-term is added below
    d_lambda = 0.25 * gamma2p * (-6.0 * (1.0 - 5.0 * c2) * phi + (3.0 - 5.0 * c2) * S) - 0.5 * gamma2p * c * (
        6.0 * phi - S
    )
    # B: the bracket of Brouwer's short-period delta(l) = -eta^3 gamma2p / (4 e) B
    ar_eta2 = (a_r * eta) ** 2
    B = 2.0 * (3.0 * c2 - 1.0) * (ar_eta2 + a_r + 1.0) * np.sin(f) + 3.0 * s2 * (
        (-ar_eta2 - a_r + 1.0) * np.sin(two_w + f) + (ar_eta2 + a_r + 1.0 / 3.0) * np.sin(two_w + 3.0 * f)
    )
    # (F.12) short-period part: e delta(M)
    e_dM = -0.25 * gamma2p * eta**3 * B
    d_lambda = d_lambda + 0.25 * gamma2p * e * eta2 / (1.0 + eta) * B
    # (F.13) short-period part
    d_raan = -0.5 * gamma2p * c * (6.0 * phi - S)

    # Remove each term's average over one revolution of M (Kozai's convention, module notes)
    averages = _revolution_averages(e, eta, c, s2, two_w, gamma2p)
    de, di, d_raan, d_lambda, e_dM = (x - x_avg for x, x_avg in zip((de, di, d_raan, d_lambda, e_dM), averages))

    e_new, i_new, raan_new, argp_new, M_new = _lyddane(e, i, raan, argp, M, de, e_dM, di, d_raan, d_lambda)
    a_new = _energy_semi_major_axis(a, e, i, a + da, e_new, i_new, argp_new, M_new, j2, r_earth)
    return a_new, e_new, i_new, raan_new, argp_new, M_new


def _lyddane(e, i, raan, argp, M, de, e_dM, di, d_raan, d_lambda):
    """(e, i, Omega, omega, M) plus the changes de, e dM, di, dOmega, d(M + omega + Omega).

    Lyddane's combinations (Schaub & Junkins F.14-F.22): regular as e -> 0 and i -> 0.
    """
    d1 = (e + de) * np.sin(M) + e_dM * np.cos(M)
    d2 = (e + de) * np.cos(M) - e_dM * np.sin(M)
    M_new = np.arctan2(d1, d2)
    e_new = np.hypot(d1, d2)
    sin_half, cos_half = np.sin(0.5 * i), np.cos(0.5 * i)
    d3 = (sin_half + 0.5 * cos_half * di) * np.sin(raan) + sin_half * d_raan * np.cos(raan)
    d4 = (sin_half + 0.5 * cos_half * di) * np.cos(raan) - sin_half * d_raan * np.sin(raan)
    raan_new = np.arctan2(d3, d4)
    i_new = 2.0 * np.arcsin(np.minimum(np.hypot(d3, d4), 1.0))
    argp_new = (M + argp + raan + d_lambda) - M_new - raan_new
    return e_new, i_new, raan_new, argp_new, M_new


def _long_period_terms(a, e, i, argp, j2: float, r_earth: float):
    """Kozai mean minus Brouwer mean elements: (de, e dM, di, dOmega, dlambda), functions of omega.

    Brouwer's (1959) first-order long-period terms (the parts of Schaub & Junkins F.8-F.13 that
    ``_short_period_map`` drops), with q = 1 - 5 cos^2 i and Q = 1 - 11 c^2 - 40 c^4 / q
    = s^2 (1 - 15 c^2) / q:
        de     = gamma2p / 8 e eta^2 Q cos 2w            (F.8)
        di     = -e de / (eta^2 tan i) = -gamma2p / 8 e^2 s c (1 - 15 c^2) / q cos 2w   (F.10)
        e dM   = gamma2p / 8 e eta^3 Q sin 2w            (F.12)
        dOmega = -gamma2p / 8 e^2 c (11 + 80 c^2 / q + 200 c^4 / q^2) sin 2w   (F.13)
        dlambda = gamma2p / 8 eta^3 Q sin 2w - gamma2p / 16 (2 + e^2 - 11 (2 + 3 e^2) c^2
                  - 40 (2 + 5 e^2) c^4 / q - 400 e^2 c^6 / q^2) sin 2w + dOmega   (F.11)
    plus the revolution averages of Brouwer's short-period terms (``_revolution_averages``),
    which Kozai's mean elements keep.  Singular at the critical inclination (q = 0, 63.4 deg).
    """
    c = np.cos(i)
    c2 = c * c
    s2 = 1.0 - c2
    eta2 = 1.0 - e * e
    eta = np.sqrt(eta2)
    gamma2p = 0.5 * j2 * (r_earth / a) ** 2 / (eta2 * eta2)
    q = 1.0 - 5.0 * c2
    Q = s2 * (1.0 - 15.0 * c2) / q
    cos_2w, sin_2w = np.cos(2.0 * argp), np.sin(2.0 * argp)
    g8 = 0.125 * gamma2p
    de = g8 * e * eta2 * Q * cos_2w
    di = -g8 * e * e * np.sqrt(s2) * c * (1.0 - 15.0 * c2) / q * cos_2w
    e_dM = g8 * e * eta2 * eta * Q * sin_2w
    d_raan = -g8 * e * e * c * (11.0 + 80.0 * c2 / q + 200.0 * c2 * c2 / (q * q)) * sin_2w
    d_lambda = (g8 * eta2 * eta * Q - 0.5 * g8 * (2.0 + e * e - 11.0 * (2.0 + 3.0 * e * e) * c2
                                                  - 40.0 * (2.0 + 5.0 * e * e) * c2 * c2 / q
                                                  - 400.0 * e * e * c2 * c2 * c2 / (q * q))) * sin_2w + d_raan
    avg_de, avg_di, avg_draan, avg_dlambda, avg_e_dM = _revolution_averages(e, eta, c, s2, 2.0 * argp, gamma2p)
    return de + avg_de, e_dM + avg_e_dM, di + avg_di, d_raan + avg_draan, d_lambda + avg_dlambda


def _shift_in_frame(a, e, i, raan, argp, M, sign: float, j2: float, r_earth: float):
    """(e, i, Omega, omega, M) in the frame of date plus ``sign`` x the long-period terms (``_long_period_terms``)."""
    changes = [sign * x for x in _long_period_terms(a, e, i, argp, j2, r_earth)]
    e_new, i_new, raan_new, argp_new, M_new = _lyddane(e, i, raan, argp, M, *changes)
    return e_new, i_new, raan_new, argp_new, M + np.angle(np.exp(1j * (M_new - M)))  # keep the revolution count


def propagate_with_long_period(elements: KeplerElements, dt, *, mu: float = MU_EARTH, exact_pole: bool = False,
                               j2: float = J2_EARTH, r_earth: float = R_EARTH) -> KeplerElements:
    """Mean elements dt seconds later with the secular rates and Brouwer's long-period J2 terms.

    Kozai's (revolution-average) mean elements carry Brouwer's long-period terms, which depend on
    omega (``_long_period_terms``, period pi / (domega/dt), ~225 days for MARECS-A):
    Kozai = Brouwer + L(Brouwer).  So: Brouwer = elements - L(elements) (to first order), moved
    with the secular rates (``propagate_mean_elements``, whose J2^2 rates are Brouwer's, for his
    mean elements), plus L at the end; the changes applied in Lyddane's regular form.
    Against a Cowell integration over 60 days of J2 alone (osculating elements at every mean
    perigee, tests/propagator/test_j2.py): Omega within 0.0002 deg for MARECS-A, the 6-deg GTO
    and both at i = 30 deg (secular rates alone: 0.0043, 0.0043, 0.0020, 0.0018 deg; the
    long-period terms added to secular rates taken on the Kozai e and i: 0.0005, 0.0003,
    0.0022, 0.0022 deg), i within 1e-5 deg, r_p within 2 m (36, 13, 141, 171 m).

    Parameters and ``exact_pole`` as ``propagate_mean_elements``; elements "mean", EME2000, UTC.
    """
    _require(elements, "mean", "propagate_with_long_period", "convert with j2.osculating_to_mean(elements) first")
    return long_period_step(elements, as_finite("dt", dt), mu=mu, exact_pole=exact_pole, j2=j2,
                            r_earth=r_earth).with_()  # the output checks, once


def long_period_step(elements: KeplerElements, dt: np.ndarray, *, mu: float = MU_EARTH, exact_pole: bool = False,
                     j2: float = J2_EARTH, r_earth: float = R_EARTH) -> KeplerElements:
    """``propagate_with_long_period`` without its checks, for a chain of steps that checks its result.

    ``elements`` mean and valid, dt a finite float array; the output is not checked (the
    long-period terms are singular at the critical inclination).  One pole serves the
    long-period shifts and the secular step, so the three run in its frame x' = P x: the
    elements are turned into it once and back once (the Brouwer elements keep the epoch).
    """
    P = _step_pole(elements.epoch, dt, exact_pole)
    a, e, dt = np.broadcast_arrays(elements.a, elements.e, dt)
    i, raan, argp = _to_equator_of_date(elements.i, elements.raan, elements.argp, P)
    e, i, raan, argp, M = _shift_in_frame(a, e, i, raan, argp, elements.mean_anomaly, -1.0, j2, r_earth)  # Brouwer's
    e, i, raan, argp, M = _shift_in_frame(a, e, i, *_secular_in_frame(a, e, i, raan, argp, M, dt, mu), 1.0, j2, r_earth)
    i, raan, argp = _to_equator_of_date(i, raan, argp, P, back=True)
    return elements._derived(e=e, i=i, raan=raan, argp=argp, mean_anomaly=M,
                             epoch=elements.epoch + seconds_to_timedelta(dt))


def _disturbing_function_ratio(r, sin_lat, j2: float, r_earth: float):
    """J2 disturbing function over mu, R/mu = -J2 R^2 / r^3 P2(sin phi), m^-1 (phi geocentric latitude)."""
    return -j2 * r_earth**2 / r**3 * (1.5 * sin_lat * sin_lat - 0.5)


def _mean_disturbing_function_ratio(a, e, i, j2: float, r_earth: float):
    """<R>/mu over one revolution of M on the mean ellipse: J2 R^2 / (2 a^3 eta^3) (1 - 3/2 sin^2 i), m^-1.

    From <(a/r)^3> = eta^-3 and <(a/r)^3 sin^2(omega + f)> = eta^-3 / 2 (quadrature check in
    tests/propagator/test_j2.py).
    """
    eta2 = 1.0 - e * e
    return 0.5 * j2 * r_earth**2 / (a**3 * eta2 * np.sqrt(eta2)) * (1.0 - 1.5 * np.sin(i) ** 2)


def _energy_semi_major_axis(a_mean, e_mean, i_mean, a_osc, e_osc, i_osc, argp_osc, M_osc, j2, r_earth):
    """Osculating a from the energy integral, 1/a_osc = 1/a_mean + 2 (<R> - R)/mu.

    The J2 energy v^2/2 - mu/r - R is constant, and -mu/(2 a_osc) = v^2/2 - mu/r; the mean a
    is *defined* by the same constant with <R> in place of R (module notes).  R is evaluated at
    the osculating position of the first-order map, r = a_osc (1 - e cos E), sin phi = sin i
    sin(omega + f), with a_osc refined once (the first-order a_osc is ~470 m off at a GTO
    perigee, which moves R by ~3e-5 relative there, i.e. ~3 m in a).
    """
    E = solve_kepler(M_osc, e_osc)
    f = eccentric_to_true(E, e_osc)
    sin_lat = np.sin(i_osc) * np.sin(argp_osc + f)
    inv_mean = 1.0 / a_mean + 2.0 * _mean_disturbing_function_ratio(a_mean, e_mean, i_mean, j2, r_earth)
    for _ in range(_ENERGY_REFINEMENTS):
        r = a_osc * (1.0 - e_osc * np.cos(E))
        a_osc = 1.0 / (inv_mean - 2.0 * _disturbing_function_ratio(r, sin_lat, j2, r_earth))
    return a_osc


def mean_to_osculating(elements: KeplerElements, *, j2: float = J2_EARTH, r_earth: float = R_EARTH) -> KeplerElements:
    """Osculating elements from first-order J2 mean elements (short-period terms added).

    Raises
    ------
    ValueError
        If ``elements.element_type`` is not "mean", or if the result is not an ellipse
        (e >= 1, possible only for orbits that hit the Earth).
    """
    _require(elements, "mean", "mean_to_osculating", "these elements are already osculating")
    P = _pole_of_date(elements.epoch)
    a, e, i, raan, argp, M = _short_period_map(
        elements.a, elements.e, *_to_equator_of_date(elements.i, elements.raan, elements.argp, P),
        elements.mean_anomaly, j2, r_earth)
    i, raan, argp = _to_equator_of_date(i, raan, argp, P, back=True)
    return KeplerElements(a, e, i, raan, argp, M, epoch=elements.epoch, element_type="osculating")


def _nonsingular(a, e, i, raan, argp, M):
    """(a, e cos(varpi), e sin(varpi), sin(i/2) cos(Omega), sin(i/2) sin(Omega), lambda = M + varpi)."""
    varpi = argp + raan
    s = np.sin(0.5 * i)
    return [a, e * np.cos(varpi), e * np.sin(varpi), s * np.cos(raan), s * np.sin(raan), M + varpi]


def _classical(a, k, h, q1, q2, lam):
    varpi = np.arctan2(h, k)
    raan = np.arctan2(q2, q1)
    return a, np.hypot(k, h), 2.0 * np.arcsin(np.minimum(np.hypot(q1, q2), 1.0)), raan, varpi - raan, lam - varpi


def _carry_to_perigee(elements: KeplerElements, mu: float, j2: float, r_earth: float, path=None):
    """The osculating state carried to its nearest perigee (E = 0) by a Cowell integration, and the time.

    Point mass + J2 about the pole of ``_pole_of_date``, member by member: classical RK4 in
    the Sundman variable s (dt = r / (n a) ds, s = E on the two-body ellipse), _CARRY_STEPS
    equal steps from E0 in (-pi, pi] to 0 (half a revolution at most).  Returns (osculating
    elements, EME2000, at epoch + dt; dt in s, rounded to the ns of the epoch).  Against
    scipy's DOP853 at rtol 1e-13 the end state of an apogee start agrees to 4 cm (MARECS-A and GTO, measured).
    The steps run in one compiled loop (``carry_kernel``, ``path`` as ``_jit``'s switch); its numpy
    reference is :func:`carry_to_perigee_arrays`.
    """
    r, v = state_vectors(elements, mu)
    n_a = mean_motion(elements.a, mu) * elements.a
    E0 = solve_kepler(elements.mean_anomaly, elements.e)
    h = -np.angle(np.exp(1j * E0)) / _CARRY_STEPS
    pole = np.broadcast_to(np.stack(_pole_of_date(elements.epoch)[2], axis=-1), r.shape)
    r, v, t = carry_steps(r, v, np.broadcast_to(h, elements.shape), np.broadcast_to(n_a, elements.shape), pole,
                          mu=mu, k=1.5 * j2 * mu * r_earth**2, j2_r2=j2 * r_earth**2, steps=_CARRY_STEPS, path=path)
    step = seconds_to_timedelta(t.reshape(elements.shape))
    return (elements_from_state(r.reshape(elements.shape + (3,)), v.reshape(elements.shape + (3,)),
                                elements.epoch + step, mu), step / np.timedelta64(1, "s"))


def carry_to_perigee_arrays(elements: KeplerElements, mu: float, j2: float, r_earth: float):
    """:func:`_carry_to_perigee` in numpy over all members at once: the readable reference of ``carry_kernel``."""
    r, v = state_vectors(elements, mu)
    a = elements.a[..., None]
    n = mean_motion(a, mu)
    E0 = solve_kepler(elements.mean_anomaly, elements.e)
    h = (-np.angle(np.exp(1j * E0)) / _CARRY_STEPS)[..., None]
    pole = np.stack(_pole_of_date(elements.epoch)[2], axis=-1)
    k = 1.5 * j2 * mu * r_earth**2

    def rhs(r, v):
        rn = np.linalg.norm(r, axis=-1, keepdims=True)
        sl = np.sum(r * pole, axis=-1, keepdims=True) / rn
        acc = -mu * r / rn**3 + k / rn**4 * ((5.0 * sl * sl - 1.0) * r / rn - 2.0 * sl * pole)
        w = rn / (n * a)
        return w * v, w * acc, w

    def energy(r, v):  # v^2/2 - mu/r - R, constant under J2 about a fixed pole
        rn = np.linalg.norm(r, axis=-1, keepdims=True)
        sl = np.sum(r * pole, axis=-1, keepdims=True) / rn
        return 0.5 * np.sum(v * v, axis=-1, keepdims=True) - mu / rn - mu * _disturbing_function_ratio(rn, sl, j2, r_earth)

    energy0 = energy(r, v)
    t = np.zeros_like(a)
    for _ in range(_CARRY_STEPS):
        k1 = rhs(r, v)
        k2 = rhs(r + 0.5 * h * k1[0], v + 0.5 * h * k1[1])
        k3 = rhs(r + 0.5 * h * k2[0], v + 0.5 * h * k2[1])
        k4 = rhs(r + h * k3[0], v + h * k3[1])
        r, v, t = (x + h / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
                   for x, d1, d2, d3, d4 in zip((r, v, t), k1, k2, k3, k4))
    # RK4's energy error (0.3 mm/s at a GTO perigee) would move a by ~9 m, i.e. 18 ms per revolution:
    # restore the energy integral by the speed
    v = v * np.sqrt(1.0 + (energy0 - energy(r, v)) / (0.5 * np.sum(v * v, axis=-1, keepdims=True)))
    step = seconds_to_timedelta(t[..., 0])
    return elements_from_state(r, v, elements.epoch + step, mu), step / np.timedelta64(1, "s")


def osculating_to_mean(elements: KeplerElements, *, j2: float = J2_EARTH, r_earth: float = R_EARTH,
                       at_perigee: bool = True, mu: float = MU_EARTH) -> KeplerElements:
    """First-order J2 mean elements (at ``elements.epoch``, EME2000) from osculating ones.

    at_perigee (default): a state away from perigee is first carried to its nearest perigee by
    a one-off Cowell integration (point mass + J2 about the pole of date, ``_carry_to_perigee``,
    200 vectorised RK4 steps), converted there, and the mean elements are propagated back to ``elements.epoch``
    with the secular rates.  The conversion then uses the short-period terms where the mean ->
    osculating map is used again, at every perigee, so the first-order map's missing second-order
    e at perigee (35 m in r_p from an apogee start) cancels: from any start anomaly the
    osculating perigee radius follows an integration within 19.5 m (MARECS-A) and 7.9 m (GTO)
    over 100 revolutions, as from a perigee state (tests/propagator/test_j2.py).  at_perigee=False: the
    plain inverse of ``mean_to_osculating`` at ``elements.epoch``.

    Notes
    -----
    Fixed-point iteration in the non-singular set (a, e cos varpi, e sin varpi,
    sin(i/2) cos Omega, sin(i/2) sin Omega, lambda): x_mean <- x_mean + (x_osc -
    x(mean_to_osculating(x_mean))), started at x_mean = x_osc.  Each step contracts the error by
    ~1e-2 for a GTO (the short-period terms grow as (a/r)^3 near perigee), so it stops after
    ~7 steps at 1e-13; mean_to_osculating of the result reproduces the input to ~1e-14
    (tests/propagator/test_j2.py).  Cost: ~2 s per 1e5 members (7 forward maps).

    Raises
    ------
    ValueError
        If ``elements.element_type`` is not "osculating".
    """
    _require(elements, "osculating", "osculating_to_mean", "these elements are already mean")
    if at_perigee:
        E0 = solve_kepler(elements.mean_anomaly, elements.e)
        away = np.abs(np.angle(np.exp(1j * E0))) > _PERIGEE_TOL
        if np.any(away):
            carried, dt = _carry_to_perigee(elements, mu, j2, r_earth)
            mean = propagate_mean_elements(osculating_to_mean(carried, j2=j2, r_earth=r_earth, at_perigee=False),
                                           -dt, mu=mu)
            here = osculating_to_mean(elements, j2=j2, r_earth=r_earth, at_perigee=False)
            fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
            return here.with_(**{f: np.where(away, getattr(mean, f), getattr(here, f)) for f in fields})
    P = _pole_of_date(elements.epoch)
    fields = (elements.a, elements.e, *_to_equator_of_date(elements.i, elements.raan, elements.argp, P),
              elements.mean_anomaly)
    target = _nonsingular(*fields)
    mean = list(fields)
    for _ in range(_INVERSE_MAX_ITER):
        osc = _nonsingular(*_short_period_map(*mean, j2, r_earth))
        current = _nonsingular(*mean)
        residual = [t - o for t, o in zip(target, osc)]
        residual[5] = np.angle(np.exp(1j * residual[5]))  # lambda difference in (-pi, pi]
        residual[0] = residual[0] / target[0]  # relative in a
        updated = [x + r for x, r in zip(current, residual)]
        updated[0] = current[0] * (1.0 + residual[0])
        mean = list(_classical(*updated))
        if max(float(np.max(np.abs(r))) for r in residual) < _INVERSE_TOL:
            break
    a, e, i, raan, argp, M = mean
    i, raan, argp = _to_equator_of_date(i, raan, argp, P, back=True)
    return KeplerElements(a, e, i, raan, argp, M, epoch=elements.epoch, element_type="mean")
