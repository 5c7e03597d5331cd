"""Tables about a reference perigee (models/perigee_table.py): error against direct MSIS calls, identities."""

import dataclasses

import numpy as np
import pytest

from gtoattitude.constants import OMEGA_EARTH
from gtoattitude.models.atmosphere import ExponentialAtmosphere, NRLMSISAtmosphere
from gtoattitude.models.perigee_table import (
    MAX_ALTITUDE_OFFSET,
    MAX_POSITION_OFFSET,
    MAX_TAU,
    PerigeeTableAtmosphere,
    ReferencePerigees,
)

KM = 1e3
T0 = np.datetime64("2026-03-01T12:00", "us")
#: reference perigees (altitude km, latitude deg, longitude deg, epoch): GTO-like low latitudes at
#: several local times and seasons, one at 20 deg, from the lowest to the highest the tables serve
REFERENCES = ((140.0, -5.0, 30.0, T0), (200.0, -7.0, 200.0, np.datetime64("2026-06-20T03:00", "us")),
              (250.0, 20.0, 100.0, np.datetime64("2026-09-10T18:00", "us")),
              (300.0, 0.0, 300.0, np.datetime64("2026-12-01T08:00", "us")))


def _atmospheres(n, seed=1):
    """Tables and direct calls for n members: F10.7 90-250, F10.7a 110-200 sfu, Ap 4-60 (uniform) about 150/150/15."""
    rng = np.random.default_rng(seed)
    f107, f107a, ap = rng.uniform(90.0, 250.0, n), rng.uniform(110.0, 200.0, n), rng.uniform(4.0, 60.0, n)
    members = NRLMSISAtmosphere(150.0, 150.0, 15.0).with_member_indices(f107=f107 - 150.0, f107a=f107a - 150.0,
                                                                        ap=ap - 15.0)
    return members, dataclasses.replace(members, member_indices="direct")


def _reference(h_km, lat_deg, lon_deg, epoch):
    return ReferencePerigees(np.array([epoch]), np.array([h_km * KM]), np.radians([lat_deg]), np.radians([lon_deg]))


def _perigees(reference, n, seed, scale=1.0):
    """n perigees about ``reference``, uniform within ``scale`` x the tables' limits: (h, lat, lon, epoch)."""
    rng = np.random.default_rng(seed)
    tau = rng.uniform(-1.0, 1.0, n) * MAX_TAU * scale
    line = reference.longitude[0] - OMEGA_EARTH * tau
    return (reference.altitude[0] + rng.uniform(-1.0, 1.0, n) * MAX_ALTITUDE_OFFSET * scale,
            reference.latitude[0] + rng.uniform(-1.0, 1.0, n) * MAX_POSITION_OFFSET * scale,
            line + rng.uniform(-1.0, 1.0, n) * MAX_POSITION_OFFSET * scale,
            reference.epoch[0] + np.round(tau * 1e6).astype("timedelta64[us]"))


def _both(tables, direct, points):
    h, lat, lon, t = points
    return (tables.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=t),
            direct.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=t))


@pytest.mark.parametrize("reference", REFERENCES, ids=lambda r: f"{r[0]:.0f}km")
def test_error_against_direct_msis_calls(reference):
    """<= 0.5 % in rho_p and H_p (the bound asked for) over the whole box of limits and indices.

    Measured in writing the module (4000 members per reference): <= 0.27 % in rho, <= 0.14 % in H at
    140-250 km, 0.42 % and 0.25 % at 300 km; 0.6 % at 400 km, which the tables therefore do not serve.
    """
    members, direct = _atmospheres(300, seed=3)
    ref = _reference(*reference)
    (rho_t, H_t), (rho_d, H_d) = _both(PerigeeTableAtmosphere(members, ref), direct, _perigees(ref, 300, seed=4))
    assert rho_t.shape == H_t.shape == (300,)
    assert np.max(np.abs(rho_t / rho_d - 1.0)) <= 5e-3
    assert np.max(np.abs(H_t / H_d - 1.0)) <= 5e-3
    assert np.max(np.abs(rho_t / rho_d - 1.0)) > 1e-6  # the tables served, not the direct calls


@pytest.mark.parametrize("reference", REFERENCES, ids=lambda r: f"{r[0]:.0f}km")
def test_at_the_atmospheres_own_indices_the_time_line_alone(reference):
    """No per-member indices (orbits dispersed, space weather not): G(h, tau) + g . (dphi, dlambda) alone.

    Measured in writing it (4000 points per reference): <= 0.08 % in rho and 0.04 % in H; held to 0.5 %.
    """
    atm = NRLMSISAtmosphere(150.0, 150.0, 15.0)
    ref = _reference(*reference)
    tables = PerigeeTableAtmosphere(atm, ref)
    assert tables.n_members is None
    (rho_t, H_t), (rho_d, H_d) = _both(tables, atm, _perigees(ref, 300, seed=15))
    assert np.max(np.abs(rho_t / rho_d - 1.0)) <= 5e-3
    assert np.max(np.abs(H_t / H_d - 1.0)) <= 5e-3
    assert np.max(np.abs(rho_t / rho_d - 1.0)) > 1e-7  # the tables served
    # at the reference point itself: the line's node, MSIS there (interpolation weights 0 and 1)
    point = {"latitude": ref.latitude, "longitude": ref.longitude, "epoch": ref.epoch}
    np.testing.assert_allclose(tables.density_and_scale_height(ref.altitude, **point),
                               atm.density_and_scale_height(ref.altitude, **point), rtol=1e-12)


def test_at_its_reference_point_a_member_gets_the_index_table_value():
    # at tau = 0, h = h_r, on the line, Eq. (1) is T alone at an altitude node: the index table at that point
    members, _ = _atmospheres(40, seed=5)
    ref = _reference(*REFERENCES[1])
    args = {"latitude": ref.latitude, "longitude": ref.longitude, "epoch": ref.epoch}
    rho_t, H_t = PerigeeTableAtmosphere(members, ref).density_and_scale_height(ref.altitude, **args)
    rho_i, H_i = members.density_and_scale_height(ref.altitude, **args)  # (1,) point shared: the index table
    np.testing.assert_allclose(rho_t, rho_i, rtol=1e-12)
    np.testing.assert_allclose(H_t, H_i, rtol=1e-12)


def test_members_outside_the_limits_get_the_direct_values():
    members, direct = _atmospheres(200, seed=6)
    ref = _reference(*REFERENCES[2])
    h, lat, lon, t = _perigees(ref, 200, seed=7, scale=1.2)  # about half of them outside some limit
    (rho_t, H_t), (rho_d, H_d) = _both(PerigeeTableAtmosphere(members, ref), direct, (h, lat, lon, t))
    tau = (t - ref.epoch[0]).astype(float) / 1e6
    dlon = np.mod(lon - (ref.longitude[0] - OMEGA_EARTH * tau) + np.pi, 2 * np.pi) - np.pi
    outside = ((np.abs(tau) > MAX_TAU) | (np.abs(h - ref.altitude[0]) > MAX_ALTITUDE_OFFSET)
               | (np.abs(lat - ref.latitude[0]) > MAX_POSITION_OFFSET) | (np.abs(dlon) > MAX_POSITION_OFFSET))
    assert 50 < outside.sum() < 150
    np.testing.assert_array_equal(rho_t[outside], rho_d[outside])
    np.testing.assert_array_equal(H_t[outside], H_d[outside])
    assert np.all(rho_t[~outside] != rho_d[~outside])


def test_a_reference_above_the_tables_ceiling_serves_no_member():
    members, direct = _atmospheres(20, seed=8)
    ref = _reference(400.0, -10.0, 150.0, T0)
    (rho_t, H_t), (rho_d, H_d) = _both(PerigeeTableAtmosphere(members, ref), direct, _perigees(ref, 20, seed=9))
    np.testing.assert_array_equal(rho_t, rho_d)
    np.testing.assert_array_equal(H_t, H_d)


def test_a_members_values_do_not_depend_on_its_call_mates():
    """Bit for bit, as the Monte Carlo's chunk identity needs: each member alone, in subsets, all together."""
    members, _ = _atmospheres(60, seed=10)
    refs = ReferencePerigees(*(np.array(v) for v in zip(*[
        (r[3], r[0] * KM, np.radians(r[1]), np.radians(r[2])) for r in REFERENCES[:2]])))
    # members about both references in one call, a few outside the limits
    h, lat, lon, t = (np.concatenate(pair) for pair in zip(
        _perigees(ReferencePerigees(refs.epoch[:1], refs.altitude[:1], refs.latitude[:1], refs.longitude[:1]),
                  30, seed=11, scale=1.2),
        _perigees(ReferencePerigees(refs.epoch[1:], refs.altitude[1:], refs.latitude[1:], refs.longitude[1:]),
                  30, seed=12, scale=1.2)))
    tables = PerigeeTableAtmosphere(members, refs)
    rho, H = tables.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=t)
    for sel in (np.array([5]), np.array([59, 3, 31, 17]), slice(20, 45)):
        # with the tables the first call built (take shares them) and with tables of their own (a fresh cache)
        for atm in (tables.take(sel), PerigeeTableAtmosphere(members, refs).take(sel)):
            r, s = atm.density_and_scale_height(h[sel], latitude=lat[sel], longitude=lon[sel], epoch=t[sel])
            np.testing.assert_array_equal(r, rho[sel])
            np.testing.assert_array_equal(s, H[sel])
    # tables built in pieces: a subset's call first, then every member's
    pieces = PerigeeTableAtmosphere(members, refs)
    pieces.take(slice(20, 45)).density_and_scale_height(h[20:45], latitude=lat[20:45], longitude=lon[20:45],
                                                         epoch=t[20:45])
    r, s = pieces.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=t)
    np.testing.assert_array_equal(r, rho)
    np.testing.assert_array_equal(s, H)
    assert pieces.cache and set(pieces.cache) == set(tables.cache)


def test_compiled_contraction_is_the_numpy_reference_bit_for_bit():
    """The kernel's loop (its own source in CPython, and compiled) and the numpy reference: the same bits."""
    from gtoattitude.models import perigee_table, perigee_table_kernel

    members, _ = _atmospheres(50, seed=13)
    ref = _reference(*REFERENCES[1])
    tables = PerigeeTableAtmosphere(members, ref)
    rng = np.random.default_rng(14)
    offsets = (rng.uniform(-MAX_TAU, MAX_TAU, 50), rng.uniform(-1.0, 1.0, 50) * MAX_ALTITUDE_OFFSET,
               rng.uniform(-1.0, 1.0, 50) * MAX_POSITION_OFFSET, rng.uniform(-1.0, 1.0, 50) * MAX_POSITION_OFFSET)
    args = tables._stencils_and_tables(0, *offsets, tables.atmosphere.member_offsets)
    want = perigee_table.contract_reference(*args)
    assert np.isfinite(want).all()
    for path in ("plain", "compiled"):
        np.testing.assert_array_equal(perigee_table_kernel.contract(*args, path=path), want)
        np.testing.assert_array_equal(tables._about(0, *offsets, tables.atmosphere.member_offsets, path=path), want)


def test_nearest_reference_in_time():
    refs = ReferencePerigees(T0 + np.array([0, 10, 20], dtype="timedelta64[h]"), np.full(3, 200 * KM),
                             np.zeros(3), np.zeros(3))
    t = T0 + np.array([-30, 4, 5, 6, 14, 16, 99], dtype="timedelta64[h]")
    np.testing.assert_array_equal(refs.nearest(t), [0, 0, 0, 1, 1, 2, 2])  # a tie (5 h) takes the earlier


def test_bad_input_is_refused_in_one_line():
    members, _ = _atmospheres(3)
    ref = _reference(*REFERENCES[0])
    with pytest.raises(ValueError, match="^PerigeeTableAtmosphere needs an NRLMSISAtmosphere, got Exponential"):
        PerigeeTableAtmosphere(ExponentialAtmosphere(1e-10, 40e3, 200e3), ref)
    with pytest.raises(ValueError, match="^reference perigees: epochs must be strictly increasing$"):
        ReferencePerigees(np.array([T0, T0]), np.full(2, 2e5), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="^altitude must"):
        PerigeeTableAtmosphere(members, ref).density_and_scale_height(np.full(3, 50 * KM), latitude=0.0,
                                                                      longitude=0.0, epoch=T0)
