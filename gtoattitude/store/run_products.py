"""Operational products of one member of a run file: the CCSDS OEM of its orbit, the AEM of its spin axis.

The orbit: ``propagator.ephemeris.osculating_states`` from the member's mean elements at the
start and at every pass (osculating EME2000 position and velocity, UTC).  The spin axis: the
recorded axis after each pass (and the initial one) to the axis before the next pass, one AEM
segment per revolution (the kick is a jump at the pass epoch; between passes the axis moves
only by the environmental torques, which the two end states of a segment hold, linearly
interpolated).  The spin rate is |H| / I_z of the recorded angular momentum.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.tangent_plane import log_map, tangent_basis
from ..propagator.ephemeris import osculating_states, with_impulse
from ..propagator.orbit.kepler import KeplerElements
from .aem import AxisSegment, write_aem
from .ccsds import SpaceObject, utc
from .csv_tables import write_axis_covariance_csv
from .oem import OrbitSegment, write_oem_segments

OEM_STEP = 10.0
"""Default spacing of the OEM states, s.  At a GTO perigee (MARECS-A: 10 km/s, 6580 km) the
degree-7 Lagrange interpolation the OEM names (Orekit's reader, tests/store/test_orekit_reader.py)
misses the states half-way by 40 m at a 60-s spacing at the start of the message; the error
goes as the spacing to the 8th power, ~1e-4 m at 10 s."""


def run_impulses(attrs: dict) -> tuple:
    """``(epoch, delta_v)`` of the reorientation pushes a run file's root attributes hold (``propagate``).

    ``manoeuvre_impulse_epoch`` (UTC ISO strings) and ``manoeuvre_delta_v_m_s`` ((n, 3) m/s
    EME2000); empty when the run has none (no manoeuvre, or no mass to push).
    """
    if "manoeuvre_delta_v_m_s" not in attrs:
        return ()
    epochs = [np.datetime64(str(t).replace("Z", ""), "ns") for t in np.atleast_1d(attrs["manoeuvre_impulse_epoch"])]
    return tuple(zip(epochs, np.atleast_2d(np.asarray(attrs["manoeuvre_delta_v_m_s"], dtype=float))))


def member_mean_elements(initial: dict, records: dict, member: int = 0, *, impulses=(), model=None) -> KeplerElements:
    """The member's mean elements at the start and after every pass it made, epochs strictly increasing.

    ``initial`` and ``records`` are a run file's ``/initial`` and ``/perigee`` datasets
    (``store.run_file.read_run`` or ``RunArrays``); the passes after the member stopped (their
    rows repeat its last pass) and a first pass at the initial epoch are left out.  Each
    ``(epoch, delta_v)`` of ``impulses`` (:func:`run_impulses`) within the member's orbit adds
    the mean elements after it at its epoch (``propagator.ephemeris.with_impulse`` from the
    pass before, with ``model``, the run's ``PropagationModel``), as the run flew them.
    """
    epochs = np.concatenate([np.asarray(initial["epoch"], dtype="datetime64[ns]")[member:member + 1],
                             np.asarray(records["epoch"], dtype="datetime64[ns]")[:, member]])
    elements = np.concatenate([np.asarray(initial["mean_elements"])[member:member + 1],
                               np.asarray(records["mean_elements"])[:, member]])
    keep = np.concatenate([[True], np.diff(epochs) > np.timedelta64(0, "ns")])
    keep[1:] &= epochs[1:] > epochs[0]
    e = elements[keep]
    out = KeplerElements(e[:, 0], e[:, 1], e[:, 2], e[:, 3], e[:, 4], e[:, 5], epochs[keep], element_type="mean")
    for epoch, delta_v in impulses:
        epoch = np.datetime64(epoch, "ns")
        k = int(np.searchsorted(out.epoch, epoch, side="right")) - 1
        if k < 0 or k == len(out.epoch) - 1:  # before the start or after the member's last pass
            continue
        pushed = with_impulse(_row(out, k), epoch, delta_v, model)
        rows = [np.insert(np.asarray(getattr(out, f), dtype=float), k + 1, float(getattr(pushed, f)))
                for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")]
        out = KeplerElements(*rows, np.insert(out.epoch, k + 1, epoch), element_type="mean")
    return out


def _row(el: KeplerElements, k: int) -> KeplerElements:
    return KeplerElements(*(np.asarray(getattr(el, f))[k] for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                          np.asarray(el.epoch)[k], element_type="mean")


def ephemeris_epochs(start, stop, step: float) -> np.ndarray:
    """UTC epochs every ``step`` seconds from ``start`` to ``stop`` (both included), on whole microseconds.

    The messages' epochs have microseconds; ``start`` is rounded up and ``stop`` down to one, so
    the span stays inside the given one (datetime64[us]).
    """
    one = np.timedelta64(1, "us")
    start, stop = np.datetime64(start, "ns"), np.datetime64(stop, "ns")
    first = np.datetime64(start, "us") + (one if np.datetime64(start, "us") < start else np.timedelta64(0, "us"))
    last = np.datetime64(stop, "us") - (one if np.datetime64(stop, "us") > stop else np.timedelta64(0, "us"))
    if not np.isfinite(step) or step <= 0.0:
        raise ValueError(f"OEM step must be > 0 s, got {step!r}")
    if last <= first:
        raise ValueError(f"OEM span must end after it starts, got {utc(start)} to {utc(stop)}")
    offsets = np.arange(0, (last - first) / one, round(step * 1e6)).astype("timedelta64[us]")
    return np.append(first + offsets, last) if first + offsets[-1] < last else first + offsets


def write_run_oem(path, space_object: SpaceObject, initial: dict, records: dict, model, *, start=None, stop=None,
                  step: float = OEM_STEP, member: int = 0, impulses=()) -> Path:
    """The OEM of the member's orbit from ``start`` to ``stop`` (UTC; default: its first epoch to its last pass).

    ``model`` is the run's ``PropagationModel`` (its ``j2``, ``luni_solar``, ``mu``); ``impulses``
    the reorientations' pushes the run flew (:func:`member_mean_elements`).

    Raises
    ------
    ValueError
        A span outside the member's first epoch and last pass, or a step <= 0.
    """
    mean = member_mean_elements(initial, records, member, impulses=impulses, model=model)
    first, last = mean.epoch[0], mean.epoch[-1]
    start = first if start is None else np.datetime64(start, "ns")
    stop = last if stop is None else np.datetime64(stop, "ns")
    if start < first or stop > last:
        raise ValueError(f"OEM span {utc(start)} to {utc(stop)} is outside the run, which holds the orbit from "
                         f"{utc(first)} to its last pass {utc(last)}")
    elements = ("J2 mean elements plus the J2 short-period terms" if model.j2 else "two-body elements")
    if model.luni_solar:
        elements += (" (the Sun and Moon in the mean motion, and their short-period part of a; not that of the "
                     "other elements)")
    comment = (f"osculating states of gtoattitude's revolution loop: {elements}, member {member}",)
    # one segment per arc between the pushes: the interpolation must not cross a velocity jump
    # (CCSDS 502.0-B-3, 5.2.4); each arc starts at its push
    cuts = [np.datetime64(t, "ns") for t, _ in impulses if start < np.datetime64(t, "ns") < stop]
    segments = []
    for a, b in zip([start] + cuts, cuts + [stop]):
        epochs = ephemeris_epochs(a, b, step)
        if b != stop:
            epochs = epochs[epochs < b]
        r, v = osculating_states(mean, epochs, model)
        segments.append(OrbitSegment(epochs, r, v, comment))
    return write_oem_segments(path, space_object, segments)


def member_revolutions(initial: dict, records: dict, axial_inertia: float, member: int = 0):
    """The member's revolutions as arrays over k: (start epoch, end epoch = pass k, axis at the start,
    axis before pass k, H at the start), the start being pass k - 1 (the run's start for k = 0).

    Raises ``ValueError`` for an ``axial_inertia`` (kg m^2) that is not positive and finite.
    """
    if not np.isfinite(axial_inertia) or axial_inertia <= 0.0:
        raise ValueError(f"axial_inertia must be > 0 kg m^2, got {axial_inertia!r}")
    epochs = np.asarray(records["epoch"], dtype="datetime64[ns]")[:, member]
    before = np.asarray(records["spin_axis_before"])[:, member]
    after = np.asarray(records["spin_axis_after"])[:, member]
    h = np.asarray(records["angular_momentum"])[:, member]
    t0 = np.asarray(initial["epoch"], dtype="datetime64[ns]")[member]
    z0, h0 = np.asarray(initial["spin_axis"])[member], float(np.asarray(initial["angular_momentum"])[member])
    return (np.concatenate([[t0], epochs[:-1]]), epochs, np.concatenate([z0[None], after[:-1]]), before,
            np.concatenate([[h0], h[:-1]]))


def member_axis_segments(initial: dict, records: dict, axial_inertia: float, member: int = 0) -> list[AxisSegment]:
    """The member's spin axis as one :class:`AxisSegment` a revolution (module notes).

    Segment k runs from the axis after pass k - 1 (the initial axis for k = 0) to the axis
    before pass k; the last one from the axis after the last pass to the run's end is left out
    (the run holds no later epoch).  A segment of zero length (a start at perigee) is left out.
    """
    starts, epochs, start_axes, before, start_h = member_revolutions(initial, records, axial_inertia, member)
    segments = []
    for k in range(len(epochs)):
        if epochs[k] <= starts[k]:
            continue
        segments.append(AxisSegment(np.array([starts[k], epochs[k]]), np.stack([start_axes[k], before[k]]),
                                    np.array([start_h[k], start_h[k]]) / axial_inertia,
                                    label=f"revolution {k}: after pass {k - 1} to before pass {k}" if k
                                    else "start to before pass 0"))
    if not segments:
        raise ValueError("the run holds no revolution between two passes to write as an AEM segment")
    return segments


def write_run_aem(path, space_object: SpaceObject, initial: dict, records: dict, axial_inertia: float, *,
                  member: int = 0) -> Path:
    """The AEM of the member's spin axis (:func:`member_axis_segments`), I_z ``axial_inertia`` in kg m^2."""
    return write_aem(path, space_object, member_axis_segments(initial, records, axial_inertia, member), comment=[
        f"spin axis of gtoattitude's revolution loop, member {member}: one segment a revolution, the perigee "
        "kick a jump between segments; the rate is |H| / I_z after the previous pass"])


def axis_statistics(axes, active) -> tuple[np.ndarray, np.ndarray]:
    """Mean unit axis (..., 3) and tangent-plane covariance (..., 2, 2), rad^2, East/North at the mean.

    ``axes`` (..., N, 3) unit vectors, ``active`` (..., N) bool: the members counted (at least 2
    for a covariance; NaN otherwise).  The covariance is that of ``models.tangent_plane.log_map``
    coordinates, with the N - 1 normalisation.
    """
    axes, active = np.asarray(axes, dtype=float), np.asarray(active, dtype=bool)
    w = active[..., None].astype(float)
    mean = np.sum(axes * w, axis=-2)
    mean = mean / np.linalg.norm(mean, axis=-1, keepdims=True)
    basis = tangent_basis(mean)
    d = log_map(mean[..., None, :], basis[..., None, :, :], axes)
    count = active.sum(axis=-1)
    centred = (d - np.sum(d * w, axis=-2, keepdims=True) / np.maximum(count, 1)[..., None, None]) * w
    with np.errstate(invalid="ignore", divide="ignore"):
        covariance = np.einsum("...ni,...nj->...ij", centred, centred) / (count - 1)[..., None, None]
    return mean, np.where((count >= 2)[..., None, None], covariance, np.nan)


def write_ensemble_aem(path, space_object: SpaceObject, initial: dict, records: dict, axial_inertia: float) -> list:
    """The AEM of the ensemble's mean spin axis and the CSV of its covariance beside it (``path`` + ``.covariance.csv``).

    The members still active (status 0) after each pass are counted; the segments are those of
    :func:`member_axis_segments`, with the mean axes before and after each pass and the mean
    |H|.  AEM 1.0 has no place for the uncertainty: the companion CSV lists, at every segment's
    two epochs, the mean axis and its East/North covariance (deg^2).  Returns both paths.
    """
    status = np.asarray(records["status"])
    active_after = status == 0
    # before pass k the members counted are those active after pass k - 1 (all of them before pass 0)
    active_before = np.concatenate([np.ones_like(active_after[:1]), active_after[:-1]])
    mean_before, cov_before = axis_statistics(records["spin_axis_before"], active_before)
    mean_after, cov_after = axis_statistics(records["spin_axis_after"], active_after)
    z0, cov0 = axis_statistics(np.asarray(initial["spin_axis"])[None], np.ones((1, len(initial["spin_axis"])), bool))
    h = np.where(active_after, np.asarray(records["angular_momentum"]), 0.0).sum(axis=1) / np.maximum(
        active_after.sum(axis=1), 1)
    mean_records = {"epoch": np.asarray(records["epoch"])[:, :1], "spin_axis_before": mean_before[:, None],
                    "spin_axis_after": mean_after[:, None], "angular_momentum": h[:, None]}
    mean_initial = {"epoch": np.asarray(initial["epoch"])[:1], "spin_axis": z0,
                    "angular_momentum": np.array([np.mean(initial["angular_momentum"])])}
    segments = member_axis_segments(mean_initial, mean_records, axial_inertia)
    aem = write_aem(path, space_object, segments, comment=[
        f"mean spin axis of the {status.shape[1]} members of gtoattitude's revolution loop still active after each "
        f"pass; its covariance: {Path(path).name}.covariance.csv"])
    starts = np.concatenate([cov0, cov_after[:-1]])
    epochs, axes, covariances = [], [], []
    start_axes = np.concatenate([z0, mean_after[:-1]])
    for k, seg in enumerate(segments):
        j = k + (len(mean_before) - len(segments))  # a zero-length first segment is left out
        epochs += list(seg.epochs)
        axes += [start_axes[j], mean_before[j]]
        covariances += [starts[j], cov_before[j]]
    csv_path = write_axis_covariance_csv(Path(f"{path}.covariance.csv"), epochs, np.array(axes), np.array(covariances))
    return [aem, csv_path]
