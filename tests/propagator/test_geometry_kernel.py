"""The compiled per-member pass geometry (propagator/loop/geometry_kernel.py) against its numpy reference.

``pass_geometry.geometry_at`` (the kernel) against ``geometry_at_reference`` (``luni_solar`` / ``j2``
``mean_to_osculating``, ``perigee_frame``, ``geodetic_from_eci``, ``sun_position``,
``local_solar_time``, ``in_eclipse``): the same formulas, agreeing to rounding (numpy's vectorised
powers and inverse trigonometric functions round differently from libm).  Each test runs on both
paths of the switch (``jit_path``).
"""

import dataclasses

import numpy as np
import pytest

from gtoattitude.constants import DEG
from gtoattitude.propagator.loop import pass_geometry as pg
from gtoattitude.propagator.orbit import luni_solar
from gtoattitude.propagator.orbit.kepler import KeplerElements
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def model():
    return build_setup(load_scenario("marecs-a")).model


def _members(n: int, seed: int = 4) -> KeplerElements:
    """n mean orbits at mean perigee: GTO-like to near-circular, i 0.5-60 deg, over 1981-2030."""
    rng = np.random.default_rng(seed)
    rp = 6378e3 + rng.uniform(150e3, 600e3, n)
    ra = rp + rng.uniform(0.0, 40000e3, n)
    epochs = np.datetime64("1981-12-20", "ns") + (rng.uniform(0, 48 * 365.25, n) * 86400e9).astype("timedelta64[ns]")
    return KeplerElements(0.5 * (rp + ra), (ra - rp) / (ra + rp), rng.uniform(0.5, 60.0, n) * DEG,
                          rng.uniform(0, 360, n) * DEG, rng.uniform(0, 360, n) * DEG, np.zeros(n), epochs, "mean")


@pytest.mark.parametrize("forces", ["luni-solar", "j2", "two-body"])
def test_kernel_agrees_with_the_reference(forces, model, jit_path):
    # 60 random members (20 on the plain path): osculating a within 1e-6 m, angles within 1e-12 rad,
    # altitude within 1e-6 m, local solar time within 1e-11 h, the eclipse flags equal
    m = dataclasses.replace(model, luni_solar=forces == "luni-solar", j2=forces != "two-body")
    mean = _members(60 if jit_path == "compiled" else 20)
    new, ref = pg.geometry_at(mean, m), pg.geometry_at_reference(mean, m)
    np.testing.assert_allclose(new.osculating[:, 0], ref.osculating[:, 0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(new.osculating[:, 1], ref.osculating[:, 1], rtol=0, atol=1e-14)
    for k in range(2, 6):
        assert np.abs(np.angle(np.exp(1j * (new.osculating[:, k] - ref.osculating[:, k])))).max() < 1e-12, k
    np.testing.assert_allclose(new.frame, ref.frame, rtol=0, atol=1e-14)
    np.testing.assert_allclose(new.altitude, ref.altitude, rtol=0, atol=1e-6)
    np.testing.assert_allclose(new.latitude, ref.latitude, rtol=0, atol=1e-13)
    assert np.abs(np.angle(np.exp(1j * (new.longitude - ref.longitude)))).max() < 1e-13
    dl = np.abs(new.local_solar_time - ref.local_solar_time)
    assert np.minimum(dl, 24.0 - dl).max() < 1e-11
    np.testing.assert_allclose(new.sun_direction, ref.sun_direction, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(new.eclipse, ref.eclipse)
    np.testing.assert_array_equal(new.stop, ref.stop)
    np.testing.assert_array_equal(new.mean, ref.mean)


def test_eclipses_and_shared_orbit_passes(model, jit_path):
    # the MARECS-A passes of December 1981 (perigee in the Earth's shadow) and 20 random members
    # (perigee lit for most): the flags as the reference's, both values present
    passes = luni_solar.perigee_passes(luni_solar.osculating_to_mean(
        KeplerElements(24_363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0,
                       np.datetime64("1981-12-20T00:00:00", "ns"))), 10)[0]
    others = _members(20, seed=11)
    mean = KeplerElements(*(np.concatenate([getattr(passes, f), getattr(others, f)])
                            for f in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch")), element_type="mean")
    new, ref = pg.geometry_at(mean, model), pg.geometry_at_reference(mean, model)
    assert ref.eclipse.any() and not ref.eclipse.all()
    np.testing.assert_array_equal(new.eclipse, ref.eclipse)
    np.testing.assert_allclose(new.altitude, ref.altitude, rtol=0, atol=1e-6)


def test_a_member_alone_has_its_bits_among_others(model, jit_path):
    mean = _members(5)
    together = pg.geometry_at(mean, model)
    alone = pg.geometry_at(mean[2:3], model)
    for name in together._fields:
        np.testing.assert_array_equal(getattr(alone, name)[0], getattr(together, name)[2], err_msg=name)
