"""The engine model (models/engine.py): steady closed forms, and a start-up profile against scipy quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from gtoattitude.constants import G0
from gtoattitude.models.engine import EngineModel

THRUST, ISP = 400.0, 318.0
# a start-up transient: 30 % thrust at ignition, full after 60 s; Isp 85 % -> 100 %
PROFILE = EngineModel(THRUST, ISP, (0.0, 10.0, 60.0), (0.3, 0.8, 1.0), (0.85, 0.95, 1.0))


def _mdot(t):
    thrust = THRUST * np.interp(t, PROFILE.profile_time, PROFILE.thrust_factor)
    return thrust / (ISP * np.interp(t, PROFILE.profile_time, PROFILE.isp_factor) * G0)


def test_steady_engine_closed_forms():
    engine = EngineModel(THRUST, ISP)
    mdot = THRUST / (ISP * G0)  # 0.12827 kg/s
    assert engine.propellant(2000.0) == pytest.approx(mdot * 2000.0, rel=1e-15)
    assert engine.delta_v(2000.0, 2000.0) == pytest.approx(ISP * G0 * np.log(2000.0 / (2000.0 - mdot * 2000.0)),
                                                           rel=1e-14)
    assert engine.duration_for_delta_v(float(engine.delta_v(2000.0, 2000.0)), 2000.0) == pytest.approx(2000.0,
                                                                                                      rel=1e-12)
    assert engine.duration_for_propellant(mdot * 2000.0) == pytest.approx(2000.0, rel=1e-15)


@pytest.mark.parametrize("duration", [5.0, 10.0, 37.0, 60.0, 2300.0])
def test_profile_propellant_and_delta_v_against_scipy(duration):
    """P(T) against quad (break points at the profile's), dv(T) against DOP853 on (m, dv); rtol 1e-10 (rounding)."""
    points = [t for t in PROFILE.profile_time if 0 < t < duration]
    expected, _ = quad(_mdot, 0.0, duration, points=points or None, epsabs=0, epsrel=1e-13, limit=200)
    assert PROFILE.propellant(duration) == pytest.approx(expected, rel=1e-10)

    def rhs(t, y):
        thrust = THRUST * np.interp(t, PROFILE.profile_time, PROFILE.thrust_factor)
        return [-_mdot(t), thrust / y[0]]

    sol = solve_ivp(rhs, (0.0, duration), [2000.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-12,
                    t_eval=[duration], first_step=1e-3, max_step=5.0)
    assert PROFILE.delta_v(duration, 2000.0) == pytest.approx(sol.y[1, -1], rel=1e-10)
    # the transient spends less and gives less than the steady engine over the same duration
    steady = EngineModel(THRUST, ISP)
    assert PROFILE.propellant(duration) < steady.propellant(duration)


def test_profile_durations_invert_propellant_and_delta_v():
    T = PROFILE.duration_for_delta_v(499.336, 2000.0)
    assert PROFILE.delta_v(T, 2000.0) == pytest.approx(499.336, rel=1e-12)
    assert PROFILE.duration_for_propellant(float(PROFILE.propellant(T))) == pytest.approx(T, rel=1e-12)
    # the transient costs time: the steady 499.336-m/s burn lasts 2307.05 s
    assert T > EngineModel(THRUST, ISP).duration_for_delta_v(499.336, 2000.0)


@pytest.mark.parametrize(("times", "thrust", "isp", "pattern"), [
    ((0.0, 10.0), (0.5,), (1.0, 1.0), r"must have one length, got 2, 1 and 2"),
    ((1.0, 10.0), (0.5, 1.0), (1.0, 1.0), r"profile_time must start at 0 and increase strictly, got \[1.0, 10.0\]"),
    ((0.0, 10.0, 10.0), (0.5, 1.0, 1.0), (1.0, 1.0, 1.0), r"increase strictly"),
    ((0.0, 10.0), (0.0, 1.0), (1.0, 1.0), r"thrust_factor must be in \(0, inf\) for every member; 1 of 2 are not \(first: index 0"),
])
def test_bad_profiles_are_refused(times, thrust, isp, pattern):
    with pytest.raises(ValueError, match=pattern):
        EngineModel(THRUST, ISP, times, thrust, isp)
