"""An independent Cowell integration of a constant-thrust burn, for the finite-burn tests.

scipy's DOP853 (rtol 1e-12, atol 1e-6) in physical time on the state (r, v, m) with
m' = -F / (Isp g0) integrated as a state variable; point mass, J2 in Vallado's form (Eq. 8-30)
about the pole of date at ignition, and the Sun and Moon of the package's series evaluated at
every step as third bodies (direct minus indirect term).  One burn per call.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from gtoattitude.constants import G0, J2_EARTH, MU_EARTH, MU_MOON, MU_SUN, R_EARTH
from gtoattitude.models.earth import pole_of_date
from gtoattitude.models.moon import moon_position
from gtoattitude.models.sun import sun_position
from gtoattitude.propagator.orbit.kepler import (
    elements_from_state,
    seconds_to_timedelta,
)


def cowell_burn(r0, v0, m0, u, duration, ignition, *, thrust, isp, j2=True, bodies=True):
    """(r, v, m) at cut-off of a burn of ``duration`` s along the fixed unit vector ``u`` (EME2000).

    ``thrust`` (N) and ``isp`` (s): numbers, or functions of the time from ignition (s);
    ``j2``, ``bodies``: include J2, the Sun and the Moon.
    """
    pole = pole_of_date(np.datetime64(ignition, "ns"))
    thrust_of = thrust if callable(thrust) else (lambda t: thrust)
    isp_of = isp if callable(isp) else (lambda t: isp)

    def rhs(t, y):
        r, v, m = y[:3], y[3:6], y[6]
        epoch = np.datetime64(ignition, "ns") + seconds_to_timedelta(t)
        rn = np.linalg.norm(r)
        z = r @ pole / rn
        acc = -MU_EARTH * r / rn**3
        # J2 (Vallado Eq. 8-30 about the pole): -3/2 J2 mu R^2 / r^4 [(1 - 5 z^2) r/r + 2 z p]
        if j2:
            acc += -1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**4 * ((1.0 - 5.0 * z * z) * r / rn + 2.0 * z * pole)
        for body, mu_body in ((sun_position(epoch), MU_SUN), (moon_position(epoch), MU_MOON)) if bodies else ():
            d = body - r
            acc += mu_body * (d / np.linalg.norm(d) ** 3 - body / np.linalg.norm(body) ** 3)
        force = thrust_of(t)
        return np.concatenate([v, acc + force / m * u, [-force / (isp_of(t) * G0)]])

    sol = solve_ivp(rhs, (0.0, float(duration)), np.concatenate([r0, v0, [m0]]), method="DOP853", rtol=1e-12,
                    atol=1e-6)
    return sol.y[:3, -1], sol.y[3:6, -1], sol.y[6, -1]


def apsides_and_inclination(r, v, epoch):
    """Osculating (r_p, r_a, i) of a state, m, m, rad."""
    el = elements_from_state(r, v, epoch)
    return el.a * (1 - el.e), el.a * (1 + el.e), el.i
