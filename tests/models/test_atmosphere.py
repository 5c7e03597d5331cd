"""Tests of gtoattitude.models.atmosphere: exponential, Vallado table, NRLMSIS via pymsis."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from gtoattitude.models.atmosphere import (
    MSIS_SCALE_HEIGHT_STEP,
    ExponentialAtmosphere,
    NRLMSISAtmosphere,
    PiecewiseExponentialAtmosphere,
)

EPOCH = np.datetime64("2020-03-20T12:00:00")
KM = 1e3


# --------------------------------------------------------------------------- exponential
def test_exponential_matches_eq46_and_scale_height_is_the_log_derivative():
    # Table 3 of the paper, 200 km: rho_p = 2.4e-10 kg/m^3, H_p = 37.5 km.
    model = ExponentialAtmosphere(rho_ref=2.4e-10, scale_height=37.5 * KM, h_ref=200 * KM)
    h = np.array([150.0, 200.0, 237.5]) * KM
    rho, H = model.density_and_scale_height(h)
    # Eq. (46) by hand: rho_p exp(-(h - h_p)/H_p)
    assert_allclose(rho, 2.4e-10 * np.exp(-np.array([-50.0, 0.0, 37.5]) / 37.5), rtol=1e-14)
    assert_allclose(H, 37.5 * KM, rtol=0)
    # -rho / (d rho/dh) by central difference (independent of the closed form)
    step = 10.0  # m; exp is smooth, rounding ~1e-16 / (2e-4) -> 1e-12 relative
    rho_p, _ = model.density_and_scale_height(h + step)
    rho_m, _ = model.density_and_scale_height(h - step)
    assert_allclose(-2 * step / np.log(rho_p / rho_m), H, rtol=1e-8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rho_ref": -1e-10, "scale_height": 3e4, "h_ref": 2e5}, r"rho_ref must be in \(0, inf\) kg/m\^3, got -1e-10"),
        ({"rho_ref": 1e-10, "scale_height": 0.0, "h_ref": 2e5}, r"scale_height must be in \(0, inf\)"),
        ({"rho_ref": float("nan"), "scale_height": 3e4, "h_ref": 2e5}, r"rho_ref must be finite"),
    ],
)
def test_exponential_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ExponentialAtmosphere(**kwargs)


def test_exponential_refuses_nan_altitude():
    model = ExponentialAtmosphere(rho_ref=2.4e-10, scale_height=37.5 * KM, h_ref=200 * KM)
    with pytest.raises(ValueError, match=r"altitude must be finite .* 1 of 2 are not \(first: index 1"):
        model.density_and_scale_height([2e5, np.nan])


# --------------------------------------------------------------------------- Vallado table
def test_vallado_reproduces_its_table_rows():
    # Published: Vallado (2013) Table 8-4 rows 150, 180, 200, 400, 1000 km; printed to 4 digits.
    model = PiecewiseExponentialAtmosphere.vallado()
    h = np.array([150.0, 180.0, 200.0, 400.0, 1000.0]) * KM
    rho, H = model.density_and_scale_height(h)
    assert_allclose(rho, [2.070e-9, 5.464e-10, 2.789e-10, 3.725e-12, 3.019e-15], rtol=1e-12)
    assert_allclose(H, np.array([22.523, 29.740, 37.105, 58.515, 268.00]) * KM, rtol=1e-12)


def test_vallado_inside_a_band_and_above_the_table():
    model = PiecewiseExponentialAtmosphere.vallado()
    rho, H = model.density_and_scale_height(np.array([160.0, 1200.0]) * KM)
    # Independent: the 150 km band formula by hand; above 1000 km the last band continues.
    assert_allclose(rho, [2.070e-9 * np.exp(-10 / 22.523), 3.019e-15 * np.exp(-200 / 268.0)], rtol=1e-12)
    assert_allclose(H, [22.523 * KM, 268.0 * KM], rtol=1e-12)


def test_vallado_density_is_nearly_continuous():
    model = PiecewiseExponentialAtmosphere.vallado()
    bases = np.asarray(model.base_altitude)[1:]
    below, _ = model.density_and_scale_height(bases - 1e-6)
    above, _ = model.density_and_scale_height(bases)
    jumps = np.abs(below / above - 1.0)
    # Measured: 0.136 % at 25 km, <= 0.01 % elsewhere (the table's 4 printed digits).
    assert jumps.max() < 1.5e-3
    assert np.delete(jumps, 0).max() < 1.1e-4


def test_vallado_against_paper_table3_values():
    # Paper Table 3 (SMAD-based): 200 km -> 2.4e-10 kg/m^3, 37.5 km; 150 km -> 17.3e-10, 25.5 km.
    # Not the same source: the gap (+16 %/+20 % in rho, -1 %/-12 % in H) is documented in the
    # module docstring; this test pins it so a wrong table would show.
    rho, H = PiecewiseExponentialAtmosphere.vallado().density_and_scale_height(np.array([200.0, 150.0]) * KM)
    assert_allclose(rho / np.array([2.4e-10, 17.3e-10]), [1.162, 1.197], rtol=2e-3)
    assert_allclose(H / (np.array([37.5, 25.5]) * KM), [0.989, 0.883], rtol=2e-3)


@given(st.floats(0.0, 2000e3), st.floats(1.0, 1e4))
@settings(max_examples=200, deadline=None)
def test_vallado_density_decreases_with_altitude(h, dh):
    rho, H = PiecewiseExponentialAtmosphere.vallado().density_and_scale_height(np.array([h, h + dh]))
    assert rho[1] < rho[0] * (1 + 1.5e-3)  # a band jump may add at most 0.14 % (test above)
    assert (H > 0).all() and np.isfinite(rho).all()


def test_piecewise_validation():
    with pytest.raises(ValueError, match=r"base_altitude must be strictly increasing; index 1 has 0.0 m after 10.0 m"):
        PiecewiseExponentialAtmosphere((10.0, 0.0), (1.0, 0.5), (7e3, 7e3))
    with pytest.raises(ValueError, match=r"one equal, non-zero length, got shapes \(2,\), \(1,\), \(2,\)"):
        PiecewiseExponentialAtmosphere((0.0, 10.0), (1.0,), (7e3, 7e3))
    with pytest.raises(ValueError, match=r"density must be in \(0, inf\) kg/m\^3 for every member; 1 of 2"):
        PiecewiseExponentialAtmosphere((0.0, 10.0), (1.0, -0.5), (7e3, 7e3))
    with pytest.raises(ValueError, match=r"altitude must be in \[0, inf\) m \(the table's lowest"):
        PiecewiseExponentialAtmosphere.vallado().density_and_scale_height(-5.0)


# --------------------------------------------------------------------------- NRLMSIS
def _pymsis_density(t, lon_deg, lat_deg, alt_km, f107, f107a, ap):
    """Reference: pymsis called directly (the test's independent computation)."""
    import pymsis

    n = np.size(alt_km)
    out = pymsis.calculate(
        np.full(n, t),
        np.full(n, lon_deg),
        np.full(n, lat_deg),
        np.atleast_1d(alt_km),
        np.full(n, f107),
        np.full(n, f107a),
        np.full((n, 7), ap),
        version=2.1,
    )
    return out[:, pymsis.Variable.MASS_DENSITY]


def test_msis_density_equals_direct_pymsis_call():
    model = NRLMSISAtmosphere(180.0, 160.0, 12.0)
    rho, H = model.density_and_scale_height(
        np.array([150.0, 200.0, 400.0]) * KM, latitude=np.radians(-30.0), longitude=np.radians(45.0), epoch=EPOCH
    )
    expected = _pymsis_density(EPOCH, 45.0, -30.0, [150.0, 200.0, 400.0], 180.0, 160.0, 12.0)
    assert_allclose(rho, expected, rtol=1e-6)  # same float32 computation; only the km/deg edge differs
    assert rho.shape == H.shape == (3,)


def test_msis_density_magnitude_is_plausible():
    # Published order of magnitude: Vallado's table (mean conditions) gives 2.8e-10 at 200 km;
    # MSIS at moderate activity must be within a factor 2 of it.
    rho = NRLMSISAtmosphere(150.0, 150.0, 15.0).density(200 * KM, latitude=0.0, longitude=0.0, epoch=EPOCH)
    assert 1.4e-10 < rho < 5.6e-10


@pytest.mark.parametrize(
    ("h_km", "rtol"),
    [
        # measured |H / extrapolated - 1| for F10.7 = 70..300: <= 1e-3 below 150 km (MSIS
        # spline region, where the extrapolation itself is uncertain), <= 1e-4 from 150 km
        (100.0, 1.5e-3),
        (130.0, 1.0e-3),
        (150.0, 3.0e-4),
        (200.0, 3.0e-4),
        (400.0, 3.0e-4),
        (800.0, 3.0e-4),
    ],
)
@pytest.mark.parametrize("f107", [70.0, 300.0])
def test_msis_scale_height_converges_with_step(h_km, rtol, f107):
    """H at the 1 km half-step vs a Richardson extrapolation from 2 and 4 km steps.

    Independent computation: the truncation error of the central difference is c delta^2,
    so H(0) ~ (4 H(2 km) - H(4 km)) / 3.  The noise of float32 MSIS, ~3e-6 H / (2 delta)
    relative, is <= 4e-5 at the 2 km step for H <= 100 km.
    """
    model = NRLMSISAtmosphere(f107, f107, 15.0)
    kw = {"latitude": 0.0, "longitude": 0.0, "epoch": EPOCH}

    def fd(delta_km):
        lo = model.density((h_km - delta_km) * KM, **kw)
        hi = model.density((h_km + delta_km) * KM, **kw)
        return -2 * delta_km * KM / np.log(hi / lo)

    extrapolated = (4 * fd(2.0) - fd(4.0)) / 3
    _, H = model.density_and_scale_height(h_km * KM, **kw)
    assert MSIS_SCALE_HEIGHT_STEP == 1e3
    assert_allclose(H, extrapolated, rtol=rtol)


def test_msis_time_series_step_rule_and_broadcasting(tmp_path):
    csv_path = tmp_path / "sw.csv"
    csv_path.write_text(
        "# test table: date, previous-day F10.7, 81-day mean, daily Ap\n"
        "date,f107,f107a,ap,comment\n"
        "1981-12-01,200.0,210.0,10,quiet\n"
        "1981-12-02,250.0,211.0,50,storm\n"
    )
    table = NRLMSISAtmosphere.from_csv(csv_path)
    epochs = np.array(["1981-12-01T23:59", "1981-12-02T00:00", "1981-12-02T23:00"], dtype="datetime64[us]")
    h = np.full((2, 1), 200 * KM)  # broadcasts with epochs (3,) to (2, 3)
    rho = table.density(h, latitude=0.2, longitude=-1.0, epoch=epochs)
    assert rho.shape == (2, 3)
    lat_deg, lon_deg = np.degrees(0.2), np.degrees(-1.0) % 360.0
    for j, (f107, f107a, ap) in enumerate([(200.0, 210.0, 10.0), (250.0, 211.0, 50.0), (250.0, 211.0, 50.0)]):
        expected = _pymsis_density(epochs[j], lon_deg, lat_deg, 200.0, f107, f107a, ap)
        assert_allclose(rho[:, j], expected[0], rtol=1e-6)
    with pytest.raises(ValueError, match=r"epoch must lie in the space-weather table's span \[1981-12-01T00:00:00"):
        table.density(200 * KM, latitude=0.0, longitude=0.0, epoch=np.datetime64("1981-12-03T00:00"))


def test_msis_fly_through_equals_single_calls():
    model = NRLMSISAtmosphere(120.0, 130.0, 8.0)
    rng = np.random.default_rng(7)
    h = rng.uniform(150e3, 600e3, 5)
    lat = rng.uniform(-1.2, 1.2, 5)
    lon = rng.uniform(-3, 3, 5)
    t = EPOCH + np.arange(5) * np.timedelta64(3, "h")
    rho, H = model.density_and_scale_height(h, latitude=lat, longitude=lon, epoch=t)
    for i in range(5):
        rho_i, H_i = model.density_and_scale_height(h[i], latitude=lat[i], longitude=lon[i], epoch=t[i])
        assert rho_i.shape == ()
        assert_allclose([rho[i], H[i]], [rho_i, H_i], rtol=1e-12)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((50.0, 150.0, 15.0), {}, r"f107 must be in \[60, 400\] sfu, got 50.0"),
        ((150.0, 450.0, 15.0), {}, r"f107a must be in \[60, 400\] sfu, got 450.0"),
        ((150.0, 150.0, -1.0), {}, r"ap must be in \[0, 400\], got -1.0"),
        ((150.0, 150.0, np.nan), {}, r"ap must be finite"),
        ((150.0, 150.0, 15.0), {"version": 1.0}, r"version must be one of 2.1, 2.0, 0, got 1.0"),
        (([150.0, 151.0], 150.0, 15.0), {}, r"must be scalars when epochs is None"),
        (
            ([150.0, 151.0], [150.0, 150.0], [4.0, 5.0]),
            {"epochs": np.array(["2020-01-02", "2020-01-01"], dtype="datetime64[D]")},
            r"epochs must be strictly increasing; row 1",
        ),
    ],
)
def test_msis_bad_parameters(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        NRLMSISAtmosphere(*args, **kwargs)


@pytest.mark.parametrize(
    ("altitude", "kwargs", "match"),
    [
        (80e3, {}, r"altitude must be in \[90000, 1e\+06\] m, got 80000.0"),
        (2e6, {}, r"altitude must be in \[90000, 1e\+06\] m"),
        (2e5, {"latitude": 2.0}, r"latitude must be in \[-1.5708, 1.5708\] rad, got 2.0"),
        (2e5, {"epoch": np.datetime64("NaT")}, r"epoch must not contain NaT"),
        (2e5, {"epoch": "not a date"}, r"epoch must be numpy.datetime64 UTC"),
        (2e5, {"epoch": None}, r"needs latitude, longitude and epoch"),
    ],
)
def test_msis_bad_points(altitude, kwargs, match):
    model = NRLMSISAtmosphere(150.0, 150.0, 15.0)
    point = {"latitude": 0.0, "longitude": 0.0, "epoch": EPOCH} | kwargs
    with pytest.raises(ValueError, match=match):
        model.density_and_scale_height(altitude, **point)


def test_msis_csv_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("date,f107,ap\n2020-01-01,150,4\n")
    with pytest.raises(ValueError, match=r"lacks column\(s\) f107a"):
        NRLMSISAtmosphere.from_csv(bad)
    bad.write_text("date,f107,f107a,ap\n2020-01-01,high,150,4\n")
    with pytest.raises(ValueError, match=r"f107, f107a and ap must be numbers"):
        NRLMSISAtmosphere.from_csv(bad)


def test_paper_statements_after_eq47_and_table3_beta():
    """Paper after Eq. (47): for the MARECS-A GTO (a = 2.44e4 km, e = 0.73, H_p = 33 km,
    beta ~ 540) the density is below 1 % of rho_p at E = +-7.5 deg, i.e. +-3.6 min from
    perigee.  Table 3: beta = a e / H_p = 474 to 692 for H_p = 37.5 to 25.5 km."""
    a, e, H_p = 2.44e7, 0.73, 33e3
    beta = a * e / H_p
    assert_allclose(beta, 540, rtol=2e-3)  # printed "~540"
    model = ExponentialAtmosphere(rho_ref=1.0, scale_height=H_p, h_ref=200 * KM)
    E = np.radians(7.5)
    rho, _ = model.density_and_scale_height(200 * KM + a * e * (1 - np.cos(E)))  # r - r_p = a e (1 - cos E)
    assert 0.0095 < rho < 0.01  # measured 0.0099: "below 1 %" holds, just
    from gtoattitude.constants import MU_EARTH

    t = (E - e * np.sin(E)) / np.sqrt(MU_EARTH / a**3)  # Kepler's equation
    assert_allclose(t / 60, 3.6, atol=0.05)
    # Table 3: 24363 km x 0.73 / 37.5 km = 474.27 (printed 474); / 25.5 km = 697.45, printed 692
    # (erratum docs/errata.md)
    assert_allclose(24363e3 * 0.73 / np.array([37.5e3, 25.5e3]), [474.27, 697.45], atol=0.005)


# --------------------------------------------------------------------------- per-member indices
def test_msis_member_k_gets_indices_k_and_broadcasts_against_points():
    """Member offsets = per-member constants: equal to one single-index model per member."""
    base = NRLMSISAtmosphere(150.0, 150.0, 15.0, member_indices="direct")  # the index table: test_index_grid.py
    # F10.7 70/150/250, F10.7a 120/150/180, Ap 4/15/80: integer offsets, exact in float64
    f107, f107a, ap = np.array([70.0, 150.0, 250.0]), np.array([120.0, 150.0, 180.0]), np.array([4.0, 15.0, 80.0])
    members = base.with_member_indices(f107=f107 - 150.0, f107a=f107a - 150.0, ap=ap - 15.0)
    assert members.n_members == 3 and base.n_members is None
    h = np.array([[200.0], [400.0]]) * KM  # (2, 1) points x 3 members -> (2, 3)
    rho, H = members.density_and_scale_height(h, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    assert rho.shape == H.shape == (2, 3)
    for k in range(3):
        single = NRLMSISAtmosphere(f107[k], f107a[k], ap[k])
        r, s = single.density_and_scale_height(h[:, 0], latitude=0.3, longitude=-1.0, epoch=EPOCH)
        np.testing.assert_array_equal(rho[:, k], r)  # same pymsis inputs: bit for bit
        np.testing.assert_array_equal(H[:, k], s)
    # points (3,) are member by member; take() keeps the selected members' indices
    rho_1 = members.density(np.array([200.0, 300.0, 400.0]) * KM, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    picked = members.take(np.array([2, 0]))
    rho_2 = picked.density(np.array([400.0, 200.0]) * KM, latitude=0.3, longitude=-1.0, epoch=EPOCH)
    np.testing.assert_array_equal(rho_2, rho_1[[2, 0]])
    # more F10.7 -> denser thermosphere (monotone in solar activity at 400 km)
    assert rho[1, 0] < rho[1, 1] < rho[1, 2]


def test_msis_zero_member_offsets_reproduce_the_shared_indices():
    base = NRLMSISAtmosphere(120.0, 130.0, 9.0)
    members = base.with_member_indices(f107=np.zeros(4))
    h = np.array([180.0, 250.0, 320.0, 700.0]) * KM
    np.testing.assert_array_equal(members.density_and_scale_height(h, latitude=0.1, longitude=2.0, epoch=EPOCH),
                                  base.density_and_scale_height(h, latitude=0.1, longitude=2.0, epoch=EPOCH))


def test_msis_member_offsets_on_a_time_series(tmp_path):
    csv_path = tmp_path / "sw.csv"
    csv_path.write_text("date,f107,f107a,ap\n2020-03-19,100,110,5\n2020-03-20,200,120,30\n")
    table = NRLMSISAtmosphere.from_csv(csv_path)
    members = table.with_member_indices(f107=np.array([-20.0, 50.0]))
    t = np.array(["2020-03-19T06:00", "2020-03-20T18:00"], dtype="datetime64[s]")
    rho = members.density(np.full((2, 1), 250 * KM), latitude=0.0, longitude=0.0, epoch=t[:, None])
    # the row of each epoch plus the member's offset (independent constant models)
    for i, (f, fa, a) in enumerate([(100.0, 110.0, 5.0), (200.0, 120.0, 30.0)]):
        for k, d in enumerate((-20.0, 50.0)):
            one = NRLMSISAtmosphere(f + d, fa, a).density(250 * KM, latitude=0.0, longitude=0.0, epoch=t[i])
            assert rho[i, k] == one
    # 200 + 250 leaves [60, 400] on the second row although 100 + 250 would not
    with pytest.raises(ValueError, match=r"f107 plus its member offset must lie in \[60, 400\] sfu at every row of "
                                         r"the table; 1 of 2 members do not \(first: member 1, f107 = 450 sfu\)"):
        table.with_member_indices(f107=np.array([0.0, 250.0]))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"f107": np.array([0.0, -95.0, -100.0])}, r"f107 plus its member offset must lie in \[60, 400\] sfu; 2 of 3 "
                                                     r"members do not \(first: member 1, f107 = 55 sfu\)"),
        ({"ap": np.array([-20.0])}, r"ap plus its member offset must lie in \[0, 400\]; 1 of 1 members do not "
                                    r"\(first: member 0, ap = -5\)"),
        ({"f107a": np.array([300.0])}, r"f107a plus .* \(first: member 0, f107a = 450 sfu\)"),
        ({"f107": 1.0}, r"with_member_indices needs f107, f107a or ap of shape \(N,\)"),
        ({"f107": np.zeros(2), "ap": np.zeros(3)}, r"must have one member count, got shapes \(2,\), \(\), \(3,\)"),
        ({"f107": np.array([np.nan])}, r"f107"),
    ],
)
def test_msis_member_offsets_are_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NRLMSISAtmosphere(150.0, 150.0, 15.0).with_member_indices(**kwargs)


def test_msis_member_points_that_do_not_broadcast_are_refused():
    members = NRLMSISAtmosphere(150.0, 150.0, 15.0).with_member_indices(f107=np.zeros(3))
    with pytest.raises(ValueError, match=r"per-member indices \(N = 3, broadcast as shape \(3,\)\) do not broadcast"):
        members.density(np.full(2, 200 * KM), latitude=0.0, longitude=0.0, epoch=EPOCH)
    with pytest.raises(ValueError, match="take needs per-member indices"):
        NRLMSISAtmosphere(150.0, 150.0, 15.0).take([0])


@pytest.mark.parametrize("storm", [False, True])
def test_msis_direct_calls_in_pieces_equal_one_call(monkeypatch, storm):
    """The direct path calls pymsis at most MSIS_POINTS_PER_CALL points at a time: bit for bit one call."""
    from gtoattitude.models import atmosphere
    from gtoattitude.models.space_weather import read_celestrak

    window = read_celestrak().between("1981-12-20", "1981-12-22") if storm else None
    base = (NRLMSISAtmosphere.from_space_weather(window) if storm
            else NRLMSISAtmosphere(150.0, 150.0, 15.0, member_indices="direct"))
    members = base.with_member_indices(f107=np.array([-20.0, 0.0, 30.0, 45.0]), ap=np.array([0.0, 3.0, 5.0, 1.0]))
    h = np.array([[180.0], [250.0], [320.0]]) * KM  # (3, 1) points x 4 members: 12 points
    t = np.datetime64("1981-12-20T05:00") if storm else EPOCH
    one = members.density_and_scale_height(h, latitude=0.3, longitude=-1.0, epoch=t)
    one_rho = members.density(h, latitude=0.3, longitude=-1.0, epoch=t)
    monkeypatch.setattr(atmosphere, "MSIS_POINTS_PER_CALL", 5)  # pieces 5, 5, 2 cutting through the points
    pieces = members.density_and_scale_height(h, latitude=0.3, longitude=-1.0, epoch=t)
    np.testing.assert_array_equal(pieces, one)
    np.testing.assert_array_equal(members.density(h, latitude=0.3, longitude=-1.0, epoch=t), one_rho)
    assert one[0].shape == (3, 4) and np.unique(one[0]).size == 12
