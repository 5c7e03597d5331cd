"""Telemetry that flies the scenario's [[manoeuvre]]; filters and batch on arcs across the slew.

The case is marecs-a-ses (Sun sensor + two Earth sensors, perigees every 10.45 h from the
epoch) with a [firing] target ~15 deg from the drift and one [[manoeuvre]] at apogee 1: a
269-pulse rhumb line starting 5.23 h after the first pass, inside the 1-9 h contact window, so
data lie on both sides of the slew (Sun aspect 87.6 deg before it, 96.4 deg after).  Execution
errors as in docs/examples/marecs-a-amf.toml (2 % thrust bias: 0.30 deg along the path, 1-sigma).

Independent checks: the Sun aspect after the slew against the geometry of the axis turned by the
planned pulses through the step-by-step reference (``reorientation.apply_pulses``, not the
compiled end kernel the simulator uses); the next pass's kick on the moved axis against the
kick model; the simulator's execution draws against ``reorientation.dispersed_endpoints``; the
covariance against a sample of those draws; the transition of a rigid rotation against its
closed form; NEES over Monte Carlo runs against chi^2 intervals.
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from gtoattitude.cli import main
from gtoattitude.estimation import result as R
from gtoattitude.estimation.config import FilterConfig, InitialEstimate, load_filter_scenario
from gtoattitude.estimation.ekf import run_ekf
from gtoattitude.estimation.engine import FilterProblem, State, manoeuvre_transition
from gtoattitude.estimation.filter_monte_carlo import monte_carlo
from gtoattitude.estimation.filter_runs import run_generators, simulate_truth
from gtoattitude.estimation.kick_map import apply_kick
from gtoattitude.estimation.manoeuvres import KnownManoeuvre, check_chain, during_pulses
from gtoattitude.estimation.measurements import SUN_ASPECT
from gtoattitude.estimation.sensor_arcs import EarthSetup, filter_prior, first_passes, from_telemetry, run_batch, \
    simulate_run
from gtoattitude.estimation.telemetry import TelemetryRows
from gtoattitude.firing.known_manoeuvres import known_manoeuvres
from gtoattitude.firing.operations import nominal_manoeuvres
from gtoattitude.firing.reorientation import apply_pulses, dispersed_endpoints
from gtoattitude.models.tangent_plane import log_map, tangent_basis
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

SLEW = """
[firing]
apogee = 3
target_ra_deg = 12.0
target_dec_deg = -14.0

[[manoeuvre]]
apogee = 1
thrust_N = 20.0
lever_arm_m = 0.8
isp_s = 220.0
path = "rhumb"
max_pulse_deg = 60.0
"""
ERRORS = """thrust_bias_sigma = 0.02
thrust_sigma = 0.05
phase_sigma_deg = 1.0
width_sigma = 0.03
"""
SEED = 3
DEG = np.pi / 180.0


def _write(tmp_path_factory, name, text):
    path = tmp_path_factory.mktemp("slew") / f"{name}.toml"
    path.write_text(load_scenario("marecs-a-ses").text + text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def exact(tmp_path_factory):
    """The slew flown without execution errors."""
    path = _write(tmp_path_factory, "exact", SLEW)
    scenario, fsc = load_filter_scenario(path)
    chain = known_manoeuvres(scenario)
    return scenario, fsc, chain, simulate_truth(scenario, fsc, n_runs=2, seed=SEED, manoeuvres=chain), path


@pytest.fixture(scope="module")
def dispersed(tmp_path_factory):
    scenario, fsc = load_filter_scenario(_write(tmp_path_factory, "dispersed", SLEW + ERRORS))
    return scenario, replace(fsc, smoother=False), known_manoeuvres(scenario)


def test_sun_aspect_after_the_slew_is_the_slewed_axis_geometry(exact):
    scenario, fsc, (m,), truth, _ = exact
    ((plan, _),) = nominal_manoeuvres(scenario)
    seq = plan.sequence
    assert 10.0 < np.degrees(seq.length) < 20.0  # a 15-deg slew
    setup = EarthSetup.from_scenario(scenario)
    meas, _ = simulate_run(truth, fsc, setup, 0, seed=SEED)
    sun_rows = meas.kind == SUN_ASPECT
    before = sun_rows & (meas.times < m.start)
    after = sun_rows & (meas.times > m.end) & (meas.times < truth.pass_times[1])
    assert before.sum() > 100 and after.sum() > 100  # data on both sides of the slew
    z0 = truth.after[0, 0]  # after pass 1, before the slew (the run's own density draw)
    # independent: the planned phases and precession stepped pulse by pulse from that axis
    z1 = apply_pulses(z0, plan.model.sun, seq.phases, np.full(seq.n_pulses, seq.delta))[-1]
    for rows, z in ((before, z0), (after, z1)):
        geometric = np.arccos(np.clip(meas.sun[rows] @ z, -1.0, 1.0))
        # 0.05-deg noise (and 0.1 % outliers of 1 deg): the median residual within 4 sigma / sqrt(n)
        assert abs(np.median(meas.value[rows] - geometric)) < 4 * 0.05 * DEG / np.sqrt(rows.sum())
    jump = np.degrees(np.median(meas.value[after]) - np.median(meas.value[before]))
    assert jump > 5.0  # the simulated aspect follows the slew (87.6 -> 96.4 deg), it does not stay


def test_no_sample_during_the_pulses_and_later_kicks_act_on_the_moved_axis(exact):
    _, _, (m,), truth, _ = exact
    assert m.duration > 200.0  # 269 pulses at 65.3 rpm: 4.1 min
    assert not during_pulses(truth.times, (m,)).any()
    assert (truth.times < m.start).any() and ((truth.times > m.end) & (truth.times < truth.pass_times[1])).any()
    for run in range(truth.n_runs):
        # no execution error: the moved axis is the plan flown from the run's axis after pass 1
        np.testing.assert_allclose(truth.moved[run, 0], m.move(truth.after[run, 0][None])[0], rtol=0, atol=1e-14)
        # pass 2 kicks the moved axis (the kick model at k = 1 times the run's density factor)
        kicked = apply_kick(truth.kicks, 1, truth.moved[run, 0], truth.density_factor[run, 1])[0]
        assert np.degrees(np.arccos(min(1.0, kicked @ truth.after[run, 1]))) < 1e-6
        t_mid = 0.5 * (m.end + truth.pass_times[1])
        np.testing.assert_array_equal(truth.axis_at(run, [t_mid])[0], truth.moved[run, 0])


def test_truth_flies_what_propagate_flies_orbit_push_included(tmp_path_factory):
    """No density variability, no execution error, a 1000-kg spacecraft: the truth's axes after every
    pass are those of ``propagate``'s path (``scenarios.build.run_scenario`` with the manoeuvre and its
    push), and the known orbit follows the push (no jump at the next pass)."""
    base = load_scenario("marecs-a-ses").text
    text = base.replace("sigma_ln = 0.3\n", "sigma_ln = 0.0\n").replace(
        "axial_inertia_kg_m2 = 352.7\n", "axial_inertia_kg_m2 = 352.7\nmass_kg = 1000.0\n") + SLEW
    assert text.count("mass_kg = 1000.0") == 1 and "sigma_ln = 0.0\n" in text
    path = tmp_path_factory.mktemp("push") / "push.toml"
    path.write_text(text, encoding="utf-8")
    scenario, fsc = load_filter_scenario(path)
    (m,) = known_manoeuvres(scenario)
    assert m.impulse is not None and 0.5 < np.linalg.norm(m.impulse[1]) < 1.0  # 0.82 m/s on 1000 kg
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=1, manoeuvres=(m,))
    ((_, move),) = nominal_manoeuvres(scenario)
    setup = build_setup(scenario)
    flown = run_scenario(setup, n_members=1, seed=1, record=("spin_axis_after",), manoeuvres=((1, move, m.impulse),))
    np.testing.assert_allclose(truth.after[0], flown["spin_axis_after"][:, 0], rtol=0, atol=1e-14)
    unpushed = run_scenario(setup, n_members=1, seed=1, record=("spin_axis_after",), manoeuvres=((1, move, None),))
    assert np.abs(truth.after[0] - unpushed["spin_axis_after"][:, 0]).max() > 1e-4  # the push turns the drift
    tp = truth.pass_times[1]
    r = truth.positions_at([tp - 1e-3, tp + 1e-3])[0]
    # the pushed ellipse meets the next pass's (mean elements, no short-period terms: ~0.7 km;
    # the unpushed one misses it by 39 km)
    assert np.linalg.norm(r[1] - r[0]) < 2e3
    assert truth.orbit_times.size == truth.pass_times.size + 2


def test_fly_draws_as_dispersed_endpoints_and_matches_the_covariance(dispersed):
    scenario, _, (m,) = dispersed
    ((plan, _),) = nominal_manoeuvres(scenario)
    n = 4000
    starts = np.broadcast_to(plan.sequence.start, (n, 3))
    flown = m.fly(starts, np.random.default_rng(9))
    reference = dispersed_endpoints(plan.sequence, plan.model.sun, plan.event.thrusters, plan.event.errors, n,
                                    np.random.default_rng(9))
    np.testing.assert_allclose(flown, reference, rtol=0, atol=1e-14)  # the same draws, the same pulses
    B = tangent_basis(m.end_axis)
    d = np.stack([log_map(m.end_axis, B, z) for z in flown])
    sample = np.cov(d.T)
    model = m.tangent_covariance(B)
    # sampling error of a variance from 4000 draws: sqrt(2/4000) = 2.2 %; linearisation ~1 %
    np.testing.assert_allclose(np.linalg.eigvalsh(sample), np.linalg.eigvalsh(model), rtol=0.08)


def test_transition_of_a_rigid_rotation_is_its_closed_form():
    angle = 0.3
    Rz = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    C = np.diag([1e-6, 4e-6, 0.0])
    z = np.array([0.6, 0.0, 0.8])
    m = KnownManoeuvre(1, 100.0, 10.0, lambda a: np.asarray(a) @ Rz.T, lambda a, rng: np.asarray(a) @ Rz.T, C,
                       Rz @ z)
    z1, D = m.transition(z)
    np.testing.assert_allclose(z1, Rz @ z, atol=1e-15)
    np.testing.assert_allclose(D, Rz @ tangent_basis(z), atol=1e-9)  # d(Rz z) = Rz dz
    config = FilterConfig(measurement_sigma=1e-3, estimate_scale_factor=False, estimate_bias=False)
    st = State(config, InitialEstimate(z, np.diag([1e-4, 2e-4]), scale_factor=1.0, bias=0.0))
    F, Q = manoeuvre_transition(st, m)
    B1 = tangent_basis(Rz @ z)
    np.testing.assert_allclose(F[:2, :2], B1.T @ Rz @ tangent_basis(z), atol=1e-9)
    np.testing.assert_allclose(Q[:2, :2], B1.T @ C @ B1, atol=1e-20)
    np.testing.assert_allclose(st.P, F @ np.diag([1e-4, 2e-4]) @ F.T + Q, atol=1e-18)
    np.testing.assert_allclose(st.z, Rz @ z, atol=1e-15)


def test_events_at_one_time_are_pass_then_manoeuvre_then_measurement(exact):
    _, fsc, (m,), truth, _ = exact
    data = type("D", (), {"times": np.array([m.start, m.start + 1.0])})()
    kicks = replace(first_passes(truth.kicks, 1), times=np.array([m.start]))
    time, kind, index = FilterProblem(data, kicks, 0.0, manoeuvres=(m,)).events()
    np.testing.assert_array_equal(kind, [R.PERIGEE, R.MANOEUVRE, R.MEASUREMENT, R.MEASUREMENT])
    np.testing.assert_array_equal(index, [0, 0, 0, 1])


def test_a_manoeuvre_outside_its_arc_is_refused(exact):
    _, _, (m,), truth, _ = exact
    late = replace(m, start=truth.pass_times[1] + 10.0)
    with pytest.raises(ValueError, match=r"manoeuvre 0 \(apogee 1\): its pulses \[.*\] s must lie between pass 1 "
                                         r"and pass 2"):
        check_chain((late,), truth.pass_times)
    with pytest.raises(ValueError, match="apogee must be an integer >= 1, got 0"):
        replace(m, apogee=0)


def test_telemetry_rows_inside_the_pulses_are_refused(exact):
    scenario, fsc, (m,), truth, _ = exact
    rows = TelemetryRows(truth.epoch, np.array([m.start - 60.0, m.start + 10.0, m.end + 5.0]), np.zeros(3, np.int8),
                         ("sun",) * 3, np.radians([87.0, 90.0, 96.0]), "tm.csv", (2, 3, 4))
    with pytest.raises(ValueError, match=r"tm.csv, line 3: the row at [0-9.]+ s from the scenario epoch lies inside a "
                                         r"manoeuvre's pulses, where the axis is moving; 1 such row in all"):
        from_telemetry(truth, rows, fsc, EarthSetup.from_scenario(scenario))


@pytest.fixture(scope="module")
def filtered(dispersed):
    scenario, fsc, chain = dispersed
    earth = EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=6, seed=SEED, manoeuvres=chain, revolutions=2)
    return earth, truth, monte_carlo(scenario, fsc, n_runs=6, seed=SEED, truth=truth, earth=earth)


def test_filter_across_the_slew_is_consistent(filtered):
    _, truth, mc = filtered
    s = mc.summaries["ekf"]
    lo, hi = s.anees_interval
    # 6 runs: chi^2(18)/6 interval [1.37, 5.25] (chi2_interval; seed 3 gives 3.03, 10 runs gave 2.63 in [1.68, 4.70])
    assert lo <= s.anees_mean <= hi
    assert s.n_diverged == 0
    (m,) = truth.manoeuvres
    for run in mc.runs:
        post = run.results["ekf"].posterior
        j = int(np.searchsorted(post.time, truth.pass_times[1])) - 1  # last estimate of the post-slew arc
        assert post.time[j] > m.end
        e = log_map(post.spin_axis[j], tangent_basis(post.spin_axis[j]), run.truth_nodes[j])
        # the post-slew axis recovered: within the 99.9 % ellipse (chi^2(2) 13.8)
        assert e @ np.linalg.solve(post.covariance[j][:2, :2], e) < chi2.ppf(0.999, 2)
        assert np.degrees(np.linalg.norm(e)) < 0.05  # against 0.30 deg of execution error (1-sigma along)


def test_filter_that_ignores_the_slew_is_inconsistent(dispersed, filtered):
    _, fsc, _ = dispersed
    earth, truth, mc = filtered
    run = mc.runs[0]
    config, _ = filter_prior(fsc, earth)
    kicks = replace(truth.kicks, rho_p=truth.kicks.rho_p / run.k_true)
    blind = run_ekf(FilterProblem(run.data, kicks, 0.0), config, run.initial)
    seen = run.results["ekf"]
    k = int(np.searchsorted(blind.posterior.time, truth.pass_times[1])) - 1
    # the data after the slew contradict its axis: gated until the run stops (seed 3: 50 in a row)
    assert blind.status == R.INNOVATION_DIVERGENCE
    assert seen.n_gated < 10
    z = blind.posterior.spin_axis[k]
    e = log_map(z, tangent_basis(z), truth.axis_at(0, [blind.posterior.time[k]])[0])
    # its estimate there is off by the slew (~15 deg), far outside its covariance (seed 3: NEES 8.8e6)
    assert e @ np.linalg.solve(blind.posterior.covariance[k][:2, :2], e) > 1e4
    assert np.degrees(np.linalg.norm(e)) > 5.0


def test_batch_across_the_slew_recovers_the_post_slew_axis(dispersed, filtered):
    _, fsc, _ = dispersed
    earth, truth, _ = filtered
    nees = []
    for run in range(6):
        meas, _ = simulate_run(truth, fsc, earth, run, seed=SEED)
        meas = meas.subset(meas.times < truth.pass_times[1])
        rng = np.random.default_rng(run_generators(SEED, truth.n_runs)[run][1])
        k_true = 1.0 + fsc.sigma_scale_factor0 * rng.standard_normal()  # filter_simulated's draw
        kicks = first_passes(replace(truth.kicks, rho_p=truth.kicks.rho_p / k_true), 1)
        res = run_batch(meas, kicks, fsc, earth, manoeuvres=truth.manoeuvres)
        assert res.status == 0 and "dm_0_1" in res.names
        z = res.axes_after_manoeuvre[0]
        e = log_map(z, tangent_basis(z), truth.moved[run, 0])
        nees.append(e @ np.linalg.solve(res.covariance_after_manoeuvre[0][:2, :2], e))
        assert np.degrees(np.linalg.norm(e)) < 0.05
    lo, hi = chi2.ppf([0.005, 0.995], 2 * len(nees)) / len(nees)
    assert lo <= np.mean(nees) <= hi  # 30 runs on this case gave 1.58 (chi^2(2) mean 2)


def test_batch_and_filter_commands_fly_the_manoeuvre(exact, tmp_path, capsys):
    """The commands on ``exact``'s scenario cut to one revolution: the slew (between pass 1 and pass 2) and data on
    both sides of it are in that arc, as in the batch fits of test_batch_across_the_slew_recovers_the_post_slew_axis
    (the data before pass 2: within 0.05 deg of the moved axis)."""
    path = tmp_path / "exact-1.toml"
    text = exact[4].read_text(encoding="utf-8")
    assert "\nrevolutions = 3\n" in text
    path.write_text(text.replace("\nrevolutions = 3\n", "\nrevolutions = 1\n"), encoding="utf-8")
    assert main(["batch", str(path), "--seed", "2", "-o", str(tmp_path / "b.h5")]) == 0
    printed = capsys.readouterr().out
    line = next(x for x in printed.splitlines() if x.strip().startswith("after manoeuvre 1:"))
    ra = float(line.split("RA ")[1].split(" deg")[0])
    # the slewed axis (planned end RA 12.07 deg; seed 2 gives 12.075), not the pre-slew 358.7
    assert abs(ra - 12.07) < 0.3
    assert main(["filter", str(path), "--seed", "2", "-o", str(tmp_path / "f.h5")]) == 0
    assert "the truth flies 1 [[manoeuvre]] (apogee 1)" in capsys.readouterr().out
