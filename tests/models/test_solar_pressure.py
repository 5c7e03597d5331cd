"""Solar radiation pressure: face force, exact spin average, table, revolution impulse."""

import numpy as np
import pytest

from gtoattitude.constants import AU, MU_EARTH, R_EARTH, SOLAR_IRRADIANCE_1AU, SPEED_OF_LIGHT
from gtoattitude.models import solar_pressure as sp
from gtoattitude.models.geometry import Box, Cylinder
from gtoattitude.models.optics import OpticalProperties
from gtoattitude.models.panels import PanelBody
from gtoattitude.models.sun import sun_position
from gtoattitude.propagator.orbit.kepler import KeplerElements, period, state_vectors

# MARECS-A box (marecs-a.toml) and the gto-ariane stage, with assumed finishes (solar cells on the sides)
MARECS = Box(1.770, 1.770, 2.618, 0.809, 0.809, 0.215, 0.762, 0.332, optics_sides=OpticalProperties(0.75, 0.2, 0.05),
             optics_top=OpticalProperties(0.3, 0.1, 0.6), optics_bottom=OpticalProperties(0.9, 0.0, 0.1))
STAGE = Cylinder(2.6, 2.8, 1.9, optics_shell=OpticalProperties(0.4, 0.5, 0.1), optics_top=OpticalProperties(0.2, 0.0, 0.8))


def _random_body(seed=7, n=6):
    rng = np.random.default_rng(seed)
    fractions = rng.dirichlet([1.0, 1.0, 1.0], n)
    return PanelBody(rng.uniform(0.2, 2.0, n), rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), *fractions.T)


def _brute_spin_average(body, theta, n_phase=2**16):
    """Independent: the instantaneous lit-panel torque at n_phase uniform spin phases, averaged."""
    phi = 2.0 * np.pi * np.arange(n_phase) / n_phase
    c, s = np.cos(phi), np.sin(phi)
    sun = np.array([np.sin(theta), 0.0, np.cos(theta)])
    sun_body = np.stack([sun[0] * c, -sun[0] * s, np.full(n_phase, sun[2])], axis=-1)
    M = sp.instantaneous_force_and_torque(body, sun_body, pressure=1.0)[1]
    return np.array([np.mean(M[:, 0] * c - M[:, 1] * s), np.mean(M[:, 0] * s + M[:, 1] * c), np.mean(M[:, 2])])


@pytest.mark.parametrize("body", [MARECS.to_panels(), STAGE.to_panels(8), _random_body()], ids=["box", "cylinder", "random"])
def test_spin_average_exact_against_brute_force(body):
    theta = np.array([0.0, 0.2, 0.9, np.pi / 2, 2.1, 3.0, np.pi])
    got = sp.spin_averaged_torque(body, theta)
    expected = np.array([_brute_spin_average(body, t) for t in theta])
    # 2^16 phases: the lit mask puts a kink in the integrand, trapezoid error ~ h^2 ~ 9e-9 / 12; measured
    # (max over theta, of the maximum) 4.6e-10 box, 1.7e-10 cylinder, 0.9e-10 random (at 2^17: 1.2e-10,
    # 0.4e-10, 0.2e-10; x4 per halving, the h^2 law), re-measured when 2^17 became 2^16
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-9 * np.abs(expected).max())


def test_faceted_sphere_force_matches_published_coefficient():
    # Montenbruck & Gill (2000), Sect. 3.4.2: a sphere of radius r feels P pi r^2 (1 + 4 rho_d / 9) along
    # the photon direction whatever its specular fraction.  Faceted on a 200 x 400 latitude-longitude grid.
    r, n_lat, n_lon = 1.3, 200, 400
    lat_e = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)
    lon_e = np.linspace(0.0, 2 * np.pi, n_lon + 1)
    lat, lon = np.meshgrid(0.5 * (lat_e[1:] + lat_e[:-1]), 0.5 * (lon_e[1:] + lon_e[:-1]), indexing="ij")
    area = r**2 * np.outer(np.diff(np.sin(lat_e)), np.diff(lon_e)).ravel()
    outward = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1).reshape(-1, 3)
    sun = np.array([0.3, -0.2, 0.93])
    sun /= np.linalg.norm(sun)
    for absorbed, specular, diffuse in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.2, 0.3, 0.5)):
        body = PanelBody(area, -outward, r * outward, absorbed, specular, diffuse)
        force, torque = sp.instantaneous_force_and_torque(body, sun, pressure=1.0)
        expected = -np.pi * r**2 * (1 + 4 * diffuse / 9) * sun
        np.testing.assert_allclose(force, expected, rtol=0.0, atol=1e-3 * np.pi * r**2)  # O(h^2) faceting
        np.testing.assert_allclose(torque, 0.0, atol=1e-4 * np.pi * r**3)  # zero for the sphere; faceting leaves ~4e-6


@pytest.mark.parametrize("body", [MARECS, STAGE], ids=["box", "cylinder"])
def test_axisymmetric_body_precesses_about_the_sun_line(body):
    # Delta z = <T> dt / H must be normal to s (no change of the Sun aspect angle) and to z
    rng = np.random.default_rng(11)
    table = sp.SpinAveragedTable(body.to_panels())
    z = rng.normal(size=(50, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    s = rng.normal(size=(50, 3))
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    T = table.torque(z, s)
    size = np.linalg.norm(T, axis=-1)
    assert np.all(np.abs(np.einsum("ij,ij->i", T, s)) <= 1e-14 * size)  # rounding
    assert np.all(np.abs(np.einsum("ij,ij->i", T, z)) <= 1e-14 * size)
    assert np.all(size > 0.0)


def test_table_against_exact_average():
    table = sp.SpinAveragedTable(MARECS.to_panels())
    theta = np.random.default_rng(2).uniform(0.0, np.pi, 2001)
    exact = sp.spin_averaged_torque(MARECS.to_panels(), theta)
    x0 = np.array([1.0, 0.0, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    s = np.sin(theta)[:, None] * x0 + np.cos(theta)[:, None] * z
    got = table.torque(np.broadcast_to(z, s.shape), s)
    # linear interpolation on 4097 nodes: measured 1.6e-7 of the maximum
    np.testing.assert_allclose(got, exact, rtol=0.0, atol=1e-6 * np.abs(exact).max())


def test_a_body_with_equal_fields_gets_the_table_its_own_call_gives():
    # independent computation: spin_averaged_torque on the table's nodes, called directly (no table involved)
    body = _random_body(seed=21)
    first = sp.SpinAveragedTable(body, n_nodes=65)
    again = sp.SpinAveragedTable(_random_body(seed=21), n_nodes=65)  # another body of the same inputs
    assert again.tau is first.tau and not first.tau.flags.writeable
    np.testing.assert_array_equal(first.tau, sp.spin_averaged_torque(body, np.linspace(0.0, np.pi, 65)))
    # other fractions on one panel, or another node count: a table of its own
    diffuse = body.diffuse.copy()
    diffuse[0], absorbed = diffuse[0] + 0.01, body.absorbed.copy()
    absorbed[0] -= 0.01
    other = PanelBody(body.areas, body.normals, body.centres, absorbed, body.specular, diffuse)
    for table, direct in ((sp.SpinAveragedTable(other, n_nodes=65), sp.spin_averaged_torque(other, first.theta)),
                          (sp.SpinAveragedTable(body, n_nodes=33), sp.spin_averaged_torque(body, first.theta[::2]))):
        np.testing.assert_array_equal(table.tau, direct)
        assert not np.array_equal(table.tau, first.tau[: len(table.tau)])


def test_pressure_scales_with_inverse_square_distance():
    # IAU 2015 B3 nominal irradiance over c: 4.5398e-6 Pa at 1 AU
    np.testing.assert_allclose(sp.solar_pressure(AU), SOLAR_IRRADIANCE_1AU / SPEED_OF_LIGHT, rtol=1e-15)
    np.testing.assert_allclose(sp.solar_pressure([0.5 * AU, 2 * AU]), np.array([4.0, 0.25]) * sp.PRESSURE_1AU, rtol=1e-15)


def _circular_orbit_through_sun(radius, epoch):
    """A circular polar orbit whose plane contains the Sun direction (longest eclipse)."""
    s = sun_position(epoch)
    raan = np.arctan2(s[1], s[0])  # normal (sin raan, -cos raan, 0) is then normal to s's equatorial part
    return KeplerElements(radius, 0.0, np.pi / 2, raan, 0.0, 0.0, epoch), s


def test_pressure_impulse_cylindrical_eclipse_matches_closed_form():
    # independent: a circular orbit in a cylindrical shadow, the Sun at angle beta to the orbit plane, is
    # dark while |r x s| < R_E behind the Earth: for 2 arccos(sqrt(r^2 - R_E^2) / (r cos beta)) / n
    # (2 arcsin(R_E / r) / n for beta = 0)
    epoch = np.datetime64("2024-06-15T00:00", "ns")
    r = 7000e3
    el, sun = _circular_orbit_through_sun(r, epoch)
    T = period(r)
    K = 20000
    pos, _ = state_vectors(KeplerElements(*(np.full(K, getattr(el, f)) for f in ("a", "e", "i", "raan")),
                                          np.zeros(K), 2 * np.pi * np.arange(K) / K, epoch))
    W = sp.pressure_impulse(pos, sun, period=T, shadow="cylindrical")
    n_hat = np.array([np.sin(el.raan), -np.cos(el.raan), 0.0])
    s_hat = sun / np.linalg.norm(sun)
    beta = np.arcsin(np.dot(n_hat, s_hat))
    dark = 2 * np.arccos(np.sqrt(r**2 - R_EARTH**2) / (r * np.cos(beta))) / np.sqrt(MU_EARTH / r**3)
    p = sp.solar_pressure(np.linalg.norm(sun))
    # one time step T/K per shadow edge; the Sun distance varies by r/AU = 5e-5 along the orbit
    np.testing.assert_allclose(W, p * (T - dark), rtol=5e-5 + 2.0 / K)
    assert dark > 0.3 * T


def test_pressure_impulse_no_shadow_is_pressure_times_period():
    epoch = np.datetime64("2024-06-15T00:00", "ns")
    s = sun_position(epoch)
    s_hat = s / np.linalg.norm(s)
    # orbit normal along the Sun: never in shadow
    i = np.arccos(s_hat[2])
    raan = np.arctan2(s_hat[0], -s_hat[1])
    K = 512
    M = 2 * np.pi * np.arange(K) / K
    pos, _ = state_vectors(KeplerElements(24363e3, 0.73, i, raan, 1.0, M, epoch))
    W = sp.pressure_impulse(pos, s, period=period(24363e3))
    d = np.linalg.norm(s - pos, axis=-1)
    np.testing.assert_allclose(W, np.mean(sp.solar_pressure(d)) * period(24363e3), rtol=1e-14)


def test_bad_optics_name_the_fractions():
    with pytest.raises(ValueError, match=r"absorbed \+ specular \+ diffuse must sum to 1, got 1.1"):
        OpticalProperties(0.5, 0.3, 0.3)
    with pytest.raises(ValueError, match=r"specular must be in \[0, 1\], got 1.5"):
        OpticalProperties(0.0, 1.5, -0.5)
    with pytest.raises(ValueError, match=r"diffuse must be in \[0, 1\]"):
        PanelBody([1.0], [[0, 0, 1]], [[0, 0, 0]], 0.5, 0.0, [1.2])
