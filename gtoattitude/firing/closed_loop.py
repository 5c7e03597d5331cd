"""The closed loop: attitude determinations between manoeuvres, the closed-loop budget and its linear covariance.

A ``[[determination]]`` table (``scenarios/schema.py``) is an arc of data between two
manoeuvres: from ``start_h`` to ``end_h`` after the previous manoeuvre's apogee, ending
before the apogee of the manoeuvre it serves and after the last perigee before it (so the
axis does not jump across a kick between the arc and the manoeuvre, and the estimate of the axis
at the arc's end is the axis at the manoeuvre).  Its accuracy is a 2-D Gaussian in the tangent
plane of the predicted axis (basis ``models.tangent_plane.tangent_basis``):

* ``sigma_deg`` given: P = sigma^2 I;
* else the inverse of the arc's information matrix (:func:`arc_information`):
  I = sum_k H_k^T H_k / sigma_k^2 over the measurements the scenario's sensors make along the
  arc (``estimation.measurements.simulate_set``: Sun aspect in sunlight and inside the sensor's
  aspect range, every ``[sensor] sample_interval_s``; each Earth sensor's chord and dihedral where
  its beam crosses the Earth; the axis fixed at the nominal predicted one, the orbit the
  two-body osculating ellipse through the manoeuvre apogee's state, the Sun of
  ``models.sun`` and the pole of date of ``models.earth``), H_k = dh_k/dz B the measurement
  Jacobian of ``estimation.measurements.predict`` in the tangent basis B.  This is the axis block
  of the batch's (J^T J)^-1 (``estimation/batch.py``) for an arc without a kick and with the
  biases known (the scale factor and biases not estimated).

The manoeuvre after a determination is planned member by member
(``ManoeuvreEnsembleModel.determination``, ``firing/trims.py``): each member's estimate is its
true axis plus an error drawn from P, its pulses are planned from the estimate to the target
and flown, with their execution errors, on its true axis.

:func:`linear_chain` is the linear covariance analysis of the same chain (no sampling): the 2x2
covariance of the axis offset is carried from the epoch to the last manoeuvre's target and on to
ignition through

* the drift between events: Phi = d(final offset)/d(initial offset) of the nominal propagation
  (central finite differences of ``planning.deterministic_final_axes``, step :data:`FD_STEP`);
  C <- Phi C Phi^T;
* an open-loop manoeuvre: C <- T C T^T + R E R^T, T the parallel transport along the arc
  (``manoeuvre.transport_matrix``), E the pulses' (along, cross) execution covariance
  (``reorientation.endpoint_covariance``), R its axes in the target's basis;
* a closed-loop manoeuvre: end offset e = A dz + G dz_hat + execution, dz_hat = dz + eps, with
  A = de/dz and G = de/dz_hat of the planned-and-flown trim (central differences of
  ``trims.plan_trims`` + ``trims.fly_trims`` without errors);
  C <- (A + G) C (A + G)^T + G P G^T + X, where X is the execution covariance of the member's
  trim vector D (from its estimate to the target, mean D0, covariance T (C + P) T^T): the
  thrust bias moves the end by b D, so E[b^2 D D^T] = s_b^2 (D0 D0^T + T (C + P) T^T), and the
  pulse noise adds n delta^2 (s_F^2 + kappa^2 s_w^2) along D0 and n delta^2 s_psi^2 across it (the
  nominal trim's n, delta, kappa).

The budget at ignition (:func:`offset_quantile`): the p-quantile r of |x| for x ~ N(m, C)
(for m = 0 and unequal sigmas the "Rayleigh quantile with unequal sigmas"), computed
numerically: P(|x| <= r) = int phi(w) [Phi((h - m2)/s2) - Phi((-h - m2)/s2)] dw over the
principal coordinate x1 = m1 + s1 w in [-r, r], h = sqrt(r^2 - x1^2) (scipy ``quad``), then
``brentq`` in r.  The Delta v penalty of an axis error theta at a burn of ideal Delta v V is the
velocity error it leaves, |V (u - u0)| = 2 V sin(theta / 2) (the same magnitude along a direction
theta off the planned one), a monotone function of theta: its quantiles are those of theta.

The Monte Carlo budget (:func:`sample_budget`) takes the members' axes at ignition; the
standard error of a quantile is half the spread of the order statistics at N p +- sqrt(N p (1 - p))
(the binomial interval of the rank, distribution-free).  :func:`chain_rows` and
:func:`determination_rows` give the chain's budgets and its determinations' 1-sigma as rows in
edge units (deg, m/s, h): what the campaign plan file stores (``store/campaign_file.py``) and
``outputs/closed_loop_report.py`` prints.

Frame EME2000; time scale UTC; the orbit of the arc is osculating two-body; angles rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize, special

from ..models.tangent_plane import exp_map, log_map, tangent_basis
from ..models.vectors import angle_between
from ..scenarios.schema import ScenarioError
from .manoeuvre import ManoeuvreEnsembleModel, transport_matrix
from .planning import deterministic_final_axes
from .reorientation import ExecutionErrors, endpoint_covariance, path_direction_at_end
from .trims import fly_trims, plan_trims

FD_STEP = 1e-4
"""Step of the finite-difference partials of the linear covariance analysis, rad (the maps are smooth on
that scale: the trims' pulse counts change by one over ~delta_max / 2, and their end is continuous)."""
QUANTILES = (0.5, 0.99)
"""Quantiles of the budget: the median and the 99 % cone."""
SENSORS = ("sun", "earth")
UNOBSERVABLE = 1e-6
"""Smallest ratio of the information's eigenvalues (a sigma ratio of 1000) of an observable arc: the Sun sensor
alone over hours sees one cone (the Sun moves 0.04 deg/h), ratio ~5e-8 on spinner-leop-loop's arc."""


@dataclass(frozen=True, slots=True)
class DeterminationEvent:
    """One ``[[determination]]`` table: the arc (s after the previous manoeuvre's apogee), sigma (rad) or None."""

    index: int
    apogee: int
    start: float
    end: float
    sigma: float | None
    sensors: tuple[str, ...] | None


def parse_determinations(records) -> tuple[DeterminationEvent, ...]:
    """The ``[[determination]]`` records (SI, ``Scenario.determinations``) as events, in order."""
    return tuple(DeterminationEvent(k, t.apogee, t.start, t.end, t.sigma, t.sensors) for k, t in enumerate(records))


@dataclass(frozen=True, slots=True)
class Arc:
    """The data arc of a determination: epochs (UTC, datetime64[ns]) and positions (EME2000, m), (m,) and (m, 3)."""

    epochs: np.ndarray
    r: np.ndarray


def arc_geometry(model, det: DeterminationEvent, previous_apogee: int, interval: float, where) -> Arc:
    """The arc's epochs (UTC) and positions (EME2000, m), checked against the orbit.

    Raises
    ------
    ScenarioError
        An arc ending after the manoeuvre's apogee, or starting before the last perigee before it.
    """
    from ..propagator.orbit.kepler import elements_from_state, propagate_kepler, state_vectors

    here = f"determination[{det.index}]"
    t0 = model.apogee_state(previous_apogee)[0]
    epoch, r, v, _ = model.apogee_state(det.apogee)
    span = (epoch - t0) / np.timedelta64(1, "s")
    el = elements_from_state(r, v, epoch)
    half = np.pi * np.sqrt(float(el.a) ** 3 / model.setup.model.mu)
    if det.end > span:
        raise ScenarioError(f"{where(f'{here}.end_h')}: must be <= {span / 3600.0:.3f} h (the manoeuvre's apogee "
                            f"{det.apogee}, after the previous manoeuvre's), got {det.end / 3600.0:g}")
    if det.start < span - half:
        raise ScenarioError(f"{where(f'{here}.start_h')}: must be >= {(span - half) / 3600.0:.3f} h (the last "
                            f"perigee before the manoeuvre's apogee {det.apogee}: no kick inside the arc), got "
                            f"{det.start / 3600.0:g}")
    offsets = np.arange(det.start, det.end + 1e-9, interval) - span  # s from the manoeuvre apogee
    moved = propagate_kepler(el, offsets)
    pos, _ = state_vectors(moved)
    return Arc(np.asarray(moved.epoch, dtype="datetime64[ns]"), pos)


def arc_information(arc: Arc, axis, sun_sensor, earth_sensors, *, sensors=SENSORS, dihedral: bool = True):
    """Information matrix (2, 2), rad^-2, of the arc's measurements about ``axis`` (tangent basis at it).

    ``sun_sensor`` a ``models.sun_sensor.SunSensorConfig`` (its noise the rows' sigma), ``earth_sensors``
    ``EarthSensorConfig``s; ``sensors`` which of "sun", "earth" count.  Returns (information,
    measurement counts by kind).
    """
    from ..estimation.measurements import SUN_ASPECT, BiasLayout, predict, simulate_set
    from ..models.earth import pole_of_date
    from ..models.sun import in_eclipse, sun_direction_from_satellite

    z = np.asarray(axis, dtype=float)
    m = len(arc.epochs)
    sun = sun_direction_from_satellite(arc.r, arc.epochs)
    meas = simulate_set(np.arange(m, dtype=float), np.broadcast_to(z, (m, 3)), sun, arc.r, pole_of_date(arc.epochs),
                        in_eclipse(arc.r, arc.epochs), sun_sensor, earth_sensors if "earth" in sensors else (),
                        rng=np.random.default_rng(0), dihedral=dihedral)
    if "sun" not in sensors:
        meas = meas.subset(meas.kind != SUN_ASPECT)
    pred = predict(meas, np.broadcast_to(z, (len(meas), 3)), BiasLayout.for_sensors(meas.earth_sensors))
    h = (pred.d_dz @ tangent_basis(z))[pred.usable] / meas.sigma[pred.usable, None]
    return h.T @ h, meas.subset(pred.usable).counts()


def determination_covariance(model, det: DeterminationEvent, previous_apogee: int, axis, where) -> np.ndarray:
    """Covariance (2, 2), rad^2, of the determined axis about ``axis`` (module docstring).

    The sensors are the ``[sensor]`` and ``[earth_sensors]`` records of ``model.tables``;
    ``where(dotted_key)`` names the scenario's line in messages (``Scenario.where``).

    Raises
    ------
    ScenarioError
        A sensor the scenario does not have, or an arc that leaves the axis unobservable
        (smallest information eigenvalue below :data:`UNOBSERVABLE` of the largest, or no data).
    """
    from ..estimation.config import sun_sensor_config
    from ..estimation.sensor_arcs import EarthSetup

    here = f"determination[{det.index}]"
    if det.sigma is not None:
        return det.sigma**2 * np.eye(2)
    sun_sensor = sun_sensor_config(model.tables.sensor)
    setup = EarthSetup.from_scenario(model.tables)
    sensors = det.sensors or (("sun",) + (("earth",) if setup is not None else ()))
    for name in sensors:
        if name not in SENSORS:
            raise ScenarioError(f"{where(f'{here}.sensors')}: each entry must be one of {', '.join(SENSORS)}, "
                                f"got {name!r}")
        if name == "earth" and setup is None:
            raise ScenarioError(f"{where(f'{here}.sensors')}: 'earth' needs an [earth_sensors] table")
    arc = arc_geometry(model, det, previous_apogee, sun_sensor.sample_interval, where)
    info, counts = arc_information(arc, axis, sun_sensor, () if setup is None else setup.sensors, sensors=sensors,
                                   dihedral=True if setup is None else setup.dihedral)
    eig = np.linalg.eigvalsh(info)
    if eig[-1] <= 0.0 or eig[0] < UNOBSERVABLE * eig[-1]:
        raise ScenarioError(f"{where(here)}: the arc's data ({counts or 'none'}) leave the axis unobservable; "
                            "use more sensors or a longer arc, or give sigma_deg")
    return np.linalg.inv(info)


def determiner(model, events, determinations, where):
    """``plan_chain``'s ``determine(k, start)`` for the scenario's determinations (None for the other manoeuvres)."""
    by_apogee = {d.apogee: d for d in determinations}

    def determine(k, start):
        det = by_apogee.get(events[k].apogee)
        if det is None:
            return None
        return determination_covariance(model, det, events[k - 1].apogee, start, where)

    return determine


def check_arcs_after_manoeuvres(plans, determinations, where) -> None:
    """Each arc starts after the previous manoeuvre's pulses end (else ScenarioError)."""
    apogees = [p.event.apogee for p in plans]
    for det in determinations:
        k = apogees.index(det.apogee)
        duration = plans[k - 1].sequence.duration
        if det.start < duration:
            raise ScenarioError(f"{where(f'determination[{det.index}].start_h')}: must be >= "
                                f"{duration / 3600.0:.3f} h (the end of the manoeuvre at apogee {apogees[k - 1]}), "
                                f"got {det.start / 3600.0:g}")


# ----------------------------------------------------------------------------------------------
# Quantiles of a 2-D Gaussian offset
# ----------------------------------------------------------------------------------------------


def offset_probability(r: float, cov, mean=(0.0, 0.0)) -> float:
    """P(|x| <= r) for x ~ N(mean, cov) in the plane (module docstring)."""
    eig, vec = np.linalg.eigh(np.asarray(cov, dtype=float))
    s1, s2 = np.sqrt(np.maximum(eig[::-1], 0.0))
    m1, m2 = vec[:, ::-1].T @ np.asarray(mean, dtype=float)
    if s1 == 0.0:
        return float(np.hypot(m1, m2) <= r)

    def inner(w):
        x1 = m1 + s1 * w
        h = np.sqrt(max(r * r - x1 * x1, 0.0))
        if s2 == 0.0:
            across = float(-h <= m2 <= h)
        else:
            across = special.ndtr((h - m2) / s2) - special.ndtr((-h - m2) / s2)
        return np.exp(-0.5 * w * w) / np.sqrt(2.0 * np.pi) * across

    lo, hi = (-r - m1) / s1, (r - m1) / s1
    value, _ = integrate.quad(inner, lo, hi, epsabs=1e-12, epsrel=1e-10, limit=200)
    return float(value)


def offset_quantile(p: float, cov, mean=(0.0, 0.0)) -> float:
    """The r with P(|x| <= r) = p, x ~ N(mean, cov) (rad if cov is rad^2)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), got {p!r}")
    scale = float(np.sqrt(np.trace(cov))) + float(np.hypot(*mean))
    if scale == 0.0:
        return 0.0
    return float(optimize.brentq(lambda r: offset_probability(r, cov, mean) - p, 0.0, 20.0 * scale, xtol=1e-14 * scale,
                                 rtol=1e-12))


def delta_v_penalty(theta, delta_v: float):
    """Velocity error 2 V sin(theta / 2), m/s, of a burn of ideal Delta v ``delta_v`` pointed ``theta`` rad off."""
    return 2.0 * float(delta_v) * np.sin(0.5 * np.asarray(theta, dtype=float))


# ----------------------------------------------------------------------------------------------
# Budgets
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Budget:
    """The axis budget at ignition: quantiles of the angle from the target (rad) and of the Delta v penalty (m/s).

    ``cone`` and ``penalty`` map each of :data:`QUANTILES` to the value; ``cone_error`` to its
    standard error (Monte Carlo; zeros for the linear analysis); ``covariance`` the 2x2 axis
    offset covariance (rad^2, tangent basis at the target); ``n_samples`` 0 for the linear analysis.
    """

    cone: dict
    penalty: dict
    cone_error: dict
    covariance: np.ndarray
    n_samples: int


def quantile_error(x, p: float) -> float:
    """Standard error of the p-quantile of the sample ``x`` (module docstring)."""
    x = np.sort(np.asarray(x, dtype=float))
    n = x.size
    half = np.sqrt(n * p * (1.0 - p))
    lo, hi = int(np.clip(np.floor(n * p - half), 0, n - 1)), int(np.clip(np.ceil(n * p + half), 0, n - 1))
    return float(0.5 * (x[hi] - x[lo]))


def sample_budget(z, target, delta_v: float, status=None) -> Budget:
    """The Monte Carlo budget of the members' axes ``z`` (n, 3) at ignition about ``target`` (members ``status`` == 0)."""
    z = np.asarray(z, dtype=float)
    if status is not None:
        z = z[np.asarray(status) == 0]
    theta = angle_between(z, np.asarray(target, dtype=float))
    offsets = log_map(target, tangent_basis(target), z)
    cone = {p: float(np.quantile(theta, p)) for p in QUANTILES}
    return Budget(cone, {p: float(delta_v_penalty(c, delta_v)) for p, c in cone.items()},
                  {p: quantile_error(theta, p) for p in QUANTILES}, np.cov(offsets, rowvar=False), int(z.shape[0]))


def _drift_matrix(stage, start) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (2, 2), nominal end (3,)) of the stage from ``start`` (central differences, :data:`FD_STEP`)."""
    b = tangent_basis(start)
    d = FD_STEP * np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    ends = deterministic_final_axes(stage.with_initial_axis(start), exp_map(start, b, d))
    e = log_map(ends[0], tangent_basis(ends[0]), ends[1:])
    return np.column_stack([(e[0] - e[1]), (e[2] - e[3])]) / (2.0 * FD_STEP), ends[0]


def _closed_loop_partials(model: ManoeuvreEnsembleModel, start) -> tuple[np.ndarray, np.ndarray]:
    """(A, G): partials (2, 2) of the trim's end offset (basis at the target) w.r.t. the true and estimated start."""
    target = model.after.initial_axis
    b, bt = tangent_basis(start), tangent_basis(target)
    steps = FD_STEP * np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    zero = np.zeros((4, 2))
    true = exp_map(start, b, np.vstack([steps, zero]))
    est = exp_map(start, b, np.vstack([zero, steps]))
    plans = plan_trims(est, target, model.sun, model.event.thrusters, model.event.path)
    e = log_map(target, bt, fly_trims(true, plans, model.sun, model.event.thrusters, ExecutionErrors(), None))

    def jac(rows):
        return np.column_stack([e[rows[0]] - e[rows[1]], e[rows[2]] - e[rows[3]]]) / (2.0 * FD_STEP)

    return jac((0, 1, 2, 3)), jac((4, 5, 6, 7))


def _along_cross(seq, target) -> np.ndarray:
    """(2, 2): columns the along-path and cross-path unit vectors at the end, in the target's basis."""
    u = path_direction_at_end(seq)
    bt = tangent_basis(target)
    return np.column_stack([bt.T @ u, bt.T @ np.cross(target, u)])


def _pulse_noise(seq, thrusters, errors) -> tuple[float, float]:
    """(along, cross) variances of the pulse-to-pulse errors of ``seq`` (``endpoint_covariance`` without the bias)."""
    cov = endpoint_covariance(seq, thrusters, dataclasses.replace(errors, thrust_bias=0.0))
    return float(cov[0, 0]), float(cov[1, 1])


@dataclass(frozen=True, slots=True)
class LinearStep:
    """The covariance (2, 2) rad^2 after one step of the linear chain, with its label."""

    label: str
    covariance: np.ndarray


def linear_chain(chain: tuple[ManoeuvreEnsembleModel, ...], initial_covariance=None, *, target,
                 delta_v: float, stage=None) -> tuple[Budget, tuple[LinearStep, ...]]:
    """Linear covariance analysis of the manoeuvre chain ``chain`` (``plans[0].model.chain``; module docstring).

    ``initial_covariance`` (2, 2) rad^2 of the axis at the epoch (tangent basis at the first stage's
    initial axis; default 0); ``target`` the axis at ignition the budget is about; ``delta_v`` the
    burn's ideal Delta v, m/s; ``stage`` the model to ignition when ``chain`` is empty (no manoeuvre:
    the drift alone).  Returns the budget at ignition and the covariance after each step.
    """
    z = np.asarray(chain[0].before.initial_axis if chain else stage.initial_axis, dtype=float)
    cov = np.zeros((2, 2)) if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    steps = []
    for k, node in enumerate(chain):
        phi, z = _drift_matrix(node.before, z)
        cov = phi @ cov @ phi.T
        steps.append(LinearStep(f"drift to manoeuvre {k + 1}", cov))
        seq, target_k = node.sequence, node.after.initial_axis
        t = transport_matrix(seq.start, target_k)
        errors, thrusters = node.event.errors, node.event.thrusters
        if node.determination is None:
            e = endpoint_covariance(seq, thrusters, errors)
            r = _along_cross(seq, target_k)
            cov = t @ cov @ t.T + r @ e @ r.T
        else:
            p = np.asarray(node.determination, dtype=float)
            a, g = _closed_loop_partials(node, seq.start)
            d0 = -log_map(target_k, tangent_basis(target_k), seq.start)
            along, cross = _pulse_noise(seq, thrusters, errors)
            r = _along_cross(seq, target_k)
            x = errors.thrust_bias**2 * (np.outer(d0, d0) + t @ (cov + p) @ t.T) + r @ np.diag([along, cross]) @ r.T
            cov = (a + g) @ cov @ (a + g).T + g @ p @ g.T + x
        steps.append(LinearStep(f"manoeuvre {k + 1}" + (" (closed loop)" if node.determination is not None else ""),
                                cov))
        z = np.asarray(target_k, dtype=float)
    last = chain[-1].after if chain else stage
    phi, z_end = _drift_matrix(last, z)
    # offsets about the nominal end, re-expressed about the target (the nominal miss as a mean)
    basis_t = tangent_basis(target)
    mean = log_map(target, basis_t, z_end)
    m = transport_matrix(z_end, target)
    cov = m @ phi @ cov @ phi.T @ m.T
    steps.append(LinearStep("drift to ignition", cov))
    cone = {p: offset_quantile(p, cov, mean) for p in QUANTILES}
    budget = Budget(cone, {p: float(delta_v_penalty(c, delta_v)) for p, c in cone.items()},
                    {p: 0.0 for p in QUANTILES}, cov, 0)
    return budget, tuple(steps)


# ----------------------------------------------------------------------------------------------
# The chain before the first burn of a campaign
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ClosedLoopChain:
    """The manoeuvre chain to the first burn, closed loop and open loop, with its linear covariance.

    ``closed``/``open`` the Monte Carlo budgets (``open`` None when not flown), ``linear`` the
    linear analysis of the closed chain and its ``steps``, ``open_linear`` that of the open chain; ``axes`` (n, 3) the closed-loop
    members' axes at the first burn's apogee (EME2000), ``status`` theirs; ``target`` the first
    burn's attitude; ``delta_v`` its ideal Delta v (m/s); ``plans`` the manoeuvre plans.
    """

    closed: Budget
    open: Budget | None
    linear: Budget
    steps: tuple
    axes: np.ndarray
    status: np.ndarray
    target: np.ndarray
    delta_v: float
    plans: tuple
    determinations: tuple
    open_linear: Budget


def _closed_chain(scenario, setup, nominal, push: bool, determined: bool = True) -> tuple:
    """(model to the first burn, manoeuvre events, determinations, push mass or None, closed-loop plans).

    ``determined`` False: the plans without the determinations' covariances (the nominal sequences
    do not depend on them, ``manoeuvre.plan_chain``), which are then not computed.
    """
    from ..montecarlo.propagation import ScenarioEnsembleModel
    from .campaign import passes_before_apogee
    from .commands import manoeuvre_mass
    from .manoeuvre import parse_manoeuvres, plan_chain

    model = ScenarioEnsembleModel.from_scenario(scenario, setup=setup)
    passes = passes_before_apogee(scenario.apogee_burns[0].apogee, float(setup.elements.mean_anomaly))
    model = model.with_revolutions(passes)
    events = parse_manoeuvres(scenario.manoeuvres, angular_momentum=setup.angular_momentum,
                              spin_rate=scenario.attitude.spin_rate)
    if events[-1].apogee >= passes:
        raise ScenarioError(f"{scenario.where(f'manoeuvre[{len(events) - 1}].apogee')}: must be before the first "
                            f"burn (after {passes} loop passes), got {events[-1].apogee}")
    dets = parse_determinations(scenario.determinations)
    mass = manoeuvre_mass(scenario.records) if push else None
    determine = determiner(model, events, dets, scenario.where) if determined else None
    _, plans = plan_chain(model, events, nominal.records[0].direction, determine=determine, push_mass=mass)
    return model, events, dets, mass, plans


def nominal_chain(scenario, setup, nominal) -> tuple:
    """The chain's nominal plans (``manoeuvre.ManoeuvrePlan``, in order), as :func:`chain_pushes` plans them.

    Planned as :func:`campaign_chain` plans the chain (on ``nominal``'s first burn attitude, the
    stages after each manoeuvre on the orbit its pulses push when a mass is known), without the
    determinations' covariances: the sequences ``propagate`` flies (``operations.nominal_manoeuvres``).
    """
    return _closed_chain(scenario, setup, nominal, True, determined=False)[4]


def plan_pushes(plans, mass) -> tuple:
    """The pushes (``campaign.Push``, in order) of the manoeuvre plans ``plans`` (apogees counted from the epoch)
    flown from the mass ``mass`` kg (``propellant.manoeuvre_impulses``); () without a mass."""
    from .campaign import Push
    from .propellant import manoeuvre_impulses

    return tuple(Push(int(p.event.apogee), epoch, np.asarray(dv, dtype=float), float(p.sequence.propellant))
                 for p, (epoch, dv) in zip(plans, manoeuvre_impulses(plans, mass)))


def chain_pushes(scenario, setup, nominal) -> tuple:
    """The nominal chain's pushes on the campaign's orbit before the first burn (``campaign.Push``, in order).

    The chain of :func:`nominal_chain`, each manoeuvre's impulse and propellant as ``propagate``
    applies them (``propellant.manoeuvre_impulses`` on ``commands.manoeuvre_mass``); () without a mass.
    """
    from .commands import manoeuvre_mass

    return plan_pushes(nominal_chain(scenario, setup, nominal), manoeuvre_mass(scenario.records))


def campaign_chain(scenario, setup, nominal, *, n_members: int, seed: int, open_loop: bool = True,
                   push: bool = True, dispersions=None, progress=None, start=None) -> ClosedLoopChain:
    """Fly the scenario's ``[[manoeuvre]]`` chain to its first ``[[apogee_burn]]`` (closed loop where determined).

    The chain (``manoeuvre.plan_chain``) ends on the first burn's commanded attitude at the
    loop passes before it (``campaign.passes_before_apogee``); the last manoeuvre's target is its
    pre-bias.  The Monte Carlo (``montecarlo.runner.run_in_memory``, ``n_members`` members,
    ``seed``) flies the scenario's ``[dispersions]`` (or the record ``dispersions``, a
    ``--dispersions`` file's) and the manoeuvres' execution errors, with the determinations'
    errors; ``open_loop`` also flies the same chain without determinations.
    ``push``: the stages after each manoeuvre fly the orbit pushed by its pulses
    (``plan_chain(push_mass=)``, the scenario's ``manoeuvre_mass``; none without a mass).
    The campaign's own orbit to the first burn is pushed when ``nominal`` carries the pushes
    (:func:`chain_pushes`, ``campaign.plan_campaign(pushes=)``, as ``plan`` solves it).
    ``start`` (a ``chain_restart.ChainStart``): the chain restarted at a determined axis, the
    manoeuvres before it flown (its ``history``), those after it planned from its axis, the members'
    axes drawn from its covariance (``handoff.AttitudeEstimate.apply_to``, the initial covariance of
    the linear analysis too), closed loop through the determinations it keeps; ``plans`` then
    holds the history and the manoeuvres planned after it, apogees counted from the epoch.
    """
    from ..montecarlo.runner import MonteCarloProblem, run_in_memory
    from ..montecarlo.dispersions import parse_dispersions
    from ..montecarlo.sampling import BlockPlan
    from .manoeuvre import plan_chain

    first = nominal.records[0]
    if start is None:
        model, events, dets, mass, closed_plans = _closed_chain(scenario, setup, nominal, push)
        flown = closed_plans
    else:
        model, events, dets, mass = start.model, start.events, start.determinations, start.mass if push else None
        _, closed_plans = plan_chain(model, events, first.direction, determine=start.determine, push_mass=mass)
        flown = start.history + start.absolute(closed_plans)
    check_arcs_after_manoeuvres(flown, dets, scenario.where)
    spec = parse_dispersions(scenario.dispersions if dispersions is None else dispersions, model.nominal_inputs(),
                             scenario.where)
    if spec.variability is None and model.setup.model.variability is not None:  # as problem_from_scenario
        spec = dataclasses.replace(spec, variability=model.setup.model.variability)
    initial = None if spec.attitude is None else spec.attitude.covariance_matrix
    if start is not None:  # the determined axis's covariance (and FMF scale factor) in place of the scenario's
        spec, initial = start.estimate.apply_to(spec), start.estimate.covariance
    plan = BlockPlan(int(n_members))

    def fly(plans):
        out = run_in_memory(MonteCarloProblem(plans[0].model if plans else model, spec, seed, plan), progress=progress)
        return out["outputs/z_final"], out["outputs/status"]

    def linear(plans):
        return linear_chain(plans[0].model.chain if plans else (), initial, target=first.direction,
                            delta_v=first.delta_v, stage=model)

    z, status = fly(closed_plans)
    closed = sample_budget(z, first.direction, first.delta_v, status)
    _, open_plans = plan_chain(model, events, first.direction, push_mass=mass)
    opened = None
    if open_loop:
        z_open, status_open = fly(open_plans)
        opened = sample_budget(z_open, first.direction, first.delta_v, status_open)
    closed_linear, steps = linear(closed_plans)
    return ClosedLoopChain(closed, opened, closed_linear, steps, z, status, first.direction, float(first.delta_v),
                           flown, dets, linear(open_plans)[0])


def pushed_chain(scenario, setup, campaign) -> tuple:
    """(the chain's nominal plans, the nominal ``campaign.FlownCampaign``) of a scenario with a ``[[manoeuvre]]`` chain.

    The chain ends on the first burn's attitude, which depends on the orbit the chain's pulses
    push: a fixed point.  The campaign is solved (``campaign.plan_campaign``) and the chain
    planned on its first burn's attitude (:func:`nominal_chain`); when the chain pushes the orbit
    (a mass is known), the campaign is solved again on the pushed orbit with the mass the pulses
    leave, carrying the pushes (:func:`chain_pushes`), the chain planned again on that attitude,
    and the campaign solved once more with this chain's pushes.  On spinner-leop-loop the first
    push moves the burn's attitude by 0.016 deg, the second by 1.3e-5 deg (its pushes by 0.6 mm/s,
    the ignition by 7 ms): the chain's last target is the burn's attitude to 1.3e-5 deg and the
    campaign carries exactly the chain's pushes.  ``plan`` flies this campaign; ``propagate``
    flies these plans and this campaign.
    """
    from .campaign import plan_campaign
    from .commands import manoeuvre_mass

    mass = manoeuvre_mass(scenario.records)
    nominal = plan_campaign(campaign, setup)
    plans = nominal_chain(scenario, setup, nominal)
    if mass is None:
        return plans, nominal
    plans = nominal_chain(scenario, setup, plan_campaign(campaign, setup, plan_pushes(plans, mass)))
    return plans, plan_campaign(campaign, setup, plan_pushes(plans, mass))


def pushed_campaign(scenario, setup, campaign):
    """The nominal ``campaign.FlownCampaign`` of a scenario with a ``[[manoeuvre]]`` chain, as ``plan`` flies it
    (:func:`pushed_chain`)."""
    return pushed_chain(scenario, setup, campaign)[1]


def first_burn_target(scenario, setup=None, nominal=None) -> tuple[int, np.ndarray, float]:
    """(loop passes before the first ``[[apogee_burn]]``, its commanded attitude (3,), its ideal Delta v m/s)."""
    from ..scenarios.build import build_setup
    from .campaign import parse_campaign, passes_before_apogee, plan_campaign

    setup = build_setup(scenario) if setup is None else setup
    nominal = plan_campaign(parse_campaign(scenario), setup) if nominal is None else nominal
    passes = passes_before_apogee(scenario.apogee_burns[0].apogee, float(setup.elements.mean_anomaly))
    return passes, nominal.records[0].direction, float(nominal.records[0].delta_v)


def scenario_determiner(model, events, offset: int = 0):
    """``plan_chain``'s ``determine`` for the scenario of ``model`` (a ``ScenarioEnsembleModel`` from its epoch).

    ``events`` may be counted from a restart ``offset`` passes after the epoch (an estimate's);
    the determinations' apogees are the scenario's.  None when the scenario has no determination.
    """
    from ..scenarios.loader import locator

    dets = parse_determinations(model.tables.determinations)
    if not dets:
        return None
    absolute = tuple(dataclasses.replace(e, apogee=e.apogee + offset) for e in events)
    return determiner(model, absolute, dets, locator(model.scenario_text, model.label))


def check_chain(scenario, model, setup=None, nominal=None) -> str:
    """Plan the scenario's manoeuvre chain with its determinations (their arcs and accuracies); a summary phrase.

    Raises the ``ScenarioError`` of a determination whose arc does not fit the orbit or the
    chain (:func:`arc_geometry`, :func:`check_arcs_after_manoeuvres`) or leaves the axis
    unobservable; "" without determinations.
    """
    from .manoeuvre import parse_manoeuvres, plan_chain
    from .firing_target import firing_target

    dets = parse_determinations(scenario.determinations)
    if not dets:
        return ""
    events = parse_manoeuvres(scenario.manoeuvres, angular_momentum=model.setup.angular_momentum,
                              spin_rate=scenario.attitude.spin_rate)
    if scenario.apogee_burns:
        passes, direction, _ = first_burn_target(scenario, setup, nominal)
    else:
        passes, direction = firing_target(model, scenario.firing)
    chain_model = model.with_revolutions(passes)
    _, plans = plan_chain(chain_model, events, direction,
                          determine=determiner(chain_model, events, dets, scenario.where))
    check_arcs_after_manoeuvres(plans, dets, scenario.where)
    sigmas = [np.degrees(np.sqrt(np.linalg.eigvalsh(p.model.determination)))[::-1] for p in plans
              if p.model.determination is not None]
    return "; " + ", ".join(f"determination at apogee {d.apogee}: {s[0]:.4f}/{s[1]:.4f} deg" for d, s in
                            zip(dets, sigmas))


# ----------------------------------------------------------------------------------------------
# As tables (edge units), for the campaign plan file and the report
# ----------------------------------------------------------------------------------------------


def _percent(p: float) -> int:
    return round(100 * p)


def budget_row(loop: str, budget: Budget, delta_v: float) -> dict:
    """One budget as a row of numbers (deg, m/s; key names carry the unit); ``method`` "monte carlo" or "linear".

    ``cone_<q>_deg``, ``cone_<q>_error_deg`` (0 for the linear analysis), ``penalty_<q>_m_s`` for each
    of :data:`QUANTILES` (q in percent), the principal 1-sigma of the offset covariance, the sample size
    (0 for the linear analysis) and the burn's ideal Delta v.
    """
    major, minor = np.degrees(np.sqrt(np.maximum(np.linalg.eigvalsh(budget.covariance)[::-1], 0.0)))
    row = {"loop": loop, "method": "monte carlo" if budget.n_samples else "linear", "n_samples": int(budget.n_samples),
           "delta_v_m_s": float(delta_v)}
    for p in QUANTILES:
        row[f"cone_{_percent(p)}_deg"] = float(np.degrees(budget.cone[p]))
        row[f"cone_{_percent(p)}_error_deg"] = float(np.degrees(budget.cone_error[p]))
        row[f"penalty_{_percent(p)}_m_s"] = float(budget.penalty[p])
    row["sigma_major_deg"], row["sigma_minor_deg"] = float(major), float(minor)
    return row


def chain_rows(chain: ClosedLoopChain) -> list[dict]:
    """The chain's budgets at the first ignition, one :func:`budget_row` each: closed loop (Monte Carlo, linear),
    open loop (Monte Carlo when flown, linear)."""
    budgets = [("closed", chain.closed), ("closed", chain.linear)]
    budgets += [] if chain.open is None else [("open", chain.open)]
    return [budget_row(loop, b, chain.delta_v) for loop, b in budgets + [("open", chain.open_linear)]]


def determination_rows(chain: ClosedLoopChain) -> list[dict]:
    """One row a determination of the chain: its manoeuvre's apogee, its arc (h after the previous manoeuvre's
    apogee) and the principal 1-sigma (deg) of the determined axis."""
    determined = [p for p in chain.plans if p.model.determination is not None]
    rows = []
    for det, plan in zip(chain.determinations, determined, strict=True):
        major, minor = np.degrees(np.sqrt(np.maximum(np.linalg.eigvalsh(plan.model.determination)[::-1], 0.0)))
        rows.append({"apogee": int(det.apogee), "start_h": det.start / 3600.0, "end_h": det.end / 3600.0,
                     "sigma_major_deg": float(major), "sigma_minor_deg": float(minor)})
    return rows
