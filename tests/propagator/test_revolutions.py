"""The revolution loop: against a pass-by-pass re-computation, J2 drift, stops, randomness, vectorization."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.constants import R_EARTH
from gtoattitude.models.atmosphere import ExponentialAtmosphere
from gtoattitude.models.earth import geodetic_from_eci
from gtoattitude.models.variability import DensityVariability
from gtoattitude.propagator.orbit import j2
from gtoattitude.propagator.kick.co_rotation import EARTH_ROTATION
from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients
from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame, perigee_position
from gtoattitude.propagator.loop.revolutions import RECORD_FIELDS, propagate_ensemble
from gtoattitude.propagator.loop.state import ACTIVE, END_EPOCH, REENTERED, EnsembleState
from gtoattitude.scenarios.build import BLOCK_MEMBERS, build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

TIGHT = dict(rtol=1e-12, atol=1e-14)  # same operations in another order: rounding only


@pytest.fixture(scope="module")
def marecs():
    # the loop's mechanics with J2 alone; with the Sun and Moon: tests/propagator/test_luni_solar.py.  The FMF loop
    # alone: the environmental torques between passes (on in marecs-a.toml) are tested in
    # tests/propagator/test_torques.py and test_revolutions_torques.py
    setup = build_setup(load_scenario("marecs-a"))
    none_on = dataclasses.replace(setup.torques, transverse_inertia=None, solar_pressure=None, residual_dipole=0.0)
    return dataclasses.replace(setup, model=dataclasses.replace(setup.model, luni_solar=False, torques=none_on),
                               torques=none_on)


def _rng(seed=0):
    return np.random.default_rng(seed)


def test_history_equals_pass_by_pass_kicks(marecs):
    """An independent scalar loop (J2 mean motion, mean -> osculating, kick per pass) gives the same axes."""
    n_rev = 6
    hist = propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=n_rev, rng=_rng())
    el = marecs.elements
    z = marecs.spin_axis
    atm = marecs.model.atmosphere
    for k in range(n_rev):
        m_dot = j2.mean_anomaly_rate(el)
        dt = (2 * np.pi - el.mean_anomaly) / m_dot
        el = j2.propagate_mean_elements(el, dt).with_(mean_anomaly=0.0)
        osc = j2.mean_to_osculating(el)
        lat, lon, alt = geodetic_from_eci(perigee_position(osc), el.epoch)
        rho, H = atm.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=el.epoch)
        kick = kick_from_coefficients(marecs.model.coefficients, a=osc.a, e=osc.e, perigee_frame=perigee_frame(osc),
                                      rho_p=rho, H_p=H, spin_axis=z, angular_momentum=marecs.angular_momentum,
                                      air_angular_velocity=EARTH_ROTATION if marecs.model.co_rotation else None)
        np.testing.assert_allclose(hist["spin_axis_before"][k, 0], z, **TIGHT)
        np.testing.assert_allclose(hist["delta_z"][k, 0], kick.delta_z, **TIGHT)
        z = kick.spin_axis_new
        np.testing.assert_allclose(hist["spin_axis_after"][k, 0], z, **TIGHT)
        # the loop computes pass k at t_0 + dt_0 + k T in one step; the scalar loop adds ns-rounded steps
        assert abs(hist["epoch"][k, 0] - el.epoch) <= np.timedelta64(k + 1, "ns")
    np.testing.assert_allclose(hist.final.spin_axis[0], z, **TIGHT)


def test_marecs_first_pass_matches_table_3(marecs):
    hist = propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=1, rng=_rng())
    # Table 3: lambda_p = 162.6 deg at the first perigee; 0.01 deg = printed digit plus J2 drift
    # between the epoch and the mean perigee passage (4 ms)
    assert np.degrees(hist["lam_p"][0, 0]) == pytest.approx(162.6, abs=0.01)
    # Table 3: beta = a e / H_p = 474 for H_p = 37.5 km (osculating a e at perigee: 0.1 % from J2)
    assert hist["beta"][0, 0] == pytest.approx(474, rel=1e-3)
    # perigee altitude 200 km (Fig. 7); 0.2 km = J2 short-period and WGS 84 flattening at lat 1 deg
    assert hist["altitude"][0, 0] == pytest.approx(200e3, abs=200.0)
    # Table 3: H = I_z * 65.3 rpm = 2412 N m s (printed digits)
    assert marecs.angular_momentum == pytest.approx(2412, abs=0.5)


def test_j2_node_drift_matches_secular_rates(marecs):
    n_rev = 20
    hist = propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=n_rev, rng=_rng())
    el0 = marecs.elements
    elapsed = (hist["epoch"][-1, 0] - el0.epoch) / np.timedelta64(1, "s")
    # J2 acts about the pole of date (j2._pole_of_date): compare Omega and omega in that frame
    pole = j2._pole_of_date(el0.epoch)
    i0, raan0, argp0 = j2._to_equator_of_date(el0.i, el0.raan, el0.argp, pole)
    last = hist["mean_elements"][-1, 0]
    _, raan1, argp1 = j2._to_equator_of_date(last[2], last[3], last[4], pole)
    raan_rate, argp_rate, _ = j2.secular_rates(el0.a, el0.e, i0)
    drift = np.unwrap([raan0, raan1])
    # the same rates times the elapsed time: only rounding (1e-12 rad) and ns epoch rounding
    assert drift[1] - drift[0] == pytest.approx(raan_rate * elapsed, rel=1e-9)
    argp = np.unwrap([argp0, argp1])
    assert argp[1] - argp[0] == pytest.approx(argp_rate * elapsed, rel=1e-9)
    assert raan_rate * elapsed < -0.05  # the drift is real: > 3 deg over 20 revolutions at i = 10.6 deg


def test_without_j2_the_node_is_fixed(marecs):
    model = dataclasses.replace(marecs.model, j2=False)
    hist = propagate_ensemble(marecs.initial_state(1), model, n_revolutions=3, rng=_rng())
    np.testing.assert_array_equal(hist["mean_elements"][:, 0, 3], marecs.elements.raan)


def test_members_equal_single_runs(marecs):
    """N members with different axes in one call = N calls of one member (vectorization)."""
    # axes well away from the perigee velocity (near-axial ones make the asymptotic kick warn)
    axes = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, -0.8], [0.0, 0.6, 0.8], [-0.5, -0.5, 0.7]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    base = marecs.initial_state(5)
    state = EnsembleState(base.elements, axes, base.angular_momentum)
    together = propagate_ensemble(state, marecs.model, n_revolutions=3, rng=_rng())
    for m in range(5):
        one = propagate_ensemble(state[m], marecs.model, n_revolutions=3, rng=_rng())
        for name in ("spin_axis_after", "delta_z", "lam_p", "mu_p", "density", "osculating_elements"):
            np.testing.assert_allclose(together[name][:, m], one[name][:, 0], **TIGHT)


def _orbit(perigee_km, n=1):
    el = KeplerElements.from_degrees_km(perigee_km, 35786.0, 7.0, 10.0, 178.0, 180.0,
                                        np.datetime64("2020-01-01T00:00:00"), element_type="mean")
    return el


def test_reentry_stops_member_cleanly(marecs):
    high, low = _orbit(250.0), _orbit(95.0)
    elements = KeplerElements(*(np.array([getattr(high, f), getattr(low, f)]) for f in
                                ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                              epoch=np.array([high.epoch, low.epoch]), element_type="mean")
    state = EnsembleState(elements, np.tile(marecs.spin_axis, (2, 1)), np.full(2, marecs.angular_momentum))
    model = dataclasses.replace(marecs.model, reentry_altitude=100e3)
    hist = propagate_ensemble(state, model, n_revolutions=3, rng=_rng())
    np.testing.assert_array_equal(hist["status"][:, 0], ACTIVE)
    np.testing.assert_array_equal(hist["status"][:, 1], REENTERED)
    np.testing.assert_array_equal(hist.final.status, [ACTIVE, REENTERED])
    np.testing.assert_array_equal(hist["delta_z_norm"][:, 1], 0.0)
    np.testing.assert_array_equal(hist.final.spin_axis[1], state.spin_axis[1])  # frozen
    assert hist.final.elements.epoch[1] == state.elements.epoch[1]
    assert hist.final.passes.tolist() == [3, 0]
    for name, values in hist.records.items():
        if values.dtype.kind == "f":
            assert np.isfinite(values).all(), name


def test_drag_decay_lowers_perigee_until_reentry(marecs):
    """With a large ballistic coefficient the perigee decays pass by pass until status 1 stops the member."""
    # B = 0.5 m^2/kg lowers the perigee by ~22 m per pass from 199.88 km (measured); stop ~6 passes later
    model = dataclasses.replace(marecs.model, ballistic_coefficient=0.5, reentry_altitude=199.75e3)
    hist = propagate_ensemble(marecs.initial_state(1), model, n_revolutions=12, rng=_rng())
    status = hist["status"][:, 0]
    assert (status == REENTERED).any() and status[0] == ACTIVE
    made = status == ACTIVE
    assert np.all(np.diff(hist["altitude"][made, 0]) < 0)  # the perigee falls at every pass made
    stop = int(np.argmax(status == REENTERED))
    frozen = np.broadcast_to(hist["spin_axis_after"][stop - 1, 0], hist["spin_axis_after"][stop:, 0].shape)
    np.testing.assert_array_equal(hist["spin_axis_after"][stop:, 0], frozen)
    assert np.isfinite(hist["mean_elements"]).all()


def test_recorded_mean_elements_are_each_members_orbit_after_its_drag_decay(marecs):
    """Row k of mean_elements is the member's own mean orbit after pass k (its decay), even on a shared orbit."""
    model = dataclasses.replace(_with_variability(marecs.model), ballistic_coefficient=0.5)
    one = propagate_ensemble(marecs.initial_state(3), model, n_revolutions=1, rng=_rng())
    two = propagate_ensemble(marecs.initial_state(3), model, n_revolutions=2, rng=_rng())
    for hist in (one, two):
        final = hist.final.elements
        np.testing.assert_array_equal(hist["mean_elements"][-1], np.stack(
            [final.a, final.e, final.i, final.raan, final.argp, final.mean_anomaly], axis=-1))
    np.testing.assert_array_equal(two["mean_elements"][0], one["mean_elements"][0])
    assert len(set(one["mean_elements"][0, :, 0])) == 3  # different density factors, different decays


def test_end_epoch_stops_members(marecs):
    hist0 = propagate_ensemble(marecs.initial_state(2), marecs.model, n_revolutions=2, rng=_rng())
    end = hist0["epoch"][1, 0] + np.timedelta64(1, "s")
    hist = propagate_ensemble(marecs.initial_state(2), marecs.model, n_revolutions=4, rng=_rng(), end_epoch=end)
    np.testing.assert_array_equal(hist["status"][:, 0], [ACTIVE, ACTIVE, END_EPOCH, END_EPOCH])
    np.testing.assert_array_equal(hist["epoch"][2:, 0], hist["epoch"][1, 0])  # frozen rows repeat the last pass


def test_same_seed_same_history_and_chunking_does_not_matter():
    setup = build_setup(load_scenario("marecs-a"), n_revolutions=3)
    setup = dataclasses.replace(setup, model=_with_variability(setup.model))
    n = BLOCK_MEMBERS + 300
    one = run_scenario(setup, n_members=n, seed=11)
    chunked = run_scenario(setup, n_members=n, seed=11, chunk_members=BLOCK_MEMBERS)
    again = run_scenario(setup, n_members=n, seed=11)
    other = run_scenario(setup, n_members=n, seed=12)
    for name in one.records:
        np.testing.assert_array_equal(one[name], chunked[name])
        np.testing.assert_array_equal(one[name], again[name])
    assert not np.array_equal(one["density_factor"], other["density_factor"])
    assert np.unique(one["density_factor"][0]).size == n  # members really differ


def _with_variability(model):
    return dataclasses.replace(model, variability=DensityVariability(0.5, 0.6))


def test_continuing_from_final_state_equals_one_run(marecs):
    """History.final carries the orbit, axis and AR(1) state: 2 + 3 passes = 5 passes."""
    model = _with_variability(marecs.model)
    full = propagate_ensemble(marecs.initial_state(4), model, n_revolutions=5, rng=_rng(5))
    rng = _rng(5)
    first = propagate_ensemble(marecs.initial_state(4), model, n_revolutions=2, rng=rng)
    second = propagate_ensemble(first.final, model, n_revolutions=3, rng=rng)
    np.testing.assert_array_equal(full["density_factor"], np.concatenate([first["density_factor"],
                                                                          second["density_factor"]]))
    # the axes to rounding: the continued run starts from mean elements that J2 about the pole of
    # date has turned to the equator of date and back (j2._to_equator_of_date), which rounds at
    # 1e-16; one run computes every pass from the start (measured 6e-16 relative)
    np.testing.assert_allclose(full["spin_axis_after"], np.concatenate([first["spin_axis_after"],
                                                                        second["spin_axis_after"]]),
                               rtol=1e-13, atol=1e-15)
    # epochs: one run adds round(dt_0 + k T) to t_0, the continued one round(dt_0 + T) + round(T):
    # the two roundings to the ns may differ by 1 ns
    lag = np.abs(full["epoch"] - np.concatenate([first["epoch"], second["epoch"]]))
    assert lag.max() <= np.timedelta64(1, "ns")


def test_variability_factor_follows_the_ar1_model(marecs):
    model = _with_variability(marecs.model)
    hist = propagate_ensemble(marecs.initial_state(20000), model, n_revolutions=2, rng=_rng(8))
    x = np.log(hist["density_factor"])
    # sigma_ln = 0.5, phi = 0.6: sampling error of 2e4 members ~ 0.005 (std) and 0.006 (corr)
    assert x.std(axis=1) == pytest.approx([0.5, 0.5], abs=0.02)
    assert np.corrcoef(x[0], x[1])[0, 1] == pytest.approx(0.6, abs=0.03)
    model_density = hist["density"] / hist["density_factor"]  # the same model rho_p for every member of a pass
    np.testing.assert_allclose(model_density, np.broadcast_to(model_density[:, :1], model_density.shape), rtol=1e-14)


def test_reference_density_sampling_is_exact_for_exponential(marecs):
    axes = np.array([[0.0, 0.0, 1.0], [0.3, 0.2, -0.9]])
    elements = KeplerElements(*(np.array([getattr(_orbit(p), f) for p in (200.0, 230.0)]) for f in
                                ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                              epoch=np.full(2, _orbit(200.0).epoch), element_type="mean")
    state = EnsembleState(elements, axes, np.full(2, 2412.0))
    atm = ExponentialAtmosphere(2.4e-10, 37.5e3, 200e3)
    member = dataclasses.replace(marecs.model, atmosphere=atm)
    reference = dataclasses.replace(member, density_sampling="reference")
    a = propagate_ensemble(state, member, n_revolutions=2, rng=_rng())
    b = propagate_ensemble(state, reference, n_revolutions=2, rng=_rng())
    # exp(-(h - h_ref)/H) about any reference is the same exponential: rounding only
    np.testing.assert_allclose(a["density"], b["density"], rtol=1e-12)


def test_quadrature_kick_agrees_with_asymptotic(marecs):
    quad = dataclasses.replace(marecs.model, kick_method="quadrature")
    a = propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=2, rng=_rng())
    b = propagate_ensemble(marecs.initial_state(1), quad, n_revolutions=2, rng=_rng())
    # the asymptotic series neglects O(beta^-5/2) ~ 1e-6 at beta = 474; 1e-4 leaves room for its constants
    np.testing.assert_allclose(a["delta_z"], b["delta_z"], rtol=1e-4, atol=1e-4 * np.abs(a["delta_z"]).max())


def test_record_subset_and_input_errors(marecs):
    hist = propagate_ensemble(marecs.initial_state(2), marecs.model, n_revolutions=2, rng=_rng(),
                              record=["spin_axis_after", "status"])
    assert set(hist.records) == {"spin_axis_after", "status"}
    assert hist["spin_axis_after"].shape == (2, 2, 3)
    with pytest.raises(KeyError, match="'density' was not recorded"):
        hist["density"]
    with pytest.raises(ValueError, match="record: unknown field 'spin'"):
        propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=1, rng=_rng(), record=["spin"])
    with pytest.raises(ValueError, match="n_revolutions must be an integer >= 0, got -1"):
        propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=-1, rng=_rng())
    with pytest.raises(ValueError, match=r"model.density_multiplier must be a scalar or have shape \(2,\)"):
        propagate_ensemble(marecs.initial_state(2), dataclasses.replace(marecs.model, density_multiplier=np.ones(3)),
                           n_revolutions=1, rng=_rng())
    with pytest.raises(ValueError, match="rng: 3 generators do not cover N = 2 members"):
        propagate_ensemble(marecs.initial_state(2), marecs.model, n_revolutions=1, rng=[_rng()] * 3, rng_block=1024)
    zero = propagate_ensemble(marecs.initial_state(2), marecs.model, n_revolutions=0, rng=_rng())
    assert zero.n_passes == 0 and zero["spin_axis_after"].shape == (0, 2, 3)


def test_model_and_state_validation(marecs):
    with pytest.raises(ValueError, match="kick_method must be one of 'asymptotic', 'quadrature', got 'magic'"):
        dataclasses.replace(marecs.model, kick_method="magic")
    with pytest.raises(ValueError, match="density_multiplier must be in"):
        dataclasses.replace(marecs.model, density_multiplier=-1.0)
    osc = marecs.elements.with_(element_type="osculating")
    with pytest.raises(ValueError, match="EnsembleState.elements must be mean elements"):
        EnsembleState(KeplerElements(*(np.atleast_1d(getattr(osc, f)) for f in
                                       ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                                     epoch=np.atleast_1d(osc.epoch)), [[0, 0, 1]], [1.0])
    with pytest.raises(ValueError, match="status must be one of"):
        EnsembleState(marecs.initial_state(1).elements, [[0, 0, 1]], [1.0], status=[7])


@pytest.mark.filterwarnings("ignore:beta = .* is too small:UserWarning")  # near-axial draws: warned, still finite
@settings(max_examples=25, deadline=None)
@given(ra=st.floats(0, 2 * np.pi), dec=st.floats(-1.5, 1.5), mult=st.floats(0.1, 10.0))
def test_axes_stay_unit_and_finite(marecs, ra, dec, mult):
    z = [np.cos(ra) * np.cos(dec), np.sin(ra) * np.cos(dec), np.sin(dec)]
    state = EnsembleState(marecs.initial_state(1).elements, [z], [marecs.angular_momentum])
    hist = propagate_ensemble(state, dataclasses.replace(marecs.model, density_multiplier=mult),
                              n_revolutions=2, rng=_rng())
    np.testing.assert_allclose(np.linalg.norm(hist["spin_axis_after"], axis=-1), 1.0, rtol=1e-12)
    for name, spec in RECORD_FIELDS.items():
        if spec[1] == "float64":
            assert np.isfinite(hist[name]).all(), name


def test_perigee_altitude_of_gto_builtin_is_near_250_km():
    setup = build_setup(load_scenario("gto-ariane"), n_revolutions=1)
    hist = propagate_ensemble(setup.initial_state(1), setup.model, n_revolutions=1, rng=_rng())
    # mean perigee 250 km; osculating perigee at perigee is lower by the J2 short-period terms (~4 km)
    assert 240e3 < hist["altitude"][0, 0] < 252e3
    assert hist["osculating_elements"][0, 0, 0] * (1 - hist["osculating_elements"][0, 0, 1]) - R_EARTH < 250e3


def test_shared_orbit_path_equals_pass_by_pass_path(marecs):
    """Members sharing one orbit (all passes precomputed, one kick per pass) = the per-pass loop.

    An extra member on another orbit sends the same five members through the per-pass path;
    the five carry mixed statuses and pass counts, and the end epoch stops them after 2 of 4
    passes, so the frozen rows are compared too.
    """
    model = _with_variability(marecs.model)
    axes = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, -0.8], [0.0, 0.6, 0.8], [-0.5, -0.5, 0.7]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    base = marecs.initial_state(5)
    kw = dict(status=[ACTIVE, REENTERED, ACTIVE, END_EPOCH, ACTIVE], passes=[0, 0, 3, 1, 0])
    shared = EnsembleState(base.elements, axes, base.angular_momentum, **kw)
    other = _orbit(230.0)
    elements = KeplerElements(*(np.append(getattr(base.elements, f), getattr(other, f)) for f in
                                ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                              epoch=np.append(base.elements.epoch, other.epoch), element_type="mean")
    mixed = EnsembleState(elements, np.vstack([axes, axes[:1]]), np.append(base.angular_momentum, 2412.0),
                          status=kw["status"] + [ACTIVE], passes=kw["passes"] + [0])
    end = propagate_ensemble(base, marecs.model, n_revolutions=2, rng=_rng())["epoch"][1, 0] + np.timedelta64(1, "s")
    one = propagate_ensemble(shared, model, n_revolutions=4, rng=[_rng(3)], end_epoch=end)
    two = propagate_ensemble(mixed, model, n_revolutions=4, rng=[_rng(3), _rng(4)], rng_block=5, end_epoch=end)
    for name, values in one.records.items():
        got = two[name][:, :5]
        if values.dtype.kind == "f":
            # per-pass epochs add ns-rounded periods, the precomputed ones t_0 + k T: ~1e-13 relative
            np.testing.assert_allclose(values, got, rtol=1e-12, atol=1e-14, err_msg=name)
        elif name == "epoch":
            assert np.abs(values - got).max() <= np.timedelta64(4, "ns")
        else:
            np.testing.assert_array_equal(values, got, err_msg=name)
    np.testing.assert_array_equal(one["status"][:, 0], [ACTIVE, ACTIVE, END_EPOCH, END_EPOCH])
    for name in ("status", "passes", "log_factor"):
        np.testing.assert_array_equal(getattr(one.final, name), getattr(two.final, name)[:5])
    np.testing.assert_allclose(one.final.spin_axis, two.final.spin_axis[:5], **TIGHT)


def test_inaccurate_kicks_warn_once_per_run(marecs):
    # H_p = 1000 km gives beta = a e / H_p = 17.8 (Eq. 47), below the split rule's reach: the series'
    # own error estimate is ~25 % of |Delta z| (kick.py), far above the 1 % warning level
    model = dataclasses.replace(marecs.model, atmosphere=ExponentialAtmosphere(2.4e-10, 1000e3, 200e3))
    with pytest.warns(UserWarning, match=r"beta = 17.79 is too small .* in 9 member-pass\(es\)") as caught:
        propagate_ensemble(marecs.initial_state(3), model, n_revolutions=3, rng=_rng())
    assert len(caught) == 1


def test_warning_counts_the_inaccurate_member_passes_of_the_records(marecs):
    # dispersed orbits of one perigee radius, a x (0.9, 1, 1.1), H_p = 760 km: beta = a e / H_p straddles the
    # series' reach, so only some member-passes are inaccurate; the loop tests the ratios only when the kernel
    # counts some, and the warning must name the count, worst ratio and its beta recomputed from the records
    from gtoattitude.propagator.kick.perigee_kick import WARN_TOL

    model = dataclasses.replace(marecs.model, atmosphere=ExponentialAtmosphere(2.4e-10, 760e3, 200e3), torques=None)
    state = marecs.initial_state(3)
    el = state.elements
    a, r_p = el.a * np.array([0.9, 1.0, 1.1]), el.a * (1.0 - el.e)
    state = dataclasses.replace(state, elements=dataclasses.replace(el, a=a, e=1.0 - r_p / a))
    with pytest.warns(UserWarning, match="is too small") as caught:
        history = propagate_ensemble(state, model, n_revolutions=3, rng=_rng())
    ratio = history["kick_error_estimate"] / history["delta_z_norm"]
    count = np.count_nonzero(ratio > WARN_TOL)
    assert 0 < count < ratio.size
    worst = np.unravel_index(np.argmax(ratio), ratio.shape)
    assert len(caught) == 1
    assert (f"beta = {history['beta'][worst]:.4g} is too small" in str(caught[0].message)
            and f"reaches {100.0 * ratio[worst]:.3g} % of |Delta z| in {count} member-pass(es)" in str(caught[0].message))


class _BadAtmosphere:
    def density_and_scale_height(self, altitude, *, latitude, longitude, epoch):
        return np.full(np.shape(altitude), -1e-10), np.full(np.shape(altitude), 37.5e3)


def test_atmosphere_output_is_checked_once(marecs):
    model = dataclasses.replace(marecs.model, atmosphere=_BadAtmosphere())
    with pytest.raises(ValueError, match=r"rho_p \(density model at perigee\) must be in"):
        propagate_ensemble(marecs.initial_state(2), model, n_revolutions=2, rng=_rng())


# F10.7 = 70, 150, 250 sfu on a base of 150: offsets exact in float64, so base + offset is the
# single-member run's constant bit for bit
F107_MEMBERS = np.array([70.0, 150.0, 250.0])


def _msis(f107=150.0):
    from gtoattitude.models.atmosphere import NRLMSISAtmosphere

    return NRLMSISAtmosphere(f107, 150.0, 15.0)


@pytest.mark.parametrize("path", ["shared_orbit", "per_pass_shared_geometry", "per_member_orbits", "reference"])
def test_member_k_gets_space_weather_k(marecs, path):
    """N members with per-member F10.7 equal N single-member runs with that F10.7, on every loop path."""
    n = len(F107_MEMBERS)
    # direct MSIS calls, compared bit for bit; the index table's error: tests/models/test_index_grid.py
    atm = dataclasses.replace(_msis(), member_indices="direct").with_member_indices(f107=F107_MEMBERS - 150.0)
    perigees = [200.0, 200.0, 200.0] if path in ("shared_orbit", "per_pass_shared_geometry") else [195.0, 200.0, 210.0]
    elements = KeplerElements(*(np.array([getattr(_orbit(p), f) for p in perigees]) for f in
                                ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                              epoch=np.full(n, _orbit(200.0).epoch), element_type="mean")
    axes = np.tile(marecs.spin_axis, (n, 1))
    # drag decay forces the per-pass loop; with one shared orbit its first pass has shape-(1,) geometry
    extra = {"ballistic_coefficient": 1e-9} if path == "per_pass_shared_geometry" else {}
    sampling = "reference" if path == "reference" else "member"
    model = dataclasses.replace(marecs.model, atmosphere=atm, density_sampling=sampling, **extra)
    state = EnsembleState(elements, axes, np.full(n, marecs.angular_momentum))
    hist = propagate_ensemble(state, model, n_revolutions=3, rng=_rng(), record=("density", "scale_height", "delta_z"))
    assert len(set(hist["density"][0])) == n  # the members really differ
    for k in range(n):
        one = dataclasses.replace(model, atmosphere=_msis(F107_MEMBERS[k]))
        # "reference": the whole ensemble with member k's F10.7 for all, because the reference
        # perigee (the median) depends on the others; member k's column must be the same
        single = propagate_ensemble(state if path == "reference" else state[k:k + 1], one, n_revolutions=3,
                                    rng=_rng(), record=("density", "scale_height", "delta_z"))
        col = k if path == "reference" else 0
        for name in ("density", "scale_height"):
            np.testing.assert_array_equal(hist[name][:, k], single[name][:, col], err_msg=f"{name} of member {k}")
        # delta z to rounding: a single orbit takes each pass in one step from the start (the
        # schedule), an ensemble pass by pass; J2 about the pole of date rotates the elements to
        # the equator of date and back at every step, which rounds differently (3e-16 in A)
        np.testing.assert_allclose(hist["delta_z"][:, k], single["delta_z"][:, col], rtol=1e-12, atol=0,
                                   err_msg=f"delta_z of member {k}")


def test_slicing_and_concatenating_states_keep_axes_bit_for_bit():
    # Independent of the physics: re-normalising a unit vector can change its last bit, so the
    # state keeps axes that are unit to rounding as given (chunked runs must equal whole runs).
    rng = np.random.default_rng(5)
    z = rng.normal(size=(4000, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    elements = KeplerElements(np.full(4000, 24363e3), 0.73, 0.18, 4.8, 3.05, 0.0,
                              np.datetime64("1981-12-20"), element_type="mean")
    state = EnsembleState(elements, z, np.full(4000, 2412.0))
    again = EnsembleState.concatenate([state[:1234], state[1234:]])
    np.testing.assert_array_equal(again.spin_axis, state.spin_axis)
    np.testing.assert_array_equal(state.spin_axis, z)
    # a non-unit axis is still normalised
    scaled = EnsembleState(elements[:2], 3.0 * z[:2], np.full(2, 2412.0))
    np.testing.assert_allclose(np.linalg.norm(scaled.spin_axis, axis=-1), 1.0, rtol=0, atol=1e-15)


def test_run_scenario_final_axes_do_not_depend_on_chunking():
    setup = build_setup(load_scenario("density-storm"), n_revolutions=3)
    whole = run_scenario(setup, n_members=2 * BLOCK_MEMBERS, seed=3)
    chunked = run_scenario(setup, n_members=2 * BLOCK_MEMBERS, seed=3, chunk_members=BLOCK_MEMBERS)
    np.testing.assert_array_equal(chunked.final.spin_axis, whole.final.spin_axis)
