"""Earth horizon sensor: crossings against a brute-force ray cast, spherical closed form, Jacobians."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar

from gtoattitude.constants import FLATTENING_EARTH, R_EARTH
from gtoattitude.models import earth_sensor as es
from gtoattitude.models.earth import ecef_to_geodetic, pole_of_date

DEG = math.pi / 180.0
RAY_CAST_TOL = 1e-6  # rad: the brief's bound for the crossing phases against the ray cast
FD_STEP = 1e-6  # rad: central differences, truncation ~ step^2 * phi''' ~ 1e-12
FD_TOL = 1e-6  # rad/rad: rounding of phases (~1e-13) / step, with margin
SPHERE = SimpleNamespace(equatorial=R_EARTH, polar=R_EARTH)  # the kernel's surface with no flattening


def _geometries(n, rng):
    """n random geometries whose scan cone crosses the Earth: (z, s, r, pole, gamma), drawn as arrays."""
    pole = pole_of_date(np.datetime64("1981-06-20"))
    dist = rng.uniform(12e6, 42e6, n)
    r = rng.normal(size=(n, 3))
    r *= (dist / np.linalg.norm(r, axis=1))[:, None]
    nadir = -r / dist[:, None]
    rho = np.arcsin(R_EARTH / dist)
    gamma = rng.uniform(30, 150, n) * DEG
    # choose the nadir angle so the cone crosses the Earth: |eta - gamma| < rho
    eta = gamma + rng.uniform(-0.8, 0.8, n) * rho
    w = np.cross(nadir, rng.normal(size=(n, 3)))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    z = np.cos(eta)[:, None] * nadir + np.sin(eta)[:, None] * w
    s = rng.normal(size=(n, 3))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    return z, s, r, np.broadcast_to(pole, (n, 3)).copy(), gamma


def _beam(z, s, gamma, phi):
    e1 = s - (s @ z) * z
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(z, e1)
    return math.cos(gamma) * z + math.sin(gamma) * (math.cos(phi) * e1 + math.sin(phi) * e2)


def _hits(r, u, pole, a, b):
    """Ray r + t u (t > 0) meets the ellipsoid x_perp^2/a^2 + (x.p)^2/b^2 = 1 (quadratic in t)."""
    def form(x, y):
        return (x @ y - (x @ pole) * (y @ pole)) / a**2 + (x @ pole) * (y @ pole) / b**2
    A, B, C = form(u, u), form(r, u), form(r, r) - 1.0
    return B * B - A * C >= 0.0 and -B > 0.0


def _ray_cast(z, s, r, pole, gamma, a, b, n_grid=4096):
    """Brute force: hit/miss on a phase grid, then bisection of each transition to 1e-13 rad."""
    phis = np.arange(n_grid) * (2 * math.pi / n_grid)
    # the grid at once: beams (n, 3) and the ray-ellipsoid quadratic A t^2 + 2 B t + C per beam
    e1 = s - (s @ z) * z
    e1 /= np.linalg.norm(e1)
    u = (math.cos(gamma) * z + math.sin(gamma) * (np.cos(phis)[:, None] * e1
                                                  + np.sin(phis)[:, None] * np.cross(z, e1)))
    up, rp = u @ pole, r @ pole
    A = (np.sum(u * u, -1) - up**2) / a**2 + up**2 / b**2
    B = (u @ r - up * rp) / a**2 + up * rp / b**2
    C = (r @ r - rp**2) / a**2 + rp**2 / b**2 - 1.0
    hit = (B * B - A * C >= 0.0) & (-B > 0.0)
    crossings = {}
    for i in range(n_grid):
        j = (i + 1) % n_grid
        if hit[i] != hit[j]:
            lo, hi = phis[i], phis[i] + 2 * math.pi / n_grid
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if _hits(r, _beam(z, s, gamma, mid), pole, a, b) == hit[i]:
                    lo = mid
                else:
                    hi = mid
            crossings["in" if hit[j] else "out"] = math.fmod(0.5 * (lo + hi), 2 * math.pi)
    return crossings["in"], crossings["out"]


def _angle_diff(a, b):
    return np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))


@pytest.mark.parametrize("method", ["fast", "quartic"])
def test_crossings_match_brute_force_ray_cast_on_the_ellipsoid(method):
    rng = np.random.default_rng(5)
    z, s, r, pole, gamma = _geometries(12, rng)
    ell = es.HorizonEllipsoid(40e3)
    res = es._crossings(z, s, r, pole, gamma, ell, method)
    assert res.valid.all()
    for i in range(len(gamma)):
        phi_in, phi_out = _ray_cast(z[i], s[i], r[i], pole[i], gamma[i], ell.equatorial, ell.polar)
        assert abs(_angle_diff(res.phase_in[i], phi_in)) < RAY_CAST_TOL
        assert abs(_angle_diff(res.phase_out[i], phi_out)) < RAY_CAST_TOL


def test_inflated_ellipsoid_is_close_to_constant_geodetic_height():
    # independent surface: the line of sight touches geodetic height h (min over the ray of
    # ecef_to_geodetic's height, in a frame whose Z is the pole), bisected in phase
    rng = np.random.default_rng(8)
    z, s, r, pole, gamma = _geometries(3, rng)
    h = 40e3
    res = es.horizon_crossings(z, s, r, pole, gamma, ellipsoid=es.HorizonEllipsoid(h))
    for i in range(3):
        x = np.cross([0.0, 1.0, 0.0], pole[i])
        x /= np.linalg.norm(x)
        frame = np.stack([x, np.cross(pole[i], x), pole[i]])

        def min_height(phi):
            u = _beam(z[i], s[i], gamma[i], phi)
            t_closest = -(r[i] @ u)
            span = np.linalg.norm(r[i])
            out = minimize_scalar(lambda t: ecef_to_geodetic(frame @ (r[i] + t * u))[2],
                                  bounds=(max(t_closest - 0.3 * span, 0.0), t_closest + 0.3 * span),
                                  method="bounded", options={"xatol": 1e-3})
            return out.fun

        for phase in (res.phase_in[i], res.phase_out[i]):
            lo, hi = phase - 2e-4, phase + 2e-4
            sign_lo = min_height(lo) > h
            assert sign_lo != (min_height(hi) > h)
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                if (min_height(mid) > h) == sign_lo:
                    lo = mid
                else:
                    hi = mid
            # the module docstring's bound: the inflated ellipsoid lies < ~35 m inside the
            # constant-height surface, i.e. < 4e-6 rad of phase from >= 12 000 km
            assert abs(_angle_diff(phase, 0.5 * (lo + hi))) < 4e-6


def test_spherical_earth_closed_form_and_dihedral_is_nadir_phase():
    rng = np.random.default_rng(2)
    z, s, r, pole, gamma = _geometries(200, rng)
    res = es._crossings(z, s, r, pole, gamma, SPHERE)
    rho = np.arcsin(R_EARTH / np.linalg.norm(r, axis=-1))
    eta = es.nadir_angle(z, r)
    # closed form cos(rho) = cos(gamma) cos(eta) + sin(gamma) sin(eta) cos(w/2)
    assert_allclose(res.chord, es.spherical_chord_width(eta, gamma, rho), rtol=0, atol=1e-9)
    # by symmetry the mid-chord phase is the phase of the nadir about z
    nadir = -r / np.linalg.norm(r, axis=-1, keepdims=True)
    e1, e2, _ = es._scan_frame(z, s)
    nadir_phase = np.arctan2(np.sum(nadir * e2, -1), np.sum(nadir * e1, -1))
    assert np.abs(_angle_diff(res.dihedral, nadir_phase)).max() < 1e-9
    # two-fold ambiguity: one of the two inverted nadir angles is the true one
    lo, hi = es.nadir_from_chord(res.chord, gamma, rho)
    assert np.minimum(np.abs(lo - eta), np.abs(hi - eta)).max() < 1e-7


def test_flattening_matters_at_the_stated_level():
    # the WGS 84 flattening (21 km) is visible: the crossings move by up to ~ 21 km / distance
    rng = np.random.default_rng(3)
    z, s, r, pole, gamma = _geometries(100, rng)
    ell = es.HorizonEllipsoid(0.0)
    a = es._crossings(z, s, r, pole, gamma, ell)
    b = es._crossings(z, s, r, pole, gamma, SPHERE)
    shift = np.abs(_angle_diff(a.phase_in, b.phase_in))
    assert shift.max() > 1e-5
    assert R_EARTH * FLATTENING_EARTH > 21e3


def _perturbed(z, d):
    b1 = np.cross([0.0, 0.0, 1.0], z)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(z, b1)
    basis = np.stack([b1, b2], -1)
    v = basis @ d
    ang = np.linalg.norm(v)
    return (math.cos(ang) * z + (math.sin(ang) / ang) * v if ang > 0 else z), basis


def test_jacobians_against_central_differences():
    rng = np.random.default_rng(4)
    z, s, r, pole, gamma = _geometries(20, rng)
    res = es.horizon_crossings(z, s, r, pole, gamma)
    for i in range(20):
        _, basis = _perturbed(z[i], np.zeros(2))
        for j in range(2):
            d = np.zeros(2)
            d[j] = FD_STEP
            zp, _ = _perturbed(z[i], d)
            zm, _ = _perturbed(z[i], -d)
            p = es.horizon_crossings(zp, s[i], r[i], pole[i], gamma[i])
            m = es.horizon_crossings(zm, s[i], r[i], pole[i], gamma[i])
            fd_in = _angle_diff(p.phase_in, m.phase_in)[0] / (2 * FD_STEP)
            fd_out = _angle_diff(p.phase_out, m.phase_out)[0] / (2 * FD_STEP)
            assert abs(res.d_in_dz[i] @ basis[:, j] - fd_in) < FD_TOL
            assert abs(res.d_out_dz[i] @ basis[:, j] - fd_out) < FD_TOL
        p = es.horizon_crossings(z[i], s[i], r[i], pole[i], gamma[i] + FD_STEP)
        m = es.horizon_crossings(z[i], s[i], r[i], pole[i], gamma[i] - FD_STEP)
        assert abs(res.d_in_dgamma[i] - _angle_diff(p.phase_in, m.phase_in)[0] / (2 * FD_STEP)) < FD_TOL
        assert abs(res.d_out_dgamma[i] - _angle_diff(p.phase_out, m.phase_out)[0] / (2 * FD_STEP)) < FD_TOL


def test_vectorised_equals_single_calls_and_misses_are_invalid():
    rng = np.random.default_rng(6)
    z, s, r, pole, gamma = _geometries(7, rng)
    # spin axis along nadir with gamma > rho: the cone circles the Earth without touching it
    z_miss = -r[0] / np.linalg.norm(r[0])
    z = np.vstack([z, z_miss])
    s, r, pole, gamma = np.vstack([s, s[:1]]), np.vstack([r, r[:1]]), np.vstack([pole, pole[:1]]), np.append(gamma, 60 * DEG)
    res = es.horizon_crossings(z, s, r, pole, gamma)
    assert res.valid.tolist() == [True] * 7 + [False]
    assert res.chord[-1] == 0.0 and np.isfinite(res.d_in_dz).all()
    for i in range(8):
        one = es.horizon_crossings(z[i], s[i], r[i], pole[i], gamma[i])
        assert one.phase_in[0] == pytest.approx(res.phase_in[i], abs=1e-12)
        assert one.valid[0] == res.valid[i]


def test_simulated_errors_biases_and_flags():
    rng = np.random.default_rng(7)
    z, s, r, pole, gamma = _geometries(1, rng)
    m = 20000
    tile = [np.repeat(x, m, axis=0) for x in (z, s, r, pole)]
    cfg = es.EarthSensorConfig("es1", float(gamma[0]), noise_sigma=0.02 * DEG, mounting_bias=0.0,
                               trigger_bias=0.01 * DEG, azimuth_bias=0.03 * DEG)
    data = es.simulate_earth_sensor(*tile, np.zeros(m, bool), cfg, rng=np.random.default_rng(1))
    assert data.has_chord.all()
    err_w = data.chord - data.truth_chord
    err_mid = _angle_diff(data.dihedral, data.truth_dihedral)
    # sample means within 4 standard errors of -2 b_t and b_az; std of w is sqrt(2) sigma, of Phi sigma/sqrt(2)
    assert abs(err_w.mean() + 2 * cfg.trigger_bias) < 4 * math.sqrt(cfg.chord_variance / m)
    assert abs(err_mid.mean() - cfg.azimuth_bias) < 4 * math.sqrt(cfg.dihedral_variance / m)
    assert err_w.std() == pytest.approx(math.sqrt(cfg.chord_variance), rel=4 / math.sqrt(2 * m))
    assert err_mid.std() == pytest.approx(math.sqrt(cfg.dihedral_variance), rel=4 / math.sqrt(2 * m))
    # the Sun on the scan cone is flagged and suppresses the data
    e1 = np.cross(z[0], [0.3, 0.1, 0.9])
    e1 /= np.linalg.norm(e1)
    sun_on_cone = math.cos(gamma[0]) * z[0] + math.sin(gamma[0]) * e1
    cfg2 = es.EarthSensorConfig("es1", float(gamma[0]), noise_sigma=0.0, fov_half_width=1 * DEG)
    flagged = es.simulate_earth_sensor(z, sun_on_cone[None], r, pole, [False], cfg2, rng=np.random.default_rng(0),
                                       moon=s)
    assert flagged.sun_in_fov[0] and not flagged.has_chord[0]


def test_bad_input_messages():
    with pytest.raises(ValueError, match="mounting_angle must be in"):
        es.EarthSensorConfig("a", 0.0, noise_sigma=0.0)
    with pytest.raises(ValueError, match="name must be a non-empty string"):
        es.EarthSensorConfig("a,b", 1.0, noise_sigma=0.0)
    with pytest.raises(ValueError, match="r_sat must lie outside the horizon ellipsoid"):
        es.horizon_crossings([0, 0, 1], [1, 0, 0], [R_EARTH, 0, 0], [0, 0, 1], 1.0)
    with pytest.raises(ValueError, match="height must be in"):
        es.HorizonEllipsoid(-1.0)


def test_fast_kernel_equals_quartic_reference():
    rng = np.random.default_rng(9)
    z, s, r, pole, gamma = _geometries(500, rng)
    # add misses and grazing scans: random axes over the sphere
    z2 = rng.normal(size=(500, 3))
    z2 /= np.linalg.norm(z2, axis=-1, keepdims=True)
    z, s, r, pole, gamma = (np.concatenate([x, x]) for x in (z, s, r, pole, gamma))
    z[500:] = z2
    ell = es.HorizonEllipsoid(40e3)
    fast = es._crossings(z, s, r, pole, gamma, ell, "fast")
    ref = es._crossings(z, s, r, pole, gamma, ell, "quartic")
    assert (fast.valid == ref.valid).all() and ref.valid[500:].sum() > 50
    # the same roots polished by Newton: agreement to rounding of ~1e-12 rad
    assert np.abs(_angle_diff(fast.phase_in, ref.phase_in)).max() < 1e-10
    assert np.abs(_angle_diff(fast.phase_out, ref.phase_out)).max() < 1e-10
    assert_allclose(fast.d_in_dz, ref.d_in_dz, rtol=1e-7, atol=1e-9)


def _crossing_rows(z, s, r, pole, gamma, ell, jacobian=True):
    """`crossing_row` on every row (on the path the switch gives), shape (N, SLOTS)."""
    out = np.empty((z.shape[0], es.SLOTS))
    kernel = es.CROSSING_KERNEL.pick(1)
    for i in range(z.shape[0]):
        kernel(z[i], s, r, pole, i, float(gamma[i]), ell.equatorial, ell.polar, jacobian, out[i])
    return out


def test_crossing_row_equals_the_vectorised_reference(jit_path):
    # the filters' one-row kernel against its reference, the same method vectorised (_crossings "fast"), and the
    # quartic's validity; rows of misses and grazing scans (random axes) included
    rng = np.random.default_rng(10)
    z, s, r, pole, gamma = _geometries(300, rng)
    z2 = rng.normal(size=(300, 3))
    z2 /= np.linalg.norm(z2, axis=-1, keepdims=True)
    z, s, r, pole, gamma = (np.concatenate([x, x]) for x in (z, s, r, pole, gamma))
    z[300:] = z2
    ell = es.HorizonEllipsoid(40e3)
    ref = es._crossings(z, s, r, pole, gamma, ell, "fast")
    out = _crossing_rows(z, s, r, pole, gamma, ell)
    ok = out[:, es.Slot.CONVERGED] == 1.0
    assert ok[:300].all() and 50 < ok[300:].sum() < 300 and np.all(ref.valid[ok])
    assert np.all(out[~ok] == 0.0)
    # the same roots polished by Newton in the same order: agreement to rounding (~1e-15 rad)
    assert np.abs(_angle_diff(out[ok, es.Slot.PHASE_IN], ref.phase_in[ok])).max() < 1e-12
    assert np.abs(_angle_diff(out[ok, es.Slot.PHASE_OUT], ref.phase_out[ok])).max() < 1e-12
    assert_allclose(out[ok][:, es.D_IN_DZ], ref.d_in_dz[ok], rtol=1e-9, atol=1e-12)
    assert_allclose(out[ok][:, es.D_OUT_DZ], ref.d_out_dz[ok], rtol=1e-9, atol=1e-12)
    assert_allclose(out[ok, es.Slot.D_IN_DGAMMA], ref.d_in_dgamma[ok], rtol=1e-9, atol=1e-12)
    assert_allclose(out[ok, es.Slot.D_OUT_DGAMMA], ref.d_out_dgamma[ok], rtol=1e-9, atol=1e-12)
    # without the Jacobian: the same phases, derivative slots 0
    values = _crossing_rows(z, s, r, pole, gamma, ell, jacobian=False)
    np.testing.assert_array_equal(values[:, :es.Slot.D_IN_DZ_X], out[:, :es.Slot.D_IN_DZ_X])
    assert np.all(values[:, es.Slot.D_IN_DZ_X:] == 0.0)
    # a beam that misses the Earth (the axis at nadir, gamma 60 deg): not converged
    z_miss = -r[:1] / np.linalg.norm(r[0])
    miss = _crossing_rows(z_miss, s[:1], r[:1], pole[:1], [60 * DEG], ell)
    assert np.all(miss == 0.0)


def test_crossing_row_slots_are_distinct_and_complete():
    # consumers read the slots by name (Slot, D_IN_DZ, D_OUT_DZ): distinct, no gap, the axis derivatives contiguous
    assert sorted(slot.value for slot in es.Slot) == list(range(es.SLOTS)) and es.SLOTS == 11
    assert list(range(es.SLOTS))[es.D_IN_DZ] == [es.Slot.D_IN_DZ_X, es.Slot.D_IN_DZ_Y, es.Slot.D_IN_DZ_Z]
    assert list(range(es.SLOTS))[es.D_OUT_DZ] == [es.Slot.D_OUT_DZ_X, es.Slot.D_OUT_DZ_Y, es.Slot.D_OUT_DZ_Z]


def test_quantised_crossings():
    # random geometries: the true crossings and chords fall anywhere on the grid of q (for one
    # fixed chord w the two rounding errors are correlated: variance q^2 f (1 - f), f = frac(w/q),
    # whose mean over f is the q^2/6 = 2 q^2/12 of independent crossings)
    rng = np.random.default_rng(11)
    m = 20000
    z, s, r, pole, gamma = _geometries(m, rng)
    q = 0.1 * DEG
    cfg = es.EarthSensorConfig("es1", 1.0, noise_sigma=0.02 * DEG, quantization=q)
    res = es.horizon_crossings(z, s, r, pole, gamma)
    noise = np.random.default_rng(2).normal(0.0, cfg.noise_sigma, (2, m))
    p_in = q * np.round((res.phase_in + noise[0]) / q)
    p_out = q * np.round((res.phase_out + noise[1]) / q)
    chord = np.mod(p_out - p_in, 2 * math.pi)
    # both crossings on the grid of q: the chord is a multiple of q (to rounding)
    steps = chord / q
    assert np.abs(steps - np.round(steps)).max() < 1e-6
    # chord error variance 2 (sigma^2 + q^2/12): 4 standard errors of a variance, sqrt(2/m) relative
    err = chord - res.chord
    assert err.var() == pytest.approx(cfg.chord_variance, rel=4 * math.sqrt(2 / m))
    # and the simulation quantises the same way (one geometry: multiples of q)
    one = es.simulate_earth_sensor(z[:50], s[:50], r[:50], pole[:50], np.zeros(50, bool),
                                   es.EarthSensorConfig("es1", float(gamma[0]), noise_sigma=0.0, quantization=q),
                                   rng=np.random.default_rng(3))
    steps = one.chord[one.has_chord] / q
    assert np.abs(steps - np.round(steps)).max() < 1e-6
