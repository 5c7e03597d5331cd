"""Frozen records returned by the filters and the smoother (arrays only, no filter objects).

Filter status codes (``STATUS``).  A run that is not ``OK`` stopped at the step that failed:
every later node holds the last good estimate, every later measurement is flagged
``NOT_PROCESSED``, and no NaN is written.

====  =====================  ==========================================================
code  name                   meaning
====  =====================  ==========================================================
0     ok                     all events processed
1     covariance_not_pd      the covariance became non-finite or not positive definite
2     innovation_divergence  ``divergence_count`` consecutive measurements were gated out
====  =====================  ==========================================================

Measurement flags (``MEASUREMENT_FLAGS``): 0 accepted, 1 rejected by the chi^2 gate,
2 not processed (the run had stopped).

Node kinds (``NODE_KINDS``): 0 initial estimate, 1 measurement, 2 perigee pass, 3 manoeuvre
(a planned reorientation's start, ``manoeuvres.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OK = 0
COVARIANCE_NOT_PD = 1
INNOVATION_DIVERGENCE = 2
STATUS = {OK: "ok", COVARIANCE_NOT_PD: "covariance_not_pd", INNOVATION_DIVERGENCE: "innovation_divergence"}

ACCEPTED = 0
GATED = 1
NOT_PROCESSED = 2
MEASUREMENT_FLAGS = {ACCEPTED: "accepted", GATED: "gated", NOT_PROCESSED: "not_processed"}

INITIAL = 0
MEASUREMENT = 1
PERIGEE = 2
MANOEUVRE = 3
NODE_KINDS = {INITIAL: "initial", MEASUREMENT: "measurement", PERIGEE: "perigee", MANOEUVRE: "manoeuvre"}


def _frozen_arrays(record, names):
    for name in names:
        value = np.array(getattr(record, name))
        value.setflags(write=False)
        object.__setattr__(record, name, value)


@dataclass(frozen=True, slots=True)
class StateHistory:
    """Estimates at K nodes (time-ordered events).

    Attributes
    ----------
    time : ndarray, shape (K,), s from the scenario epoch
    kind : ndarray of int8, shape (K,)
        ``NODE_KINDS`` code of each node.
    index : ndarray of int, shape (K,)
        Index into the measurements (kind 1), the passes (kind 2) or the manoeuvres (kind 3); -1 for
        the initial node.
    spin_axis : ndarray, shape (K, 3)
        Estimated unit axis.
    covariance : ndarray, shape (K, n, n)
        State covariance; its axis block is in ``tangent_basis(spin_axis)`` (East, North).
    scale_factor : ndarray, shape (K,)
        Estimated (or fixed) k.
    bias : ndarray, shape (K,), rad
        Estimated (or fixed) b.
    extra_bias : ndarray, shape (K, E), rad, optional
        Estimated Earth-sensor biases (``FilterConfig.extra_biases`` order); (K, 0) when none.
    """

    time: np.ndarray
    kind: np.ndarray
    index: np.ndarray
    spin_axis: np.ndarray
    covariance: np.ndarray
    scale_factor: np.ndarray
    bias: np.ndarray
    extra_bias: np.ndarray | None = None

    def __post_init__(self):
        if self.extra_bias is None:
            object.__setattr__(self, "extra_bias", np.zeros((np.shape(self.time)[0], 0)))
        _frozen_arrays(self, StateHistory.__slots__)
        k = self.time.shape[0]
        if self.spin_axis.shape != (k, 3) or self.covariance.shape[:1] != (k,):
            raise ValueError(f"StateHistory arrays must have K = {k} rows, got spin_axis {self.spin_axis.shape}, "
                             f"covariance {self.covariance.shape}")

    @property
    def sigma(self) -> np.ndarray:
        """1-sigma of each state component, shape (K, n)."""
        return np.sqrt(np.einsum("kii->ki", self.covariance))


@dataclass(frozen=True, slots=True)
class FilterResult:
    """Output of one EKF or UKF run.

    Attributes
    ----------
    method : {"ekf", "ukf"}
    state_names : tuple of str
    posterior, prior : StateHistory
        Estimates after and before each node's measurement update (equal at perigee nodes,
        gated measurements and the initial node).
    transition, process_noise : ndarray, shape (K, n, n)
        F and Q from node k-1's posterior chart to node k's prior chart
        (P_prior[k] = F P_post[k-1] F^T + Q); identity and zero at node 0.
    residual : ndarray, shape (M,), rad
        Innovation theta_meas - h(x_prior) of every measurement (0 where not processed).
    innovation_variance : ndarray, shape (M,), rad^2
        S = H P H^T + R (1 where not processed).
    nis : ndarray, shape (M,)
        Normalised innovation squared residual^2 / S.
    posterior_residual : ndarray, shape (M,), rad
        theta_meas - h(x_post).
    flag : ndarray of int8, shape (M,)
        ``MEASUREMENT_FLAGS`` code.
    gate : float
        NIS threshold of the chi^2 gate.
    status : int
        ``STATUS`` code.
    message : str
        Empty when ``status == OK``; otherwise what failed, where.
    """

    method: str
    state_names: tuple
    posterior: StateHistory
    prior: StateHistory
    transition: np.ndarray
    process_noise: np.ndarray
    residual: np.ndarray
    innovation_variance: np.ndarray
    nis: np.ndarray
    posterior_residual: np.ndarray
    flag: np.ndarray
    gate: float
    status: int
    message: str

    def __post_init__(self):
        _frozen_arrays(self, ("transition", "process_noise", "residual", "innovation_variance", "nis",
                              "posterior_residual", "flag"))

    @property
    def n_gated(self) -> int:
        """Number of measurements rejected by the gate."""
        return int((self.flag == GATED).sum())

    @property
    def ok(self) -> bool:
        """True when the run finished without divergence."""
        return self.status == OK
