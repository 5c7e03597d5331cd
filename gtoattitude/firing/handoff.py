"""Estimate -> plan handoff: the initial attitude distribution from an attitude-determination result.

A filter file (``store/filter_file.py``, written by ``gtoattitude filter``) holds, at every
node, the estimated axis, the covariance of the state (d_1, d_2[, k][, b]) whose axis block is
in the East/North tangent basis at that estimate (``models.tangent_plane``), and the FMF
scale factor k.  :func:`estimate_from_filter_file` reads the last node of one method into an
:class:`AttitudeEstimate`, which becomes

* the nominal initial axis of the plan and an ``initial_attitude`` dispersion of kind
  ``"covariance"`` with the 2 x 2 axis block (sampling reproduces it: tests check 3 % at
  10^5 samples);
* a ``density_multiplier`` dispersion of mean k and standard deviation sigma_k in place of the
  scenario's, log-normal with those two moments (median k / sqrt(1 + c^2), sigma_ln =
  sqrt(ln(1 + c^2)), c = sigma_k / k) so that it stays positive: the kick is linear in the
  density, so the filter's scale factor of the modelled kick is a density multiplier (the other dispersed inputs are kept, which counts their share twice:
  conservative);
* the number of perigee passes already made, from the node's epoch (the plan restarts there).

A batch file (``store/batch_file.py``, ``gtoattitude batch -o``) is read the same way
(:func:`estimate_from_batch_file`; :func:`estimate_from_filter_file` hands batch files to it):
its nodes are the axis before the first pass and after each pass, each with its covariance in
its stored tangent basis, and the fitted k with its sigma.  The batch axis is constant between
passes, so the node after pass i holds from that pass on; it is dated ``PASS_MARGIN`` after the
pass (so that the plan counts the pass as made) and the one before the first pass
``PASS_MARGIN`` before it (after the last measurement when the arc has no pass).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..store.batch_file import read_batch_file
from ..store.filter_file import read_filter_file
from ..montecarlo.dispersions import AttitudeError, DispersionSpec, LogNormal


@dataclass(frozen=True, slots=True)
class AttitudeEstimate:
    """An attitude-determination result at one epoch.

    Parameters
    ----------
    epoch : numpy.datetime64, UTC
    spin_axis : ndarray (3,), EME2000
    covariance : ndarray (2, 2), rad^2
        Axis error covariance in the East/North basis at ``spin_axis``.
    scale_factor : float or None
        FMF scale factor estimate (None when the filter did not estimate it).
    scale_factor_sigma : float or None
    source : str
        File and method.
    """

    epoch: np.datetime64
    spin_axis: np.ndarray
    covariance: np.ndarray
    scale_factor: float | None
    scale_factor_sigma: float | None
    source: str

    def attitude_error(self) -> AttitudeError:
        """The ``initial_attitude`` dispersion of this estimate."""
        return AttitudeError("covariance", covariance=self.covariance)

    def apply_to(self, spec: DispersionSpec) -> DispersionSpec:
        """``spec`` with this estimate's attitude error and, if estimated, scale factor as density multiplier."""
        scalars = spec.scalars
        if self.scale_factor is not None:
            if self.scale_factor <= 0.0:
                raise ValueError(f"the FMF scale factor estimate must be > 0 to act as a density multiplier, "
                                 f"got {self.scale_factor!r} ({self.source})")
            c2 = (self.scale_factor_sigma / self.scale_factor) ** 2
            k = LogNormal(median=self.scale_factor / np.sqrt(1.0 + c2), sigma_ln=float(np.sqrt(np.log1p(c2))))
            scalars = tuple((n, k if n == "density_multiplier" else d) for n, d in scalars)
            if "density_multiplier" not in dict(scalars):
                scalars = (("density_multiplier", k),) + scalars
        return dataclasses.replace(spec, scalars=scalars, attitude=self.attitude_error())


PASS_MARGIN = np.timedelta64(60, "s")
"""How far from a pass the batch file's nodes are dated (a perigee pass lasts minutes; apogee is hours away)."""


def estimate_from_filter_file(path, method: str | None = None, *, before=None, scenario_epoch=None) -> AttitudeEstimate:
    """The last posterior node of ``method`` (default: "ukf" if present, else the first method) in a filter file.

    ``before`` (numpy.datetime64, UTC): take the last node strictly before this epoch (the
    attitude known at a manoeuvre or a firing).  A batch file goes to :func:`estimate_from_batch_file`
    (``method`` must then be None).  ``scenario_epoch`` (numpy.datetime64, UTC): the epoch of the
    scenario the estimate is for; a file whose arc starts elsewhere is another scenario's.

    Raises
    ------
    FileNotFoundError, ValueError
        No such file, not a filter file, another scenario's, unknown method, or a run that did not
        end with status ok.
    """
    from ..store.kinds import result_kind

    if result_kind(path) == "batch":
        if method is not None:
            raise ValueError(f"{str(path)!r} is a batch file: it has one solution, no filter method {method!r} "
                             "(drop --filter-method)")
        return estimate_from_batch_file(path, before=before, scenario_epoch=scenario_epoch)
    f = read_filter_file(path)
    methods = [m.strip() for m in str(f["attrs"]["methods"]).split(",")]
    if method is None:
        method = "ukf" if "ukf" in methods else methods[0]
    if method not in methods:
        raise ValueError(f"filter file {str(path)!r} has no method {method!r} (it has {', '.join(methods)})")
    g = f[method]
    if int(g["attrs"]["status"]) != 0:
        raise ValueError(f"filter file {str(path)!r}: the {method} run ended with status "
                         f"{g['attrs']['status_name']!r}; its estimate cannot be handed to the plan")
    names = [n.strip() for n in str(f["attrs"]["state_names"]).split(",")]
    start = np.datetime64(str(f["attrs"]["epoch"]).replace("Z", ""), "ns")
    _check_arc_start(path, start, scenario_epoch)
    epochs = start + np.round(np.asarray(g["time"], dtype=float) * 1e9).astype("timedelta64[ns]")
    node = _last_node_before(epochs, before, f"filter file {str(path)!r}")
    cov = np.asarray(g["covariance"][node], dtype=float)
    epoch = epochs[node]
    k_index = names.index("k") if "k" in names else None
    return AttitudeEstimate(
        epoch=epoch, spin_axis=np.asarray(g["spin_axis"][node], dtype=float), covariance=cov[:2, :2],
        scale_factor=None if k_index is None else float(g["scale_factor"][node]),
        scale_factor_sigma=None if k_index is None else float(np.sqrt(cov[k_index, k_index])),
        source=f"{path} ({method}, node {node} at {np.datetime64(epoch, 's')} UTC)")


def estimate_from_batch_file(path, *, before=None, scenario_epoch=None) -> AttitudeEstimate:
    """The batch solution's last node (after the last pass of its arc), or the last one strictly before ``before``.

    The 2 x 2 axis covariance is moved from the file's stored basis to the East/North basis at
    the node's axis (``models.tangent_plane.tangent_basis``; the writer uses that basis, so
    this is the identity for files of this version).

    Raises
    ------
    FileNotFoundError, ValueError
        No such file, not a batch file, a fit that did not end with status ok, or no node before ``before``.
    """
    from ..models.tangent_plane import tangent_basis

    f = read_batch_file(path)
    a, s, after = f["attrs"], f["solution"], f["after_pass"]
    if int(a["status"]) != 0:
        raise ValueError(f"batch file {str(path)!r}: the fit ended with status {a['status_name']!r}; its estimate "
                         "cannot be handed to the plan")
    start = np.datetime64(str(a["epoch"]).replace("Z", ""), "ns")
    _check_arc_start(path, start, scenario_epoch)
    pass_epochs = start + np.round(np.asarray(after["time"], dtype=float) * 1e9).astype("timedelta64[ns]")
    if pass_epochs.size:
        first = pass_epochs[0] - PASS_MARGIN
    else:
        first = start + np.round(float(np.max(f["residuals"]["time"])) * 1e9).astype("int64").astype("timedelta64[ns]")
    epochs = np.concatenate([[first], pass_epochs + PASS_MARGIN])
    axes = np.concatenate([np.asarray(s["spin_axis"], float)[None],
                           np.asarray(after["spin_axis"], float).reshape(-1, 3)])
    bases = np.concatenate([np.asarray(s["basis"], float)[None], np.asarray(after["basis"], float).reshape(-1, 3, 2)])
    covs = np.concatenate([np.asarray(s["axis_covariance"], float)[None],
                           np.asarray(after["covariance"], float).reshape(-1, *s["covariance"].shape)[:, :2, :2]])
    node = _last_node_before(epochs, before, f"batch file {str(path)!r}")
    R = tangent_basis(axes[node]).T @ bases[node]  # file basis -> East/North at the axis
    names = [n.strip() for n in str(a["parameter_names"]).split(",")]
    label = "before the first pass" if node == 0 else f"after pass {node}"
    return AttitudeEstimate(
        epoch=epochs[node], spin_axis=axes[node], covariance=R @ covs[node] @ R.T,
        scale_factor=float(s["scale_factor"]) if "k" in names else None,
        scale_factor_sigma=float(s["scale_factor_sigma"]) if "k" in names else None,
        source=f"{path} (batch, {label}, dated {np.datetime64(epochs[node], 's')} UTC)")


def _check_arc_start(path, start, scenario_epoch) -> None:
    """Refuse the file of an arc that does not start at ``scenario_epoch`` (None: no check)."""
    if scenario_epoch is not None and start != np.datetime64(scenario_epoch, "ns"):
        raise ValueError(f"{str(path)!r} belongs to another scenario (its arc starts at "
                         f"{np.datetime_as_string(start, unit='s')}, the scenario's at "
                         f"{np.datetime_as_string(np.datetime64(scenario_epoch, 'ns'), unit='s')})")


def _last_node_before(epochs, before, what: str) -> int:
    """Index of the last of ``epochs`` (datetime64[ns]) before ``before`` (all of them: the last one if None)."""
    if before is None:
        return len(epochs) - 1
    earlier = np.flatnonzero(epochs < np.datetime64(before, "ns"))
    if earlier.size == 0:
        raise ValueError(f"{what} has no estimate before {np.datetime64(before, 's')} "
                         f"(its first node is {np.datetime64(epochs[0], 's')})")
    return int(earlier[-1])


def problem_from_estimate(problem, estimate: AttitudeEstimate):
    """``problem`` restarted at the estimate: after the passes made before its epoch, from its axis and covariance.

    Returns
    -------
    (MonteCarloProblem, int)
        The problem and the number of passes made before the estimate (subtract it from
        apogee numbers of the original model).
    """
    model = problem.model
    passes = model.passes_before(estimate.epoch)
    if passes >= model.n_revolutions:
        raise ValueError(f"the estimate ({estimate.source}) is after {passes} perigee passes: nothing is left to "
                         f"propagate (the run ends after pass {model.n_revolutions}, the firing apogee for plan)")
    restarted = model.after_passes(passes).with_initial_axis(estimate.spin_axis)
    return dataclasses.replace(problem, model=restarted, spec=estimate.apply_to(problem.spec)), passes
