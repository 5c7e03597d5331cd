"""Rauch-Tung-Striebel smoothing of a filter run on the tangent-plane charts.

filterpy's ``rts_smoother(Xs, Ps, Fs, Qs)`` assumes one vector space for all states; here
each node has its own chart (re-centred on its estimate).  The backward pass therefore calls
it once per step on a pair of nodes, in *deviation* coordinates of that step:

* node k (posterior): deviation 0, covariance P_k, chart of the filtered axis z_k;
* node k+1: the smoothed state, moved into the chart of the *prior* at k+1
  (``tangent_plane.chart_change``), minus the prior mean (which is 0 in that chart for the
  axis, and k_k, b_k for the scalars), with its covariance moved by the chart Jacobian;
* F_k, Q_k of the filter's record (P_prior = F P F^T + Q).

filterpy returns the smoothed deviation of node k in its posterior chart; it is mapped to the
sphere and the covariance re-centred on the smoothed axis.  This is the linear RTS smoother
with the filter's transition Jacobians; for the UKF it uses the UKF's own priors (Q is
stored as P_prior - F P F^T).  Smoothing the nodes just before and after a pass gives the
post-pass reconstruction of the kick.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import rts_smoother

from .result import FilterResult, StateHistory
from ..models.tangent_plane import chart_change, recenter, tangent_basis


def smooth(result: FilterResult) -> StateHistory:
    """Smoothed estimates at every node of a filter run.

    Parameters
    ----------
    result : FilterResult
        A run of ``run_ekf`` or ``run_ukf``; if it stopped early (status != 0) only the nodes
        it processed carry information and the frozen tail stays as filtered.

    Returns
    -------
    StateHistory
        Smoothed axis, covariance (axis block in the East/North basis of the smoothed axis),
        k and b at the nodes of ``result``.
    """
    post, prior = result.posterior, result.prior
    n_nodes, n = post.covariance.shape[:2]
    scalars = slice(2, n)
    rest_post = _scalars(post, result.state_names)
    rest_prior = _scalars(prior, result.state_names)
    axis = post.spin_axis.copy()
    cov = post.covariance.copy()
    rest = rest_post.copy()
    for k in range(n_nodes - 2, -1, -1):
        z_prior = prior.spin_axis[k + 1]
        d_prior, jac = chart_change(axis[k + 1], tangent_basis(axis[k + 1]), np.zeros(2), z_prior,
                                    tangent_basis(z_prior))
        J = np.eye(n)
        J[:2, :2] = jac
        x_next = np.concatenate([d_prior, rest[k + 1] - rest_prior[k + 1]])
        Xs = np.stack([np.zeros(n), x_next])
        Ps = np.stack([post.covariance[k], J @ cov[k + 1] @ J.T])
        Fs = np.stack([result.transition[k + 1], np.eye(n)])
        Qs = np.stack([result.process_noise[k + 1], np.zeros((n, n))])
        xs, ps, _, _ = rts_smoother(Xs, Ps, Fs, Qs)
        z_k = post.spin_axis[k]
        axis[k], _, jac_k = recenter(z_k, tangent_basis(z_k), xs[0, :2])
        Jk = np.eye(n)
        Jk[:2, :2] = jac_k
        cov[k] = Jk @ (0.5 * (ps[0] + ps[0].T)) @ Jk.T
        rest[k] = rest_post[k] + xs[0, scalars]
    k_s = rest[:, result.state_names.index("k") - 2] if "k" in result.state_names else post.scale_factor
    b_s = rest[:, result.state_names.index("b") - 2] if "b" in result.state_names else post.bias
    n_extra = post.extra_bias.shape[1]
    extra = rest[:, rest.shape[1] - n_extra:] if n_extra else post.extra_bias
    return StateHistory(post.time, post.kind, post.index, axis, cov, k_s, b_s, extra)


def _scalars(history: StateHistory, names: tuple) -> np.ndarray:
    """Columns k, b and the extra biases present in ``names``, in state order, shape (K, n - 2)."""
    cols = [history.scale_factor[:, None]] if "k" in names else []
    if "b" in names:
        cols.append(history.bias[:, None])
    cols.append(history.extra_bias)
    return np.concatenate(cols, axis=-1)
