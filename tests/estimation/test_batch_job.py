"""The batch job as a library (estimation/batch_job.py) and the calibrated scenario (scenarios/calibration.py)."""

import numpy as np
import pytest

from gtoattitude.estimation.batch_job import batch_consistency, run_batch_job
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.scenarios.calibration import calibrated_text
from gtoattitude.scenarios.loader import load_scenario, parse_scenario, read_toml


def test_calibrated_scenario_scales_the_density_and_keeps_the_users_text():
    sc = load_scenario("marecs-a-ses")
    text = calibrated_text(sc, 1.25, 0.05)
    cal = parse_scenario(text, "calibrated")  # through the schema
    assert cal.values["atmosphere"]["density_multiplier"] == 1.25 * sc.values["atmosphere"]["density_multiplier"]
    spec = parse_dispersions(read_toml(text, "calibrated")["dispersions"], {"density_multiplier": 1.25})
    assert spec.names == ("density_multiplier",)
    # every comment line of the original survives (tomlkit edits the document, no regex)
    for line in sc.text.splitlines():
        if line.strip().startswith("#"):
            assert line in text
    assert "sigma_ln = 0.04" in text  # sigma_k / k = 0.05 / 1.25


@pytest.mark.parametrize("k, sigma, match", [(0.0, 0.1, "must be positive and finite"),
                                             (np.inf, 0.1, "must be positive and finite"),
                                             (1.0, -0.1, "sigma_k must be >= 0")])
def test_calibration_refuses_a_bad_fit(k, sigma, match):
    with pytest.raises(ValueError, match=match):
        calibrated_text(load_scenario("marecs-a-ses"), k, sigma)


def test_calibration_refuses_a_dispersed_multiplier_it_would_replace():
    sc = load_scenario("marecs-a-ses")
    once = parse_scenario(calibrated_text(sc, 1.1, 0.02), sc.source)
    with pytest.raises(ValueError, match=r"already has \[dispersions.density_multiplier\]"):
        calibrated_text(once, 1.1, 0.02)


def test_batch_job_and_its_consistency_interval():
    from scipy.stats import chi2

    job = run_batch_job("marecs-a-ses", passes=1, seed=3, n_truth_runs=2)
    assert job.result.status == 0 and job.simulated and job.kicks.times.size == 1
    c = batch_consistency(job, 2, seed=3)
    dof = sum(not n.startswith("df_") for n in job.result.names)  # axis, k and biases: 5 (the df_ are nuisance)
    lo, hi = chi2.ppf([0.025, 0.975], dof * 2) / 2  # scipy, independently of consistency.chi2_interval
    assert c.n_runs == 2 and c.interval == pytest.approx((lo, hi), rel=1e-12)
    assert np.isfinite(c.anees) and 0.0 <= c.biases_within_3sigma <= 1.0 and c.sigma_along_first_max > 0.0


def test_passes_out_of_range():
    with pytest.raises(ValueError, match=r"--passes must be in \[1, "):
        run_batch_job("marecs-a-ses", passes=0, seed=1)
