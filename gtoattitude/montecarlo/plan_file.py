"""A firing plan stored in its Monte Carlo file (group ``/plan``) and read back.

``gtoattitude plan`` writes the Monte Carlo samples (``outputs/montecarlo_hdf5``) and then,
with :func:`save_plan`, what the plan found: the target, the pre-bias, the statistics at
firing with the 1/2/3-sigma ellipses, the pointing-error quantiles and the sensitivity
table.  :func:`load_plan` rebuilds the :class:`~.planning.FiringPlan`, so ``gtoattitude
summary`` and ``gtoattitude plot`` print and draw a plan file as ``plan`` did (the parts that
``montecarlo.operations`` adds -- manoeuvre, AMF burn, firing conditions, estimate -- are not
stored yet; the summary of a file omits them).  The group is
added once the Monte Carlo file is complete (a copy replaces the file atomically): a ``plan``
interrupted between the two leaves a complete Monte Carlo file without ``/plan``, which
``summary`` reports as a Monte Carlo file.

Layout of ``/plan`` (angles in rad, axes unit vectors in EME2000):

* attributes: ``scenario``, ``firing_apogee``, ``firing_epoch`` (ISO UTC, when known),
  ``prebias_applied``, ``prebias_iterations``, ``prebias_miss`` (rad), ``n_samples``, ``seed``,
  ``n_used``, ``n_failed``, ``attitude_change_mean``, ``attitude_change_q99`` (rad);
* ``target``, ``prebias_initial_axis``, ``prebias_achieved_axis``, ``unbiased_final_axis``,
  ``mean_axis`` (3,); ``covariance`` (2, 2), rad^2, East/North at the mean axis;
* ``miss_quantile`` (3,) and ``miss`` (3,), rad: pointing-error quantiles (0.5, 0.9, 0.99);
* ``ellipse_k`` (3,) and ``ellipse_ra``, ``ellipse_dec`` (3, 181), rad: the k-sigma ellipses;
* ``sensitivity_name`` (S,), ``sensitivity_variance_fraction`` (S,),
  ``sensitivity_rank_correlation`` (S, 2) and ``sensitivity_has_rank_correlation`` (S,):
  the rank correlations are 0 where the flag is False (an input without per-sample values).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.vectors import radec_from_unit
from ..outputs.montecarlo_hdf5 import add_plan_group, read_plan_group
from .planning import AttitudeStatistics, FiringPlan, PreBias, SensitivityRow, dispersion_ellipse

K_SIGMAS = (1, 2, 3)
"""The ellipses stored (Mahalanobis distance k)."""


def save_plan(plan: FiringPlan) -> Path:
    """Add ``plan`` to its Monte Carlo file ``plan.output`` (group ``/plan``); returns the path."""
    pb, stats = plan.prebias, plan.stats
    ellipses = [radec_from_unit(dispersion_ellipse(stats, k)) for k in K_SIGMAS]
    rows = plan.sensitivity
    quantiles = sorted(plan.miss_quantiles)
    attrs = {"scenario": plan.scenario, "firing_apogee": int(plan.firing_apogee),
             "prebias_applied": bool(plan.prebias_applied), "prebias_iterations": int(pb.iterations),
             "prebias_miss": float(pb.miss), "n_samples": int(plan.n_samples), "seed": int(plan.seed),
             "n_used": int(stats.n_used), "n_failed": int(stats.n_failed),
             "attitude_change_mean": float(plan.attitude_change["mean"]),
             "attitude_change_q99": float(plan.attitude_change["q99"])}
    if plan.firing_epoch is not None:
        attrs["firing_epoch"] = str(np.datetime_as_string(np.datetime64(plan.firing_epoch, "ms"))) + "Z"
    datasets = {
        "target": (plan.target, "-"), "prebias_initial_axis": (pb.initial_axis, "-"),
        "prebias_achieved_axis": (pb.achieved_axis, "-"), "unbiased_final_axis": (pb.unbiased_final_axis, "-"),
        "mean_axis": (stats.mean_axis, "-"), "covariance": (stats.covariance, "rad^2"),
        "miss_quantile": (np.asarray(quantiles, dtype=float), "-"),
        "miss": (np.asarray([plan.miss_quantiles[q] for q in quantiles], dtype=float), "rad"),
        "ellipse_k": (np.asarray(K_SIGMAS, dtype=float), "-"),
        "ellipse_ra": (np.stack([ra for ra, _ in ellipses]), "rad"),
        "ellipse_dec": (np.stack([dec for _, dec in ellipses]), "rad"),
        "sensitivity_name": (np.asarray([r.name for r in rows], dtype=str), "-"),
        "sensitivity_variance_fraction": (np.asarray([r.variance_fraction for r in rows], dtype=float), "-"),
        "sensitivity_rank_correlation": (np.asarray([r.rank_correlation or (0.0, 0.0) for r in rows],
                                                    dtype=float).reshape(-1, 2), "-"),
        "sensitivity_has_rank_correlation": (np.asarray([r.rank_correlation is not None for r in rows],
                                                        dtype=bool), "-"),
    }
    add_plan_group(plan.output, attrs=attrs, datasets=datasets)
    return Path(plan.output)


def load_plan(path) -> FiringPlan | None:
    """The plan stored in ``path``, or None if it is a Monte Carlo file without one."""
    found = read_plan_group(path)
    if found is None:
        return None
    a, d = found
    stats = AttitudeStatistics(d["mean_axis"], d["covariance"], int(a["n_used"]), int(a["n_failed"]))
    prebias = PreBias(d["prebias_initial_axis"], d["prebias_achieved_axis"], float(a["prebias_miss"]),
                      int(a["prebias_iterations"]), d["unbiased_final_axis"])
    rows = tuple(
        SensitivityRow(str(name), float(fraction), tuple(float(r) for r in rho) if has else None)
        for name, fraction, rho, has in zip(d["sensitivity_name"], d["sensitivity_variance_fraction"],
                                            d["sensitivity_rank_correlation"], d["sensitivity_has_rank_correlation"])
    )
    miss = {float(q): float(m) for q, m in zip(d["miss_quantile"], d["miss"])}
    return FiringPlan(
        scenario=str(a["scenario"]), firing_apogee=int(a["firing_apogee"]), target=d["target"], prebias=prebias,
        prebias_applied=bool(a["prebias_applied"]), stats=stats, cone_99=miss[0.99], miss_quantiles=miss,
        attitude_change={"mean": float(a["attitude_change_mean"]), "q99": float(a["attitude_change_q99"])},
        sensitivity=rows, n_samples=int(a["n_samples"]), seed=int(a["seed"]), output=str(path),
        firing_epoch=np.datetime64(str(a["firing_epoch"]).rstrip("Z"), "ns") if "firing_epoch" in a else None,
    )
