"""Solar radiation pressure (SRP) on a spinning panel body: force, spin-averaged torque, revolution integral.

Face model (Montenbruck & Gill, Satellite Orbits, 2000, Eq. 3.74, here with the inward normal
n of ``PanelBody`` and the photon direction u = -s, s the unit vector to the Sun): a panel of
area A, lit when cos(theta) = u . n > 0, feels

    F = P A cos(theta) [ (1 - rho_s) u + 2 (rho_s cos(theta) + rho_d / 3) n ],        (SRP1)

with P = Phi / c (1 AU / d)^2 the radiation pressure at Sun distance d (Phi = 1361 W m^-2,
``constants.SOLAR_IRRADIANCE_1AU``), rho_s and rho_d the specular and diffuse fractions
(``models/optics.py``; the absorbed one is 1 - rho_s - rho_d), acting at the panel centre R,
torque R x F about the centre of mass.  Panels do not shadow each other (exact for convex
bodies, as the FMF panel model).  Checked against the published force on a diffusely
reflecting sphere, P pi r^2 (1 + 4 rho_d / 9) (Montenbruck & Gill, Sect. 3.4.2), with a
faceted sphere in tests/models/test_solar_pressure.py.

Spin average (frame of ``models/panels.py``: z0 the spin axis, the Sun s = sin(theta_s) x0 +
cos(theta_s) z0, theta_s the Sun aspect angle, y0 = z0 x x0, the body x axis at phase phi
from x0): over the phase, u . n is a first-degree trigonometric polynomial, so the torque of
(SRP1) *without the lit mask* is one of degree <= 4.  Its Fourier coefficients c_m are
exact from ``N_PHASE_SAMPLES`` = 16 uniform samples (FFT); the lit set is one arc
|phi - phi_c| < w0, found in closed form (cos w0 = cos(theta_s) n_z / (sin(theta_s) rho_n),
as for the hyperthermal FMF, ``PanelBody._phase_nodes``), and the average over the spin is

    <f> = c_0 w0 / pi + sum_{m=1..4} 2 sin(m w0) / (pi m) Re(c_m exp(i m phi_c))        (SRP2)

exactly (no truncation; rounding only).  Checked against a brute-force average over 2^19
phases of every panel, to 1e-9 of the largest component, in tests/models/test_solar_pressure.py.
For a body whose spin average is axisymmetric and mirror-symmetric (Box, Cylinder: no
"windmill" faces) only the y0 component survives: the torque is along z x s and the axis
precesses about the Sun line without changing the Sun aspect angle (Delta z . s = 0).

Revolution integral: the Sun direction s and distance are held over the arc (the caller,
``propagator/torques/between_passes.py``, takes them at its middle: the Sun moves 0.04 deg per hour; the
satellite parallax is <= 0.016 deg), the
body torque is then constant while lit, and the angular impulse is tau(theta_s) times

    W = int P(d) nu(t) dt,

nu the visible fraction of the solar disc (``models.sun.shadow_function``, conical with
penumbra), integrated over the arc by the midpoint rule in time with ``N_ORBIT_NODES`` nodes
per revolution (error set by the shadow edges: < one step, T / N_ORBIT_NODES, per edge).

Symbols: P (Pa), A (m^2), theta_s Sun aspect angle (rad), tau torque per unit pressure (m^3),
W pressure impulse (N s m^-2 = Pa s), nu shadow function (-).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import in_range, positive, unit_vectors
from ..constants import AU, SOLAR_IRRADIANCE_1AU, SPEED_OF_LIGHT
from .panels import PanelBody
from .sun import shadow_function

N_PHASE_SAMPLES = 16  # samples per spin for the Fourier coefficients; exact for degree <= 7 (the torque has 4)
MAX_HARMONIC = 4  # degree of the unmasked torque integrand in the spin phase (R, n degree 1, g^2 degree 2)
N_TABLE = 4097  # Sun-aspect nodes of SpinAveragedTable on [0, pi]; interpolation error measured < 1e-6 of max
N_ORBIT_NODES = 2048  # time nodes of the revolution's pressure impulse (step ~19 s for MARECS-A)
PRESSURE_1AU = SOLAR_IRRADIANCE_1AU / SPEED_OF_LIGHT  # Pa, 4.54e-6


def solar_pressure(sun_distance) -> np.ndarray:
    """P = Phi / c (1 AU / d)^2, Pa, for Sun distances d (m, > 0)."""
    d = positive("sun_distance", sun_distance, unit="m")
    return PRESSURE_1AU * (AU / d) ** 2


def _panel_force_and_torque(body: PanelBody, u, normals, centres, trailing: int = 0):
    """(SRP1) per unit pressure for every panel, unmasked: force (m^2) and torque (m^3), (..., n, [m,] 3).

    ``u`` photon direction and ``normals``/``centres`` in the same axes, broadcasting to
    (..., n, [m,] 3); ``trailing`` is the number of axes between the panel axis and xyz.
    """
    g = np.einsum("...i,...i->...", u, normals)
    area, rho_s, rho_d = (v.reshape((-1,) + (1,) * trailing) for v in (body.areas, body.specular, body.diffuse))
    force = area[..., None] * (((1.0 - rho_s) * g)[..., None] * u
                               + (2.0 * g * (rho_s * g + rho_d / 3.0))[..., None] * normals)
    return force, np.cross(centres, force), g


def instantaneous_force_and_torque(body: PanelBody, sun_direction, *, pressure=PRESSURE_1AU):
    """SRP force (N) and torque about the centre of mass (N m) on the lit panels, body axes.

    Parameters
    ----------
    body : PanelBody
    sun_direction : array_like, shape (..., 3)
        Unit vector from the satellite to the Sun, body axes; normalised here.
    pressure : array_like, shape (...), Pa
        P of :func:`solar_pressure` (times the shadow function if needed).

    Returns
    -------
    force, torque : ndarray, shape (..., 3)
    """
    u = -unit_vectors("sun_direction", sun_direction)[..., None, :]
    force, torque, g = _panel_force_and_torque(body, u, body.normals, body.centres)
    lit = (g > 0.0)[..., None]
    p = np.asarray(pressure, dtype=float)[..., None]
    return p * np.sum(np.where(lit, force, 0.0), axis=-2), p * np.sum(np.where(lit, torque, 0.0), axis=-2)


def _rotated(vectors, phi):
    """Body vectors (n, 3) at spin phases phi (m,) in (x0, y0, z0): shape (n, m, 3), Eq. (20) of the paper."""
    c, s = np.cos(phi), np.sin(phi)
    x, y, z = (vectors[:, None, j] for j in range(3))
    return np.stack(np.broadcast_arrays(x * c - y * s, x * s + y * c, z + 0.0 * c), axis=-1)


def spin_averaged_torque(body: PanelBody, sun_aspect, *, pressure=1.0) -> np.ndarray:
    """SRP torque averaged over one spin, N m (m^3 for the default unit pressure), in (x0, y0, z0).

    Parameters
    ----------
    body : PanelBody
        Spinning about its z axis; the optical fractions come from its fields.
    sun_aspect : array_like, shape (...), rad, in [0, pi]
        theta_s, the angle between the spin axis z0 and the Sun direction.
    pressure : array_like, shape (...), Pa

    Returns
    -------
    ndarray, shape (..., 3)
        Components along x0 (towards the Sun, normal to z0), y0 = z0 x x0 and z0; exact arc
        integral (SRP2) of the module notes.
    """
    theta = in_range("sun_aspect", sun_aspect, 0.0, np.pi, unit="rad")
    sin_t = np.where((theta == 0.0) | (theta == np.pi), 0.0, np.sin(theta))
    cos_t = np.cos(theta)
    phi = 2.0 * np.pi * np.arange(N_PHASE_SAMPLES) / N_PHASE_SAMPLES
    normals, centres = _rotated(body.normals, phi), _rotated(body.centres, phi)
    u = -np.stack([sin_t, np.zeros_like(sin_t), cos_t], axis=-1)[..., None, None, :]
    torque = _panel_force_and_torque(body, u, normals, centres, trailing=1)[1]  # (..., n, m, 3)
    coeff = np.fft.rfft(torque, axis=-2)[..., : MAX_HARMONIC + 1, :] / N_PHASE_SAMPLES  # c_m, m = 0..4
    # lit arc: u . n = sin(theta_s) rho_n cos(w) - cos(theta_s) n_z, w = phi + alpha - pi   (SRP2)
    n_x, n_y, n_z = body.normals.T
    rho_n = np.hypot(n_x, n_y)
    den = sin_t[..., None] * rho_n
    num = cos_t[..., None] * n_z
    k = np.divide(num, den, out=np.where(num < 0.0, -2.0, 2.0), where=den > 0.0)
    w0 = np.arccos(np.clip(k, -1.0, 1.0))[..., None]  # (..., n, 1)
    phi_c = (np.pi - np.arctan2(n_y, n_x))[:, None]
    m = np.arange(1, MAX_HARMONIC + 1)
    weights = 2.0 * np.sin(m * w0) / (np.pi * m)  # (..., n, 4)
    harmonics = np.real(coeff[..., 1:, :] * np.exp(1j * m * phi_c)[..., None])  # (..., n, 4, 3)
    mean = np.real(coeff[..., 0, :]) * w0 / np.pi + np.einsum("...nm,...nmj->...nj", weights, harmonics)
    return np.asarray(pressure, dtype=float)[..., None] * mean.sum(axis=-2)


def spin_frame(spin_axis, sun_direction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x0, y0, cos theta_s): x0 the unit component of s normal to z, y0 = z x x0, shapes (..., 3).

    Where s is along z (sin theta_s < 1e-12) any unit x0 normal to z is returned; the
    spin-averaged torque has no x0, y0 components there.
    """
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_direction", sun_direction)
    cos_t = np.clip(np.einsum("...i,...i->...", z, s), -1.0, 1.0)
    perp = s - cos_t[..., None] * z
    norm = np.linalg.norm(perp, axis=-1, keepdims=True)
    helper = np.where(np.abs(z[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    fallback = np.cross(z, helper)
    fallback /= np.linalg.norm(fallback, axis=-1, keepdims=True)
    x0 = np.where(norm > 1e-12, perp / np.where(norm > 1e-12, norm, 1.0), fallback)
    return x0, np.cross(z, x0), cos_t


_TABLES: dict[bytes, np.ndarray] = {}  # `_tabulated`'s values by body content and node count, oldest first
MAX_TABLES = 16


def _tabulated(body: PanelBody, n_nodes: int) -> np.ndarray:
    """``spin_averaged_torque(body, linspace(0, pi, n_nodes))``, read-only, computed once per body content.

    The key is every value the average reads (areas, normals, centres, specular and diffuse
    fractions, as stored by ``PanelBody``) and the node count, so a body with equal fields gets
    the values its own call would give, bit for bit; the last `MAX_TABLES` are kept.
    """
    fields = (body.areas, body.normals, body.centres, body.specular, body.diffuse)
    key = repr((n_nodes, [(f.shape, f.dtype.str) for f in fields])).encode() + b"".join(f.tobytes() for f in fields)
    tau = _TABLES.get(key)
    if tau is None:
        tau = spin_averaged_torque(body, np.linspace(0.0, np.pi, n_nodes))
        tau.setflags(write=False)
        while len(_TABLES) >= MAX_TABLES:
            del _TABLES[next(iter(_TABLES))]
        _TABLES[key] = tau
    return tau


@dataclass(frozen=True, slots=True, eq=False)
class SpinAveragedTable:
    """The spin-averaged SRP torque per unit pressure of one body, tabulated in theta_s for ensembles.

    ``spin_averaged_torque`` on ``N_TABLE`` uniform nodes of [0, pi], linearly interpolated:
    three ``np.interp`` per call instead of the panel x phase sum (scripts/bench_propagate.py).
    Error measured against the exact average in tests/models/test_solar_pressure.py.  The
    nodes' values (0.01-0.25 s of panel x phase sums) are computed once per body and node
    count in a process (`_tabulated`): a scenario built again, by each chunk or command of a
    session, gets the same read-only array.
    """

    body: PanelBody
    n_nodes: int = N_TABLE
    theta: np.ndarray = field(init=False, repr=False)
    tau: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if int(self.n_nodes) != self.n_nodes or self.n_nodes < 3:
            raise ValueError(f"n_nodes must be an integer >= 3, got {self.n_nodes!r}")
        object.__setattr__(self, "theta", np.linspace(0.0, np.pi, int(self.n_nodes)))
        object.__setattr__(self, "tau", _tabulated(self.body, int(self.n_nodes)))

    def torque(self, spin_axis, sun_direction) -> np.ndarray:
        """Inertial spin-averaged torque per unit pressure, m^3, shape (..., 3) (inputs unit vectors)."""
        x0, y0, cos_t = spin_frame(spin_axis, sun_direction)
        theta = np.arccos(cos_t)
        tx, ty, tz = (np.interp(theta, self.theta, self.tau[:, j]) for j in range(3))
        z = np.asarray(spin_axis, dtype=float)
        return tx[..., None] * x0 + ty[..., None] * y0 + tz[..., None] * z


def pressure_impulse(r_nodes, sun, *, period, shadow: str = "conical") -> np.ndarray:
    """W = int P(d) nu dt over one revolution (Pa s) from positions at uniform time nodes.

    Parameters
    ----------
    r_nodes : array_like, shape (..., K, 3), m
        Geocentric positions (EME2000) at K uniform time nodes spanning one period.
    sun : array_like, shape (..., 3), m
        Sun position (``sun.sun_position``), held over the revolution.
    period : array_like, shape (...), s
    shadow : {"conical", "cylindrical"}

    Notes
    -----
    Periodic trapezoidal rule: W = T / K sum_j P(|sun - r_j|) nu(r_j).
    """
    r = np.asarray(r_nodes, dtype=float)
    sun = np.asarray(sun, dtype=float)[..., None, :]
    nu = shadow_function(r, None, shadow, sun=np.broadcast_to(sun, r.shape))
    p = solar_pressure(np.linalg.norm(sun - r, axis=-1))
    return np.asarray(period, dtype=float) * np.mean(p * nu, axis=-1)
