"""The closed loop (firing/closed_loop.py, firing/trims.py): determinations, per-member trims, linear covariance.

Each formula against an independent computation: the 2-D Gaussian quantile against closed forms
(Rayleigh, Rice, folded normal) and a 2e6-draw sampling; the vectorised trims against
``reorientation.plan_sequence`` / ``apply_pulses`` one member at a time; the arc's information
matrix against central differences of the measurement model's values; and the done-when: the
closed-loop Monte Carlo of spinner-leop-loop against the linear covariance analysis.
"""


import numpy as np
import pytest
from scipy import stats

from gtoattitude.firing.closed_loop import (arc_geometry, arc_information, campaign_chain, check_chain,
                                            delta_v_penalty, offset_probability, offset_quantile,
                                            parse_determinations, quantile_error)
from gtoattitude.firing.reorientation import (ExecutionErrors, Thrusters, apply_pulses, plan_sequence,
                                              precession_per_pulse)
from gtoattitude.firing.trims import fly_trims, plan_trims
from gtoattitude.models.tangent_plane import exp_map, tangent_basis
from gtoattitude.models.vectors import unit_from_radec
from gtoattitude.scenarios.loader import load_scenario, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError

RPM = np.pi / 30.0
SUN = unit_from_radec(np.radians(178.0), np.radians(0.5))
TARGET = unit_from_radec(np.radians(247.94), np.radians(-7.45))
THRUSTERS = Thrusters(thrust=20.0, lever_arm=1.0, isp=220.0, angular_momentum=2600.0 * 100.0 * RPM,
                      spin_rate=100.0 * RPM, max_pulse_angle=np.radians(90.0))


# ----------------------------------------------------------------------------------------------
# The quantile of |x|, x ~ N(m, C)
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("p", [0.5, 0.9, 0.99])
def test_equal_sigmas_give_the_rayleigh_quantile(p):
    sigma = 1.3e-3
    assert offset_quantile(p, sigma**2 * np.eye(2)) == pytest.approx(sigma * np.sqrt(-2.0 * np.log(1.0 - p)),
                                                                     rel=1e-9)


def test_a_mean_offset_gives_the_rice_quantile():
    sigma, mean = 2e-3, np.array([3e-3, -1.5e-3])
    rice = stats.rice.ppf(0.99, np.hypot(*mean) / sigma, scale=sigma)
    assert offset_quantile(0.99, sigma**2 * np.eye(2), mean) == pytest.approx(rice, rel=1e-7)


def test_one_zero_sigma_gives_the_folded_normal_quantile():
    cov = np.array([[4e-6, 0.0], [0.0, 0.0]])
    assert offset_quantile(0.99, cov) == pytest.approx(2e-3 * stats.norm.ppf(0.995), rel=1e-8)


def test_unequal_sigmas_against_two_million_draws():
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    cov = rot @ np.diag([6e-2**2, 6e-3**2]) @ rot.T
    mean = np.array([5e-3, 2e-3])
    x = np.random.default_rng(11).multivariate_normal(mean, cov, size=2_000_000)
    r = np.hypot(*x.T)
    for p in (0.5, 0.99):
        q = offset_quantile(p, cov, mean)
        # the sampled quantile's standard error (rank interval) is ~0.1 % here; 4 of them
        assert q == pytest.approx(np.quantile(r, p), abs=4 * quantile_error(r, p))
        assert offset_probability(q, cov, mean) == pytest.approx(p, abs=1e-9)


def test_the_penalty_is_the_velocity_error_of_the_turned_burn():
    # |V u - V u0| for u turned theta from u0, computed from the vectors
    theta, v = np.radians(0.16), 499.3
    u0, u = np.array([1.0, 0.0, 0.0]), np.array([np.cos(theta), np.sin(theta), 0.0])
    assert delta_v_penalty(theta, v) == pytest.approx(np.linalg.norm(v * (u - u0)), rel=1e-12)


def test_quantile_error_of_normal_samples_matches_the_asymptotic_formula():
    # sqrt(p (1 - p) / N) / f(q) for |N(0, 1)|: f = 2 phi(q)
    x = np.abs(np.random.default_rng(3).standard_normal(200_000))
    q = stats.norm.ppf(0.995)
    assert quantile_error(x, 0.99) == pytest.approx(np.sqrt(0.99 * 0.01 / x.size) / (2 * stats.norm.pdf(q)), rel=0.1)


# ----------------------------------------------------------------------------------------------
# Trims member by member
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", ["rhumb", "great-circle"])
def test_trims_are_plan_sequence_member_by_member(path):
    b = tangent_basis(TARGET)
    starts = exp_map(TARGET, b, np.radians([[3.0, 0.4], [-1.0, 2.0], [0.02, -0.01], [0.5, -2.5]]))
    plans = plan_trims(starts, TARGET, SUN, THRUSTERS, path)
    ends = fly_trims(starts, plans, SUN, THRUSTERS, ExecutionErrors(), None)
    for i, start in enumerate(starts):
        seq = plan_sequence(start, TARGET, SUN, THRUSTERS, path)
        n = seq.n_pulses
        assert plans.counts[i] == n
        assert plans.delta[i] == pytest.approx(seq.delta, rel=1e-12)
        assert plans.width[i] == pytest.approx(seq.pulse_width, rel=1e-12)
        np.testing.assert_allclose(plans.phases[i, :n], seq.phases, atol=1e-9)
        np.testing.assert_allclose(ends[i], seq.axes[-1], atol=1e-12)


def test_trim_errors_follow_the_drawn_errors_pulse_by_pulse():
    errors = ExecutionErrors(thrust_bias=0.02, thrust_noise=0.05, phase_noise=np.radians(1.0), width_noise=0.03)
    starts = exp_map(TARGET, tangent_basis(TARGET), np.radians([[2.0, 0.5], [-0.7, 1.1]]))
    plans = plan_trims(starts, TARGET, SUN, THRUSTERS)
    ends = fly_trims(starts, plans, SUN, THRUSTERS, errors, np.random.default_rng(8))
    rng = np.random.default_rng(8)  # the same draws, in the documented order, flown by apply_pulses
    n, k = plans.phases.shape
    bias = errors.thrust_bias * rng.standard_normal(n)
    e_f, e_w, e_p = (rng.standard_normal((n, k)) for _ in range(3))
    for i in range(n):
        m = plans.counts[i]
        thrust = THRUSTERS.thrust * (1.0 + bias[i] + errors.thrust_noise * e_f[i, :m])
        width = plans.width[i] * (1.0 + errors.width_noise * e_w[i, :m])
        deltas = precession_per_pulse(thrust, THRUSTERS.lever_arm, width, THRUSTERS.spin_rate,
                                      THRUSTERS.angular_momentum)
        axes = apply_pulses(starts[i], SUN, plans.phases[i, :m] + errors.phase_noise * e_p[i, :m], deltas)
        np.testing.assert_allclose(ends[i], axes[-1], atol=1e-12)


# ----------------------------------------------------------------------------------------------
# Determinations: the arc's information, the schema and the checks
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def loop():
    from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

    scenario = load_scenario("spinner-leop-loop")
    return scenario, ScenarioEnsembleModel.from_scenario(scenario)


@pytest.fixture(scope="module")
def loop_nominal(leop_loop):
    """spinner-leop-loop's (setup, nominal campaign plan), as ``first_burn_target`` solves them when not given.

    The tests' edits of its ``[[determination]]`` leave the burns alone, so the plan is solved once
    and handed to ``check_chain`` (as ``scenario check`` hands it the plan it solved).
    """
    return leop_loop[1], leop_loop[3]  # conftest: plan_campaign on build_setup's setup


def test_the_information_matrix_is_that_of_finite_differences_of_the_measurements(loop):
    from gtoattitude.estimation.config import build_filter_scenario
    from gtoattitude.estimation.measurements import BiasLayout, predict, simulate_set
    from gtoattitude.estimation.sensor_arcs import EarthSetup
    from gtoattitude.models.earth import pole_of_date
    from gtoattitude.models.sun import in_eclipse, sun_direction_from_satellite

    scenario, model = loop
    det = parse_determinations(scenario.determinations)[0]
    sensor = build_filter_scenario(scenario).sensor
    earth = EarthSetup.from_scenario(scenario).sensors
    arc = arc_geometry(model, det, 2, sensor.sample_interval, scenario.where)
    assert len(arc.epochs) == 241  # 4 h, one sample a minute
    z = TARGET
    info, counts = arc_information(arc, z, sensor, earth)
    assert counts["sun_aspect"] == 241 and counts["chord_width"] == counts["dihedral"] > 50  # the Earth is seen
    # central differences of the modelled values (not their Jacobians) along the tangent basis
    m, b, h = len(arc.epochs), tangent_basis(z), 1e-6
    sun = sun_direction_from_satellite(arc.r, arc.epochs)
    meas = simulate_set(np.arange(m, dtype=float), np.broadcast_to(z, (m, 3)), sun, arc.r, pole_of_date(arc.epochs),
                        in_eclipse(arc.r, arc.epochs), sensor, earth, rng=np.random.default_rng(0))
    layout = BiasLayout.for_sensors(meas.earth_sensors)
    cols = []
    for d in (np.array([h, 0.0]), np.array([0.0, h])):
        up = predict(meas, np.broadcast_to(exp_map(z, b, d), (len(meas), 3)), layout)
        down = predict(meas, np.broadcast_to(exp_map(z, b, -d), (len(meas), 3)), layout)
        cols.append((up.value - down.value) / (2 * h))
    usable = predict(meas, np.broadcast_to(z, (len(meas), 3)), layout).usable
    jac = np.column_stack(cols)[usable] / meas.sigma[usable, None]
    np.testing.assert_allclose(info, jac.T @ jac, rtol=1e-5)
    sun_only, _ = arc_information(arc, z, sensor, earth, sensors=("sun",))
    assert np.linalg.eigvalsh(sun_only)[0] < 1e-7 * np.linalg.eigvalsh(sun_only)[1]  # one cone: unobservable


def _with(scenario, old: str, new: str, *more):
    text = scenario.text
    for a, b in ((old, new),) + tuple(zip(more[::2], more[1::2])):
        assert a in text
        text = text.replace(a, b)
    return parse_scenario(text, "loop.toml")


def test_a_determination_must_serve_a_manoeuvre_after_the_first(loop):
    scenario, _ = loop
    with pytest.raises(ScenarioError, match=r"loop.toml, line \d+.*determination\[0\].apogee.*after the first"):
        _with(scenario, "[[determination]]\napogee = 3", "[[determination]]\napogee = 2")
    with pytest.raises(ScenarioError, match=r"determination\[0\].end_h.*must be > .*start_h"):
        _with(scenario, "end_h = 10.0", "end_h = 5.0")


@pytest.mark.parametrize("old, new, message", [
    # tests/test_faults.py's row limits:check-determination-arc-after-its-manoeuvre (slow) makes the same edit
    # and finds the same line through `scenario check`
    ("end_h = 10.0", "end_h = 11.0", r"end_h.*must be <= 10\.476 h"),
    ("start_h = 6.0", "start_h = 4.0", r"start_h.*must be >= 5\.2\d* h .*last perigee"),
    ("end_h = 10.0", "end_h = 10.0\nsensors = [\"sun\"]", r"determination\[0\].*unobservable"),
    ("end_h = 10.0", "end_h = 10.0\nsensors = [\"moon\"]", r"sensors.*one of sun, earth, got 'moon'"),
])
def test_scenario_check_refuses_an_arc_that_does_not_fit(loop, loop_nominal, old, new, message):
    from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

    scenario = _with(loop[0], old, new)
    with pytest.raises(ScenarioError, match=message):
        check_chain(scenario, ScenarioEnsembleModel.from_scenario(scenario), *loop_nominal)


def test_a_given_sigma_is_the_determination_and_the_check_prints_it(loop, loop_nominal):
    from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

    scenario = _with(loop[0], "end_h = 10.0", "end_h = 10.0\nsigma_deg = 0.02")
    text = check_chain(scenario, ScenarioEnsembleModel.from_scenario(scenario), *loop_nominal)
    assert text == "; determination at apogee 3: 0.0200/0.0200 deg"


def test_manoeuvres_beside_burns_must_come_before_the_first_burn(loop):
    with pytest.raises(ScenarioError, match=r"manoeuvre\[1\].apogee.*before the first burn.*got 4"):
        _with(loop[0], "[[manoeuvre]]\napogee = 3", "[[manoeuvre]]\napogee = 4", "[[determination]]\napogee = 3",
              "[[determination]]\napogee = 4")


# ----------------------------------------------------------------------------------------------
# The campaign hook
# ----------------------------------------------------------------------------------------------


def test_the_first_burn_is_flown_from_the_given_axes(leop):
    from gtoattitude.firing.campaign_plan import BurnErrors, plan_campaign_montecarlo
    from gtoattitude.montecarlo.sampling import attitude_offset_of

    scenario, setup, campaign, nominal = leop
    direction = nominal.records[0].direction
    offsets = np.radians([[0.1, 0.0], [0.0, -0.05], [0.03, 0.04]])
    axes = exp_map(direction, tangent_basis(direction), offsets)
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=3, seed=1, errors=BurnErrors(),
                                  dispersions={}, nominal=nominal, first_axes=axes)
    first = mc.burns[0]
    np.testing.assert_allclose(first.axis, axes, atol=1e-15)
    np.testing.assert_allclose(first.carried, offsets, atol=1e-12)
    # no pointing error: the thrust is the commanded direction moved by the carried offset
    np.testing.assert_allclose(attitude_offset_of(direction, first.direction), offsets, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# The done-when: closed-loop Monte Carlo against the linear covariance analysis
# ----------------------------------------------------------------------------------------------

N_MEMBERS = 10_000


@pytest.mark.slow
def test_closed_loop_monte_carlo_agrees_with_the_linear_covariance_analysis(loop):
    from gtoattitude.firing.campaign import parse_campaign, plan_campaign
    from gtoattitude.scenarios.build import build_setup

    scenario, _ = loop
    setup = build_setup(scenario)
    nominal = plan_campaign(parse_campaign(scenario), setup)
    chain = campaign_chain(scenario, setup, nominal, n_members=N_MEMBERS, seed=20)
    mc, linear = chain.closed, chain.linear
    for p in (0.5, 0.99):
        # the Monte Carlo's standard error is well under the 10 % allowed (measured 1.1 % at 50 %, 1.8 % at 99 %);
        # measured MC / linear: 0.983 (50 %), 1.020 (99 %), docs/design/firing-chain.md
        assert mc.cone_error[p] < 0.04 * mc.cone[p]
        assert mc.cone[p] == pytest.approx(linear.cone[p], rel=0.10)
        assert mc.penalty[p] == pytest.approx(linear.penalty[p], rel=0.10)
    # the covariances too: the principal sigmas within 5 %
    np.testing.assert_allclose(np.sqrt(np.linalg.eigvalsh(mc.covariance)), np.sqrt(np.linalg.eigvalsh(linear.covariance)),
                               rtol=0.05)
    # and the closed loop does what it is for: the trim after the determination removes the slew's error
    assert np.degrees(mc.cone[0.99]) < 0.25 < np.degrees(chain.open.cone[0.99])
    # the open chain (the slew's errors carried to the burn: Gaussian, the bias times a fixed length) too
    for p in (0.5, 0.99):
        assert chain.open.cone_error[p] < 0.04 * chain.open.cone[p]
        assert chain.open.cone[p] == pytest.approx(chain.open_linear.cone[p], rel=0.05)


# ----------------------------------------------------------------------------------------------
# The pulses' push on the chain's orbit
# ----------------------------------------------------------------------------------------------


def test_the_pushed_chain_raises_the_perigee_by_the_two_body_amount_and_still_hits_the_target(loop, loop_nominal):
    from gtoattitude.firing.closed_loop import first_burn_target
    from gtoattitude.firing.manoeuvre import parse_manoeuvres, plan_chain
    from gtoattitude.firing.planning import deterministic_final_axes
    from gtoattitude.firing.reorientation import impulse_centre, net_delta_v
    from gtoattitude.models.vectors import angle_between
    from gtoattitude.propagator.orbit.kepler import elements_from_state, propagate_kepler, state_vectors

    scenario, model = loop
    passes, direction, _ = first_burn_target(scenario, *loop_nominal)
    chain_model = model.with_revolutions(passes)
    events = parse_manoeuvres(scenario.manoeuvres, angular_momentum=model.setup.angular_momentum,
                              spin_rate=100.0 * RPM)
    _, plain = plan_chain(chain_model, events, direction)
    prebias, pushed = plan_chain(chain_model, events, direction, push_mass=2000.0)
    slew = pushed[0]
    # two-body: the osculating apogee state moved to the mean pulse centre, with and without the slew's Delta v
    epoch, r, v, _ = chain_model.apogee_state(2)
    centre = impulse_centre(slew.sequence, slew.event.thrusters.spin_rate)
    moved = propagate_kepler(elements_from_state(r, v, epoch), np.array([centre]))
    r1, v1 = (x[0] for x in state_vectors(moved))
    dv = net_delta_v(slew.sequence, slew.event.thrusters, 2000.0)
    assert np.linalg.norm(dv) == pytest.approx(4.50, abs=0.01)
    rp = [el.a * (1 - el.e) for el in (elements_from_state(r1, v1 + d, moved.epoch[0]) for d in (0.0 * dv, dv))]
    expected = float(rp[1] - rp[0])  # ~ +41 km: the slew pushes along the apogee velocity
    after = [p[0].model.after.before.setup.elements for p in (plain, pushed)]
    raised = float(after[1].a * (1 - after[1].e) - after[0].a * (1 - after[0].e))
    assert raised == pytest.approx(expected, rel=0.02)
    # the pre-bias, solved again on the pushed stage, still takes the nominal axis to the first burn's attitude
    last = pushed[-1].model.after
    end = deterministic_final_axes(last, last.initial_axis[None])[0]
    assert float(angle_between(end, direction)) < 1e-8
    assert prebias.miss < 1e-8


def test_the_campaign_flies_the_chains_pushes_and_spends_their_propellant(leop_loop, monkeypatch):
    """``chain_pushes`` -> ``plan_campaign(pushes=)`` and ``fly_members``: the orbit at burn 1 raised by the
    pulses as two-body vis-viva says, the mass less the pulses' propellant, members without errors the nominal.

    ``chain_pushes`` on the session's spinner-leop-loop (conftest.leop_loop) begins with ``nominal_chain`` on its
    nominal campaign: that call is served from the session's solve of it."""
    from gtoattitude.constants import MU_EARTH
    from gtoattitude.firing import closed_loop
    from gtoattitude.firing.campaign import coast, osculating_state, plan_campaign
    from gtoattitude.firing.campaign_plan import BurnErrors, plan_campaign_montecarlo
    from gtoattitude.firing.closed_loop import chain_pushes
    from gtoattitude.firing.retarget import Retargeting
    from gtoattitude.propagator.ephemeris import advance

    scenario, setup, campaign, plain, plans = leop_loop
    real, served = closed_loop.nominal_chain, []

    def nominal_chain(sc, s, nominal):
        if sc is scenario and s is setup and nominal is plain:
            served.append(nominal)
            return plans
        return real(sc, s, nominal)

    monkeypatch.setattr(closed_loop, "nominal_chain", nominal_chain)
    pushes = chain_pushes(scenario, setup, plain)
    assert served == [plain]
    assert [p.passes for p in pushes] == [2, 3]  # the slew and the trim, at their apogees
    assert np.linalg.norm(pushes[0].delta_v) == pytest.approx(4.50, abs=0.01)  # the slew's, as the chain's test
    pushed = plan_campaign(campaign, setup, pushes)
    spent = sum(p.propellant for p in pushes)
    assert pushed.records[0].mass_before == pytest.approx(campaign.mass.wet_mass - spent, abs=1e-9)
    assert pushed.records[1].mass_before < plain.records[1].mass_before
    # the loop's mean a before burn 1 with and without the pushes, against vis-viva at each impulse:
    # 1/a' = 2/r - |v + dv|^2 / mu on the unpushed orbit (the second push on the first's orbit: a 1e-4 effect)
    before = plain.records[0].passes_before
    kwargs = dict(rng=np.random.default_rng(0), end_epoch=setup.end_epoch)
    a0 = coast(setup.initial_state(1), setup.model, before, **kwargs)[0].elements.a[0]
    state1, spent1 = coast(setup.initial_state(1), setup.model, before, pushes=pushes, **kwargs)
    assert spent1 == pytest.approx(spent, abs=1e-12)
    expected = 0.0
    for p in pushes:
        at = coast(setup.initial_state(1), setup.model, p.passes, **kwargs)[0].elements
        r, v = osculating_state(advance(at, (p.epoch - at.epoch) / np.timedelta64(1, "s"), setup.model),
                                setup.model)
        a_before = 1.0 / (2.0 / np.linalg.norm(r) - np.sum(v**2) / MU_EARTH)
        a_after = 1.0 / (2.0 / np.linalg.norm(r) - np.sum((v + p.delta_v) ** 2) / MU_EARTH)
        expected += float(a_after - a_before)
    assert abs(expected) > 1e3  # kilometres: a push the test can see
    assert float(state1.elements.a[0] - a0) == pytest.approx(expected, rel=0.02)
    # members without errors fly the pushed nominal (fly_members applies the same pushes)
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=2, seed=5, errors=BurnErrors(),
                                  nominal=pushed, retargeting=Retargeting())
    burn = mc.burns[0]
    assert np.max(np.abs(burn.osculating.a - pushed.records[0].osculating.a)) < 1e-3  # m
    assert np.allclose(burn.mass_after, pushed.records[0].mass_after, atol=1e-9, rtol=0)
