"""A firing plan stored in its Monte Carlo file (group ``/plan``) and read back.

``gtoattitude plan`` writes the Monte Carlo samples (``store/montecarlo_file``) and then,
with :func:`save_plan`, what the plan found: the target, the pre-bias, the statistics at
firing with the 1/2/3-sigma ellipses, the pointing-error quantiles and the sensitivity
table.  :func:`load_plan` rebuilds the :class:`~.planning.FiringPlan`, so ``gtoattitude
summary`` and ``gtoattitude plot`` print and draw a plan file as ``plan`` did, with the parts
that ``firing.operations`` adds (manoeuvres, AMF burn, firing conditions, estimate, burn terms,
the constraints over every phase).  The group is
added once the Monte Carlo file is complete (a copy replaces the file atomically): a ``plan``
interrupted between the two leaves a complete Monte Carlo file without ``/plan``, which
``summary`` reports as a Monte Carlo file.

Layout of ``/plan`` (angles in rad, axes unit vectors in EME2000):

* attributes: ``scenario``, ``firing_apogee``, ``firing_epoch`` (ISO UTC, when known),
  ``prebias_applied``, ``prebias_iterations``, ``prebias_miss`` (rad), ``n_samples``, ``seed``,
  ``n_used``, ``n_failed``, ``attitude_change_mean``, ``attitude_change_q99`` (rad);
* ``target``, ``prebias_initial_axis``, ``prebias_achieved_axis``, ``unbiased_final_axis``,
  ``mean_axis`` (3,); ``covariance`` (2, 2), rad^2, East/North at the mean axis;
* ``miss_quantile`` (3,) and ``miss`` (3,), rad: pointing-error quantiles (0.5, 0.9, 0.99);
* ``ellipse_k`` (3,) and ``ellipse_ra``, ``ellipse_dec`` (3, 181), rad: the k-sigma ellipses;
* ``sensitivity_name`` (S,), ``sensitivity_variance_fraction`` (S,),
  ``sensitivity_rank_correlation`` (S, 2) and ``sensitivity_has_rank_correlation`` (S,):
  the rank correlations are 0 where the flag is False (an input without per-sample values);
* the pointing budget table as printed (``planning.budget_rows``): ``budget_term`` (B,),
  ``budget_sigma`` (B,) rad, ``budget_share`` (B,), attributes ``budget_rss`` and
  ``budget_total`` (rad, RSS of the terms and the Monte Carlo with every term);
* with manoeuvres (M of them, apogee order; P pulses in all): ``manoeuvre_apogee``,
  ``manoeuvre_epoch`` (ISO UTC), ``manoeuvre_path``, ``manoeuvre_given_target`` (bool),
  ``manoeuvre_n_pulses``, ``manoeuvre_delta`` (rad), ``manoeuvre_pulse_width`` (s),
  ``manoeuvre_length`` (rad), ``manoeuvre_duration`` (s), ``manoeuvre_propellant`` (kg) (M,);
  ``manoeuvre_predicted_start``, ``manoeuvre_target``, ``manoeuvre_sequence_target`` (M, 3);
  ``manoeuvre_thrusters`` (M, 7: thrust N, lever arm m, Isp s, H N m s, spin rate rad/s, longest
  pulse rad, thrust axis +-1; a file with 6 columns is read with +1), ``manoeuvre_errors`` (M, 4: thrust bias, thrust noise, phase noise rad, width
  noise), ``manoeuvre_sun_aspect_limits`` (M, 2) rad, ``manoeuvre_earth_sensor_mount`` (M,) rad
  (NaN: none); per pulse ``manoeuvre_phases`` (P,) rad; per point (before the first pulse and
  after each, P + M) ``manoeuvre_axes`` (P + M, 3), ``manoeuvre_point_epoch`` (ISO UTC),
  ``manoeuvre_sun_aspect``, ``manoeuvre_earth_aspect``, ``manoeuvre_earth_radius`` (rad) and
  the flags ``manoeuvre_eclipse``, ``manoeuvre_sun_violation``, ``manoeuvre_earth_violation``;
* with a target orbit: attributes ``amf_epoch`` (ISO UTC), ``amf_requested_inclination``,
  ``amf_requested_raan`` (rad, NaN: free), ``amf_reachable``, ``amf_drift_rate_mean``,
  ``amf_drift_rate_std`` (rad/s); ``amf_position`` (3,) m, ``amf_velocity``, ``amf_delta_v``,
  ``amf_target_velocity`` (3,) m/s, ``amf_delta_v_norm`` m/s, ``amf_inclination``, ``amf_raan``,
  ``amf_latitude`` (rad) (of the burn onto the reachable orbit), ``amf_quantile`` (3,),
  ``amf_penalty`` (3,) m/s, ``amf_inclination_error`` (3,) rad;
* with the firing conditions: attributes ``conditions_epoch`` (ISO UTC), ``conditions_sun_aspect``
  (rad), ``conditions_eclipse``; ``conditions_sun_aspect_limits`` (2,) rad;
* with ``--initial-from``: attributes ``estimate_epoch`` (ISO UTC), ``estimate_source``,
  ``estimate_scale_factor``, ``estimate_scale_factor_sigma`` (NaN: not estimated);
  ``estimate_spin_axis`` (3,), ``estimate_covariance`` (2, 2) rad^2 (East/North at the axis);
* with ``[burn]``: ``burn_parameters`` (9,: thrust N, duration s, nozzle arm m, axial and
  transverse inertia kg m^2, spin rate rad/s, misalignment sigma rad, centre-of-mass offset
  sigma m, nutation sigma rad), ``burn_mean_axis`` (3,), ``burn_covariance`` (2, 2) rad^2,
  ``burn_sampled_name`` / ``burn_sampled_rms`` (3,) rad; attributes ``burn_cone_99`` (rad),
  ``burn_n_used``, ``burn_n_failed``.  The Delta v directions themselves are not stored;
* the constraints over every phase (``firing.constraints``; E events, C checks in all):
  attribute ``constraints_go`` (bool); per event ``constraint_event`` (manoeuvre or burn),
  ``constraint_apogee``, ``constraint_start`` / ``constraint_end`` (ISO UTC),
  ``constraint_step`` (s), ``constraint_samples``, ``constraint_n_checks`` (E,); per check
  ``check_name``, ``check_ok`` (bool), ``check_worst``, ``check_at`` (ISO UTC), ``check_low``,
  ``check_high``, ``check_unit`` (rad or -), ``check_decides`` (bool), the violated interval
  ``check_violated_from`` / ``check_violated_to`` (ISO UTC of the first and last failing sample,
  "" when ok) and ``check_violated_samples`` (C,) (a file without them reads as no interval); for a burn
  NO-GO, attributes ``admissible_found``, ``admissible_offset``, ``admissible_step``,
  ``admissible_max_offset`` (rad), ``admissible_delta_v_penalty`` (m/s),
  ``admissible_inclination_error`` (rad) (NaN: none), ``admissible_reason`` and
  ``admissible_axis`` (3,) (NaN without one).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

from ..models.vectors import radec_from_unit
from ..store.montecarlo_file import add_plan_group, read_plan_group
from .amf_targeting import AmfBurn
from .reorientation import ExecutionErrors, PulseSequence, Thrusters
from .spinning_burn import SpinningBurn
from .burn_budget import BurnTerms
from .constraints import AdmissibleAxis, Check, EventChecks, PlanConstraints
from .handoff import AttitudeEstimate
from .manoeuvre import ManoeuvreEvent, ManoeuvrePlan, PathChecks
from .operations import AmfConsequence, BurnBudget, FiringConditions
from .planning import AttitudeStatistics, FiringPlan, PreBias, SensitivityRow, dispersion_ellipse
from .planning import budget_rows

K_SIGMAS = (1, 2, 3)
"""The ellipses stored (Mahalanobis distance k)."""


def _identity(path: Path):
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


@contextlib.contextmanager
def plan_or_partial(output):
    """Keep ``output`` a complete plan or nothing: the Monte Carlo it ends with goes back to ``.partial`` on failure.

    The phases after the Monte Carlo (sensitivity runs, burn budget, `save_plan`) run with
    the Monte Carlo file already at ``output``.  If they fail or are interrupted (Ctrl-C),
    a file this run put there without its ``/plan`` group is moved back to
    ``<output>.partial``, complete (every block done): ``--resume`` then skips the Monte
    Carlo and runs the later phases again.  A file that was at ``output`` before the run
    (a plan being overwritten) is left alone.
    """
    from ..store.checkpoint import partial_path

    output = Path(output)
    before = _identity(output)
    try:
        yield
    except BaseException:
        now = _identity(output)
        if now is not None and now != before and read_plan_group(output) is None:
            os.replace(output, partial_path(output))
        raise


def save_plan(plan: FiringPlan) -> Path:
    """Add ``plan`` to its Monte Carlo file ``plan.output`` (group ``/plan``); returns the path."""
    pb, stats = plan.prebias, plan.stats
    ellipses = [radec_from_unit(dispersion_ellipse(stats, k)) for k in K_SIGMAS]
    rows = plan.sensitivity
    quantiles = sorted(plan.miss_quantiles)
    attrs = {"scenario": plan.scenario, "firing_apogee": int(plan.firing_apogee),
             "prebias_applied": bool(plan.prebias_applied), "prebias_iterations": int(pb.iterations),
             "prebias_miss": float(pb.miss), "n_samples": int(plan.n_samples), "seed": int(plan.seed),
             "n_used": int(stats.n_used), "n_failed": int(stats.n_failed),
             "attitude_change_mean": float(plan.attitude_change["mean"]),
             "attitude_change_q99": float(plan.attitude_change["q99"])}
    if plan.firing_epoch is not None:
        attrs["firing_epoch"] = str(np.datetime_as_string(np.datetime64(plan.firing_epoch, "ms"))) + "Z"
    datasets = {
        "target": (plan.target, "-"), "prebias_initial_axis": (pb.initial_axis, "-"),
        "prebias_achieved_axis": (pb.achieved_axis, "-"), "unbiased_final_axis": (pb.unbiased_final_axis, "-"),
        "mean_axis": (stats.mean_axis, "-"), "covariance": (stats.covariance, "rad^2"),
        "miss_quantile": (np.asarray(quantiles, dtype=float), "-"),
        "miss": (np.asarray([plan.miss_quantiles[q] for q in quantiles], dtype=float), "rad"),
        "ellipse_k": (np.asarray(K_SIGMAS, dtype=float), "-"),
        "ellipse_ra": (np.stack([ra for ra, _ in ellipses]), "rad"),
        "ellipse_dec": (np.stack([dec for _, dec in ellipses]), "rad"),
        "sensitivity_name": (np.asarray([r.name for r in rows], dtype=str), "-"),
        "sensitivity_variance_fraction": (np.asarray([r.variance_fraction for r in rows], dtype=float), "-"),
        "sensitivity_rank_correlation": (np.asarray([r.rank_correlation or (0.0, 0.0) for r in rows],
                                                    dtype=float).reshape(-1, 2), "-"),
        "sensitivity_has_rank_correlation": (np.asarray([r.rank_correlation is not None for r in rows],
                                                        dtype=bool), "-"),
    }
    for part in (_budget(plan), _manoeuvres(plan.manoeuvres), _amf(plan.amf), _conditions(plan.conditions),
                 _burn(plan.burn), _estimate(plan.estimate), _constraints(plan.constraints)):
        attrs.update(part[0])
        datasets.update(part[1])
    add_plan_group(plan.output, attrs=attrs, datasets=datasets)
    return Path(plan.output)


def _utc(epoch) -> str:
    return str(np.datetime_as_string(np.datetime64(epoch, "ns"))) + "Z"


def _epoch(text) -> np.datetime64:
    return np.datetime64(str(text).rstrip("Z"), "ns")


def _budget(plan: FiringPlan) -> tuple[dict, dict]:
    if not plan.sensitivity and plan.burn is None:
        return {}, {}
    rows, rss, total = budget_rows(plan)
    return {"budget_rss": rss, "budget_total": total}, {
        "budget_term": (np.asarray([r[0] for r in rows], dtype=str), "-"),
        "budget_sigma": (np.asarray([r[1] for r in rows], dtype=float), "rad"),
        "budget_share": (np.asarray([r[2] for r in rows], dtype=float), "-")}


def _manoeuvres(plans) -> tuple[dict, dict]:
    if not plans:
        return {}, {}
    seqs, checks, events = [m.sequence for m in plans], [m.checks for m in plans], [m.event for m in plans]

    def each(get, units, dtype=float):
        return np.asarray([get(x) for x in plans], dtype=dtype), units

    def points(name, units, dtype=float):
        return np.concatenate([np.asarray(getattr(c, name), dtype=dtype) for c in checks]), units

    t_fields = ("thrust", "lever_arm", "isp", "angular_momentum", "spin_rate", "max_pulse_angle", "thrust_axis")
    e_fields = ("thrust_bias", "thrust_noise", "phase_noise", "width_noise")
    return {}, {
        "manoeuvre_apogee": each(lambda m: m.event.apogee, "-", int),
        "manoeuvre_epoch": each(lambda m: _utc(m.epoch), "UTC", str),
        "manoeuvre_path": each(lambda m: m.sequence.path, "-", str),
        "manoeuvre_given_target": each(lambda m: m.event.target is not None, "-", bool),
        "manoeuvre_n_pulses": each(lambda m: m.sequence.n_pulses, "-", int),
        "manoeuvre_delta": each(lambda m: m.sequence.delta, "rad"),
        "manoeuvre_pulse_width": each(lambda m: m.sequence.pulse_width, "s"),
        "manoeuvre_length": each(lambda m: m.sequence.length, "rad"),
        "manoeuvre_duration": each(lambda m: m.sequence.duration, "s"),
        "manoeuvre_propellant": each(lambda m: m.sequence.propellant, "kg"),
        "manoeuvre_predicted_start": (np.stack([m.predicted_start for m in plans]), "-"),
        "manoeuvre_target": (np.stack([m.target for m in plans]), "-"),
        "manoeuvre_sequence_target": (np.stack([q.target for q in seqs]), "-"),
        "manoeuvre_thrusters": (np.asarray([[getattr(e.thrusters, f) for f in t_fields] for e in events]),
                                "N, m, s, N m s, rad/s, rad, -"),
        "manoeuvre_errors": (np.asarray([[getattr(e.errors, f) for f in e_fields] for e in events]), "-, -, rad, -"),
        "manoeuvre_sun_aspect_limits": (np.asarray([e.sun_aspect_limits for e in events], dtype=float), "rad"),
        "manoeuvre_earth_sensor_mount": each(lambda m: _nan_if_none(m.event.earth_sensor_mount), "rad"),
        "manoeuvre_phases": (np.concatenate([q.phases for q in seqs]), "rad"),
        "manoeuvre_axes": (np.concatenate([q.axes for q in seqs]), "-"),
        "manoeuvre_point_epoch": (np.asarray([_utc(t) for c in checks for t in c.epochs], dtype=str), "UTC"),
        "manoeuvre_sun_aspect": points("sun_aspect", "rad"),
        "manoeuvre_earth_aspect": points("earth_aspect", "rad"),
        "manoeuvre_earth_radius": points("earth_radius", "rad"),
        "manoeuvre_eclipse": points("eclipse", "-", bool),
        "manoeuvre_sun_violation": points("sun_violation", "-", bool),
        "manoeuvre_earth_violation": points("earth_violation", "-", bool),
    }


def _load_manoeuvres(d: dict) -> tuple:
    if "manoeuvre_apogee" not in d:
        return ()
    plans, pulse, point = [], 0, 0
    for k, n in enumerate(int(x) for x in d["manoeuvre_n_pulses"]):
        seq = PulseSequence(path=str(d["manoeuvre_path"][k]), start=d["manoeuvre_predicted_start"][k],
                            target=d["manoeuvre_sequence_target"][k], phases=d["manoeuvre_phases"][pulse:pulse + n],
                            delta=float(d["manoeuvre_delta"][k]), pulse_width=float(d["manoeuvre_pulse_width"][k]),
                            length=float(d["manoeuvre_length"][k]), axes=d["manoeuvre_axes"][point:point + n + 1],
                            n_pulses=n, duration=float(d["manoeuvre_duration"][k]),
                            propellant=float(d["manoeuvre_propellant"][k]))
        span = slice(point, point + n + 1)
        checks = PathChecks(np.asarray([_epoch(t) for t in d["manoeuvre_point_epoch"][span]]),
                            *(d[f"manoeuvre_{name}"][span] for name in ("sun_aspect", "earth_aspect", "earth_radius",
                                                                         "eclipse", "sun_violation", "earth_violation")))
        target = d["manoeuvre_target"][k]
        event = ManoeuvreEvent(int(d["manoeuvre_apogee"][k]), Thrusters(*(float(x) for x in d["manoeuvre_thrusters"][k])),
                               seq.path, ExecutionErrors(*(float(x) for x in d["manoeuvre_errors"][k])),
                               tuple(float(x) for x in d["manoeuvre_sun_aspect_limits"][k]),
                               _none_if_nan(d["manoeuvre_earth_sensor_mount"][k]),
                               target if bool(d["manoeuvre_given_target"][k]) else None)
        plans.append(ManoeuvrePlan(event, _epoch(d["manoeuvre_epoch"][k]), d["manoeuvre_predicted_start"][k], target,
                                   seq, checks, None))
        pulse, point = pulse + n, point + n + 1
    return tuple(plans)


def _amf(a: AmfConsequence | None) -> tuple[dict, dict]:
    if a is None:
        return {}, {}
    b, quantiles = a.burn, sorted(a.penalty)
    attrs = {"amf_epoch": _utc(a.epoch), "amf_requested_inclination": a.requested_inclination,
             "amf_requested_raan": _nan_if_none(a.requested_raan),
             "amf_reachable": bool(b.reachable), "amf_drift_rate_mean": a.drift_rate_mean,
             "amf_drift_rate_std": a.drift_rate_std}
    data = {"amf_position": (a.position, "m"), "amf_velocity": (a.velocity, "m/s"), "amf_delta_v": (b.delta_v, "m/s"),
            "amf_target_velocity": (b.target_velocity, "m/s"), "amf_delta_v_norm": (b.delta_v_norm, "m/s"),
            "amf_inclination": (b.inclination, "rad"), "amf_raan": (b.raan, "rad"), "amf_latitude": (b.latitude, "rad"),
            "amf_quantile": (np.asarray(quantiles, dtype=float), "-"),
            "amf_penalty": (np.asarray([a.penalty[q] for q in quantiles]), "m/s"),
            "amf_inclination_error": (np.asarray([a.inclination_error[q] for q in quantiles]), "rad")}
    return attrs, data


def _load_amf(a: dict, d: dict) -> AmfConsequence | None:
    if "amf_epoch" not in a:
        return None
    burn = AmfBurn(d["amf_delta_v"], d["amf_delta_v_norm"], d["amf_target_velocity"], d["amf_inclination"],
                   d["amf_raan"], np.asarray(bool(a["amf_reachable"])), d["amf_latitude"])
    q = [float(x) for x in d["amf_quantile"]]
    return AmfConsequence(_epoch(a["amf_epoch"]), d["amf_position"], d["amf_velocity"], burn,
                          float(a["amf_requested_inclination"]), _none_if_nan(a["amf_requested_raan"]),
                          dict(zip(q, (float(x) for x in d["amf_penalty"]))),
                          dict(zip(q, (float(x) for x in d["amf_inclination_error"]))),
                          float(a["amf_drift_rate_mean"]), float(a["amf_drift_rate_std"]))


def _conditions(c: FiringConditions | None) -> tuple[dict, dict]:
    if c is None:
        return {}, {}
    return ({"conditions_epoch": _utc(c.epoch), "conditions_sun_aspect": c.sun_aspect,
             "conditions_eclipse": bool(c.eclipse)},
            {"conditions_sun_aspect_limits": (np.asarray(c.sun_aspect_limits, dtype=float), "rad")})


def _load_conditions(a: dict, d: dict) -> FiringConditions | None:
    if "conditions_epoch" not in a:
        return None
    return FiringConditions(_epoch(a["conditions_epoch"]), float(a["conditions_sun_aspect"]),
                            bool(a["conditions_eclipse"]), tuple(float(x) for x in d["conditions_sun_aspect_limits"]))


def _nan_if_none(x) -> float:
    return np.nan if x is None else float(x)


def _none_if_nan(x) -> float | None:
    return None if np.isnan(float(x)) else float(x)


def _estimate(e: AttitudeEstimate | None) -> tuple[dict, dict]:
    if e is None:
        return {}, {}
    return ({"estimate_epoch": _utc(e.epoch), "estimate_source": e.source,
             "estimate_scale_factor": _nan_if_none(e.scale_factor),
             "estimate_scale_factor_sigma": _nan_if_none(e.scale_factor_sigma)},
            {"estimate_spin_axis": (e.spin_axis, "-"), "estimate_covariance": (e.covariance, "rad^2")})


def _load_estimate(a: dict, d: dict) -> AttitudeEstimate | None:
    if "estimate_epoch" not in a:
        return None
    return AttitudeEstimate(_epoch(a["estimate_epoch"]), d["estimate_spin_axis"], d["estimate_covariance"],
                            _none_if_nan(a["estimate_scale_factor"]), _none_if_nan(a["estimate_scale_factor_sigma"]),
                            str(a["estimate_source"]))


def estimate_attributes(e: AttitudeEstimate) -> dict:
    """The estimate as the plan file stores it, in one dict of attributes (the axis and covariance as arrays):
    the campaign plan file's header (``store/campaign_file.py``)."""
    attrs, datasets = _estimate(e)
    return {**attrs, **{key: np.asarray(value, dtype=float) for key, (value, _) in datasets.items()}}


def estimate_from_attributes(a: dict) -> AttitudeEstimate | None:
    """The estimate of :func:`estimate_attributes`' dict (a campaign plan file's header); None without one."""
    return _load_estimate(a, a)


def _constraints(p: PlanConstraints | None) -> tuple[dict, dict]:
    if p is None:
        return {}, {}
    events, checks = p.events, [c for e in p.events for c in e.checks]

    def each(get, units, dtype=float, rows=events):
        return np.asarray([get(x) for x in rows], dtype=dtype), units

    attrs = {"constraints_go": bool(p.go)}
    a, extra = p.admissible, {}
    if a is not None:
        attrs.update(admissible_found=a.axis is not None, admissible_offset=_nan_if_none(a.offset),
                     admissible_step=a.step, admissible_max_offset=a.max_offset,
                     admissible_delta_v_penalty=_nan_if_none(a.delta_v_penalty),
                     admissible_inclination_error=_nan_if_none(a.inclination_error), admissible_reason=a.reason)
        extra = {"admissible_axis": (np.full(3, np.nan) if a.axis is None else np.asarray(a.axis, float), "-")}
    return attrs, extra | {
        "constraint_event": each(lambda e: e.event, "-", str), "constraint_apogee": each(lambda e: e.apogee, "-", int),
        "constraint_start": each(lambda e: _utc(e.start), "UTC", str),
        "constraint_end": each(lambda e: _utc(e.end), "UTC", str), "constraint_step": each(lambda e: e.step, "s"),
        "constraint_samples": each(lambda e: e.samples, "-", int),
        "constraint_n_checks": each(lambda e: len(e.checks), "-", int),
        "check_name": each(lambda c: c.name, "-", str, checks), "check_ok": each(lambda c: c.ok, "-", bool, checks),
        "check_worst": each(lambda c: c.worst, "rad or - (check_unit)", float, checks),
        "check_at": each(lambda c: _utc(c.at), "UTC", str, checks),
        "check_low": each(lambda c: c.low, "rad or - (check_unit)", float, checks),
        "check_high": each(lambda c: c.high, "rad or - (check_unit)", float, checks),
        "check_unit": each(lambda c: c.unit, "-", str, checks),
        "check_decides": each(lambda c: c.decides, "-", bool, checks),
        "check_violated_from": each(lambda c: "" if c.ok else _utc(c.violated_from), "UTC", str, checks),
        "check_violated_to": each(lambda c: "" if c.ok else _utc(c.violated_to), "UTC", str, checks),
        "check_violated_samples": each(lambda c: c.violated_samples, "-", int, checks)}


def _load_constraints(a: dict, d: dict) -> PlanConstraints | None:
    if "constraints_go" not in a:
        return None
    nat, n_checks = np.datetime64("NaT", "ns"), len(d["check_name"])
    froms = d.get("check_violated_from", [""] * n_checks)
    tos = d.get("check_violated_to", [""] * n_checks)
    counts = d.get("check_violated_samples", [0] * n_checks)
    checks = [Check(str(n), bool(ok), float(w), _epoch(at), float(lo), float(hi), str(u), bool(by),
                    _epoch(f) if str(f) else nat, _epoch(t) if str(t) else nat, int(k))
              for n, ok, w, at, lo, hi, u, by, f, t, k in zip(d["check_name"], d["check_ok"], d["check_worst"],
                                                              d["check_at"], d["check_low"], d["check_high"],
                                                              d["check_unit"], d["check_decides"], froms, tos,
                                                              counts)]
    events, first = [], 0
    for k, count in enumerate(int(x) for x in d["constraint_n_checks"]):
        events.append(EventChecks(str(d["constraint_event"][k]), int(d["constraint_apogee"][k]),
                                  _epoch(d["constraint_start"][k]), _epoch(d["constraint_end"][k]),
                                  float(d["constraint_step"][k]), int(d["constraint_samples"][k]),
                                  tuple(checks[first:first + count])))
        first += count
    admissible = None
    if "admissible_found" in a:
        admissible = AdmissibleAxis(d["admissible_axis"] if bool(a["admissible_found"]) else None,
                                    _none_if_nan(a["admissible_offset"]), float(a["admissible_step"]),
                                    float(a["admissible_max_offset"]), _none_if_nan(a["admissible_delta_v_penalty"]),
                                    _none_if_nan(a["admissible_inclination_error"]), str(a["admissible_reason"]))
    return PlanConstraints(tuple(events), admissible)


BURN_FIELDS = ("thrust", "duration", "nozzle_arm", "axial_inertia", "transverse_inertia", "spin_rate")


def _burn(b: BurnBudget | None) -> tuple[dict, dict]:
    if b is None:
        return {}, {}
    t = b.terms
    params = [getattr(t.burn, f) for f in BURN_FIELDS] + [t.misalignment_sigma, t.com_offset_sigma, t.nutation_sigma]
    names = sorted(b.sampled)
    return ({"burn_cone_99": b.cone_99, "burn_n_used": int(b.stats.n_used), "burn_n_failed": int(b.stats.n_failed)},
            {"burn_parameters": (np.asarray(params, dtype=float), "N, s, m, kg m^2, kg m^2, rad/s, rad, m, rad"),
             "burn_mean_axis": (b.stats.mean_axis, "-"), "burn_covariance": (b.stats.covariance, "rad^2"),
             "burn_sampled_name": (np.asarray(names, dtype=str), "-"),
             "burn_sampled_rms": (np.asarray([b.sampled[n] for n in names], dtype=float), "rad")})


def _load_burn(a: dict, d: dict) -> BurnBudget | None:
    if "burn_cone_99" not in a:
        return None
    p = [float(x) for x in d["burn_parameters"]]
    terms = BurnTerms(SpinningBurn(*p[:6]), *p[6:])
    stats = AttitudeStatistics(d["burn_mean_axis"], d["burn_covariance"], int(a["burn_n_used"]), int(a["burn_n_failed"]))
    sampled = {str(n): float(v) for n, v in zip(d["burn_sampled_name"], d["burn_sampled_rms"])}
    return BurnBudget(terms, None, stats, float(a["burn_cone_99"]), sampled)


def load_plan(path) -> FiringPlan | None:
    """The plan stored in ``path``, or None if it is a Monte Carlo file without one."""
    found = read_plan_group(path)
    if found is None:
        return None
    a, d = found
    stats = AttitudeStatistics(d["mean_axis"], d["covariance"], int(a["n_used"]), int(a["n_failed"]))
    prebias = PreBias(d["prebias_initial_axis"], d["prebias_achieved_axis"], float(a["prebias_miss"]),
                      int(a["prebias_iterations"]), d["unbiased_final_axis"])
    rows = tuple(
        SensitivityRow(str(name), float(fraction), tuple(float(r) for r in rho) if has else None)
        for name, fraction, rho, has in zip(d["sensitivity_name"], d["sensitivity_variance_fraction"],
                                            d["sensitivity_rank_correlation"], d["sensitivity_has_rank_correlation"])
    )
    miss = {float(q): float(m) for q, m in zip(d["miss_quantile"], d["miss"])}
    return FiringPlan(
        scenario=str(a["scenario"]), firing_apogee=int(a["firing_apogee"]), target=d["target"], prebias=prebias,
        prebias_applied=bool(a["prebias_applied"]), stats=stats, cone_99=miss[0.99], miss_quantiles=miss,
        attitude_change={"mean": float(a["attitude_change_mean"]), "q99": float(a["attitude_change_q99"])},
        sensitivity=rows, n_samples=int(a["n_samples"]), seed=int(a["seed"]), output=str(path),
        firing_epoch=_epoch(a["firing_epoch"]) if "firing_epoch" in a else None,
        manoeuvres=_load_manoeuvres(d), amf=_load_amf(a, d), conditions=_load_conditions(a, d), burn=_load_burn(a, d),
        estimate=_load_estimate(a, d), constraints=_load_constraints(a, d),
    )
