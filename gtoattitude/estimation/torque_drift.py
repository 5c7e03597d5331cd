"""The environmental torques as the filters see them: the spin axis drifts along each arc between passes.

The propagator applies the spin-averaged impulse of the gravity-gradient, solar-pressure,
dipole and eddy-current torques over the whole arc since the last perigee just before each
FMF kick (``propagator/torques/between_passes.py``, docs/design/torques.md).  The filter's truth and its
torque model follow the same impulse *along* the arc: at a time t of the arc [t_a, t_i] that
ends at perigee i,

    z(t) = (z_a + Delta H_perp(t_a -> t; z_a) / H_a) normalised,                      (TD1)

with z_a, H_a the axis and |H| at the start of the arc (after the previous kick) held over
the arc, as in the propagator.  Every torque's Delta H is linear in the orbit integrals of
``torques.revolution_integrals`` (GG3 matrix, pressure impulse W, int B dt, int B B^T dt),
which integrate arcs *ending* at the perigee; so the integrals of the head t_a -> t are those
of the whole arc minus those of its tail t -> t_i, and Delta H is the propagator's own
``torques.torque_step`` on them.  At t = t_i (TD1) is the propagator's pre-kick axis.

Approximations: the head integrals are tabulated on ``N_TIME_NODES`` nodes uniform in time
plus ``N_ANOMALY_NODES`` uniform in true anomaly (dense at perigee, where the 1/r^3 and 1/r^6
torques peak) and interpolated linearly in time (tests/estimation/test_filter_torques.py
bounds the error against direct evaluation); the Sun direction of every head is that of the
whole arc (the Sun moves 0.4 deg in a revolution).  Arcs: arc a < P ends at pass a (arc 0
starts at the scenario epoch, a partial revolution of 1 - M_0 / 2 pi as in the propagator);
arc P, after the last pass, is the revolution on the last pass's osculating ellipse (J2 drift
over it, ~0.01 deg, neglected).  Times are s from the scenario epoch; vectors EME2000.

The filter (``FilterConfig.torques``) either applies (TD1) with its own estimate as z_a
(``"model"``: :class:`EventDrift`), or adds to the axis a random walk of rate
:attr:`TorqueDrift.noise_rate` (``"noise"``), or neither (``"ignore"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..propagator.orbit.kepler import KeplerElements, eccentric_to_mean, true_to_eccentric
from ..propagator.torques.between_passes import (RevolutionIntegrals, TorqueModel, arc_start_anomalies,
                                                 perigee_elements_from_rows, revolution_integrals, torque_step)

N_TIME_NODES = 17
N_ANOMALY_NODES = 49
_LINEAR = ("gg_matrix", "pressure_impulse", "field_impulse", "field_gram")


@dataclass(frozen=True, slots=True)
class TorqueDrift:
    """Head integrals of every arc of a run's schedule, and the filter's nominal |H| and axis.

    Attributes
    ----------
    model : TorqueModel
    pass_times : ndarray (P,), s
    starts, ends : ndarray (P + 1,), s
        Arc a runs from starts[a] to ends[a] (ends[a] = pass_times[a] for a < P).
    periods : ndarray (P + 1,), s
        Time of one revolution on arc a (the arc in revolutions is (ends - starts) / periods).
    nodes : ndarray (P + 1, K), s
        Increasing node times of each arc, from starts[a] to ends[a].
    orbits : KeplerElements (P + 1,)
        Osculating ellipse of each arc, at the perigee that ends it (M = 0; epoch that perigee's).
    head : RevolutionIntegrals, leading shape (P + 1, K)
        Integrals from the arc's start to each node; ``sun_direction`` (P + 1, 1, 3), the whole arc's.
    angular_momentum : ndarray (P + 1,), N m s
        |H| at the start of each arc on the nominal truth (the filter's H_a).
    spin_axis0 : ndarray (3,)
        Scenario axis, where :attr:`noise_rate` is evaluated.
    models : tuple of TorqueModel
        The torque model of each arc (P + 1) when the inertia changes along the schedule (an
        apogee burn burns propellant: ``manoeuvres.KnownBurn``); empty: ``model`` on every arc.
    """

    model: TorqueModel
    pass_times: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    periods: np.ndarray
    nodes: np.ndarray
    orbits: KeplerElements
    head: RevolutionIntegrals
    angular_momentum: np.ndarray
    spin_axis0: np.ndarray
    models: tuple = ()

    @classmethod
    def from_passes(cls, model: TorqueModel, pass_times, osculating, epochs, first_arc: float, angular_momentum,
                    spin_axis0, late_starts=(), models=()) -> TorqueDrift:
        """Tabulate the arcs of a propagated schedule.

        Parameters
        ----------
        model : TorqueModel
        pass_times : array_like (P,), s
        osculating : array_like (P, 6)
            Osculating a, e, i, raan, argp, M at each pass (the propagator's record).
        epochs : array_like (P,) of datetime64
            Pass epochs (UTC).
        first_arc : float, in [0, 1]
            Length in revolutions of the arc before the first pass, 1 - M_0 / (2 pi).
        angular_momentum : array_like (P + 1,), N m s
            |H| at the start of each arc.
        spin_axis0 : array_like (3,)
        late_starts : sequence of (int, float, float), optional
            (arc, start s, length in revolutions) of arcs that start after their pass: the arc
            after an apogee burn runs from the cut-off (the propagator's torques act from the
            state's epoch, ``(2 pi - M) / 2 pi`` of the post-burn revolution, as arc 0 from the
            scenario epoch) on the post-burn orbit (the osculating ellipse of the pass that ends it).
        models : sequence of TorqueModel, optional
            One per arc (P + 1): the model with each arc's inertia (empty: ``model`` throughout).
        """
        t = np.asarray(pass_times, dtype=float)
        osc = np.asarray(osculating, dtype=float)
        epochs = np.asarray(epochs)
        spacing = np.diff(t)
        last = spacing[-1] if spacing.size else 2.0 * np.pi / np.sqrt(model.mu / osc[-1, 0] ** 3)
        # arc 0 starts at the scenario epoch (t = 0) and lasts first_arc revolutions
        first_period = t[0] / first_arc if first_arc > 0.0 else last
        periods = np.concatenate([[first_period], spacing, [last]])
        starts = np.concatenate([[0.0], t])
        ends = np.concatenate([t, [t[-1] + last]])
        for arc, start, length in late_starts:
            starts[arc], periods[arc] = start, (ends[arc] - start) / length
        orbit_rows = np.concatenate([np.arange(t.size), [t.size - 1]])
        arc_epochs = np.concatenate([epochs, [epochs[-1] + np.timedelta64(int(round(last * 1e9)), "ns")]])
        orbits = perigee_elements_from_rows(osc[orbit_rows], arc_epochs)
        lengths = (ends - starts) / periods
        nodes = _arc_nodes(orbits, starts, ends, lengths)
        K = nodes.shape[1]
        tails = (ends[:, None] - nodes) / periods[:, None]  # (P+1, K) revolutions from each node to the arc's end
        rep = np.repeat(np.arange(ends.size), K)
        tail = revolution_integrals(model, orbits[rep], np.clip(tails.ravel(), 0.0, None))
        whole = revolution_integrals(model, orbits, lengths)
        fields = {name: (getattr(whole, name)[:, None] - getattr(tail, name).reshape((ends.size, K)
                                                                                     + getattr(tail, name).shape[1:]))
                  for name in _LINEAR}
        head = RevolutionIntegrals(fields["gg_matrix"], whole.sun_direction[:, None], fields["pressure_impulse"],
                                   fields["field_impulse"], fields["field_gram"])
        if models and len(models) != ends.size:
            raise ValueError(f"models must hold one torque model per arc ({ends.size}), got {len(models)}")
        return cls(model, t, starts, ends, periods, nodes, orbits, head,
                   np.asarray(angular_momentum, dtype=float).reshape(ends.size),
                   np.asarray(spin_axis0, dtype=float).reshape(3), tuple(models))

    def arc_of(self, times) -> np.ndarray:
        """Arc of each time (M,): the one that starts at the last pass t_p <= t (a measurement at t_p is after it)."""
        return np.searchsorted(self.pass_times, np.asarray(times, dtype=float), side="right")

    def head_at(self, times, arcs) -> RevolutionIntegrals:
        """Integrals from the start of arc ``arcs`` (M,) to ``times`` (M,), linear in time between nodes."""
        times, arcs = np.asarray(times, dtype=float).reshape(-1), np.asarray(arcs).reshape(-1)
        grid = self.nodes[arcs]  # (M, K)
        j = np.clip(np.sum(grid <= times[:, None], axis=1) - 1, 0, grid.shape[1] - 2)
        t0, t1 = grid[np.arange(j.size), j], grid[np.arange(j.size), j + 1]
        w = np.clip((times - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0, 1.0)
        fields = {}
        for name in _LINEAR:
            table = getattr(self.head, name)
            lo, hi = table[arcs, j], table[arcs, j + 1]
            fields[name] = lo + w.reshape((-1,) + (1,) * (lo.ndim - 1)) * (hi - lo)
        return RevolutionIntegrals(fields["gg_matrix"], self.head.sun_direction[arcs, 0], fields["pressure_impulse"],
                                   fields["field_impulse"], fields["field_gram"])

    def delta_h(self, integrals: RevolutionIntegrals, spin_axis, angular_momentum, arcs=None) -> np.ndarray:
        """Summed impulse (M, 3), N m s, of the enabled torques over ``integrals`` on axes (M, 3), |H| (M,).

        ``arcs`` (M,) or an int: the arc of each row, whose model (:attr:`models`) applies; None: ``model``.
        """
        z = np.asarray(spin_axis, dtype=float).reshape(-1, 3)
        H = np.broadcast_to(np.asarray(angular_momentum, dtype=float), z.shape[:1])
        if not self.models or arcs is None:
            return _summed(torque_step(self.model, integrals, z, H), z)
        arcs = np.broadcast_to(np.asarray(arcs), z.shape[:1])
        out = np.zeros_like(z)
        for a in np.unique(arcs):
            rows = np.flatnonzero(arcs == a)
            out[rows] = _summed(torque_step(self.models[int(a)], integrals.take(rows), z[rows], H[rows]), z[rows])
        return out

    def axes(self, times, spin_axis0, after, angular_momentum) -> np.ndarray:
        """True axes (M, 3) at ``times`` by (TD1), the axis held at its arc-start value.

        ``after`` (P, 3): axes after each pass; ``angular_momentum`` (P + 1,): |H| at each arc start.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        arcs = self.arc_of(times)
        start = np.vstack([np.asarray(spin_axis0, dtype=float).reshape(1, 3), np.asarray(after).reshape(-1, 3)])
        return self.turned(self.head_at(times, arcs), start[arcs], np.asarray(angular_momentum, dtype=float)[arcs],
                           arcs)

    def turned(self, integrals: RevolutionIntegrals, spin_axis, angular_momentum, arcs=None) -> np.ndarray:
        """(TD1): the arc-start axes (M, 3) turned by the impulse of ``integrals``, |H| (M,) held
        (``arcs`` as in :meth:`delta_h`)."""
        z = np.asarray(spin_axis, dtype=float).reshape(-1, 3)
        H = np.broadcast_to(np.asarray(angular_momentum, dtype=float), z.shape[:1])
        dh = self.delta_h(integrals, z, H, arcs)
        turned = z + (dh - np.sum(dh * z, -1, keepdims=True) * z) / H[:, None]
        return turned / np.linalg.norm(turned, axis=-1, keepdims=True)

    def revolution_delta_z(self) -> np.ndarray:
        """|Delta z| (P,), rad, of the torques over the whole revolutions (arcs 1..P) at the scenario axis."""
        whole = self.head_at(self.ends[1:], np.arange(1, self.ends.size))
        z = np.broadcast_to(self.spin_axis0, (self.ends.size - 1, 3))
        H = self.angular_momentum[1:]
        dh = self.delta_h(whole, z, H, np.arange(1, self.ends.size))
        return np.linalg.norm(dh - np.sum(dh * z, -1, keepdims=True) * z, axis=-1) / H

    @property
    def noise_rate(self) -> float:
        """q^2, rad^2/s per axis component: mean over the revolutions of |Delta z_rev|^2 / (2 T).

        A random walk with this rate adds per revolution the mean square of the torques' Delta z
        (:meth:`revolution_delta_z`), split over the two tangent components.
        """
        return float(np.mean(self.revolution_delta_z() ** 2 / (2.0 * self.periods[1:])))

    def along(self, times, kinds_are_pass, start_time: float) -> EventDrift:
        """The per-event drift of one filter run (events in processing order; a pass ends its arc)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        is_pass = np.asarray(kinds_are_pass, dtype=bool).reshape(-1)
        node_times = np.concatenate([[float(start_time)], times])
        arcs = self.arc_of(node_times)
        arcs[1:][is_pass] -= 1  # the pass at t_p closes the arc that ends there
        return EventDrift(self, arcs, self.head_at(node_times, arcs))


class EventDrift:
    """(TD1) at the nodes of one filter run: node 0 the start, node j the j-th event.

    On entering an arc the impulse table of its nodes is evaluated at the estimate then
    (z_a of TD1); :meth:`increment` gives Delta H / H_a from the previous node to node j.
    """

    def __init__(self, drift: TorqueDrift, arcs: np.ndarray, head: RevolutionIntegrals):
        self.drift, self.arcs, self.head = drift, arcs, head
        self._arc, self._dh = -1, None

    def increment(self, j: int, z: np.ndarray) -> np.ndarray:
        """Delta H / H_a (3,) between node j - 1 and node j; ``z`` the current estimate (arc start on entry)."""
        a = int(self.arcs[j])
        if a != self._arc:
            rows = np.flatnonzero(self.arcs == a)
            dh = np.zeros((self.arcs.size, 3))
            dh[rows] = self.drift.delta_h(self.head.take(rows), np.broadcast_to(z, (rows.size, 3)),
                                          self.drift.angular_momentum[a], a)
            self._arc, self._dh = a, dh / self.drift.angular_momentum[a]
        before = self._dh[j - 1] if self.arcs[j - 1] == a else 0.0
        return self._dh[j] - before


def _summed(step, z) -> np.ndarray:
    return sum(step.delta_h.values()) if step.delta_h else np.zeros_like(z)


def _arc_nodes(orbits, starts, ends, lengths) -> np.ndarray:
    """Node times (P + 1, K): uniform in time and in true anomaly over each arc, sorted."""
    u = np.linspace(0.0, 1.0, N_TIME_NODES)
    in_time = starts[:, None] + u * (ends - starts)[:, None]
    _, f1 = arc_start_anomalies(orbits, lengths)
    f = f1[:, None] * (1.0 - np.linspace(0.0, 1.0, N_ANOMALY_NODES))  # f_1 .. 0
    e = orbits.e[:, None]
    M = eccentric_to_mean(true_to_eccentric(f, e), e)  # in [-2 pi lengths, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        # fraction of the arc still to go: 1 at its start, 0 at its end
        frac = np.where(lengths[:, None] > 0, M / (-2.0 * np.pi * lengths[:, None]), 0.0)
    in_anomaly = ends[:, None] - frac * (ends - starts)[:, None]
    nodes = np.sort(np.concatenate([in_time, in_anomaly], axis=1), axis=1)
    nodes[:, 0], nodes[:, -1] = starts, ends
    return nodes
