"""Filter consistency: NEES and NIS against chi^2 bounds (Bar-Shalom, Li & Kirubarajan, sec. 5.4).

For R Monte Carlo runs of a consistent filter,

* NEES_k = e_k^T P_k^-1 e_k with e_k = truth - estimate (axis part in the tangent basis of
  the estimate) is chi^2(n); the average over runs, ANEES_k, times R is chi^2(R n);
* NIS_j = y_j^2 / S_j of each accepted measurement is chi^2(1); ANIS_j times R is chi^2(R).

The two-sided interval of probability p for an average of R chi^2(d) variables is
[chi2.ppf((1-p)/2, R d) / R, chi2.ppf((1+p)/2, R d) / R] (:func:`chi2_interval`).  The same
interval is used for the time-average of ANEES (a looser test than treating the correlated
steps as independent, which would shrink the interval by sqrt(K)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from .._validation import in_range
from .result import StateHistory
from .truth import axis_error

THREE_SIGMA_PROBABILITY = 0.9973002039367398  # P(|x| <= 3 sigma) of a normal variable, erf(3 / sqrt 2)


def estimation_error(history: StateHistory, state_names, truth_axis, truth_k=1.0, truth_b=0.0) -> np.ndarray:
    """Truth minus estimate per node, shape (K, n): tangent axis error, then k, b errors."""
    cols = [axis_error(history.spin_axis, truth_axis)]
    if "k" in state_names:
        cols.append((np.broadcast_to(truth_k, history.scale_factor.shape) - history.scale_factor)[:, None])
    if "b" in state_names:
        cols.append((np.broadcast_to(truth_b, history.bias.shape) - history.bias)[:, None])
    return np.concatenate(cols, axis=-1)


def nees(history: StateHistory, state_names, truth_axis, truth_k=1.0, truth_b=0.0) -> np.ndarray:
    """Normalised estimation error squared e^T P^-1 e per node, shape (K,).

    Over (axis, k, b): with Earth-sensor mounting biases among the states, P is their marginal
    block (the leading rows and columns), so the NEES is chi^2 of that many degrees of freedom.
    """
    e = estimation_error(history, state_names, truth_axis, truth_k, truth_b)
    n = e.shape[-1]
    P = history.covariance[..., :n, :n]
    return np.einsum("ki,ki->k", e, np.linalg.solve(P, e[..., None])[..., 0])


def chi2_interval(dof: int, n_runs: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided interval of probability ``probability`` for the mean of ``n_runs`` chi^2(dof) values."""
    in_range("probability", probability, 0.0, 1.0, low_inclusive=False, high_inclusive=False)
    if n_runs < 1 or dof < 1:
        raise ValueError(f"dof and n_runs must be >= 1, got {dof!r}, {n_runs!r}")
    total = dof * n_runs
    return (float(chi2.ppf(0.5 * (1.0 - probability), total)) / n_runs,
            float(chi2.ppf(0.5 * (1.0 + probability), total)) / n_runs)


@dataclass(frozen=True, slots=True)
class ConsistencySummary:
    """Monte Carlo consistency of one filter configuration.

    Attributes
    ----------
    n_runs : int
    dim : int
        State dimension n.
    anees : ndarray, shape (K,)
        NEES averaged over runs at each node.
    anees_mean : float
        Time average of ``anees``.
    anees_interval : tuple of float
        95 % interval for an average over ``n_runs`` chi^2(n) values.
    anees_fraction_inside : float
        Fraction of nodes whose ANEES lies inside the interval.
    anis_mean : float
        NIS averaged over all accepted measurements of all runs.
    anis_interval : tuple of float
        95 % interval for the mean of that many independent chi^2(1) values (the innovations
        of a consistent filter are white).
    within_3sigma : float
        Fraction of (run, node) whose 2-D axis error lies inside its "3-sigma" ellipse:
        e^T P_axis^-1 e <= chi2.ppf(0.9973, 2) = 11.83 (the probability of |x| <= 3 sigma in 1-D).
    within_3sigma_components : float
        Fraction of (run, node, East/North component) with |error| <= 3 sigma.  Where one
        direction is unobservable (along the cone) the error there hardly changes along the
        arc, so this fraction is decided by a handful of initial draws (docs/design/filter.md).
    scale_factor_within_3sigma : float
        Fraction of runs whose final k is within 3 sigma of the truth (nan-free: 1.0 if k is
        not estimated).
    rms_axis_error : float, rad
        RMS of the total axis error over runs and nodes.
    n_diverged : int
        Runs with status != 0.
    """

    n_runs: int
    dim: int
    anees: np.ndarray
    anees_mean: float
    anees_interval: tuple
    anees_fraction_inside: float
    anis_mean: float
    anis_interval: tuple
    within_3sigma: float
    within_3sigma_components: float
    scale_factor_within_3sigma: float
    rms_axis_error: float
    n_diverged: int

    @property
    def consistent(self) -> bool:
        """Time-averaged ANEES inside its 95 % interval and >= 99 % of axis errors within 3 sigma."""
        lo, hi = self.anees_interval
        return lo <= self.anees_mean <= hi and self.within_3sigma >= 0.99


def nodes_at(history: StateHistory, times) -> np.ndarray:
    """Index of the node whose estimate is in force at each of ``times`` (s): the last node at or
    before it (node 0 for times before the first), shape (T,)."""
    return np.maximum(np.searchsorted(history.time, np.asarray(times, float), side="right") - 1, 0)


def take_nodes(history: StateHistory, index) -> StateHistory:
    """The nodes ``index`` (T,) of ``history`` (repeats allowed), in that order."""
    index = np.asarray(index, dtype=int)
    return StateHistory(*(getattr(history, name)[index] for name in StateHistory.__slots__))


def summarize(histories, results, state_names, truths) -> ConsistencySummary:
    """Consistency statistics of R runs.

    Parameters
    ----------
    histories : sequence of StateHistory, length R
        Estimates to score (filter posteriors or smoothed), all with the same nodes.
    results : sequence of FilterResult, length R
        The runs (for NIS, flags and status).
    state_names : tuple of str
    truths : sequence of (truth_axis (K, 3), truth_k, truth_b), length R
    """
    n_runs = len(histories)
    errors = [estimation_error(h, state_names, *t) for h, t in zip(histories, truths)]
    all_nees = np.stack([nees(h, state_names, *t) for h, t in zip(histories, truths)])
    anees = all_nees.mean(axis=0)
    dim = errors[0].shape[-1]  # (axis, k, b) scored; Earth-sensor biases marginalised (see nees)
    interval = chi2_interval(dim, n_runs)
    sig = np.stack([h.sigma for h in histories])
    err = np.stack(errors)
    within_components = float(np.mean(np.abs(err[..., :2]) <= 3.0 * sig[..., :2]))
    cov2 = np.stack([h.covariance[:, :2, :2] for h in histories])
    axis_nees = np.einsum("rki,rki->rk", err[..., :2], np.linalg.solve(cov2, err[..., :2, None])[..., 0])
    within = float(np.mean(axis_nees <= chi2.ppf(THREE_SIGMA_PROBABILITY, 2)))
    if "k" in state_names:
        ik = state_names.index("k")
        within_k = float(np.mean(np.abs(err[:, -1, ik]) <= 3.0 * sig[:, -1, ik]))
    else:
        within_k = 1.0
    nis_values = np.concatenate([r.nis[r.flag == 0] for r in results])
    return ConsistencySummary(
        n_runs=n_runs, dim=dim, anees=anees, anees_mean=float(anees.mean()), anees_interval=interval,
        anees_fraction_inside=float(np.mean((anees >= interval[0]) & (anees <= interval[1]))),
        anis_mean=float(nis_values.mean()) if nis_values.size else 0.0,
        anis_interval=chi2_interval(1, max(nis_values.size, 1)),
        within_3sigma=within, within_3sigma_components=within_components, scale_factor_within_3sigma=within_k,
        rms_axis_error=float(np.sqrt(np.mean(np.sum(err[..., :2] ** 2, axis=-1)))),
        n_diverged=int(sum(r.status != 0 for r in results)))
