"""Targeting a sequence of apogee burns to one final orbit: the split of the Delta v and of the plane change.

The ``[campaign]`` table (``scenarios/schema.py``) gives the final osculating orbit after the
last burn (perigee and, optionally, apogee height; inclination, EME2000) and how the burns with
``target = "campaign"`` share the way there.  :func:`split_targets` turns it into one target
orbit a burn (perigee radius and inclination; the last burn also the final apogee), which
``firing/campaign.py`` then solves burn after burn with the finite-burn integration, from the
orbit, mass and axis the burns before it (and the revolution loop between them) left.

The split is planned in the impulsive model of one burn point: the apogee of the initial
osculating orbit (radius r_a), at the node, with the burns' velocities in its local horizontal
plane.  Before the burns the velocity there is v_0 = (V_0, 0) (V_0 = sqrt(mu (2/r_a - 1/a))); the
final orbit, seen at the same radius, has the speed V_f = sqrt(mu (2/r_a - 2/(r_p,f + r_a,f))) in
a plane turned by theta = i_0 - i_f about the radius: v_f = V_f (cos theta, sin theta).  After
burn k (cumulative Delta v fraction c_k = f_1 + ... + f_k, ``delta_v_fractions``, equal shares
by default) the velocity is

    w_k = v_0 + c_k (v_f - v_0),

so that every burn pushes along the one direction v_f - v_0 of the single burn from the initial
to the final orbit: the total impulsive Delta v sum |w_k - w_{k-1}| = |v_f - v_0| is the least
any split can have (the triangle inequality; "optimal", the default).  Burn k's target is the
orbit with the apsis r_a and the speed |w_k| there: the other apsis r_a / (2 mu / (r_a |w_k|^2) - 1)
(the perigee below the circular speed), and the inclination i_0 - atan2(w_k,y, w_k,x); with
``inclination_fractions`` (g_k) the inclination is i_0 - (g_1 + ... + g_k) theta and the speeds
stay those of the optimal split.

The model's assumptions (one burn point, at the node, impulsive) only shape the intermediate
targets: each burn is solved exactly to its target on the real orbit, and the last one to the
final orbit itself, so they move where the Delta v and the plane change are spent, not where
the campaign ends.  Apogee 8 of ``spinner-leop`` lies ~1.3 deg of argument of latitude from
the node: the burns there turn the plane about a radius off the line of nodes, which is why a
final inclination of 0 is out of reach there (``firing.campaign.solve_burn`` names the nearest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import MU_EARTH, OMEGA_EARTH, R_EARTH
from ..propagator.orbit import j2


@dataclass(frozen=True, slots=True)
class FinalOrbit:
    """The ``[campaign]`` table, SI: the final orbit and the split over the campaign's burns.

    ``delta_v_fractions`` and ``inclination_fractions`` (None: equal shares and the optimal
    split) have one entry a burn with ``target = "campaign"``; ``where(key)`` names a key;
    ``drift`` (rad/s, eastward > 0; instead of the apogee) is the final mean-longitude drift rate
    (:func:`drift_rate`).
    """

    perigee_radius: float
    inclination: float
    apogee_radius: float | None = None
    delta_v_fractions: tuple[float, ...] | None = None
    inclination_fractions: tuple[float, ...] | None = None
    where: object = None
    drift: float | None = None

    @classmethod
    def from_record(cls, table, where) -> FinalOrbit:
        """From the ``[campaign]`` record (``scenario.campaign``, SI) and ``where(key)`` of ``campaign.<key>``."""
        ha = table.final_apogee_altitude
        return cls(R_EARTH + table.final_perigee_altitude, table.final_inclination,
                   None if ha is None else R_EARTH + ha, table.delta_v_fractions, table.inclination_fractions,
                   where, table.final_drift)

    def apogee_for_drift(self) -> float:
        """m, the apogee radius whose orbit (this perigee and inclination, taken as mean elements) drifts at ``drift``.

        drift_rate(a, 1 - r_p / a, i) = drift solved for a (scipy ``brentq``; the drift falls
        monotonically with a), r_a = 2 a - r_p.  The osculating apogee the burn is solved for
        differs from the mean one by the J2 short-period terms (~1 km near GEO):
        ``firing.campaign`` corrects it on the solved burn.
        """
        from scipy.optimize import brentq

        rp = self.perigee_radius

        def miss(a):
            return float(drift_rate(a, 1.0 - rp / a, self.inclination) - self.drift)

        return 2.0 * brentq(miss, rp * (1.0 + 1e-9), 50.0 * rp, xtol=1e-3) - rp

    @property
    def final_apogee(self) -> float | None:
        """m, the last burn's apogee target: the given one, or the one of the drift rate, or None (free)."""
        return self.apogee_radius if self.drift is None else self.apogee_for_drift()


def drift_rate(a, e, i) -> np.ndarray:
    """Mean-longitude drift rate dOmega/dt + domega/dt + dM/dt - omega_E of mean elements, rad/s (eastward > 0).

    Secular J2 rates (``propagator.orbit.j2.secular_rates``); the Sun's and Moon's secular rates
    are left out (-0.0065 deg/day on spinner-leop's final orbit, ``tests/firing/test_sequence.py``).
    """
    d_raan, d_argp, d_m = j2.secular_rates(a, e, i)
    return d_raan + d_argp + d_m - OMEGA_EARTH


@dataclass(frozen=True, slots=True)
class SplitTargets:
    """One target a campaign burn (shapes (k,)): perigee radius (m), inclination (rad), impulsive Delta v (m/s).

    ``delta_v`` is |w_k - w_(k-1)| of the planning model (module docstring), ``apsis`` the burn
    point's radius r_a (m) the split was planned at.
    """

    perigee_radius: np.ndarray
    inclination: np.ndarray
    delta_v: np.ndarray
    apsis: float


def split_targets(final: FinalOrbit, n_burns: int, *, apsis: float, semi_major_axis: float, inclination: float,
                  mu: float = MU_EARTH) -> SplitTargets:
    """The targets of ``n_burns`` campaign burns from an orbit of apogee radius ``apsis`` (module docstring).

    Parameters
    ----------
    final : FinalOrbit
    n_burns : int, >= 1
    apsis, semi_major_axis : float, m
        Apogee radius r_a and semi-major axis a of the orbit before the first campaign burn
        (osculating).
    inclination : float, rad
        Its inclination i_0.

    Raises
    ------
    ValueError
        A final orbit whose speed at r_a is not real (r_p,f + r_a,f < r_a), or a split putting
        an intermediate orbit on an escape (|w_k| beyond the escape speed at r_a).
    """
    c = np.cumsum(np.full(n_burns, 1.0 / n_burns) if final.delta_v_fractions is None
                  else np.asarray(final.delta_v_fractions, dtype=float))
    c[-1] = 1.0
    ra_final = apsis if final.final_apogee is None else final.final_apogee
    speed0_sq = mu * (2.0 / apsis - 1.0 / semi_major_axis)
    speedf_sq = mu * (2.0 / apsis - 2.0 / (final.perigee_radius + ra_final))
    if speed0_sq <= 0.0 or speedf_sq <= 0.0:
        raise ValueError(f"the final orbit (r_p + r_a = {(final.perigee_radius + ra_final) / 1e3:.1f} km) does not "
                         f"reach the burns' radius {apsis / 1e3:.1f} km")
    theta = inclination - final.inclination
    v0 = np.array([np.sqrt(speed0_sq), 0.0])
    vf = np.sqrt(speedf_sq) * np.array([np.cos(theta), np.sin(theta)])
    w = v0 + c[:, None] * (vf - v0)  # (k, 2): the velocity after each burn
    speed_sq = np.sum(w * w, axis=-1)
    if np.any(speed_sq * apsis >= 2.0 * mu):
        raise ValueError("the split puts an intermediate orbit beyond the escape speed")
    other = apsis / (2.0 * mu / (apsis * speed_sq) - 1.0)
    perigee = np.minimum(apsis, other)
    if final.inclination_fractions is None:
        incl = inclination - np.arctan2(w[:, 1], w[:, 0])
    else:
        incl = inclination - np.cumsum(final.inclination_fractions) * theta
    incl[-1] = final.inclination
    perigee[-1] = final.perigee_radius
    steps = np.diff(np.vstack([v0, w]), axis=0)
    return SplitTargets(perigee, incl, np.linalg.norm(steps, axis=-1), float(apsis))
