"""Drag decay of the semi-major axis a and eccentricity e over one perigee pass.

With the exponential density of Eq. (46), rho = rho_p exp(-c (1 - cos E)), c = a e / H_p
(the paper's beta, Eq. 47), and a drag acceleration -1/2 rho B v |v| (B = C_D A / m, the
ballistic coefficient, m^2/kg) in a non-rotating atmosphere, the Gauss variational
equations written per eccentric anomaly E give, with x = cos E,

    da/dE = -B rho a^2 (1 + e x)^(3/2) / (1 - e x)^(1/2)
    de/dE = -B rho a (1 - e^2) x ((1 + e x) / (1 - e x))^(1/2)

(King-Hele 1964, Ch. 4; mu cancels).  Integrated over one revolution with a and e frozen
(their relative change per pass is ~1e-5 for a GTO) these give Delta a and Delta e per
perigee pass.  Three evaluations:

``method="king-hele"``
    King-Hele's two regimes.  For c < 30 his small-e series in the modified Bessel functions
    I_n(c), to O(e^3):
        Delta a = -2 pi B rho_p a^2 exp(-c) [I0 + 2e I1 + 3/4 e^2 (I0 + I2) + 1/4 e^3 (3 I1 + I3)]
        Delta e = -2 pi B rho_p a (1 - e^2) exp(-c) [I1 + e/2 (I0 + I2) + e^2/8 (3 I1 + I3)
                                                      + e^3/16 (3 I0 + 4 I2 + I4)]
    (with the factor (1 - e^2) multiplied in, the Delta e bracket becomes, to O(e^3),
    King-Hele's I1 + e/2 (I0 + I2) - e^2/8 (5 I1 - I3) - e^3/16 (5 I0 + 4 I2 - I4); both
    brackets follow from expanding the integrands below in e x and using
    <x^k exp(c x)> = 2^-k sum_j binom(k, j) I_|k-2j|(c)).  For c >= 30 the large-c expansion about perigee (King-Hele's
    high-eccentricity approach), here carried to 1/c^4 by Watson's lemma:
        Delta a = -B rho_p a^2 sqrt(2 pi / c) (1 + e)^(3/2) / (1 - e)^(1/2) [1 + sum alpha_k / c^k]
        Delta e = -B rho_p a sqrt(2 pi / c) (1 + e)^(3/2) (1 - e)^(1/2) [1 + sum gamma_k / c^k]
    with alpha_k, gamma_k rational in e (``_watson_coefficients``; derived with sympy from the
    integrals above, verified against quadrature).  Vectorized over members.
``method="quadrature"``
    scipy.integrate.quad of the two integrals over the region where rho > 1e-12 rho_p
    (|E| <= arccos(1 - 27.63 / c)), member by member: a reference, ~0.2 ms per member
    (king-hele: ~1.4 us per member, measured on 1e5 GTO members).

Agreement (tests/propagator/test_drag_decay.py): king-hele vs quadrature for e in
[0.01, 0.75] and beta = c in [100, 2000] within 2.1e-7 relative (worst at e = 0.75,
c = 100; < 1e-10 for the paper's GTO, e = 0.73, beta = 474-692).  Below c = 30 the O(e^4)
truncation of the Bessel series sets the error: < 1e-8 at e = 0.01, 5e-6 at e = 0.05, 7e-5 at
e = 0.1, ~0.7 e^4 beyond (a warning names it for e > 0.1).  Against a direct solve_ivp
integration of the perturbed two-body motion through one pass, both differ only by the
second-order effect of the elements changing during the pass, ~Delta a / a: 2.8e-5 for the
Table 3 GTO with B = 0.01 m^2/kg, 2.3e-6 with B = 0.001.

Atmospheric co-rotation is neglected by default, as in the paper (~4 % of the perigee speed
in a GTO).  ``rotation_factor`` takes King-Hele's F = (1 - r_p omega cos i / v_p)^2, which
multiplies B to first order in the rotation (``king_hele_rotation_factor``).

Symbols: a (m), e (-), rho_p (kg/m^3), H_p (m), B = C_D A / m (m^2/kg), c = beta = a e / H_p,
I_n modified Bessel functions of the first kind.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import special

from ..._validation import in_range, non_negative, positive
from ...constants import MU_EARTH, OMEGA_EARTH

#: c = a e / H_p at and above which ``method="king-hele"`` uses the large-c expansion; below,
#: the small-e Bessel series.  Measured against quadrature at c = 30: large-c form <= 2e-8
#: for e <= 0.3, 7e-5 at e = 0.75; Bessel series just below 30: 8e-9 (e = 0.01) to 7e-5 (e = 0.1).
C_SWITCH = 30.0

#: Below C_SWITCH the small-e series errs by ~0.7 e^4 (measured against quadrature for
#: e = 0.2..0.9: 0.57-0.68 e^4 in Delta a, less in Delta e); a warning names it for e above this.
E_SERIES_WARN = 0.1

#: Density cut-off of the quadrature: the pass is integrated where rho > 1e-12 rho_p.
_LN_CUTOFF = np.log(1e12)


@dataclass(frozen=True, slots=True)
class PassDecay:
    """Changes of the orbit over one perigee pass (one revolution), arrays of the input shape.

    Attributes
    ----------
    delta_a : ndarray, m, <= 0
        Change of the semi-major axis.
    delta_e : ndarray, -, <= 0
        Change of the eccentricity.
    delta_period : ndarray, s, <= 0
        Change of the Keplerian period, 3 pi sqrt(a / mu) Delta a.
    """

    delta_a: np.ndarray
    delta_e: np.ndarray
    delta_period: np.ndarray


def _watson_coefficients(e: np.ndarray) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """(alpha_1..4, gamma_1..4) of the large-c expansions of Delta a and Delta e.

    For I = int_{-pi}^{pi} exp(-c (1 - cos E)) F(cos E) dE, put u = 1 - cos E:
    I = 2 int_0^2 exp(-c u) phi(u) u^(-1/2) du, phi(u) = F(1 - u) / sqrt(2 - u) = sum a_k u^k,
    so I ~ sqrt(2 pi / c) F(1) [1 + sum_k (a_k / a_0) (2k - 1)!! / (2c)^k] (Watson's lemma).
    The rational functions below are those ratios for F = (1 + e x)^(3/2) (1 - e x)^(-1/2)
    (alpha) and F = x ((1 + e x) / (1 - e x))^(1/2) (gamma), from sympy series.
    """
    q = 1.0 - e**2
    e2, e3, e4 = e**2, e**3, e**4
    alpha = (
        (3 * e2 - 8 * e + 1) / (8 * q),
        -3 * (5 * e4 - 16 * e3 - 50 * e2 + 16 * e - 3) / (128 * q**2),
        15 * (e2 + 4 * e - 1) * (7 * e4 - 52 * e3 - 34 * e2 + 4 * e - 5) / (1024 * q**3),
        -105
        * (45 * e**8 - 160 * e**7 - 4228 * e**6 - 4128 * e**5 - 418 * e4 + 32 * e3 - 228 * e2 + 160 * e - 35)
        / (32768 * q**4),
    )
    gamma = (
        (3 * e2 - 4 * e - 3) / (8 * q),
        -3 * (5 * e4 - 8 * e3 - 26 * e2 - 24 * e + 5) / (128 * q**2),
        15 * (7 * e**6 - 12 * e**5 - 101 * e4 - 200 * e3 - 27 * e2 + 20 * e - 7) / (1024 * q**3),
        -105
        * (45 * e**8 - 80 * e**7 - 1556 * e**6 - 4816 * e**5 - 2354 * e4 - 112 * e3 - 20 * e2 - 112 * e + 45)
        / (32768 * q**4),
    )
    return alpha, gamma


def _warn_outside_series(e: np.ndarray, c: np.ndarray) -> None:
    """Warn where neither King-Hele form is accurate: c < C_SWITCH and e > E_SERIES_WARN."""
    poor = (c < C_SWITCH) & (e > E_SERIES_WARN)
    if poor.any():
        i = np.flatnonzero(poor)[0]
        e_i, c_i = float(e.ravel()[i]), float(c.ravel()[i])
        warnings.warn(
            f"{int(poor.sum())} of {poor.size} members have c = a e / H_p < {C_SWITCH:g} with e > "
            f"{E_SERIES_WARN:g} (first: index {int(i)}, e = {e_i:.3g}, c = {c_i:.3g}); there the O(e^3) "
            f"Bessel series errs by up to ~0.7 e^4 = {0.7 * e_i**4:.1e} (relative); use method='quadrature'",
            stacklevel=3,
        )


def _king_hele(a, e, c, k):
    """Delta a and Delta e for k = F B rho_p; the regime is chosen per member by c."""
    large = c >= C_SWITCH
    # large-c expansion (c >= C_SWITCH); c clipped so the unused branch stays finite
    cl = np.maximum(c, C_SWITCH)
    alpha, gamma = _watson_coefficients(e)
    series_a = 1.0 + sum(alpha_j / cl**j for j, alpha_j in enumerate(alpha, start=1))
    series_e = 1.0 + sum(gamma_j / cl**j for j, gamma_j in enumerate(gamma, start=1))
    root = np.sqrt(2.0 * np.pi / cl)
    da_large = -k * a**2 * root * (1 + e) ** 1.5 / np.sqrt(1 - e) * series_a
    de_large = -k * a * root * (1 + e) ** 1.5 * np.sqrt(1 - e) * series_e
    # small-e Bessel series (c < C_SWITCH); ive(n, c) = I_n(c) exp(-c)
    cs = np.minimum(c, C_SWITCH)
    i0, i1, i2, i3, i4 = (special.ive(n, cs) for n in range(5))
    bracket_a = i0 + 2 * e * i1 + 0.75 * e**2 * (i0 + i2) + 0.25 * e**3 * (3 * i1 + i3)
    bracket_e = i1 + 0.5 * e * (i0 + i2) + e**2 / 8 * (3 * i1 + i3) + e**3 / 16 * (3 * i0 + 4 * i2 + i4)
    da_small = -2 * np.pi * k * a**2 * bracket_a
    de_small = -2 * np.pi * k * a * (1 - e**2) * bracket_e
    return np.where(large, da_large, da_small), np.where(large, de_large, de_small)


def _quadrature(a, e, c, k):
    """Delta a and Delta e by scipy.integrate.quad, member by member (reference)."""
    from scipy import integrate  # ~0.1 s to import: only when this method is chosen

    def one(a_i, e_i, c_i, k_i):
        if k_i == 0.0:
            return 0.0, 0.0
        # |E| <= E_max where c (1 - cos E) <= ln(1e12); whole circle if c <= ln(1e12) / 2
        e_max = np.pi if c_i <= _LN_CUTOFF / 2 else np.arccos(1.0 - _LN_CUTOFF / c_i)

        def rho(E):
            return np.exp(-c_i * (1.0 - np.cos(E)))

        def dadE(E):
            x = e_i * np.cos(E)
            return rho(E) * (1 + x) ** 1.5 / np.sqrt(1 - x)

        def dedE(E):
            x = e_i * np.cos(E)
            return rho(E) * np.cos(E) * np.sqrt((1 + x) / (1 - x))

        opts = {"epsrel": 1e-12, "limit": 200}
        ia = 2.0 * integrate.quad(dadE, 0.0, e_max, epsabs=0.0, **opts)[0]  # integrands are even in E
        # the Delta e integrand changes sign (cos E); its integral may vanish (e -> 0, small c),
        # so its absolute tolerance is scaled by the Delta a integral, which bounds it
        ie = 2.0 * integrate.quad(dedE, 0.0, e_max, epsabs=1e-13 * ia, **opts)[0]
        return -k_i * a_i**2 * ia, -k_i * a_i * (1 - e_i**2) * ie

    out = np.array([one(*args) for args in zip(a.ravel(), e.ravel(), c.ravel(), k.ravel())]).reshape(
        a.shape + (2,)
    )
    return out[..., 0], out[..., 1]


def drag_decay_per_pass(
    a,
    e,
    *,
    rho_p,
    H_p,
    ballistic_coefficient,
    method: str = "king-hele",
    mu: float = MU_EARTH,
    rotation_factor=1.0,
) -> PassDecay:
    """Change of a and e over one perigee pass in the exponential atmosphere of Eq. (46).

    Parameters
    ----------
    a : array_like, m, > 0
        Semi-major axis.
    e : array_like, -, in [0, 1)
        Eccentricity.
    rho_p : array_like, kg/m^3, >= 0
        Density at perigee.
    H_p : array_like, m, > 0
        Density scale height at perigee.
    ballistic_coefficient : array_like, m^2/kg, >= 0
        B = C_D A / m.
    method : {"king-hele", "quadrature"}
        Closed forms (vectorized) or the quad reference (module docstring).
    mu : float, m^3/s^2, > 0
        Gravitational parameter; enters only ``delta_period``.
    rotation_factor : array_like, -, > 0
        King-Hele's F for a rotating atmosphere (``king_hele_rotation_factor``); 1 neglects
        the rotation, as the paper does.

    Returns
    -------
    PassDecay
        delta_a (m), delta_e (-), delta_period (s), arrays of the broadcast input shape.

    Raises
    ------
    ValueError
        For any input outside its range or not finite, or an unknown method.
    """
    if method not in ("king-hele", "quadrature"):
        raise ValueError(f"method must be one of 'king-hele', 'quadrature', got {method!r}")
    a = positive("a", a, unit="m")
    e = in_range("e", e, 0.0, 1.0, high_inclusive=False)
    rho_p = non_negative("rho_p", rho_p, unit="kg/m^3")
    H_p = positive("H_p", H_p, unit="m")
    B = non_negative("ballistic_coefficient", ballistic_coefficient, unit="m^2/kg")
    F = positive("rotation_factor", rotation_factor)
    mu = float(positive("mu", mu, unit="m^3/s^2"))
    a, e, rho_p, H_p, B, F = np.broadcast_arrays(a, e, rho_p, H_p, B, F)
    c = a * e / H_p  # c = beta of Eq. (47)
    k = F * B * rho_p
    if method == "king-hele":
        _warn_outside_series(e, c)
    solver = _king_hele if method == "king-hele" else _quadrature
    delta_a, delta_e = solver(a, e, c, k)
    # P = 2 pi sqrt(a^3 / mu)  =>  dP = 3 pi sqrt(a / mu) da
    return PassDecay(delta_a, delta_e, 3.0 * np.pi * np.sqrt(a / mu) * delta_a)


def king_hele_rotation_factor(a, e, inclination, *, mu: float = MU_EARTH, omega: float = OMEGA_EARTH) -> np.ndarray:
    """King-Hele's F = (1 - r_p omega cos i / v_p)^2 for an atmosphere co-rotating with the Earth.

    Parameters
    ----------
    a : array_like, m, > 0
    e : array_like, -, in [0, 1)
    inclination : array_like, rad, in [0, pi]
    mu : float, m^3/s^2
    omega : float, rad/s
        Rotation rate of the atmosphere (the Earth's by default; King-Hele notes the upper
        atmosphere rotates ~1.2 times faster, a factor a user may apply).

    Returns
    -------
    ndarray, -
        F (about 0.91 for the MARECS-A GTO: a = 24363 km, e = 0.73, i = 10.6 deg).
    """
    a = positive("a", a, unit="m")
    e = in_range("e", e, 0.0, 1.0, high_inclusive=False)
    i = in_range("inclination", inclination, 0.0, np.pi, unit="rad")
    r_p = a * (1 - e)
    v_p = np.sqrt(mu / a * (1 + e) / (1 - e))
    return (1.0 - r_p * omega * np.cos(i) / v_p) ** 2
