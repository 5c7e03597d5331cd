"""Manoeuvre events in the Monte Carlo: restarted stages, budget terms against their linear analysis."""

import dataclasses
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.constants import J2_EARTH, MU_EARTH, R_EARTH

from gtoattitude.models.tangent_plane import exp_map, log_map, tangent_basis
from gtoattitude.montecarlo.dispersions import AttitudeError, DispersionSpec, LogNormal
from gtoattitude.firing.manoeuvre import parse_manoeuvres, path_checks, plan_chain, transport_matrix
from gtoattitude.firing.operations import firing_conditions
from gtoattitude.models.vectors import angle_between, radec_from_unit, unit_from_radec
from gtoattitude.firing.planning import attitude_statistics, deterministic_final_axes
from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.montecarlo.runner import run_in_memory
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET, BlockPlan
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors
from gtoattitude.scenarios.schema import SECTION_BY_NAME, validate
from gtoattitude.firing.reorientation import endpoint_covariance, path_direction_at_end

from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
RPM = 2 * np.pi / 60
TABLE = dict(apogee=1, thrust_N=20.0, lever_arm_m=0.8, isp_s=220.0, thrust_bias_sigma=0.02, thrust_sigma=0.05,
             phase_sigma_deg=1.0, width_sigma=0.03, sun_aspect_min_deg=30.0, sun_aspect_max_deg=150.0,
             earth_sensor_mount_deg=90.0)
TARGET = unit_from_radec(np.radians(359.1388), np.radians(-9.8255))  # the AMF axis of docs/examples/marecs-a-amf.toml
BUDGET_RTOL = 0.03  # the 3 %; 20000 samples give a 1-sigma sampling error of ~0.5 % on an RMS angle
N = 20000


@pytest.fixture(scope="module")
def setup():
    problem, _ = problem_from_scenario("marecs-a", n_samples=N, seed=4, chunk_size=65536, block_size=4096)
    event = parse_manoeuvres(_manoeuvres(TABLE), angular_momentum=problem.model.setup.angular_momentum,
                             spin_rate=65.3 * RPM)[0]
    prebias, (mplan,) = plan_chain(problem.model, (event,), TARGET)
    return problem, event, prebias, mplan


def _jacobian(final_axes, z_ref, z_out, h=1e-5):
    """d log_{z_out}(final(exp_{z_ref}(u))) / du by central differences (East/North charts)."""
    b_ref, b_out = tangent_basis(z_ref), tangent_basis(z_out)
    probes = np.array([[h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
    r = log_map(z_out, b_out, final_axes(exp_map(z_ref, b_ref, probes)))
    return np.stack([(r[0] - r[1]) / (2 * h), (r[2] - r[3]) / (2 * h)], axis=-1)


def test_restarted_stage_equals_the_full_propagation():
    problem, _ = problem_from_scenario("marecs-a", n_samples=1, seed=0, chunk_size=1, block_size=1)
    model = problem.model
    z0 = model.initial_axis[None]
    z1 = deterministic_final_axes(model.with_revolutions(1), z0)
    rest = model.after_passes(1)
    assert rest.n_revolutions == model.n_revolutions - 1
    # same kicks on the same orbit: round-off only
    assert angle_between(deterministic_final_axes(rest.with_initial_axis(z1[0]), z1), deterministic_final_axes(model, z0)) < 1e-14


def _j2_cowell(t, y):
    """Two-body + J2 acceleration (Vallado, 4th ed., Eq. 8-30), the test oracle for the state at apogee."""
    r = y[:3]
    rn = np.linalg.norm(r)
    k = 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**5
    w = 5.0 * r[2] ** 2 / rn**2
    acc = -MU_EARTH * r / rn**3 + k * r * np.array([w - 1.0, w - 1.0, w - 3.0])
    return np.concatenate([y[3:], acc])


def test_apogee_state_against_a_cowell_integration():
    problem, _ = problem_from_scenario("marecs-a", n_samples=1, seed=0, chunk_size=1, block_size=1)
    epoch, r, v, _ = problem.model.apogee_state(0)
    # the scenario's osculating elements at its epoch (Table 3, M = 0), integrated with J2 to the same epoch
    el = KeplerElements(a=24363e3, e=0.73, i=np.radians(10.565), raan=np.radians(273.7), argp=np.radians(174.8),
                        mean_anomaly=0.0, epoch=np.datetime64("1981-12-20"))
    t = (epoch - np.datetime64("1981-12-20", "ns")) / np.timedelta64(1, "s")
    sol = solve_ivp(_j2_cowell, (0.0, t), np.concatenate(state_vectors(el)), rtol=1e-12, atol=1e-6, method="DOP853")
    # first-order J2 mean/osculating theory: 1.3 km and 0.13 m/s here (J2^2 terms and the mean-motion error)
    assert np.linalg.norm(sol.y[:3, -1] - r) < 3e3
    assert np.linalg.norm(sol.y[3:, -1] - v) < 0.3
    # the J2 short-period terms move the osculating apogee radius 186 km below a (1 + e) of the perigee elements
    assert np.linalg.norm(r) == pytest.approx(np.linalg.norm(sol.y[:3, -1]), abs=3e3)


def test_apogee_is_half_a_period_after_the_perigee():
    problem, _ = problem_from_scenario("marecs-a", n_samples=1, seed=0, chunk_size=1, block_size=1)
    e1, _, _, p1 = problem.model.apogee_state(1)
    _, _, _, p2 = problem.model.apogee_state(2)
    period = (p2.epoch - p1.epoch) / np.timedelta64(1, "s")
    # the mean anomaly runs nearly uniformly: apogee (M = pi) half an anomalistic period after the
    # perigee (M = 0).  With the Sun and Moon (on in marecs-a, issue 10) their part of dM/dt (~2e-6
    # of n) is taken at the perigee for the apogee and half-way for the next perigee: 9e-7 relative
    # measured; bound 2e-6 (with J2 alone the two agree to 1e-9)
    assert (e1 - np.datetime64(p1.epoch, "ns")) / np.timedelta64(1, "s") == pytest.approx(period / 2, rel=2e-6)
    with pytest.raises(ValueError, match="apogee must be an integer >= 0"):
        problem.model.apogee_state(-1)


def test_prebias_of_the_manoeuvre_target(setup):
    problem, event, prebias, mplan = setup
    after = problem.model.after_passes(event.apogee)
    assert angle_between(deterministic_final_axes(after, mplan.target[None])[0], TARGET) < 1e-9
    assert mplan.planned_miss < np.radians(1e-4)
    assert not mplan.checks.sun_violation.any()


def test_execution_term_reproduces_its_linear_analysis(setup):
    problem, event, prebias, mplan = setup
    seq = mplan.sequence
    run = dataclasses.replace(problem, model=mplan.model, spec=DispersionSpec())
    out = run_in_memory(run)
    stats = attitude_statistics(out["outputs/z_final"], out["outputs/status"])
    # linear: endpoint ellipse (along, cross) -> East/North at the target -> drift Jacobian to firing
    along = path_direction_at_end(seq)
    b_path = np.stack([along, np.cross(seq.axes[-1], along)], axis=-1)
    to_en = tangent_basis(mplan.target).T @ b_path
    after = problem.model.after_passes(event.apogee)
    jac = _jacobian(lambda z: deterministic_final_axes(after, z), mplan.target, TARGET)
    cov = jac @ to_en @ endpoint_covariance(seq, event.thrusters, event.errors) @ to_en.T @ jac.T
    assert np.sqrt(stats.total_variance) == pytest.approx(np.sqrt(np.trace(cov)), rel=BUDGET_RTOL)
    assert stats.principal_sigmas[0] == pytest.approx(np.sqrt(np.linalg.eigvalsh(cov)[1]), rel=BUDGET_RTOL)


def test_determination_term_is_carried_through_the_manoeuvre(setup):
    problem, event, prebias, mplan = setup
    p0 = np.radians(0.05) ** 2 * np.array([[1.0, -0.5], [-0.5, 0.6]])
    spec = DispersionSpec(attitude=AttitudeError("covariance", covariance=p0))
    out = run_in_memory(dataclasses.replace(problem, model=mplan.model.without_execution_errors(), spec=spec))
    stats = attitude_statistics(out["outputs/z_final"], out["outputs/status"])
    model = problem.model
    before = model.with_revolutions(event.apogee)
    after = model.after_passes(event.apogee)
    j1 = _jacobian(lambda z: deterministic_final_axes(before, z), model.initial_axis, mplan.predicted_start)
    j2 = _jacobian(lambda z: deterministic_final_axes(after, z), mplan.target, TARGET)
    m = transport_matrix(mplan.predicted_start, mplan.target)
    cov = j2 @ m @ j1 @ p0 @ j1.T @ m.T @ j2.T
    assert np.sqrt(stats.total_variance) == pytest.approx(np.sqrt(np.trace(cov)), rel=BUDGET_RTOL)


def test_results_do_not_depend_on_chunking(setup):
    problem, event, prebias, mplan = setup
    small = dataclasses.replace(problem, model=mplan.model, plan=BlockPlan(3000, 1000, 1))
    large = dataclasses.replace(small, plan=BlockPlan(3000, 1000, 3))
    np.testing.assert_array_equal(run_in_memory(small)["outputs/z_final"], run_in_memory(large)["outputs/z_final"])


def _manoeuvres(*tables):
    """``tables`` validated by the scenario schema (the [[manoeuvre]] array), as the SI records parse_manoeuvres
    receives."""
    from gtoattitude.scenarios.records import build_records

    return build_records(validate({"manoeuvre": list(tables)}, sections=(SECTION_BY_NAME["manoeuvre"],))).manoeuvres


@pytest.mark.parametrize("change, message", [
    ({"apogee": 0}, r"key 'manoeuvre\[0\].apogee': must be in \[1, 1e\+06\], got 0"),
    ({"path": "spiral"}, r"key 'manoeuvre\[0\].path': must be one of 'rhumb', 'great-circle', got 'spiral'"),
    ({"thrust_N": -1.0}, r"key 'manoeuvre\[0\].thrust_N': must be in \(0, inf\) N, got -1.0"),
    ({"colour": 1}, r"unknown key 'manoeuvre\[0\].colour'"),
    ({"sun_aspect_min_deg": 160.0}, r"sun_aspect_max_deg': must be > 'manoeuvre\[0\].sun_aspect_min_deg' = 160.0"),
    ({"earth_sensor_mount_deg": 180.0},
     r"key 'manoeuvre\[0\].earth_sensor_mount_deg': must be in \(0, 180\) deg, got 180.0"),
])
def test_bad_manoeuvre_tables(change, message):
    with pytest.raises(ValueError, match=message):
        _manoeuvres({**TABLE, **change})


def test_missing_keys():
    with pytest.raises(ValueError, match=r"missing required key 'manoeuvre\[0\].isp_s'"):
        _manoeuvres({k: v for k, v in TABLE.items() if k != "isp_s"})


AIM = dict(target_ra_deg=2.0, target_dec_deg=-8.0)


@pytest.mark.parametrize("tables, firing, message", [
    ([{**TABLE, **AIM, "apogee": 2}, {**TABLE, "apogee": 2}], None,
     r"key 'manoeuvre\[1\].apogee': must be > 'manoeuvre\[0\].apogee' = 2 \(tables in order\), got 2"),
    ([TABLE, {**TABLE, "apogee": 2}], None, r"key 'manoeuvre\[0\]': missing required key 'manoeuvre\[0\].target_ra_deg'"),
    ([{**TABLE, **AIM}], None, r"key 'manoeuvre\[0\].target_ra_deg': not allowed in the last table"),
    ([{**TABLE, "target_ra_deg": 2.0}, TABLE], None, r"'manoeuvre\[0\].target_dec_deg' is needed"),
    ([{**TABLE, **AIM}, {**TABLE, "apogee": 3}], {"apogee": 3, "target_ra_deg": 0.0, "target_dec_deg": 0.0},
     r"key 'manoeuvre\[1\].apogee': must be < 'firing.apogee' = 3, got 3"),
])
def test_bad_manoeuvre_chains(tables, firing, message):
    sections = (SECTION_BY_NAME["firing"], SECTION_BY_NAME["manoeuvre"])
    document = {"manoeuvre": tables} | ({"firing": firing} if firing else {})
    with pytest.raises(ValueError, match=message):
        validate(document, sections=sections)


def test_chain_error_names_the_file_line_and_key(tmp_path, capsys):
    from gtoattitude.cli import main

    text = EXAMPLE.read_text() + "\n[[manoeuvre]]\napogee = 1\nthrust_N = 20.0\nlever_arm_m = 0.8\nisp_s = 220.0\n"
    path = tmp_path / "two.toml"
    path.write_text(text)
    line = text.splitlines().index("[[manoeuvre]]", len(EXAMPLE.read_text().splitlines())) + 2
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"two.toml, line {line}, key 'manoeuvre[1].apogee': must be > 'manoeuvre[0].apogee'" in err[0]


@pytest.fixture(scope="module")
def chain():
    """Two manoeuvres on MARECS-A: apogee 1 to a given axis ~3 deg from the predicted one, apogee 2 (the last)
    to the pre-bias for the firing target at apogee 3; execution errors only."""
    problem, _ = problem_from_scenario("marecs-a", n_samples=N, seed=7, chunk_size=65536, block_size=4096)
    model = problem.model
    start = deterministic_final_axes(model.with_revolutions(1), model.initial_axis[None])[0]
    ra, dec = radec_from_unit(start)
    aim = unit_from_radec(ra + np.radians(3.0), dec - np.radians(2.0))
    first = dataclasses.replace(_event(TABLE), target=aim)
    second = dataclasses.replace(_event({**TABLE, "apogee": 2, "phase_sigma_deg": 2.0}))
    prebias, plans = plan_chain(model, (first, second), TARGET)
    return problem, (first, second), prebias, plans


def _event(table):
    return parse_manoeuvres(_manoeuvres(table), angular_momentum=2412.0, spin_rate=65.3 * RPM)[0]


def test_chain_equals_the_single_manoeuvre_planner_called_twice(chain):
    problem, (first, second), prebias, plans = chain
    model = problem.model
    # the first manoeuvre alone, to its given target (a one-manoeuvre chain with an explicit last target)
    _, (one,) = plan_chain(model, (first,), last_target=first.target)
    # the second one alone, planned on the model restarted at apogee 1 from the first sequence's planned end
    rest = model.after_passes(1).with_initial_axis(one.sequence.axes[-1])
    pb2, (two,) = plan_chain(rest, (dataclasses.replace(second, apogee=1),), TARGET)
    for chained, alone in ((plans[0], one), (plans[1], two)):
        assert angle_between(chained.predicted_start, alone.predicted_start) < 1e-14
        assert angle_between(chained.target, alone.target) < 1e-13
        assert chained.sequence.n_pulses == alone.sequence.n_pulses
        np.testing.assert_allclose(chained.sequence.phases, alone.sequence.phases, atol=1e-12)
    assert angle_between(prebias.initial_axis, pb2.initial_axis) < 1e-14
    assert angle_between(plans[0].target, first.target) < 1e-15
    assert plans[0].model.chain[1] is plans[1].model and len(plans[0].model.chain) == 2


def test_chain_flown_nominally_ends_on_the_firing_target(chain):
    problem, events, prebias, plans = chain
    run = dataclasses.replace(problem, model=plans[0].model.without_execution_errors(), spec=DispersionSpec(),
                              plan=BlockPlan(4, 4, 1))
    z = run_in_memory(run)["outputs/z_final"]
    # each sequence ends within its planned miss (chord steps of a rhumb line) of its target; the second one
    # starts from the drift of the first one's planned end, so only its own miss e2 = log_{T2}(end2) reaches
    # firing: log_target(z) = J3 e2 (the pre-bias miss, Newton, is < 1e-9 rad)
    model = problem.model
    e2 = log_map(plans[1].target, tangent_basis(plans[1].target), plans[1].sequence.axes[-1][None])[0]
    j3 = _jacobian(lambda x: deterministic_final_axes(model.after_passes(2), x), plans[1].target, TARGET)
    got = log_map(TARGET, tangent_basis(TARGET), z)
    assert np.linalg.norm(j3 @ e2) > np.radians(1e-6)  # a miss to be predicted
    np.testing.assert_allclose(got, np.broadcast_to(j3 @ e2, got.shape), atol=2e-9)
    assert plans[0].sequence.length > np.radians(2.0) and plans[1].sequence.length > np.radians(2.0)  # real turns


def test_dispersed_end_of_two_manoeuvres_is_the_sum_of_their_covariances(chain):
    problem, (first, second), prebias, plans = chain
    model = problem.model
    out = run_in_memory(dataclasses.replace(problem, model=plans[0].model, spec=DispersionSpec()))
    stats = attitude_statistics(out["outputs/z_final"], out["outputs/status"])

    def endpoint_en(m):  # endpoint ellipse (along, across) -> East/North at the manoeuvre's target
        seq = m.sequence
        along = path_direction_at_end(seq)
        to_en = tangent_basis(m.target).T @ np.stack([along, np.cross(seq.axes[-1], along)], axis=-1)
        return to_en @ endpoint_covariance(seq, m.event.thrusters, m.event.errors) @ to_en.T

    # linear: C1 drifted to apogee 2 (J2), carried open loop to the second target (M2), plus C2, drifted to firing (J3)
    stage2 = model.after_passes(1).with_revolutions(1)
    j2 = _jacobian(lambda z: deterministic_final_axes(stage2, z), first.target, plans[1].predicted_start)
    m2 = transport_matrix(plans[1].predicted_start, plans[1].target)
    j3 = _jacobian(lambda z: deterministic_final_axes(model.after_passes(2), z), plans[1].target, TARGET)
    c = m2 @ j2 @ endpoint_en(plans[0]) @ j2.T @ m2.T + endpoint_en(plans[1])
    cov = j3 @ c @ j3.T
    assert np.sqrt(stats.total_variance) == pytest.approx(np.sqrt(np.trace(cov)), rel=0.05)
    assert stats.principal_sigmas[0] == pytest.approx(np.sqrt(np.linalg.eigvalsh(cov)[1]), rel=0.05)
    assert stats.principal_sigmas[1] == pytest.approx(np.sqrt(np.linalg.eigvalsh(cov)[0]), rel=0.05)
    # both terms matter (neither is below 20 % of the total variance)
    first_only = np.trace(j3 @ m2 @ j2 @ endpoint_en(plans[0]) @ j2.T @ m2.T @ j3.T) / np.trace(cov)
    assert 0.2 < first_only < 0.8


def test_constraint_violations_are_flagged(setup):
    problem, event, prebias, mplan = setup
    # the example path runs at Sun aspect 86.9..87.6 deg and nadir angle 89.7..90.2 deg (Earth radius 8.7 deg)
    tight = dataclasses.replace(event, sun_aspect_limits=(np.radians(30.0), np.radians(87.2)),
                                earth_sensor_mount=np.radians(80.0))
    epoch, r, v, _ = problem.model.apogee_state(event.apogee)
    checks = path_checks(mplan.sequence, tight, epoch, r, v)
    bad = checks.sun_aspect > np.radians(87.2)
    assert bad.any() and not bad.all()
    np.testing.assert_array_equal(checks.sun_violation, bad)
    # |nadir angle - 80 deg| ~ 10 deg exceeds the Earth's 8.7-deg angular radius at 41 960 km everywhere
    assert checks.earth_violation.all()
    assert checks.earth_radius[0] == pytest.approx(np.arcsin(6378.137 / 41962.4), abs=1e-4)


def test_sun_aspect_at_ignition_against_astropy():
    coordinates = pytest.importorskip("astropy.coordinates")
    time = pytest.importorskip("astropy.time")
    problem, _ = problem_from_scenario("marecs-a", n_samples=1, seed=0, chunk_size=1, block_size=1)
    model = problem.model
    conditions = firing_conditions(model, 3, TARGET)
    epoch, r, _, _ = model.apogee_state(3)
    sun = coordinates.get_body_barycentric("sun", time.Time(str(epoch), scale="utc"))
    earth = coordinates.get_body_barycentric("earth", time.Time(str(epoch), scale="utc"))
    to_sun = (sun - earth).get_xyz().to_value("m") - r  # ICRS axes ~ EME2000 (< 0.02 arcsec frame bias)
    expected = np.arccos(np.dot(to_sun / np.linalg.norm(to_sun), TARGET))
    # models/sun.py's low-precision solar series is good to ~0.01 deg (its module docstring)
    assert conditions.sun_aspect == pytest.approx(expected, abs=np.radians(0.01))
    assert not conditions.eclipse and conditions.violations == ()


def test_density_term_reproduces_its_linear_analysis(setup):
    problem, event, prebias, mplan = setup
    model = mplan.model.without_execution_errors()
    spec = DispersionSpec(scalars=(("density_multiplier", LogNormal(median=1.0, sigma_ln=0.3)),))
    out = run_in_memory(dataclasses.replace(problem, model=model, spec=spec))
    stats = attitude_statistics(out["outputs/z_final"], out["outputs/status"])
    # linear: the kick is proportional to the density, so e = g (m - 1) with g by central differences of the
    # nominal propagation through the manoeuvre; var(m) of a log-normal of median 1: e^{s^2} (e^{s^2} - 1)
    h = 1e-3
    inputs = {name: np.full(2, value) for name, value in model.nominal_inputs().items()}
    inputs["density_multiplier"] = np.array([1.0 - h, 1.0 + h])
    inputs[ATTITUDE_OFFSET] = np.zeros((2, 2))
    z = model.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[2])["z_final"]
    d = log_map(TARGET, tangent_basis(TARGET), z)
    g = (d[1] - d[0]) / (2 * h)
    s2 = 0.3**2
    expected = np.linalg.norm(g) * np.sqrt(np.exp(s2) * np.expm1(s2))
    assert np.sqrt(stats.total_variance) == pytest.approx(expected, rel=BUDGET_RTOL)


def test_scenario_check_refuses_an_unreachable_firing_target(tmp_path, capsys):
    """Inclination 0.5 deg at an apogee at -0.79 deg latitude (the example's comment; for an orbit
    of inclination i and argument of latitude u, sin(lat) = sin i sin u): no single burn gets there.
    `scenario check` says so in one line naming the key, as `propagate` (which plans the manoeuvre
    to the pre-bias for that target) would only find out when it runs."""
    from gtoattitude.cli import main

    text = EXAMPLE.read_text()
    assert "target_inclination_deg = 1.0\n" in text
    bad = tmp_path / "unreachable.toml"
    bad.write_text(text.replace("target_inclination_deg = 1.0\n", "target_inclination_deg = 0.5\n"))
    line = bad.read_text().splitlines().index("target_inclination_deg = 0.5") + 1
    assert main(["scenario", "check", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"unreachable.toml, line {line}, key 'firing.target_inclination_deg': target orbit " \
        "(inclination 0.5000 deg) cannot be reached" in err[0], err
    lat = float(re.search(r"latitude ([-+]\d+\.\d+) deg", err[0]).group(1))
    assert lat == pytest.approx(-0.79, abs=0.01)
    nearest = float(re.search(r"nearest reachable: inclination (\d+\.\d+) deg", err[0]).group(1))
    assert nearest == pytest.approx(abs(lat), abs=1e-4)
    assert main(["propagate", str(bad), "-o", str(tmp_path / "x.h5"), "--quiet"]) == 2  # where it used to surface
    assert "cannot be reached" in capsys.readouterr().err
    good = tmp_path / "reachable.toml"
    good.write_text(text)
    assert main(["scenario", "check", str(good)]) == 0
