"""What the revolution loop records, pass by pass: the field table and the one recorder.

Every recordable per-pass quantity is one entry of :data:`RECORD_FIELDS`: its shape, dtype,
unit, meaning, *source* and how its value is read from that source:

=========  ============================================================================
source     value taken from
=========  ============================================================================
geometry   the pass's ``pass_geometry.PassGeometry`` (the orbit; attitude-independent),
           written for one pass or, for one shared orbit, for all passes at once
pass       the step's ``perigee_step.PassOutcome`` (N members)
kick       the kick of the members that made the pass (:class:`KickView`); 0 for the others
axis       the recorded spin axes after each pass and the Sun direction, all rows at once
=========  ============================================================================

A member that did not make a pass (stopped, or stopped before) keeps its state; its rows of
the fields marked ``repeat`` hold its last pass's values (its first pass's values as far as
computed, with zero density and kick, when it never made one), the others hold what the
step gave (zero kick, unchanged axis, the status).  Adding a recorded quantity: one entry
here (and, if the step does not produce it yet, one field of ``PassOutcome`` or
``PassGeometry``); the HDF5 writer takes its unit and meaning from this table.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import attrgetter
from typing import NamedTuple

import numpy as np

from ...models.sun import sun_aspect_angle
from ...models.vectors import radec_from_unit
from ..kick.perigee_kick import KickArrays, cone_clock_angles
from .pass_geometry import PassGeometry
from .perigee_step import PassOutcome
from ..torques.between_passes import TORQUES


class KickView:
    """One kick's recordable quantities (``kick.KickArrays``); the cone and clock angles computed once."""

    def __init__(self, kick: KickArrays):
        self.kick = kick
        self._angles = None

    def cone_clock(self) -> tuple[np.ndarray, np.ndarray]:
        """(lam_p, mu_p) of Eq. (48), from the axis in the perigee frame (one rotation per kick)."""
        if self._angles is None:
            self._angles = cone_clock_angles(self.kick.spin_axis_perigee)
        return self._angles


class RecordField(NamedTuple):
    """One recordable per-pass quantity; the loop stores it as an array (n_passes, N, *shape)."""

    shape: tuple[int, ...]
    """Trailing shape per member."""
    dtype: str
    unit: str
    meaning: str
    source: str
    """"geometry", "pass", "kick" or "axis" (module docstring)."""
    value: Callable
    """Source object -> values: PassGeometry, PassOutcome, KickView, or (axes after, Sun direction)."""
    repeat: bool = True
    """Rows of members that did not make the pass repeat their last pass (else: as the step gave them)."""


RECORD_FIELDS: dict[str, RecordField] = {
    "epoch": RecordField((), "datetime64[ns]", "UTC", "epoch of the pass (mean-perigee passage)",
                         "geometry", attrgetter("epoch")),
    "mean_elements": RecordField((6,), "float64", "m, -, rad, rad, rad, rad",
                                 "J2 mean a, e, i, raan, argp, M (= 0) at the pass, after its drag decay",
                                 "pass", attrgetter("mean_elements")),
    "osculating_elements": RecordField((6,), "float64", "m, -, rad, rad, rad, rad",
                                       "osculating a, e, i, raan, argp, M at the pass (feed the kick)",
                                       "geometry", attrgetter("osculating")),
    "altitude": RecordField((), "float64", "m", "WGS 84 geodetic altitude of the actual perigee",
                            "geometry", attrgetter("altitude")),
    "latitude": RecordField((), "float64", "rad", "geodetic latitude of the perigee", "geometry",
                            attrgetter("latitude")),
    "longitude": RecordField((), "float64", "rad", "east longitude of the perigee", "geometry",
                             attrgetter("longitude")),
    "local_solar_time": RecordField((), "float64", "h", "local solar time at the perigee", "geometry",
                                    attrgetter("local_solar_time")),
    "density": RecordField((), "float64", "kg/m^3", "rho_p used by the kick (model x multiplier x factor)",
                           "pass", attrgetter("density")),
    "scale_height": RecordField((), "float64", "m", "H_p at the perigee", "pass", attrgetter("scale_height")),
    "density_factor": RecordField((), "float64", "-", "variability factor exp(x_k) of this pass", "pass",
                                  attrgetter("density_factor")),
    "beta": RecordField((), "float64", "-", "beta = a e / H_p, Eq. (47)", "kick", attrgetter("kick.beta")),
    "lam_p": RecordField((), "float64", "rad", "cone angle lambda_p of z from eta_p, Eq. (48)", "kick",
                         lambda view: view.cone_clock()[0]),
    "mu_p": RecordField((), "float64", "rad", "clock angle mu_p, Eq. (48)", "kick", lambda view: view.cone_clock()[1]),
    "delta_z": RecordField((3,), "float64", "-", "spin-axis change z+ - z-, EME2000, Eq. (60)", "kick",
                           attrgetter("kick.delta_z"), repeat=False),
    "delta_z_norm": RecordField((), "float64", "rad", "|delta z|, Eq. (62)", "kick",
                                attrgetter("kick.delta_z_norm"), repeat=False),
    "kick_error_estimate": RecordField((), "float64", "rad", "estimated absolute error of delta_z (kick.py)",
                                       "kick", attrgetter("kick.error_estimate")),
    "spin_axis_before": RecordField((3,), "float64", "-", "unit spin axis before the pass, EME2000", "pass",
                                    attrgetter("spin_axis_before"), repeat=False),
    "spin_axis_after": RecordField((3,), "float64", "-", "unit spin axis after the pass, EME2000", "pass",
                                   attrgetter("spin_axis_after"), repeat=False),
    "ra": RecordField((), "float64", "rad", "right ascension of the spin axis after the pass, in [0, 2 pi)",
                      "axis", lambda after, sun: radec_from_unit(after)[0]),
    "dec": RecordField((), "float64", "rad", "declination of the spin axis after the pass", "axis",
                       lambda after, sun: radec_from_unit(after)[1]),
    "sun_direction": RecordField((3,), "float64", "-", "unit Sun direction at the pass, EME2000", "geometry",
                                 attrgetter("sun_direction")),
    "sun_aspect": RecordField((), "float64", "rad", "Sun aspect angle arccos(z+ . s), Eq. (63)", "axis",
                              lambda after, sun: sun_aspect_angle(after, sun)),
    "eclipse": RecordField((), "bool", "-", "perigee in the Earth's shadow", "geometry", attrgetter("eclipse")),
    "status": RecordField((), "int8", "-", "status code after the pass (propagator/loop/state.py)", "pass",
                          attrgetter("status"), repeat=False),
    "angular_momentum": RecordField((), "float64", "N m s", "|H| after the pass (torques of the arc before it "
                                    "included)", "pass", attrgetter("angular_momentum"), repeat=False),
    "spin_rate": RecordField((), "float64", "rad/s", "spin rate |H| / I_z after the pass (needs model.torques)",
                             "pass", attrgetter("spin_rate"), repeat=False),
    "torque_delta_z": RecordField((len(TORQUES), 3), "float64", "-",
                                  "Delta z of each environmental torque over the arc since the previous pass, "
                                  "EME2000, in the order of propagator.torques.TORQUES (zero when off)", "pass",
                                  attrgetter("torque_delta_z"), repeat=False),
    "torque_delta_h": RecordField((len(TORQUES),), "float64", "N m s",
                                  "change of |H| by each environmental torque over that arc (order of TORQUES)",
                                  "pass", attrgetter("torque_delta_h"), repeat=False),
}
"""Every per-pass quantity ``propagate_ensemble`` can record: arrays (n_passes, N, ...)."""

ALWAYS_RECORDED = ("epoch", "status")
"""Recorded whatever is asked for: the pass epochs and which members made each pass."""

ENSEMBLE_RECORD = ALWAYS_RECORDED + ("altitude", "density", "delta_z_norm", "spin_axis_after", "sun_aspect",
                                     "angular_momentum")
"""What ``propagate`` records for an ensemble by default (73 B per member-pass, against 322 B and
more for every field): the fields of ``summary``'s per-pass percentiles, final statistics and
CSV table, and of ``plot``'s figures (RA and Dec follow from ``spin_axis_after``).  One satellite
records every field (the per-pass table of ``summary`` shows them)."""


def record_fields(requested, *, n_members: int, torques: bool, option: str = "--record") -> list[str]:
    """The fields to record, in :data:`RECORD_FIELDS` order, from the names asked for.

    ``requested`` is None (the default: every field for one member, :data:`ENSEMBLE_RECORD` for
    an ensemble) or names of :data:`RECORD_FIELDS`, where ``"default"`` stands for that default
    and ``"all"`` for every field; :data:`ALWAYS_RECORDED` is added.  ``spin_rate`` needs the
    torques (the axial inertia); ``"all"`` leaves it out without them.

    Raises
    ------
    ValueError
        One line naming ``option`` and the first unknown field (or ``spin_rate`` without torques).
    """
    every = [f for f in RECORD_FIELDS if f != "spin_rate" or torques]
    default = every if n_members == 1 else list(ENSEMBLE_RECORD)
    wanted = set(ALWAYS_RECORDED)
    for name in ["default"] if requested is None else requested:
        name = str(name).strip()
        if name == "default":
            wanted.update(default)
        elif name == "all":
            wanted.update(every)
        elif name not in RECORD_FIELDS:
            raise ValueError(f"{option}: unknown field {name!r}; allowed: default, all, {', '.join(RECORD_FIELDS)}")
        elif name == "spin_rate" and not torques:
            raise ValueError(f"{option}: 'spin_rate' needs the torques (a [torques] section with the axial inertia)")
        else:
            wanted.add(name)
    return [f for f in RECORD_FIELDS if f in wanted]


class Recorder:
    """Writes the requested fields of :data:`RECORD_FIELDS` for both loop paths.

    ``geometry(rows, geo)`` writes the geometry fields of rows ``rows``; ``step(k, outcome)``
    the fields of pass k from the step; ``finish()`` fills the rows of members after they
    stopped, computes the "axis" fields and returns the records.
    """

    def __init__(self, names, n_passes: int, n: int):
        self.n_passes, self.n = n_passes, n
        self.records = {name: np.empty((n_passes, n) + RECORD_FIELDS[name].shape, dtype=RECORD_FIELDS[name].dtype)
                        for name in names}
        by_source = {source: [(out, RECORD_FIELDS[name].value) for name, out in self.records.items()
                              if RECORD_FIELDS[name].source == source] for source in ("geometry", "pass", "kick", "axis")}
        self.geometry_fields, self.pass_fields = by_source["geometry"], by_source["pass"]
        self.kick_fields, self.axis_fields = by_source["kick"], by_source["axis"]
        # the axis fields are computed from the axes after each pass and the Sun direction:
        # scratch arrays when those are not recorded themselves
        needs_axes = bool(self.axis_fields)
        self.after = self.records.get("spin_axis_after")
        self.scratch_after = needs_axes and self.after is None
        if self.scratch_after:
            self.after = np.empty((n_passes, n, 3))
        self.sun = self.records.get("sun_direction")
        self.scratch_sun = "sun_aspect" in self.records and self.sun is None
        if self.scratch_sun:
            self.sun = np.empty((n_passes, n, 3))
        self.repeated = [out for name, out in self.records.items() if RECORD_FIELDS[name].repeat]
        if self.scratch_sun:
            self.repeated.append(self.sun)
        self.first_missed = None  # (N,) first pass each member did not make (n_passes if none); None: all made all

    @property
    def keeps_before(self) -> bool:
        """True when the step must return the axes before each pass."""
        return "spin_axis_before" in self.records

    def geometry(self, rows: slice, geo: PassGeometry) -> None:
        """Geometry fields of rows ``rows``: ``geo`` fields broadcast to (rows, N, ...) (leading 1 or N for one row)."""
        for out, value in self.geometry_fields:
            out[rows] = value(geo)
        if self.scratch_sun:
            self.sun[rows] = geo.sun_direction

    def step(self, k: int, outcome: PassOutcome) -> None:
        """Row k of the fields that come from the step."""
        for out, value in self.pass_fields:
            out[k] = value(outcome)
        if self.scratch_after:
            self.after[k] = outcome.spin_axis_after
        if outcome.go is not None:
            if self.first_missed is None:
                self.first_missed = np.full(self.n, self.n_passes)
            self.first_missed[~outcome.go & (self.first_missed == self.n_passes)] = k
        if not self.kick_fields:
            return
        view = None if outcome.kick is None else KickView(outcome.kick)
        if outcome.go is None:  # everyone made the pass
            for out, value in self.kick_fields:
                out[k] = value(view)
            return
        for out, value in self.kick_fields:
            row = out[k]
            row[...] = 0.0
            if view is not None:
                row[outcome.sel] = value(view)

    def finish(self) -> dict[str, np.ndarray]:
        """The records: rows after a member's stop filled, the "axis" fields computed."""
        if self.first_missed is not None:
            self._fill()
        for out, value in self.axis_fields:
            out[...] = value(self.after, self.sun)
        return self.records

    def _fill(self) -> None:
        """Rows from each member's first missed pass s on repeat row s - 1 (row 0 if s = 0), in place."""
        missed = self.first_missed
        for s in np.unique(missed[missed < self.n_passes]):
            members = np.flatnonzero(missed == s)
            if members.size == self.n:
                members = slice(None)
            start, source = max(int(s), 1), max(int(s) - 1, 0)
            for out in self.repeated:
                out[start:, members] = out[source, members]
