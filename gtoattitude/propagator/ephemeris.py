"""Osculating EME2000 states between perigee passes, from the revolution loop's mean elements.

The loop keeps the orbit as mean elements at each mean-perigee passage (``PassGeometry.mean``,
the run file's ``mean_elements``, after the pass's drag decay).  A state at an epoch t is the
last pass's mean elements moved by t - t_pass with the loop's own mean-element motion (J2
secular rates about the pole of year, or J2 with its long-period terms plus the Sun and Moon,
``luni_solar.advance_mean_elements``; two-body without J2), turned into osculating elements by
the J2 short-period terms (``j2.mean_to_osculating``) and into a position and velocity
(``orbit.state_vectors``).  With the Sun and Moon the mean a is the one
``luni_solar.osculating_to_mean`` leaves (their short-period part of a removed): it is put
back by ``luni_solar.mean_to_osculating`` (:func:`osculating_elements`), the other elements'
Sun and Moon short-period terms are not added.  Frame EME2000, time scale UTC.  An impulsive Delta v between passes (a reorientation's pulses)
goes the same way and back (:func:`with_impulse`).
"""

from __future__ import annotations

import numpy as np

from .orbit import j2, luni_solar
from .loop.model import PropagationModel
from .orbit.kepler import KeplerElements, elements_from_state, propagate_kepler, state_vectors


def advance(mean: KeplerElements, dt, model: PropagationModel) -> KeplerElements:
    """Mean elements ``dt`` seconds (at most about one revolution) later, as the loop moves them."""
    if model.luni_solar:
        return luni_solar.advance_mean_elements(mean, dt, mu=model.mu)
    if model.j2:
        return j2.propagate_mean_elements(mean, dt, mu=model.mu)
    return propagate_kepler(mean, dt, mu=model.mu)


def osculating_elements(mean: KeplerElements, model: PropagationModel) -> KeplerElements:
    """Osculating elements of the loop's mean elements, as the loop reads its passes.

    The J2 short-period terms (``j2.mean_to_osculating``), with the Sun and Moon also their
    short-period part of a (``luni_solar.mean_to_osculating``, the inverse of
    ``luni_solar.osculating_to_mean``); two-body: the same elements.
    """
    if model.luni_solar:
        return luni_solar.mean_to_osculating(mean, mu=model.mu)
    if model.j2:
        return j2.mean_to_osculating(mean)
    return mean.with_(element_type="osculating")


def mean_elements(osculating: KeplerElements, model: PropagationModel) -> KeplerElements:
    """The loop's mean elements of osculating ones: the inverse of :func:`osculating_elements`.

    ``luni_solar.osculating_to_mean`` with the Sun and Moon, ``j2.osculating_to_mean`` with J2
    alone (as ``scenarios.build`` converts the initial orbit); two-body: the same elements.
    """
    if not model.j2:
        return osculating.with_(element_type="mean")
    return luni_solar.osculating_to_mean(osculating, mu=model.mu) if model.luni_solar else \
        j2.osculating_to_mean(osculating, mu=model.mu)


def with_impulse(mean: KeplerElements, epoch, delta_v, model: PropagationModel) -> KeplerElements:
    """Mean elements at ``epoch`` (UTC) after an impulsive velocity change ``delta_v`` (m/s, EME2000).

    ``mean`` (the loop's, at or before ``epoch``, at most about a revolution) is moved to
    ``epoch`` (:func:`advance`), turned into the osculating state (:func:`osculating_elements`),
    ``delta_v`` is added to the velocity and the state goes back to mean elements
    (:func:`mean_elements`), whose epoch is ``epoch``.  The change of the mean elements is
    taken as the difference between the conversions of the state with and without ``delta_v``
    added to the moved elements, so a zero ``delta_v`` leaves them exactly (the conversions are
    not exact inverses: their round trip alone moves a GTO apogee by ~30 m with the Sun and
    Moon).  ``delta_v`` (3,) or (n, 3).
    """
    epoch = np.asarray(epoch, dtype="datetime64[ns]")
    dt = (epoch - np.asarray(mean.epoch, dtype="datetime64[ns]")) / np.timedelta64(1, "s")
    if np.any(dt < 0.0):
        raise ValueError(f"impulse epoch {epoch} is before the mean elements' epoch {np.min(mean.epoch)}")
    moved = advance(mean, dt, model)
    r, v = state_vectors(osculating_elements(moved, model), mu=model.mu)
    epochs = np.broadcast_to(epoch, np.shape(mean.a))
    before = mean_elements(elements_from_state(r, v, epochs, mu=model.mu), model)
    after = mean_elements(elements_from_state(r, v + np.asarray(delta_v, dtype=float), epochs, mu=model.mu), model)
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    change = {f: np.asarray(getattr(after, f)) - np.asarray(getattr(before, f)) for f in fields}
    for f in fields[3:]:
        change[f] = np.mod(change[f] + np.pi, 2.0 * np.pi) - np.pi
    return moved._derived(**{f: np.asarray(getattr(moved, f)) + change[f] for f in fields})


def osculating_states(starts: KeplerElements, times, model: PropagationModel) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and velocity (m/s), EME2000, at UTC ``times`` from the mean elements ``starts``.

    Parameters
    ----------
    starts : KeplerElements, shape (n,), element_type "mean", epochs increasing
        The initial mean elements followed by those of every pass (each is used from its epoch
        to the next one's).
    times : array of numpy.datetime64, shape (m,), UTC
    model : PropagationModel
        Its ``j2``, ``luni_solar`` and ``mu``.

    Returns
    -------
    r, v : ndarray (m, 3)

    Raises
    ------
    ValueError
        For a time before the first epoch of ``starts``.
    """
    times = np.asarray(times, dtype="datetime64[ns]")
    epochs = np.asarray(starts.epoch, dtype="datetime64[ns]")
    if times.size and times.min() < epochs[0]:
        raise ValueError(f"ephemeris epoch {times.min()} is before the first mean elements' epoch {epochs[0]}")
    index = np.searchsorted(epochs, times, side="right") - 1
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    start = KeplerElements(*(np.asarray(getattr(starts, f))[index] for f in fields), epochs[index],
                           element_type="mean")
    dt = (times - epochs[index]) / np.timedelta64(1, "s")
    moved = advance(start, dt, model)
    if model.luni_solar and epochs.size > 1:
        moved = _joined(moved, starts, index, dt, model)
    return state_vectors(osculating_elements(moved, model), mu=model.mu)


JOIN_EPOCH_TOL = 1.0
"""s: a start further than this from the previous start's next perigee (``luni_solar.next_perigee``) is not a pass."""


def _joined(moved: KeplerElements, starts: KeplerElements, index, dt, model: PropagationModel) -> KeplerElements:
    """``moved`` with the difference between the loop's step to the next pass and ``advance`` spread over the revolution.

    The loop reaches the next perigee with ``luni_solar.next_perigee``, whose Strang splitting
    takes its half-step at another point than ``advance`` over the same time: the two ends
    differ by ~1e-7 rad in M (7 m at MARECS-A's perigee).  The difference at the next pass's
    epoch (each element; M within (-pi, pi]) is added in proportion to the time elapsed, so
    the states meet the next pass's elements there, up to the pass's drag decay.  A start that
    is no pass (the orbit after an impulse, between passes) is reached without a join.
    """
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    n = np.asarray(starts.a).size
    first = KeplerElements(*(np.asarray(getattr(starts, f))[:-1] for f in fields),
                           np.asarray(starts.epoch, dtype="datetime64[ns]")[:-1], element_type="mean")
    arrival, _ = luni_solar.next_perigee(first, mu=model.mu)
    span = (np.asarray(starts.epoch, dtype="datetime64[ns]")[1:] - first.epoch) / np.timedelta64(1, "s")
    ours = luni_solar.advance_mean_elements(first, span, mu=model.mu)
    delta = np.stack([np.asarray(getattr(arrival, f)) - np.asarray(getattr(ours, f)) for f in fields], axis=-1)
    delta[:, 2:] = np.mod(delta[:, 2:] + np.pi, 2.0 * np.pi) - np.pi
    # a start that is not the loop's next perigee (the orbit after an impulse, with_impulse) is not joined
    late = np.abs((np.asarray(arrival.epoch, dtype="datetime64[ns]") - np.asarray(starts.epoch, dtype="datetime64[ns]")[1:])
                  / np.timedelta64(1, "s")) > JOIN_EPOCH_TOL
    delta[late] = 0.0
    delta = np.concatenate([delta, np.zeros((1, 6))])  # no step after the last pass
    weight = np.where(index < n - 1, dt / np.concatenate([span, [1.0]])[index], 0.0)[:, None] * delta[index]
    return moved._derived(**{f: np.asarray(getattr(moved, f)) + weight[:, k] for k, f in enumerate(fields)})
