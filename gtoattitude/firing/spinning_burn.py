"""Pointing error of a spinning apogee-motor burn: thrust misalignment, centre-of-mass offset, residual nutation.

The motor of a spinner fires along the body z axis for a time T with thrust F; the body spins
at omega about z.  Transverse quantities are complex numbers x + i y in the inertial frame whose
axes are the body axes at ignition (z along the angular momentum H = I_z omega).  With
s = exp(i omega T / 2) sinc(omega T / 2) the mean of exp(i omega t) over the burn:

* a thrust misalignment a (rad, transverse components of the thrust direction in the body)
  adds its own rotating transverse thrust, mean a s, and, at the nozzle arm L below the centre
  of mass, a body-fixed torque -i F L a whose angular impulse turns H; the mean H direction
  over the burn moves by k a (1 - s), k = F L / (I_z omega^2);
* a lateral centre-of-mass offset delta (m) from the thrust line gives the torque -i F delta
  and the mean offset F delta (1 - s) / (I_z omega^2);
* a residual nutation n (rad, the body z axis about H at ignition) cones at the inertial
  nutation rate lambda = I_z omega / I_t: mean n exp(i lambda T / 2) sinc(lambda T / 2).

The Delta v direction error is the sum (linear in each cause).  From h(t) = tau (e^{i omega t} - 1)
/ (i omega) for a body-fixed torque tau (Euler's equations with the torque rotating at omega, the
H vector's transverse part), the mean of h over the burn is tau (s - 1) / (i omega).  A rigid-body
integration of the whole burn (tests/propagator/test_spinning_burn.py: Euler's equations,
quaternion kinematics and the integrated thrust direction) agrees with each term to 1 %.
For a long burn (omega T >> 1) the misalignment and nutation terms average out (|s| ~ 2 /
(omega T)) and the centre-of-mass offset leaves F |delta| / (I_z omega^2): the spin is what makes
a solid-motor burn insensitive to these errors.

Validity: constant thrust, mass and inertia during the burn (a solid motor's mass loss changes
I_z by tens of percent: the formula then holds with the mean I_z to the same order), small
angles, axisymmetric body.  Symbols: F N, T s, L m, I_z, I_t kg m^2, omega rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import positive


@dataclass(frozen=True, slots=True)
class SpinningBurn:
    """A solid-motor burn of a spinner.

    Parameters
    ----------
    thrust : float, N, > 0
    duration : float, s, > 0
    nozzle_arm : float, m, > 0
        Distance from the centre of mass to the nozzle throat along -z (the misalignment torque arm).
    axial_inertia, transverse_inertia : float, kg m^2, > 0
    spin_rate : float, rad/s, > 0
    """

    thrust: float
    duration: float
    nozzle_arm: float
    axial_inertia: float
    transverse_inertia: float
    spin_rate: float

    def __post_init__(self):
        for name, unit in (("thrust", "N"), ("duration", "s"), ("nozzle_arm", "m"), ("axial_inertia", "kg m^2"),
                           ("transverse_inertia", "kg m^2"), ("spin_rate", "rad/s")):
            positive(name, getattr(self, name), unit=unit)

    @property
    def spin_mean(self) -> complex:
        """s = mean of exp(i omega t) over the burn."""
        x = 0.5 * self.spin_rate * self.duration
        return complex(np.exp(1j * x) * np.sinc(x / np.pi))

    @property
    def nutation_rate(self) -> float:
        """Inertial nutation rate lambda = I_z omega / I_t, rad/s."""
        return self.axial_inertia * self.spin_rate / self.transverse_inertia

    @property
    def torque_factor(self) -> float:
        """1 / (I_z omega^2), rad per N m of body-fixed torque (mean offset of H over a long burn)."""
        return 1.0 / (self.axial_inertia * self.spin_rate**2)

    @property
    def misalignment_gain(self) -> complex:
        """e / a for a thrust misalignment: s + k (1 - s), k = F L / (I_z omega^2)."""
        s = self.spin_mean
        return s + self.thrust * self.nozzle_arm * self.torque_factor * (1.0 - s)

    @property
    def com_offset_gain(self) -> complex:
        """e / delta for a lateral centre-of-mass offset, rad/m: F (1 - s) / (I_z omega^2)."""
        return self.thrust * self.torque_factor * (1.0 - self.spin_mean)

    @property
    def nutation_gain(self) -> complex:
        """e / n for a residual nutation: exp(i lambda T / 2) sinc(lambda T / 2)."""
        x = 0.5 * self.nutation_rate * self.duration
        return complex(np.exp(1j * x) * np.sinc(x / np.pi))


def burn_pointing_error(burn: SpinningBurn, *, misalignment=0.0, com_offset=0.0, nutation=0.0) -> np.ndarray:
    """Delta v direction error (..., 2), rad, of the burn for the given transverse errors (complex or (..., 2)).

    Parameters
    ----------
    burn : SpinningBurn
    misalignment : complex array or array (..., 2), rad
        Transverse thrust-direction components in the body at ignition.
    com_offset : complex array or array (..., 2), m
        Lateral position of the thrust line relative to the centre of mass.
    nutation : complex array or array (..., 2), rad
        Transverse position of the body z axis relative to H at ignition.

    Returns
    -------
    ndarray (..., 2)
        Components along the body x and y axes at ignition (an inertial frame).
    """
    def as_complex(x):
        x = np.asarray(x)
        return x[..., 0] + 1j * x[..., 1] if x.ndim and x.shape[-1] == 2 and not np.iscomplexobj(x) else x

    e = (burn.misalignment_gain * as_complex(misalignment) + burn.com_offset_gain * as_complex(com_offset)
         + burn.nutation_gain * as_complex(nutation))
    e = np.asarray(e, dtype=complex)
    return np.stack([e.real, e.imag], axis=-1)
