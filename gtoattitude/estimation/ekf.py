"""Extended Kalman filter of the spin axis on filterpy's ``ExtendedKalmanFilter``.

The filterpy object holds x and P of the current chart; the engine (``engine.py``) moves the
chart.  Time update at a pass: x = 0 stays 0 in the new chart (whose reference is the kicked
mean axis), P = F P F^T + Q with the analytic F of ``kick_map.kick_jacobian``.  Measurement
update: the Joseph form of filterpy's ``update`` for one scalar row (:func:`joseph_update`,
the same operations without filterpy's per-call overhead; filterpy's ``update`` is kept as its
reference, ``EKFBackend(dim, reference=True)``) with h(x) = arccos(z(d) . s) + b and its
analytic Jacobian (``engine.State.H``), the innovation formed by plain subtraction (theta in
[0, pi] does not wrap).
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from .config import FilterConfig, InitialEstimate
from .engine import FilterProblem, State, run_filter
from .measurements import MeasurementSet
from .result import FilterResult


class EKFBackend:
    """Adapter between the engine's :class:`State` and a filterpy ``ExtendedKalmanFilter``.

    ``reference=True`` runs the measurement updates through filterpy's ``update`` instead of
    :func:`joseph_update` (for the tests and the benchmark; the results agree to rounding).
    """

    name = "ekf"

    def __init__(self, dim: int, reference: bool = False):
        self.kf = ExtendedKalmanFilter(dim_x=dim, dim_z=1)
        self.reference = reference

    def predict_kick(self, st: State, kicks, index: int) -> tuple[np.ndarray, np.ndarray]:
        z_new, B_new, F, Q = st.kick_transition(kicks, index)
        kf = self.kf
        kf.x, kf.P, kf.F, kf.Q = st.x.copy(), st.P.copy(), F, Q
        # x = F x (x[:2] = 0 stays 0 relative to the kicked reference), P = F P F^T + Q
        kf.predict()
        st.z, st.B = z_new, B_new
        st.x, st.P = st.x.copy(), 0.5 * (kf.P + kf.P.T)
        return F, Q

    def update(self, st: State, theta: float, sun, r_var: float) -> tuple[float, float]:
        if self.reference:
            return self._update_filterpy(st, theta, sun, r_var)
        if isinstance(st.meas, MeasurementSet):
            x_i, H_i, h_i = _iterate(st, theta, sun, r_var)
            # model linearised at x_i: h(x) ~ h(x_i) + H_i (x - x_i), innovation at the prior x_0
            y = theta - (h_i + float(H_i @ (st.x - x_i)))
        else:
            H_i, y = st.H(st.x, sun)[0], theta - st.h(st.x, sun)[0]
        st.x, P, S = joseph_update(st.x, st.P, H_i, y, r_var)
        st.P = 0.5 * (P + P.T)
        return y, S

    def _update_filterpy(self, st: State, theta: float, sun, r_var: float) -> tuple[float, float]:
        """The same update through filterpy's ``ExtendedKalmanFilter.update`` (the reference of
        :func:`joseph_update`, kept for the tests and ``scripts/bench_filter.py``)."""
        kf = self.kf
        kf.x, kf.P = st.x.copy(), st.P.copy()
        if isinstance(st.meas, MeasurementSet):
            x_i, H_i, h_i = _iterate(st, theta, sun, r_var)
            H_i, h_i = H_i[None, :], np.array([h_i])
            # filterpy's update with the model linearised at x_i: h(x) ~ h(x_i) + H_i (x - x_i)
            # (kf.y is then the linearised innovation y - h(x_i) - H_i (x_0 - x_i), S = H_i P H_i^T + R)
            kf.update(np.array([theta]), lambda x: H_i, lambda x: h_i + H_i @ (x - x_i), R=np.array([[r_var]]))
        else:
            kf.update(np.array([theta]), st.H, st.h, R=np.array([[r_var]]), args=(sun,), hx_args=(sun,))
        st.x, st.P = np.asarray(kf.x, dtype=float).reshape(-1), 0.5 * (kf.P + kf.P.T)
        return float(np.asarray(kf.y).reshape(-1)[0]), float(np.asarray(kf.S).reshape(-1)[0])


def joseph_update(x: np.ndarray, P: np.ndarray, H: np.ndarray, y: float, r_var: float):
    """Kalman update with one scalar measurement, Joseph form: (x + K y, A P A^T + r K K^T, S).

    H is the measurement row (n,), y the innovation, r_var its noise variance; S = H P H^T + r,
    K = P H^T / S, A = I - K H.  The operations are filterpy's ``ExtendedKalmanFilter.update``
    (Joseph form, Bucy & Joseph 1968) in the same order, on 1-D arrays without filterpy's
    per-call allocations and 1x1 inverse; ``tests/estimation/test_ekf_update.py`` checks both
    agree to rounding.
    """
    PHT = P @ H
    S = float(H @ PHT) + r_var
    K = PHT * (1.0 / S)
    A = np.eye(x.size) - K[:, None] * H  # outer products by broadcasting (np.outer's checks cost more)
    return x + K * y, (A @ P) @ A.T + (K * r_var)[:, None] * K, S


_IEKF_ITERATIONS = 4
_IEKF_TOL = 1e-9
"""Iterated-EKF (Gauss-Newton on one measurement) steps and the step size (rad) that ends them."""
_H2_MAX = 1e4
"""Bound on |d^2 h / d x^2| of the mixed measurements: 9.5e3 for a 2-deg chord (the default
minimum; gamma = 80 deg, rho = 9 deg, central differences of ``spherical_chord_width``), 76 for a
10-deg chord; the aspect and dihedral angles bend far less."""
_IEKF_NEGLIGIBLE = 1e-3
"""An update whose linearisation error |h''| dx^2 / 2 is below this fraction of the measurement
sigma is left at one linearisation (the plain EKF update)."""


def _iterate(st: State, y: float, arg, r_var: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Iterated EKF linearisation point (Bell & Cathey 1993): x_{i+1} = x_0 + K_i (y - h(x_i) - H_i (x_0 - x_i)).

    Returns x_i with the row H(x_i) (n,) and h(x_i) there.  Used for mixed measurements: the chord
    width and dihedral angle bend on the scale of a 0.5-deg prior, so a single linearisation at
    the prior biases the first updates (and the smoother with them) by up to ~3 sigma (measured
    on marecs-a-ses, docs/design/filter.md).
    """
    x0, P = st.x, st.P
    x = x0
    for _ in range(_IEKF_ITERATIONS):
        h, H = st.h_and_H(x, arg)
        PH = P @ H
        S = float(H @ PH) + r_var  # H P H^T (P symmetric: H @ P equals (P @ H)^T)
        K = PH / S
        if x is x0:  # H (x0 - x) = 0
            x_new = x0 + K * (y - h)
            if 0.5 * _H2_MAX * np.abs(x_new - x0).max() ** 2 < _IEKF_NEGLIGIBLE * math.sqrt(r_var):
                return x0, H, h  # small step: the plain EKF update is exact enough
        else:
            x_new = x0 + K * (y - h - float(H @ (x0 - x)))
        done = np.abs(x_new - x).max() < _IEKF_TOL
        x = x_new
        if done:
            break
    h, H = st.h_and_H(x, arg)
    return x, H, h


def run_ekf(problem: FilterProblem, config: FilterConfig, initial: InitialEstimate) -> FilterResult:
    """Extended Kalman filter over all measurements and passes of ``problem``.

    Parameters
    ----------
    problem : FilterProblem
    config : FilterConfig
    initial : InitialEstimate
        Its covariance must match ``config.state_names``.

    Returns
    -------
    FilterResult
        ``method == "ekf"``; see ``result.py`` for the fields and status codes.
    """
    return run_filter(problem, config, initial, EKFBackend(config.dim))
