"""Batch weighted least squares over an arc: the axis before the first pass, k and sensor biases.

The ground operators' method for spinners (Wertz 1978, Ch. 13 "batch estimators"; Werking's
cones-and-dihedral-angles differential correction; Shuster's spin-axis algorithms): all
measurements of an arc are fitted at once.  Parameters p = (d_1, d_2[, k], biases...):

* d: the axis before the first pass in the tangent chart of a reference z_ref
  (``tangent_plane.py``), z_0 = exp_{z_ref}(d);
* k: the FMF scale factor; at pass i the axis jumps by the modelled kick,
  z_{i+1} = exp_{z_i}(k E[f] t_i(z_i)) (``kick_map.py``; E[f] the mean density factor);
  with the scenario's environmental torques (``torque_drift.py``) the axis also turns along
  each arc by their impulse, (TD1) from the arc-start axis, and the kick acts on the turned
  axis (their dependence on z, ~1e-4 of the turn, is left out of the Jacobian, as in the filters);
* the estimated biases of ``measurements.BiasLayout``;
* with planned manoeuvres inside the arc (``manoeuvres.py``): at manoeuvre k's start the axis
  becomes z+ = exp_{g(z)}(e_k), g the planned pulses flown from z and e_k (two tangent
  components, East/North at g(z)) the execution error with the prior N(0, C_k) of the
  manoeuvre's execution covariance, so the data on both sides fit one chain.  The dependence
  of exp on its base point (first order in |e_k| ~ 0.3 deg) is left out of the Jacobian.

Cost: sum over measurements of ((y - h(p))/sigma)^2, plus optionally a Gaussian prior
(p - p_0)^T P_0^-1 (p - p_0) (needed to compare with a filter started from that prior).
Solved by Levenberg-Marquardt (:func:`_levenberg_marquardt`) with the analytic Jacobian: the
chain of ``kick_jacobian`` through the passes times the measurement Jacobians of
``measurements.predict``.

Residual editing: after convergence, measurements with |y - h|/sigma above ``edit_threshold``
are removed and the fit repeated, until the set no longer changes (at most ``max_edits``
rounds).  Covariance (J^T J)^-1 of the weighted Jacobian at the solution; its correlation
matrix; the condition number of the column-scaled data Jacobian.

Observability: the data-only Jacobian at the starting guess is checked first.  If its
column-scaled condition number exceeds ``max_condition`` (a Sun sensor alone with a fixed Sun
direction leaves the axis free along the cone and k free without kicks), the problem is
flagged ``UNOBSERVABLE`` with the unobservable direction, and not solved — unless a prior is
given, which then fixes that direction.

Starting guess (:func:`two_cone_guess`): the deterministic Sun-cone / nadir-cone intersection
(spherical Earth, nadir angle from the chord width), its four candidates (two nadir angles
from ``nadir_from_chord`` times two cone intersections) ranked by the cost of the first arc's
measurements (the dihedral angle separates the mirror images).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..models.earth_sensor import nadir_from_chord
from .kick_map import KickMap, apply_kick, kick_jacobian
from .measurements import CHORD, SUN_ASPECT, BiasLayout, MeasurementSet, predict, residuals
from ..models.tangent_plane import exp_map, exp_map_jacobian, log_map, tangent_basis
from .torque_drift import TorqueDrift

OK, UNOBSERVABLE, NOT_CONVERGED = 0, 1, 2
STATUS = {OK: "ok", UNOBSERVABLE: "unobservable", NOT_CONVERGED: "not_converged"}
"""Batch status codes."""


@dataclass(frozen=True, slots=True)
class BatchConfig:
    """Settings of a batch fit.

    Parameters
    ----------
    estimate_scale_factor : bool
    factor_mean : float, > 0
        E[f] of the density factor (``FilterConfig.factor_mean_variance[0]``).
    edit_threshold : float, > 0
        |normalised residual| above which a measurement is edited out (sigma units).
    max_edits : int, >= 0
        Rounds of residual editing.
    max_condition : float, > 1
        Column-scaled condition number of the data Jacobian above which the problem is unobservable.
    max_iterations : int, >= 1
        Levenberg-Marquardt iterations per editing round.
    factor_variance : float, >= 0
        Var(f) of the density factor; > 0 adds one parameter delta_f_i per pass (the kick
        multiplier becomes k (E[f] + delta_f_i)) with the prior delta_f_i ~ N(0, Var(f)): the
        batch form of the filters' kick process noise.
    """

    estimate_scale_factor: bool = True
    factor_mean: float = 1.0
    factor_variance: float = 0.0
    max_iterations: int = 50
    edit_threshold: float = 4.0
    max_edits: int = 5
    max_condition: float = 1e8

    def __post_init__(self):
        for name in ("factor_mean", "edit_threshold"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        if not isinstance(self.max_edits, int) or self.max_edits < 0:
            raise ValueError(f"max_edits must be an integer >= 0, got {self.max_edits!r}")
        if not self.factor_variance >= 0.0:
            raise ValueError(f"factor_variance must be >= 0, got {self.factor_variance!r}")
        if not self.max_condition > 1.0:
            raise ValueError(f"max_condition must be > 1, got {self.max_condition!r}")


@dataclass(frozen=True, slots=True)
class BatchPrior:
    """Gaussian prior on the batch parameters: axis (3,), k, estimated biases; covariance (n, n).

    The axis block of ``covariance`` is in the East/North basis at ``spin_axis``.
    """

    spin_axis: np.ndarray
    covariance: np.ndarray
    scale_factor: float = 1.0
    biases: tuple = ()


@dataclass(frozen=True, slots=True)
class BatchResult:
    """A batch solution.

    Attributes
    ----------
    status : int
        ``STATUS`` code; for ``UNOBSERVABLE`` the estimate is the starting guess, the
        covariances have infinite diagonals and the correlation is the identity.
    message : str
    names : tuple of str
        Parameter names ("d_1", "d_2", ["k"], biases...).
    spin_axis0 : ndarray, shape (3,)
        Axis before the first pass.
    axes_after : ndarray, shape (P, 3)
        Axis after each pass.
    scale_factor : float
    biases : dict
        All bias values (estimated and held).
    covariance : ndarray, shape (n, n)
        Axis block in the East/North basis at ``spin_axis0``.
    covariance_after : ndarray, shape (P, n, n)
        Covariance after each pass (axis block in the East/North basis at ``axes_after[i]``).
    correlation : ndarray, shape (n, n)
    condition_number : float
        Of the column-scaled data Jacobian (at the solution; at the guess when unobservable).
    singular_values : ndarray, shape (n_d,)
    weak_direction : ndarray, shape (n_d,)
        Right singular vector of the smallest singular value over the data parameters (the
        names without the per-pass delta_f_i, column-scaled).
    residual : ndarray, shape (M,), rad
        y - h at the solution (all rows, edited or not).
    edited : ndarray of bool, shape (M,)
        Rows removed by residual editing or not predictable (beam misses the Earth).
    chi2 : float
        Sum of squared normalised residuals of the kept rows.
    n_iterations : int
        Levenberg-Marquardt iterations over all editing rounds.
    axes_after_manoeuvre : ndarray, shape (K, 3)
        Axis right after each manoeuvre (its execution error included).
    covariance_after_manoeuvre : ndarray, shape (K, n, n)
        Covariance there (axis block in the East/North basis at ``axes_after_manoeuvre[k]``).
    """

    status: int
    message: str
    names: tuple
    spin_axis0: np.ndarray
    axes_after: np.ndarray
    scale_factor: float
    biases: dict
    covariance: np.ndarray
    covariance_after: np.ndarray
    correlation: np.ndarray
    condition_number: float
    singular_values: np.ndarray
    weak_direction: np.ndarray
    residual: np.ndarray
    edited: np.ndarray
    chi2: float
    n_iterations: int
    axes_after_manoeuvre: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    covariance_after_manoeuvre: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))

    @property
    def sigma(self) -> np.ndarray:
        """1-sigma of each parameter."""
        return np.sqrt(np.diag(self.covariance))


class _Model:
    """Axis chain through the passes and the weighted residuals of one arc."""

    def __init__(self, meas: MeasurementSet, kicks: KickMap | None, biases: BiasLayout, config: BatchConfig,
                 z_ref: np.ndarray, k_fixed: float, torques: TorqueDrift | None = None, manoeuvres=()):
        self.meas, self.kicks, self.biases, self.config = meas, kicks, biases, config
        self.z_ref, self.B_ref = z_ref, tangent_basis(z_ref)
        self.k_fixed = k_fixed
        self.ik = 2 if config.estimate_scale_factor else None
        pass_times = np.empty(0) if kicks is None else np.asarray(kicks.times, float)
        self.n_passes = pass_times.size
        self.manoeuvres = tuple(manoeuvres)
        # the chain's events in time order (a pass before a manoeuvre at the same time): (is_pass, index)
        times = np.concatenate([pass_times, [m.start for m in self.manoeuvres]])
        is_pass = np.arange(times.size) < self.n_passes
        order = np.lexsort((~is_pass, times))
        self.events = [(bool(is_pass[e]), int(e if is_pass[e] else e - self.n_passes)) for e in order]
        self.pass_row = 1 + np.array([j for j, (ip, _) in enumerate(self.events) if ip], dtype=int)
        self.manoeuvre_row = 1 + np.array([j for j, (ip, _) in enumerate(self.events) if not ip], dtype=int)
        self.segment = np.searchsorted(times[order], meas.times, side="right")  # chain row of each measurement
        self.arc = np.searchsorted(pass_times, meas.times, side="right")  # torque arc of each measurement
        self.torques = torques
        if torques is not None:
            if not np.array_equal(pass_times, torques.pass_times[:pass_times.size]):
                raise ValueError("torques: the torque arcs' pass times differ from the kicks' pass times")
            ends = np.arange(self.n_passes)
            self._pass_head = torques.head_at(pass_times, ends)  # arc i up to its pass
            self._meas_head = torques.head_at(meas.times, self.arc)
        first_f = 2 + (1 if self.ik is not None else 0)
        self.n_f = self.n_passes if config.factor_variance > 0.0 else 0
        self.i_f = slice(first_f, first_f + self.n_f)
        self.i_m = slice(self.i_f.stop, self.i_f.stop + 2 * len(self.manoeuvres))
        self.n = self.i_m.stop + len(biases.estimated)
        self.ib = slice(self.n - len(biases.estimated), self.n)
        # whitening of the execution errors' prior: W_k with W_k^T W_k = C_k^-1 (East/North at the planned
        # end; eigenvalues floored at (1e-9 rad)^2 so an error-free manoeuvre stays invertible)
        self._whiten = []
        for m in self.manoeuvres:
            C = m.tangent_covariance(tangent_basis(m.end_axis))
            w, V = np.linalg.eigh(0.5 * (C + C.T))
            self._whiten.append((V / np.sqrt(np.maximum(w, 1e-18))).T)

    def names(self) -> tuple:
        return (("d_1", "d_2") + (("k",) if self.ik is not None else ())
                + tuple(f"df_{i}" for i in range(self.n_f))
                + tuple(f"dm_{k}_{c}" for k in range(len(self.manoeuvres)) for c in (1, 2))
                + tuple(self.biases.estimated))

    def factor_rows(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Prior rows delta_f_i / sqrt(Var f) and W_k e_k (always part of the model) and their Jacobian."""
        scale = 1.0 / np.sqrt(self.config.factor_variance) if self.n_f else 0.0
        n_m = self.i_m.stop - self.i_m.start
        J = np.zeros((self.n_f + n_m, self.n))
        J[:self.n_f, self.i_f] = scale * np.eye(self.n_f)
        rows = [scale * p[self.i_f]]
        for k, W in enumerate(self._whiten):
            c = self.i_m.start + 2 * k
            J[self.n_f + 2 * k:self.n_f + 2 * k + 2, c:c + 2] = W
            rows.append(W @ p[c:c + 2])
        return np.concatenate(rows), J

    def k_of(self, p) -> float:
        return float(p[self.ik]) if self.ik is not None else self.k_fixed

    def chain(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Axes z_j (E+1, 3) after each chain event (passes and manoeuvres in time order; row 0 the
        start) and their derivatives G_j = dz_j/dp (E+1, 3, n)."""
        n_rows = len(self.events) + 1
        z = np.empty((n_rows, 3))
        G = np.zeros((n_rows, 3, self.n))
        z[0] = exp_map(self.z_ref, self.B_ref, p[:2])
        G[0, :, :2] = exp_map_jacobian(self.z_ref, self.B_ref, p[:2])
        k = self.k_of(p)
        for j, (is_pass, i) in enumerate(self.events):
            if not is_pass:
                # z_{j+1} = exp_{g(z_j)}(e_i), g the planned pulses; dg = D B_j^T dz
                zm, D = self.manoeuvres[i].transition(z[j])
                Bm = tangent_basis(zm)
                c = self.i_m.start + 2 * i
                z[j + 1] = exp_map(zm, Bm, p[c:c + 2])
                G[j + 1] = D @ tangent_basis(z[j]).T @ G[j]
                G[j + 1, :, c:c + 2] += exp_map_jacobian(zm, Bm, p[c:c + 2])
                continue
            f_i = self.config.factor_mean + (p[self.i_f][i] if self.n_f else 0.0)
            z_p = z[j] if self.torques is None else self._turned(self._pass_head.take([i]), z[j:j + 1], [i])[0]
            # z_{j+1} = exp_{z_p}(k f_i t_i(z_p)), z_p the axis at pass i
            z[j + 1] = apply_kick(self.kicks, i, z_p, k * f_i)[0]
            A, t = kick_jacobian(self.kicks, i, z_p, k * f_i)
            proj = np.eye(3) - np.outer(z_p, z_p)
            G[j + 1] = A @ proj @ G[j]
            if self.ik is not None:
                G[j + 1, :, self.ik] += f_i * t
            if self.n_f:
                G[j + 1, :, self.i_f.start + i] += k * t
        return z, G

    def _turned(self, head, z_start, arcs) -> np.ndarray:
        """Arc-start axes turned by the torques' impulse ``head`` (TD1), |H| of each arc."""
        return self.torques.turned(head, z_start, self.torques.angular_momentum[np.asarray(arcs)],
                                   np.asarray(arcs))

    def evaluate(self, p, keep) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Residuals y - h (M,), weighted Jacobian rows (M, n), usable mask, axes (P+1, 3)."""
        z, G = self.chain(p)
        zm = z[self.segment]
        if self.torques is not None:
            zm = self._turned(self._meas_head, zm, self.arc)
        pred = predict(self.meas, zm, self.biases, p[self.ib])
        res = residuals(self.meas, pred.value)
        # dh/dz (I - z z^T) G: only the tangent part of dz moves the model
        dh = pred.d_dz - np.sum(pred.d_dz * zm, -1, keepdims=True) * zm
        jac = np.einsum("mi,mik->mk", dh, G[self.segment])
        jac[:, self.ib] += pred.d_dbias
        use = keep & pred.usable
        w = np.where(use, 1.0 / self.meas.sigma, 0.0)
        return res, jac * w[:, None], use, z


def _scaled_svd(J) -> tuple[float, np.ndarray, np.ndarray]:
    """Condition number, singular values and weakest right singular vector of J with unit-norm columns.

    From the eigen-decomposition of the small n x n normal matrix Js^T Js (singular values
    are the square roots of its eigenvalues).
    """
    norms = np.linalg.norm(J, axis=0)
    Js = J / np.where(norms > 0.0, norms, 1.0)
    eig, vec = np.linalg.eigh(Js.T @ Js)
    sv = np.sqrt(np.clip(eig[::-1], 0.0, None))
    cond = np.inf if sv[-1] <= sv[0] * 1e-15 or np.any(norms == 0.0) else sv[0] / sv[-1]
    return float(cond), sv, vec[:, 0]


def solve_batch(meas: MeasurementSet, kicks: KickMap | None, biases: BiasLayout, config: BatchConfig, *,
                guess_axis, guess_scale_factor: float = 1.0, prior: BatchPrior | None = None,
                torques: TorqueDrift | None = None, manoeuvres=()) -> BatchResult:
    """Weighted least-squares fit of the arc ``meas`` (see the module notes).

    Parameters
    ----------
    meas : MeasurementSet
    kicks : KickMap or None
        Modelled kicks of the passes inside the arc (None: no pass).
    biases : BiasLayout
        Values of the held biases and initial values of the estimated ones.
    config : BatchConfig
    guess_axis : array_like, shape (3,)
        Starting axis before the first pass (e.g. :func:`two_cone_guess`).
    guess_scale_factor : float
        Starting (or, if not estimated, fixed) k.
    prior : BatchPrior, optional
    torques : TorqueDrift, optional
        Environmental torques along the arcs (``torque_drift.py``); None: the axis is constant
        between passes.
    manoeuvres : sequence of KnownManoeuvre, optional
        Planned reorientations inside the arc (``manoeuvres.py``), each with its two execution-error
        parameters ``dm_k_1``, ``dm_k_2`` (prior N(0, C_k), like the ``df_i``: not in ``prior``).

    Returns
    -------
    BatchResult
    """
    z_ref = np.asarray(prior.spin_axis if prior is not None else guess_axis, dtype=float)
    z_ref = z_ref / np.linalg.norm(z_ref)
    model = _Model(meas, kicks, biases, config, z_ref, guess_scale_factor, torques, manoeuvres)
    n = model.n
    p0 = np.zeros(n)
    g = np.asarray(guess_axis, float)
    p0[:2] = log_map(z_ref, model.B_ref, g / np.linalg.norm(g))
    if model.ik is not None:
        p0[model.ik] = guess_scale_factor
    full = biases.full(())
    p0[model.ib] = [full[name] for name in biases.estimated]
    data_cols = np.setdiff1d(np.arange(n), np.concatenate([np.arange(n)[model.i_f], np.arange(n)[model.i_m]]))
    prior_rows = None
    if prior is not None:
        # prior on (d, k, biases): rows L^T (p - p_0) with L L^T = P_0^-1 (no rows for delta_f, e_k)
        cov0 = np.asarray(prior.covariance, float)
        if cov0.shape != (data_cols.size, data_cols.size):
            raise ValueError(f"prior covariance must be {data_cols.size}x{data_cols.size} for "
                             f"{tuple(np.asarray(model.names())[data_cols])}, got shape {cov0.shape}")
        L = np.linalg.cholesky(np.linalg.inv(cov0))
        rows = np.zeros((data_cols.size, n))
        rows[:, data_cols] = L.T
        centre = np.zeros(n)
        if model.ik is not None:
            centre[model.ik] = prior.scale_factor
        centre[model.ib] = np.asarray(prior.biases, float).reshape(-1) if len(prior.biases) else p0[model.ib]
        prior_rows = (rows, centre)
    keep = np.ones(len(meas), bool)
    res, Jw, use, _ = model.evaluate(p0, keep)
    cond, sv, weak = _scaled_svd(Jw[use][:, data_cols])
    names = tuple(np.asarray(model.names())[data_cols])
    if cond > config.max_condition and prior is None:
        message = (f"the data do not determine all of {names}: condition number {cond:.3g} > "
                   f"{config.max_condition:.3g}; weakest combination "
                   + ", ".join(f"{v:+.3f} {nm}" for v, nm in zip(weak, names)))
        undetermined = np.diag(np.full(n, np.inf))  # no solution attempted: nothing is determined
        return _result(model, p0, UNOBSERVABLE, message, undetermined, cond, sv, weak, res, ~use, 0)

    def fun_jac(p, keep):
        # residuals (y - h)/sigma, -delta_f/sqrt(Var f), prior rows; d/dp of (y - h)/sigma is -(dh/dp)/sigma
        r, Jw, use, _ = model.evaluate(p, keep)
        f_res, f_jac = model.factor_rows(p)
        out, jac = [np.where(use, r / meas.sigma, 0.0), -f_res], [-Jw, -f_jac]
        if prior_rows is not None:
            out.append(prior_rows[0] @ (p - prior_rows[1]))
            jac.append(prior_rows[0])
        return np.concatenate(out), np.vstack(jac)

    p, converged, n_iter = p0, True, 0
    for _ in range(config.max_edits + 1):
        p, ok, it = _levenberg_marquardt(lambda q: fun_jac(q, keep), p, config.max_iterations)
        converged, n_iter = ok, n_iter + it
        res, Jw, use, _ = model.evaluate(p, keep)
        new_keep = keep & ~(use & (np.abs(res) / meas.sigma > config.edit_threshold))
        if (new_keep == keep).all():
            break
        keep = new_keep
    res, Jw, use, _ = model.evaluate(p, keep)
    J_all = np.vstack([Jw[use], model.factor_rows(p)[1]] + ([prior_rows[0]] if prior_rows is not None else []))
    cov = np.linalg.inv(J_all.T @ J_all)
    cond, sv, weak = _scaled_svd(Jw[use][:, data_cols])
    status = OK if converged else NOT_CONVERGED
    message = "" if converged else f"no convergence in {config.max_iterations} iterations"
    return _result(model, p, status, message, 0.5 * (cov + cov.T), cond, sv, weak, res, ~use, n_iter)


def _levenberg_marquardt(fun_jac, p, max_iterations: int) -> tuple[np.ndarray, bool, int]:
    """Minimise |r(p)|^2 by Levenberg-Marquardt steps with Marquardt's diagonal scaling.

    Step: (J^T J + lam diag(J^T J)) dp = -J^T r; accepted if the cost falls (then lam /= 10),
    else lam *= 10.  Converged when |dp_i| <= 1e-10 (1 + |p_i|) or the cost falls by less than
    1e-12 of itself on an accepted step.
    Returns (p, converged, iterations).  A hand-written loop rather than scipy's
    ``least_squares``: n <= ~12 parameters, and the SVD of the (M x n) Jacobian that
    ``least_squares`` does each step cost ~10x the model itself (scripts/bench_filter.py).
    """
    r, J = fun_jac(p)
    cost = r @ r
    lam = 1e-3
    for it in range(1, max_iterations + 1):
        A, g = J.T @ J, J.T @ r
        D = np.diag(np.where(np.diag(A) > 0.0, np.diag(A), 1.0))
        try:
            dp = -np.linalg.solve(A + lam * D, g)
        except np.linalg.LinAlgError:
            lam *= 10.0
            continue
        r_new, J_new = fun_jac(p + dp)
        cost_new = r_new @ r_new
        if cost_new <= cost:
            small = np.all(np.abs(dp) <= 1e-10 * (1.0 + np.abs(p))) or cost - cost_new <= 1e-12 * cost
            p, r, J, cost = p + dp, r_new, J_new, cost_new
            lam = max(lam / 10.0, 1e-12)
            if small:
                return p, True, it
        else:
            lam *= 10.0
            if lam > 1e12:
                return p, True, it
    return p, False, max_iterations


def _result(model: _Model, p, status, message, cov, cond, sv, weak, res, edited, nfev) -> BatchResult:
    z, G = model.chain(p)
    n = model.n
    rows, m_rows = model.pass_row, model.manoeuvre_row
    if not np.isfinite(cov).all():  # unobservable: infinite variances, no correlation
        return BatchResult(status, message, model.names(), z[0], z[rows], model.k_of(p),
                           model.biases.full(p[model.ib]), cov, np.repeat(cov[None], model.n_passes, axis=0),
                           np.eye(n), cond, sv, weak, res, edited,
                           float(np.sum(np.where(~edited, res / model.meas.sigma, 0.0) ** 2)), int(nfev),
                           z[m_rows], np.repeat(cov[None], m_rows.size, axis=0))

    def at(row):
        # covariance at chain row j: C_j = T_j C T_j^T, T_j = [B_j^T G_j ; identity on k and biases]
        T = np.eye(n)
        T[:2] = tangent_basis(z[row]).T @ G[row]
        return T @ cov @ T.T

    cov0 = at(0)
    after = np.array([at(j) for j in rows]).reshape(-1, n, n)
    after_m = np.array([at(j) for j in m_rows]).reshape(-1, n, n)
    sig = np.sqrt(np.abs(np.diag(cov0)))
    corr = cov0 / np.outer(sig, sig)
    w = np.where(~edited, res / model.meas.sigma, 0.0)
    return BatchResult(status, message, model.names(), z[0], z[rows], model.k_of(p), model.biases.full(p[model.ib]),
                       cov0, after, corr, cond, sv, weak, res, edited, float(w @ w), int(nfev), z[m_rows], after_m)


def cone_intersections(s, cos_theta, n, cos_eta) -> np.ndarray:
    """Unit vectors z with z . s = cos_theta and z . n = cos_eta (0, 1 or 2 rows; shape (k, 3)).

    z = alpha s + beta n +- gamma (s x n)/|s x n|, with alpha, beta from the two dot
    products and gamma^2 = 1 - |alpha s + beta n|^2 (no solution when negative).
    """
    c = float(s @ n)
    det = 1.0 - c * c
    if det <= 1e-15:
        return np.empty((0, 3))
    alpha = (cos_theta - c * cos_eta) / det
    beta = (cos_eta - c * cos_theta) / det
    base = alpha * s + beta * n
    g2 = 1.0 - base @ base
    if g2 < 0.0:
        return np.empty((0, 3))
    cross = np.cross(s, n) / np.sqrt(det)
    return np.stack([base + np.sqrt(g2) * cross, base - np.sqrt(g2) * cross])


def two_cone_guess(meas: MeasurementSet, biases: BiasLayout, *, first_pass_time: float = np.inf) -> np.ndarray:
    """Deterministic starting axis from one Sun aspect and one chord width (spherical Earth).

    The Sun cone (half-angle theta about s) meets the nadir cone (half-angle eta about the
    nadir, eta from the chord by ``nadir_from_chord``, two roots) in up to four axes; the one
    with the smallest cost over the measurements before ``first_pass_time`` is returned (the
    dihedral angles tell the mirror images apart).

    Raises
    ------
    ValueError
        If the arc before the first pass has no Sun aspect and chord width, or no candidate exists.
    """
    first = meas.times < first_pass_time
    sun_rows = np.flatnonzero(first & (meas.kind == SUN_ASPECT))
    chord_rows = np.flatnonzero(first & (meas.kind == CHORD))
    if sun_rows.size == 0 or chord_rows.size == 0:
        raise ValueError("two_cone_guess needs Sun aspect and chord width measurements before the first pass; "
                         f"got {sun_rows.size} and {chord_rows.size}")
    full = biases.full(())
    j = chord_rows[chord_rows.size // 2]
    i = sun_rows[np.argmin(np.abs(meas.times[sun_rows] - meas.times[j]))]
    cfg = meas.earth_sensors[int(meas.sensor[j])]
    gamma = cfg.mounting_angle + full[f"{cfg.name}.mounting"]
    chord = meas.value[j] + 2.0 * full[f"{cfg.name}.trigger"]
    dist = np.linalg.norm(meas.r_sat[j])
    rho = np.arcsin(cfg.ellipsoid.equatorial / dist)
    nadir = -meas.r_sat[j] / dist
    theta = meas.value[i] - full["sun"]
    cands = [z for eta in nadir_from_chord(chord, gamma, rho)
             for z in cone_intersections(meas.sun[i], np.cos(theta), nadir, np.cos(eta))]
    if not cands:
        raise ValueError(f"the Sun cone (theta = {np.degrees(theta):.3f} deg) and the nadir cones of the chord at "
                         f"t = {meas.times[j]:.1f} s do not intersect")
    arc = meas.subset(first)
    costs = []
    for z in cands:
        pred = predict(arc, np.tile(z, (len(arc), 1)), biases)
        r = np.where(pred.usable, residuals(arc, pred.value) / arc.sigma, 1e3)
        costs.append(float(r @ r))
    return np.asarray(cands[int(np.argmin(costs))])
