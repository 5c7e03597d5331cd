"""The NRLMSIS index table: tricubic interpolation on the grid and its error against direct calls."""

import dataclasses

import numpy as np
import pytest

from gtoattitude.models import index_grid
from gtoattitude.models.atmosphere import NRLMSISAtmosphere

KM = 1e3
EPOCH = np.datetime64("2024-06-15T03:00")
#: two perigee geometries: (latitude rad, longitude rad, epoch): June night-side low latitude, December high south
GEOMETRIES = ((0.3, -1.0, EPOCH), (-1.2, 2.0, np.datetime64("2024-12-01T15:00")))


def _members(n, seed=1):
    """F10.7, F10.7a 60-350 sfu with |F10.7 - F10.7a| <= 100 sfu, Ap 0-100 (uniform, a wide dispersion range)."""
    rng = np.random.default_rng(seed)
    f107a = rng.uniform(60.0, 350.0, n)
    f107 = np.clip(f107a + rng.uniform(-100.0, 100.0, n), 60.0, 350.0)
    return f107, f107a, rng.uniform(0.0, 100.0, n)


def _pair(f107, f107a, ap):
    table = NRLMSISAtmosphere(150.0, 150.0, 15.0).with_member_indices(f107=f107 - 150.0, f107a=f107a - 150.0,
                                                                      ap=ap - 15.0)
    return table, dataclasses.replace(table, member_indices="direct")


def test_tricubic_reproduces_cubics_in_each_axis_exactly():
    # the tensor-product cubic Lagrange stencil is exact for any polynomial of degree <= 3 in each
    # grid coordinate (F10.7, F10.7a, sqrt(Ap)); checked against the polynomial itself
    f, fa, a = index_grid.node_values(np.arange(np.prod(index_grid.GRID_SHAPE)))

    def poly(f, fa, a):
        x, y, u = f / 100.0, fa / 100.0, np.sqrt(a) / 10.0
        return 1.0 + x**3 - 2.0 * x * y**2 + 0.5 * u**3 * x - y * u**2 + 0.3 * x**3 * y**3 * u**3

    table = poly(f, fa, a)
    rng = np.random.default_rng(3)
    q = rng.uniform(60.0, 400.0, 2000), rng.uniform(60.0, 400.0, 2000), rng.uniform(0.0, 400.0, 2000)
    q = tuple(np.append(v, ends) for v, ends in zip(q, ([60.0, 400.0], [400.0, 60.0], [0.0, 400.0])))
    starts, weights = index_grid.grid_coordinates(*q)
    np.testing.assert_allclose(index_grid.interpolate(table, starts, weights), poly(*q), rtol=1e-12, atol=1e-12)
    # the stencils' nodes are all the interpolation reads
    needed = index_grid.stencil_nodes(starts)
    sparse = np.full(table.size, np.nan)
    sparse[needed] = table[needed]
    assert np.isfinite(index_grid.interpolate(sparse, starts, weights)).all()


@pytest.mark.parametrize("altitude_km", [150.0, 250.0, 400.0, 600.0])
def test_table_error_against_direct_msis_calls(altitude_km):
    """<= 0.5 % in rho_p and H_p over a wide dispersion range (measured: <= 0.17 % and <= 0.1 %)."""
    table, direct = _pair(*_members(400))
    for lat, lon, epoch in GEOMETRIES:
        h = np.array([altitude_km * KM])  # one point, shape (1,), that the 400 members share: outputs (400,)
        rho_t, H_t = table.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=epoch)
        rho_d, H_d = direct.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=epoch)
        assert rho_t.shape == H_t.shape == rho_d.shape == (400,)
        assert np.max(np.abs(rho_t / rho_d - 1.0)) <= 2e-3
        assert np.max(np.abs(H_t / H_d - 1.0)) <= 1e-3
        assert np.max(np.abs(rho_t / rho_d - 1.0)) > 1e-7  # an interpolation, not the direct numbers


def test_members_at_grid_nodes_get_the_direct_values():
    f107, f107a, ap = np.array([140.0, 60.0, 400.0]), np.array([160.0, 100.0, 380.0]), np.array([16.0, 0.0, 400.0])
    table, direct = _pair(f107, f107a, ap)
    args = {"latitude": 0.2, "longitude": 1.0, "epoch": EPOCH}
    for got, want in zip(table.density_and_scale_height(250 * KM, **args),
                         direct.density_and_scale_height(250 * KM, **args)):
        np.testing.assert_allclose(got, want, rtol=1e-13)


def test_a_members_values_do_not_depend_on_its_call_mates():
    """Bit for bit: the chunk identity of Monte Carlo files needs it."""
    f107, f107a, ap = _members(60, seed=7)
    table, _ = _pair(f107, f107a, ap)
    h = np.array([[200.0], [310.0]]) * KM  # (2, 1) points x 60 members -> (2, 60)
    lat = np.array([[0.1], [-0.4]])
    args = {"longitude": 0.7, "epoch": EPOCH}
    rho, H = table.density_and_scale_height(h, latitude=lat, **args)
    assert rho.shape == H.shape == (2, 60)
    for members in (np.array([5]), np.array([59, 3, 17]), slice(20, 40)):
        r, s = table.take(members).density_and_scale_height(h, latitude=lat, **args)
        np.testing.assert_array_equal(r, rho[:, members])
        np.testing.assert_array_equal(s, H[:, members])


def test_points_that_differ_per_member_are_direct():
    f107, f107a, ap = _members(3)
    table, direct = _pair(f107, f107a, ap)
    h = np.array([200.0, 250.0, 300.0]) * KM
    args = {"latitude": 0.1, "longitude": 0.0, "epoch": EPOCH}
    np.testing.assert_array_equal(table.density_and_scale_height(h, **args), direct.density_and_scale_height(h, **args))


def test_members_near_msis_overflow_are_evaluated_directly():
    # MSIS 2.1 returns an infinite density at F10.7 = 60 sfu with F10.7a = 380 sfu, Ap = 9 (measured
    # here at this point); a member whose stencil reaches those nodes gets the direct values
    f107, f107a, ap = np.array([75.0, 150.0]), np.array([345.0, 150.0]), np.array([10.0, 15.0])
    table, direct = _pair(f107, f107a, ap)
    with np.errstate(all="ignore"):
        corner = NRLMSISAtmosphere(60.0, 380.0, 9.0).density(150 * KM, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    assert not np.isfinite(corner)
    rho_t, H_t = table.density_and_scale_height(150 * KM, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    rho_d, H_d = direct.density_and_scale_height(150 * KM, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    assert rho_t[0] == rho_d[0] and H_t[0] == H_d[0]
    assert np.isfinite(rho_t).all() and rho_t[1] != rho_d[1]


def test_member_indices_option_is_checked():
    with pytest.raises(ValueError, match="member_indices must be one of"):
        NRLMSISAtmosphere(150.0, 150.0, 15.0, member_indices="grid")


def test_points_in_groups_equal_one_call(monkeypatch):
    """MSIS at the nodes is called for a group of points at a time (memory); the same numbers."""
    from gtoattitude.models import atmosphere

    table, _ = _pair(*_members(30, seed=2))
    h = np.array([[180.0], [240.0], [300.0]]) * KM
    one = table.density_and_scale_height(h, latitude=0.2, longitude=1.0, epoch=EPOCH)
    monkeypatch.setattr(atmosphere, "MSIS_POINTS_PER_CALL", 1)  # one point per group
    np.testing.assert_array_equal(table.density_and_scale_height(h, latitude=0.2, longitude=1.0, epoch=EPOCH), one)


def test_table_on_a_daily_table_takes_each_points_row(tmp_path):
    csv_path = tmp_path / "sw.csv"
    csv_path.write_text("date,f107,f107a,ap\n2020-03-19,100,110,5\n2020-03-20,200,120,30\n")
    table = NRLMSISAtmosphere.from_csv(csv_path).with_member_indices(f107=np.array([-20.0, 35.0, 50.0]),
                                                                      ap=np.array([0.0, 7.0, 2.0]))
    direct = dataclasses.replace(table, member_indices="direct")
    t = np.array(["2020-03-19T06:00", "2020-03-20T18:00"], dtype="datetime64[s]")[:, None]
    args = {"latitude": 0.0, "longitude": 0.0, "epoch": t}
    rho_t, H_t = table.density_and_scale_height(np.full((2, 1), 250 * KM), **args)
    rho_d, H_d = direct.density_and_scale_height(np.full((2, 1), 250 * KM), **args)
    assert rho_t.shape == (2, 3) and np.max(np.abs(rho_t / rho_d - 1.0)) <= 2e-3
    assert np.max(np.abs(H_t / H_d - 1.0)) <= 1e-3
    assert rho_d[1, 0] / rho_d[0, 0] > 1.2  # the second row's indices really are other ones
