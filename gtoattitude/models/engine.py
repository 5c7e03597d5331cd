"""The apogee engine: thrust F(t) and specific impulse Isp(t) through a burn, mass flow, propellant and Delta v.

Symbols (SI; t in s from ignition)

    F(t)     thrust, N: F_s f_F(t)          Isp(t)  specific impulse, s: Isp_s f_I(t)
    mdot(t)  mass flow F / (Isp g0), kg/s    P(T)    propellant of a burn of duration T, int_0^T mdot dt
    m(t)     mass m0 - P(t)                  dv(T)   ideal Delta v int_0^T F / m dt

F_s and Isp_s are the steady values; the optional profile gives the factors f_F, f_I at times
t_0 = 0 < t_1 < ... < t_n from ignition (a start-up transient), linear between them and held at
their last values after t_n.  Without a profile f_F = f_I = 1: P(T) = mdot T and
dv(T) = Isp g0 ln(m0 / (m0 - P)) (Tsiolkovsky).  With one, P and dv are integrated by
Gauss-Legendre quadrature on each piece of the profile (the integrands are smooth there; 24
nodes give them to rounding, ``tests/models/test_engine.py`` against scipy ``quad``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import positive
from ..constants import G0

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(24)


@dataclass(frozen=True, slots=True)
class EngineModel:
    """Thrust and Isp of the engine through a burn (module docstring).

    Attributes
    ----------
    thrust : float, N, > 0
        Steady thrust F_s.
    isp : float, s, > 0
        Steady specific impulse Isp_s.
    profile_time : tuple of float, s
        Times from ignition of the profile's points: 0 first, increasing; empty for none.
    thrust_factor, isp_factor : tuple of float, > 0
        f_F and f_I at those times (same length).
    """

    thrust: float
    isp: float
    profile_time: tuple[float, ...] = ()
    thrust_factor: tuple[float, ...] = ()
    isp_factor: tuple[float, ...] = ()

    def __post_init__(self):
        positive("thrust", self.thrust, unit="N")
        positive("isp", self.isp, unit="s")
        t = np.asarray(self.profile_time, dtype=float)
        n = t.size
        if len(self.thrust_factor) != n or len(self.isp_factor) != n:
            raise ValueError(f"profile_time, thrust_factor and isp_factor must have one length, got {n}, "
                             f"{len(self.thrust_factor)} and {len(self.isp_factor)}")
        if n and (t[0] != 0.0 or np.any(np.diff(t) <= 0.0)):
            raise ValueError(f"profile_time must start at 0 and increase strictly, got {list(self.profile_time)}")
        if n:
            positive("thrust_factor", self.thrust_factor)
            positive("isp_factor", self.isp_factor)

    @property
    def has_profile(self) -> bool:
        """Whether thrust or Isp vary through the burn."""
        return len(self.profile_time) > 0

    @property
    def steady_mass_flow(self) -> float:
        """kg/s, F_s / (Isp_s g0)."""
        return self.thrust / (self.isp * G0)

    def thrust_at(self, t) -> np.ndarray:
        """F(t), N, shape of ``t``."""
        if not self.has_profile:
            return np.full(np.shape(t), float(self.thrust))
        return self.thrust * np.interp(t, self.profile_time, self.thrust_factor)

    def mass_flow_at(self, t) -> np.ndarray:
        """mdot(t) = F / (Isp g0), kg/s, shape of ``t``."""
        if not self.has_profile:
            return np.full(np.shape(t), self.steady_mass_flow)
        return self.thrust_at(t) / (self.isp * np.interp(t, self.profile_time, self.isp_factor) * G0)

    def _pieces(self, T: float) -> np.ndarray:
        """Bounds of the pieces of [0, T] on which the profile is linear."""
        inner = [x for x in self.profile_time if 0.0 < x < T]
        return np.array([0.0, *inner, T])

    def _quadrature(self, T: float) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Legendre nodes and weights over [0, T], piece by piece."""
        bounds = self._pieces(T)
        a, b = bounds[:-1, None], bounds[1:, None]
        nodes = 0.5 * (a + b) + 0.5 * (b - a) * _NODES
        return nodes.ravel(), (0.5 * (b - a) * _WEIGHTS).ravel()

    def propellant(self, duration) -> np.ndarray:
        """P(T), kg: the propellant of a burn of ``duration`` s (>= 0), shape of ``duration``."""
        T = np.asarray(duration, dtype=float)
        if not self.has_profile:
            return self.steady_mass_flow * T
        flat = [float(np.dot(w, self.mass_flow_at(x))) if t > 0 else 0.0
                for t in T.ravel() for x, w in [self._quadrature(t)]]
        return np.reshape(flat, T.shape)

    def delta_v(self, duration, mass0) -> np.ndarray:
        """dv(T), m/s: int_0^T F / m dt from the mass ``mass0`` (kg) at ignition, shapes broadcast."""
        T, m0 = np.broadcast_arrays(np.asarray(duration, dtype=float), np.asarray(mass0, dtype=float))
        if not self.has_profile:
            return self.isp * G0 * np.log(m0 / (m0 - self.steady_mass_flow * T))
        out = []
        for t, m in zip(T.ravel(), m0.ravel(), strict=True):
            x, w = self._quadrature(t) if t > 0 else (np.zeros(0), np.zeros(0))
            out.append(float(np.dot(w, self.thrust_at(x) / (m - self.propellant(x)))))
        return np.reshape(out, T.shape)

    def duration_for_propellant(self, propellant: float) -> float:
        """s, the burn that spends ``propellant`` kg (P is increasing: a root of P(T) = propellant)."""
        if not self.has_profile:
            return float(propellant) / self.steady_mass_flow
        from scipy.optimize import brentq

        # mdot >= its smallest value, at a profile point (F / Isp is monotonic on each linear piece)
        slowest = self.steady_mass_flow * float(np.min(np.divide(self.thrust_factor, self.isp_factor)))
        return float(brentq(lambda T: float(self.propellant(T)) - propellant, 0.0, 1.001 * propellant / slowest,
                            xtol=1e-9, rtol=1e-14))

    def duration_for_delta_v(self, delta_v: float, mass0: float) -> float:
        """s, the burn that gives ``delta_v`` m/s from ``mass0`` kg (dv is increasing in T, unbounded as m -> 0)."""
        if not self.has_profile:
            return float(mass0 * -np.expm1(-delta_v / (self.isp * G0)) / self.steady_mass_flow)
        from scipy.optimize import brentq

        empty = self.duration_for_propellant(mass0) * (1.0 - 1e-9)  # dv -> infinity as the mass runs out
        upper = min(self.duration_for_propellant(mass0 * -np.expm1(-delta_v / (self.isp * G0))) + self.profile_time[-1],
                    empty)
        while float(self.delta_v(upper, mass0)) < delta_v and upper < empty:
            upper = min(2.0 * upper, empty)
        return float(brentq(lambda T: float(self.delta_v(T, mass0)) - delta_v, 0.0, upper, xtol=1e-9, rtol=1e-14))
