"""Closed-form Taylor coefficients of the Laplace machinery against independent numerics."""

import numpy as np
import pytest

from gtoattitude import _jit
from gtoattitude.propagator.kick import laplace

E_TABLE3 = 0.73  # Table 3
C = (0.0047, 0.039, 1.095, -3.236)  # m^3, MARECS-A-like magnitudes (Table 1 box, C3 of the bottom face)


class _OnPath:
    """laplace's one-member functions as ``_jit.standalone`` runs them on one path."""

    def __init__(self, path):
        self.path = path

    def __getattr__(self, name):
        return _jit.standalone(getattr(laplace, name), self.path)


@pytest.fixture
def lp(jit_path):
    """laplace's one-member functions compiled alone, then as plain Python (``jit_path``)."""
    return _OnPath(jit_path)


def _integrands(s, z_xi, z_eta, e):
    """B R1 and B/q of the module docstring at complex s (direct evaluation of Eqs. 49-51)."""
    s_e = np.sqrt(1 - e * e)
    c = 1 - s * s / 2
    sin_e = s * np.sqrt(1 - s * s / 4 + 0j)
    p = 1 - (e * c) ** 2
    g = z_eta * s_e * c - z_xi * sin_e
    f = np.sqrt(p - g * g)
    B = C[0] * p / f + C[1] * np.sqrt(p) + C[2] * f + C[3] * g
    q = 1 - e * c
    return B * s_e * c / (np.sqrt(1 - s * s / 4 + 0j) * q), B / q


@pytest.mark.parametrize("lam_deg, mu_deg", [(120.0, 0.0), (40.0, 70.0), (95.0, 200.0), (20.0, 330.0)])
def test_taylor_coefficients_match_cauchy_fft(lam_deg, mu_deg, lp):
    # independent computation: Taylor coefficients from a Cauchy integral (FFT on a circle of radius 0.05)
    lam, mu = np.radians(lam_deg), np.radians(mu_deg)
    z_xi, z_eta = np.sin(lam) * np.cos(mu), np.cos(lam)
    r, m = 0.05, 64
    s = r * np.exp(2j * np.pi * np.arange(m) / m)
    f1, f2 = _integrands(s, z_xi, z_eta, E_TABLE3)
    a = (np.fft.fft(f1) / m / r ** np.arange(m)).real
    q = (np.fft.fft(f2) / m / r ** np.arange(m)).real
    A0, A2, A4, Q1, Q3 = lp._series_even(C, z_xi, z_eta, np.sin(lam), E_TABLE3)
    A1, A3, Q0, Q2 = lp._series_odd(C, z_xi, z_eta, np.sin(lam), E_TABLE3)
    scale = np.abs(a[:5]).max()
    # 1e-9 relative: FFT aliasing of order (r / radius of convergence)^64 plus rounding / r^4
    np.testing.assert_allclose([A0, A1, A2, A3, A4], a[:5], rtol=0, atol=1e-9 * scale / r**4)
    np.testing.assert_allclose([Q0, Q1, Q2, Q3], q[:4], rtol=0, atol=1e-9 * scale / r**4)


def test_incomplete_moments_match_quad(lp):
    from scipy.integrate import quad

    beta, x = 474.0, 0.03
    moments = lp.incomplete_moments(x, beta)  # M_0 .. M_4
    for k, value in enumerate(moments):
        ref = quad(lambda s: s**k * np.exp(-beta * s * s / 2), x, 2.0, epsabs=0, epsrel=1e-12)[0]
        np.testing.assert_allclose(value, ref, rtol=1e-9)  # quad tolerance


def test_face_switch_point_zeroes_g(lp):
    lam, mu = np.radians(88.0), np.radians(30.0)
    z_xi, z_eta = np.sin(lam) * np.cos(mu), np.cos(lam)
    E = lp.face_switch_point(z_xi, z_eta, E_TABLE3)
    g = z_eta * np.sqrt(1 - E_TABLE3**2) * np.cos(E) - z_xi * np.sin(E)
    assert abs(g) < 1e-15  # rounding
    assert abs(E) < np.pi / 2


def test_near_axial_flags_the_velocity_direction_only(lp):
    # geometry (Eq. 44): v at perigee is along eta_p, at E = +-pi/2 along -+xi_p (far outside the pass)
    beta = 474.0
    assert lp.near_axial(0.0, 1.0, 0.0, E_TABLE3, beta)  # z = eta_p: v meets z at perigee
    assert lp.near_axial(0.0, -1.0, 0.0, E_TABLE3, beta)  # z = -eta_p: same line
    assert not lp.near_axial(0.6, 0.0, 0.8, E_TABLE3, beta)  # z . eta_p = 0: E0 = +-pi/2
    assert not lp.near_axial(1.0, 0.0, 0.0, E_TABLE3, beta)  # z = xi_p: E0 = -pi/2
    assert not lp.near_axial(0.0, 0.0, 1.0, E_TABLE3, beta)  # z = zeta_p: v never near z
    # 3 Gaussian widths: lam_p = 5 deg in the orbit plane (mu_p = 0) is within, 30 deg is not
    for lam_deg, inside in ((5.0, True), (30.0, False)):
        lam = np.radians(lam_deg)
        assert lp.near_axial(np.sin(lam), np.cos(lam), 0.0, E_TABLE3, beta) == inside


def test_gauss_kronrod_rule_exactness():
    # independent check: the 21-node Kronrod rule is exact to degree 31 (3n + 1 for n = 10), its
    # nested Gauss part to degree 19, both on [-1, 1] (int x^k = 2 / (k + 1) for even k, 0 for odd)
    x, kronrod_w, gauss_w = laplace._kronrod_rule()
    for k in range(34):
        exact = 2.0 / (k + 1) if k % 2 == 0 else 0.0
        if k <= 31:
            assert abs(kronrod_w @ x**k - exact) < 1e-14  # rounding
        if k <= 19:
            assert abs(gauss_w @ x**k - exact) < 1e-14  # rounding
    # degree 32 is not integrated exactly (the rule is the Kronrod one, not a higher Gauss rule)
    assert abs(kronrod_w @ x**32 - 2.0 / 33) > 1e-13
    assert np.count_nonzero(gauss_w) == laplace.GAUSS_NODES


def test_split_rule_segment_matches_quad(lp):
    # independent computation: scipy quad of the integrand over a segment away from kinks
    from scipy.integrate import quad

    lam, mu = np.radians(40.0), np.radians(70.0)
    z_xi, z_eta, z_zeta = np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)
    s_e, beta = np.sqrt(1 - E_TABLE3**2), 474.0
    a, b = -0.05, 0.1
    rule = lp._segment_rule(np.tan(a / 2), np.tan(b / 2), z_xi, z_eta, z_zeta, E_TABLE3, s_e, beta, C, C,
                                 np.empty((7, 21)))  # u = tan(E/2)
    for k in range(3):
        ref = quad(lambda E: laplace.integrand(np.cos(E), np.sin(E), z_xi, z_eta, z_zeta, E_TABLE3, s_e, C, C,
                                               np.exp(-beta * (1 - np.cos(E))))[k],
                   a, b, epsabs=0, epsrel=1e-13)[0]
        np.testing.assert_allclose(rule[k], ref, rtol=1e-10)  # 21 mapped Kronrod nodes on a smooth segment
        # the estimate |Kronrod - Gauss| of split_rule over-estimates the Kronrod error
        assert abs(rule[k] - ref) <= abs(rule[k] - rule[3 + k]) < 1e-3 * abs(ref)


def test_chord_angle_matches_arcsin_on_both_branches(lp):
    # independent computation: numpy's arcsin; the series branch (chord < 0.02) is exact to rounding
    chord = np.concatenate([np.geomspace(1e-12, 2 * laplace.ASIN_SERIES_MAX, 2000, endpoint=False),
                            np.linspace(2 * laplace.ASIN_SERIES_MAX, 2.0, 500)])
    ref = 2.0 * np.arcsin(0.5 * chord)
    got = np.array([lp.chord_angle(c) for c in chord])
    np.testing.assert_allclose(got, ref, rtol=4e-16, atol=0)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # components that vanish by symmetry
def test_split_rule_in_u_matches_quad_at_small_and_large_beta(lp):
    # independent computation: scipy quad over E of the integrand, split at the same points; the
    # rule integrates over u = tan(E/2) (window capped at WINDOW_MAX for beta < 25)
    from scipy.integrate import quad

    work = np.empty((7, 21))
    for beta in (22.5, 30.0, 474.0, 3000.0):
        for lam_deg, mu_deg in ((3.0, 10.0), (178.0, 90.0), (60.0, 200.0)):
            lam, mu = np.radians(lam_deg), np.radians(mu_deg)
            z = (np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu))
            W = lp.split_rule(*z, E_TABLE3, beta, C, C, work)
            s_e = np.sqrt(1 - E_TABLE3**2)
            E1 = np.arccos(max(1 - 60.0 / beta, -1.0))  # a wider window than the rule's
            points = [p for p in (lp.face_switch_point(z[0], z[1], E_TABLE3),
                                  lp.closest_approach(z[0], z[1], E_TABLE3), 0.0) if -E1 < p < E1]
            scale = np.linalg.norm(W[:3])
            for k in range(3):
                ref = quad(lambda E: laplace.integrand(np.cos(E), np.sin(E), *z, E_TABLE3, s_e, C, C,
                                                       np.exp(-beta * (1 - np.cos(E))))[k],
                           -E1, E1, points=points, epsabs=1e-14 * scale, epsrel=1e-11, limit=200)[0]
                assert abs(W[k] - ref) <= max(W[3], 1e-12 * scale), (beta, lam_deg, mu_deg, k)


def test_branch_point_weight_bounds_the_gaussian_weight(lp):
    # the vectorisable stand-in for exp(-r2/2) of the branch-point estimate term must never fall below it
    # (independent computation: numpy's exp), stay within 1.5x of it at 3 widths, and vanish where there is
    # no branch point near perigee (r2 = inf or NaN)
    r2 = np.concatenate([[0.0], np.geomspace(1e-6, 1e4, 4000)])
    weight = np.array([lp.branch_point_weight(x) for x in r2])
    assert np.all(weight >= np.exp(-0.5 * r2) * (1 - 4e-16)) and weight[0] == 1.0  # (2 ulp: both round near 1)
    assert lp.branch_point_weight(9.0) < 1.5 * np.exp(-4.5)
    assert lp.branch_point_weight(np.inf) == 0.0 and lp.branch_point_weight(np.nan) == 0.0


def test_scratch_rows_are_distinct_complete_and_grouped():
    # kick_kernel indexes groups by offset (A00 + 3 r + c, CU0 + k, DH0 + k, ...) and copies the rows up to
    # BOUND into the face-switch block: the layout those rely on
    rows = laplace.Row
    assert sorted(r.value for r in rows) == list(range(laplace.ROWS))  # distinct, no gap
    for r in range(3):
        for c in range(3):
            assert rows[f"A{r}{c}"] == rows.A00 + 3 * r + c
    for k in range(4):
        assert rows[f"CU{k}"] == rows.CU0 + k and rows[f"CL{k}"] == rows.CL0 + k
    for k in range(3):
        assert rows[f"Z{k}"] == rows.Z0 + k and rows[f"DH{k}"] == rows.DH0 + k and rows[f"N{k}"] == rows.N0 + k
    for k in range(5):
        assert rows[f"M{k}"] == rows.M0 + k
    assert [rows.E, rows.BETA, rows.SCALE, rows.H] == list(range(rows.E, rows.H + 1))
    # inputs and the series results precede the switch and result rows (copied with a member: range(BOUND + 1))
    assert max(rows.Z2, rows.A22, rows.H, rows.CL3, rows.ZZ, rows.K1, rows.K2) < rows.BOUND < min(rows.X, rows.DH0)
