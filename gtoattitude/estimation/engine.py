"""The event loop shared by the EKF and the UKF: time updates, gating, re-centering, records.

Events are the measurements, the perigee passes and the planned manoeuvres, merged in time
order (at one time: a pass, then a manoeuvre, then a measurement).  Between events the axis is
constant, so the time update is the identity plus optional random-walk noise; at a pass it is
the kick map of ``kick_map.py``; at a manoeuvre's start it is the planned rotation z -> g(z)
with F = dg/dz and the execution covariance as Q (``manoeuvres.py``; linearised in both
filters: g is close to a rigid rotation over the axis's uncertainty); with ``FilterConfig.torques = "model"`` the estimate also moves by the
environmental torques' drift to the event (``torque_drift.py``, :func:`_torque_drift`), with
"noise" the random walk grows by their rate.  After every time and measurement update the
chart is re-centred on the new estimate (``tangent_plane.recenter``), so the tangent error state is 0 at every
node and the covariance is expressed in the East/North basis of the estimate.

Gating: the update is computed, and if its NIS = y^2/S exceeds the chi^2(1) quantile of
``FilterConfig.gate_probability`` it is undone and the measurement flagged ``GATED``.
Divergence (``result.STATUS``): a covariance that is non-finite or not positive definite
(Cholesky fails), or ``divergence_count`` consecutive gated measurements, stops the run;
the last good state is kept for the remaining nodes and a warning is logged.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack
from scipy.stats import chi2

from ..models.sun_sensor import SunSensorData
from . import result as R
from .config import FilterConfig, InitialEstimate
from .kick_map import KickMap, apply_kick, kick_jacobian
from .measurements import SUN_SENSOR, BiasLayout, MeasurementSet, RowModel
from ..models.tangent_plane import exp_map, exp_map_jacobian, recenter, tangent_basis
from .torque_drift import EventDrift, TorqueDrift

LOG = logging.getLogger(__name__)

_SIN_FLOOR = 1e-9
"""sin(theta) below which the aspect-angle Jacobian is taken as this (theta within 2e-7 deg of 0 or 180)."""


@dataclass(frozen=True, slots=True)
class FilterProblem:
    """What a filter run needs besides its settings.

    Parameters
    ----------
    measurements : SunSensorData or MeasurementSet
        Sun aspect angles only, or mixed measurements (``measurements.py``: chord widths,
        dihedral and nadir angles with their own sigmas and bias states).
    kicks : KickMap or None
        Perigee-pass kick model (None: no passes).
    start_time : float, s
        Epoch of the initial estimate; no event may precede it.
    torques : TorqueDrift or None
        Environmental torques along the arcs (``torque_drift.py``); None: none act.
    manoeuvres : tuple of KnownManoeuvre
        Planned reorientations (``manoeuvres.py``), applied at their start.
    """

    measurements: SunSensorData | MeasurementSet
    kicks: KickMap | None
    start_time: float
    torques: TorqueDrift | None = None
    manoeuvres: tuple = ()

    def __post_init__(self):
        first = [self.measurements.times[:1]]
        if self.kicks is not None:
            first.append(np.asarray(self.kicks.times)[:1])
        if self.manoeuvres:
            first.append(np.array([min(m.start for m in self.manoeuvres)]))
        earliest = np.concatenate(first)
        if earliest.size and earliest.min() < self.start_time:
            raise ValueError(f"start_time must not be after the first event at {earliest.min()!r} s, "
                             f"got {self.start_time!r}")

    def events(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time, kind, index) of all events in processing order."""
        tm = self.measurements.times
        tk = np.empty(0) if self.kicks is None else np.asarray(self.kicks.times, dtype=float)
        tv = np.array([m.start for m in self.manoeuvres], dtype=float)
        time = np.concatenate([tk, tv, tm])
        kind = np.concatenate([np.full(tk.size, R.PERIGEE), np.full(tv.size, R.MANOEUVRE),
                               np.full(tm.size, R.MEASUREMENT)]).astype(np.int8)
        index = np.concatenate([np.arange(tk.size), np.arange(tv.size), np.arange(tm.size)])
        rank = np.select([kind == R.PERIGEE, kind == R.MANOEUVRE], [0, 1], 2)
        order = np.lexsort((rank, time))
        return time[order], kind[order], index[order]


class State:
    """Mutable filter state inside one run: reference axis, basis, state vector, covariance."""

    def __init__(self, config: FilterConfig, initial: InitialEstimate):
        if initial.covariance.shape != (config.dim, config.dim):
            raise ValueError(f"initial covariance must be {config.dim}x{config.dim} for the state "
                             f"{config.state_names}, got shape {initial.covariance.shape}")
        self.config = config
        self.n = config.dim
        self.ik = 2 if config.estimate_scale_factor else None
        self.ib = (3 if config.estimate_scale_factor else 2) if config.estimate_bias else None
        self.k_fixed, self.b_fixed = initial.scale_factor, initial.bias
        self.z = initial.spin_axis.copy()
        self.B = tangent_basis(self.z)
        self.x = np.zeros(self.n)
        if self.ik is not None:
            self.x[self.ik] = initial.scale_factor
        if self.ib is not None:
            self.x[self.ib] = initial.bias
        self.P = initial.covariance.copy()
        extra = tuple(config.extra_biases)
        self.i_extra = list(range(self.n - len(extra), self.n))
        if len(initial.extra_biases) != len(extra):
            raise ValueError(f"initial extra_biases must have {len(extra)} values for {extra}, "
                             f"got {len(initial.extra_biases)}")
        self.x[self.i_extra] = initial.extra_biases
        self.i_bias = np.array(([self.ib] if self.ib is not None else []) + self.i_extra, dtype=int)
        self.bias_columns = self.i_bias.tolist()
        self.meas = None
        self.rows = None
        self._last = None

    def attach(self, meas):
        """Use ``meas`` (SunSensorData or MeasurementSet) for :meth:`h` and :meth:`H`."""
        self.meas = meas
        if isinstance(meas, MeasurementSet):
            estimated = ((SUN_SENSOR,) if self.ib is not None else ()) + tuple(self.config.extra_biases)
            held = {SUN_SENSOR: self.b_fixed} if self.ib is None else {}
            self.rows = RowModel(meas, BiasLayout.for_sensors(meas.earth_sensors, estimated=estimated, values=held))
        elif self.config.extra_biases:
            raise ValueError(f"extra_biases {self.config.extra_biases} need a MeasurementSet, got Sun-sensor data")

    def measurement(self, index: int, config: FilterConfig) -> tuple[float, object, float]:
        """(value, argument of h and H, R) of measurement ``index``."""
        meas = self.meas
        if isinstance(meas, MeasurementSet):
            return float(meas.value[index]), int(index), float(meas.sigma[index]) ** 2
        return float(meas.aspect[index]), meas.sun[index], config.measurement_sigma**2

    def _predict(self, x, index: int, jacobian: bool = True):
        """``measurements.RowModel.predict`` at the state x, remembering the last call (h, H and
        :meth:`usable` ask for the same point in one update)."""
        key = (index, x.tobytes(), self.z.tobytes())
        if self._last is None or self._last[0] != key or (jacobian and not self._last[3]):
            z = exp_map(self.z, self.B, x[:2])
            self._last = (key, z, self.rows.predict(index, z, x[self.i_bias], jacobian=jacobian), jacobian)
        return self._last[1], self._last[2]

    def usable(self, arg) -> bool:
        """False when the model cannot predict the measurement at the current axis (beam misses the Earth)."""
        if not isinstance(self.meas, MeasurementSet):
            return True
        return self._predict(self.x, arg)[1][3]  # with the Jacobian: the update that follows needs it

    def save(self) -> tuple:
        """(z, B, x, P) to :meth:`restore` later: a copy of x (updated in place), references to the
        others (the engine and the backends replace z, B and P, never modify them in place)."""
        return self.z, self.B, self.x.copy(), self.P

    def restore(self, saved: tuple):
        z, B, x, P = saved
        self.z, self.B, self.x, self.P = z, B, x.copy(), P

    def k_of(self, x) -> float:
        return x[self.ik] if self.ik is not None else self.k_fixed

    def b_of(self, x) -> float:
        return x[self.ib] if self.ib is not None else self.b_fixed

    @property
    def k(self) -> float:
        return self.k_of(self.x)

    @property
    def b(self) -> float:
        return self.b_of(self.x)

    def recenter(self, full_jacobian: bool = True) -> np.ndarray:
        """Move the reference to exp(x[:2]); zero x[:2]; return the reset Jacobian (full n x n, or its 2 x 2 block).

        The reset is J = diag(jac2, I), so J P J^T only changes the first two rows and columns:
        only those are transformed, instead of the full product (equal to it to rounding,
        tests/estimation/test_ekf_update.py).  P is replaced, never modified in place
        (:meth:`save` keeps references to it).
        """
        self.z, self.B, jac2 = recenter(self.z, self.B, self.x[:2])
        P = self.P.copy()
        P[:2] = jac2 @ P[:2]
        P[:, :2] = P[:, :2] @ jac2.T
        self.P = 0.5 * (P + P.T)
        self.x[:2] = 0.0
        if not full_jacobian:
            return jac2
        J = np.eye(self.n)
        J[:2, :2] = jac2
        return J

    # ---- models shared by both filters -------------------------------------------------
    def h(self, x, sun) -> np.ndarray:
        """theta = arccos(z(d) . s) + b, shape (1,); with a MeasurementSet ``sun`` is the row index."""
        if isinstance(self.meas, MeasurementSet):
            return np.array([self._predict(np.asarray(x, float), sun, jacobian=False)[1][0]])
        z = exp_map(self.z, self.B, x[:2])
        return np.array([np.arccos(np.clip(z @ sun, -1.0, 1.0)) + self.b_of(x)])

    def H(self, x, sun) -> np.ndarray:
        """Jacobian of :meth:`h`, shape (1, n): -(s^T dz/dd)/sin(theta), 0 for k, 1 for b."""
        if isinstance(self.meas, MeasurementSet):
            return self.h_and_H(x, sun)[1][None, :]
        z = exp_map(self.z, self.B, x[:2])
        sin_theta = max(np.sqrt(max(1.0 - float(z @ sun) ** 2, 0.0)), _SIN_FLOOR)
        row = np.zeros((1, self.n))
        row[0, :2] = -(sun @ exp_map_jacobian(self.z, self.B, x[:2])) / sin_theta
        if self.ib is not None:
            row[0, self.ib] = 1.0
        return row

    def h_and_H(self, x, index: int) -> tuple[float, np.ndarray]:
        """h(x) and the row H(x), shape (n,), of MeasurementSet row ``index`` from one model evaluation
        (the iterated update's step; the same numbers as :meth:`h` and :meth:`H`)."""
        x = np.asarray(x, float)
        z, (value, d_dz, d_db, _) = self._predict(x, index)
        dz = self.B if x[0] == 0.0 and x[1] == 0.0 else exp_map_jacobian(self.z, self.B, x[:2])
        # only the tangent part of dz moves the model: g = d_dz (I - z z^T), row = g dz/dd
        # (in scalar arithmetic: numpy costs ~1 us per operation on these 3-vectors)
        g0, g1, g2 = d_dz.tolist()
        z0, z1, z2 = z.tolist()
        c = g0 * z0 + g1 * z1 + g2 * z2
        g0, g1, g2 = g0 - c * z0, g1 - c * z1, g2 - c * z2
        (a00, a01), (a10, a11), (a20, a21) = dz.tolist()
        row = [g0 * a00 + g1 * a10 + g2 * a20, g0 * a01 + g1 * a11 + g2 * a21] + [0.0] * (self.n - 2)
        for col, v in zip(self.bias_columns, d_db.tolist()):
            row[col] = v
        return value, np.array(row)

    def kick_transition(self, kicks: KickMap, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """New reference axis and basis after pass ``index``, with F and Q (see config.py)."""
        mean_f, var_f = self.config.factor_mean_variance
        k = self.k
        z_new = apply_kick(kicks, index, self.z, k * mean_f)[0]
        B_new = tangent_basis(z_new)
        dz_dz, t = kick_jacobian(kicks, index, self.z, k * mean_f)
        F = np.eye(self.n)
        F[:2, :2] = B_new.T @ dz_dz @ self.B
        t_plane = B_new.T @ t
        if self.ik is not None:
            F[:2, self.ik] = mean_f * t_plane
        Q = np.zeros((self.n, self.n))
        # Q_i = k^2 Var(f) (B+^T t)(B+^T t)^T   (multiplicative density noise of the kick)
        Q[:2, :2] = k**2 * var_f * np.outer(t_plane, t_plane)
        if self.ik is not None:
            Q[self.ik, self.ik] = self.config.scale_factor_random_walk**2
        if not (np.isfinite(z_new).all() and np.isfinite(F).all() and np.isfinite(Q).all()):
            raise np.linalg.LinAlgError(f"the kick model of pass {index} returned non-finite values")
        return z_new, B_new, F, Q


def manoeuvre_transition(st: State, manoeuvre) -> tuple[np.ndarray, np.ndarray]:
    """Move the estimate through a planned manoeuvre; (F, Q) from the chart before to the chart after.

    z+ = g(z), F_axis = B+^T dg/dd (``KnownManoeuvre.transition``, d the tangent coordinates at z),
    Q_axis = B+^T C B+ (the execution covariance); the other states pass unchanged.
    P is replaced by F P F^T + Q.
    """
    if st.x[0] != 0.0 or st.x[1] != 0.0:
        st.recenter()
    z_new, D = manoeuvre.transition(st.z)
    B_new = tangent_basis(z_new)
    F = np.eye(st.n)
    F[:2, :2] = B_new.T @ D
    Q = np.zeros((st.n, st.n))
    Q[:2, :2] = manoeuvre.tangent_covariance(B_new)
    if not (np.isfinite(z_new).all() and np.isfinite(F).all()):
        raise np.linalg.LinAlgError("the planned manoeuvre returned non-finite values")
    st.z, st.B = z_new / np.linalg.norm(z_new), B_new
    P = F @ st.P @ F.T + Q
    st.P = 0.5 * (P + P.T)
    return F, Q


def _torque_plan(problem: FilterProblem, config: FilterConfig, time, kind) -> tuple[EventDrift | None, float]:
    """(drift to apply at each node, extra axis random-walk rate q^2 in rad^2/s) for ``config.torques``."""
    if problem.torques is None or config.torques == "ignore":
        return None, 0.0
    if config.torques == "noise":
        return None, problem.torques.noise_rate
    return problem.torques.along(time, kind == R.PERIGEE, problem.start_time), 0.0


def _torque_drift(st: State, drift: EventDrift | None, j: int) -> np.ndarray:
    """Move the estimate by the modelled torque drift from node j - 1 to node j (TD1); the reset Jacobian.

    The drift is a deterministic tangent step B^T Delta z; its own dependence on z (relative
    size |Delta z| ~ 1e-4 per revolution) is left out of the transition.  Identity without a drift.
    """
    if drift is None:
        return np.eye(st.n)
    st.x[:2] = st.x[:2] + st.B.T @ drift.increment(j, st.z)
    return st.recenter()


def _is_pd(P: np.ndarray) -> bool:
    """P finite and positive definite: its Cholesky factorisation (LAPACK dpotrf, without
    ``np.linalg.cholesky``'s ~7 us of per-call checks) succeeds."""
    return bool(np.isfinite(P).all()) and lapack.dpotrf(P)[1] == 0


class _Recorder:
    """Preallocated node and measurement arrays of one run."""

    def __init__(self, n_nodes: int, n_meas: int, n: int, n_extra: int):
        self.axis_prior = np.zeros((n_nodes, 3))
        self.axis_post = np.zeros((n_nodes, 3))
        self.cov_prior = np.zeros((n_nodes, n, n))
        self.cov_post = np.zeros((n_nodes, n, n))
        self.k_prior = np.zeros(n_nodes)
        self.k_post = np.zeros(n_nodes)
        self.b_prior = np.zeros(n_nodes)
        self.b_post = np.zeros(n_nodes)
        self.extra_prior = np.zeros((n_nodes, n_extra))
        self.extra_post = np.zeros((n_nodes, n_extra))
        self.F = np.tile(np.eye(n), (n_nodes, 1, 1))
        self.Q = np.zeros((n_nodes, n, n))
        self.residual = np.zeros(n_meas)
        self.S = np.ones(n_meas)
        self.post_residual = np.zeros(n_meas)
        self.flag = np.full(n_meas, R.NOT_PROCESSED, dtype=np.int8)

    def prior(self, j: int, st: State):
        self.axis_prior[j], self.cov_prior[j], self.k_prior[j], self.b_prior[j] = st.z, st.P, st.k, st.b
        self.extra_prior[j] = st.x[st.i_extra]

    def post(self, j: int, st: State):
        self.axis_post[j], self.cov_post[j], self.k_post[j], self.b_post[j] = st.z, st.P, st.k, st.b
        self.extra_post[j] = st.x[st.i_extra]


def run_filter(problem: FilterProblem, config: FilterConfig, initial: InitialEstimate, backend) -> R.FilterResult:
    """Run one filter over all events of ``problem``; ``backend`` is an EKF or UKF backend.

    The backend supplies ``name``, ``predict_kick(state, kicks, index) -> (F, Q)`` (leaving
    ``state`` at the prior, re-centred) and ``update(state, theta, sun, R) -> (y, S)``
    (leaving ``state`` at the un-re-centred posterior).
    """
    time, kind, index = problem.events()
    meas = problem.measurements
    n_nodes = time.size + 1
    st = State(config, initial)
    st.attach(meas)
    rec = _Recorder(n_nodes, len(meas), st.n, len(config.extra_biases))
    rec.prior(0, st)
    rec.post(0, st)
    gate = float(chi2.ppf(config.gate_probability, 1))
    status, message, run_of_gated = R.OK, "", 0
    t_last = problem.start_time
    node_time = np.concatenate([[problem.start_time], time])
    drift, q_torque = _torque_plan(problem, config, time, kind)
    walk_rate = np.zeros((st.n, st.n))  # the random walk's covariance per second
    walk_rate[:2, :2] = np.eye(2) * (config.axis_random_walk**2 + q_torque)
    for j in range(1, n_nodes):
        ev_kind, ev_index = kind[j - 1], index[j - 1]
        good = st.save()
        try:
            dt = time[j - 1] - t_last
            t_last = time[j - 1]
            walk = walk_rate * dt
            J = _torque_drift(st, drift, j)
            if ev_kind == R.PERIGEE:
                F, Q = backend.predict_kick(st, problem.kicks, ev_index)
                F = F @ J
                st.P = st.P + walk
                Q = Q + walk
            elif ev_kind == R.MANOEUVRE:
                F, Q = manoeuvre_transition(st, problem.manoeuvres[ev_index])
                F = F @ J
                st.P = st.P + walk
                Q = Q + walk
            else:
                F, Q = J, walk
                st.P = st.P + walk
            rec.F[j], rec.Q[j] = F, Q
            rec.prior(j, st)
            if ev_kind == R.MEASUREMENT and not st.usable(st.measurement(ev_index, config)[1]):
                # the model cannot predict it here (Earth-sensor beam misses the Earth at this axis)
                rec.flag[ev_index] = R.NOT_PROCESSED
            elif ev_kind == R.MEASUREMENT:
                before = st.save()
                theta, sun, r_var = st.measurement(ev_index, config)
                y, S = backend.update(st, theta, sun, r_var)
                rec.residual[ev_index], rec.S[ev_index] = y, S
                if y * y / S > gate:
                    st.restore(before)
                    rec.flag[ev_index] = R.GATED
                    run_of_gated += 1
                else:
                    st.recenter(full_jacobian=False)
                    rec.flag[ev_index] = R.ACCEPTED
                    run_of_gated = 0
                rec.post_residual[ev_index] = theta - st.h(st.x, sun)[0]
            if not _is_pd(st.P):
                raise np.linalg.LinAlgError("covariance not positive definite")
        except np.linalg.LinAlgError as exc:
            status = R.COVARIANCE_NOT_PD
            message = (f"{backend.name}: covariance became non-finite or not positive definite at node {j} "
                       f"(t = {node_time[j]:.1f} s, {R.NODE_KINDS[int(ev_kind)]}: {exc}); estimate frozen")
        if status == R.OK and run_of_gated >= config.divergence_count:
            status = R.INNOVATION_DIVERGENCE
            message = (f"{backend.name}: {run_of_gated} consecutive measurements failed the chi^2 gate "
                       f"(NIS > {gate:.3g}) up to t = {node_time[j]:.1f} s; estimate frozen")
        if status != R.OK:
            LOG.warning(message)
            st.restore(good)
            if ev_kind == R.MEASUREMENT and status == R.COVARIANCE_NOT_PD:
                rec.flag[ev_index] = R.NOT_PROCESSED
                rec.residual[ev_index], rec.S[ev_index], rec.post_residual[ev_index] = 0.0, 1.0, 0.0
            rec.F[j], rec.Q[j] = np.eye(st.n), np.zeros((st.n, st.n))
            for jj in range(j, n_nodes):
                rec.prior(jj, st)
                rec.post(jj, st)
            break
        rec.post(j, st)
    node_kind = np.concatenate([[R.INITIAL], kind]).astype(np.int8)
    node_index = np.concatenate([[-1], index])

    def history(axis, cov, k, b, extra):
        return R.StateHistory(node_time, node_kind, node_index, axis, cov, k, b, extra)

    nis = rec.residual**2 / rec.S
    return R.FilterResult(
        method=backend.name, state_names=config.state_names,
        posterior=history(rec.axis_post, rec.cov_post, rec.k_post, rec.b_post, rec.extra_post),
        prior=history(rec.axis_prior, rec.cov_prior, rec.k_prior, rec.b_prior, rec.extra_prior),
        transition=rec.F, process_noise=rec.Q, residual=rec.residual, innovation_variance=rec.S, nis=nis,
        posterior_residual=rec.post_residual, flag=rec.flag, gate=gate, status=status, message=message)
