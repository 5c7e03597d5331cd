"""Dispersed orbits by the nominal orbit plus a map per pass (propagator/loop/orbit_map.py).

The independent computation is the exact per-member path (``pass_geometry.next_pass_geometry``:
each member's mean elements stepped under J2 + Sun + Moon and its own mean-to-osculating map);
the bounds are the errors measured against it (the module's docstring), with a margin.
"""

import dataclasses

import numpy as np
import pytest

from gtoattitude import _jit
from gtoattitude.propagator.loop.orbit_map import LIMITS, OrbitMap
from gtoattitude.propagator.loop.pass_geometry import next_pass_geometry
from gtoattitude.propagator.orbit.kepler import KeplerElements
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario

PASSES = 300


@pytest.fixture(scope="module")
def ariane():
    """gto-ariane's model (J2 + Sun + Moon, no drag), its nominal mean orbit and its map over 300 passes."""
    setup = build_setup(load_scenario("gto-ariane"))
    el = setup.elements
    nominal = KeplerElements(*(np.array([float(getattr(el, f))]) for f in ("a", "e", "i", "raan", "argp",
                                                                           "mean_anomaly")),
                             epoch=np.array([el.epoch]), element_type="mean")
    return setup.model, nominal, OrbitMap.of(nominal, setup.model, PASSES)


def _members(nominal, n, rng, *, perigee, apogee, inclination, node, argp, epoch=0.0, uniform=False):
    """n members about ``nominal``: normal 1-sigma (or uniform half-width) deviations, m, rad and s."""
    draw = (lambda s: rng.uniform(-s, s, n)) if uniform else (lambda s: rng.normal(0.0, s, n))
    rp, ra = nominal.a * (1 - nominal.e) + draw(perigee), nominal.a * (1 + nominal.e) + draw(apogee)
    rows = np.stack([(rp + ra) / 2, (ra - rp) / (ra + rp), nominal.i + draw(inclination), nominal.raan + draw(node),
                     nominal.argp + draw(argp), np.full(n, nominal.mean_anomaly[0])], axis=1)
    epoch = nominal.epoch[0] + np.rint(draw(epoch) * 1e9).astype("timedelta64[ns]") if epoch else np.full(
        n, nominal.epoch[0])
    return rows, np.asarray(epoch, dtype="datetime64[ns]")


def _fly(model, rows, epoch, n_passes, orbit_map=None):
    """(altitudes (P, N), epochs (P, N)) of the members' passes, exactly or by the map."""
    alt, ep = np.empty((n_passes, len(rows))), np.empty((n_passes, len(rows)), dtype="datetime64[ns]")
    with _jit.job(len(rows) * n_passes):
        for k in range(n_passes):
            if orbit_map is None:
                geo = next_pass_geometry(KeplerElements(*rows.T, epoch=epoch, element_type="mean"), model)
            else:
                geo = orbit_map.pass_geometry(k, rows, epoch, model)
            rows, epoch = geo.mean, geo.epoch
            alt[k], ep[k] = geo.altitude, geo.epoch
    return alt, ep


REALISTIC = dict(perigee=2e3, apogee=30e3, inclination=np.radians(0.03), node=np.radians(0.1), argp=np.radians(0.1))
"""1 sigma: perigee 2 km, apogee 30 km, i 0.03 deg, node and perigee 0.1 deg (bench_montecarlo_realistic's)."""
AT_LIMITS = dict(perigee=0.0, apogee=2 * LIMITS[0] * 0.999, inclination=LIMITS[2], node=LIMITS[3], argp=LIMITS[4],
                 epoch=3600.0, uniform=True)
"""Uniform over the limits (a within 50 km, i 0.005 rad, node and perigee 0.01 rad), epochs +-1 h."""


# bounds: the largest errors measured over 1000 members (300 passes: 13 m and 0.02 s realistic, 99 % of the
# members within 8 m, median 1 m; 108 m and 0.1 s at the limits, 99 % within 39 m; 100 passes: 3.6 m, 24 m)
@pytest.mark.parametrize(("spread", "n_passes", "altitude_m", "epoch_s"), [
    pytest.param(REALISTIC, 100, 6.0, 0.5, id="realistic-100"),
    pytest.param(AT_LIMITS, 100, 35.0, 0.5, id="limits-100"),
    pytest.param(REALISTIC, PASSES, 20.0, 0.5, id="realistic-300", marks=pytest.mark.slow),
    pytest.param(AT_LIMITS, PASSES, 150.0, 0.5, id="limits-300", marks=pytest.mark.slow),
])
def test_mapped_members_fly_within_the_measured_error_of_their_exact_orbits(ariane, spread, n_passes, altitude_m,
                                                                            epoch_s):
    model, nominal, omap = ariane
    rows, epoch = _members(nominal, 150, np.random.default_rng(4), **spread)
    alt_map, ep_map = _fly(model, rows, epoch, n_passes, omap)
    alt, ep = _fly(model, rows, epoch, n_passes)
    assert np.abs(alt_map - alt).max() <= altitude_m
    assert np.abs((ep_map - ep) / np.timedelta64(1, "s")).max() <= epoch_s
    assert np.ptp(alt[-1]) > 20 * np.abs(alt_map - alt).max()  # the members really part


def test_the_kernel_is_its_numpy_reference_to_rounding(ariane, jit_path):
    model, nominal, omap = ariane
    rows, epoch = _members(nominal, 300, np.random.default_rng(7), perigee=3e3, apogee=40e3,
                           inclination=np.radians(0.2), node=np.radians(0.4), argp=np.radians(0.4), epoch=1800.0)
    fast, ref = omap.pass_geometry(0, rows, epoch, model), omap.pass_geometry_reference(0, rows, epoch, model)
    assert not omap.mapped(0, rows, epoch.astype(np.int64)).all()  # some members take the exact path
    for name, a, b in zip(fast._fields, fast, ref):
        if a.dtype.kind == "M":
            assert np.abs((a - b) / np.timedelta64(1, "ns")).max() <= 1, name
        elif a.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-9 if name != "altitude" else 1e-5, err_msg=name)
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)


def test_the_kernel_gives_the_same_bits_on_both_paths(ariane):
    model, nominal, omap = ariane
    rows, epoch = _members(nominal, 60, np.random.default_rng(8), perigee=3e3, apogee=30e3,
                           inclination=np.radians(0.1), node=np.radians(0.3), argp=np.radians(0.3), epoch=1800.0)
    assert omap.mapped(0, rows, epoch.astype(np.int64)).sum() > 50
    plain, compiled = (omap.pass_geometry(0, rows, epoch, model, path=path) for path in ("plain", "compiled"))
    for name, a, b in zip(plain._fields, plain, compiled):
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_members_beyond_the_limits_take_the_exact_path_and_none_depends_on_the_others(ariane):
    model, nominal, omap = ariane
    rows, epoch = _members(nominal, 40, np.random.default_rng(9), perigee=1e3, apogee=10e3, inclination=1e-4,
                           node=1e-3, argp=1e-3)
    rows[:5, 3] += 2.0 * LIMITS[3]  # five nodes beyond the limit
    inside = omap.mapped(0, rows, epoch.astype(np.int64))
    assert not inside[:5].any() and inside[5:].all()
    geo = omap.pass_geometry(0, rows, epoch, model)
    exact = next_pass_geometry(KeplerElements(*rows[:5].T, epoch=epoch[:5], element_type="mean"), model)
    for name, a, b in zip(geo._fields, geo, exact):
        np.testing.assert_array_equal(a[:5], b, err_msg=name)
    for member in (3, 17):
        alone = omap.pass_geometry(0, rows[member:member + 1], epoch[member:member + 1], model)
        for name, a, b in zip(geo._fields, geo, alone):
            np.testing.assert_array_equal(a[member:member + 1], b, err_msg=name)


def test_passes_beyond_the_map_are_exact(ariane):
    model, nominal, omap = ariane
    rows = np.array([[nominal.a[0], nominal.e[0], nominal.i[0], nominal.raan[0], nominal.argp[0], 0.0]])
    epoch = np.array([nominal.epoch[0]], dtype="datetime64[ns]")
    geo, exact = omap.pass_geometry(PASSES, rows, epoch, model), next_pass_geometry(
        KeplerElements(*rows.T, epoch=epoch, element_type="mean"), model)
    for name, a, b in zip(geo._fields, geo, exact):
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_a_map_is_refused_by_a_model_with_drag_or_other_physics(ariane):
    model, nominal, omap = ariane
    with pytest.raises(ValueError, match=r"orbit_map must be an OrbitMap built for this model \(mu, j2, luni_solar "
                                         r"= .*, True, False\) without drag decay"):
        dataclasses.replace(model, luni_solar=False, orbit_map=omap)
    with pytest.raises(ValueError, match="with ballistic_coefficient 0.01"):
        dataclasses.replace(model, ballistic_coefficient=0.01, orbit_map=omap)
    with pytest.raises(ValueError, match="OrbitMap needs a model without drag decay"):
        OrbitMap.of(nominal, dataclasses.replace(model, ballistic_coefficient=0.01), 3)


def test_an_equatorial_orbit_is_not_mapped(ariane):
    """Omega is undefined at i = 0 (and omega with it): no pass of such an orbit is mapped, its members fly exactly."""
    model, nominal, _ = ariane
    equatorial = nominal.with_(i=np.zeros(1))
    omap = OrbitMap.of(equatorial, model, 5)
    assert omap.n_passes == 0
    rows = np.array([[nominal.a[0], nominal.e[0], 0.0, 1.0, 3.0, np.pi]])
    epoch = np.array([nominal.epoch[0]], dtype="datetime64[ns]")
    geo = omap.pass_geometry(0, rows, epoch, model)
    exact = next_pass_geometry(KeplerElements(*rows.T, epoch=epoch, element_type="mean"), model)
    for name, a, b in zip(geo._fields, geo, exact):
        np.testing.assert_array_equal(a, b, err_msg=name)
