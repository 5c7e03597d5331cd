"""The environmental torques in the filter's truth and model (estimation/torque_drift.py).

The scenario is gto-ariane (250-km perigee: gravity gradient, solar pressure and eddy
currents on) shortened to 8 revolutions, with an initial axis uncertainty of 0.05 deg (with
the built-in 0.5 deg the EKF is not consistent on this orbit even without torques: the axis
is poorly observable from the Sun aspect alone and the linearisation errs).
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad_vec

from gtoattitude.estimation.config import TORQUE_MODES, FilterConfig, build_filter_scenario
from gtoattitude.estimation.filter_monte_carlo import monte_carlo
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.tuning import TuningReport, tuning_report
from gtoattitude.models.gravity_gradient import spin_averaged_torque
from gtoattitude.propagator.orbit.kepler import propagate_kepler, state_vectors
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.propagator.torques.between_passes import TorqueModel, revolution_integrals, torque_step
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario


def _scenario(extra_filter: str = ""):
    text = builtin_text("gto-ariane").replace("revolutions = 20", "revolutions = 8")
    text += f"\n[filter]\nsigma_axis0_deg = 0.05\nsmoother = false\n{extra_filter}\n[tuning]\nruns = 8\n" \
            "measurement_sigma_factors = [1.0]\nsigma_ln_factors = [1.0]\n"
    scenario = parse_scenario(text, "gto-ariane-8")
    return scenario, build_filter_scenario(scenario)


@pytest.fixture(scope="module")
def case():
    scenario, fsc = _scenario()
    return scenario, fsc, simulate_truth(scenario, fsc, n_runs=1, seed=3)


def test_truth_reaches_the_propagators_pre_kick_axis(case):
    scenario, fsc, truth = case
    assert truth.torques is not None and truth.torques.model.enabled == ("gravity_gradient", "solar_pressure",
                                                                         "eddy_current")
    # independent path: the propagator's own loop (compiled torque kernel, its budget record)
    setup = build_setup(scenario)
    h = propagate_ensemble(setup.initial_state(1), setup.model, n_revolutions=setup.n_revolutions,
                           rng=np.random.default_rng(0), record=["spin_axis_before", "torque_delta_z"])
    before = h["spin_axis_before"][:, 0]  # before the pass's torques and kick: the arc's start axis
    dz = h["torque_delta_z"][:, 0].sum(axis=1)
    pre_kick = (before + dz) / np.linalg.norm(before + dz, axis=1, keepdims=True)
    assert np.linalg.norm(dz, axis=1).min() > 1e-5  # the torques move the axis by > 2 mdeg per revolution
    # 1 ms before each pass: the head integral misses < 1e-9 rad of the impulse there
    np.testing.assert_allclose(truth.axis_at(0, truth.pass_times - 1e-3), pre_kick, atol=1e-8)
    # at the pass time itself the truth is the propagator's axis after the kick
    np.testing.assert_allclose(truth.axis_at(0, truth.pass_times), truth.after[0], atol=1e-14)


def test_head_interpolation_against_direct_integrals(case):
    _, _, truth = case
    d = truth.torques
    rng = np.random.default_rng(7)
    arcs = np.repeat(np.arange(1, d.ends.size), 6)
    times = d.starts[arcs] + rng.uniform(0.0, 1.0, arcs.size) * (d.ends - d.starts)[arcs]
    z = np.broadcast_to(d.spin_axis0, (arcs.size, 3))
    H = d.angular_momentum[arcs]
    interp = d.delta_h(d.head_at(times, arcs), z, H)
    # direct: the whole arc minus the tail from t, both from revolution_integrals at the exact arc lengths
    orbits = d.orbits[arcs]
    whole = torque_step(d.model, revolution_integrals(d.model, orbits, 1.0), z, H)
    tail = torque_step(d.model, revolution_integrals(d.model, orbits, (d.ends[arcs] - times) / d.periods[arcs]), z, H)
    direct = sum(whole.delta_h.values()) - sum(tail.delta_h.values())
    # linear interpolation between nodes (GG worst near perigee, measured 0.5 %), and the solar-pressure
    # head on the whole arc's Sun direction (0.8 % of the SRP part, which is 1/15 of the total here)
    assert np.abs(interp - direct).max() < 1e-2 * np.abs(direct).max()


def test_gravity_gradient_drift_against_quadrature(case):
    """GG head from perigee to a time of the arc vs brute-force quadrature of the spin-averaged torque (GG1)."""
    scenario, _, truth = case
    d = truth.torques
    gg = TorqueModel(d.model.axial_inertia, d.model.transverse_inertia)
    a = 3  # the arc from pass 2 to pass 3, on the osculating ellipse of pass 3
    el = d.orbits[a:a + 1]
    z = d.spin_axis0
    T_kepler = float(2.0 * np.pi / np.sqrt(gg.mu / el.a[0] ** 3))
    to_kepler = T_kepler / d.periods[a]  # the drift maps arc time to mean anomaly with the pass spacing

    def torque(tau):  # tau: Keplerian time from the arc's closing perigee, s
        r, _ = state_vectors(propagate_kepler(el, np.array([tau])))
        return spin_averaged_torque(r, z[None], axial_inertia=gg.axial_inertia,
                                    transverse_inertia=gg.transverse_inertia)[0]

    for frac in (0.05, 0.5, 0.9):
        t = d.starts[a] + frac * (d.ends[a] - d.starts[a])
        head = torque_step(gg, d.head_at([t], [a]), z[None], d.angular_momentum[a:a + 1]).delta_h["gravity_gradient"]
        tau1, tau = -T_kepler, (t - d.ends[a]) * to_kepler
        split = min(tau1 + 1800.0, tau)  # the perigee peak (~10 min wide) in its own interval
        brute = quad_vec(torque, tau1, split, epsabs=1e-9)[0] + quad_vec(torque, split, tau, epsabs=1e-9)[0]
        # at frac 0.5 (a table node) they agree to 1e-15; between nodes the linear interpolation errs
        # by 0.26 % (frac 0.05, near the perigee peak) and 0.14 % (0.9)
        np.testing.assert_allclose(head[0], brute, rtol=0, atol=5e-3 * np.abs(brute).max())


def test_filter_drift_steps_add_up_to_the_truth(case):
    """The filter's per-event steps (EventDrift, as the engine applies them) follow the truth's (TD1)."""
    _, _, truth = case
    meas = truth.times[::40]
    time = np.concatenate([truth.pass_times, meas])
    is_pass = np.concatenate([np.ones(truth.pass_times.size, bool), np.zeros(meas.size, bool)])
    order = np.lexsort((~is_pass, time))  # a pass before a measurement at the same time, as in the engine
    time, is_pass = time[order], is_pass[order]
    steps = truth.torques.along(time, is_pass, 0.0)
    z, worst, p = truth.spin_axis0.copy(), 0.0, 0
    for j in range(1, time.size + 1):
        dz = steps.increment(j, z)
        z = z + dz - (dz @ z) * z  # the tangent step of engine._torque_drift, to first order
        z /= np.linalg.norm(z)
        if is_pass[j - 1]:
            worst = max(worst, np.abs(z - truth.axis_at(0, [time[j - 1] - 1e-3])[0]).max())
            z, p = truth.after[0, p].copy(), p + 1  # the true kick
        else:
            worst = max(worst, np.abs(z - truth.axis_at(0, [time[j - 1]])[0]).max())
    # successive tangent steps vs one step from the arc start: O(|Delta z|^2) ~ 1e-7 rad (drift ~5e-4 rad)
    assert p == truth.pass_times.size and worst < 1e-6


def test_batch_arc_model_follows_the_truth_with_the_torques(case):
    """The batch's axis at every sample (estimation/batch.py, TD1 along the arcs, kicks on the turned axis)
    at the true parameters equals the simulated truth's; without the torques it misses by their drift."""
    from gtoattitude.estimation import batch as B
    from gtoattitude.estimation import measurements as M

    _, fsc, truth = case
    z = truth.axis_at(0, truth.times)
    meas = M.simulate_set(truth.times, z, truth.sun, truth.r_sat, truth.pole, truth.eclipse, fsc.sensor, (),
                          rng=np.random.default_rng(1))
    config = B.BatchConfig(factor_mean=1.0, factor_variance=0.04)
    p = np.zeros(2 + truth.pass_times.size)  # d = 0 (z_ref = the true axis), df_i = f_i - 1; k held at 1
    p[2:] = truth.density_factor[0] - 1.0
    layout = M.BiasLayout.for_sensors(())
    truth_z = truth.axis_at(0, meas.times)
    miss = {}
    for name, torques in (("with", truth.torques), ("without", None)):
        model = B._Model(meas, truth.kicks, layout, replace(config, estimate_scale_factor=False), truth.spin_axis0,
                         1.0, torques)
        chain, _ = model.chain(p)
        axes = chain[model.segment] if torques is None else model._turned(model._meas_head, chain[model.segment],
                                                                          model.segment)
        miss[name] = np.abs(axes - truth_z).max()
    # measured: 4.4e-9 rad more after each pass (the same after-pass offset as the chain's axes against the
    # propagator's, kick model against the propagator's kick on the turned axis), 3.5e-8 rad after 8 passes
    assert miss["with"] < 1e-7
    assert miss["without"] > 1e-5  # the torques' drift over the arcs (> 2 mdeg per revolution)


def test_torque_mode_bad_input():
    with pytest.raises(ValueError, match="torques must be one of 'model', 'noise', 'ignore', got 'off'"):
        FilterConfig(measurement_sigma=1e-3, torques="off")
    with pytest.raises(ValueError, match="filter.torques"):
        _scenario('torques = "sometimes"')


def test_tuning_text_shows_the_torque_modes():
    report = TuningReport("ekf", 8, np.array([1.0]), np.array([1.0]), np.ones((1, 1)), np.ones((1, 1)),
                          np.ones((1, 1)), np.ones((1, 1)), (0.5, 1.5), TORQUE_MODES, np.array([1.0, 1.2, 9.0]),
                          np.ones(3), np.ones(3), np.array([0.04, 0.05, 0.08]), 0.0068)
    lines = report.to_text().splitlines()
    assert "RMS Delta z per revolution 0.0068 deg" in lines[-5] and lines[-4].split()[0] == "torques"
    rows = {line.split()[0]: line for line in lines[-3:]}
    assert set(rows) == set(TORQUE_MODES)
    # '*' marks an ANEES inside the interval [0.5, 1.5]
    assert "*" in rows["model"] and "*" in rows["noise"] and "*" not in rows["ignore"]


@pytest.mark.slow
def test_ignoring_the_torques_is_inconsistent():
    """ANEES with torques ignored is above its 95 % interval; modelled or as noise, inside it.

    8 runs of 8 revolutions (~4100 scheduled Sun-aspect samples each, EKF); the torques move the
    axis by 0.0025-0.0079 deg per revolution and ~0.03 deg within it, several sigma of the
    estimate along its best-determined direction.
    """
    scenario, fsc = _scenario()
    truth = simulate_truth(scenario, fsc, n_runs=8, seed=11)
    stats = {}
    for mode in TORQUE_MODES:
        s = monte_carlo(scenario, fsc, n_runs=8, seed=11, config=replace(fsc.filter, torques=mode), methods=("ekf",),
                        truth=truth).summaries["ekf"]
        stats[mode] = (s.anees_mean, np.degrees(s.rms_axis_error))
        lo, hi = s.anees_interval
    assert stats["ignore"][0] > hi, stats
    for mode in ("model", "noise"):
        assert lo <= stats[mode][0] <= hi, (mode, stats)
    # measured: ANEES ignore 8.38, model 3.31, noise 2.67 in [1.55, 4.92]; the RMS errors (0.041, 0.041,
    # 0.037 deg) are those of the poorly observed direction and barely differ over 8 revolutions


@pytest.mark.slow
def test_tuning_report_compares_the_torque_modes():
    # marecs-a (3 passes; gravity gradient, solar pressure and a 1 A m^2 dipole on), a 1 x 1 grid, 2 runs
    text = builtin_text("marecs-a") + ("\n[tuning]\nruns = 2\nmeasurement_sigma_factors = [1.0]\n"
                                       "sigma_ln_factors = [1.0]\n")
    scenario = parse_scenario(text, "marecs-a-tuning")
    report = tuning_report(scenario, build_filter_scenario(scenario), seed=5, method="ekf")
    assert report.torque_modes == TORQUE_MODES
    # the grid point runs the default mode, "model", on the same truths
    assert report.torque_anees[TORQUE_MODES.index("model")] == pytest.approx(report.anees[0, 0], rel=1e-12)
    assert np.all(np.isfinite(report.torque_anees)) and 1e-4 < report.torque_delta_z_deg < 1e-2
    assert "environmental torques" in report.to_text()
