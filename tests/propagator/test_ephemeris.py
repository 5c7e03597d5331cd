"""propagator/ephemeris: osculating states between passes against a numerical integration and the input state."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.constants import J2_EARTH, MU_EARTH, R_EARTH
from gtoattitude.propagator.ephemeris import osculating_states
from gtoattitude.propagator.orbit import luni_solar
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def setup():
    return build_setup(load_scenario("marecs-a"), n_revolutions=2)


def _one(m):
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    return KeplerElements(*(np.atleast_1d(getattr(m, f)) for f in fields), np.atleast_1d(m.epoch), element_type="mean")


def _integrated(r0, v0, seconds, j2: bool):
    """DOP853 integration of the point-mass (+ J2 zonal) acceleration, the independent reference."""
    def f(_, y):
        x = y[:3]
        r = np.linalg.norm(x)
        a = -MU_EARTH * x / r**3
        if j2:
            k, z2 = 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / r**5, 5.0 * x[2] ** 2 / r**2
            a = a + k * np.array([x[0] * (z2 - 1.0), x[1] * (z2 - 1.0), x[2] * (z2 - 3.0)])
        return np.concatenate([y[3:], a])

    sol = solve_ivp(f, (0.0, seconds[-1]), np.concatenate([r0, v0]), method="DOP853", rtol=1e-12, atol=1e-6,
                    t_eval=seconds)
    return sol.y[:3].T, sol.y[3:].T


@pytest.mark.parametrize("j2, bound", [(False, 1e-9), (True, 1.5e-5)])
def test_one_revolution_against_a_numerical_integration(setup, j2, bound):
    # two-body: exact up to the integrator (measured 1.0e-10 relative); J2: the first-order
    # short-period theory of j2.mean_to_osculating, 135 m over the revolution (6.7e-6 relative)
    model = dataclasses.replace(setup.model, j2=j2, luni_solar=False)
    mean = setup.elements
    period = 2.0 * np.pi * np.sqrt(float(mean.a) ** 3 / MU_EARTH)
    seconds = np.linspace(0.0, period, 201)
    times = np.datetime64(mean.epoch, "ns") + (seconds * 1e9).astype("timedelta64[ns]")
    r, v = osculating_states(_one(mean), times, model)
    ri, _ = _integrated(r[0], v[0], (times - times[0]) / np.timedelta64(1, "s"), j2)
    assert np.max(np.linalg.norm(ri - r, axis=1) / np.linalg.norm(r, axis=1)) < bound


def test_sun_and_moon_part_of_a_put_back(setup):
    # luni_solar.mean_to_osculating inverts luni_solar.osculating_to_mean in a (< 1 mm)
    osculating = luni_solar.mean_to_osculating(setup.elements, mu=MU_EARTH)
    assert abs(float(luni_solar.osculating_to_mean(osculating).a - setup.elements.a)) < 1e-3
    # and the scenario's own osculating input state comes back at its epoch (TOML of marecs-a:
    # a 24363 km, e 0.73, i 10.565, Omega 273.7, omega 174.8 deg, M 0): 1.1 cm measured, the
    # J2 mean/osculating round trip; without the Sun and Moon part of a, 8.7 m in r_p
    d = np.radians
    given = KeplerElements(24363e3, 0.73, d(10.565), d(273.7), d(174.8), 0.0, setup.elements.epoch,
                           element_type="osculating")
    r0, v0 = state_vectors(given)
    r, v = osculating_states(_one(setup.elements), np.atleast_1d(setup.elements.epoch), setup.model)
    assert setup.model.luni_solar
    assert np.linalg.norm(r[0] - r0) < 0.05 and np.linalg.norm(v[0] - v0) < 1e-4


def test_before_the_first_epoch_is_refused(setup):
    with pytest.raises(ValueError, match="before the first mean elements' epoch"):
        osculating_states(_one(setup.elements), np.atleast_1d(setup.elements.epoch) - np.timedelta64(1, "s"),
                          setup.model)


def test_states_meet_each_pass_of_the_loop(tmp_path):
    # the loop steps to the next perigee with luni_solar.next_perigee, the ephemeris moves mean
    # elements with advance_mean_elements: without the join their ends differ by 7.3 m at
    # MARECS-A's perigee; with it, by the 1.1 cm of the mean/osculating round trip at every pass
    from pathlib import Path

    from gtoattitude.cli import main
    from gtoattitude.store.run_file import read_run
    from gtoattitude.store.run_products import member_mean_elements, run_impulses

    example = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"  # no [drag]
    assert main(["propagate", str(example), "-o", str(tmp_path / "run.h5"), "--seed", "1", "--quiet"]) == 0
    run = read_run(tmp_path / "run.h5")
    model = build_setup(load_scenario(example)).model
    # with the push of the example's reorientation pulses (0.16 m/s between passes 1 and 2)
    impulses = run_impulses(run.attrs)
    assert len(impulses) == 1
    mean = member_mean_elements(run.initial, run.records, impulses=impulses, model=model)
    assert mean.epoch.size == run.records["epoch"].shape[0] + 2  # the start, each pass and the push
    (epoch, dv), = impulses
    r, v = osculating_states(mean, np.array([epoch - np.timedelta64(1, "ns"), epoch]), model)
    assert np.linalg.norm(r[1] - r[0]) < 0.05  # the push changes the velocity only: 1.6 cm at apogee
    np.testing.assert_allclose(v[1] - v[0], dv, atol=1e-5)  # 0.16 m/s, to 3e-6 m/s
    for t in mean.epoch[1:]:
        r, _ = osculating_states(mean, np.array([t - np.timedelta64(1, "ns"), t]), model)
        assert np.linalg.norm(r[1] - r[0]) < 0.05
