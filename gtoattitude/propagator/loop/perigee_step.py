"""One perigee pass of the ensemble: the per-pass step that both loop paths of the propagator take.

Given the pass's geometry (``pass_geometry.PassGeometry``, computed per pass or precomputed
for all passes of one shared orbit) the step

1. decides who makes the pass (:meth:`PerigeeStep.who_passes`: active members whose pass is
   not after the end epoch and whose perigee is not below the re-entry altitude);
2. draws the density-variability factor exp(x_k) of every member (AR(1) state x_k,
   ``models/variability.py``; drawn for every member so the random streams do not depend on
   the status);
3. applies the environmental torques over the arc since each member's last perigee
   (:meth:`PerigeeStep.torques`, ``propagator/torques/between_passes.py``: gravity gradient, solar pressure,
   residual dipole, eddy currents) to ``cur.z`` and ``cur.H``;
   takes rho_p, H_p of the atmosphere at the perigee (or the precomputed ones) times the
   scenario's multiplier and the factor (:meth:`PerigeeStep.air`);
4. applies the at-perigee effects (:meth:`PerigeeStep.kick`, :meth:`PerigeeStep.advance`):
   the FMF kick of the spin axis (``kick.asymptotic_kick_arrays``, or the quadrature of
   Eq. 52) and the drag decay of the mean a and e (``drag_decay.drag_decay_per_pass``), in an
   atmosphere co-rotating with the Earth unless ``model.co_rotation`` is False (``co_rotation``); the
   member's mean elements and epoch become those of this perigee;
5. returns a :class:`PassOutcome`, the typed per-member record that ``records.Recorder``
   writes.

Where a new effect goes: one that changes the mean elements between perigees without
depending on the attitude (luni-solar perturbations) in ``pass_geometry.move_to_perigee``;
one that changes the spin axis or |H| along the arc between perigees (a torque) in
:meth:`PerigeeStep.__call__`, before the kick, on ``cur.z`` / ``cur.H`` of the members
``sel``; one at perigee in :meth:`PerigeeStep.advance`.  A quantity it produces that should
be recorded becomes a field of :class:`PassOutcome` and an entry of ``records.RECORD_FIELDS``.

The FMF kick keeps |H|: the spin-averaged torque of Eq. (43b) is along z x v, normal to z, so
it turns H without changing its length.  |H| changes by the axial parts of the environmental
torques (the eddy-current despin; docs/design/torques.md).
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np

from ...models.generic_torque import TorqueCoefficients
from ..kick.co_rotation import EARTH_ROTATION, flow_pass, flow_pass_error
from ..orbit.drag_decay import drag_decay_per_pass, king_hele_rotation_factor
from ..kick.checks import inaccurate, share_text
from ..kick.perigee_kick import WARN_TOL, KickArrays, kick_arrays_and_flags, kick_from_coefficients
from .model import PropagationModel
from ..orbit.kepler import KeplerElements
from .pass_geometry import PassGeometry, atmosphere_at_perigee
from .state import ACTIVE, EnsembleState
from ..torques.kernel import torque_step_arrays
from ..torques.between_passes import (TORQUES, RevolutionIntegrals, member_integrals, perigee_elements_from_rows,
                                      revolution_integrals)


class Members:
    """Writable arrays of the ensemble inside the loop (validated once, as EnsembleState at the end).

    ``mean`` holds the J2 mean a, e, i, raan, argp, M as columns and ``epoch`` their epochs:
    shapes (1, 6) and (1,) while all members share one orbit (``shared``), else (N, 6) and
    (N,) (:meth:`unshare`).  ``all_active`` is True while every status is ACTIVE.
    """

    def __init__(self, state: EnsembleState):
        el = state.elements
        self.shared = single_orbit(el)
        if self.shared:
            el = el[:1]
        self.mean = np.stack([el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly], axis=-1).astype(float)
        self.epoch = np.array(el.epoch)
        self.z = np.array(state.spin_axis)
        self.H = np.array(state.angular_momentum)
        self.log_factor = np.array(state.log_factor)
        self.passes = np.array(state.passes)
        self.status = np.array(state.status)
        self.all_active = bool((self.status == ACTIVE).all())

    @property
    def n(self) -> int:
        return self.z.shape[0]

    def unshare(self) -> None:
        """One orbit row per member from now on (before members' orbits part)."""
        if self.shared:
            self.mean = np.repeat(self.mean, self.n, axis=0)
            self.epoch = np.repeat(self.epoch, self.n)
            self.shared = False

    def elements(self) -> KeplerElements:
        """The members' mean elements; one 1-member record when all share one orbit."""
        el = KeplerElements(*self.mean.T, epoch=self.epoch, element_type="mean")
        return el[:1] if not self.shared and single_orbit(el) else el

    def state(self) -> EnsembleState:
        mean, epoch = np.broadcast_to(self.mean, (self.n, 6)), np.broadcast_to(self.epoch, (self.n,))
        el = KeplerElements(*(np.array(c) for c in mean.T), epoch=np.array(epoch), element_type="mean")
        return EnsembleState(el, self.z, self.H, self.log_factor, self.passes, self.status)


def single_orbit(el: KeplerElements) -> bool:
    """True when every member has the same mean elements and epoch (geometry computed once)."""
    return all(bool(np.all(x == x[0])) for x in (el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly, el.epoch))


class PassOutcome(NamedTuple):
    """What one pass did to the N members: the per-member quantities ``records.Recorder`` takes."""

    go: np.ndarray | None
    """(N,) bool, members that made the pass; None when all did."""
    sel: slice | np.ndarray
    """The same members as an index (``slice(None)`` when all)."""
    density: np.ndarray
    """(N,) kg/m^3, rho_p used by the kick (model x multiplier x factor); 0 for members that did not pass."""
    scale_height: np.ndarray
    """(N,) m, H_p at the perigee (broadcastable to (N,)); 0 for members that did not pass."""
    density_factor: np.ndarray
    """(N,) variability factor exp(x_k) of this pass (drawn for every member)."""
    kick: KickArrays | None
    """The kick of the members ``sel``; None if nobody made the pass."""
    spin_axis_before: np.ndarray | None
    """(N, 3) spin axes before the pass (None unless asked for: ``PerigeeStep(keep_before=True)``)."""
    spin_axis_after: np.ndarray
    """(N, 3) spin axes after the pass (the loop's own array: copy it before the next pass)."""
    status: np.ndarray
    """(N,) int8 status after the pass (the loop's own array)."""
    mean_elements: np.ndarray
    """(1 or N, 6) mean elements after the pass: at this perigee, after its drag decay; for members
    that did not make it, those of the perigee they missed (possibly the loop's own array)."""
    angular_momentum: np.ndarray
    """(N,) N m s, |H| after the pass (the loop's own array)."""
    spin_rate: np.ndarray | None
    """(N,) rad/s, |H| / I_z (None without ``model.torques``)."""
    torque_delta_z: np.ndarray
    """(N, 4, 3) Delta z of each torque of ``torques.TORQUES`` over the arc before the pass (0: off, or no pass;
    then a read-only array shared by such passes)."""
    torque_delta_h: np.ndarray
    """(N, 4) N m s, change of |H| by each torque over that arc."""


class PerigeeStep:
    """The per-pass step: ``step(cur, geometry, row, air)`` updates ``cur`` and returns a PassOutcome.

    Inputs were validated by ``revolutions.propagate_ensemble`` and the state arrays by
    :class:`Members`; the kick is called through its non-validating entry point.

    Parameters
    ----------
    model : PropagationModel
    generators : list of numpy.random.Generator
        One per block of members (``blocks``, consecutive slices covering the N members).
    keep_before : bool
        Return the axes before the pass in ``PassOutcome.spin_axis_before`` (one copy per pass).
    """

    def __init__(self, model: PropagationModel, generators, blocks, *, keep_before: bool):
        self.model, self.generators, self.blocks, self.keep_before = model, generators, blocks, keep_before
        self.worst = (0.0, 0.0, 0)  # largest error estimate / |Delta z| of the asymptotic kick, its beta, count
        self.coefficients, self.n = model.coefficients, blocks[-1].stop
        # (C0, C1, C2, C3) of both face sets as (1, 4) tables when shared, else (N, 4)
        self.C_upper, self.C_lower = (_coefficient_table(c, self.n) for c in (model.coefficients.upper,
                                                                              model.coefficients.lower))
        self.torques_on = model.torques is not None and bool(model.torques.enabled)
        self._whole = None  # (geometry, integrals of its rows over whole revolutions): the shared schedule
        # the torque budget of a pass without torques: zero, one read-only pair for all such passes
        self._no_torque = (np.zeros((self.n, len(TORQUES), 3)), np.zeros((self.n, len(TORQUES))))
        for budget in self._no_torque:
            budget.flags.writeable = False

    def __call__(self, cur: Members, geo: PassGeometry, row=slice(None), air=None) -> PassOutcome:
        """Pass of the members ``cur`` at ``geo[row]`` (leading size 1: one shared orbit, or N).

        ``air``: precomputed (rho_p, H_p) of the model atmosphere at this perigee, shapes (1,)
        or (N,) and (N,) (``pass_geometry.pass_schedule``); None to evaluate the atmosphere here.
        """
        go, sel = self.who_passes(cur, geo.stop[row])
        x = self.log_factors(cur)  # drawn for every member: streams do not depend on status
        factor = np.exp(x)
        # the axes before the pass: the array itself when everyone passes (advance then replaces it)
        before = (cur.z if go is None else cur.z.copy()) if self.keep_before else None
        kick = None
        dz = dh = None
        if go is None or sel.size:
            if self.torques_on:  # along the arc since the members' last perigee (or their start)
                dz, dh = self.torques(cur, geo, row, sel)
            rho, H_p = self.air(self.n, geo, row, sel, air)
            rho_eff = rho * self.model.density_multiplier * factor
            # at perigee: the kick, then the new state (axis, orbit after drag decay, epoch, AR(1) state)
            kick = self.kick(cur, geo, row, sel, rho_eff, H_p)
            self.advance(cur, geo, row, sel, rho_eff, H_p, kick, x)
        else:
            rho_eff, H_p = np.zeros(self.n), np.zeros(self.n)
        mean = cur.mean if go is None else np.where(go[:, None], cur.mean, geo.mean[row])
        rate = None if self.model.torques is None else cur.H / self.model.torques.axial_inertia
        if dz is None:
            dz, dh = self._no_torque
        return PassOutcome(go, sel, rho_eff, H_p, factor, kick, before, cur.z, cur.status, mean, cur.H, rate, dz, dh)

    def torques(self, cur: Members, geo: PassGeometry, row, sel) -> tuple[np.ndarray, np.ndarray]:
        """The environmental torques over the arc before this pass on ``cur.z``, ``cur.H`` of ``sel``.

        Returns the budget (Delta z (N, 4, 3), Delta |H| (N, 4)), zero for members not in ``sel``.

        The arc runs from each member's epoch to this perigee: (2 pi - M) / (2 pi) revolutions, M
        its J2 mean anomaly there (a whole revolution from the last perigee, where M = 0; part of
        one from an initial state elsewhere on the orbit).  One shared orbit: the orbit integrals once per
        distinct arc (whole revolutions of a precomputed schedule for every pass at once);
        members on their own orbits: ``torques.member_integrals``.
        """
        model = self.model.torques
        osc, epoch = geo.osculating[row], geo.epoch[row]
        # in mean anomaly, not elapsed time x osculating mean motion: the J2 anomalistic period is not
        # 2 pi / n, and ~1e-3 of the revolution at the previous perigee, where the torques peak, would be lost
        arc = np.broadcast_to(1.0 - cur.mean[:, 5] / (2.0 * np.pi), (self.n,))
        if osc.shape[0] == 1:
            integrals = self._shared_integrals(geo, row, arc if isinstance(sel, slice) else arc[sel], model)
        else:
            members = np.arange(self.n)[sel]
            integrals = member_integrals(model, osc, epoch, geo.altitude[row], arc, members, self.blocks)
        if isinstance(sel, slice):  # everyone: the kernel's new arrays become the state and the budget
            cur.z, cur.H, dz, dh = torque_step_arrays(model, integrals, cur.z, cur.H)
            return dz, dh
        z_new, H_new, dz_sel, dh_sel = torque_step_arrays(model, integrals, cur.z[sel], cur.H[sel], sel)
        cur.z[sel], cur.H[sel] = z_new, H_new
        dz, dh = np.zeros((self.n, len(TORQUES), 3)), np.zeros((self.n, len(TORQUES)))
        dz[sel], dh[sel] = dz_sel, dh_sel
        return dz, dh

    def _shared_integrals(self, geo: PassGeometry, row, arc, model) -> RevolutionIntegrals:
        """Integrals of one shared orbit's pass for the members' arcs ``arc`` (one row per distinct arc,
        taken per member when they differ); whole revolutions of a schedule computed once for all rows."""
        osc, epoch = geo.osculating[row], geo.epoch[row]
        arcs, which = np.unique(arc, return_inverse=True)
        if arcs.size == 1 and arcs[0] == 1.0 and geo.epoch.shape[0] > 1 and isinstance(row, slice):
            if self._whole is None or self._whole[0] is not geo:
                whole = perigee_elements_from_rows(geo.osculating, geo.epoch)
                self._whole = (geo, revolution_integrals(model, whole, 1.0))
            return self._whole[1].take(row)
        rows = np.zeros(arcs.size, dtype=np.int64)
        integrals = revolution_integrals(model, perigee_elements_from_rows(osc[rows], epoch[rows]), arcs)
        return integrals if arcs.size == 1 else integrals.take(which.ravel())

    def who_passes(self, cur: Members, stop: np.ndarray):
        """(go, sel) of the members that make this pass; sets the status of those it stops.

        ``stop``: the pass's stop code(s), shape (1,) or (N,) (``PassGeometry.stop``).
        """
        if cur.all_active and not (stop[0] if stop.shape[0] == 1 else stop.any()):
            return None, slice(None)
        active = cur.status == ACTIVE
        stopping = active & (stop != ACTIVE)
        if stopping.any():
            cur.status[stopping] = np.broadcast_to(stop, stopping.shape)[stopping]
            cur.all_active = False
        go = active & ~stopping
        return (None, slice(None)) if go.all() else (go, np.flatnonzero(go))

    def log_factors(self, cur: Members) -> np.ndarray:
        """ln(factor) of this pass: stationary draw for a member's first pass, AR(1) step after."""
        var = self.model.variability
        if var is None:
            return cur.log_factor
        x = np.empty(cur.n)
        first = cur.passes == 0
        any_first = first.any()
        for gen, block in zip(self.generators, self.blocks):
            x[block] = var.step(cur.log_factor[block], gen)
            if any_first and first[block].any():
                x[block] = np.where(first[block], var.initial(gen, block.stop - block.start), x[block])
        return x

    def air(self, n: int, geo: PassGeometry, row, sel, air) -> tuple[np.ndarray, np.ndarray]:
        """Model rho_p and H_p (N,) of the members ``sel`` at this perigee (0 for the others)."""
        if air is not None and isinstance(sel, slice):  # everyone passes: the precomputed values
            return air
        rho, H_p = np.zeros(n), np.zeros(n)
        if air is not None:
            rho[sel], H_p[sel] = (a if a.shape[0] == 1 else a[sel] for a in air)
            return rho, H_p
        # one shared orbit: pass its (1,)-shaped geometry and let the values broadcast on assignment
        where = row if geo.epoch[row].shape[0] == 1 else sel
        rho[sel], H_p[sel] = atmosphere_at_perigee(self.model, geo.altitude[where], geo.latitude[where],
                                                   geo.longitude[where], geo.epoch[where], members=sel)
        return rho, H_p

    def kick(self, cur: Members, geo: PassGeometry, row, sel, rho_eff, H_p) -> KickArrays:
        """``kick.KickArrays`` of the members ``sel`` at the perigee ``geo[row]``.

        Members without air (rho_p = 0: perigee above ``pass_geometry.AIRLESS_ALTITUDE``) get
        no kick: Delta h = 0, the axis unchanged, error 0.  The kick is not evaluated for them
        (the co-rotating pass of a nearly circular orbit is not defined, ``kick/co_rotation.py``).
        """
        if np.minimum.reduce(rho_eff if isinstance(sel, slice) else rho_eff[sel], axis=None) > 0.0:
            return self._kick(cur, geo, row, sel, rho_eff, H_p)
        members = np.arange(self.n)[sel]
        air = rho_eff[members] > 0.0
        osc, frame = geo.osculating[row], geo.frame[row]
        if osc.shape[0] > 1:
            osc, frame = osc[members], frame[members]
        z = cur.z[members]
        z = z / np.sqrt(np.add.reduce(z * z, axis=-1))[:, None]
        n = members.size
        out = KickArrays(np.zeros((n, 3)), z.copy(), np.zeros(n), np.zeros(n), z,
                         np.array(np.broadcast_to(frame, (n, 3, 3))), np.array(osc[:, 0] * osc[:, 1] / H_p[members]))
        if air.any():
            some = self._kick(cur, geo, row, members[air], rho_eff, H_p)
            for mine, theirs in zip(out, some, strict=True):
                mine[air] = theirs
        return out

    def _kick(self, cur: Members, geo: PassGeometry, row, sel, rho_eff, H_p) -> KickArrays:
        """The kick of the members ``sel``, all with air."""
        osc, frame = geo.osculating[row], geo.frame[row]
        if isinstance(sel, slice):  # everyone: the arrays as they are (a shared orbit's (1,) broadcasts)
            return self.kick_members(sel, osc[:, 0], osc[:, 1], frame, rho_eff, H_p, cur.z, cur.H)
        if osc.shape[0] > 1:  # one orbit per member
            osc, frame = osc[sel], frame[sel]
        return self.kick_members(sel, osc[:, 0], osc[:, 1], frame, rho_eff[sel], H_p[sel], cur.z[sel], cur.H[sel])

    def kick_members(self, sel, a, e, frame, rho_p, H_p, z, H) -> KickArrays:
        """The kick of the members ``sel`` (their inputs given): ``kick.KickArrays``.

        The asymptotic kick goes through the non-validating ``kick.kick_arrays_and_flags``
        (``asymptotic_kick_arrays`` with the kernel's count of inaccurate members, so that the
        error ratios are computed only when it is not zero; inputs were checked once by
        ``propagate_ensemble``); the quadrature through ``kick_from_coefficients``.
        """
        model = self.model
        if model.kick_method == "quadrature":
            coeffs = self.coefficients if isinstance(sel, slice) else _take_coefficients(self.coefficients, self.n, sel)
            r = kick_from_coefficients(coeffs, a=a, e=e, perigee_frame=frame, rho_p=rho_p, H_p=H_p, spin_axis=z,
                                       angular_momentum=H, mu=model.mu, method="quadrature",
                                       air_angular_velocity=EARTH_ROTATION if model.co_rotation else None)
            return KickArrays(r.delta_h, r.spin_axis_new, r.delta_z_norm, r.error_estimate, r.spin_axis,
                              r.perigee_frame, r.beta)
        upper, lower = self.C_upper, self.C_lower
        if upper.shape[0] > 1 and not isinstance(sel, slice):
            upper, lower = upper[sel], lower[sel]
        # z / |z| as kick_from_coefficients and EnsembleState do: a run continued from its final state
        # then repeats the numbers of one long run bit for bit (|z| as numpy.linalg.norm computes it,
        # sqrt(add.reduce(z * z)), without its per-call overhead)
        z = z / np.sqrt(np.add.reduce(z * z, axis=-1))[:, None]
        if not model.co_rotation:
            out, inaccurate, _ = kick_arrays_and_flags(z, frame, a, e, rho_p, H_p, H, upper, lower, model.mu, None)
            if inaccurate:  # the kernel's count of error > WARN_TOL |Delta z|: the ratios only then
                self.track_error(out.error_estimate, out.delta_z_norm, out.beta)
            return out
        # the equivalent Keplerian pass of the flow relative to the air; the orbit's frame and beta recorded
        passing = flow_pass(a, e, frame, H_p, EARTH_ROTATION, model.mu)
        out = kick_arrays_and_flags(z, passing.perigee_frame, passing.a, passing.e, rho_p, passing.H_p, H, upper,
                                    lower, model.mu, None)[0]
        out = out._replace(error_estimate=out.error_estimate + flow_pass_error(passing.speed_ratio2, out.delta_z_norm),
                           perigee_frame=frame, beta=np.broadcast_to(a * e / H_p, out.delta_z_norm.shape))
        self.track_error(out.error_estimate, out.delta_z_norm, out.beta)
        return out

    def advance(self, cur: Members, geo: PassGeometry, row, sel, rho_eff, H_p, kick: KickArrays, x) -> None:
        """New axis, orbit (mean elements at this perigee, after drag decay), epoch and AR(1) state."""
        model = self.model
        if isinstance(sel, slice):
            cur.z = kick.spin_axis_new  # a new (N, 3) array of the kick
        else:
            cur.z[sel] = kick.spin_axis_new
        mean, epoch = geo.mean[row], geo.epoch[row]
        if cur.shared and isinstance(sel, slice) and mean.shape[0] == 1 and model.ballistic_coefficient is None:
            # all members fly on along one orbit: keep its row (a view of the geometry, never written to)
            cur.mean, cur.epoch = mean, epoch
            self._advance_factors(cur, sel, x)
            return
        cur.unshare()
        cur.mean[sel] = mean if mean.shape[0] == 1 else mean[sel]
        if model.ballistic_coefficient is not None:
            a, e = cur.mean[sel, 0], cur.mean[sel, 1]
            decay = drag_decay_per_pass(
                a, e, rho_p=rho_eff[sel], H_p=H_p[sel],
                ballistic_coefficient=_take(model.ballistic_coefficient, cur.n, sel), method=model.drag_method,
                mu=model.mu, rotation_factor=(king_hele_rotation_factor(a, e, cur.mean[sel, 2], mu=model.mu)
                                              if model.co_rotation else 1.0),
            )
            cur.mean[sel, 0], cur.mean[sel, 1] = a + decay.delta_a, np.maximum(e + decay.delta_e, 0.0)
        cur.epoch[sel] = epoch if epoch.shape[0] == 1 else epoch[sel]
        self._advance_factors(cur, sel, x)

    def _advance_factors(self, cur: Members, sel, x) -> None:
        """AR(1) state and pass count of the members ``sel`` after their pass."""
        if self.model.variability is not None:
            cur.log_factor[sel] = x[sel]
        cur.passes[sel] += 1

    def track_error(self, error, delta_z_norm, beta) -> None:
        """Keep the largest error / |Delta z| above WARN_TOL (error > ERROR_FLOOR), its beta and the count."""
        mask = inaccurate(error, delta_z_norm)
        big = int(np.count_nonzero(mask))
        if big:
            ratio = np.where(mask, error / np.maximum(delta_z_norm, 1e-300), 0.0)
            j = int(np.argmax(ratio))
            if ratio[j] > self.worst[0]:
                self.worst = (float(ratio[j]), float(np.broadcast_to(beta, ratio.shape)[j]), self.worst[2])
            self.worst = (self.worst[0], self.worst[1], self.worst[2] + big)

    def warn_if_inaccurate(self, stacklevel: int = 3) -> None:
        """One warning per run when some asymptotic kick's error estimate exceeded 1 % of |Delta z|."""
        worst, beta, count = self.worst
        if count:
            warnings.warn(
                f"beta = {beta:.4g} is too small for method='asymptotic': the estimated error of Delta z reaches "
                f"{share_text(worst)} of |Delta z| in {count} member-pass(es) (> {100.0 * WARN_TOL:g} %); "
                "use kick_method='quadrature'", stacklevel=stacklevel,
            )


def _coefficient_table(fields, n: int) -> np.ndarray:
    """(C0, C1, C2, C3) as a float64 array (1, 4) when shared by all members, else (n, 4)."""
    if all(np.ndim(c) == 0 for c in fields):
        return np.array([[float(c) for c in fields]])
    return np.stack([np.broadcast_to(c, (n,)) for c in fields], axis=-1).astype(float)


def _take(value, n: int, sel):
    """Members ``sel`` of a scalar-or-(N,) parameter (scalars stay scalars)."""
    return value if np.ndim(value) == 0 else np.broadcast_to(value, (n,))[sel]


def _take_coefficients(coeffs: TorqueCoefficients, n: int, sel) -> TorqueCoefficients:
    fields = ("C0", "C1", "C2", "C3", "C0_below", "C1_below", "C2_below", "C3_below")
    if all(np.ndim(getattr(coeffs, f)) == 0 for f in fields):
        return coeffs
    return TorqueCoefficients(*(_take(getattr(coeffs, f), n, sel) for f in fields))
