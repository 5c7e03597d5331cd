"""The multi-revolution propagator: one perigee kick per revolution, for a whole ensemble.

Between passes the orbit moves on mean elements (J2 secular drift of Omega, omega and M,
``propagator/orbit/j2.py``, with the Sun and Moon when ``model.luni_solar``:
``propagator/orbit/luni_solar.py``); the FMF torque acts only near perigee (Eq. 46 and the
text after Eq. 47), so the kick is applied once per pass, and the environmental torques of
the arc between passes (gravity gradient, solar pressure, magnetic) turn the axis by their
per-revolution impulse when ``model.torques`` is set (``propagator/torques/``).  Each revolution is one perigee pass:

* ``pass_geometry.py``: where the pass is (``PassGeometry``: the next mean-perigee passage,
  the osculating a, e and perigee frame A of Eq. 59b there, the WGS 84 perigee point, Sun,
  shadow, and whether the pass can be made) and rho_p, H_p of the atmosphere there;
* ``perigee_step.py``: the per-pass step (``PerigeeStep``): who makes the pass, the
  variability factor exp(x_k) (AR(1), ``models/variability.py``), the kick
  (``kick.asymptotic_kick_arrays``: the Laplace series of Eq. 55 with the next term in
  1/beta, the face-switch split and the near-axial rule; quadrature of Eq. 52 selectable),
  the optional drag decay of the mean a and e (``drag_decay.drag_decay_per_pass``), and the
  new state; it returns a typed ``PassOutcome``;
* ``records.py``: the table of recordable fields (:data:`RECORD_FIELDS`) and the one
  ``Recorder`` that writes them.

This module runs the revolutions.  Both paths take the same step and the same recorder; they
differ only in where the geometry comes from.  Without drag decay the orbit does not depend
on the attitude, so when all members share one orbit (``gtoattitude propagate --samples``,
the Monte Carlo without orbit dispersions) the geometry, the stops and the atmosphere of
*all* passes are computed before the loop in one vector call each
(``pass_geometry.pass_schedule``; an NRLMSIS run is one fly-through MSIS call) and the
geometry fields are recorded in one operation each.  Otherwise the geometry is computed pass
by pass (once per pass for members sharing one orbit), or with ``model.orbit_map`` from the
nominal orbit's passes and a map per pass (``orbit_map.py``).  For dispersed orbits,
``density_sampling="reference"`` calls the atmosphere once per pass at the median perigee
and scales each member by the local exponential profile.  An atmosphere with per-member
indices (``n_members`` set, e.g. ``NRLMSISAtmosphere.with_member_indices`` for dispersed
F10.7/Ap) is cut to the members of each call with ``take``.

Stops: after ``n_revolutions`` passes; a member whose next perigee falls after
``end_epoch`` stops with status END_EPOCH; one whose actual perigee altitude is below
``model.reentry_altitude`` (or below the kick's 100-km limit) stops with status REENTERED
(``propagator/loop/state.py`` has the table).  A stopped member keeps its state; its later
records repeat its last values with zero kick, and no NaN is produced.

Inputs are validated once, at the entry of :func:`propagate_ensemble` (and the atmosphere's
output once per call to it); inside the loop the kick is called through its non-validating
entry point and the records are preallocated and written row by row.

Performance: ``scripts/bench_propagate.py`` prints the one-satellite and ensemble figures, each
beside a baseline of the same run.  The loop's own cost is a few tens of microseconds per pass
plus a few tens of nanoseconds per member-pass (the per-block density draws and the first-touch
writes of the records); the kick takes the rest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ... import _jit
from .model import PropagationModel, check_member_arrays
from .pass_geometry import next_pass_geometry, pass_schedule
from .perigee_step import Members, PerigeeStep
from .records import RECORD_FIELDS, Recorder
from .state import EnsembleState

__all__ = ["RECORD_FIELDS", "History", "PropagationModel", "propagate_ensemble"]


@dataclass(frozen=True, slots=True)
class History:
    """What :func:`propagate_ensemble` returns.

    Attributes
    ----------
    records : dict[str, ndarray]
        Requested fields of :data:`RECORD_FIELDS`, each shape (n_passes, N, ...).
    initial, final : EnsembleState
        States before the first and after the last pass.
    units : dict[str, str]
        Unit of every field of :data:`RECORD_FIELDS` (for plots and files).
    """

    records: dict[str, np.ndarray]
    initial: EnsembleState
    final: EnsembleState
    units: dict[str, str] = field(default_factory=lambda: {k: v.unit for k, v in RECORD_FIELDS.items()})

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.records:
            raise KeyError(f"{name!r} was not recorded; recorded: {', '.join(self.records)}")
        return self.records[name]

    @property
    def n_passes(self) -> int:
        """Number of recorded passes (rows)."""
        return next(iter(self.records.values())).shape[0] if self.records else 0

    @property
    def n_members(self) -> int:
        """Number of members N."""
        return self.initial.n_members


def propagate_ensemble(
    initial: EnsembleState,
    model: PropagationModel,
    *,
    n_revolutions: int,
    rng: np.random.Generator | Sequence[np.random.Generator],
    end_epoch: np.datetime64 | None = None,
    progress: Callable[[int], object] | None = None,
    record: Sequence[str] | None = None,
    rng_block: int | None = None,
) -> History:
    """Propagate N members over ``n_revolutions`` perigee passes (the revolution loop).

    Parameters
    ----------
    initial : EnsembleState
        N members between passes (mean elements).  Each member's next pass is its first
        mean-perigee passage strictly after its epoch.
    model : PropagationModel
        Per-member arrays in it must have length N (or be scalars).
    n_revolutions : int, >= 0
        Passes to make; the history has exactly this many rows.
    rng : numpy.random.Generator or sequence of Generators
        Source of the density-variability draws.  With a sequence of k generators the
        members are split into consecutive blocks of ``rng_block`` members (the last may be
        shorter) and block j draws only from generator j: splitting an ensemble into chunks
        of whole blocks, each given its own block generators, gives results identical to
        one call (``scenarios.build.run_scenario`` does this).
    end_epoch : numpy.datetime64, optional
        Members whose next perigee is after this stop with status END_EPOCH.
    progress : callable, optional
        Called as ``progress(1)`` after each pass (e.g. ``tqdm.update``).
    record : sequence of str, optional
        Fields of :data:`RECORD_FIELDS` to keep (default: all).  An ensemble of 1e5 members
        x 100 passes with all fields needs about 3.5 GB; record few fields for large runs.
    rng_block : int, optional
        Members per generator when ``rng`` is a sequence; default ceil(N / len(rng)).

    Returns
    -------
    History
        Per-pass records (n_revolutions, N, ...) and the final state (to continue a run,
        pass ``history.final`` as ``initial``; the AR(1) state carries over).

    Raises
    ------
    ValueError
        For negative ``n_revolutions``, unknown record names, per-member model arrays of the
        wrong length, or an atmosphere that returns a non-positive or non-finite rho_p or H_p.

    Warns
    -----
    UserWarning
        Once per call, when some asymptotic kick's error estimate exceeded 1 % of |Delta z|
        (beta too small for the Laplace method); the message names the largest estimate.
    """
    if not isinstance(n_revolutions, (int, np.integer)) or isinstance(n_revolutions, bool) or n_revolutions < 0:
        raise ValueError(f"n_revolutions must be an integer >= 0, got {n_revolutions!r}")
    names = [f for f in RECORD_FIELDS if f != "spin_rate" or model.torques is not None] if record is None else list(record)
    unknown = [n for n in names if n not in RECORD_FIELDS]
    if unknown:
        raise ValueError(f"record: unknown field {unknown[0]!r}; allowed: {', '.join(RECORD_FIELDS)}")
    if "spin_rate" in names and model.torques is None:
        raise ValueError("record: 'spin_rate' needs model.torques (the axial inertia I_z)")
    n = initial.n_members
    if n < 1:
        raise ValueError("initial must hold at least one member, got 0")
    check_member_arrays(model, n)
    generators = [rng] if isinstance(rng, np.random.Generator) else list(rng)
    if not generators or not all(isinstance(g, np.random.Generator) for g in generators):
        raise ValueError("rng must be a numpy.random.Generator or a non-empty sequence of them")
    block = -(-n // len(generators)) if rng_block is None else int(rng_block)
    if block < 1 or -(-n // block) != len(generators):
        raise ValueError(f"rng: {len(generators)} generators do not cover N = {n} members in blocks of {block}")
    blocks = [slice(start, min(start + block, n)) for start in range(0, n, block)]
    end_ns = None if end_epoch is None else np.datetime64(end_epoch, "ns")

    recorder = Recorder(names, n_revolutions, n)
    cur = Members(initial)
    step = PerigeeStep(model, generators, blocks, keep_before=recorder.keeps_before)
    with _jit.job(n * n_revolutions):  # the kernels' "auto" decides by the job's member-passes
        if model.ballistic_coefficient is None and n_revolutions > 0 and cur.shared:
            # one shared orbit without drag: the orbit does not depend on the attitude, so the
            # geometry, stops and atmosphere of all passes are computed before the loop
            schedule = pass_schedule(initial.elements[:1], model, n_revolutions, end_ns)
            geo, H_p = schedule.geometry, np.broadcast_to(schedule.H_p, (n_revolutions, n))
            recorder.geometry(slice(None), geo.per_pass())
            for k in range(n_revolutions):
                recorder.step(k, step(cur, geo, slice(k, k + 1), (schedule.rho[k], H_p[k])))
                if progress is not None:
                    progress(1)
        else:
            for k in range(n_revolutions):
                geo = (next_pass_geometry(cur.elements(), model, end_ns) if model.orbit_map is None
                       else model.orbit_map.pass_geometry(k, cur.mean, cur.epoch, model, end_ns))
                recorder.geometry(slice(k, k + 1), geo)
                recorder.step(k, step(cur, geo))
                if progress is not None:
                    progress(1)
    step.warn_if_inaccurate()
    return History(recorder.finish(), initial, cur.state())
