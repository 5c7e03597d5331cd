"""Two-body (Keplerian) orbit layer: elements, Kepler's equation, state vectors, perigee frame.

This is the orbit model of the paper's section "Orbit Model" (Eqs. 44-47) and the perigee
reference frame whose rotation matrix A is Eq. (59b).  Everything is vectorized: a
``KeplerElements`` record holds a whole ensemble, and every function broadcasts.

Frames and conventions are written down once in ``docs/frames.md``: the inertial frame is
EME2000 (GCRS to well below our accuracy), vectors carry xyz on the last axis, and the
perigee frame (xi_p, eta_p, zeta_p) is (towards perigee, along the perigee velocity, orbit
normal).

Symbols
-------
a      semi-major axis, m                     e      eccentricity, in [0, 1)
i      inclination, rad, in [0, pi]           raan   right ascension of the ascending node Omega, rad
argp   argument of perigee omega, rad         mean_anomaly  M, rad
E      eccentric anomaly, rad                 f      true anomaly, rad
s_e    sqrt(1 - e^2) (paper's symbol)         mu     gravitational parameter, m^3 s^-2
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..._validation import first_offender, as_finite, choice, in_range, positive
from ...constants import DEG, MU_EARTH, R_EARTH

TWO_PI = 2.0 * np.pi
ELEMENT_TYPES = ("osculating", "mean")
EARTH_SHAPES = ("spherical", "wgs84")

# Kepler solver: stop when the Newton step is below this (rad); the iteration is monotone
# (see solve_kepler), so the remaining error is of the order of the square of the last step.
_KEPLER_STEP_TOL = 1e-15
_KEPLER_MAX_ITER = 60  # worst case e = 0.999999, M -> 0 needs about 30 (tests/propagator/test_orbit.py)

# elements_from_state: below these the eccentricity vector / node line are undefined (docs).
_CIRCULAR_TOL = 1e-11  # eccentricity below which omega := 0 (perigee at the node)
_EQUATORIAL_TOL = 1e-11  # |node vector| / |h| below which Omega := 0 (node on the X axis)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped into [0, 2 pi)."""
    wrapped = np.mod(angle, TWO_PI)
    # np.mod can return exactly 2 pi for tiny negative inputs
    return np.where(wrapped >= TWO_PI, 0.0, wrapped)


def _as_epoch(epoch) -> np.ndarray:
    try:
        arr = np.asarray(epoch, dtype="datetime64[ns]")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"epoch must be a numpy.datetime64 (UTC) or an array of them, got {epoch!r}") from exc
    bad = np.isnat(arr)
    if bad.any():
        raise first_offender("epoch", arr, bad, "a valid date (not NaT)")
    return arr


_ANGLE_FIELDS = ("raan", "argp", "mean_anomaly")
_FIELDS = ("a", "e", "i", *_ANGLE_FIELDS, "epoch")  # all but element_type


@dataclass(frozen=True, slots=True)
class KeplerElements:
    """Classical orbital elements of one orbit or of an ensemble (one record, array fields).

    Parameters
    ----------
    a : array_like, m, > 0
        Semi-major axis.
    e : array_like, in [0, 1)
        Eccentricity.
    i : array_like, rad, in [0, pi]
        Inclination to the EME2000 equator.
    raan : array_like, rad
        Right ascension of the ascending node Omega; wrapped into [0, 2 pi).
    argp : array_like, rad
        Argument of perigee omega; wrapped into [0, 2 pi).
    mean_anomaly : array_like, rad
        Mean anomaly M at ``epoch``; wrapped into [0, 2 pi).
    epoch : numpy.datetime64 or array of them, UTC
        Stored with ns precision.
    element_type : {"osculating", "mean"}
        "osculating": the two-body orbit tangent to the state at ``epoch``.  "mean":
        first-order J2 mean elements (Brouwer-Lyddane short-period terms in Kozai's
        zero-average convention, so mean = one-revolution average of osculating); see
        ``gtoattitude.propagator.orbit.j2`` and docs/frames.md.

    Notes
    -----
    All numeric fields and ``epoch`` are broadcast to one common shape, ``shape``; an
    ensemble of N orbits is one record of shape (N,), and ``elements[k]`` is member k.

    Raises
    ------
    ValueError
        For a <= 0, e outside [0, 1), i outside [0, pi], NaN or infinity anywhere, NaT
        epochs, an unknown element_type or fields that do not broadcast.
    """

    a: np.ndarray
    e: np.ndarray
    i: np.ndarray
    raan: np.ndarray
    argp: np.ndarray
    mean_anomaly: np.ndarray
    epoch: np.ndarray
    element_type: str = "osculating"

    def __post_init__(self):
        choice("element_type", self.element_type, ELEMENT_TYPES)
        values = {
            "a": positive("a", self.a, unit="m"),
            "e": in_range("e", self.e, 0.0, 1.0, high_inclusive=False),
            "i": in_range("i", self.i, 0.0, np.pi, unit="rad"),
            "raan": _wrap(as_finite("raan", self.raan)),
            "argp": _wrap(as_finite("argp", self.argp)),
            "mean_anomaly": _wrap(as_finite("mean_anomaly", self.mean_anomaly)),
            "epoch": _as_epoch(self.epoch),
        }
        try:
            shape = np.broadcast_shapes(*(v.shape for v in values.values()))
        except ValueError as exc:
            shapes = ", ".join(f"{k} {v.shape}" for k, v in values.items())
            raise ValueError(f"KeplerElements fields must broadcast to one shape, got {shapes}") from exc
        for name, value in values.items():
            object.__setattr__(self, name, np.broadcast_to(value, shape))

    @classmethod
    def from_degrees_km(
        cls,
        perigee_altitude_km,
        apogee_altitude_km,
        i_deg,
        raan_deg,
        argp_deg,
        mean_anomaly_deg,
        epoch,
        element_type: str = "osculating",
    ) -> KeplerElements:
        """Elements from perigee/apogee altitudes above the spherical Earth R_EARTH (km) and degrees.

        An edge convenience for TOML files and the CLI: altitudes are r - R_EARTH with the
        equatorial radius of constants.py (the "spherical" reading of ``perigee_altitude``).

        Raises
        ------
        ValueError
            If an altitude gives a radius <= 0 or the apogee is below the perigee.
        """
        hp = as_finite("perigee_altitude_km", perigee_altitude_km) * 1e3
        ha = as_finite("apogee_altitude_km", apogee_altitude_km) * 1e3
        r_p = positive("perigee radius (R_EARTH + perigee_altitude_km)", R_EARTH + hp, unit="m")
        r_a = R_EARTH + ha
        bad = r_a < r_p
        if bad.any():
            raise first_offender(
                "apogee_altitude_km", np.broadcast_to(ha / 1e3, bad.shape), bad, ">= perigee_altitude_km"
            )
        return cls(
            a=0.5 * (r_p + r_a),
            e=(r_a - r_p) / (r_a + r_p),
            i=as_finite("i_deg", i_deg) * DEG,
            raan=as_finite("raan_deg", raan_deg) * DEG,
            argp=as_finite("argp_deg", argp_deg) * DEG,
            mean_anomaly=as_finite("mean_anomaly_deg", mean_anomaly_deg) * DEG,
            epoch=epoch,
            element_type=element_type,
        )

    def with_(self, **changes) -> KeplerElements:
        """Copy with some fields replaced (``dataclasses.replace``; validation runs again)."""
        return dataclasses.replace(self, **changes)

    def _derived(self, **changes) -> KeplerElements:
        """``with_`` for values the propagator computed itself from checked ones: no range checks.

        Does what ``__post_init__`` does to valid input, so the bits are those of ``with_``: float64
        (datetime64[ns] for the epoch), the angles wrapped into [0, 2 pi), one broadcast shape.
        For the inner steps of a chain whose result is checked once (``luni_solar.next_perigee``):
        the checks cost ~0.2 ms per copy, a third of a one-satellite pass.
        """
        values = {name: getattr(self, name) for name in _FIELDS}  # already broadcast views
        for name, value in changes.items():
            if name == "epoch":
                values[name] = np.asarray(value, dtype="datetime64[ns]")
            elif name in _ANGLE_FIELDS:
                values[name] = _wrap(np.asarray(value, dtype=float))
            else:
                values[name] = np.asarray(value, dtype=float)
        shapes = {v.shape for v in values.values()}
        shape = next(iter(shapes)) if len(shapes) == 1 else np.broadcast_shapes(*shapes)
        new = object.__new__(KeplerElements)
        for name, value in values.items():
            if value.shape == shape:  # a read-only view of itself, as np.broadcast_to would give
                value = value.view()
                value.flags.writeable = False
            else:
                value = np.broadcast_to(value, shape)
            object.__setattr__(new, name, value)
        object.__setattr__(new, "element_type", self.element_type)
        return new

    @property
    def shape(self) -> tuple[int, ...]:
        """Common shape of all fields."""
        return self.a.shape

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("len() of a single-orbit (0-d) KeplerElements")
        return self.shape[0]

    def __getitem__(self, index) -> KeplerElements:
        return KeplerElements(
            a=self.a[index],
            e=self.e[index],
            i=self.i[index],
            raan=self.raan[index],
            argp=self.argp[index],
            mean_anomaly=self.mean_anomaly[index],
            epoch=self.epoch[index],
            element_type=self.element_type,
        )


# ---------------------------------------------------------------------------------------------
# Kepler's equation and the anomalies
# ---------------------------------------------------------------------------------------------


def _e_minus_sin_e(E: np.ndarray) -> np.ndarray:
    """E - sin E without cancellation for small |E| (series below 0.5 rad, 8 terms: < 1e-17)."""
    E2 = E * E
    series = E * E2 / 6.0
    term = series
    for k in range(1, 8):
        term = -term * E2 / ((2 * k + 2) * (2 * k + 3))
        series = series + term
    return np.where(np.abs(E) < 0.5, series, E - np.sin(E))


def solve_kepler(M, e) -> np.ndarray:
    """Eccentric anomaly E solving Kepler's equation M = E - e sin E, vectorized.

    Parameters
    ----------
    M : array_like, rad
        Mean anomaly (any real value).
    e : array_like, in [0, 1)
        Eccentricity; broadcasts against ``M``.

    Returns
    -------
    ndarray, rad
        E with E - M in [-e, e]: E lies in the same revolution as M.  Accurate to < 1e-14 rad
        for every e in [0, 1), including e = 0.999999 near M = 0 (tested against an extended
        precision residual).

    Notes
    -----
    M is reduced to m = |M| in [0, pi] (odd symmetry).  On [0, pi] the function
    g(E) = E - e sin E - m is increasing and convex (g'' = e sin E >= 0), and the start
    E0 = min(m + e, pi) has g(E0) >= 0 [g(m + e) = e (1 - sin(m + e)) >= 0, g(pi) = pi - m >= 0].
    Newton's method on an increasing convex function started right of the root decreases
    monotonically to the root, so it converges for every (m, e), quadratically at the end.
    g and g' are evaluated as (1 - e) E + e (E - sin E) and (1 - e) + 2 e sin^2(E/2) to avoid
    the cancellation that otherwise limits the accuracy to ~1e-10 rad for e -> 1, E -> 0.
    """
    M = np.asarray(M, dtype=float)
    e = np.asarray(e, dtype=float)
    M, e = np.broadcast_arrays(M, e)
    M_red = M - TWO_PI * np.round(M / TWO_PI)  # in [-pi, pi]
    m = np.abs(M_red)
    one_minus_e = 1.0 - e
    E = np.minimum(m + e, np.pi)
    active = np.ones(E.shape, dtype=bool)
    for _ in range(_KEPLER_MAX_ITER):
        g = one_minus_e * E + e * _e_minus_sin_e(E) - m
        dg = one_minus_e + 2.0 * e * np.sin(0.5 * E) ** 2
        step = g / dg
        # each element stops at its own convergence, so its result does not depend on the batch
        E = np.where(active, E - step, E)
        active = active & (np.abs(step) > _KEPLER_STEP_TOL * np.maximum(1.0, E))
        if not active.any():
            break
    return np.copysign(E, M_red) + (M - M_red)


def _beta(e: np.ndarray) -> np.ndarray:
    """beta = e / (1 + sqrt(1 - e^2)), the half-angle ratio of the anomaly conversions."""
    return e / (1.0 + np.sqrt(1.0 - e * e))


def eccentric_to_true(E, e) -> np.ndarray:
    """True anomaly f from eccentric anomaly E, keeping the revolution count of E.

    f = E + 2 atan2(beta sin E, 1 - beta cos E), beta = e / (1 + sqrt(1 - e^2)); this is
    tan(f/2) = sqrt((1+e)/(1-e)) tan(E/2) written without the branch jump at E = pi.
    """
    E = np.asarray(E, dtype=float)
    b = _beta(np.asarray(e, dtype=float))
    return E + 2.0 * np.arctan2(b * np.sin(E), 1.0 - b * np.cos(E))


def true_to_eccentric(f, e) -> np.ndarray:
    """Eccentric anomaly E from true anomaly f (inverse of ``eccentric_to_true``)."""
    f = np.asarray(f, dtype=float)
    b = _beta(np.asarray(e, dtype=float))
    return f - 2.0 * np.arctan2(b * np.sin(f), 1.0 + b * np.cos(f))


def eccentric_to_mean(E, e) -> np.ndarray:
    """Mean anomaly M = E - e sin E (Kepler's equation)."""
    E = np.asarray(E, dtype=float)
    return E - np.asarray(e, dtype=float) * np.sin(E)


def mean_motion(a, mu: float = MU_EARTH) -> np.ndarray:
    """Mean motion n = sqrt(mu / a^3), rad/s, for a in m."""
    a = np.asarray(a, dtype=float)
    return np.sqrt(mu / (a * a * a))


def period(a, mu: float = MU_EARTH) -> np.ndarray:
    """Keplerian period 2 pi / n, s."""
    return TWO_PI / mean_motion(a, mu)


def radius(E, a, e) -> np.ndarray:
    """Orbit radius r(E) = a (1 - e cos E), m (used in Eq. 46)."""
    return np.asarray(a, dtype=float) * (1.0 - np.asarray(e, dtype=float) * np.cos(E))


def velocity_perigee_frame(E, a, e, mu: float = MU_EARTH) -> np.ndarray:
    """Velocity in perigee-frame components (xi_p, eta_p, zeta_p), m/s, Eq. (44).

    v(E) = sqrt(mu/a) {-sin E xi_p + s_e cos E eta_p} / (1 - e cos E), s_e = sqrt(1 - e^2).

    Parameters
    ----------
    E : array_like, rad
    a : array_like, m
    e : array_like, in [0, 1)
    mu : float, m^3 s^-2
        The paper prints mu = 3.986e14 (constants.PAPER_MU_EARTH); the default is MU_EARTH.

    Returns
    -------
    ndarray, shape (..., 3), m/s
        The zeta_p component is zero.
    """
    E = np.asarray(E, dtype=float)
    a = np.asarray(a, dtype=float)
    e = np.asarray(e, dtype=float)
    scale = np.sqrt(mu / a) / (1.0 - e * np.cos(E))
    xi = -np.sin(E) * scale
    eta = np.sqrt(1.0 - e * e) * np.cos(E) * scale
    return np.stack(np.broadcast_arrays(xi, eta, np.zeros_like(xi)), axis=-1)


def speed(E, a, e, mu: float = MU_EARTH) -> np.ndarray:
    """Orbital speed v(E) = sqrt(mu/a (1 + e cos E)/(1 - e cos E)), m/s, Eq. (45)."""
    cos_E = np.cos(np.asarray(E, dtype=float))
    e = np.asarray(e, dtype=float)
    return np.sqrt(mu / np.asarray(a, dtype=float) * (1.0 + e * cos_E) / (1.0 - e * cos_E))


# ---------------------------------------------------------------------------------------------
# Frames and state vectors
# ---------------------------------------------------------------------------------------------


def _rotation_rows(i, raan, argp) -> np.ndarray:
    ci, si = np.cos(i), np.sin(i)
    cO, sO = np.cos(raan), np.sin(raan)
    cw, sw = np.cos(argp), np.sin(argp)
    rows = [
        [cw * cO - sw * sO * ci, cw * sO + sw * cO * ci, sw * si],
        [-sw * cO - cw * sO * ci, -sw * sO + cw * cO * ci, cw * si],
        [sO * si, -cO * si, ci],
    ]
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def perigee_frame(elements: KeplerElements) -> np.ndarray:
    """Rotation matrix A of Eq. (59b): rows are xi_p, eta_p, zeta_p in inertial (EME2000) axes.

    Returns
    -------
    ndarray, shape elements.shape + (3, 3)
        A[..., 0, :] = xi_p (towards perigee, the paper's "vertical"), A[..., 1, :] = eta_p
        (direction of the velocity at perigee, "horizontal"), A[..., 2, :] = zeta_p (orbit
        normal, along r x v).  Inertial components of a perigee-frame vector w are
        ``w @ A`` (i.e. A^T w), perigee-frame components of an inertial vector x are ``A @ x``.

    Notes
    -----
    Checked entry by entry against Eq. (59b) and against ``state_vectors`` at perigee
    (tests/propagator/test_orbit.py::test_perigee_frame_matches_state_at_perigee).
    """
    return _rotation_rows(elements.i, elements.raan, elements.argp)


def state_vectors(elements: KeplerElements, mu: float = MU_EARTH) -> tuple[np.ndarray, np.ndarray]:
    """Inertial position and velocity at ``elements.epoch`` (two-body, osculating reading).

    Returns
    -------
    r : ndarray, shape elements.shape + (3,), m
    v : ndarray, shape elements.shape + (3,), m/s

    Notes
    -----
    r = a (cos E - e) xi_p + a s_e sin E eta_p, and v from Eq. (44).  Mean elements are read
    as if osculating; convert them first with ``j2.mean_to_osculating`` for the true state.
    """
    a, e = elements.a, elements.e
    E = solve_kepler(elements.mean_anomaly, e)
    A = perigee_frame(elements)
    s_e = np.sqrt(1.0 - e * e)
    r_pf = np.stack([a * (np.cos(E) - e), a * s_e * np.sin(E), np.zeros_like(a)], axis=-1)
    v_pf = velocity_perigee_frame(E, a, e, mu)
    r = np.einsum("...k,...kj->...j", r_pf, A)
    v = np.einsum("...k,...kj->...j", v_pf, A)
    return r, v


def elements_from_state(r, v, epoch, mu: float = MU_EARTH) -> KeplerElements:
    """Osculating elements from inertial position and velocity (inverse of ``state_vectors``).

    Parameters
    ----------
    r : array_like, shape (..., 3), m
    v : array_like, shape (..., 3), m/s
    epoch : numpy.datetime64 or array, UTC
    mu : float, m^3 s^-2

    Returns
    -------
    KeplerElements, element_type "osculating", shape (...)

    Raises
    ------
    ValueError
        If r or v is not finite or not of shape (..., 3), if r = 0, if the motion is
        rectilinear (|r x v| = 0) or not elliptic (specific energy >= 0).

    Notes
    -----
    Edge cases, where the classical angles are undefined:
    - equatorial (|Z x h| < 1e-11 |h|, i = 0 or pi): Omega := 0, the node line is the X axis;
    - circular (e < 1e-11): omega := 0, the perigee is put at the node (so M = argument of
      latitude).
    Both choices keep ``state_vectors(elements_from_state(r, v))`` equal to (r, v).
    """
    r = as_finite("r", r)
    v = as_finite("v", v)
    for name, arr in (("r", r), ("v", v)):
        if arr.shape[-1:] != (3,):
            raise ValueError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    r, v = np.broadcast_arrays(r, v)
    r_norm = positive("|r|", np.linalg.norm(r, axis=-1), unit="m")
    v2 = np.sum(v * v, axis=-1)
    h = np.cross(r, v)
    h_norm = positive("|r x v|", np.linalg.norm(h, axis=-1), unit="m^2/s (rectilinear motion has no orbit plane)")
    energy = 0.5 * v2 - mu / r_norm
    in_range("specific orbital energy", energy, high=0.0, high_inclusive=False, unit="J/kg (elliptic orbits only)")
    a = -0.5 * mu / energy
    h_hat = h / h_norm[..., None]
    e_vec = (np.cross(v, h) / mu) - r / r_norm[..., None]
    e = np.linalg.norm(e_vec, axis=-1)
    i = np.arctan2(np.hypot(h_hat[..., 0], h_hat[..., 1]), h_hat[..., 2])

    node = np.stack([-h_hat[..., 1], h_hat[..., 0], np.zeros_like(e)], axis=-1)  # Z x h_hat
    node_norm = np.linalg.norm(node, axis=-1)
    equatorial = node_norm < _EQUATORIAL_TOL
    x_axis = np.array([1.0, 0.0, 0.0])
    node_hat = np.where(equatorial[..., None], x_axis, node / np.where(equatorial, 1.0, node_norm)[..., None])
    raan = np.where(equatorial, 0.0, np.arctan2(node_hat[..., 1], node_hat[..., 0]))

    circular = e < _CIRCULAR_TOL
    e_hat = np.where(circular[..., None], node_hat, e_vec / np.where(circular, 1.0, e)[..., None])
    argp = np.arctan2(np.sum(np.cross(node_hat, e_hat) * h_hat, axis=-1), np.sum(node_hat * e_hat, axis=-1))
    e = np.where(circular, 0.0, e)
    f = np.arctan2(np.sum(np.cross(e_hat, r) * h_hat, axis=-1), np.sum(e_hat * r, axis=-1))
    M = eccentric_to_mean(true_to_eccentric(f, e), e)
    return KeplerElements(a=a, e=e, i=i, raan=raan, argp=argp, mean_anomaly=M, epoch=epoch)


# ---------------------------------------------------------------------------------------------
# Perigee quantities and two-body propagation
# ---------------------------------------------------------------------------------------------


def perigee_radius(elements: KeplerElements) -> np.ndarray:
    """r_p = a (1 - e), m."""
    return elements.a * (1.0 - elements.e)


def apogee_radius(elements: KeplerElements) -> np.ndarray:
    """r_a = a (1 + e), m."""
    return elements.a * (1.0 + elements.e)


def perigee_speed(elements: KeplerElements, mu: float = MU_EARTH) -> np.ndarray:
    """v_p = sqrt(mu/a (1 + e)/(1 - e)), m/s (Eq. 45 at E = 0)."""
    return speed(0.0, elements.a, elements.e, mu)


def perigee_position(elements: KeplerElements) -> np.ndarray:
    """Inertial perigee position r_p xi_p, shape elements.shape + (3,), m."""
    return perigee_radius(elements)[..., None] * perigee_frame(elements)[..., 0, :]


def perigee_altitude(elements: KeplerElements, earth: str = "spherical") -> np.ndarray:
    """Perigee altitude, m.

    Parameters
    ----------
    elements : KeplerElements
    earth : {"spherical", "wgs84"}
        "spherical": r_p - R_EARTH (equatorial radius), the paper's reading.  "wgs84": the
        geodetic height of the perigee point above the WGS 84 ellipsoid at ``elements.epoch``
        (``models.earth.geodetic_from_eci``; the pole error of that rotation, < 10 arcsec,
        changes the height by < 3 m).  The two differ by up to ~21 km (R_EARTH minus the
        polar radius) at high latitude.
    """
    choice("earth", earth, EARTH_SHAPES)
    if earth == "spherical":
        return perigee_radius(elements) - R_EARTH
    from ...models.earth import geodetic_from_eci

    return geodetic_from_eci(perigee_position(elements), elements.epoch)[2]


def time_since_perigee(elements: KeplerElements, mu: float = MU_EARTH) -> np.ndarray:
    """Time since the last perigee passage, M / n, s, in [0, period)."""
    return elements.mean_anomaly / mean_motion(elements.a, mu)


def time_to_next_perigee(elements: KeplerElements, mu: float = MU_EARTH) -> np.ndarray:
    """Time until the next perigee passage, s, in [0, period) (0 when at perigee)."""
    return _wrap(TWO_PI - elements.mean_anomaly) / mean_motion(elements.a, mu)


def seconds_to_timedelta(dt) -> np.ndarray:
    """Float seconds to numpy.timedelta64[ns] (rounded to the nearest ns)."""
    return np.round(np.asarray(dt, dtype=float) * 1e9).astype("int64").astype("timedelta64[ns]")


def next_perigee_epoch(elements: KeplerElements, mu: float = MU_EARTH) -> np.ndarray:
    """UTC epoch (datetime64[ns]) of the next perigee passage (two-body timing)."""
    return elements.epoch + seconds_to_timedelta(time_to_next_perigee(elements, mu))


def propagate_kepler(elements: KeplerElements, dt, mu: float = MU_EARTH) -> KeplerElements:
    """Two-body propagation by dt seconds: M -> M + n dt, epoch -> epoch + dt.

    Parameters
    ----------
    elements : KeplerElements
    dt : array_like, s
        Broadcasts against ``elements.shape`` (negative values propagate backwards).

    Returns
    -------
    KeplerElements, same element_type
        For J2 motion of mean elements use ``j2.propagate_mean_elements``.
    """
    dt = as_finite("dt", dt)
    return elements.with_(
        mean_anomaly=elements.mean_anomaly + mean_motion(elements.a, mu) * dt,
        epoch=elements.epoch + seconds_to_timedelta(dt),
    )
