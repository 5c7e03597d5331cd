"""Geomagnetic field: our EME2000 wrapper against direct ppigrf evaluations; the torque formulas."""

import numpy as np
import ppigrf
import pytest

from gtoattitude.models import magnetic
from gtoattitude.models.earth import ecef_to_geodetic, eci_to_ecef
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors

EPOCH = np.datetime64("1981-12-22T00:00", "ns")  # on the 10-day coefficient grid counted from 1900-01-01


def _orbit_points(n=40):
    # MARECS-A GTO (Table 3), points spread in mean anomaly
    el = KeplerElements(24363e3, 0.73, np.radians(10.565), np.radians(273.7), np.radians(174.8),
                        np.linspace(-0.6, 0.6, n), EPOCH)
    r, _ = state_vectors(el)
    return r, EPOCH + (np.linspace(-0.6, 0.6, n) / 1.6e-4 * 1e9).astype("timedelta64[ns]")


def test_epoch_is_on_the_coefficient_grid():
    assert magnetic._coefficient_dates(EPOCH) == EPOCH


def test_igrf_field_matches_ppigrf_geodetic_interface():
    # independent path: ppigrf.igrf takes WGS 84 geodetic lon, lat, h and returns (east, north, up);
    # we rotate ENU to Earth-fixed xyz here and compare in Earth-fixed axes.  The coefficient date of
    # ppigrf is the node's own epoch; ours is rounded to 10 days: the secular variation over <= 5 days
    # (about 50 nT/yr) bounds the difference by 1e-4 relative; at this epoch (on the grid) the offsets of
    # the node epochs (<= 1 h) leave < 1e-6.
    r, t = _orbit_points()
    ours = eci_to_ecef(magnetic.igrf_field(r, t), t)
    for k in range(0, len(t), 7):
        x = eci_to_ecef(r[k], t[k])
        lat, lon, h = ecef_to_geodetic(x)
        be, bn, bu = (c.ravel()[0] for c in ppigrf.igrf(np.degrees(lon), np.degrees(lat), h / 1e3, t[k].astype("datetime64[us]").item()))
        sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
        east, north, up = np.array([-so, co, 0.0]), np.array([-sl * co, -sl * so, cl]), np.array([cl * co, cl * so, sl])
        direct = 1e-9 * (be * east + bn * north + bu * up)
        np.testing.assert_allclose(ours[k], direct, rtol=0.0, atol=1e-6 * np.linalg.norm(direct))


def test_dipole_matches_ppigrf_degree_one():
    # independent: ppigrf's own expansion truncated at degree 1, in geocentric components
    r, t = _orbit_points(12)
    ours = eci_to_ecef(magnetic.dipole_field(r, EPOCH), EPOCH)
    x = eci_to_ecef(r, EPOCH)
    rn = np.linalg.norm(x, axis=-1)
    th, ph = np.arccos(x[:, 2] / rn), np.arctan2(x[:, 1], x[:, 0])
    br, bt, bp = (c[0] for c in ppigrf.igrf_gc(rn / 1e3, np.degrees(th), np.degrees(ph), EPOCH.astype("datetime64[us]").item(), max_degree=1))
    r_hat = x / rn[:, None]
    t_hat = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], -1)
    p_hat = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], -1)
    direct = 1e-9 * (br[:, None] * r_hat + bt[:, None] * t_hat + bp[:, None] * p_hat)
    np.testing.assert_allclose(ours, direct, rtol=0.0, atol=1e-10 * np.abs(direct).max())  # rounding


def test_dipole_is_close_to_igrf_far_out():
    # the degree >= 2 terms fall off as (a/r)^4 and faster: < 5 % beyond 4 Earth radii (published order)
    r = np.array([[2.6e7, 0.0, 0.0], [0.0, -2.6e7, 1e7]])
    full, dip = magnetic.igrf_field(r, EPOCH), magnetic.dipole_field(r, EPOCH)
    assert np.all(np.linalg.norm(full - dip, axis=-1) < 0.05 * np.linalg.norm(full, axis=-1))


def test_eddy_torque_is_the_cross_product_form():
    # definition (Wertz 1978): T = k_e (omega x B) x B; axial part -k_e omega |z x B|^2 (despin)
    rng = np.random.default_rng(1)
    z = rng.normal(size=(5, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    B = 3e-5 * rng.normal(size=(5, 3))
    T = magnetic.eddy_current_torque(z, B, spin_rate=0.3, coefficient=2e3)
    np.testing.assert_allclose(T, 2e3 * np.cross(np.cross(0.3 * z, B), B), rtol=1e-13, atol=0.0)
    np.testing.assert_allclose(np.sum(T * z, -1), -2e3 * 0.3 * np.sum(np.cross(z, B) ** 2, -1), rtol=1e-12)
    np.testing.assert_allclose(magnetic.dipole_torque(z, B, dipole=1.5), 1.5 * np.cross(z, B), rtol=1e-15)


def test_epoch_outside_igrf_is_refused():
    with pytest.raises(ValueError, match=r"epoch must be within the IGRF-14 range .* got 2031-01-01"):
        magnetic.igrf_field([7e6, 0, 0], np.datetime64("2031-01-01", "ns"))
    with pytest.raises(ValueError, match="field_model must be one of 'igrf', 'dipole'"):
        magnetic.geomagnetic_field([7e6, 0, 0], EPOCH, "chaos")


@pytest.mark.parametrize("date", ["1900-01-01", "1965-03-07T12:00", "1981-12-22", "2024-06-15", "2025-01-01",
                                  "2029-12-22", "2030-01-01"])
def test_igrf_synthesis_is_ppigrf_bit_for_bit(date):
    """``_igrf_gc`` (the coefficient file read once) against ``ppigrf.igrf_gc`` (read at every call):
    the same numbers, at IGRF epochs, between them, at the ends of the range and at the poles."""
    rng = np.random.default_rng(7)
    r, theta, phi = rng.uniform(6500.0, 50000.0, 150), rng.uniform(0.0, 180.0, 150), rng.uniform(-180.0, 180.0, 150)
    theta[:2] = 0.0, 180.0
    when = np.datetime64(date, "us").item()
    for ours, theirs in zip(magnetic._igrf_gc(r, theta, phi, when), ppigrf.igrf_gc(r, theta, phi, when)):
        np.testing.assert_array_equal(ours, theirs[0])


def test_igrf_coefficient_file_is_read_once(monkeypatch):
    import ppigrf.ppigrf as pp

    magnetic._igrf_table.cache_clear()
    calls = []
    read = pp.read_shc
    monkeypatch.setattr(pp, "read_shc", lambda *args: (calls.append(args), read(*args))[1])
    r, epochs = _orbit_points()
    for days in (0, 20, 40):  # three coefficient dates, three field evaluations
        magnetic.igrf_field(r, epochs + np.timedelta64(days, "D"))
    assert len(calls) == 1
    magnetic._igrf_table.cache_clear()
