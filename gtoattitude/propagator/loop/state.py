"""Ensemble state carried by the revolution loop, and the per-member status codes.

An :class:`EnsembleState` is N satellites between two perigee passes: their J2 *mean*
orbital elements, unit spin axes z (EME2000), angular-momentum magnitudes H, the AR(1)
state of the density-variability factor, how many passes each has made, and a status code.

Status codes (``STATUS``; sgp4's error-code array is the model).  A member whose status is
not ``ACTIVE`` is frozen: its state no longer changes and its per-pass records hold its
frozen values with zero kick.  No code ever produces NaN.

====  ============  ===================================================================
code  name          meaning
====  ============  ===================================================================
0     active        the member made this pass normally
1     reentered     its perigee fell below ``reentry_altitude`` (geodetic), or below the
                    100-km validity limit of the kick (spherical, ``kick.MIN_PERIGEE_ALTITUDE``)
2     end_epoch     its next perigee falls after ``end_epoch``
====  ============  ===================================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import first_offender, positive, unit_vectors
from ..orbit.kepler import KeplerElements

ACTIVE = 0
REENTERED = 1
END_EPOCH = 2
STATUS = {ACTIVE: "active", REENTERED: "reentered", END_EPOCH: "end_epoch"}
"""Status code -> name, the table of the module docstring."""


UNIT_NORM_TOL = 4 * np.finfo(float).eps  # |z.z - 1| below which an axis counts as normalised


@dataclass(frozen=True, slots=True)
class EnsembleState:
    """N members between perigee passes (all fields have leading dimension N).

    Parameters
    ----------
    elements : KeplerElements, shape (N,), element_type "mean"
        J2 mean elements at ``elements.epoch`` (per-member epochs).
    spin_axis : array_like, shape (N, 3)
        Unit spin axes z, EME2000; normalised on construction.
    angular_momentum : array_like, shape (N,), N m s, > 0
        Spin angular momentum magnitude H = I_z * spin rate.
    log_factor : array_like, shape (N,), optional
        ln of the density-variability factor of the last pass (the AR(1) state);
        default 0.
    passes : array_like of int, shape (N,), optional
        Perigee passes made so far; default 0.  A member with 0 passes draws its first
        factor from the stationary distribution of the variability model.
    status : array_like of int, shape (N,), optional
        Codes of :data:`STATUS`; default 0 (active).

    Notes
    -----
    The next pass of a member is the first mean-perigee passage strictly after its epoch
    (a state exactly at perigee, M = 0, makes its next pass one period later).
    """

    elements: KeplerElements
    spin_axis: np.ndarray
    angular_momentum: np.ndarray
    log_factor: np.ndarray | None = None
    passes: np.ndarray | None = None
    status: np.ndarray | None = None

    def __post_init__(self):
        if self.elements.element_type != "mean":
            raise ValueError(f"EnsembleState.elements must be mean elements, got element_type "
                             f"{self.elements.element_type!r} (convert with j2.osculating_to_mean)")
        if len(self.elements.shape) != 1:
            raise ValueError(f"EnsembleState.elements must have shape (N,), got shape {self.elements.shape}")
        n = self.elements.shape[0]
        z = unit_vectors("spin_axis", self.spin_axis)
        # Axes already of unit length to within rounding are kept as given, so that slicing and
        # concatenating states (chunked runs) leave them bit for bit unchanged.
        raw = np.asarray(self.spin_axis, dtype=float)
        unit_already = np.abs(np.sum(raw * raw, axis=-1) - 1.0) <= UNIT_NORM_TOL
        z = np.where(unit_already[..., None], raw, z)
        h = positive("angular_momentum", self.angular_momentum, unit="N m s")
        lf = np.zeros(n) if self.log_factor is None else np.asarray(self.log_factor, dtype=float)
        passes = np.zeros(n, dtype=np.int64) if self.passes is None else np.asarray(self.passes, dtype=np.int64)
        status = np.zeros(n, dtype=np.int8) if self.status is None else np.asarray(self.status, dtype=np.int8)
        bad = ~np.isin(status, list(STATUS))
        if bad.any():
            raise first_offender("status", status, bad, f"one of {sorted(STATUS)}")
        fields = {"spin_axis": z, "angular_momentum": h, "log_factor": lf, "passes": passes, "status": status}
        for name, value in fields.items():
            expected = (n, 3) if name == "spin_axis" else (n,)
            try:
                value = np.broadcast_to(value, expected).copy()
            except ValueError:
                raise ValueError(f"EnsembleState.{name} must have shape {expected} (N = {n} members), "
                                 f"got shape {np.shape(value)}") from None
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @classmethod
    def identical(cls, elements: KeplerElements, spin_axis, angular_momentum, n_members: int) -> EnsembleState:
        """``n_members`` copies of one satellite (0-d mean elements, one axis, one H)."""
        positive("n_members", n_members)
        if elements.shape != ():
            raise ValueError(f"elements must describe one orbit (shape ()), got shape {elements.shape}")
        members = KeplerElements(
            *(np.full(n_members, getattr(elements, f)) for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")),
            epoch=np.full(n_members, elements.epoch), element_type=elements.element_type,
        )
        z = np.broadcast_to(unit_vectors("spin_axis", spin_axis), (n_members, 3))
        return cls(members, z, np.full(n_members, float(angular_momentum)))

    @property
    def n_members(self) -> int:
        """Number of members N."""
        return self.elements.shape[0]

    @property
    def active(self) -> np.ndarray:
        """Boolean mask of members still propagating."""
        return self.status == ACTIVE

    def __getitem__(self, index) -> EnsembleState:
        index = np.atleast_1d(np.arange(self.n_members)[index])
        return EnsembleState(self.elements[index], self.spin_axis[index], self.angular_momentum[index],
                             self.log_factor[index], self.passes[index], self.status[index])

    @classmethod
    def concatenate(cls, states: list[EnsembleState]) -> EnsembleState:
        """One state holding the members of ``states`` in order (inverse of slicing)."""
        el = [s.elements for s in states]
        elements = KeplerElements(
            *(np.concatenate([getattr(e, f) for e in el]) for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")),
            epoch=np.concatenate([e.epoch for e in el]), element_type="mean",
        )
        return cls(elements, *(np.concatenate([getattr(s, f) for s in states])
                               for f in ("spin_axis", "angular_momentum", "log_factor", "passes", "status")))
