"""The orbit as the revolution loop flies it, read at any time: osculating EME2000 position and velocity.

The revolution loop (``propagator/loop/revolutions.py``) carries J2 *mean* elements from one
mean-perigee passage to the next, with the drag decay (``[drag]``) applied at each pass.  A
:class:`Trajectory` keeps those mean elements -- the initial ones and the ones after every
pass, its *anchors* -- and evaluates the orbit at a time t by the same motion the loop uses
from the last anchor before t:

* J2 only: the secular J2 rates (``orbit.j2.propagate_mean_elements``, as ``loop.pass_geometry.move_to_perigee``);
* J2 + Sun + Moon: ``orbit.luni_solar.advance_mean_elements`` (the split step of ``luni_solar.next_perigee``);
* two-body (``j2 = false``): Kepler's equation;

then adds the short-period terms (``orbit.j2.mean_to_osculating``, with the Sun's and Moon's part of a
``orbit.luni_solar.mean_to_osculating``; none in the two-body case) and reads the osculating state (``orbit.kepler.state_vectors``).  Between anchors the state is smooth;
at a pass the drag decay moves it by the pass's Delta a (metres), nothing else.

Frame and time: EME2000, UTC (numpy.datetime64[ns]); positions m, velocities m/s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .._validation import as_epochs
from .orbit import j2, luni_solar
from .loop.model import PropagationModel
from .orbit.kepler import KeplerElements, period, propagate_kepler, state_vectors
from .loop.revolutions import propagate_ensemble
from .loop.state import ACTIVE, EnsembleState

_ELEMENTS = ("a", "e", "i", "raan", "argp", "mean_anomaly")


@dataclass(frozen=True, slots=True)
class Trajectory:
    """Mean-element anchors of one orbit and the motion between them.

    Parameters
    ----------
    anchors : KeplerElements, shape (K,), element_type "mean"
        Epochs strictly increasing: the start, then each perigee pass (M = 0, after its drag decay).
    model : PropagationModel
        Only ``j2``, ``luni_solar`` and ``mu`` are used.
    """

    anchors: KeplerElements
    model: PropagationModel

    def __post_init__(self):
        if self.anchors.element_type != "mean" or len(self.anchors.shape) != 1 or self.anchors.shape[0] < 1:
            raise ValueError(f"anchors must be mean elements of shape (K,), K >= 1, got {self.anchors.element_type} "
                             f"of shape {self.anchors.shape}")
        if np.any(np.diff(self.anchors.epoch) <= np.timedelta64(0, "ns")):
            raise ValueError("anchors: epochs must be strictly increasing")

    @property
    def start(self) -> np.datetime64:
        """Epoch of the first anchor (UTC)."""
        return self.anchors.epoch[0]

    @property
    def end(self) -> np.datetime64:
        """Last epoch the trajectory covers: one period after the last anchor (the loop's next pass)."""
        last = self.anchors[-1]
        return last.epoch + np.timedelta64(int(float(period(last.a, self.model.mu)) * 1e9), "ns")

    def mean_elements(self, epochs) -> KeplerElements:
        """J2 mean elements at ``epochs`` (shape (...)), moved from the last anchor at or before each."""
        t = as_epochs("epochs", epochs)
        outside = (t < self.start) | (t > self.end)
        if np.any(outside):
            first = np.asarray(t)[outside].flat[0] if np.ndim(t) else t
            raise ValueError(f"epochs must lie within the trajectory's span [{self.start}, {self.end}], got {first}")
        j = np.searchsorted(self.anchors.epoch, t, side="right") - 1
        ref = self.anchors.epoch[j]
        el = KeplerElements(*(getattr(self.anchors, f)[j] for f in _ELEMENTS), epoch=ref, element_type="mean")
        dt = (t - ref).astype("int64") / 1e9
        mu = self.model.mu
        if not self.model.j2:
            return propagate_kepler(el, dt, mu=mu)
        if self.model.luni_solar:
            return luni_solar.advance_mean_elements(el, dt, mu=mu)
        return j2.propagate_mean_elements(el, dt, mu=mu)

    def states(self, epochs) -> tuple[np.ndarray, np.ndarray]:
        """Osculating position (..., 3) m and velocity (..., 3) m/s, EME2000, at UTC ``epochs`` (shape (...))."""
        mean = self.mean_elements(epochs)
        if self.model.luni_solar:  # the Sun's and Moon's short-period part of a too, as at the loop's passes
            osc = luni_solar.mean_to_osculating(mean, mu=self.model.mu)
        else:
            osc = j2.mean_to_osculating(mean) if self.model.j2 else mean.with_(element_type="osculating")
        return state_vectors(osc, mu=self.model.mu)


def fly(initial: EnsembleState, model: PropagationModel, until, *, end_epoch=None) -> Trajectory:
    """The trajectory of one orbit from ``initial`` (one member) up to UTC ``until``, by the revolution loop.

    The loop runs without density variability and without the environmental torques (neither
    moves the orbit; the drag decay, if the model has it, uses the nominal density).  It makes
    as many passes as fit before ``until`` (or until re-entry or ``end_epoch`` stops it).

    Raises
    ------
    ValueError
        If ``initial`` is not one member, or the orbit stops (re-entry, ``end_epoch``) before ``until``.
    """
    if initial.n_members != 1:
        raise ValueError(f"initial must hold one member, got {initial.n_members}")
    until = np.datetime64(until, "ns")
    start = initial.elements.epoch[0]
    quiet = dataclasses.replace(model, variability=None, torques=None)
    span = float((until - start).astype("int64")) / 1e9
    n_passes = max(0, int(np.ceil(span / float(period(initial.elements.a[0], model.mu)))) + 1)
    history = propagate_ensemble(initial, quiet, n_revolutions=n_passes, rng=np.random.default_rng(0),
                                 end_epoch=end_epoch, record=("epoch", "mean_elements", "status"))
    made = history["status"][:, 0] == ACTIVE
    made &= np.cumprod(made).astype(bool)  # the passes before the first stop
    mean = history["mean_elements"][made, 0]
    epochs = np.concatenate([[start], history["epoch"][made, 0]])
    values = [np.concatenate([[getattr(initial.elements, f)[0]], mean[:, k]]) for k, f in enumerate(_ELEMENTS)]
    trajectory = Trajectory(KeplerElements(*values, epoch=epochs, element_type="mean"), model)
    if trajectory.end < until:
        raise ValueError(f"the orbit stops at {trajectory.end} (re-entry or the scenario's end epoch), before {until}: "
                         "shorten the span")
    return trajectory
