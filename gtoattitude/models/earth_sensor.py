"""Infrared Earth horizon sensor of a spinner: horizon crossings, chord width, dihedral angle.

A pencil-beam (bolometer) sensor is mounted at the angle gamma from the spin axis z; the spin
sweeps its line of sight u around a cone of half-angle gamma about z.  When u crosses the
CO2-layer horizon (14-16 micron band, ~40 km above the surface) the sensor fires an Earth-in
(AOS) and an Earth-out (LOS) pulse.  Measured quantities (Wertz 1978, Ch. 7 and 11):

* the chord (Earth) width  w = phi_out - phi_in  (spin phase during which u is on the Earth);
* the Sun-to-Earth-mid dihedral angle  Phi = (phi_in + phi_out)/2,  phases measured about z
  from the half-plane containing the Sun (the Sun sensor's pulse sets phase 0);
* the nadir angle eta = angle(z, -r) follows from w on a spherical Earth (:func:`nadir_from_chord`).

Phase convention: u(phi) = cos(gamma) z + sin(gamma) (cos(phi) e_1 + sin(phi) e_2) with
e_1 = unit(s - (s . z) z) (towards the Sun), e_2 = z x e_1; the satellite spins positively
about z, so phi grows with time and Earth-in comes before Earth-out.

Horizon surface: the ellipsoid of semi-axes (a + h, a + h, b + h) about the Earth's pole of
date (a, b the WGS 84 radii, h the stated CO2-layer height).  It equals the surface of
constant geodetic height h at the equator and the poles; between them it lies below that
surface by at most h e^2 / 2 sin^2(2 lat)/4 ~ 35 m for h = 40 km (measured in
tests/models/test_earth_sensor.py: < 4e-6 rad in the crossing phase from 20 000 km), which is
far below the sensor noise.

Method.  Scaling the coordinates along the pole by a'/b' turns the ellipsoid into a sphere of
radius a'.  With r', u' the scaled position and line of sight, the line of sight is tangent to
it where f(phi) = u'^T K u' = 0, K = (|r'|^2 - a'^2) I - r' r'^T, and on the Earth where
f < 0 and r' . u' < 0 (in front).  u is linear in (1, cos phi, sin phi), so f is a
trigonometric polynomial of degree 2; with zeta = exp(i phi), zeta^2 f is a quartic whose
roots on the unit circle are the tangent phases (companion-matrix eigenvalues, batched), then
polished by Newton steps on f.  The Jacobians follow by implicit differentiation,
d phi / dx = -(df/dx)/(df/dphi).  Checked against a brute-force ray cast of the scanned cone
(tests/models/test_earth_sensor.py) and, on a sphere, against the closed form
cos(rho) = cos(gamma) cos(eta) + sin(gamma) sin(eta) cos(w/2).

Symbols: z spin axis, s Sun direction, r satellite position (m, geocentric EME2000), p Earth
pole of date, gamma mounting angle (rad), phi spin phase (rad), w chord width (rad), Phi
dihedral angle (rad, [0, 2 pi)), eta nadir angle (rad), rho Earth angular radius (rad).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .._jit import Kernel
from .._jit import (
    kernel_math as math,  # math with float64 results on the plain path (_jit)
)
from .._validation import as_finite, in_range, non_negative, unit_vectors
from ..constants import FLATTENING_EARTH, R_EARTH
from .vectors import angle_between

CO2_LAYER_HEIGHT = 40e3
"""m, default height of the 14-16 micron CO2 horizon above the ellipsoid (Wertz 1978, Sec. 4.2: 30-50 km)."""

_UNIT_CIRCLE_TOL = 1e-6
"""| |zeta| - 1 | below which a quartic root counts as a real tangent phase (Newton polishes it after)."""

_NEWTON_STEPS = 3


def horizon_radii(height: float) -> tuple[float, float]:
    """Semi-axes (a + h, b + h) of the horizon ellipsoid, m, for a CO2-layer height h (m)."""
    return R_EARTH + height, R_EARTH * (1.0 - FLATTENING_EARTH) + height


@dataclass(frozen=True, slots=True)
class HorizonEllipsoid:
    """Semi-axes of the horizon surface: WGS 84 radii plus the CO2-layer height ``height`` (m)."""

    height: float = CO2_LAYER_HEIGHT

    def __post_init__(self):
        in_range("height", self.height, 0.0, 200e3, unit="m")
        object.__setattr__(self, "height", float(self.height))

    @property
    def equatorial(self) -> float:
        """a + h, m."""
        return horizon_radii(self.height)[0]

    @property
    def polar(self) -> float:
        """b + h, m."""
        return horizon_radii(self.height)[1]


@dataclass(frozen=True, slots=True)
class HorizonCrossings:
    """Earth-in/Earth-out phases of one sensor for a stack of geometries, with their derivatives.

    Attributes
    ----------
    phase_in, phase_out : ndarray, shape (N,), rad, [0, 2 pi)
        Spin phases of the Earth-in and Earth-out crossings (0 where not ``valid``).
    valid : ndarray of bool, shape (N,)
        The scan cone crosses the Earth in front of the satellite (one in, one out).
    d_in_dz, d_out_dz : ndarray, shape (N, 3)
        d phi / d z for perturbations dz orthogonal to z (0 where not valid).
    d_in_dgamma, d_out_dgamma : ndarray, shape (N,)
        d phi / d gamma.
    """

    phase_in: np.ndarray
    phase_out: np.ndarray
    valid: np.ndarray
    d_in_dz: np.ndarray
    d_out_dz: np.ndarray
    d_in_dgamma: np.ndarray
    d_out_dgamma: np.ndarray

    @property
    def chord(self) -> np.ndarray:
        """Chord width w = (phi_out - phi_in) mod 2 pi, rad."""
        return np.where(self.valid, np.mod(self.phase_out - self.phase_in, 2.0 * np.pi), 0.0)

    @property
    def dihedral(self) -> np.ndarray:
        """Sun-to-Earth-mid dihedral angle Phi = phi_in + w/2 mod 2 pi, rad, [0, 2 pi)."""
        return np.where(self.valid, np.mod(self.phase_in + 0.5 * self.chord, 2.0 * np.pi), 0.0)


def _scan_frame(z, s):
    """e_1 = unit(s - (s.z) z), e_2 = z x e_1 and |s - (s.z) z|; shapes (N, 3), (N, 3), (N,)."""
    m = s - np.sum(s * z, axis=-1, keepdims=True) * z
    norm_m = np.linalg.norm(m, axis=-1)
    e1 = m / np.where(norm_m > 0.0, norm_m, 1.0)[:, None]
    return e1, np.cross(z, e1), norm_m


def _scaled(x, pole, ratio):
    """x + (ratio - 1)(x . p) p: the affine map that turns the horizon ellipsoid into a sphere."""
    return x + (ratio - 1.0) * np.sum(x * pole, axis=-1, keepdims=True) * pole


def _trig_coefficients(Q):
    """f(phi) = w^T Q w, w = (1, cos, sin) -> (a0, a1, b1, a2, b2) of a0 + a1 c + b1 s + a2 c2 + b2 s2."""
    a0 = Q[:, 0, 0] + 0.5 * (Q[:, 1, 1] + Q[:, 2, 2])
    a1, b1 = 2.0 * Q[:, 0, 1], 2.0 * Q[:, 0, 2]
    a2, b2 = 0.5 * (Q[:, 1, 1] - Q[:, 2, 2]), Q[:, 1, 2]
    return a0, a1, b1, a2, b2


def _f_and_derivative(coef, phi):
    a0, a1, b1, a2, b2 = (c[:, None] for c in coef)
    c1, s1, c2, s2 = np.cos(phi), np.sin(phi), np.cos(2 * phi), np.sin(2 * phi)
    f = a0 + a1 * c1 + b1 * s1 + a2 * c2 + b2 * s2
    df = -a1 * s1 + b1 * c1 - 2 * a2 * s2 + 2 * b2 * c2
    return f, df


def _tangent_phases(coef):
    """The (up to 4) phases where f = 0, shape (N, 4), and a mask of the real ones."""
    a0, a1, b1, a2, b2 = coef
    # zeta^2 f(zeta) = c4 zeta^4 + c3 zeta^3 + c2 zeta^2 + conj(c3) zeta + conj(c4)
    c4 = 0.5 * (a2 - 1j * b2)
    c3 = 0.5 * (a1 - 1j * b1)
    scale = np.abs(a0) + np.abs(c3) + np.abs(c4)
    degenerate = np.abs(c4) <= 1e-12 * scale
    lead = np.where(degenerate, 1.0, c4)
    n = a0.size
    comp = np.zeros((n, 4, 4), dtype=complex)
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    comp[:, 0, 3] = -np.conj(lead) / lead
    comp[:, 1, 3] = -np.conj(c3) / lead
    comp[:, 2, 3] = -a0 / lead
    comp[:, 3, 3] = -c3 / lead
    roots = np.linalg.eigvals(comp)
    real = (np.abs(np.abs(roots) - 1.0) < _UNIT_CIRCLE_TOL) & ~degenerate[:, None]
    phi = np.angle(roots)
    for _ in range(_NEWTON_STEPS):
        f, df = _f_and_derivative(coef, phi)
        phi = phi - np.where(real & (df != 0.0), f / np.where(df != 0.0, df, 1.0), 0.0)
    return np.mod(phi, 2.0 * np.pi), real


def _spherical_start(z, r, e1, e2, gamma, a):
    """Crossing phases on the sphere of radius a (closed form), shape (N, 2), and where they exist.

    psi -+ w/2, psi the nadir's phase about z and w the chord of :func:`spherical_chord_width`.
    """
    dist = np.linalg.norm(r, axis=-1)
    nadir = -r / dist[:, None]
    cos_eta = np.sum(z * nadir, -1)
    sin_eta = np.sqrt(np.maximum(1.0 - cos_eta**2, 0.0))
    psi = np.arctan2(np.sum(nadir * e2, -1), np.sum(nadir * e1, -1))
    denom = np.sin(gamma) * sin_eta
    c = (np.sqrt(np.maximum(1.0 - (a / dist) ** 2, 0.0)) - np.cos(gamma) * cos_eta) / np.where(denom > 0, denom, 1.0)
    half = np.arccos(np.clip(c, -1.0, 1.0))
    return np.stack([psi - half, psi + half], -1), (np.abs(c) < 1.0) & (denom > 0.0)


def _polish(coef, phi, steps: int):
    """Newton steps on f(phi) = 0; returns phi and the size of the last step (N, k)."""
    step = np.full(phi.shape, np.inf)
    for _ in range(steps):
        f, df = _f_and_derivative(coef, phi)
        step = np.where(df != 0.0, f / np.where(df != 0.0, df, 1.0), np.inf)
        phi = phi - np.where(np.isfinite(step), step, 0.0)
    return phi, np.abs(step)


_FAST_STEPS = 5
"""Newton steps from the spherical start: the flattening moves the phases by ~1e-3 rad, so
three steps reach ~1e-12 rad; five leave margin and a last step below ``_FAST_CONVERGED``."""
_FAST_CONVERGED = 1e-10


def _crossings(z, s, r, pole, gamma, ellipsoid: HorizonEllipsoid, method: str = "fast") -> HorizonCrossings:
    """Kernel of :func:`horizon_crossings` (inputs trusted: unit z, s, pole; shapes (N, 3), gamma (N,)).

    ``method="quartic"`` (the reference) finds all tangent phases as roots of the quartic;
    ``"fast"`` starts Newton from the spherical closed form (two phases) and falls back to
    the quartic for rows where that does not converge to one Earth-in and one Earth-out
    (grazing scans, start on the wrong side).  They agree to rounding (tests) and the fast
    one is ~10x faster (``scripts/bench_filter.py``).
    """
    a, ratio = ellipsoid.equatorial, ellipsoid.equatorial / ellipsoid.polar
    e1, e2, norm_m = _scan_frame(z, s)
    cg, sg = np.cos(gamma)[:, None], np.sin(gamma)[:, None]
    # u(phi) = U w, w = (1, cos phi, sin phi): columns cos(gamma) z, sin(gamma) e_1, sin(gamma) e_2
    U = np.stack([cg * z, sg * e1, sg * e2], axis=-1)
    Us = np.stack([_scaled(U[..., j], pole, ratio) for j in range(3)], axis=-1)
    rs = _scaled(r, pole, ratio)
    # K = (|r'|^2 - a'^2) I - r' r'^T
    K = (np.sum(rs * rs, -1) - a * a)[:, None, None] * np.eye(3) - rs[:, :, None] * rs[:, None, :]
    Q = np.swapaxes(Us, -1, -2) @ K @ Us
    coef = _trig_coefficients(Q)

    def classify(phi, real, rows):
        phi = np.mod(phi, 2.0 * np.pi)
        w = np.stack([np.ones_like(phi), np.cos(phi), np.sin(phi)], axis=-2)  # (n, 3, k)
        front = np.einsum("ni,nij->nj", rs[rows], Us[rows] @ w) < 0.0
        _, df = _f_and_derivative(tuple(c[rows] for c in coef), phi)
        is_in = real & front & (df < 0.0)
        is_out = real & front & (df > 0.0)
        ok = (is_in.sum(-1) == 1) & (is_out.sum(-1) == 1) & (norm_m[rows] > 0.0)
        return ok, np.sum(np.where(is_in, phi, 0.0), -1), np.sum(np.where(is_out, phi, 0.0), -1)

    n = z.shape[0]
    valid = np.zeros(n, bool)
    phi_in, phi_out = np.zeros(n), np.zeros(n)
    todo = np.arange(n)
    if method == "fast":
        start, exists = _spherical_start(z, r, e1, e2, gamma, a)
        phi, step = _polish(coef, start, _FAST_STEPS)
        ok, p_in, p_out = classify(phi, (step < _FAST_CONVERGED) & exists[:, None], todo)
        ok &= np.abs(np.angle(np.exp(1j * (p_out - p_in)))) > _FAST_CONVERGED
        valid[ok], phi_in[ok], phi_out[ok] = True, p_in[ok], p_out[ok]
        todo = np.flatnonzero(~ok)
    if todo.size:
        phi, real = _tangent_phases(tuple(c[todo] for c in coef))
        ok, p_in, p_out = classify(phi, real, todo)
        valid[todo] = ok
        phi_in[todo], phi_out[todo] = np.where(ok, p_in, 0.0), np.where(ok, p_out, 0.0)

    def derivatives(ph):
        c, sn = np.cos(ph)[:, None], np.sin(ph)[:, None]
        u_s = _scaled(cg * z + sg * (c * e1 + sn * e2), pole, ratio)
        # g = S K u': df/dx = 2 g . du/dx
        g = _scaled(np.einsum("nij,nj->ni", K, u_s), pole, ratio)
        df_dphi = 2.0 * np.sum(g * sg * (-sn * e1 + c * e2), -1)
        df_dgamma = 2.0 * np.sum(g * (-sg * z + cg * (c * e1 + sn * e2)), -1)
        # de_1 = -[z s^T + (s.z)(I - e_1 e_1^T)] dz / |m|,  de_2 = -[e_1]x dz + [z]x de_1   (dz orthogonal to z)
        sz = np.sum(s * z, -1)[:, None, None]
        De1 = -(z[:, :, None] * s[:, None, :] + sz * (np.eye(3) - e1[:, :, None] * e1[:, None, :]))
        De1 /= np.where(norm_m > 0.0, norm_m, 1.0)[:, None, None]
        De2 = -_skew(e1) + _skew(z) @ De1
        Du = cg[:, :, None] * np.eye(3) + sg[:, :, None] * (c[:, :, None] * De1 + sn[:, :, None] * De2)
        df_dz = 2.0 * np.einsum("ni,nij->nj", g, Du)
        safe = np.where(valid & (df_dphi != 0.0), df_dphi, 1.0)
        return (np.where(valid[:, None], -df_dz / safe[:, None], 0.0),
                np.where(valid, -df_dgamma / safe, 0.0))

    d_in_dz, d_in_dg = derivatives(phi_in)
    d_out_dz, d_out_dg = derivatives(phi_out)
    return HorizonCrossings(phi_in, phi_out, valid, d_in_dz, d_out_dz, d_in_dg, d_out_dg)


def _skew(v):
    """[v]x, shape (N, 3, 3): [v]x w = v x w."""
    zero = np.zeros(v.shape[0])
    return np.stack([np.stack([zero, -v[:, 2], v[:, 1]], -1), np.stack([v[:, 2], zero, -v[:, 0]], -1),
                     np.stack([-v[:, 1], v[:, 0], zero], -1)], -2)


def horizon_crossings(spin_axis, sun, r_sat, pole, gamma, *,
                      ellipsoid: HorizonEllipsoid = HorizonEllipsoid()) -> HorizonCrossings:
    """Earth-in and Earth-out spin phases of a pencil beam at ``gamma`` from the spin axis.

    Parameters
    ----------
    spin_axis : array_like, shape (N, 3) or (3,), unit vectors (normalised here)
    sun : array_like, shape (N, 3) or (3,)
        Sun direction from the satellite: defines phase 0 (normalised here).
    r_sat : array_like, shape (N, 3) or (3,), m
        Geocentric satellite position, EME2000; outside the horizon ellipsoid.
    pole : array_like, shape (N, 3) or (3,)
        Earth's pole of date in EME2000 (``models.earth.pole_of_date``).
    gamma : array_like, shape (N,) or scalar, rad, in (0, pi)
    ellipsoid : HorizonEllipsoid

    Returns
    -------
    HorizonCrossings
    """
    z = unit_vectors("spin_axis", np.asarray(spin_axis, dtype=float))
    s = unit_vectors("sun", np.asarray(sun, dtype=float))
    p = unit_vectors("pole", np.asarray(pole, dtype=float))
    r = as_finite("r_sat", r_sat)
    g = in_range("gamma", gamma, 0.0, math.pi, low_inclusive=False, high_inclusive=False, unit="rad")
    n = np.broadcast_shapes(z.shape[:-1], s.shape[:-1], p.shape[:-1], r.shape[:-1], g.shape)
    n = int(np.prod(n)) if n else 1
    z, s, p, r = (np.broadcast_to(x, (n, 3)) if x.ndim == 1 else x.reshape(n, 3) for x in (z, s, p, r))
    g = np.broadcast_to(g, (n,)) if g.ndim == 0 else g.reshape(n)
    inside = _scaled_radius(r, p, ellipsoid) <= ellipsoid.equatorial
    if inside.any():
        i = int(np.flatnonzero(inside)[0])
        raise ValueError(f"r_sat must lie outside the horizon ellipsoid for every member; {int(inside.sum())} of "
                         f"{n} do not (first: index {i}, |r_sat| = {float(np.linalg.norm(r[i])):.6g} m)")
    return _crossings(z, s, r, p, g, ellipsoid)


def _scaled_radius(r, pole, ellipsoid):
    return np.linalg.norm(_scaled(r, pole, ellipsoid.equatorial / ellipsoid.polar), axis=-1)


def nadir_angle(spin_axis, r_sat) -> np.ndarray:
    """Nadir angle eta = angle(z, -r), rad in [0, pi], shape (...)."""
    return angle_between(unit_vectors("spin_axis", spin_axis), -unit_vectors("r_sat", r_sat))


def spherical_chord_width(eta, gamma, rho) -> np.ndarray:
    """Chord width w on a spherical Earth: cos(rho) = cos(gamma) cos(eta) + sin(gamma) sin(eta) cos(w/2).

    The spherical-Earth relation of the Earth-width model (Wertz 1978, Ch. 7): the line of
    sight at phase w/2 from the nadir's phase is on the Earth's limb (angular radius rho).
    Returns 0 where the cone misses the Earth and 2 pi where it lies wholly on it.

    Parameters
    ----------
    eta : array_like, rad, nadir angle
    gamma : array_like, rad, mounting angle
    rho : array_like, rad, Earth angular radius arcsin(R / |r|)
    """
    eta, gamma, rho = (np.asarray(x, dtype=float) for x in (eta, gamma, rho))
    denom = np.sin(gamma) * np.sin(eta)
    c = (np.cos(rho) - np.cos(gamma) * np.cos(eta)) / np.where(denom != 0.0, denom, 1.0)
    return 2.0 * np.arccos(np.clip(c, -1.0, 1.0))


def nadir_from_chord(chord, gamma, rho) -> tuple[np.ndarray, np.ndarray]:
    """The two nadir angles eta consistent with a chord width on a spherical Earth (the two-fold ambiguity).

    Inverts :func:`spherical_chord_width`: A cos(eta) + B sin(eta) = cos(rho) with
    A = cos(gamma), B = sin(gamma) cos(w/2), so eta = atan2(B, A) -+ arccos(cos(rho)/sqrt(A^2 + B^2)).

    Returns
    -------
    eta_small, eta_large : ndarray, rad
        The two solutions (clipped to [0, pi]); they coincide where the beam grazes the Earth.
    """
    chord, gamma, rho = (np.asarray(x, dtype=float) for x in (chord, gamma, rho))
    A, B = np.cos(gamma), np.sin(gamma) * np.cos(0.5 * chord)
    centre = np.arctan2(B, A)
    half = np.arccos(np.clip(np.cos(rho) / np.hypot(A, B), -1.0, 1.0))
    return np.clip(centre - half, 0.0, np.pi), np.clip(centre + half, 0.0, np.pi)


@dataclass(frozen=True, slots=True)
class EarthSensorConfig:
    """One pencil-beam Earth horizon sensor (SI units, radians of spin phase).

    It samples at the Sun sensor's times (one chord and one dihedral per reported spin).

    Parameters
    ----------
    name : str
        Sensor id used in telemetry files (non-empty, no comma).
    mounting_angle : float, rad, in (0, pi)
        Nominal angle gamma between the line of sight and the spin axis.
    noise_sigma : float, rad, >= 0
        1-sigma timing noise of one horizon crossing, in spin phase.
    mounting_bias : float, rad, |.| <= 0.1
        True gamma = mounting_angle + mounting_bias.
    trigger_bias : float, rad, |.| <= 0.1
        Horizon-trigger bias: Earth-in fires this much late and Earth-out this much early
        (threshold on the signal), so the chord is 2 trigger_bias short; the mid is unchanged.
    azimuth_bias : float, rad, |.| <= 0.1
        Added to the dihedral angle (Sun-/Earth-sensor azimuth misalignment, delays).
    quantization : float, rad, >= 0
        Phase step of the crossing times (0: none).
    min_chord : float, rad, >= 0
        Chords shorter than this are not reported (grazing scans).
    fov_half_width : float, rad, >= 0
        Sun or Moon within this of the scan cone is flagged (spurious pulses).
    horizon_height : float, m, in [0, 200e3]
        CO2-layer height of the horizon model.
    """

    name: str
    mounting_angle: float
    noise_sigma: float
    mounting_bias: float = 0.0
    trigger_bias: float = 0.0
    azimuth_bias: float = 0.0
    quantization: float = 0.0
    min_chord: float = 0.0
    fov_half_width: float = 0.0
    horizon_height: float = CO2_LAYER_HEIGHT

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "," in self.name:
            raise ValueError(f"name must be a non-empty string without commas, got {self.name!r}")
        in_range("mounting_angle", self.mounting_angle, 0.0, math.pi, low_inclusive=False, high_inclusive=False,
                 unit="rad")
        non_negative("noise_sigma", self.noise_sigma, unit="rad")
        for name in ("mounting_bias", "trigger_bias", "azimuth_bias"):
            in_range(name, getattr(self, name), -0.1, 0.1, unit="rad")
        non_negative("quantization", self.quantization, unit="rad")
        non_negative("min_chord", self.min_chord, unit="rad")
        non_negative("fov_half_width", self.fov_half_width, unit="rad")
        for name in EarthSensorConfig.__slots__[1:]:
            object.__setattr__(self, name, float(getattr(self, name)))
        HorizonEllipsoid(self.horizon_height)

    @property
    def ellipsoid(self) -> HorizonEllipsoid:
        return HorizonEllipsoid(self.horizon_height)

    @property
    def chord_variance(self) -> float:
        """Variance of the chord error: 2 (sigma^2 + q^2/12), rad^2 (two independent crossings).

        The rounding part is an average over where the crossings fall on the grid of q: for one
        fixed chord w the two rounding errors are correlated and give q^2 f (1 - f),
        f = frac(w/q) (tests/models/test_earth_sensor.py::test_quantised_crossings).
        """
        return 2.0 * (self.noise_sigma**2 + self.quantization**2 / 12.0)

    @property
    def dihedral_variance(self) -> float:
        """Variance of the dihedral error: (sigma^2 + q^2/12)/2, rad^2 (mean of two crossings)."""
        return 0.5 * (self.noise_sigma**2 + self.quantization**2 / 12.0)


def body_in_fov(spin_axis, body, gamma, half_width) -> np.ndarray:
    """True where a body's direction lies within ``half_width`` of the scan cone (it crosses the beam).

    Parameters
    ----------
    spin_axis, body : array_like, shape (..., 3)
    gamma, half_width : float or array_like, rad
    """
    angle = angle_between(unit_vectors("spin_axis", spin_axis), unit_vectors("body", body))
    return np.abs(angle - np.asarray(gamma, dtype=float)) <= np.asarray(half_width, dtype=float)


@dataclass(frozen=True, slots=True)
class EarthSensorData:
    """Simulated data of one Earth sensor at the scheduled times (all arrays shape (M,)).

    Attributes
    ----------
    chord, dihedral : ndarray, rad
        Measured chord width and Sun-to-Earth-mid dihedral angle ([0, 2 pi)).
    has_chord, has_dihedral : ndarray of bool
        A chord is reported when the beam crosses the Earth with w >= min_chord and no Sun or
        Moon is in the field of view; the dihedral needs the Sun pulse too (not in eclipse).
    sun_in_fov, moon_in_fov : ndarray of bool
    truth_chord, truth_dihedral : ndarray, rad
        Error-free values (with the true mounting angle; 0 where not visible).
    """

    chord: np.ndarray
    dihedral: np.ndarray
    has_chord: np.ndarray
    has_dihedral: np.ndarray
    sun_in_fov: np.ndarray
    moon_in_fov: np.ndarray
    truth_chord: np.ndarray
    truth_dihedral: np.ndarray


def simulate_earth_sensor(spin_axis, sun, r_sat, pole, eclipse, config: EarthSensorConfig, *,
                          rng: np.random.Generator, moon=None) -> EarthSensorData:
    """Simulated chord widths and dihedral angles of one sensor.

    Parameters
    ----------
    spin_axis, sun, r_sat, pole : array_like, shape (M, 3)
        True axis, Sun direction from the satellite, position (m), Earth pole of date.
    eclipse : array_like of bool, shape (M,)
    config : EarthSensorConfig
    rng : numpy.random.Generator
        Two normal draws per sample (Earth-in, Earth-out), whether kept or not.
    moon : array_like, shape (M, 3), optional
        Moon direction from the satellite; without it no Moon flag is raised.

    Notes
    -----
    phi_in,meas = Q(phi_in + b_t + n_in),  phi_out,meas = Q(phi_out - b_t + n_out), both at the
    true gamma + b_gamma; w = phi_out - phi_in, Phi = (phi_in + phi_out)/2 + b_az.
    """
    z = unit_vectors("spin_axis", np.asarray(spin_axis, dtype=float).reshape(-1, 3))
    m = z.shape[0]
    gamma_true = config.mounting_angle + config.mounting_bias
    truth = horizon_crossings(z, sun, r_sat, pole, np.full(m, gamma_true), ellipsoid=config.ellipsoid)
    noise = rng.normal(0.0, 1.0, (2, m)) * config.noise_sigma
    phi_in = truth.phase_in + config.trigger_bias + noise[0]
    phi_out = truth.phase_out - config.trigger_bias + noise[1]
    if config.quantization > 0.0:
        phi_in = config.quantization * np.round(phi_in / config.quantization)
        phi_out = config.quantization * np.round(phi_out / config.quantization)
    chord = np.mod(phi_out - phi_in, 2.0 * np.pi)
    dihedral = np.mod(phi_in + 0.5 * chord + config.azimuth_bias, 2.0 * np.pi)
    sun_flag = body_in_fov(z, sun, gamma_true, config.fov_half_width)
    moon_flag = np.zeros(m, bool) if moon is None else body_in_fov(z, moon, gamma_true, config.fov_half_width)
    has_chord = truth.valid & (truth.chord >= config.min_chord) & ~sun_flag & ~moon_flag
    has_dihedral = has_chord & ~np.asarray(eclipse, bool).reshape(-1)
    return EarthSensorData(np.where(has_chord, chord, 0.0), np.where(has_dihedral, dihedral, 0.0), has_chord,
                           has_dihedral, sun_flag, moon_flag, truth.chord, truth.dihedral)


# ---- one geometry at a time: the filters' kernel ------------------------------------------
# A numpy call costs ~1-5 us whatever its size, and a sequential filter update of one row would
# need ~200 of them; this kernel reads row ``i`` of the measurement arrays in place and writes
# its results into the named slots of ``out`` (`Slot`), in one loop of scalar code (compiled,
# or as plain Python: ``gtoattitude._jit``).  Its reference is ``_crossings(method="fast")``,
# the same method vectorised (tests/models/test_earth_sensor.py: agreement to rounding).


class Slot(IntEnum):
    """Slots of `crossing_row`'s ``out`` (SLOTS entries, rad and rad per unit of z or gamma)."""

    CONVERGED = 0  # 1.0: the spherical start converged to one Earth-in and one Earth-out; 0.0: ask the quartic
    PHASE_IN, PHASE_OUT = 1, 2  # phi_in, phi_out, rad, [0, 2 pi)
    D_IN_DZ_X, D_IN_DZ_Y, D_IN_DZ_Z = 3, 4, 5  # d phi_in / d z (dz orthogonal to z); 0 without jacobian
    D_OUT_DZ_X, D_OUT_DZ_Y, D_OUT_DZ_Z = 6, 7, 8  # d phi_out / d z
    D_IN_DGAMMA, D_OUT_DGAMMA = 9, 10  # d phi / d gamma


SLOTS = len(Slot)
#: the slices of ``out`` holding d phi_in / dz and d phi_out / dz
D_IN_DZ = slice(Slot.D_IN_DZ_X, Slot.D_IN_DZ_Z + 1)
D_OUT_DZ = slice(Slot.D_OUT_DZ_X, Slot.D_OUT_DZ_Z + 1)


def crossing_row(z, s, r, pole, i, gamma, equatorial, polar, jacobian, out):
    """Crossings of row ``i`` at the axis z: the fast method of `_crossings` on scalars, into ``out`` (`Slot`).

    z (3,) unit spin axis; s, r, pole (M, 3) Sun direction, position (m), pole of date (EME2000;
    trusted: unit s, pole, r outside the ellipsoid); gamma (rad); ``equatorial``, ``polar``:
    the horizon ellipsoid's semi-axes (m, `horizon_radii`); ``jacobian`` False leaves the
    derivative slots 0.  ``out[Slot.CONVERGED]`` is 0.0 where the beam misses the Earth or the
    spherical start fails: `horizon_crossings` (the quartic) then decides.  Plain Python source
    of `CROSSING_KERNEL` (floats as float64, ``math`` from ``gtoattitude._jit``).
    """
    for k in range(SLOTS):
        out[k] = 0.0
    a = equatorial
    ratio = equatorial / polar
    p0, p1, p2 = pole[i, 0], pole[i, 1], pole[i, 2]
    z0, z1, z2 = z[0], z[1], z[2]
    s0, s1, s2 = s[i, 0], s[i, 1], s[i, 2]
    r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
    # scan frame e_1 = unit(s - (s.z) z) (phase 0 towards the Sun), e_2 = z x e_1
    sz = s0 * z0 + s1 * z1 + s2 * z2
    m0, m1, m2 = s0 - sz * z0, s1 - sz * z1, s2 - sz * z2
    norm_m = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    if norm_m == 0.0:
        return
    e10, e11, e12 = m0 / norm_m, m1 / norm_m, m2 / norm_m
    e20, e21, e22 = z1 * e12 - z2 * e11, z2 * e10 - z0 * e12, z0 * e11 - z1 * e10
    cg, sg = math.cos(gamma), math.sin(gamma)
    # columns of u(phi) = U (1, cos phi, sin phi), scaled along the pole by a'/b' (`_scaled`)
    cols = np.empty((3, 3))
    columns = ((cg * z0, cg * z1, cg * z2), (sg * e10, sg * e11, sg * e12), (sg * e20, sg * e21, sg * e22))
    for j in range(3):
        x0, x1, x2 = columns[j]
        c = (ratio - 1.0) * (x0 * p0 + x1 * p1 + x2 * p2)
        cols[j, 0], cols[j, 1], cols[j, 2] = x0 + c * p0, x1 + c * p1, x2 + c * p2
    c = (ratio - 1.0) * (r0 * p0 + r1 * p1 + r2 * p2)
    rs0, rs1, rs2 = r0 + c * p0, r1 + c * p1, r2 + c * p2
    # Q = U'^T K U', K = (|r'|^2 - a'^2) I - r' r'^T; f(phi) = a0 + a1 c + b1 s + a2 c2 + b2 s2
    kappa = rs0 * rs0 + rs1 * rs1 + rs2 * rs2 - a * a
    proj = np.empty(3)
    for j in range(3):
        proj[j] = rs0 * cols[j, 0] + rs1 * cols[j, 1] + rs2 * cols[j, 2]
    Q = np.empty((3, 3))
    for j in range(3):
        for k in range(3):
            Q[j, k] = kappa * (cols[j, 0] * cols[k, 0] + cols[j, 1] * cols[k, 1] + cols[j, 2] * cols[k, 2]) \
                - proj[j] * proj[k]
    a0 = Q[0, 0] + 0.5 * (Q[1, 1] + Q[2, 2])
    a1, b1, a2, b2 = 2.0 * Q[0, 1], 2.0 * Q[0, 2], 0.5 * (Q[1, 1] - Q[2, 2]), Q[1, 2]
    # spherical start psi -+ w/2 (`_spherical_start`)
    dist = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    n0, n1, n2 = -r0 / dist, -r1 / dist, -r2 / dist
    cos_eta = z0 * n0 + z1 * n1 + z2 * n2
    denom = sg * math.sqrt(max(1.0 - cos_eta * cos_eta, 0.0))
    if denom <= 0.0:
        return
    ad = a / dist
    c_half = (math.sqrt(max(1.0 - ad * ad, 0.0)) - cg * cos_eta) / denom
    if not -1.0 < c_half < 1.0:
        return
    psi = math.atan2(n0 * e20 + n1 * e21 + n2 * e22, n0 * e10 + n1 * e11 + n2 * e12)
    half = math.acos(c_half)
    phases = np.empty(2)
    slopes = np.empty(2)
    for q in range(2):
        phi = psi - half if q == 0 else psi + half
        step = math.inf
        for _ in range(_FAST_STEPS):  # Newton on f (`_polish`)
            c1, s1_, c2, s2_ = math.cos(phi), math.sin(phi), math.cos(2.0 * phi), math.sin(2.0 * phi)
            f = a0 + a1 * c1 + b1 * s1_ + a2 * c2 + b2 * s2_
            df = -a1 * s1_ + b1 * c1 - 2.0 * a2 * s2_ + 2.0 * b2 * c2
            if df == 0.0:
                return
            step = f / df
            phi -= step
        c1, s1_ = math.cos(phi), math.sin(phi)
        df = -a1 * s1_ + b1 * c1 - 2.0 * a2 * math.sin(2.0 * phi) + 2.0 * b2 * math.cos(2.0 * phi)
        front = proj[0] + proj[1] * c1 + proj[2] * s1_ < 0.0
        if abs(step) >= _FAST_CONVERGED or not front:
            return
        phases[q] = phi % (2.0 * math.pi)
        slopes[q] = df
    if not (slopes[0] < 0.0 < slopes[1]):  # Earth-in: f falls through 0; Earth-out: f rises
        return
    x = phases[1] - phases[0]  # x - 2 pi round_half_even(x / 2 pi): the chord wrapped to [-pi, pi]
    if abs(x - 2.0 * math.pi * np.round(x / (2.0 * math.pi))) <= _FAST_CONVERGED:
        return
    out[Slot.CONVERGED], out[Slot.PHASE_IN], out[Slot.PHASE_OUT] = 1.0, phases[0], phases[1]
    if not jacobian:
        return
    for q in range(2):  # d phi / dx = -(df/dx) / (df/dphi), df/dx = 2 g . du/dx with g = S K u'
        c, sn = math.cos(phases[q]), math.sin(phases[q])
        u0 = cg * z0 + sg * c * e10 + sg * sn * e20
        u1 = cg * z1 + sg * c * e11 + sg * sn * e21
        u2 = cg * z2 + sg * c * e12 + sg * sn * e22
        cu = (ratio - 1.0) * (u0 * p0 + u1 * p1 + u2 * p2)
        u0, u1, u2 = u0 + cu * p0, u1 + cu * p1, u2 + cu * p2
        ru = rs0 * u0 + rs1 * u1 + rs2 * u2
        g0, g1, g2 = kappa * u0 - ru * rs0, kappa * u1 - ru * rs1, kappa * u2 - ru * rs2
        cgs = (ratio - 1.0) * (g0 * p0 + g1 * p1 + g2 * p2)
        g0, g1, g2 = g0 + cgs * p0, g1 + cgs * p1, g2 + cgs * p2
        df_dphi = 2.0 * sg * (g0 * (-sn * e10 + c * e20) + g1 * (-sn * e11 + c * e21) + g2 * (-sn * e12 + c * e22))
        df_dgamma = 2.0 * (g0 * (-sg * z0 + cg * c * e10 + cg * sn * e20)
                           + g1 * (-sg * z1 + cg * c * e11 + cg * sn * e21)
                           + g2 * (-sg * z2 + cg * c * e12 + cg * sn * e22))
        # g^T De_1 = -[(g.z) s + (s.z)(g - (g.e_1) e_1)] / |m|   (dz orthogonal to z)
        hz, he = g0 * z0 + g1 * z1 + g2 * z2, g0 * e10 + g1 * e11 + g2 * e12
        dg0 = -hz / norm_m * s0 - sz / norm_m * g0 + sz * he / norm_m * e10
        dg1 = -hz / norm_m * s1 - sz / norm_m * g1 + sz * he / norm_m * e11
        dg2 = -hz / norm_m * s2 - sz / norm_m * g2 + sz * he / norm_m * e12
        # g^T De_2 = -(g x e_1) + (g x z)^T De_1
        x0, x1, x2 = g1 * e12 - g2 * e11, g2 * e10 - g0 * e12, g0 * e11 - g1 * e10
        h0, h1, h2 = g1 * z2 - g2 * z1, g2 * z0 - g0 * z2, g0 * z1 - g1 * z0
        hz, he = h0 * z0 + h1 * z1 + h2 * z2, h0 * e10 + h1 * e11 + h2 * e12
        de0 = -x0 + (-hz / norm_m * s0 - sz / norm_m * h0 + sz * he / norm_m * e10)
        de1 = -x1 + (-hz / norm_m * s1 - sz / norm_m * h1 + sz * he / norm_m * e11)
        de2 = -x2 + (-hz / norm_m * s2 - sz / norm_m * h2 + sz * he / norm_m * e12)
        base = Slot.D_IN_DZ_X if q == 0 else Slot.D_OUT_DZ_X
        out[base] = -(2.0 * cg * g0 + 2.0 * sg * c * dg0 + 2.0 * sg * sn * de0) / df_dphi
        out[base + 1] = -(2.0 * cg * g1 + 2.0 * sg * c * dg1 + 2.0 * sg * sn * de1) / df_dphi
        out[base + 2] = -(2.0 * cg * g2 + 2.0 * sg * c * dg2 + 2.0 * sg * sn * de2) / df_dphi
        out[Slot.D_IN_DGAMMA if q == 0 else Slot.D_OUT_DGAMMA] = -df_dgamma / df_dphi


CROSSING_THRESHOLD = 500  # rows (of the measurement set a filter is built for) from which "auto" compiles
# `crossing_row`: ~160 us a call as plain Python (~3 us compiled), a filter calls it ~7 times a row (the UKF's
# sigma points), against ~0.5 s of loading from numba's cache (scripts/bench_filter.py)
#: `crossing_row`, compiled (for the argument types of the call) or run as plain Python
CROSSING_KERNEL = Kernel(crossing_row, threshold=CROSSING_THRESHOLD)
