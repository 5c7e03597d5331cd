"""Reorientation of a spinner's axis by axial-thruster pulses: rhumb-line and great-circle sequences.

An axial thruster of force F at a lever arm l from the spin axis gives a torque F l normal to
z, fixed in the body, so it turns with the spin.  A pulse of duration Dt centred at spin phase
psi sweeps the torque through omega Dt and adds the angular impulse

    |Delta H| = F l Integral cos(omega t) dt = (2 F l / omega) sin(omega Dt / 2)
              = F l Dt sinc(omega Dt / 2)                                          (1)

along the torque direction at the pulse centre (sinc x = sin x / x); the axis (H direction)
precesses towards it by delta = atan(|Delta H| / H) (Wertz, *Spacecraft Attitude
Determination and Control*, Sect. 19.3, where delta ~ F l Dt / H for a short pulse).  The tests
check (1) against a rigid-body integration of one pulse to 1 %.

The firing phase psi is measured from the Sun pulse: the torque direction at the pulse centre
is t = cos(psi) s_perp + sin(psi) (z x s_perp), s_perp the unit projection of the Sun
direction s normal to z (psi = 0 pushes the axis towards the Sun).  In Sun-polar coordinates
(theta = Sun aspect angle, lambda = longitude about s) with e_theta, e_lambda the unit
tangents, t = -cos(psi) e_theta - sin(psi) e_lambda, so a *constant* phase keeps a constant
angle to the Sun meridian: the path is a rhumb line (loxodrome) of that sphere,

    d lambda / d M = tan(psi),   M = ln tan(theta / 2),   length L = |Delta theta / cos psi|   (2)

(|cos psi| -> 0: L = sin(theta) |Delta lambda|; e.g. Bowring, *Survey Review* 27, 1984, for
the loxodrome).  A great circle is shorter (its length is the angle between the end axes) but
needs a new phase for every pulse (:func:`great_circle_phases`).

Symbols: z (..., 3) unit axis, s Sun unit vector, psi rad, delta rad per pulse, F N, l m,
Dt s, omega rad/s, H N m s, Isp s.  Frame: EME2000.  The Sun direction is held at its value at
the manoeuvre epoch (it moves 0.04 deg per hour).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .._jit import Kernel, helper
from .._jit import kernel_math as math  # math with float64 results on the plain path (_jit)
from .._validation import choice, in_range, non_negative, positive, unit_vectors
from ..constants import G0
from ..models.vectors import angle_between

PATHS = ("rhumb", "great-circle")


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def sun_polar(z, sun) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sun aspect theta, longitude lambda about the Sun, and the tangents e_theta, e_lambda at z.

    The longitude is measured about ``sun`` from the projection of EME2000 Z (or X when the
    Sun is within 1e-6 rad of the pole), so it only serves for differences.
    """
    z = np.asarray(z, dtype=float)
    s = np.asarray(sun, dtype=float)
    ref = np.where(np.abs(s[..., 2:3]) < 1.0 - 1e-12, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    p = _unit(ref - np.sum(ref * s, axis=-1, keepdims=True) * s)
    q = np.cross(s, p)
    cos_t = np.sum(z * s, axis=-1)
    perp = z - cos_t[..., None] * s
    theta = np.arctan2(np.linalg.norm(perp, axis=-1), cos_t)
    lam = np.arctan2(np.sum(z * q, axis=-1), np.sum(z * p, axis=-1))
    rho = _unit(perp)
    e_theta = np.cos(theta)[..., None] * rho - np.sin(theta)[..., None] * s
    e_lambda = np.cross(z, e_theta)
    return theta, lam, e_theta, e_lambda


def torque_direction(z, sun, psi) -> np.ndarray:
    """Inertial torque direction (..., 3) of a pulse at firing phase ``psi`` from the Sun pulse."""
    _, _, e_theta, e_lambda = sun_polar(z, sun)
    psi = np.asarray(psi, dtype=float)[..., None]
    return -np.cos(psi) * e_theta - np.sin(psi) * e_lambda


def rhumb_line(z1, z2, sun) -> tuple[float, float]:
    """Constant firing phase psi and length L (rad) of the rhumb line from z1 to z2, Eq. (2)."""
    th1, la1, _, _ = sun_polar(z1, sun)
    th2, la2, _, _ = sun_polar(z2, sun)
    d_lam = float(np.angle(np.exp(1j * (la2 - la1))))
    d_m = float(np.log(np.tan(th2 / 2.0)) - np.log(np.tan(th1 / 2.0)))
    # direction in the (M, lambda) plane is (-cos psi, -sin psi)
    psi = float(np.arctan2(-d_lam, -d_m))
    if abs(np.cos(psi)) > 1e-9:
        length = abs(float(th2 - th1) / np.cos(psi))
    else:
        length = float(np.sin(th1)) * abs(d_lam)
    return psi, length


def great_circle_phases(z1, z2, sun, n_pulses: int) -> np.ndarray:
    """Firing phases (n_pulses,) of a great-circle sequence of equal steps from z1 to z2.

    Pulse k starts at the k-th of n_pulses + 1 equally spaced points of the arc and pushes along
    the arc's tangent there; its phase is the angle of that tangent from the Sun meridian.
    """
    angle = float(angle_between(z1, z2))
    axis = _unit(np.cross(z1, z2))
    s = np.linspace(0.0, angle, n_pulses + 1)[:-1, None]
    z = np.cos(s) * z1 + np.sin(s) * np.cross(axis, z1)
    tangent = np.cross(axis, z)
    _, _, e_theta, e_lambda = sun_polar(z, sun)
    return np.arctan2(-np.sum(tangent * e_lambda, axis=-1), -np.sum(tangent * e_theta, axis=-1))


def precession_per_pulse(thrust, lever_arm, pulse_width, spin_rate, angular_momentum) -> np.ndarray:
    """Precession angle delta = atan(F l Dt sinc(omega Dt / 2) / H) of one pulse, rad, Eq. (1)."""
    half = 0.5 * np.asarray(spin_rate) * np.asarray(pulse_width)
    impulse = np.asarray(thrust) * np.asarray(lever_arm) * np.asarray(pulse_width) * np.sinc(half / np.pi)
    return np.arctan(impulse / np.asarray(angular_momentum))


def apply_pulses(z0, sun, phases, deltas) -> np.ndarray:
    """Axes after each of k pulses: z <- cos(delta) z + sin(delta) t(z, psi).

    Parameters
    ----------
    z0 : array_like (..., 3)
        Start axes (an ensemble broadcasts).
    sun : array_like (3,)
    phases, deltas : array_like (..., k) or (k,)
        Firing phase and precession angle of each pulse, rad.

    Returns
    -------
    ndarray (..., k + 1, 3): the start axis and the axis after each pulse.
    """
    z = np.asarray(z0, dtype=float)
    phases, deltas = np.asarray(phases, dtype=float), np.asarray(deltas, dtype=float)
    k = phases.shape[-1]
    out = np.empty(np.broadcast_shapes(z.shape[:-1], phases.shape[:-1], deltas.shape[:-1]) + (k + 1, 3))
    out[..., 0, :] = z
    for j in range(k):
        t = torque_direction(z, sun, phases[..., j])
        d = deltas[..., j][..., None]
        z = _unit(np.cos(d) * z + np.sin(d) * t)
        out[..., j + 1, :] = z
    return out


@helper
def _pulse(x, y, z, s0, s1, s2, psi, delta):
    """The unit axis (x, y, z) after one pulse of :func:`apply_pulses` (phase ``psi``, precession ``delta``).

    Uses cos(theta) = z . s, sin(theta) = |z - (z . s) s| and e_lambda = s x rho, which equal
    ``sun_polar``'s for unit z (tests/firing/test_reorientation.py compares the two).
    """
    c = x * s0 + y * s1 + z * s2
    p0, p1, p2 = x - c * s0, y - c * s1, z - c * s2
    pn = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    r0, r1, r2 = p0 / pn, p1 / pn, p2 / pn
    # e_theta = cos(theta) rho - sin(theta) s;  e_lambda = s x rho
    t0, t1, t2 = c * r0 - pn * s0, c * r1 - pn * s1, c * r2 - pn * s2
    l0, l1, l2 = s1 * r2 - s2 * r1, s2 * r0 - s0 * r2, s0 * r1 - s1 * r0
    cp, sp = math.cos(psi), math.sin(psi)
    cd, sd = math.cos(delta), math.sin(delta)
    # z <- cos(delta) z + sin(delta) (-cos(psi) e_theta - sin(psi) e_lambda)
    x = cd * x - sd * (cp * t0 + sp * l0)
    y = cd * y - sd * (cp * t1 + sp * l1)
    z = cd * z - sd * (cp * t2 + sp * l2)
    norm = math.sqrt(x * x + y * y + z * z)
    return x / norm, y / norm, z / norm


def _pulse_end_kernel(z0, sun, phases, deltas, out):
    """:func:`apply_pulses` returning only the end axes (``out`` (n, 3)), one loop (`PULSE_END_KERNEL`)."""
    s0, s1, s2 = sun[0], sun[1], sun[2]
    n, k = phases.shape
    for m in range(n):
        x, y, z = z0[m, 0], z0[m, 1], z0[m, 2]
        for j in range(k):
            x, y, z = _pulse(x, y, z, s0, s1, s2, phases[m, j], deltas[m, j])
        out[m, 0], out[m, 1], out[m, 2] = x, y, z
    return out


def _pulse_axes_kernel(z0, sun, phases, deltas, out):
    """:func:`apply_pulses` of one axis z0 (3,): the start and every axis after a pulse (``out`` (k + 1, 3))."""
    s0, s1, s2 = sun[0], sun[1], sun[2]
    x, y, z = z0[0], z0[1], z0[2]
    out[0, 0], out[0, 1], out[0, 2] = x, y, z
    for j in range(phases.shape[0]):
        x, y, z = _pulse(x, y, z, s0, s1, s2, phases[j], deltas[j])
        out[j + 1, 0], out[j + 1, 1], out[j + 1, 2] = x, y, z
    return out


PULSE_END_THRESHOLD = 50_000  # pulses (members x pulses of the call) from which "auto" compiles the loops: ~10 us a
# pulse as plain Python (~0.5 s) against ~0.5 s of loading from numba's cache
#: `_pulse_end_kernel`, compiled (for the argument types of the call) or run as plain Python
PULSE_END_KERNEL = Kernel(_pulse_end_kernel, threshold=PULSE_END_THRESHOLD)
#: `_pulse_axes_kernel`, likewise (a planned sequence: one axis, every pulse)
PULSE_AXES_KERNEL = Kernel(_pulse_axes_kernel, threshold=PULSE_END_THRESHOLD)


def pulse_ends(z0, sun, phases, deltas) -> np.ndarray:
    """End axes (n, 3) of :func:`apply_pulses` for n members (``phases``, ``deltas`` (n, k); `PULSE_END_KERNEL`)."""
    phases = np.ascontiguousarray(phases, dtype=float)
    deltas = np.ascontiguousarray(np.broadcast_to(deltas, phases.shape), dtype=float)
    z0 = np.ascontiguousarray(np.broadcast_to(z0, (phases.shape[0], 3)), dtype=float)
    return PULSE_END_KERNEL(phases.size, z0, np.ascontiguousarray(sun, dtype=float), phases, deltas,
                            np.empty_like(z0))


def pulse_axes(z0, sun, phases, deltas) -> np.ndarray:
    """:func:`apply_pulses` of one unit axis ``z0`` (3,) and k pulses (``phases``, ``deltas`` (k,)): (k + 1, 3)."""
    phases = np.ascontiguousarray(phases, dtype=float)
    deltas = np.ascontiguousarray(np.broadcast_to(deltas, phases.shape), dtype=float)
    return PULSE_AXES_KERNEL(phases.size, np.ascontiguousarray(z0, dtype=float), np.ascontiguousarray(sun, dtype=float),
                             phases, deltas, np.empty((phases.size + 1, 3)))


@dataclass(frozen=True, slots=True)
class Thrusters:
    """The axial thrusters and the spinner they turn.

    Parameters
    ----------
    thrust : float, N, > 0
    lever_arm : float, m, > 0
        Distance of the thrust line from the spin axis.
    isp : float, s, > 0
        Specific impulse.
    angular_momentum : float, N m s, > 0
    spin_rate : float, rad/s, > 0
    max_pulse_angle : float, rad, in (0, pi]
        Longest pulse as a spin angle (the sinc loss of Eq. 1 grows with it).
    thrust_axis : {+1.0, -1.0}
        Direction of the thrust along the body spin axis: +1 pushes the satellite along +z
        (the side the apogee motor pushes), -1 along -z.  The thruster sits at the lever arm
        from the axis, fires parallel to it (so its torque is F l normal to z, Eq. 1) and the
        translation it gives is along +-z (:func:`pulse_impulses`).
    """

    thrust: float
    lever_arm: float
    isp: float
    angular_momentum: float
    spin_rate: float
    max_pulse_angle: float = np.radians(60.0)
    thrust_axis: float = 1.0

    def __post_init__(self):
        positive("thrust", self.thrust, unit="N")
        positive("lever_arm", self.lever_arm, unit="m")
        positive("isp", self.isp, unit="s")
        positive("angular_momentum", self.angular_momentum, unit="N m s")
        positive("spin_rate", self.spin_rate, unit="rad/s")
        in_range("max_pulse_angle", self.max_pulse_angle, 0.0, np.pi, low_inclusive=False, unit="rad")
        if self.thrust_axis not in (1.0, -1.0):
            raise ValueError(f"thrust_axis must be +1 or -1 (thrust along +z or -z), got {self.thrust_axis!r}")

    @property
    def spin_period(self) -> float:
        """2 pi / omega, s."""
        return float(2.0 * np.pi / self.spin_rate)

    def pulse_width_for(self, delta) -> np.ndarray:
        """Pulse duration Dt (s) giving precession ``delta``: Eq. (1) inverted, Dt = (2/omega) asin(omega H tan(delta) / (2 F l))."""
        x = self.spin_rate * self.angular_momentum * np.tan(delta) / (2.0 * self.thrust * self.lever_arm)
        return 2.0 / self.spin_rate * np.arcsin(np.clip(x, 0.0, 1.0))


@dataclass(frozen=True, slots=True)
class PulseSequence:
    """A planned reorientation: one pulse per spin revolution, equal steps.

    Parameters
    ----------
    path : {"rhumb", "great-circle"}
    start, target : ndarray (3,)
    phases : ndarray (n,), rad
        Firing phase of every pulse from the Sun pulse (constant for a rhumb line).
    delta : float, rad
        Precession per pulse (L / n).
    pulse_width : float, s
    length : float, rad
        Path length L.
    axes : ndarray (n + 1, 3)
        Planned axis before the first and after every pulse.
    n_pulses : int
    duration : float, s
        (n - 1) spin periods + one pulse width.
    propellant : float, kg
        n F Dt / (Isp g0).
    """

    path: str
    start: np.ndarray
    target: np.ndarray
    phases: np.ndarray
    delta: float
    pulse_width: float
    length: float
    axes: np.ndarray
    n_pulses: int
    duration: float
    propellant: float


MAX_PULSES = 100_000
"""Most pulses of one reorientation: ~17 h of pulsing at 100 rpm, 15 times a 20 deg slew of a 2 t
spinner with 20 N thrusters (~7000 pulses); more means mistyped thrusters, refused before planning."""


def plan_sequence(start, target, sun, thrusters: Thrusters, path: str = "rhumb") -> PulseSequence:
    """Pulse sequence taking the axis from ``start`` to ``target``.

    The number of pulses is the smallest n with L / n <= delta(max pulse); the pulse is then
    shortened so that n equal steps cover L exactly.

    Raises
    ------
    ValueError
        For an unknown path, a start or target within 1e-6 rad of the Sun line (Sun-relative
        phase undefined), start = target, or more than `MAX_PULSES` pulses.
    """
    choice("path", path, PATHS)
    z1, z2, s = unit_vectors("start", start), unit_vectors("target", target), unit_vectors("sun", sun)
    for name, z in (("start", z1), ("target", z2)):
        if angle_between(z, s) < 1e-6 or angle_between(z, -s) < 1e-6:
            raise ValueError(f"{name} axis is along the Sun line (aspect 0 or 180 deg): the firing phase is undefined")
    if angle_between(z1, z2) < 1e-12:
        raise ValueError("start and target axes coincide: nothing to reorient")
    t = thrusters
    delta_max = float(precession_per_pulse(t.thrust, t.lever_arm, t.max_pulse_angle / t.spin_rate, t.spin_rate,
                                           t.angular_momentum))
    psi, length = rhumb_line(z1, z2, s) if path == "rhumb" else (None, float(angle_between(z1, z2)))
    n = max(1, int(np.ceil(length / delta_max - 1e-12)))
    if n > MAX_PULSES:
        raise ValueError(f"the reorientation of {np.degrees(length):.3f} deg needs {n} pulses, more than the "
                         f"{MAX_PULSES} allowed ({np.degrees(delta_max):.3g} deg per pulse at thrust {t.thrust:g} N): "
                         "check the thrusters' thrust_N, lever arm and max pulse angle")
    phases = np.full(n, psi) if path == "rhumb" else great_circle_phases(z1, z2, s, n)
    delta = length / n
    width = float(t.pulse_width_for(delta))
    axes = pulse_axes(z1, s, phases, np.full(n, delta))
    return PulseSequence(path=path, start=z1, target=z2, phases=phases, delta=delta, pulse_width=width, length=length,
                         axes=axes, n_pulses=n, duration=(n - 1) * t.spin_period + width,
                         propellant=n * t.thrust * width / (t.isp * G0))


def pulse_impulses(seq: PulseSequence, thrusters: Thrusters) -> np.ndarray:
    """Linear impulse of every pulse of ``seq``, N s, EME2000, shape (n, 3).

    An axial thruster pushes along +-z of the body (``Thrusters.thrust_axis``), which is the
    spin axis (no nutation): its thrust does not turn with the spin, so averaging it over the
    pulse's spin arc leaves it along the axis as the axis moves during the pulse.  The axis
    turns from ``axes[k]`` to ``axes[k + 1]`` symmetrically about the pulse centre (the torque
    of Eq. (1) is even in time about it), so the mean axis over the pulse is along their
    bisector, shorter by the mean of cos(angle from it) <= 1 - O(delta^2 / 24) (3e-5 for a
    2-deg step, neglected):

        J_k = sigma F Dt (axes[k] + axes[k + 1]) / |axes[k] + axes[k + 1]|,   sigma = thrust_axis.

    tests/firing/test_reorientation.py integrates thrust and torque over each pulse's arc.
    """
    mid = seq.axes[:-1] + seq.axes[1:]
    mid = mid / np.linalg.norm(mid, axis=1, keepdims=True)
    return thrusters.thrust_axis * thrusters.thrust * seq.pulse_width * mid


def net_delta_v(seq: PulseSequence, thrusters: Thrusters, mass: float) -> np.ndarray:
    """Velocity change (3,) of the satellite from all pulses of ``seq``, m/s, EME2000: sum_k J_k / m.

    ``mass`` kg > 0, held constant (the propellant ``seq.propellant`` is a small fraction of it).
    """
    positive("mass", mass, unit="kg")
    return pulse_impulses(seq, thrusters).sum(axis=0) / mass


def impulse_centre(seq: PulseSequence, spin_rate: float) -> float:
    """Mean of the pulse centres, s after the manoeuvre epoch: where the summed impulse is applied.

    Equal pulses, so the impulse-weighted mean time is the plain mean of the centres
    (:func:`pulse_start_times` plus half a width).
    """
    return float(np.mean(pulse_start_times(seq, spin_rate)) + 0.5 * seq.pulse_width)


@dataclass(frozen=True, slots=True)
class ExecutionErrors:
    """1-sigma execution errors of the pulses (Gaussian).

    Parameters
    ----------
    thrust_bias : float, -, >= 0
        Relative thrust-level error common to all pulses (calibration).
    thrust_noise : float, -, >= 0
        Relative thrust error of each pulse, independent pulse to pulse.
    phase_noise : float, rad, >= 0
        Firing-phase error of each pulse (Sun-pulse timing, spin-rate knowledge).
    width_noise : float, -, >= 0
        Relative pulse-width error of each pulse (valve timing).
    """

    thrust_bias: float = 0.0
    thrust_noise: float = 0.0
    phase_noise: float = 0.0
    width_noise: float = 0.0

    def __post_init__(self):
        for name in ("thrust_bias", "thrust_noise", "phase_noise", "width_noise"):
            non_negative(name, getattr(self, name))


#: Samples flown at a time by :func:`dispersed_endpoints` (its memory: ~5 arrays of this x pulses).
ENDPOINT_ROWS = 4096


def dispersed_endpoints(seq: PulseSequence, sun, thrusters: Thrusters, errors: ExecutionErrors, n_samples: int,
                        rng: np.random.Generator, *, rows: int = ENDPOINT_ROWS) -> np.ndarray:
    """End axes (n_samples, 3) of the sequence flown with dispersed execution errors.

    Every pulse of every sample draws its own thrust, width and phase errors (in that order,
    one (n_samples, n_pulses) array each, after one (n_samples,) array of thrust bias).

    The samples are flown ``rows`` at a time, so memory is bounded by ``rows`` x pulses
    whatever ``n_samples``: the three error arrays come one after the other from ``rng``, so
    the start of each in the stream is found by drawing it once in pieces of ``rows`` and
    discarding them (a copy of the generator marks each start), then the pieces are drawn
    again from the copies, flown and kept as end axes.  Drawing an (n, k) array in row
    pieces consumes the stream exactly as one draw, so the results and ``rng``'s final state
    equal those of one unchunked draw (tests/firing/test_reorientation.py); the price is
    drawing the normals twice when ``n_samples > rows``.
    """
    if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
        raise ValueError(f"rows must be an integer >= 1, got {rows!r}")
    n, k = int(n_samples), seq.n_pulses
    bias = errors.thrust_bias * rng.standard_normal(n)
    pieces = [slice(start, min(start + rows, n)) for start in range(0, n, rows)]
    if len(pieces) <= 1:
        return _fly(seq, sun, thrusters, errors, bias, *(rng.standard_normal((n, k)) for _ in range(3)))
    starts = []
    for _ in range(3):  # thrust, width, phase: where each array begins in the stream
        starts.append(copy.deepcopy(rng))
        for piece in pieces:
            rng.standard_normal((piece.stop - piece.start, k))
    ends = np.empty((n, 3))
    for piece in pieces:
        draws = [g.standard_normal((piece.stop - piece.start, k)) for g in starts]
        ends[piece] = _fly(seq, sun, thrusters, errors, bias[piece], *draws)
    return ends


def _fly(seq: PulseSequence, sun, thrusters: Thrusters, errors: ExecutionErrors, bias, e_thrust, e_width, e_phase):
    """End axes (m, 3) of m samples with their thrust bias (m,) and standard-normal pulse errors (m, k) each."""
    t = thrusters
    thrust = t.thrust * (1.0 + bias[:, None] + errors.thrust_noise * e_thrust)
    width = seq.pulse_width * (1.0 + errors.width_noise * e_width)
    phases = seq.phases + errors.phase_noise * e_phase
    deltas = precession_per_pulse(thrust, t.lever_arm, width, t.spin_rate, t.angular_momentum)
    return pulse_ends(seq.start, sun, phases, deltas)


def endpoint_covariance(seq: PulseSequence, thrusters: Thrusters, errors: ExecutionErrors) -> np.ndarray:
    """Linearised (along-path, cross-path) covariance of the end axis, rad^2, shape (2, 2).

    For small steps each pulse adds an along-path error delta (e_F + kappa e_w) and a
    cross-path error delta e_psi (a phase error turns the step), and the bias moves the end
    by L e_bias along the path:

        var_along = L^2 s_bias^2 + n delta^2 (s_F^2 + kappa^2 s_w^2),   var_cross = n delta^2 s_psi^2,

    kappa = d ln(Dt sinc(omega Dt / 2)) / d ln Dt = (omega Dt / 2) cot(omega Dt / 2), from
    Eq. (1).  Valid while the path is short enough for the sphere to be flat (a few degrees).
    """
    x = 0.5 * thrusters.spin_rate * seq.pulse_width
    kappa = x / np.tan(x) if x > 0 else 1.0
    n, d = seq.n_pulses, seq.delta
    along = (seq.length * errors.thrust_bias) ** 2 + n * d * d * (errors.thrust_noise**2 + (kappa * errors.width_noise) ** 2)
    cross = n * d * d * errors.phase_noise**2
    return np.diag([along, cross])


def path_direction_at_end(seq: PulseSequence) -> np.ndarray:
    """Unit tangent (3,) of the planned path at its end (the along-path axis of the endpoint ellipse)."""
    z_prev, z_end = seq.axes[-2], seq.axes[-1]
    # great circle through the last step, tangent at its end
    n = _unit(np.cross(z_prev, z_end))
    return _unit(np.cross(n, z_end))


def pulse_start_times(seq: PulseSequence, spin_rate: float) -> np.ndarray:
    """Start of every pulse, s after the Sun pulse that opens the sequence (the manoeuvre epoch).

    One pulse per spin revolution: pulse k is centred at its phase psi_k (in [0, 2 pi)) after
    the k-th Sun pulse, k T + psi_k / omega with T = 2 pi / omega, and starts half a width
    earlier (the pulse is centred on its phase, Eq. 1).
    """
    positive("spin_rate", spin_rate, unit="rad/s")
    k = np.arange(seq.n_pulses)
    return (2.0 * np.pi * k + np.mod(seq.phases, 2.0 * np.pi)) / spin_rate - 0.5 * seq.pulse_width
