"""The propagation model: everything the revolution loop needs besides the ensemble's state.

Body coefficients (C0..C3 of Eq. 43), the atmosphere, the density multiplier and variability,
the kick and drag-decay methods, the re-entry altitude, J2 on/off and mu; scalars or
per-member arrays of shape (N,).  Validated once here (and the per-member lengths once per
run by :func:`check_member_arrays`); the loop trusts them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import choice, in_range, positive
from ...constants import MU_EARTH
from ...models.generic_torque import TorqueCoefficients
from ...models.variability import DensityVariability
from ..torques.between_passes import TorqueModel

KICK_METHODS = ("asymptotic", "quadrature")
DRAG_METHODS = ("king-hele", "quadrature")
DENSITY_SAMPLING = ("member", "reference")


@dataclass(frozen=True, slots=True)
class PropagationModel:
    """Everything but the state: body coefficients, atmosphere, options (per-member arrays allowed).

    Parameters
    ----------
    coefficients : TorqueCoefficients
        C0..C3 of Eq. (43), m^3; fields scalar or shape (N,) (one set per member).
    atmosphere : DensityModel
        Any object with ``density_and_scale_height(altitude, *, latitude, longitude, epoch)``;
        one with per-member indices (``n_members`` = N and ``take(members)``, as
        ``NRLMSISAtmosphere.with_member_indices``) gives each member its own space weather.
    density_multiplier : float or ndarray (N,), > 0
        Constant factor on the model density (per member for dispersions).
    variability : DensityVariability or None
        Pass-to-pass factor; None for f = 1.
    kick_method : {"asymptotic", "quadrature"}
    reentry_altitude : float, m, >= 0
        A member whose actual perigee altitude is below this stops (status REENTERED).
    j2 : bool
        Apply the J2 secular drift between passes and the mean-to-osculating conversion; if
        False the orbit is two-body and mean = osculating.
    ballistic_coefficient : float or ndarray (N,), m^2/kg, optional
        C_D A / m for the drag decay of a and e; None for no decay.
    drag_method : {"king-hele", "quadrature"}
    density_sampling : {"member", "reference"}
        "member": the atmosphere is evaluated at every distinct perigee.  "reference": once
        per pass at the median perigee of the active members, each member scaled by
        exp(-(h - h_ref)/H_ref) (for dispersed NRLMSIS ensembles; error grows with the
        spread of the perigees).
    mu : float, m^3 s^-2
    luni_solar : bool
        Also apply the Sun and Moon third-body perturbations of the mean elements between
        passes (``luni_solar.next_perigee``; epochs 1950-2050).  Needs ``j2``.
    co_rotation : bool
        True (default): the atmosphere rotates with the Earth (``co_rotation.EARTH_ROTATION``);
        the kick takes the flow relative to the air and the drag decay King-Hele's factor F
        (``drag_decay.king_hele_rotation_factor``).  False: a non-rotating atmosphere (the paper).
    torques : TorqueModel or None
        Environmental torques over the arc before each pass (``propagator/torques/between_passes.py``);
        None for none (and no ``spin_rate`` record).
    orbit_map : OrbitMap or None
        Members' orbits as a nominal orbit plus a map per pass (``propagator/loop/orbit_map.py``:
        an ``OrbitMap`` built for this model's mu, j2 and luni_solar; needs no drag decay); None: each
        member's orbit stepped exactly.
    """

    coefficients: TorqueCoefficients
    atmosphere: object
    density_multiplier: float | np.ndarray = 1.0
    variability: DensityVariability | None = None
    kick_method: str = "asymptotic"
    reentry_altitude: float = 100e3
    j2: bool = True
    ballistic_coefficient: float | np.ndarray | None = None
    drag_method: str = "king-hele"
    density_sampling: str = "member"
    mu: float = MU_EARTH
    luni_solar: bool = False
    co_rotation: bool = True
    torques: TorqueModel | None = None
    orbit_map: object = None

    def __post_init__(self):
        if not isinstance(self.coefficients, TorqueCoefficients):
            raise ValueError(f"coefficients must be a TorqueCoefficients, got {type(self.coefficients).__name__}")
        if not callable(getattr(self.atmosphere, "density_and_scale_height", None)):
            raise ValueError("atmosphere must have a density_and_scale_height(altitude, *, latitude, "
                             f"longitude, epoch) method, got {type(self.atmosphere).__name__}")
        object.__setattr__(self, "density_multiplier", positive("density_multiplier", self.density_multiplier))
        choice("kick_method", self.kick_method, KICK_METHODS)
        choice("drag_method", self.drag_method, DRAG_METHODS)
        choice("density_sampling", self.density_sampling, DENSITY_SAMPLING)
        in_range("reentry_altitude", self.reentry_altitude, 0.0, unit="m")
        positive("mu", self.mu, unit="m^3/s^2")
        if not isinstance(self.luni_solar, bool) or (self.luni_solar and not self.j2):
            raise ValueError(f"luni_solar must be true or false and needs j2 = True, got luni_solar={self.luni_solar!r}, "
                             f"j2={self.j2!r}")
        if not isinstance(self.co_rotation, (bool, np.bool_)):
            raise ValueError(f"co_rotation must be True or False, got {self.co_rotation!r}")
        if self.ballistic_coefficient is not None:
            object.__setattr__(self, "ballistic_coefficient",
                               positive("ballistic_coefficient", self.ballistic_coefficient, unit="m^2/kg"))
        if self.torques is not None and not isinstance(self.torques, TorqueModel):
            raise ValueError(f"torques must be a TorqueModel or None, got {type(self.torques).__name__}")
        if self.orbit_map is not None:
            built_for = getattr(self.orbit_map, "built_for", None)
            if built_for != (self.mu, self.j2, self.luni_solar) or self.ballistic_coefficient is not None:
                raise ValueError(f"orbit_map must be an OrbitMap built for this model (mu, j2, luni_solar = {self.mu}, "
                                 f"{self.j2}, {self.luni_solar}) without drag decay, got {built_for!r} with "
                                 f"ballistic_coefficient {self.ballistic_coefficient}")


def check_member_arrays(model: PropagationModel, n: int) -> None:
    """Refuse per-member arrays of ``model`` whose length is not N (or 1), naming the field."""
    arrays = {f"coefficients.{f}": getattr(model.coefficients, f) for f in ("C0", "C1", "C2", "C3")}
    arrays["density_multiplier"] = model.density_multiplier
    if model.ballistic_coefficient is not None:
        arrays["ballistic_coefficient"] = model.ballistic_coefficient
    for name, value in arrays.items():
        if np.ndim(value) > 1 or (np.ndim(value) == 1 and np.shape(value)[0] not in (1, n)):
            raise ValueError(f"model.{name} must be a scalar or have shape ({n},) for N = {n} members, "
                             f"got shape {np.shape(value)}")
    members = getattr(model.atmosphere, "n_members", None)
    if members is not None and members != n:
        raise ValueError(f"model.atmosphere has per-member indices for {members} members, but N = {n}")
