"""Sun and Moon third-body perturbations of the mean elements between perigee passes.

Single-averaged (over the satellite's mean anomaly, the Sun and Moon held fixed during the
average) third-body disturbing function to the hexadecapole (l = 2, 3, 4), written in the
Milankovitch vectors e = e xi_p (eccentricity vector) and j = sqrt(1 - e^2) zeta_p (angular
momentum per sqrt(mu a)), which are regular for e -> 0 and i -> 0 (Allan & Ward 1963;
Tremaine, Touma & Kazandjian 2009, Eqs. 7-8, written here with R = -Phi):

    dj/dt = (j x grad_j R + e x grad_e R) / (n a^2),   de/dt = (j x grad_e R + e x grad_j R) / (n a^2),

with, for a third body of GM mu_3 at geocentric position d (unit vector d_hat), u = e . d_hat,
w = j . d_hat, e^2 = e . e (R_l = mu_3 r^l / d^(l+1) P_l(cos psi) averaged over M):

    <R_2> = mu_3 a^2 / d^3 [1/4 - 3/2 e^2 + 15/4 u^2 - 3/4 w^2]
    <R_3> = 15/16 mu_3 a^3 / d^4 u [-1 + 8 e^2 - 35/3 u^2 + 5 w^2]
    <R_4> = 3/64 mu_3 a^4 / d^5 [3 - 20 e^2 + 80 e^4 + 70 u^2 - 700 e^2 u^2 + 735 u^4
                                 - 30 w^2 + 100 e^2 w^2 - 490 u^2 w^2 + 35 w^4].

Derived here from the M-averages of the perifocal coordinates x = a (cos E - e),
y = a eta sin E (the l = 3 and 4 terms with sympy); the single-average octupole differs from the
doubly averaged one of the Kozai-Lidov literature.  All three, and the equations above, are
checked against a numerical average over M of the Gauss equations with the exact third-body
acceleration (tests/propagator/test_luni_solar.py): what is left is the l = 5 term,
(a (1 + e)/d)^3 ~ 1.3e-3 relative for the Moon at a GTO (without l = 4 it was 1e-2, which
moved the MARECS-A node by 0.003 deg in 60 days).  a is constant on average (R does not depend
on M).  The third body's part of dM/dt follows from Lagrange's equation with the same <R>;
without it the MARECS-A pass epochs drift by 60 s in 60 days.  An osculating initial state is
converted with ``osculating_to_mean``, which also removes the Sun's and Moon's short-period part
of a (~30 m at a GTO perigee; without it the pass epochs drift by ~10 s in 60 days).

Between two perigees the step is a Strang splitting (``_step``): J2 for half the step (secular
rates and Brouwer's long-period terms, ``j2.propagate_with_long_period``, about the pole of date
half-way, ``exact_pole``), the Sun's and Moon's change there (rates on those mean elements, with
the Sun, ``models/sun.py``, and the Moon, ``models/moon.py``, at that epoch, times the step),
then J2 for the other half.  Over one revolution of a GTO (10.5 h, the Moon moves 5.7 deg) the
midpoint rule's error is < 1e-3 of the change (averaging with the Moon moving along the
revolution instead changes the 60-day Omega by < 0.0005 deg, measured).

Size for MARECS-A (December 1981): the perigee altitude moves between 189.7 and 212.9 km within
60 days, i by -0.33 deg and Omega by -0.74 deg (beyond J2); neglecting it is a coherent +-30 %
in perigee density (H ~ 37 km).

Accuracy against a Cowell integration (point mass, J2 about the moving pole of date, Sun and
Moon from DE421) over 60 days, at every pass (tests/propagator/test_luni_solar.py): MARECS-A
perigee altitude within 0.21 km, i within 0.0003 deg, Omega within 0.0013 deg; the 6-deg GTO
0.25 km, 0.0002 deg and 0.0024 deg (mostly the third-body short-period part at the pass, which
counts 1/sin i = 9.6 times in Omega at 6 deg: without J2 on either side the same comparison
gives 0.0013 and 0.0024 deg); pass epochs within 1.0 s (MARECS-A) and 1.9 s (GTO) after 60
days.  Before the long-period J2 terms, the exact pole and the splitting, the GTO's Omega was
0.0099 deg off: the year-binned pole (8 arcsec off in mid-2024) and the long-period terms
0.0048 deg, and adding the mid-step change to the J2-propagated end state (unturned by half a
step of J2 precession) 0.004 deg, the same way every step.
Not modelled: the luni-solar short-period terms within a revolution (~0.1-0.2 km in r_p at a
pass), solar radiation pressure, Earth harmonics beyond J2.

Symbols: n = sqrt(mu/a^3) mean motion, d third-body distance, K2 = mu_3 a^2/d^3,
K3 = 15/16 mu_3 a^3/d^4, K4 = 3/64 mu_3 a^4/d^5.
"""

from __future__ import annotations

import numpy as np

from ...constants import MU_EARTH, MU_MOON, MU_SUN
from ...models.vectors import cross
from ...models.moon import moon_position
from ...models.sun import sun_position
from ..._validation import as_finite
from . import j2
from .kepler import KeplerElements, perigee_frame


def milankovitch_vectors(elements: KeplerElements) -> tuple[np.ndarray, np.ndarray]:
    """(e, j): e xi_p and sqrt(1 - e^2) zeta_p in EME2000, shapes elements.shape + (3,)."""
    A = perigee_frame(elements)
    e = elements.e[..., None]
    return e * A[..., 0, :], np.sqrt(1.0 - e * e) * A[..., 2, :]


def with_milankovitch_vectors(elements: KeplerElements, e_vec, j_vec) -> KeplerElements:
    """``elements`` with e, i, Omega, omega from (e, j); a, M and the epoch kept.

    Only the direction of j is used (the orbit normal); e is projected onto the plane normal to
    it, so that rounding or a finite step cannot tilt the perigee out of the orbit plane.
    """
    return elements.with_(**_angles_from_milankovitch(e_vec, j_vec))


def _angles_from_milankovitch(e_vec, j_vec) -> dict[str, np.ndarray]:
    """e, i, Omega, omega of ``with_milankovitch_vectors`` (unchecked, a dict for ``with_``)."""
    zeta = j_vec / np.linalg.norm(j_vec, axis=-1, keepdims=True)
    e_vec = e_vec - np.sum(e_vec * zeta, axis=-1, keepdims=True) * zeta
    e = np.linalg.norm(e_vec, axis=-1)
    i = np.arctan2(np.hypot(zeta[..., 0], zeta[..., 1]), zeta[..., 2])
    raan = np.arctan2(zeta[..., 0], -zeta[..., 1])
    node = np.stack([np.cos(raan), np.sin(raan), np.zeros_like(raan)], axis=-1)
    # omega: angle from the node to e about zeta
    argp = np.arctan2(np.sum(np.cross(node, e_vec) * zeta, axis=-1), np.sum(node * e_vec, axis=-1))
    return {"e": e, "i": i, "raan": raan, "argp": argp}


def third_body_rates(a, e_vec, j_vec, r_body, mu_body: float, *, mu: float = MU_EARTH):
    """Single-averaged (l = 2, 3, 4) rates of e, j and M from one third body.

    Parameters
    ----------
    a : array_like, shape (...), m (mean semi-major axis)
    e_vec, j_vec : ndarray, shape (..., 3)
        Milankovitch vectors (``milankovitch_vectors``), EME2000.
    r_body : ndarray, shape (..., 3), m
        Geocentric position of the third body, EME2000.
    mu_body : float, m^3 s^-2 (or an array of shape r_body.shape[:-1] + (1,), for several bodies at once)
    mu : float, m^3 s^-2 (the Earth's)

    Returns
    -------
    (de_dt, dj_dt, dM_dt) : ndarrays, shapes (..., 3), (..., 3), (...), 1/s and rad/s
        dM_dt is the third body's part of the mean-anomaly rate (Lagrange's equation; it
        grows as 1/e for e -> 0, where M is undefined, and is 0 at e = 0).

    Notes
    -----
    Module notes for the equations and their check.  Valid for a (1 + e) << d (error
    ~(a (1 + e)/d)^3 relative).
    """
    a = np.asarray(a, dtype=float)[..., None]
    d = np.linalg.norm(r_body, axis=-1, keepdims=True)
    d_hat = r_body / d
    u = np.sum(e_vec * d_hat, axis=-1, keepdims=True)
    w = np.sum(j_vec * d_hat, axis=-1, keepdims=True)
    e2 = np.sum(e_vec * e_vec, axis=-1, keepdims=True)
    u2, w2 = u * u, w * w
    K2 = mu_body * a * a / d**3
    K3 = 15.0 / 16.0 * mu_body * a**3 / d**4
    K4 = 3.0 / 64.0 * mu_body * a**4 / d**5
    # <R> = <R_2> + <R_3> + <R_4> (module notes) and its partial derivatives in (e . e, u, w)
    R2 = K2 * (0.25 - 1.5 * e2 + 3.75 * u2 - 0.75 * w2)
    R3 = K3 * u * (-1.0 + 8.0 * e2 - 35.0 / 3.0 * u2 + 5.0 * w2)
    R4 = K4 * (80.0 * e2 * e2 - 700.0 * e2 * u2 + 100.0 * e2 * w2 - 20.0 * e2 + 735.0 * u2 * u2
               - 490.0 * u2 * w2 + 70.0 * u2 + 35.0 * w2 * w2 - 30.0 * w2 + 3.0)
    a_dR_da = 2.0 * R2 + 3.0 * R3 + 4.0 * R4  # <R_l> is proportional to a^l
    dR_de2 = -1.5 * K2 + 8.0 * K3 * u + K4 * (160.0 * e2 - 700.0 * u2 + 100.0 * w2 - 20.0)
    dR_du = (7.5 * K2 * u + K3 * (-1.0 + 8.0 * e2 - 35.0 * u2 + 5.0 * w2)
             + K4 * u * (-1400.0 * e2 + 2940.0 * u2 - 980.0 * w2 + 140.0))
    dR_dw = -1.5 * K2 * w + 10.0 * K3 * u * w + K4 * w * (200.0 * e2 - 980.0 * u2 + 140.0 * w2 - 60.0)
    grad_e = 2.0 * dR_de2 * e_vec + dR_du * d_hat
    grad_j = dR_dw * d_hat
    scale = 1.0 / (np.sqrt(mu / a**3) * a * a)  # 1 / (n a^2)
    de_dt = scale * (cross(j_vec, grad_e) + cross(e_vec, grad_j))
    dj_dt = scale * (cross(j_vec, grad_j) + cross(e_vec, grad_e))
    # Lagrange: dM/dt - n = -2/(n a) dR/da - eta^2/(n a^2 e) dR/de (angles fixed), with
    # eta^2/e dR/de = eta^2/e^2 (e . grad_e R) - j . grad_j R
    inv_e2 = np.divide(1.0, e2, out=np.zeros_like(e2), where=e2 > 0.0)  # M is undefined for e = 0
    dR_de = (1.0 - e2) * inv_e2 * np.sum(e_vec * grad_e, axis=-1, keepdims=True) - w * dR_dw
    dM_dt = -scale * (2.0 * a_dR_da + dR_de)
    return de_dt, dj_dt, dM_dt[..., 0]


def luni_solar_rates(elements: KeplerElements, *, mu: float = MU_EARTH):
    """Sum of the Sun's and the Moon's ``third_body_rates`` at ``elements.epoch`` (mean elements)."""
    return _rates(elements, *milankovitch_vectors(elements), mu)


def _rates(elements: KeplerElements, e_vec, j_vec, mu: float):
    """``luni_solar_rates`` with the Milankovitch vectors of ``elements`` given (the two bodies in one call)."""
    bodies = np.stack([sun_position(elements.epoch), moon_position(elements.epoch)])
    mu_bodies = np.array([MU_SUN, MU_MOON]).reshape((2,) + (1,) * (bodies.ndim - 1))
    return tuple(x[0] + x[1] for x in third_body_rates(elements.a, e_vec, j_vec, bodies, mu_bodies, mu=mu))


def _mean_disturbing_function(a, e_vec, j_vec, r_body, mu_body: float):
    """<R_2> + <R_3> + <R_4> of one third body on the mean ellipse (module notes), m^2/s^2."""
    a = np.asarray(a, dtype=float)
    d = np.linalg.norm(r_body, axis=-1)
    d_hat = r_body / d[..., None]
    u, w = np.sum(e_vec * d_hat, axis=-1), np.sum(j_vec * d_hat, axis=-1)
    e2 = np.sum(e_vec * e_vec, axis=-1)
    u2, w2 = u * u, w * w
    return (mu_body * a * a / d**3 * (0.25 - 1.5 * e2 + 3.75 * u2 - 0.75 * w2)
            + 15.0 / 16.0 * mu_body * a**3 / d**4 * u * (-1.0 + 8.0 * e2 - 35.0 / 3.0 * u2 + 5.0 * w2)
            + 3.0 / 64.0 * mu_body * a**4 / d**5 * (80.0 * e2 * e2 - 700.0 * e2 * u2 + 100.0 * e2 * w2 - 20.0 * e2
                                                   + 735.0 * u2 * u2 - 490.0 * u2 * w2 + 70.0 * u2 + 35.0 * w2 * w2
                                                   - 30.0 * w2 + 3.0))


def osculating_to_mean(elements: KeplerElements, *, mu: float = MU_EARTH) -> KeplerElements:
    """Mean elements of an osculating state under J2 and the Sun and Moon.

    ``j2.osculating_to_mean``, then the Sun's and the Moon's short-period part of a removed:
    with the third bodies fixed over one revolution, v^2/2 - mu/r - R_3 is constant along it,
    so 1/a_mean = 1/a_J2 - 2 (<R_3> - R_3(r))/mu, R_3(r) = mu_3 (1/|d - r| - 1/d - r . d/d^3)
    the disturbing function at the actual position and <R_3> its average (l = 2-4).  For
    MARECS-A at perigee this moves the mean a by ~30 m, i.e. 0.07 s per revolution of timing
    (tests/propagator/test_luni_solar.py).
    """
    from .kepler import state_vectors

    mean = j2.osculating_to_mean(elements)
    r, _ = state_vectors(elements, mu)
    return mean.with_(a=1.0 / (1.0 / mean.a - _short_period_inverse_a(mean, r, mu)))


def mean_to_osculating(mean: KeplerElements, *, mu: float = MU_EARTH) -> KeplerElements:
    """Osculating elements of J2 + Sun + Moon mean ones: the inverse of :func:`osculating_to_mean`.

    The J2 mean a that :func:`osculating_to_mean` started from, 1/a_J2 = 1/a + 2 (<R_3> -
    R_3(r))/mu, with r the J2 osculating position of ``mean`` (this a moves it by ~10 m, which
    changes R_3(r) by ~1e-5 m^2/s^2: 1e-5 m in a), then ``j2.mean_to_osculating`` of it (adding
    the Sun's and Moon's part to the J2 osculating a instead leaves the J2 short-period part of
    that change out: 0.3 m at a GTO perigee).  At a scenario's first pass the user's own
    osculating a and perigee radius come back to < 1 mm (without it: +31.9 m in a for MARECS-A;
    tests/propagator/test_luni_solar.py).
    """
    from .kepler import state_vectors

    r, _ = state_vectors(j2.mean_to_osculating(mean), mu)
    return j2.mean_to_osculating(mean.with_(a=1.0 / (1.0 / mean.a + _short_period_inverse_a(mean, r, mu))))


def _short_period_inverse_a(mean: KeplerElements, r, mu: float):
    """2 (<R_3> - R_3(r))/mu of the Sun and the Moon, 1/m: the short-period part of 1/a at position r.

    R_3(r) = mu_3 (1/|d - r| - 1/d - r . d/d^3) is the disturbing function at r and <R_3> its
    average (l = 2-4) on the mean ellipse; with the third bodies fixed over one revolution,
    v^2/2 - mu/r - R_3 is constant along it (:func:`osculating_to_mean`).
    """
    e_vec, j_vec = milankovitch_vectors(mean)
    correction = 0.0
    for body, mu_body in ((sun_position(mean.epoch), MU_SUN), (moon_position(mean.epoch), MU_MOON)):
        rel = body - r
        d = np.linalg.norm(body, axis=-1)
        R_here = mu_body * (1.0 / np.linalg.norm(rel, axis=-1) - 1.0 / d - np.sum(r * body, axis=-1) / d**3)
        correction = correction + 2.0 * (_mean_disturbing_function(mean.a, e_vec, j_vec, body, mu_body) - R_here) / mu
    return correction


def _j2_motion(elements: KeplerElements, dt, mu: float) -> KeplerElements:
    """J2 mean elements dt later: secular rates and the long-period terms, about the pole of date half-way.

    Unchecked (``j2.long_period_step``): the callers check the end of their chain of steps once.
    """
    return j2.long_period_step(elements, np.asarray(dt, dtype=float), mu=mu, exact_pole=True)


def _step(mid: KeplerElements, first_half, dt, rates, mu: float, vectors=None) -> KeplerElements:
    """Strang splitting: ``mid`` (J2 for ``first_half`` ~ dt/2), the Sun's and Moon's change (``rates`` x dt)
    there, J2 for the rest of dt.

    Adding the change, computed half-way, to the J2-propagated end state instead leaves it
    unturned by the J2 precession of the second half-step (~0.1 deg for a GTO), a
    first-order splitting error that drifts the same way every step: it moved Omega of
    MARECS-A and of the 6-deg GTO by 0.004 deg in 60 days (tests/propagator/test_luni_solar.py).
    ``vectors``: ``milankovitch_vectors(mid)`` if the caller has them.  Unchecked (``_j2_motion``).
    """
    step = np.asarray(dt, dtype=float)
    de_dt, dj_dt, dM_dt = rates
    e_vec, j_vec = milankovitch_vectors(mid) if vectors is None else vectors
    kicked = mid._derived(**_angles_from_milankovitch(e_vec + de_dt * step[..., None], j_vec + dj_dt * step[..., None]),
                          mean_anomaly=mid.mean_anomaly + dM_dt * step)
    return _j2_motion(kicked, step - first_half, mu)


def advance_mean_elements(elements: KeplerElements, dt, *, mu: float = MU_EARTH) -> KeplerElements:
    """Mean elements dt seconds later under J2 (secular) plus the Sun and Moon (midpoint rule).

    Parameters
    ----------
    elements : KeplerElements, element_type "mean", epochs within the Moon series' 1950-2050
    dt : array_like, s, at most about one revolution (the step between two perigees)

    Raises
    ------
    ValueError
        For osculating elements, non-finite dt, or an epoch outside 1950-2050
        (``models.moon.moon_position``).
    """
    j2._require(elements, "mean", "advance_mean_elements", "convert with luni_solar.osculating_to_mean(elements) first")
    half = 0.5 * as_finite("dt", dt)
    mid = _j2_motion(elements, half, mu)
    vectors = milankovitch_vectors(mid)
    return _step(mid, half, dt, _rates(mid, *vectors, mu), mu, vectors).with_()  # checked once


def next_perigee(elements: KeplerElements, *, mu: float = MU_EARTH, path=None) -> tuple[KeplerElements, np.ndarray]:
    """Mean elements at the next mean-perigee passage (M = 0) under J2 + Sun + Moon, and the time to it.

    The time is (2 pi - M) / (dM/dt of J2 + that of the Sun and Moon), the rates taken half-way
    (the midpoint found with the J2 rate alone, 0.1 s from the true one; the splitting of
    ``_step`` takes its J2 half-steps on either side of that point).  Computed by the compiled
    loop of ``luni_solar_kernel`` (its plain path on small jobs, ``gtoattitude._jit``), which
    agrees with :func:`next_perigee_arrays` to rounding; ``path`` as the switch's.

    Returns
    -------
    (KeplerElements with mean_anomaly 0, dt in s)
    """
    passes, dt = perigee_passes(elements, 1, mu=mu, path=path)
    return passes[0], dt[0]


def perigee_passes(elements: KeplerElements, n_passes: int, *, mu: float = MU_EARTH,
                   path=None) -> tuple[KeplerElements, np.ndarray]:
    """The next ``n_passes`` mean perigees of each orbit, stepped one after the other (:func:`next_perigee`).

    Returns KeplerElements of shape (n_passes,) + elements.shape (mean, M = 0) and the times
    between passes, s, of the same shape.  Epochs within the Moon series' 1950-2050.
    """
    from ...models.moon import _centuries as _moon_centuries
    from .luni_solar_kernel import perigee_steps

    j2._require(elements, "mean", "next_perigee", "convert with luni_solar.osculating_to_mean(elements) first")
    _moon_centuries(elements.epoch)  # the Moon series' years (the midpoints lie between the passes)
    shape = elements.shape
    angles, epochs, dt = perigee_steps(elements.a, elements.e, elements.i, elements.raan, elements.argp,
                                       elements.mean_anomaly, elements.epoch, n_passes, mu=mu, path=path)
    _moon_centuries(epochs)
    full = (n_passes,) + shape
    a = np.broadcast_to(elements.a, shape)
    passes = KeplerElements(np.broadcast_to(a, full), *(angles[..., k].reshape(full) for k in range(4)),
                            np.zeros(full), epochs.reshape(full), "mean")  # the one check of the chain
    return passes, dt.reshape(full)


def next_perigee_arrays(elements: KeplerElements, *, mu: float = MU_EARTH) -> tuple[KeplerElements, np.ndarray]:
    """:func:`next_perigee` in numpy calls on the element arrays: the reference of its compiled loop.

    The time is (2 pi - M) / (dM/dt of J2 + that of the Sun and Moon), the rates taken half-way
    (the midpoint found with the J2 rate alone, 0.1 s from the true one; the splitting of
    ``_step`` takes its J2 half-steps on either side of that point).

    Returns
    -------
    (KeplerElements with mean_anomaly 0, dt in s)
    """
    remaining = 2.0 * np.pi - elements.mean_anomaly
    m_rate = j2.mean_anomaly_rate(elements, mu=mu, exact_pole=True)  # also checks that the elements are mean
    half = 0.5 * remaining / m_rate
    mid = _j2_motion(elements, half, mu)
    vectors = milankovitch_vectors(mid)
    rates = _rates(mid, *vectors, mu)
    dt = remaining / (m_rate + rates[2])
    # the one check of the chain of unchecked steps (``_j2_motion``)
    return _step(mid, half, dt, rates, mu, vectors).with_(mean_anomaly=np.zeros(elements.shape)), dt


def next_perigee_reference(elements: KeplerElements, *, mu: float = MU_EARTH) -> tuple[KeplerElements, np.ndarray]:
    """:func:`next_perigee` written plainly: the readable reference of its fast path.

    Every copy of the elements goes through the checks of the public functions
    (``j2.propagate_with_long_period``, :func:`with_milankovitch_vectors`, ``with_``), the Sun
    and the Moon in two calls of :func:`third_body_rates`.  Same bits as :func:`next_perigee_arrays`
    when ``_cross`` is ``np.cross`` (tests/propagator/test_luni_solar.py); scripts/bench_propagate.py
    times one against the other.
    """
    def rates(x):
        e_vec, j_vec = milankovitch_vectors(x)
        sun = third_body_rates(x.a, e_vec, j_vec, sun_position(x.epoch), MU_SUN, mu=mu)
        moon = third_body_rates(x.a, e_vec, j_vec, moon_position(x.epoch), MU_MOON, mu=mu)
        return [s_part + m_part for s_part, m_part in zip(sun, moon)]

    remaining = 2.0 * np.pi - elements.mean_anomaly
    m_rate = j2.mean_anomaly_rate(elements, mu=mu, exact_pole=True)
    half = 0.5 * remaining / m_rate
    mid = j2.propagate_with_long_period(elements, half, mu=mu, exact_pole=True)
    de_dt, dj_dt, dM_dt = rates(mid)
    dt = remaining / (m_rate + dM_dt)
    e_vec, j_vec = milankovitch_vectors(mid)
    kicked = with_milankovitch_vectors(mid, e_vec + de_dt * dt[..., None], j_vec + dj_dt * dt[..., None])
    end = j2.propagate_with_long_period(kicked.with_(mean_anomaly=mid.mean_anomaly + dM_dt * dt), dt - half,
                                        mu=mu, exact_pole=True)
    return end.with_(mean_anomaly=np.zeros(elements.shape)), dt
