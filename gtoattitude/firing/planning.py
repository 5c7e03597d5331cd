"""Apogee-motor-firing attitude planning from a Monte Carlo ensemble.

Given the spin axes of an ensemble at the firing apogee, this module computes

* the mean attitude (normalised mean of the unit axes) and the covariance of the axes in
  the tangent plane at the mean (``models.tangent_plane`` chart: East, North, rad^2);
* the k-sigma dispersion ellipses (Mahalanobis distance k, containing 1 - exp(-k^2/2) of a
  Gaussian: 39.3 %, 86.5 %, 98.9 % for k = 1, 2, 3), mapped to RA/Dec;
* the pointing-error cone: the 99 % quantile of the angle between the axes and the target;
* the pre-bias: the initial attitude whose deterministic (all inputs nominal) propagation
  hits the target, found by Newton's method on the 2-D tangent-plane residual with a
  central-difference Jacobian, and verified by a separate re-run;
* a sensitivity table: the variance fraction of each dispersed input from one-at-a-time
  runs (only that input dispersed), and Spearman rank correlations of each sampled scalar
  input with the along- and cross-axis components of the full ensemble.

Angles are radians inside; RA/Dec degrees only in the ``*_deg`` properties.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import rankdata

from .._validation import in_range, unit_vectors
from ..models.tangent_plane import exp_map, log_map, tangent_basis
from ..models.vectors import angle_between, radec_from_unit
from ..store.montecarlo_file import read_datasets
from ..propagator.loop.state import ACTIVE
from ..scenarios.records import toml_name
from ..montecarlo.dispersions import ATTITUDE_INPUT
from ..montecarlo.runner import MonteCarloProblem, run_in_memory, run_montecarlo
from ..montecarlo.sampling import ATTITUDE_OFFSET, BlockPlan, attitude_offset_of

#: Largest miss of the verified pre-bias (re-run), rad: the requirement of 0.01 deg.
PREBIAS_TOLERANCE = np.radians(0.01)

#: Newton stops when the residual is below this, rad (1e-9 rad = 2e-4 arcsec, far below
#: the 0.01 deg requirement, and above the ~1e-12 rad round-off of the propagation).
NEWTON_TOLERANCE = 1e-9

#: Central-difference step of the pre-bias Jacobian, rad (the kick map is smooth on the
#: scale of degrees; truncation O(h^2) and round-off O(1e-16/h) both ~1e-10 relative).
JACOBIAN_STEP = 1e-5


@dataclass(frozen=True, slots=True)
class AttitudeStatistics:
    """Mean and tangent-plane covariance of an ensemble of spin axes.

    Parameters
    ----------
    mean_axis : ndarray, shape (3,)
        Normalised mean of the unit axes.
    covariance : ndarray, shape (2, 2), rad^2
        Covariance of the axes' tangent-plane coordinates (East, North) at ``mean_axis``.
    n_used : int
        Members that completed every pass (status 0).
    n_failed : int
        Members excluded (re-entered or stopped early).
    """

    mean_axis: np.ndarray
    covariance: np.ndarray
    n_used: int
    n_failed: int

    @property
    def mean_ra_dec_deg(self) -> tuple[float, float]:
        """(RA, Dec) of the mean axis, deg."""
        ra, dec = radec_from_unit(self.mean_axis)
        return float(np.degrees(ra)), float(np.degrees(dec))

    @property
    def principal_sigmas(self) -> tuple[float, float]:
        """(major, minor) 1-sigma semi-axes of the dispersion ellipse, rad."""
        eig = np.linalg.eigvalsh(self.covariance)
        return float(np.sqrt(max(eig[1], 0.0))), float(np.sqrt(max(eig[0], 0.0)))

    @property
    def principal_axes(self) -> np.ndarray:
        """Unit eigenvectors (2, 2) of the covariance, columns (major, minor), East/North coords."""
        _, vec = np.linalg.eigh(self.covariance)
        return vec[:, ::-1]

    @property
    def total_variance(self) -> float:
        """Trace of the covariance, rad^2 (mean squared angle from the mean axis)."""
        return float(np.trace(self.covariance))


def attitude_statistics(z, status=None) -> AttitudeStatistics:
    """Mean axis and tangent-plane covariance of the members with status 0.

    Parameters
    ----------
    z : array_like, shape (N, 3), unit vectors
    status : array_like of int, shape (N,), optional
        Per-member status codes (``propagator/loop/state.py``); default all 0.

    Raises
    ------
    ValueError
        If fewer than two members completed.
    """
    z = np.asarray(z, dtype=float)
    ok = np.ones(len(z), dtype=bool) if status is None else np.asarray(status) == ACTIVE
    if ok.sum() < 2:
        raise ValueError(f"statistics need at least 2 members that completed every pass, got {int(ok.sum())} "
                         f"of {len(z)}")
    used = z[ok]
    mean = unit_vectors("mean spin axis", used.mean(axis=0))
    d = log_map(mean, tangent_basis(mean), used)
    return AttitudeStatistics(mean, np.cov(d, rowvar=False), int(ok.sum()), int((~ok).sum()))


def dispersion_ellipse(stats: AttitudeStatistics, k_sigma: float, n_points: int = 181) -> np.ndarray:
    """Points (n_points, 3) of the k-sigma ellipse (Mahalanobis distance ``k_sigma``) on the sphere."""
    in_range("k_sigma", k_sigma, 0.0, 10.0, low_inclusive=False)
    theta = np.linspace(0.0, 2.0 * np.pi, n_points)
    vals, vecs = np.linalg.eigh(stats.covariance)
    # d = k V diag(sqrt(lambda)) (cos t, sin t): the locus d^T P^-1 d = k^2
    d = k_sigma * (np.stack([np.cos(theta), np.sin(theta)], axis=-1) * np.sqrt(np.maximum(vals, 0.0))) @ vecs.T
    return exp_map(stats.mean_axis, tangent_basis(stats.mean_axis), d)


def pointing_cone(z, target, quantile: float = 0.99, status=None) -> float:
    """Half-angle (rad) of the cone about ``target`` holding ``quantile`` of the completed axes."""
    in_range("quantile", quantile, 0.0, 1.0, low_inclusive=False, high_inclusive=False)
    z = np.asarray(z, dtype=float)
    ok = np.ones(len(z), dtype=bool) if status is None else np.asarray(status) == ACTIVE
    return float(np.quantile(angle_between(z[ok], np.asarray(target, dtype=float)), quantile))


def deterministic_final_axes(model, initial_axes) -> np.ndarray:
    """Final axes (m, 3) of the model with every input nominal, from ``initial_axes`` (m, 3)."""
    initial_axes = np.atleast_2d(np.asarray(initial_axes, dtype=float))
    m = len(initial_axes)
    inputs = {name: np.full(m, float(value)) for name, value in model.nominal_inputs().items()}
    inputs[ATTITUDE_OFFSET] = attitude_offset_of(model.initial_axis, initial_axes)
    # no variability: the generator is never drawn from
    out = model.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[m])
    bad = out["status"] != ACTIVE
    if bad.any():
        raise ValueError(f"the deterministic propagation does not complete ({int(bad.sum())} of {m} runs stopped "
                         f"early, status {int(out['status'][bad][0])}); the firing apogee cannot be reached")
    return out["z_final"]


@dataclass(frozen=True, slots=True)
class PreBias:
    """Initial attitude whose deterministic propagation hits the target.

    Parameters
    ----------
    initial_axis : ndarray (3,)
        Pre-biased initial spin axis.
    achieved_axis : ndarray (3,)
        Its deterministic axis at the firing apogee (re-run).
    miss : float, rad
        Angle between ``achieved_axis`` and the target (re-run, <= PREBIAS_TOLERANCE).
    iterations : int
        Newton iterations.
    unbiased_final_axis : ndarray (3,)
        Deterministic axis at the firing apogee from the scenario's nominal initial axis.
    """

    initial_axis: np.ndarray
    achieved_axis: np.ndarray
    miss: float
    iterations: int
    unbiased_final_axis: np.ndarray


def solve_prebias(final_axes: Callable[[np.ndarray], np.ndarray], target, nominal_axis, *,
                  max_iterations: int = 20) -> PreBias:
    """Newton iteration for the initial axis z0 with final_axes(z0) = target.

    Parameters
    ----------
    final_axes : callable
        (m, 3) initial unit axes -> (m, 3) final unit axes (deterministic, vectorized).
    target : array_like, shape (3,)
        Target unit axis at firing.
    nominal_axis : array_like, shape (3,)
        The scenario's initial axis (gives the unbiased prediction).
    max_iterations : int

    Returns
    -------
    PreBias

    Raises
    ------
    ValueError
        If Newton does not converge, or the verifying re-run misses by more than 0.01 deg.
    """
    target = unit_vectors("target", target)
    b_target = tangent_basis(target)
    unbiased = final_axes(np.asarray(nominal_axis, dtype=float)[None])[0]
    # start: undo the nominal drift, z0 = exp_target(-log_target(z_final(target)))
    drift = log_map(target, b_target, final_axes(target[None])[0])
    start = exp_map(target, b_target, -drift)
    b_start = tangent_basis(start)
    h = JACOBIAN_STEP
    probes = np.array([[0.0, 0.0], [h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
    u = np.zeros(2)
    for iteration in range(1, max_iterations + 1):
        z = final_axes(exp_map(start, b_start, u + probes))
        r = log_map(target, b_target, z)
        if np.linalg.norm(r[0]) < NEWTON_TOLERANCE:
            break
        # J = d r / d u by central differences; u <- u - J^-1 r
        jac = np.stack([(r[1] - r[2]) / (2 * h), (r[3] - r[4]) / (2 * h)], axis=-1)
        u = u - np.linalg.solve(jac, r[0])
    else:
        raise ValueError(f"the pre-bias did not converge in {max_iterations} Newton iterations "
                         f"(residual {np.degrees(np.linalg.norm(r[0])):.3g} deg); the target may be unreachable")
    initial = exp_map(start, b_start, u)
    achieved = final_axes(initial[None])[0]
    miss = float(angle_between(achieved, target))
    if miss > PREBIAS_TOLERANCE:
        raise ValueError(f"the pre-bias re-run misses the target by {np.degrees(miss):.4f} deg "
                         f"(> {np.degrees(PREBIAS_TOLERANCE):g} deg)")
    return PreBias(initial, achieved, miss, iteration, unbiased)


@dataclass(frozen=True, slots=True)
class SensitivityRow:
    """How much one dispersed input drives the pointing dispersion.

    Parameters
    ----------
    name : str
        The term as reports print it: a dispersed input's TOML key (``perigee_altitude_km``,
        ``scenarios.records.toml_name``; Spearman's rho is the same in any unit), or another term.
    variance_fraction : float
        Total tangent-plane variance with only this input dispersed over that of the full
        run (one-at-a-time; the fractions sum to about 1 when the inputs act linearly).
    rank_correlation : tuple of float or None
        Spearman correlations of the input with the (major, minor) principal components of
        the full ensemble; ``None`` for an input without a per-sample value (pass-to-pass
        density variability).  For the 2-D initial-attitude error, the larger of its two
        components' correlations by magnitude.
    """

    name: str
    variance_fraction: float
    rank_correlation: tuple[float, float] | None


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    rx, ry = rankdata(x), rankdata(y)
    sx, sy = rx.std(), ry.std()
    if sx == 0.0 or sy == 0.0:
        return 0.0
    return float(np.mean((rx - rx.mean()) * (ry - ry.mean())) / (sx * sy))


def rank_correlations(inputs: dict[str, np.ndarray], z, stats: AttitudeStatistics, status=None) -> dict:
    """Spearman correlations of each input with the principal components of the ensemble."""
    z = np.asarray(z, dtype=float)
    ok = np.ones(len(z), dtype=bool) if status is None else np.asarray(status) == ACTIVE
    d = log_map(stats.mean_axis, tangent_basis(stats.mean_axis), z[ok]) @ stats.principal_axes
    out = {}
    for name, values in inputs.items():
        values = np.asarray(values)[ok]
        columns = values.T if values.ndim == 2 else values[None]
        rho = [[_spearman(col, d[:, k]) for col in columns] for k in range(2)]
        out[name] = tuple(float(max(r, key=abs)) for r in rho)
    return out


def sensitivity(problem: MonteCarloProblem, full: AttitudeStatistics, inputs: dict[str, np.ndarray], z, status,
                *, n_samples: int, engine=None, progress=None) -> tuple[SensitivityRow, ...]:
    """Sensitivity table, rows sorted by decreasing variance fraction.

    Parameters
    ----------
    problem : MonteCarloProblem
        The full run (its model, dispersions and seed).
    full : AttitudeStatistics
        Statistics of the full run.
    inputs : dict of str to ndarray
        Sampled inputs of the full run by input name (``initial_attitude`` -> (N, 2)).
    z, status : ndarray
        Final axes and status codes of the full run.
    n_samples : int
        Samples of each one-at-a-time run.
    engine : optional
        Engine for the one-at-a-time runs.
    progress : callable, optional
        Called with the number of samples finished after each chunk (``tqdm.update``).
    """
    rho = rank_correlations(inputs, z, full, status)
    rows = []
    for name in problem.spec.names:
        single = dataclasses.replace(problem, spec=problem.spec.only(name),
                                     plan=BlockPlan(n_samples, problem.plan.block_size, problem.plan.blocks_per_chunk))
        arrays = run_in_memory(single, engine=engine, progress=progress)
        stats = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])
        share = stats.total_variance / full.total_variance if full.total_variance > 0.0 else 0.0
        rows.append(SensitivityRow(toml_name(name), share, rho.get(name)))
    return tuple(sorted(rows, key=lambda row: -row.variance_fraction))


def sampled_inputs(arrays: dict[str, np.ndarray], spec) -> dict[str, np.ndarray]:
    """The dispersed inputs of a run's arrays (SI), by SI input name (``initial_attitude`` -> offsets)."""
    out = {name: arrays[f"inputs/{name}"] for name, _ in spec.scalars}
    if spec.attitude is not None:
        out[ATTITUDE_INPUT] = arrays[f"inputs/{ATTITUDE_OFFSET}"]
    return out


@dataclass(frozen=True, slots=True)
class FiringPlan:
    """Everything ``gtoattitude plan`` reports.

    Parameters
    ----------
    scenario : str
    firing_apogee : int
        Apogee of the firing: after this many perigee passes.
    target : ndarray (3,)
        Target unit axis at firing.
    prebias : PreBias
    prebias_applied : bool
        Whether the Monte Carlo started from the pre-biased initial attitude.
    stats : AttitudeStatistics
        Of the axes at firing.
    cone_99 : float, rad
        99 % pointing-error cone half-angle about the target.
    miss_quantiles : dict of float to float
        Quantiles (0.5, 0.9, 0.99) of the angle to the target, rad.
    attitude_change : dict of str to float
        Mean and 99 % quantile of |z_final - z_initial| as an angle, rad.
    sensitivity : tuple of SensitivityRow
    n_samples, seed : int
    output : str
        The Monte Carlo file.
    manoeuvres : tuple of ManoeuvrePlan
        The reorientations flown before the firing, in apogee order (``firing.manoeuvre``).
    amf : AmfConsequence or None
        The apogee-motor burn and its Delta v penalty (``firing.operations``), if any.
    firing_epoch : numpy.datetime64 or None
        UTC epoch of the firing apogee (nominal orbit), filled in by ``firing.operations``.
    conditions : FiringConditions or None
        Sun aspect and eclipse at ignition (``firing.operations``).
    estimate : AttitudeEstimate or None
        The attitude determination the plan started from (``firing.handoff``).
    burn : BurnBudget or None
        The Delta v pointing at ignition with the burn-phase terms (``firing.operations``).
    constraints : PlanConstraints or None
        The checks over every event's window and the GO/NO-GO (``firing.constraints``).
    """

    scenario: str
    firing_apogee: int
    target: np.ndarray
    prebias: PreBias
    prebias_applied: bool
    stats: AttitudeStatistics
    cone_99: float
    miss_quantiles: dict
    attitude_change: dict
    sensitivity: tuple
    n_samples: int
    seed: int
    output: str
    manoeuvres: tuple = ()
    amf: object = None
    firing_epoch: object = None
    conditions: object = None
    estimate: object = None
    burn: object = None
    constraints: object = None


def plan_firing(problem: MonteCarloProblem, target, output, *, engine=None, apply_prebias: bool = True,
                sensitivity_samples: int = 4096, resume: bool = False, overwrite: bool = False,
                progress=None, prebias: PreBias | None = None) -> FiringPlan:
    """Pre-bias, Monte Carlo at the firing apogee, statistics and sensitivity.

    Parameters
    ----------
    problem : MonteCarloProblem
        Its model propagates up to the firing apogee (``model.n_revolutions`` passes) and
        offers ``initial_axis`` and ``with_initial_axis``.
    target : array_like (3,)
        Target unit axis.
    output : path-like
        Monte Carlo file to write.
    engine : optional
    apply_prebias : bool
        Start the Monte Carlo from the pre-biased initial attitude (default) rather than the
        scenario's.
    sensitivity_samples : int, >= 0
        Samples per one-at-a-time run (0: no sensitivity table).
    resume, overwrite, progress
        As ``runner.run_montecarlo``; ``progress`` also counts the samples of the sensitivity runs
        (``sensitivity_samples`` per dispersed input).
    prebias : PreBias, optional
        A pre-bias solved elsewhere (the manoeuvre target of ``firing.manoeuvre``): it
        is reported, and the model is run as given.
    """
    model = problem.model
    solved_elsewhere = prebias is not None
    if not solved_elsewhere:
        prebias = solve_prebias(lambda z0: deterministic_final_axes(model, z0), target, model.initial_axis)
    if apply_prebias and not solved_elsewhere:
        problem = dataclasses.replace(problem, model=model.with_initial_axis(prebias.initial_axis))
    path = run_montecarlo(problem, output, engine=engine, resume=resume, overwrite=overwrite, progress=progress)
    arrays = read_datasets(path)
    z, status = arrays["outputs/z_final"], arrays["outputs/status"]
    stats = attitude_statistics(z, status)
    quantiles = {q: pointing_cone(z, target, q, status) for q in (0.5, 0.9, 0.99)}
    change = arrays["outputs/attitude_change"][status == ACTIVE]
    rows = ()
    if sensitivity_samples and problem.spec.names:
        rows = sensitivity(problem, stats, sampled_inputs(arrays, problem.spec), z, status,
                           n_samples=int(sensitivity_samples), engine=engine, progress=progress)
    return FiringPlan(
        scenario=model.label, firing_apogee=int(model.n_revolutions), target=unit_vectors("target", target),
        prebias=prebias, prebias_applied=apply_prebias or solved_elsewhere, stats=stats, cone_99=quantiles[0.99],
        miss_quantiles=quantiles, attitude_change={"mean": float(change.mean()), "q99": float(np.quantile(change, 0.99))},
        sensitivity=rows, n_samples=problem.plan.n_samples, seed=int(problem.seed), output=str(path),
    )


def budget_rows(plan: FiringPlan) -> tuple[tuple, float, float]:
    """Pointing budget at ignition: ((term, 1-sigma RMS angle rad, share), ...), RSS rad, total RMS rad.

    Monte Carlo terms: the one-at-a-time runs, sqrt(share x variance of the spin axes).  Burn
    terms (``plan.burn``): 2 sigma^2 |gain|^2 of ``firing/spinning_burn.py``.  Shares are of
    the total variance at ignition (the spin axes plus the burn terms when present).
    """
    mc_total = plan.stats.total_variance
    rows = [(r.name, float(np.sqrt(r.variance_fraction * mc_total)), r.variance_fraction * mc_total)
            for r in plan.sensitivity]
    total = mc_total
    if plan.burn is not None:
        rows += [(name, float(np.sqrt(2.0) * sigma), 2.0 * sigma**2) for name, sigma in plan.burn.terms.sigmas().items()]
        total = plan.burn.stats.total_variance
    rows = sorted(rows, key=lambda r: -r[2])
    rss = float(np.sqrt(sum(r[2] for r in rows)))
    return tuple((n, s, v / total if total > 0 else 0.0) for n, s, v in rows), rss, float(np.sqrt(total))
