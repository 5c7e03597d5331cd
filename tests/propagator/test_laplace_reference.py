"""The compiled kick kernel against its plain per-member reference (propagator/kick/laplace_reference.py)."""

import numpy as np
import pytest

from gtoattitude.constants import MU_EARTH
from gtoattitude.models.generic_torque import TorqueCoefficients
from gtoattitude.propagator.kick import laplace
from gtoattitude.propagator.kick.perigee_kick import asymptotic_kick_arrays, coefficient_arrays
from gtoattitude.propagator.kick.laplace_reference import branch_point_distance2, face_switch_correction, kick_member
from gtoattitude.scenarios.paper import marecs_a_box, marecs_a_flow

# The reference takes trigonometric forms (atan2 switch point, cos/sin of E) and numpy sums where the kernel
# takes algebraic forms, sequential sums and the arcsin series: rounding-level differences, ~1e-15 relative,
# amplified at most ~1e2 by the series' cancellations; 1e-11 leaves that headroom and still catches any
# wrong term (the smallest, the face-switch k = 3 term, is ~1e-6 of |W|)
AGREEMENT_RTOL = 1e-11
A_M, RHO_P, H = 2.4363e7, 2.4e-10, 2412.0  # Table 3
BOX = marecs_a_box().torque_coefficients(marecs_a_flow())
JUMP = TorqueCoefficients(C0=0.01, C1=0.05, C2=1.0, C3=0.5, C0_below=0.03, C1_below=-0.1, C2_below=0.6,
                          C3_below=-0.4)  # synthetic: every coefficient jumps at the face switch


def _members(rng, n, sharing):
    """Random members (lam_p in [0.5, 179.5] deg, mu_p uniform; e, beta per ``sharing``) and random frames."""
    lam = np.radians(rng.uniform(0.5, 179.5, n))
    mu = rng.uniform(-np.pi, np.pi, n)
    z_perigee = np.stack([np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)], axis=-1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    frame = q * np.sign(np.linalg.det(q))  # a random rotation, shared
    e = np.array([0.73]) if sharing != "neither" else rng.uniform(0.3, 0.9, n)
    beta = np.exp(rng.uniform(np.log(30.0), np.log(3000.0), n)) if sharing != "both" else np.array([474.0])
    a = np.array([A_M]) if sharing != "neither" else 6.578e6 / (1.0 - e)  # 200 km perigee
    H_p = a * e / beta
    rho_p = RHO_P * rng.lognormal(0.0, 0.3, n)
    return z_perigee @ frame, frame[None], a, e, rho_p, H_p


@pytest.mark.parametrize("sharing", ["both", "e", "neither"])  # the three compiled specialisations
@pytest.mark.parametrize("coeffs", [BOX, JUMP], ids=["box", "jump"])
def test_kernel_agrees_with_plain_reference_on_random_members(sharing, coeffs, jit_path):
    rng = np.random.default_rng({"both": 1, "e": 2, "neither": 3}[sharing])
    n = 150
    z, frame, a, e, rho_p, H_p = _members(rng, n, sharing)
    up, lo = coefficient_arrays(coeffs)
    out = asymptotic_kick_arrays(z, frame, a, e, rho_p, H_p, np.array([H]), up, lo)
    at = lambda x, i: x[i if x.shape[0] > 1 else 0]  # noqa: E731
    refined = switched = 0
    for i in range(n):
        dh, z_new, dz_norm, err = kick_member(z[i], frame[0], at(a, i), at(e, i), rho_p[i], at(H_p, i), H,
                                              up[0], lo[0], MU_EARTH)
        np.testing.assert_allclose(out.delta_h[i], dh, rtol=0, atol=AGREEMENT_RTOL * np.linalg.norm(dh))
        np.testing.assert_allclose(out.spin_axis_new[i], z_new, rtol=0, atol=AGREEMENT_RTOL * dz_norm)
        np.testing.assert_allclose(out.delta_z_norm[i], dz_norm, rtol=AGREEMENT_RTOL)
        # the split rule's estimate |W_Kronrod - W_Gauss| is a small difference: it carries the rounding of W
        # (~1e-16 |W|), up to ~1e-7 of itself where the rule has converged to ~1e-9 |W|
        np.testing.assert_allclose(out.error_estimate[i], err, rtol=1e-6, atol=1e-15 * dz_norm)
        # coverage: which steps this member took (the reference's own tests of them)
        z_xi, z_eta, z_zeta = frame[0] @ z[i]
        beta = at(a, i) * at(e, i) / at(H_p, i)
        refined += branch_point_distance2(z_xi, z_eta, z_zeta, at(e, i), beta) < laplace.AXIAL_REACH**2
        switched += face_switch_correction(z_xi, z_eta, z_zeta, at(e, i), beta, tuple(up[0]), tuple(lo[0])) is not None
    assert refined >= 2 and switched >= 10, (refined, switched)  # all three steps were compared
