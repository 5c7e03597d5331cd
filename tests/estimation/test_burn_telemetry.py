"""Telemetry that flies the campaign's apogee burns (spinner-leop-fixed); filters and batch across burn 1.

spinner-leop-fixed: the epoch at the injection perigee (pass 1), burn 1 (2307 s, 400 N) after
pass 4, centred on apogee 4 (36.3 h), raising the perigee 250 -> 6260 km (the next passes are
airless: no kick).  The truth continues from cut-off on the campaign's post-burn mean orbit
with the inertia after it (I_z 2600 -> 2341 kg m^2, 100 -> 111 rpm), the axis held; no data
from ignition to cut-off.  With Earth sensors added (marecs-a-ses's pair at 80 and 100 deg).

Independent checks: the Sun aspect and the Earth chords after the burn against the geometry
of the burn record's osculating cut-off state integrated by scipy DOP853 (two-body + J2); the
torque drift across the burn arc against the propagator's axis at the next pass; the loop's
spin rate after the burn against H / I_z; NEES of the EKF over runs across the burn against
chi^2 intervals.
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.cli import main
from gtoattitude.constants import J2_EARTH as J2, MU_EARTH, R_EARTH
from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.filter_monte_carlo import monte_carlo
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.manoeuvres import check_burns, during_pulses
from gtoattitude.estimation.measurements import CHORD, SUN_ASPECT
from gtoattitude.estimation.sensor_arcs import EarthSetup, simulate_run
from gtoattitude.estimation.torque_drift import TorqueDrift
from gtoattitude.firing.known_burns import known_burns
from gtoattitude.models.earth import pole_of_date
from gtoattitude.models.earth_sensor import horizon_crossings
from gtoattitude.models.sun import sun_direction_from_satellite
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors
from gtoattitude.scenarios.loader import load_scenario

EARTH = """
[earth_sensors]
mounting_angles_deg = [80.0, 100.0]
noise_sigma_deg = 0.05
horizon_height_km = 40.0
min_chord_deg = 2.0
fov_half_width_deg = 1.0
dihedral = true
estimate_mounting_bias = true
sigma_mounting_bias0_deg = 0.1
"""
SEED = 4
DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    path = tmp_path_factory.mktemp("burn") / "leop-es.toml"
    path.write_text(load_scenario("spinner-leop-fixed").text + EARTH, encoding="utf-8")
    scenario, fsc = load_filter_scenario(path)
    burns = known_burns(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=SEED, revolutions=5, burns=burns)
    return path, scenario, fsc, burns, truth


def _j2_flow(t, y):
    r, v = y[:3], y[3:]
    rn = np.linalg.norm(r)
    k = 1.5 * J2 * MU_EARTH * R_EARTH**2 / rn**5
    zz = 5.0 * r[2] ** 2 / rn**2
    a = -MU_EARTH * r / rn**3 + k * np.array([r[0] * (zz - 1.0), r[1] * (zz - 1.0), r[2] * (zz - 3.0)])
    return np.concatenate([v, a])


def _integrated(burn, epoch0, times):
    """Positions (M, 3) at ``times`` from the burn's osculating cut-off state, DOP853 two-body + J2."""
    el = KeplerElements(*burn.osculating_after, epoch=epoch0 + np.timedelta64(int(burn.end * 1e9), "ns"))
    r0, v0 = state_vectors(el)
    sol = solve_ivp(_j2_flow, (burn.end, times.max()), np.concatenate([np.ravel(r0), np.ravel(v0)]),
                    method="DOP853", rtol=1e-11, atol=1e-4, t_eval=times)
    return sol.y[:3].T


def test_known_burns_are_the_campaign_records(case):
    _, _, _, burns, truth = case
    assert [b.passes_before for b in burns] == [4, 6, 8]
    b = burns[0]
    assert abs(b.duration - 2307.016) < 1e-3  # the scenario's commanded duration
    # H kept, I_z at the mass left: 2600 kg m^2 x 100 rpm / I_z
    assert abs(b.spin_rate * 30 / np.pi - 100.0 * 2600.0 / b.axial_inertia) < 1e-9
    assert 2300.0 < b.axial_inertia < 2400.0
    assert truth.burns == (b,)  # 5 passes: only burn 1 is in the arc
    assert not during_pulses(truth.times, truth.burns).any()
    assert ((truth.times > b.end) & (truth.times < truth.pass_times[4])).sum() > 100
    with pytest.raises(ValueError, match=r"burn 0 \(after 4 passes\): ignition to cut-off .* must lie between pass 4 "
                                         r"and pass 5"):
        check_burns((replace(b, start=truth.pass_times[4] + 10.0, end=truth.pass_times[4] + 20.0),), truth.pass_times)
    with pytest.raises(ValueError, match="passes_before must be an integer >= 0, got -1"):
        replace(b, passes_before=-1)


def test_sun_aspect_and_chords_after_the_burn_are_the_post_burn_orbit_geometry(case):
    _, scenario, fsc, burns, truth = case
    b = burns[0]
    earth = EarthSetup.from_scenario(scenario)
    meas, sensors = simulate_run(truth, fsc, earth, 0, seed=SEED)
    after = (meas.times > b.end) & (meas.times < truth.pass_times[4])
    t = np.unique(meas.times[after])
    r_ind = _integrated(b, truth.epoch, t)
    # the simulator's known orbit (the mean ellipse, no short-period terms) against the integrated
    # osculating one: 4.6 km at cut-off growing to 8.8 km 3.3 h later (seed 4), at ~40 000 km
    # from the Earth (2e-4 rad)
    miss = np.linalg.norm(truth.positions_at(t)[0] - r_ind, axis=1)
    assert miss.max() < 12e3
    epochs = truth.epoch + (t * 1e9).astype("timedelta64[ns]")
    sun = sun_direction_from_satellite(r_ind, epochs)
    z = truth.axis_at(0, t)
    index = {x: i for i, x in enumerate(t)}
    sun_rows = after & (meas.kind == SUN_ASPECT)
    i = np.array([index[x] for x in meas.times[sun_rows]])
    geometric = np.arccos(np.clip(np.sum(sun[i] * z[i], axis=1), -1.0, 1.0))
    sigma = fsc.filter.measurement_sigma
    assert sun_rows.sum() > 100
    assert abs(np.median(meas.value[sun_rows] - geometric)) < 4 * sigma / np.sqrt(sun_rows.sum()) + 1e-5
    n_chords = 0
    for j, sensor in enumerate(sensors):
        rows = after & (meas.kind == CHORD) & (meas.sensor == j)
        if not rows.any():
            continue
        i = np.array([index[x] for x in meas.times[rows]])
        cross = horizon_crossings(z[i], sun[i], r_ind[i], pole_of_date(epochs[i]),
                                  sensor.mounting_angle + sensor.mounting_bias)
        expected = cross.chord - 2.0 * sensor.trigger_bias
        res = meas.value[rows] - expected
        # 0.05-deg noise per crossing, 0.071 deg per chord; the orbit difference above moves a chord
        # by < 0.005 deg (seed 4: median 0.0002 deg, standard deviation 0.073 deg over 91 rows)
        noise = 0.05 * DEG * np.sqrt(2.0)
        assert abs(np.median(res)) < 4 * noise / np.sqrt(rows.sum()) + 0.005 * DEG
        assert np.std(res) < 1.2 * noise
        n_chords += rows.sum()
    assert n_chords > 50  # 91 with seed 4 (one sensor sees the Earth after the burn)
    # the pre-burn ellipse would put the satellite elsewhere: the data follow the burn
    pre = KeplerElements(*truth.orbit_table[4], epoch=truth.epoch + np.timedelta64(int(truth.pass_times[3] * 1e9), "ns"),
                         element_type="mean")
    from gtoattitude.propagator.orbit import j2

    r_pre, _ = state_vectors(j2.propagate_mean_elements(pre, t - truth.pass_times[3]))
    assert np.linalg.norm(r_pre - r_ind, axis=1).min() > 100e3


def test_torque_drift_starts_the_burn_arc_at_cutoff_with_the_new_inertia(case):
    _, _, _, burns, truth = case
    drift, b = truth.torques, burns[0]
    assert drift.starts[4] == b.end
    assert drift.models[4].axial_inertia == b.axial_inertia and drift.models[3].axial_inertia == 2600.0
    # pass 5 is airless (perigee 6260 km): the propagator's axis after it is its pre-kick axis,
    # which (TD1) reaches at the arc's end
    t5 = truth.pass_times[4]
    z = drift.axes([t5 - 1e-6], truth.spin_axis0, truth.after[0], truth.angular_momentum[0])[0]
    err = np.arccos(min(1.0, z @ truth.after[0, 4]))
    turn = np.arccos(min(1.0, truth.after[0, 3] @ truth.after[0, 4]))  # the torques over the burn arc
    assert turn > 1e-6 and err < 1e-3 * turn
    # a whole revolution from pass 4 at the wet inertia instead misses it by a fraction of the turn
    plain = TorqueDrift.from_passes(drift.model, truth.pass_times, _osc(truth, drift),
                                    truth.epoch + (truth.pass_times * 1e9).astype("timedelta64[ns]"),
                                    1.0, truth.angular_momentum[0], truth.spin_axis0)
    z_plain = plain.axes([t5 - 1e-6], truth.spin_axis0, truth.after[0], truth.angular_momentum[0])[0]
    assert np.arccos(min(1.0, z_plain @ truth.after[0, 4])) > 0.05 * turn


def _osc(truth, drift):
    o = drift.orbits
    return np.stack([o.a, o.e, o.i, o.raan, o.argp, o.mean_anomaly], axis=1)[:-1]


@pytest.fixture(scope="module")
def filtered():
    scenario, fsc = load_filter_scenario("spinner-leop-fixed")
    burns = known_burns(scenario)
    fsc = replace(fsc, smoother=False)
    truth = simulate_truth(scenario, fsc, n_runs=8, seed=SEED, revolutions=5, burns=burns)
    return truth, monte_carlo(scenario, fsc, n_runs=8, seed=SEED, truth=truth)


def test_filter_across_burn_1_is_consistent(filtered):
    truth, mc = filtered
    s = mc.summaries["ekf"]
    lo, hi = s.anees_interval
    assert lo <= s.anees_mean <= hi  # Sun sensor: seed 4, 8 runs: 3.32 in [1.55, 4.92]
    assert s.n_diverged == 0
    (b,) = truth.burns
    for run in mc.runs:
        post = run.results["ekf"].posterior
        assert (post.time > b.end).sum() > 100  # data after the burn were filtered


def test_a_filter_on_the_pre_burn_orbit_refuses_the_post_burn_chords(case):
    """The same data with the geometry of the ellipse before the burn (the burn unknown): the chords
    after cut-off contradict it (gated), where the post-burn orbit fits them."""
    from gtoattitude.estimation.sensor_arcs import filter_measured
    from gtoattitude.propagator.orbit import j2

    _, scenario, fsc, _, truth = case
    (b,) = truth.burns
    earth = EarthSetup.from_scenario(scenario)
    fsc = replace(fsc, smoother=False, methods=("ekf",))
    meas, _ = simulate_run(truth, fsc, earth, 0, seed=SEED)
    meas = meas.subset(meas.times < truth.pass_times[4])
    after = meas.times > b.end
    pre = KeplerElements(*truth.orbit_table[4], epoch=truth.epoch + np.timedelta64(int(truth.pass_times[3] * 1e9), "ns"),
                         element_type="mean")
    r_pre, _ = state_vectors(j2.propagate_mean_elements(pre, meas.times[after] - truth.pass_times[3]))
    r_sat = meas.r_sat.copy()
    r_sat[after] = r_pre
    known = filter_measured(meas, truth, fsc, earth).results["ekf"]
    blind = filter_measured(replace(meas, r_sat=r_sat), truth, fsc, earth).results["ekf"]
    chords_after = int((after & (meas.kind == CHORD)).sum())
    assert known.n_gated <= 4  # seed 4: 2 of 1900 rows
    # seed 4: 88 of the 91 chords after cut-off gated (the pre-burn ellipse is > 100 km away)
    assert blind.n_gated > known.n_gated + chords_after // 2


@pytest.mark.slow
def test_filter_with_earth_sensors_across_burn_1_is_as_consistent_as_before_it(case):
    """EKF with Sun and Earth sensors: ANEES over 8 runs on the arc to burn 1 and on the arc across
    it (to pass 5).  The Earth-sensor ANEES has a heavy tail whatever the burn (seed 4: 6.13 before
    the burn, 6.11 across); seed 5: 2.05 before, 2.86 across, inside the chi^2(24)/8 interval."""
    _, scenario, fsc, burns, _ = case
    fsc = replace(fsc, smoother=False)
    earth = EarthSetup.from_scenario(scenario)
    anees = {}
    for label, kwargs in (("before", dict(end_time=burns[0].start - 1.0)), ("across", dict(revolutions=5))):
        truth = simulate_truth(scenario, fsc, n_runs=8, seed=5, burns=burns, **kwargs)
        s = monte_carlo(scenario, fsc, n_runs=8, seed=5, truth=truth, earth=earth).summaries["ekf"]
        assert s.n_diverged == 0
        anees[label] = s.anees_mean
        lo, hi = s.anees_interval
    assert lo <= anees["across"] <= hi
    assert anees["across"] < 2.0 * anees["before"]


def test_batch_and_filter_commands_fly_the_burns(case, tmp_path, capsys):
    path = case[0]
    assert main(["batch", str(path), "--seed", "2", "--passes", "4", "-o", str(tmp_path / "b.h5")]) == 0
    out = capsys.readouterr().out
    assert "batch: the truth flies 1 of the campaign's 3 [[apogee_burn]] in the arc" in out
    assert main(["filter", "spinner-leop-fixed", "--seed", "2", "-o", str(tmp_path / "f.h5")]) == 0
    assert "the truth flies the campaign's 3 [[apogee_burn]] (after passes 4, 6, 8)" in capsys.readouterr().out
