"""Unscented Kalman filter of the spin axis on filterpy's ``UnscentedKalmanFilter``.

Sigma points (``MerweScaledSigmaPoints``, alpha/beta/kappa of ``FilterConfig``) are drawn in
the tangent chart of the current reference.  Time update at a pass: each sigma point is
mapped to the sphere, kicked with its own k (``kick_map.apply_kick``) and read back in the
chart of the kicked mean (``fx``); filterpy's ``predict`` forms the prior and regenerates the
sigma points from it, and the engine re-centres.  Between passes the engine changes x and P
directly (random walk, re-centering), so the sigma points are regenerated before each
measurement update.  Measurement update: filterpy's ``update`` with h(x) per sigma point.

The analytic F of the pass (``kick_map``) is returned to the engine only for the smoother;
the prior itself is the unscented transform, and Q is reported as P_prior - F P F^T so that
the smoother sees the UKF's own prior covariance.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from .config import FilterConfig, InitialEstimate
from .engine import FilterProblem, State, run_filter
from .kick_map import apply_kick
from .result import FilterResult
from ..models.tangent_plane import exp_map, log_map


def _unused_fx(x, dt):
    return x


class UKFBackend:
    """Adapter between the engine's :class:`State` and a filterpy ``UnscentedKalmanFilter``."""

    name = "ukf"

    def __init__(self, config: FilterConfig):
        n = config.dim
        points = MerweScaledSigmaPoints(n, alpha=config.ukf_alpha, beta=config.ukf_beta, kappa=config.ukf_kappa)
        self.kf = UnscentedKalmanFilter(dim_x=n, dim_z=1, dt=1.0, hx=None, fx=_unused_fx, points=points)

    def predict_kick(self, st: State, kicks, index: int) -> tuple[np.ndarray, np.ndarray]:
        z_new, B_new, F, Q = st.kick_transition(kicks, index)
        mean_f, _ = st.config.factor_mean_variance
        z_ref, B_ref = st.z, st.B

        def fx(x, dt):
            z = exp_map(z_ref, B_ref, x[:2])
            z_plus = apply_kick(kicks, index, z, st.k_of(x) * mean_f)[0]
            out = x.copy()
            out[:2] = log_map(z_new, B_new, z_plus)
            return out

        kf = self.kf
        kf.x, kf.P, kf.Q = st.x.copy(), st.P.copy(), Q
        P_before = st.P.copy()
        kf.predict(fx=fx)
        st.z, st.B = z_new, B_new
        st.x, st.P = kf.x.copy(), 0.5 * (kf.P + kf.P.T)
        J = st.recenter()
        F_eff = J @ F
        return F_eff, st.P - F_eff @ P_before @ F_eff.T

    def update(self, st: State, theta: float, sun: np.ndarray, r_var: float) -> tuple[float, float]:
        kf = self.kf
        kf.x, kf.P = st.x.copy(), st.P.copy()
        kf.sigmas_f = kf.points_fn.sigma_points(kf.x, kf.P)
        kf.update(np.array([theta]), R=np.array([[r_var]]), hx=st.h, sun=sun)
        st.x, st.P = np.asarray(kf.x, dtype=float).copy(), 0.5 * (kf.P + kf.P.T)
        return float(np.asarray(kf.y).reshape(-1)[0]), float(np.asarray(kf.S).reshape(-1)[0])


def run_ukf(problem: FilterProblem, config: FilterConfig, initial: InitialEstimate) -> FilterResult:
    """Unscented Kalman filter over all measurements and passes of ``problem``.

    Same inputs and output record as :func:`gtoattitude.estimation.ekf.run_ekf`
    (``method == "ukf"``).
    """
    return run_filter(problem, config, initial, UKFBackend(config))
