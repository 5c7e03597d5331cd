"""Planning statistics, covariance against linear propagation, pre-bias and sensitivity."""

import dataclasses

import numpy as np
import pytest
from mc_standin import StandInModel

from gtoattitude.models.tangent_plane import exp_map, log_map, tangent_basis
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.models.vectors import angle_between, unit_from_radec
from gtoattitude.firing.planning import (
    PREBIAS_TOLERANCE,
    attitude_statistics,
    deterministic_final_axes,
    dispersion_ellipse,
    pointing_cone,
    sampled_inputs,
    sensitivity,
    solve_prebias,
)
from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.montecarlo.runner import MonteCarloProblem, run_in_memory
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET, BlockPlan

AXIS = unit_from_radec(np.radians(358.7), np.radians(-6.9))
P = np.array([[4.0e-6, 1.5e-6], [1.5e-6, 1.0e-6]])  # rad^2, a tilted ellipse (2 mrad x ~0.8 mrad)


def cloud(n, cov=P, axis=AXIS, seed=5):
    d = np.random.default_rng(seed).multivariate_normal([0.0, 0.0], cov, size=n)
    return exp_map(axis, tangent_basis(axis), d)


def test_statistics_recover_mean_and_covariance_of_a_known_cloud():
    n = 100_000
    stats = attitude_statistics(cloud(n))
    # mean of a symmetric cloud is its centre up to O(sigma / sqrt(n)) = 6e-6 rad, plus the
    # O(sigma^2) shrinkage of a mean of unit vectors (on the axis, not sideways)
    assert angle_between(stats.mean_axis, AXIS) < 5 * np.sqrt(P[0, 0] / n)
    # covariance elements: standard error sqrt((P_ii P_jj + P_ij^2) / n)
    se = np.sqrt((np.outer(np.diag(P), np.diag(P)) + P**2) / n)
    assert np.all(np.abs(stats.covariance - P) < 5 * se)
    major, minor = stats.principal_sigmas
    vals = np.linalg.eigvalsh(P)
    assert major == pytest.approx(np.sqrt(vals[1]), rel=0.02) and minor == pytest.approx(np.sqrt(vals[0]), rel=0.02)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_ellipse_points_are_at_mahalanobis_distance_k(k):
    stats = attitude_statistics(cloud(5000))
    points = dispersion_ellipse(stats, k)
    d = log_map(stats.mean_axis, tangent_basis(stats.mean_axis), points)
    m2 = np.einsum("ni,ij,nj->n", d, np.linalg.inv(stats.covariance), d)
    np.testing.assert_allclose(m2, k * k, rtol=1e-9)  # exp/log map round trip, ~1e-12


def test_pointing_cone_of_a_circular_gaussian_is_the_rayleigh_quantile():
    sigma = 1e-3
    n = 200_000
    z = cloud(n, cov=np.eye(2) * sigma**2, seed=9)
    # Rayleigh: P(r > x) = exp(-x^2 / 2 sigma^2)  =>  x_99 = sigma sqrt(-2 ln 0.01) (analytic)
    expected = sigma * np.sqrt(-2.0 * np.log(0.01))
    # quantile standard error: sqrt(q(1-q)/n) / pdf(x_q) with pdf = x/sigma^2 exp(-x^2/2sigma^2)
    se = np.sqrt(0.99 * 0.01 / n) / (expected / sigma**2 * 0.01)
    assert abs(pointing_cone(z, AXIS, 0.99) - expected) < 5 * se
    with pytest.raises(ValueError, match=r"quantile must be in \(0, 1\), got 1.0"):
        pointing_cone(z, AXIS, 1.0)


def test_statistics_need_two_completed_members():
    with pytest.raises(ValueError, match="at least 2 members that completed every pass, got 1 of 3"):
        attitude_statistics(cloud(3), status=np.array([0, 1, 1]))


def test_prebias_with_the_stand_in_hits_the_target():
    model = StandInModel(n_revolutions=8)
    target = unit_from_radec(np.radians(32.0), np.radians(-18.0))
    pb = solve_prebias(lambda z0: deterministic_final_axes(model, z0), target, model.initial_axis)
    # independent re-run of the deterministic propagation from the pre-biased axis
    rerun = deterministic_final_axes(model, pb.initial_axis[None])[0]
    assert angle_between(rerun, target) <= PREBIAS_TOLERANCE
    assert angle_between(rerun, target) < 1e-8  # Newton converges far below the requirement


def test_prebias_reports_an_unreachable_target():
    model = StandInModel(n_revolutions=2)
    with pytest.raises(ValueError, match="pre-bias did not converge in 1 Newton iterations"):
        solve_prebias(lambda z0: deterministic_final_axes(model, z0), -model.initial_axis, model.initial_axis,
                      max_iterations=1)


def test_sensitivity_ranks_the_dominant_input_first():
    model = StandInModel()
    spec = parse_dispersions({"initial_attitude": {"sigma_deg": 0.3},
                              "angular_momentum_Nms": {"distribution": "normal", "sigma": 2.4},
                              "density_multiplier": {"distribution": "lognormal", "sigma_ln": 0.02}},
                             model.nominal_inputs())
    problem = MonteCarloProblem(model, spec, 3, BlockPlan(8192, 2048))
    arrays = run_in_memory(problem)
    full = attitude_statistics(arrays["outputs/z_final"])
    rows = sensitivity(problem, full, sampled_inputs(arrays, spec), arrays["outputs/z_final"],
                       arrays["outputs/status"], n_samples=4096)
    assert [r.name for r in rows][0] == "initial_attitude"
    # the rows are the report's: named as the TOML names the inputs (spec.names are SI)
    assert spec.names == ("density_multiplier", "angular_momentum", "initial_attitude")
    assert {r.name for r in rows} == {"density_multiplier", "angular_momentum_Nms", "initial_attitude"}
    assert rows[0].variance_fraction > 0.95
    # nearly linear, independent inputs: the one-at-a-time shares add up to ~1 (sampling
    # error of a variance from 4096 samples ~ 2 %, three runs)
    assert sum(r.variance_fraction for r in rows) == pytest.approx(1.0, abs=0.08)
    assert max(abs(r) for r in rows[0].rank_correlation) > 0.5


# --- the real propagator (scenario marecs-a, 3 perigee passes) ---------------------------------

SMALL = {  # small dispersions: the 3-pass kick map is linear over them
    "density_multiplier": {"distribution": "lognormal", "sigma_ln": 0.02},
    "angular_momentum_Nms": {"distribution": "normal", "sigma": 12.0},
    "speed_ratio": {"distribution": "normal", "sigma": 0.1},
    "initial_attitude": {"sigma_deg": 0.002},
}


def marecs(tmp_path, table, n, seed=2, block_size=1024, chunk=1024):
    lines = ["[dispersions]"]
    for name, entry in table.items():
        lines.append(f"[dispersions.{name}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in entry.items()]
    path = tmp_path / "disp.toml"
    path.write_text("\n".join(lines) + "\n")
    problem, _ = problem_from_scenario("marecs-a", n_samples=n, seed=seed, chunk_size=chunk, block_size=block_size,
                                       dispersions_file=path)
    return problem


def test_covariance_matches_linear_propagation_jacobian(tmp_path):
    # 6 000 members: the bound (5 standard errors of each element, below) follows n; measured
    # |MC - linear| <= 1.4 se (0.75 se with the former 12 000 members, re-measured when halved)
    n = 6_000
    problem = marecs(tmp_path, SMALL, n)
    model = problem.model
    arrays = run_in_memory(problem)
    mc = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])

    # J: central differences of the deterministic run in the tangent plane at its final axis
    nominal = model.nominal_inputs()
    z_nom = deterministic_final_axes(model, model.initial_axis[None])[0]
    basis = tangent_basis(z_nom)
    steps = {"density_multiplier": 0.02, "angular_momentum": 12.0, "speed_ratio": 0.1,
             "east": np.radians(0.002), "north": np.radians(0.002)}  # one sigma each: linear regime
    columns = []
    for name, h in steps.items():
        pair = []
        for sign in (1.0, -1.0):
            inputs = {k: np.array([v]) for k, v in nominal.items()}
            offset = np.zeros((1, 2))
            if name in ("east", "north"):
                offset[0, ("east", "north").index(name)] = sign * h
            else:
                inputs[name] = inputs[name] + sign * h
            inputs[ATTITUDE_OFFSET] = offset
            out = model.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[1])
            pair.append(log_map(z_nom, basis, out["z_final"][0]))
        columns.append((pair[0] - pair[1]) / (2.0 * h))
    J = np.stack(columns, axis=-1)
    # P of the inputs: log-normal sigma_ln 0.02 has std 0.02 to 0.02 %, normal sigmas, attitude per axis
    sig = np.array([0.02, 12.0, 0.1, np.radians(0.002), np.radians(0.002)])
    linear = J @ np.diag(sig**2) @ J.T
    # same chart for both: the MC covariance is taken at its own mean, whose offset from
    # z_nom (~1e-6 rad) changes the covariance by O(offset * sigma), negligible here
    se = np.sqrt((np.outer(np.diag(linear), np.diag(linear)) + linear**2) / n)
    assert np.all(np.abs(mc.covariance - linear) < 5 * se), (mc.covariance, linear)


def test_prebias_with_the_propagator_hits_the_target_on_rerun(tmp_path):
    problem = marecs(tmp_path, {}, 10)
    model = problem.model
    target = unit_from_radec(np.radians(0.5), np.radians(-7.5))
    pb = solve_prebias(lambda z0: deterministic_final_axes(model, z0), target, model.initial_axis)
    biased = model.with_initial_axis(pb.initial_axis)
    # re-run through the Monte Carlo path with zero dispersion: a fresh propagation
    arrays = run_in_memory(dataclasses.replace(problem, model=biased))
    assert np.max(angle_between(arrays["outputs/z_final"], target)) <= PREBIAS_TOLERANCE
    unbiased = deterministic_final_axes(model, model.initial_axis[None])[0]
    assert angle_between(pb.unbiased_final_axis, unbiased) == 0.0
    assert angle_between(unbiased, target) > np.radians(0.5)  # the target needs a real pre-bias


def test_real_model_file_does_not_depend_on_chunking(tmp_path):
    table = dict(SMALL, perigee_altitude_km={"distribution": "normal", "sigma": 2.0},
                 epoch_offset_s={"distribution": "uniform", "low": -600.0, "high": 600.0},
                 cm_offset_z_m={"distribution": "normal", "sigma": 0.01},
                 area_factor_top={"distribution": "lognormal", "sigma_ln": 0.05},
                 density_variability={"sigma_ln": 0.3, "correlation": 0.5})
    a = run_in_memory(marecs(tmp_path, table, 400, block_size=128, chunk=128))  # 3 full chunks + 16
    b = run_in_memory(marecs(tmp_path, table, 400, block_size=128, chunk=384))  # 1 full chunk + 16
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert np.unique(a["outputs/z_final"][:, 0]).size == 400  # every member differs
