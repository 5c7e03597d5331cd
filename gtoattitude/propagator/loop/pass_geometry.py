"""Where a perigee pass happens and in what air: the attitude-independent part of one pass.

For one orbit, for each member, or for all passes of one shared orbit, this module gives the
mean-perigee passage that the revolution loop (``propagator/loop/revolutions.py``) kicks at:

1. the J2 *mean* elements moved to the next mean-perigee passage (M_mean = 0), secular drift of
   Omega, omega and M (``propagator/orbit/j2.py``; two-body when ``model.j2`` is False), and with
   ``model.luni_solar`` the Sun and Moon (``propagator/orbit/luni_solar.py``, :func:`luni_solar_passes`:
   the passes of a shared orbit are then stepped one after the other);
2. the *osculating* elements there (``j2.mean_to_osculating``; with the Sun and Moon
   ``luni_solar.mean_to_osculating``, which adds their short-period part of a) and their
   perigee frame A (Eq. 59b): the actual ellipse the satellite flies through the atmosphere;
3. the actual perigee point r_p xi_p, its WGS 84 geodetic altitude, latitude, longitude and
   local solar time, the Sun direction and the Earth's shadow;
4. whether the pass can be made (:attr:`PassGeometry.stop`);
5. rho_p and H_p of the model's atmosphere at that point (:func:`atmosphere_at_perigee`); above
   :data:`AIRLESS_ALTITUDE` (the top of NRLMSIS's range) the air is taken as absent (rho_p = 0:
   no kick, no drag decay), whatever the model, so that an orbit raised by a burn flies on.

An effect that changes the mean elements *between* perigees (and does not depend on the
attitude) belongs in :func:`move_to_perigee`: both loop paths then see it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._validation import positive
from ...constants import R_EARTH
from ...models.earth import geodetic_from_eci, local_solar_time
from ...models.sun import in_eclipse, sun_position
from ..orbit import j2, luni_solar
from ..kick.perigee_kick import MIN_PERIGEE_ALTITUDE
from .model import PropagationModel
from ..orbit.kepler import KeplerElements, perigee_frame, perigee_position, propagate_kepler
from .state import ACTIVE, END_EPOCH, REENTERED


AIRLESS_ALTITUDE = 1000e3
"""m, perigee altitude above which rho_p = 0 (:func:`atmosphere_at_perigee`).

The top of NRLMSIS's range (``models.atmosphere.MSIS_ALTITUDE_RANGE``).  There the density is
~1e-15..1e-13 kg/m^3 against ~1e-11..1e-10 at a GTO's 200-300 km perigee: the kick and the
decay it leaves out are below 1e-4 of a GTO pass's, and an exponential model extrapolated higher
would only underflow or give a kick whose error estimate dwarfs it."""


class PassGeometry(NamedTuple):
    """The perigee pass of one orbit, of each member, or of each pass of one orbit (SI, rad, EME2000).

    Every field has the same leading size L: 1 (members sharing one orbit), N (one pass per
    member) or P (the passes of one shared orbit, :func:`pass_schedule`).
    """

    epoch: np.ndarray
    """(L,) datetime64[ns] UTC: the mean-perigee passage."""
    mean: np.ndarray
    """(L, 6) J2 mean a, e, i, raan, argp, M (= 0) at the pass, before any drag decay; m, -, rad."""
    osculating: np.ndarray
    """(L, 6) osculating a, e, i, raan, argp, M at the pass (they feed the kick); m, -, rad."""
    frame: np.ndarray
    """(L, 3, 3) perigee frame A of the osculating ellipse (rows xi_p, eta_p, zeta_p, Eq. 59b)."""
    altitude: np.ndarray
    """(L,) m, WGS 84 geodetic altitude of the actual perigee."""
    latitude: np.ndarray
    """(L,) rad, geodetic latitude of the perigee."""
    longitude: np.ndarray
    """(L,) rad, east longitude of the perigee."""
    local_solar_time: np.ndarray
    """(L,) h, local solar time at the perigee."""
    sun_direction: np.ndarray
    """(L, 3) unit Sun direction at the pass."""
    eclipse: np.ndarray
    """(L,) bool: perigee in the Earth's shadow."""
    stop: np.ndarray
    """(L,) int8: ACTIVE if the pass can be made, else the status it sets (END_EPOCH before REENTERED)."""

    def per_pass(self) -> PassGeometry:
        """The same with a member axis of size 1 after the leading one: (L, 1, ...), to broadcast over N."""
        return PassGeometry(*(value[:, None] for value in self))


def mean_anomaly_rate(el: KeplerElements, model: PropagationModel) -> np.ndarray:
    """dM/dt of the mean elements, rad/s: J2 secular rate (``j2.mean_anomaly_rate``) or two-body n."""
    if model.j2:
        return j2.mean_anomaly_rate(el, mu=model.mu)
    return np.sqrt(model.mu / el.a**3)


def move_to_perigee(el: KeplerElements, dt, model: PropagationModel) -> KeplerElements:
    """Mean elements dt seconds later, with M set to 0 (dt always ends at a mean perigee)."""
    moved = j2.propagate_mean_elements(el, dt, mu=model.mu) if model.j2 else propagate_kepler(el, dt, mu=model.mu)
    return moved.with_(mean_anomaly=np.zeros(moved.shape))


def luni_solar_passes(mean_now: KeplerElements, model: PropagationModel, n_passes: int | None) -> KeplerElements:
    """Mean elements at the next mean perigee (n_passes None) or at the next n_passes of a 0-d orbit.

    The Sun and Moon change the orbit from pass to pass, so the passes of a shared orbit are
    stepped one after the other (``luni_solar.perigee_passes``) instead of in one J2 step.
    """
    if n_passes is None:
        return luni_solar.next_perigee(mean_now, mu=model.mu)[0]
    return luni_solar.perigee_passes(mean_now, n_passes, mu=model.mu)[0]  # one compiled loop over the passes


def next_perigee_mean(mean_now: KeplerElements, model: PropagationModel, dt=None) -> KeplerElements:
    """Mean elements at the next mean perigee (or, with ``dt``, at the perigees dt seconds ahead).

    Without ``dt``: the next mean-perigee passage strictly after the epoch, dt = (2 pi - M)/Mdot
    (a full period at M = 0).  With the Sun and Moon (``model.luni_solar``) a 0-d orbit is
    stepped through ``np.size(dt)`` passes instead (:func:`luni_solar_passes`).
    """
    if model.luni_solar:
        return luni_solar_passes(mean_now, model, None if dt is None else np.size(dt))
    if dt is None:
        dt = (2.0 * np.pi - mean_now.mean_anomaly) / mean_anomaly_rate(mean_now, model)
    return move_to_perigee(mean_now, dt, model)


def next_pass_geometry(mean_now: KeplerElements, model: PropagationModel, end_ns=None) -> PassGeometry:
    """Geometry of the next pass (:func:`next_perigee_mean`) of each orbit, with the input's leading size.

    ``end_ns`` (datetime64[ns] or None): passes after it stop with END_EPOCH.
    """
    return geometry_at(next_perigee_mean(mean_now, model), model, end_ns)


def shared_passes(el1: KeplerElements, model: PropagationModel, n_passes: int) -> KeplerElements:
    """Mean elements (n_passes,) at the next ``n_passes`` mean perigees of one orbit ``el1`` (shape (1,)) without drag.

    Without drag the orbit does not depend on the attitude, so pass k is at
    t_k = t_0 + (2 pi - M_0)/Mdot + k 2 pi/Mdot (J2 or two-body; with the Sun and Moon the
    passes are stepped one after the other).
    """
    m_dot = mean_anomaly_rate(el1, model)
    dt = (2.0 * np.pi - el1.mean_anomaly[0]) / m_dot[0] + np.arange(n_passes) * (2.0 * np.pi / m_dot[0])
    return next_perigee_mean(el1[0], model, dt)


def geometry_at(mean: KeplerElements, model: PropagationModel, end_ns=None, *, path=None) -> PassGeometry:
    """The pass geometry at mean perigees ``mean`` (any shape, flattened to the leading size).

    Computed per orbit by the compiled loop of ``loop/geometry_kernel.py`` (plain or compiled as
    ``path`` or the switch of ``gtoattitude._jit`` says), which agrees with
    :func:`geometry_at_reference` to rounding; the osculating elements are checked once here.
    """
    from .geometry_kernel import member_geometry

    out, frame, _ = member_geometry(mean.a, mean.e, mean.i, mean.raan, mean.argp, mean.mean_anomaly,
                                    mean.epoch, mu=model.mu, luni_solar=model.luni_solar, j2=model.j2, path=path)
    return geometry_from_kernel(mean, out, frame, model, end_ns)


def geometry_from_kernel(mean: KeplerElements, out, frame, model: PropagationModel, end_ns=None) -> PassGeometry:
    """The PassGeometry of a geometry kernel's rows (``geometry_kernel.OUTPUTS`` (L, 14), frames (L, 3, 3)) at mean
    perigees ``mean``; the osculating elements are checked here."""
    shape = mean.shape
    osc = KeplerElements(*(out[:, k].reshape(shape) for k in range(6)), epoch=mean.epoch,
                         element_type="osculating")  # the check of the osculating ellipse
    alt, lat, lon, lst = (out[:, k].reshape(shape) for k in range(6, 10))
    sun = out[:, 10:13].reshape(shape + (3,))
    return _assembled(mean, osc, frame.reshape(shape + (3, 3)), alt, lat, lon, lst, sun,
                      (out[:, 13] == 1.0).reshape(shape), model, end_ns)


def geometry_at_reference(mean: KeplerElements, model: PropagationModel, end_ns=None) -> PassGeometry:
    """:func:`geometry_at` from the models' numpy functions: the readable reference of its loop."""
    if model.luni_solar:
        osc = luni_solar.mean_to_osculating(mean, mu=model.mu)
    else:
        osc = j2.mean_to_osculating(mean) if model.j2 else mean.with_(element_type="osculating")
    return geometry_from_osculating(mean, osc, model, end_ns)


def geometry_from_osculating(mean: KeplerElements, osc: KeplerElements, model: PropagationModel,
                             end_ns=None, earth_fixed=None) -> PassGeometry:
    """The pass geometry at mean perigees ``mean`` whose osculating elements are ``osc``: perigee frame, WGS 84
    perigee point, Sun, local solar time and shadow from the models' numpy functions.

    ``earth_fixed``: the perigee's (altitude, latitude, longitude, local solar time) when known
    (``orbit_map.py``), else computed here.
    """
    r_p = perigee_position(osc)
    sun_m = sun_position(mean.epoch)  # once, for the direction and the shadow
    sun = sun_m / np.linalg.norm(sun_m, axis=-1, keepdims=True)
    if earth_fixed is None:
        lat, lon, alt = geodetic_from_eci(r_p, mean.epoch)
        earth_fixed = alt, lat, lon, local_solar_time(lon, mean.epoch, np.arctan2(sun[..., 1], sun[..., 0]))
    return _assembled(mean, osc, perigee_frame(osc), *earth_fixed, sun, in_eclipse(r_p, mean.epoch, sun=sun_m), model,
                      end_ns)


def _assembled(mean, osc, frame, alt, lat, lon, lst, sun, eclipse, model, end_ns) -> PassGeometry:
    """The PassGeometry of the pieces, with the stop status (re-entry, end epoch)."""
    # below the re-entry altitude (geodetic) or the kick's 100-km limit (spherical)
    below = (alt < model.reentry_altitude) | (osc.a * (1.0 - osc.e) - R_EARTH < MIN_PERIGEE_ALTITUDE)
    stop = np.where(below, REENTERED, ACTIVE)
    if end_ns is not None:
        stop = np.where(mean.epoch > end_ns, END_EPOCH, stop)
    return PassGeometry(
        epoch=mean.epoch,
        mean=np.stack([mean.a, mean.e, mean.i, mean.raan, mean.argp, mean.mean_anomaly], axis=-1),
        osculating=np.stack([osc.a, osc.e, osc.i, osc.raan, osc.argp, osc.mean_anomaly], axis=-1),
        frame=frame, altitude=alt, latitude=lat, longitude=lon, local_solar_time=lst,
        sun_direction=sun, eclipse=np.asarray(eclipse, dtype=bool), stop=stop.astype(np.int8),
    )


class PassSchedule(NamedTuple):
    """All passes of one shared orbit without drag (:func:`pass_schedule`)."""

    geometry: PassGeometry
    """Leading size P (passes)."""
    made: int
    """Passes before the first stop (end epoch or re-entry); P if none."""
    rho: np.ndarray
    """(P, C) kg/m^3, model density at each perigee (0 from the first stop on); C = 1, or N for
    an atmosphere with per-member indices."""
    H_p: np.ndarray
    """(P, C) m, scale height there (0 from the first stop on)."""


def pass_schedule(el1: KeplerElements, model: PropagationModel, n_passes: int, end_ns) -> PassSchedule:
    """Geometry and density of all passes of one shared orbit without drag, in one vector call each.

    The passes are :func:`shared_passes`; the atmosphere is called once (fly-through over the
    passes) for the passes before the first stop (end epoch or re-entry).
    """
    geo = geometry_at(shared_passes(el1, model, n_passes), model, end_ns)
    stopped = geo.stop != ACTIVE
    made = n_passes if not stopped.any() else int(np.argmax(stopped))
    columns = getattr(model.atmosphere, "n_members", None) or 1
    rho, H_p = np.zeros((n_passes, columns)), np.zeros((n_passes, columns))
    if made:
        # every member flies the same perigees: "member" sampling whatever density_sampling says
        rho[:made], H_p[:made] = atmosphere_at_perigee(
            model, geo.altitude[:made, None], geo.latitude[:made, None], geo.longitude[:made, None],
            geo.epoch[:made, None], members=slice(None), sampling="member")
    return PassSchedule(geo, made, rho, H_p)


def atmosphere_at_perigee(model: PropagationModel, alt, lat, lon, epoch, *, members,
                          sampling=None) -> tuple[np.ndarray, np.ndarray]:
    """rho_p, H_p from the atmosphere at the given perigees (``density_sampling`` decides how).

    ``members`` (slice or index array) are the members the perigees belong to; an
    atmosphere with per-member indices (``n_members`` not None, e.g.
    ``NRLMSISAtmosphere.with_member_indices``) is cut to them with ``take``, and its indices
    broadcast against the points (one point of shape (1,) serves every member).  In
    "reference" sampling each member's own indices are used at the reference perigee.
    The model's output is checked here (> 0, finite), once per call: the kick downstream
    does not validate its inputs.  Perigees above :data:`AIRLESS_ALTITUDE` get rho_p = 0 and
    the H_p of the ceiling.
    """
    atmosphere = model.atmosphere
    if getattr(atmosphere, "n_members", None) is not None and not (isinstance(members, slice)
                                                                    and members == slice(None)):
        atmosphere = atmosphere.take(members)
    airless = alt > AIRLESS_ALTITUDE
    if airless.any():  # evaluated at the ceiling (a finite H_p for beta), then no air
        rho, H = atmosphere_at_perigee(model, np.minimum(alt, AIRLESS_ALTITUDE), lat, lon, epoch, members=members,
                                       sampling=sampling)
        return np.where(airless, 0.0, rho), H
    if (sampling or model.density_sampling) == "member" or alt.shape[0] == 1:
        rho, H = atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=epoch)
    else:
        ref = int(np.argsort(alt)[alt.shape[0] // 2])  # the median perigee
        rho_ref, H_ref = atmosphere.density_and_scale_height(
            alt[ref:ref + 1], latitude=lat[ref:ref + 1], longitude=lon[ref:ref + 1], epoch=epoch[ref:ref + 1]
        )
        # rho(h) = rho_ref exp(-(h - h_ref)/H_ref), Eq. (46) about the reference perigee
        rho, H = rho_ref * np.exp(-(alt - alt[ref]) / H_ref), np.broadcast_to(H_ref, np.broadcast_shapes(
            alt.shape, np.shape(H_ref)))
    return (positive("rho_p (density model at perigee)", rho, unit="kg/m^3"),
            positive("H_p (density model at perigee)", H, unit="m"))
