"""AMF targeting against the elementary vector solution v_target - v_apogee."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.constants import MU_EARTH, OMEGA_EARTH
from gtoattitude.firing.amf_targeting import amf_burn, burn_outcome
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors

EPOCH = np.datetime64("1981-12-21T12:00:00")
VECTOR_RTOL = 1e-9  # the requirement: Eqs. (1)-(2) vs the vector difference, relative to |dv|


def _apogee(i_deg=10.565, raan_deg=273.7, argp_deg=174.8, n=None):
    """MARECS-A's Table 3 orbit at apogee (M = pi), osculating two-body state."""
    el = KeplerElements(a=24363e3, e=0.73, i=np.radians(i_deg), raan=np.radians(raan_deg),
                        argp=np.radians(argp_deg), mean_anomaly=np.pi, epoch=EPOCH)
    return state_vectors(el)


def _vector_solution(r, inclination, raan):
    """v_target of the circular orbit (|r|, i, Omega) through r, from orbit.state_vectors (independent of Eq. 1)."""
    node = np.stack([np.cos(raan), np.sin(raan), np.zeros_like(raan)], axis=-1)
    h = np.stack([np.sin(raan) * np.sin(inclination), -np.cos(raan) * np.sin(inclination), np.cos(inclination)], -1)
    u = np.arctan2(np.sum(np.cross(node, r) * h, axis=-1), np.sum(node * r, axis=-1))
    el = KeplerElements(a=np.linalg.norm(r, axis=-1), e=0.0, i=inclination, raan=raan, argp=0.0, mean_anomaly=u,
                        epoch=EPOCH)
    return state_vectors(el)


@pytest.mark.parametrize("i_target_deg", [1.0, 2.5, 10.0, 28.5])
def test_burn_matches_vector_solution(i_target_deg):
    r, v = _apogee()
    burn = amf_burn(r, v, np.radians(i_target_deg))
    assert burn.reachable
    r_t, v_t = _vector_solution(r, burn.inclination, burn.raan)
    # the target orbit passes through r (relative 1e-12: round-off of the element conversions)
    np.testing.assert_allclose(r_t, r, rtol=0, atol=1e-12 * np.linalg.norm(r))
    np.testing.assert_allclose(burn.delta_v, v_t - v, rtol=0, atol=VECTOR_RTOL * burn.delta_v_norm)
    np.testing.assert_allclose(burn.delta_v_norm, np.linalg.norm(v_t - v), rtol=VECTOR_RTOL)
    assert burn.inclination == pytest.approx(np.radians(i_target_deg), abs=1e-15)


def test_ensemble_equals_single_calls():
    rng = np.random.default_rng(3)
    i, raan, argp = rng.uniform(5, 30, 50), rng.uniform(0, 360, 50), rng.uniform(0, 360, 50)
    r, v = _apogee(i, raan, argp)
    target = np.radians(rng.uniform(30, 40, 50))  # above every apogee latitude (< 30 deg)
    burn = amf_burn(r, v, target)
    assert burn.delta_v.shape == (50, 3) and burn.reachable.all()
    for k in (0, 17, 49):
        one = amf_burn(r[k], v[k], target[k])
        np.testing.assert_allclose(one.delta_v, burn.delta_v[k], rtol=0, atol=1e-12 * one.delta_v_norm)
        r_t, v_t = _vector_solution(r[k], one.inclination, one.raan)
        np.testing.assert_allclose(one.delta_v, v_t - v[k], rtol=0, atol=VECTOR_RTOL * one.delta_v_norm)


def test_smaller_of_two_planes_without_node():
    r, v = _apogee()
    free = amf_burn(r, v, np.radians(2.0))
    asked = amf_burn(r, v, np.radians(2.0), raan=free.raan)
    assert asked.reachable and asked.delta_v_norm == pytest.approx(free.delta_v_norm, rel=1e-14)
    # brute force: the planes of inclination 2 deg through r are where h(Omega) . r = 0 on a fine
    # node grid; the vector solution onto each of the two must cost at least the chosen burn
    nodes = np.radians(np.linspace(0.0, 360.0, 360_001))
    i_t = np.radians(2.0)
    h = np.stack([np.sin(nodes) * np.sin(i_t), -np.cos(nodes) * np.sin(i_t), np.full_like(nodes, np.cos(i_t))], -1)
    g = h @ (r / np.linalg.norm(r))
    roots = nodes[:-1][np.sign(g[:-1]) != np.sign(g[1:])]
    assert len(roots) == 2
    costs = [np.linalg.norm(_vector_solution(r, i_t, node)[1] - v) for node in roots]
    assert free.delta_v_norm == pytest.approx(min(costs), rel=1e-6)  # 1e-5 deg node grid
    assert max(costs) > free.delta_v_norm + 1.0


def test_inclination_below_apogee_latitude_is_unreachable():
    r, v = _apogee()
    # apogee of MARECS-A: argument of latitude 174.8 + 180 deg, latitude asin(sin 10.565 sin 354.8) = -0.9522 deg
    phi = np.arcsin(np.sin(np.radians(10.565)) * np.sin(np.radians(354.8)))
    burn = amf_burn(r, v, 0.0)
    assert not burn.reachable
    assert burn.latitude == pytest.approx(phi, abs=1e-12)
    # nearest reachable: i = |phi|, heading due East (r at the highest latitude of the orbit)
    assert burn.inclination == pytest.approx(abs(phi), abs=1e-12)
    r_t, v_t = _vector_solution(r, burn.inclination, burn.raan)
    np.testing.assert_allclose(burn.delta_v, v_t - v, rtol=0, atol=1e-9 * burn.delta_v_norm)
    with pytest.raises(ValueError, match=r"inclination 0.0000 deg\) cannot be reached .* nearest reachable: "
                                         r"inclination 0.9522 deg"):
        burn.require_reachable(0.0)


def test_node_that_the_plane_cannot_contain_is_unreachable():
    r, v = _apogee()
    free = amf_burn(r, v, np.radians(3.0))
    assert amf_burn(r, v, np.radians(3.0), raan=free.raan).reachable
    off = amf_burn(r, v, np.radians(3.0), raan=free.raan + np.radians(1.0))
    assert not off.reachable and off.inclination == pytest.approx(np.radians(3.0))
    with pytest.raises(ValueError, match="node .* cannot be reached"):
        off.require_reachable(np.radians(3.0), free.raan + np.radians(1.0))


def test_outcome_of_a_mispointed_axis():
    r, v = _apogee()
    burn = amf_burn(r, v, np.radians(1.0))
    rng = np.random.default_rng(5)
    theta = np.radians(rng.uniform(0.0, 2.0, 200))
    ideal = burn.thrust_direction
    perp = np.cross(ideal, rng.normal(size=(200, 3)))
    perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
    axes = np.cos(theta)[:, None] * ideal + np.sin(theta)[:, None] * perp
    out = burn_outcome(burn, r, v, axes, EPOCH)
    np.testing.assert_allclose(out.pointing_error, theta, rtol=0, atol=1e-12)
    # chord of the velocity circle of radius |dv|: 2 |dv| sin(theta/2) (geometry)
    np.testing.assert_allclose(out.delta_v_penalty, 2 * burn.delta_v_norm * np.sin(theta / 2), rtol=1e-9, atol=1e-9)
    # independent: vis-viva a = 1 / (2/r - v^2/mu), inclination from h = r x v
    v_after = v + burn.delta_v_norm * axes
    a = 1.0 / (2.0 / np.linalg.norm(r) - np.sum(v_after**2, axis=-1) / MU_EARTH)
    np.testing.assert_allclose(out.drift_rate, np.sqrt(MU_EARTH / a**3) - OMEGA_EARTH, rtol=1e-9, atol=1e-15)
    h = np.cross(r, v_after)
    np.testing.assert_allclose(out.inclination_error, np.arccos(h[:, 2] / np.linalg.norm(h, axis=-1)) - np.radians(1.0),
                               rtol=0, atol=1e-12)
    perfect = burn_outcome(burn, r, v, ideal, EPOCH)
    assert perfect.delta_v_penalty < 1e-9 and abs(perfect.inclination_error) < 1e-12


@settings(max_examples=60, deadline=None)
@given(i_deg=st.floats(0.0, 60.0), raan_deg=st.floats(0.0, 360.0), argp_deg=st.floats(0.0, 360.0),
       target_deg=st.floats(0.0, 90.0))
def test_burn_invariants(i_deg, raan_deg, argp_deg, target_deg):
    r, v = _apogee(i_deg, raan_deg, argp_deg)
    burn = amf_burn(r, v, np.radians(target_deg))
    v2 = burn.target_velocity
    # circular at |r| through r, whatever the reachability: |v2| = sqrt(mu/|r|), v2 . r = 0, v2 = v + dv
    assert np.linalg.norm(v2) == pytest.approx(np.sqrt(MU_EARTH / np.linalg.norm(r)), rel=1e-12)
    assert abs(v2 @ r) < 1e-9 * np.linalg.norm(v2) * np.linalg.norm(r)
    np.testing.assert_allclose(v + burn.delta_v, v2, rtol=0, atol=1e-9)
    h = np.cross(r, v2)
    # atan2 form: arccos loses precision near i = 0
    assert np.arctan2(np.hypot(h[0], h[1]), h[2]) == pytest.approx(burn.inclination, abs=1e-12)
    # Napier: a plane of inclination i_t < 90 deg through r exists iff i_t >= |latitude of r|
    margin = np.radians(target_deg) - abs(burn.latitude)
    if abs(margin) > 1e-15:
        assert bool(burn.reachable) == (margin > 0)
    assert np.isfinite(burn.delta_v_norm) and burn.delta_v_norm == pytest.approx(np.linalg.norm(burn.delta_v), rel=1e-9)
