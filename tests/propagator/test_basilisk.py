"""Cross-validation of the spin-resolved pass against Basilisk (optional extra ``validation``).

Runs scripts/validate_basilisk.py on a 30 s arc around the MARECS-A perigee (33 spins), and its
gravity-gradient and facet-SRP comparisons (issue 11) on the gto-ariane body.
Basilisk integrates body rates and MRPs with RK4; its error in H is of order
(omega dt)^4 H, ~1e-4 of H at 32 steps per spin, which is 4-11 % of Delta H on a 60 s arc;
at 512 steps per spin it agrees with ours to < 4e-5 (docs/design/spin-resolved.md).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Basilisk", reason="Basilisk (PyPI 'bsk', extra 'validation') is not installed")

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "validate_basilisk.py"


def _script():
    spec = importlib.util.spec_from_file_location("validate_basilisk", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# Independent integrators (ours: RK4 on (H_N, q), 64 steps per spin; Basilisk: RK4 on
# (omega_B, sigma_BN), 512 steps per spin, density held over each step) with the same facet
# law: measured 3.4e-5 (45 deg) and 1.2e-5 (162.6 deg).  1e-4 is the convergence target of
# our integrator (its 64 -> 128 step change on this arc is 6e-5).
BASILISK_RTOL = 1e-4


@pytest.mark.parametrize("lam_p_deg", [45.0, 162.6])
def test_basilisk_agrees_on_short_arc(lam_p_deg):
    vb = _script()
    figures = vb.compare(lam_p_deg, half_width=15.0, basilisk_steps_per_spin=(512,))
    ours = figures["ours"]
    bsk_dh = figures["bsk"][512][0]
    assert np.linalg.norm(bsk_dh - ours.delta_h) / np.linalg.norm(ours.delta_h) < BASILISK_RTOL


def test_facet_law_matches_panel_torque():
    """Basilisk's plateDrag law (transcribed) equals PanelBody with BASILISK_FLOW (C_D = 2)."""
    vb = _script()
    panels = vb.MARECS_BOX.to_panels()
    rng = np.random.default_rng(7)
    u = rng.normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    ours = panels.instantaneous_torque(u, density=1e-9, speed=1e4, flow=vb.BASILISK_FLOW)
    # plateDrag: cos = n_out . v_hat; F = 1/2 rho v^2 C_D A cos (-v_hat) if cos > 0; M = r x F
    cos = np.clip(u @ panels.normals.T, 0.0, None)  # n_out . v_hat = n_in . u
    force = 0.5 * 1e-9 * 1e4**2 * vb.BASILISK_CD * (panels.areas * cos)[..., None] * u[:, None, :]
    expected = np.cross(panels.centres, force).sum(axis=1)
    np.testing.assert_allclose(ours, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


# Environmental torques (issue 11): Basilisk's GravityGradientEffector and FacetSRPDynamicEffector.

@pytest.mark.parametrize("name", ["marecs-a", "gto-ariane"])
def test_instantaneous_torques_match_basilisk(name):
    # independent implementations (Basilisk's C++ effectors at the hub state against models/gravity_gradient.py and
    # models/solar_pressure.py) of the same laws, the facet areas scaled to our solar flux: rounding (measured 1.7e-15)
    vb = _script()
    gg_bsk, gg_ours, srp_bsk, srp_ours = vb.compare_instantaneous(name)
    assert np.all(np.abs(srp_ours).sum(axis=1) > 0.0)  # lit: the comparison covers the SRP law
    np.testing.assert_allclose(gg_bsk, gg_ours, rtol=0.0, atol=1e-13 * np.abs(gg_ours).max())
    np.testing.assert_allclose(srp_bsk, srp_ours, rtol=0.0, atol=1e-13 * np.abs(srp_ours).max())


@pytest.mark.parametrize("torque", ["gravity_gradient", "solar_pressure"])
def test_torque_impulse_over_arc_matches_basilisk(torque):
    # gto-ariane, the 0.02 revolution (760 s, 38 spins at 3 rpm) before a perigee in sunlight: Basilisk's RK4 on
    # (omega_B, MRPs) at 512 steps per spin against ours (RK4 on (H_N, q), 64 steps per spin).  Basilisk's error is
    # in H itself and converges like h^4 (128 -> 512 steps per spin: 3e-3 -> 1.7e-6 of the gravity-gradient impulse,
    # 3e-2 -> 1.2e-4 of the 17x smaller SRP one); measured 7e-6 N m s = 1.1e-9 H for both torques at 512.
    vb = _script()
    bsk, ours, nu_min, _ = vb.basilisk_torque_arc("gto-ariane", 0.02, torque=torque, steps_per_spin=512)
    assert nu_min == 1.0  # no shadow on the arc (Basilisk is given no eclipse message)
    h0 = vb.torque_case("gto-ariane")[3]
    assert np.linalg.norm(ours) > 3e-6 * h0  # impulses (0.059 and 4.2 N m s) well above Basilisk's error
    assert np.linalg.norm(bsk - ours) < 3e-9 * h0
