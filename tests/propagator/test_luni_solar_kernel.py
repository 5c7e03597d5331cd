"""The compiled perigee-to-perigee step (propagator/orbit/luni_solar_kernel.py) against its numpy reference.

``luni_solar.next_perigee`` (the kernel) and ``luni_solar.next_perigee_arrays`` (numpy on the element
arrays, itself bit for bit the checked chain of public functions, tests/propagator/test_luni_solar.py)
evaluate the same formulas; numpy's vectorised exp, arcsin and powers round differently from libm, so
they agree to rounding, not to the bit.  Each test runs on both paths of the switch (``jit_path``).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gtoattitude.constants import DEG
from gtoattitude.propagator.orbit import luni_solar
from gtoattitude.propagator.orbit.kepler import KeplerElements

EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")
MARECS = KeplerElements(24_363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0, EPOCH)
GTO = KeplerElements.from_degrees_km(250.0, 35_786.0, 6.0, 90.0, 178.0, 0.0, np.datetime64("2024-06-01", "ns"))
ENSEMBLE = MARECS.with_(i=np.r_[0.5, 10.565, 28.5] * DEG, mean_anomaly=np.r_[0.0, 1.0, 4.0],
                        e=np.r_[0.73, 0.2, 0.01])


_CHAINS = {}  # _numpy_chain's results, by the bits of their start


def _numpy_chain(mean, n):
    """[(elements, dt)] of ``n`` numpy steps ``next_perigee_arrays`` from ``mean``: numpy only, the same on both
    paths of the switch, so computed once per start (keyed by its bits) and served to the other path."""
    key = tuple(np.asarray(getattr(mean, name)).tobytes() for name in ("a", "e", "i", "raan", "argp", "mean_anomaly",
                                                                        "epoch")) + (n,)
    if key not in _CHAINS:
        ref, chain = mean, []
        for _ in range(n):
            ref, dt = luni_solar.next_perigee_arrays(ref)
            chain.append((ref, dt))
        _CHAINS[key] = chain
    return _CHAINS[key]


def _angle_error(x, y):
    return np.abs(np.angle(np.exp(1j * (x - y))))


@pytest.mark.parametrize("orbit", [MARECS, GTO, ENSEMBLE], ids=["marecs-a", "gto", "ensemble"])
def test_kernel_follows_the_numpy_step_over_300_passes(orbit, jit_path):
    # 300 passes (~130 days) one after the other: the two chains stay within 1e-13 in e and 1e-12 rad
    # in the angles (a few ulps per step, not growing: measured 2e-15 and 3e-14), the epochs within 1 ns
    mean = luni_solar.osculating_to_mean(orbit)
    passes, dt = luni_solar.perigee_passes(mean, 300)
    for k, (ref, ref_dt) in enumerate(_numpy_chain(mean, 300)):
        assert_allclose(dt[k], ref_dt, rtol=1e-13)
        assert_allclose(passes.e[k], ref.e, rtol=0, atol=1e-13)
        for name in ("i", "raan", "argp"):
            assert _angle_error(getattr(passes, name)[k], getattr(ref, name)).max() < 1e-12, (k, name)
        assert np.abs((passes.epoch[k] - ref.epoch).astype(np.int64)).max() <= 1
    np.testing.assert_array_equal(passes.mean_anomaly, 0.0)
    np.testing.assert_array_equal(passes.a, np.broadcast_to(mean.a, passes.shape))


def test_one_step_is_next_perigee_and_members_step_alone(jit_path):
    # next_perigee is perigee_passes(..., 1); a member stepped with others gets the bits it gets alone
    mean = luni_solar.osculating_to_mean(ENSEMBLE)
    together, dt = luni_solar.next_perigee(mean)
    for m in range(3):
        alone, dt_m = luni_solar.next_perigee(mean[m])
        assert dt_m == dt[m]
        for name in ("e", "i", "raan", "argp", "epoch"):
            assert getattr(alone, name) == getattr(together, name)[m], name
    two, _ = luni_solar.perigee_passes(mean, 2)
    again, _ = luni_solar.next_perigee(together)
    for name in ("e", "i", "raan", "argp", "epoch"):
        np.testing.assert_array_equal(getattr(two, name)[1], getattr(again, name))


def test_kernel_refuses_what_the_reference_refuses():
    with pytest.raises(ValueError, match="mean elements"):
        luni_solar.next_perigee(MARECS)  # osculating
    with pytest.raises(ValueError, match="1950-2050"):
        luni_solar.next_perigee(MARECS.with_(epoch=np.datetime64("2051-06-01", "ns"), element_type="mean"))
