"""Directional stability of a spinning body with internal energy dissipation (the major-axis rule).

A rigid body spinning about a principal axis that loses kinetic energy at constant angular
momentum (flexing structure, propellant slosh, nutation dampers) ends up spinning about its
axis of *maximum* moment of inertia (Likins 1967; Hughes, Spacecraft Attitude Dynamics, 1986,
Sect. 5.2).  A minor-axis spinner (I_z < I_t) is therefore unstable: its nutation angle grows,
roughly exponentially with a time constant tau set by the dissipation, until the body tumbles
end over end about a transverse axis (a "flat spin", as Explorer 1 did).  From then on the
spin-averaged torques of this package, which assume rotation about z, no longer apply.

The nutation growth exp(t / tau) takes tau ln(90 deg / 1 deg) = 4.5 tau from a 1-deg nutation
to a flat spin; tau itself is not predictable from the rigid-body data and must be given.
"""

from __future__ import annotations

import math

from .._validation import positive

NUTATION_START_DEG = 1.0  # nutation angle from which the time to a flat spin is counted


def flat_spin_warning(axial_inertia: float, transverse_inertia: float, nutation_time_constant: float | None = None) -> str | None:
    """A one-line warning for a minor-axis spinner (I_z < I_t), or None for a major-axis one.

    Parameters
    ----------
    axial_inertia, transverse_inertia : float, kg m^2, > 0
        I_z and I_t = (I_x + I_y) / 2.
    nutation_time_constant : float or None, s, > 0
        e-folding time tau of the nutation angle under energy dissipation, if known.
    """
    i_z = float(positive("axial_inertia", axial_inertia, unit="kg m^2"))
    i_t = float(positive("transverse_inertia", transverse_inertia, unit="kg m^2"))
    if i_z >= i_t:
        return None
    text = (f"minor-axis spinner (I_z = {i_z:g} < I_t = {i_t:g} kg m^2): energy dissipation drives it to a flat spin "
            "(rotation about a transverse axis), after which the spin-axis predictions do not hold; ")
    if nutation_time_constant is None:
        return text + "no nutation time constant given, so when is unknown"
    tau = float(positive("nutation_time_constant", nutation_time_constant, unit="s"))
    to_flat = tau * math.log(90.0 / NUTATION_START_DEG)
    return text + (f"the nutation grows e-fold every {tau / 3600:.3g} h, from {NUTATION_START_DEG:g} deg to a flat spin "
                   f"in {to_flat / 3600:.3g} h")
