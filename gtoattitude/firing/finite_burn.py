"""A finite apogee-engine burn: thrust along the inertially fixed spin axis, with mass flow.

During the burn the orbit is integrated in osculating Cartesian EME2000 coordinates (Cowell),
time in UTC seconds from ignition:

    r'' = -mu r / r^3 + a_J2(r) + a_Sun(r, t) + a_Moon(r, t) + F(t) / m(t) u,   m' = -F / (Isp g0),

* a_J2 about the Earth's pole of date p at ignition (``models.earth.pole_of_date``, the pole the
  J2 mean elements turn about, ``propagator/orbit/j2.py``): 3/2 J2 mu R^2 / r^4 ((5 s^2 - 1) r/r - 2 s p),
  s = r.p / r;
* the Sun and the Moon as third bodies (direct minus indirect term), mu_b ((d - r)/|d - r|^3
  - d/|d|^3), d from ``models/sun.py`` and ``models/moon.py``, each coordinate fitted over the
  burn by a Chebyshev series of degree :data:`BODY_DEGREE` in time (the Moon moves ~1 deg of its
  orbit in a 2-hour burn: the fit's error is ~1e-15 of |d|);
* u the thrust direction, fixed in EME2000 (the spin-averaged thrust of a spinner is along
  its axis, which no torque turns during the burn in this model); F(t), Isp(t) those of
  ``models/engine.py``: at constant thrust and Isp the mass decreases linearly, m(t) is exact
  and not integrated, and Delta v = g0 Isp ln(m0 / m1); with a start-up profile the mass
  (m' = -F / (Isp g0)) and the ideal Delta v (int F / m dt) are integrated with the orbit.

J2 and the Sun and Moon follow the switches of the revolution loop's model (``j2``,
``luni_solar`` of :func:`fly_burn`), so that a burn and the arcs around it see the same forces.

The integration is scipy's DOP853 (:data:`RTOL`, :data:`ATOL_R`, :data:`ATOL_V`) from ignition
to cut-off: the thrust switches exactly at both ends.  k burns (trial burns of a targeting
solver, or ensemble members) are one system of 6 k equations in the normalised time
tau = t / T_j in [0, 1], so that every burn ends at tau = 1 and one call integrates all of them.
``tests/firing/test_finite_burn.py`` checks it against an independent Cowell integration in
physical time with the mass as a state variable.

The impulsive reference of the same burn (:func:`arc_loss`) adds the burn's ideal Delta v
(int F / m dt; g0 Isp ln(m0 / m1) at constant Isp, Tsiolkovsky) along u at the burn's centre to
the coasting orbit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_finite, positive, unit_vectors
from ..constants import G0, J2_EARTH, MU_EARTH, MU_MOON, MU_SUN, R_EARTH
from ..models.earth import pole_of_date
from ..models.engine import EngineModel
from ..models.moon import moon_position
from ..models.sun import sun_position
from ..propagator.orbit.kepler import KeplerElements, elements_from_state, seconds_to_timedelta

RTOL = 1e-11
"""Relative tolerance of the DOP853 burn integration."""
ATOL_R = 1e-4
"""m, absolute tolerance on the position."""
ATOL_V = 1e-7
"""m/s, absolute tolerance on the velocity (and on the Delta v, integrated with a thrust profile)."""
ATOL_M = 1e-7
"""kg, absolute tolerance on the mass (integrated with a thrust profile)."""
BODY_DEGREE = 10
"""Degree of the Chebyshev fit of the Sun's and the Moon's positions over a burn."""


@dataclass(frozen=True, slots=True)
class BurnArc:
    """The state at cut-off of a finite burn (osculating, EME2000), shapes (..., 3) and (...).

    Attributes
    ----------
    r, v : ndarray, m and m/s
    mass : ndarray, kg
    cutoff : numpy.datetime64 array, UTC
    delta_v : ndarray, m/s, ideal Delta v int F / m dt (g0 Isp ln(m0 / m1) at constant Isp)
    propellant : ndarray, kg
    """

    r: np.ndarray
    v: np.ndarray
    mass: np.ndarray
    cutoff: np.ndarray
    delta_v: np.ndarray
    propellant: np.ndarray

    def __getitem__(self, index) -> BurnArc:
        return BurnArc(*(np.asarray(getattr(self, f))[index] for f in self.__slots__))

    def elements(self) -> KeplerElements:
        """Osculating elements at cut-off."""
        return elements_from_state(self.r, self.v, self.cutoff)


def _norm(x):
    return np.sqrt(np.sum(x * x, axis=-1, keepdims=True))


def _central(r, pole):
    """Point mass and J2 about ``pole``: -mu r / r^3 + 3/2 J2 mu R^2 / r^4 ((5 s^2 - 1) r/r - 2 s p); no J2 if None."""
    rn = _norm(r)
    if pole is None:
        return -MU_EARTH * r / rn**3
    s = np.sum(r * pole, axis=-1, keepdims=True) / rn
    return -MU_EARTH * r / rn**3 + 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**4 * (
        (5.0 * s * s - 1.0) * r / rn - 2.0 * s * pole)


def _third_bodies(r, sun, moon):
    """mu_b ((d - r) / |d - r|^3 - d / |d|^3) summed over the Sun and the Moon."""
    total = 0.0
    for body, mu_body in ((sun, MU_SUN), (moon, MU_MOON)):
        d = body - r
        total = total + mu_body * (d / _norm(d) ** 3 - body / _norm(body) ** 3)
    return total


def _body_series(ignition, duration):
    """Chebyshev coefficients (k, 2, 3, BODY_DEGREE + 1) of the Sun's and Moon's positions in tau in [0, 1]."""
    nodes = 0.5 * (1.0 - np.cos(np.pi * (np.arange(BODY_DEGREE + 1) + 0.5) / (BODY_DEGREE + 1)))  # in [0, 1]
    epochs = ignition[:, None] + seconds_to_timedelta(duration[:, None] * nodes)  # (k, n)
    bodies = np.stack([sun_position(epochs), moon_position(epochs)], axis=1)  # (k, 2, n, 3)
    fit = np.polynomial.chebyshev.chebfit(2.0 * nodes - 1.0, np.moveaxis(bodies, 2, 0).reshape(nodes.size, -1),
                                          BODY_DEGREE)
    return fit.T.reshape(bodies.shape[0], 2, 3, BODY_DEGREE + 1)


def fly_burn(r0, v0, ignition, mass0, engine: EngineModel, direction, duration, *, j2: bool = True,
             luni_solar: bool = True, thrust_scale=1.0, isp_scale=1.0) -> BurnArc:
    """Integrate constant-attitude burns from ignition to cut-off (module docstring).

    Parameters
    ----------
    r0, v0 : array_like (k, 3) or (3,), m and m/s, osculating EME2000 state at ignition
    ignition : numpy.datetime64 or array (k,), UTC
    mass0 : array_like (k,) or scalar, kg, mass at ignition
    engine : EngineModel
        Thrust and Isp (``models/engine.py``); with a profile, the mass and the Delta v are
        integrated with the orbit.
    direction : array_like (k, 3) or (3,), unit thrust direction (EME2000), fixed during the burn
    duration : array_like (k,) or scalar, s, > 0
    j2, luni_solar : bool
        Include J2, and the Sun and Moon (the switches of the revolution loop's model;
        ``luni_solar`` without ``j2`` is allowed here).
    thrust_scale, isp_scale : array_like (k,) or scalar, > 0
        Factors on the engine's thrust and Isp for each burn (execution errors of a Monte Carlo
        member, ``firing/campaign_plan.py``): F -> s_F F(t), Isp -> s_I Isp(t), so the mass flow
        is s_F / s_I times the engine's; default 1.

    Returns
    -------
    BurnArc
        Shapes (k, 3) and (k,), or (3,) and () when every input is one burn.

    Raises
    ------
    ValueError
        A burn that would spend the whole mass, or a non-positive duration.
    """
    from scipy.integrate import solve_ivp

    r, v = as_finite("r0", r0), as_finite("v0", v0)
    u = unit_vectors("direction", direction)
    duration = positive("duration", duration, unit="s")
    mass0 = positive("mass0", mass0, unit="kg")
    ignition = np.asarray(ignition, dtype="datetime64[ns]")
    single = r.ndim == 1 and v.ndim == 1 and u.ndim == 1 and all(np.ndim(x) == 0 for x in (duration, mass0, ignition))
    shape = np.broadcast_shapes(r.shape[:-1], v.shape[:-1], u.shape[:-1], np.shape(duration), np.shape(mass0),
                                ignition.shape)
    thrust_scale = positive("thrust_scale", thrust_scale)
    isp_scale = positive("isp_scale", isp_scale)
    shape = np.broadcast_shapes(shape, np.shape(thrust_scale), np.shape(isp_scale))
    single = single and np.ndim(thrust_scale) == 0 and np.ndim(isp_scale) == 0
    k = int(np.prod(shape)) if shape else 1
    r, v, u = (np.broadcast_to(x, shape + (3,)).reshape(k, 3) for x in (r, v, u))
    duration, mass0, fs, fi = (np.broadcast_to(x, shape).reshape(k).astype(float)
                               for x in (duration, mass0, thrust_scale, isp_scale))
    ignition = np.broadcast_to(ignition, shape).reshape(k)
    flow_scale = fs / fi
    burnt = engine.propellant(duration) * flow_scale
    if np.any(burnt >= mass0):
        j = int(np.argmax(burnt - mass0))
        raise ValueError(f"duration: a {duration[j]:.1f}-s burn at {engine.thrust:g} N spends {burnt[j]:.1f} kg, "
                         f"more than the mass at ignition ({mass0[j]:.1f} kg)")
    pole = pole_of_date(ignition) if j2 else None  # (k, 3)
    coefficients = _body_series(ignition, duration).T if luni_solar else None  # (n, 3, 2, k): chebval sums axis 0
    profile = engine.has_profile
    mdot, thrust = engine.steady_mass_flow * flow_scale, engine.thrust * fs
    T = duration[:, None]

    def rhs(tau, y):
        # d/dtau = T d/dt; t = tau T; m(t) = m0 - mdot t (steady) or a state (profile: m' = -mdot(t), dv' = F / m)
        if profile:
            t = tau * duration
            force, mass = engine.thrust_at(t) * fs, y[6 * k:7 * k]
        else:
            force, mass = thrust, mass0 - mdot * duration * tau
        accel = force / mass
        y = y[:6 * k].reshape(2, k, 3)
        acc = _central(y[0], pole) + accel[:, None] * u
        if coefficients is not None:
            sun, moon = np.transpose(np.polynomial.chebyshev.chebval(2.0 * tau - 1.0, coefficients), (1, 2, 0))
            acc = acc + _third_bodies(y[0], sun, moon)
        out = [(T * y[1]).ravel(), (T * acc).ravel()]
        if profile:
            out += [-duration * engine.mass_flow_at(t) * flow_scale, duration * accel]
        return np.concatenate(out)

    y0 = [r.ravel(), v.ravel()] + ([mass0, np.zeros(k)] if profile else [])
    atol = [np.full(3 * k, ATOL_R), np.full(3 * k, ATOL_V)] + ([np.full(k, ATOL_M), np.full(k, ATOL_V)] if profile
                                                               else [])
    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate(y0), method="DOP853", rtol=RTOL, atol=np.concatenate(atol),
                    t_eval=[1.0])
    if not sol.success:
        raise RuntimeError(f"the burn integration failed: {sol.message}")
    y1 = sol.y[:, -1]
    r1, v1 = y1[:6 * k].reshape(2, k, 3)
    if profile:
        mass1, delta_v = y1[6 * k:7 * k], y1[7 * k:]
    else:
        mass1 = mass0 - burnt
        delta_v = engine.isp * fi * G0 * np.log(mass0 / mass1)
    out = BurnArc(r1.reshape(shape + (3,)), v1.reshape(shape + (3,)), mass1.reshape(shape),
                  (ignition + seconds_to_timedelta(duration)).reshape(shape), delta_v.reshape(shape),
                  (mass0 - mass1).reshape(shape))
    return out[()] if single else out


def apsides_and_inclination(r, v, epoch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Osculating (r_p, r_a, i) of a state (m, m, rad)."""
    el = elements_from_state(r, v, epoch)
    return el.a * (1.0 - el.e), el.a * (1.0 + el.e), el.i


@dataclass(frozen=True, slots=True)
class ArcLoss:
    """The finite burn against the impulsive one of the same Delta v along u at the burn's centre.

    Attributes
    ----------
    equivalent_delta_v : float, m/s
        The impulsive Delta v along u that gives the finite burn's perigee radius.
    delta_v_loss : float, m/s
        Finite Delta v minus ``equivalent_delta_v`` (what the arc costs).
    perigee, apogee, inclination : float, m, m, rad
        Finite minus impulsive (same Delta v) osculating r_p, r_a and i after the burn.
    """

    equivalent_delta_v: float
    delta_v_loss: float
    perigee: float
    apogee: float
    inclination: float


def arc_loss(arc: BurnArc, r_centre, v_centre, centre, direction) -> ArcLoss:
    """:class:`ArcLoss` of one burn (scalar members): ``r_centre, v_centre`` the coasting state at ``centre``.

    The equivalent impulse is found by bracketing the perigee radius, monotonic in Delta v along
    an apogee thrust direction over [0, 2 Delta v] (scipy ``brentq`` to 1 mm/s).
    """
    from scipy.optimize import brentq

    u = unit_vectors("direction", direction)
    rp, ra, i = apsides_and_inclination(arc.r, arc.v, arc.cutoff)
    dv = float(arc.delta_v)

    def after(x):
        return apsides_and_inclination(r_centre, v_centre + x * u, centre)

    rp_imp, ra_imp, i_imp = after(dv)
    try:
        equivalent = brentq(lambda x: float(after(x)[0] - rp), 0.0, 2.0 * dv, xtol=1e-3)
    except ValueError:  # the perigee is not bracketed (e.g. a burn that lowers it): report the Delta v itself
        equivalent = dv
    return ArcLoss(equivalent, dv - equivalent, float(rp - rp_imp), float(ra - ra_imp), float(i - i_imp))
