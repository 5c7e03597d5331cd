"""The multi-revolution propagator: one perigee kick per revolution, for a whole ensemble.

Between passes the orbit moves on J2 *mean* elements (secular drift of Omega, omega and M,
``propagator/j2.py``); the spin axis is inertially fixed there (the FMF torque acts only
near perigee, Eq. 46 and the text after Eq. 47).  At each perigee the loop

1. advances every member to its next mean-perigee passage (M_mean = 0);
2. converts the mean elements to osculating ones (``j2.mean_to_osculating``); the
   *osculating* a, e and perigee frame A (Eq. 59b) at that epoch feed the kick, because
   they describe the actual ellipse the satellite flies through the atmosphere (the J2
   short-period terms move the perigee radius by up to a few km at GTO, about 10 % of H_p);
3. finds the actual perigee point r_p xi_p of the osculating ellipse, its WGS 84 geodetic
   altitude, latitude and longitude, and evaluates rho_p and H_p there;
4. multiplies rho_p by the scenario's constant multiplier and by the variability factor
   exp(x_k), x_k an AR(1) state carried across passes (``models/variability.py``);
5. applies the kick (``kick.asymptotic_kick_arrays``: the Laplace series of Eq. 55 with the
   next term in 1/beta, the face-switch split and the near-axial rule, see ``kick.py``;
   quadrature of Eq. 52 selectable) and optionally the drag decay of the mean a and e
   (``drag_decay.drag_decay_per_pass``);
6. records the pass (:data:`RECORD_FIELDS`).

|H| is kept constant: the spin-averaged torque of Eq. (43b) is along z x v, normal to z,
so it turns H without changing its length (spin-down effects are neglected, as in the
paper's section on FMF).

Stops: after ``n_revolutions`` passes; a member whose next perigee falls after
``end_epoch`` stops with status END_EPOCH; one whose actual perigee altitude is below
``model.reentry_altitude`` (or below the kick's 100-km limit) stops with status REENTERED
(``propagator/state.py`` has the table).  A stopped member keeps its state; its later
records repeat its last values with zero kick, and no NaN is produced.

Speed: the loop runs over revolutions only; every step is a vector operation over members.
Inputs are validated once, at the entry of :func:`propagate_ensemble` (and the atmosphere's
output once per call to it); inside the loop the kick is called through its non-validating
entry point and the records are preallocated and written row by row.  Without drag decay the
orbit does not depend on the attitude, so when all members share one orbit (the case of
``gtoattitude propagate --samples`` and of the Monte Carlo without orbit dispersions) the
perigee epochs, the geometry, the Sun, the stops and the atmosphere of *all* passes are
computed before the loop in one vector call each (an NRLMSIS run is one fly-through MSIS
call); the loop then only draws the density factors and applies one kick per pass to all
members, and the pass quantities go into the records in one operation per field.  Otherwise
the geometry is computed per pass (once per pass for members sharing one orbit).  For
dispersed orbits, ``density_sampling="reference"`` calls the atmosphere once per pass at the
median perigee and scales each member by the local exponential profile.  An atmosphere with
per-member indices (``n_members`` set, e.g. ``NRLMSISAtmosphere.with_member_indices`` for
dispersed F10.7/Ap) is cut to the members of each call with ``take`` and evaluated for every
member (shared orbit: one fly-through call over passes x members; "reference": each member's
own indices at the reference perigee).  The Sun position of a pass is computed once, for the
Sun direction and the shadow.

Performance (``scripts/bench_propagate.py``, 2-core machine shared with other jobs):
one satellite x 1000 revolutions (MARECS-A) 29 ms, of which 5 ms in the kick (target 50 ms;
was 1.2 s); 1e5 members x 100 revolutions with variability 1.4 s at lambda_p = 90 deg (0.9 s
in the kick; 2.9 s for the first large run of a process, which also touches fresh memory)
and 1.0 s with the MARECS-A axis (target 5 s; were 18.7 s and ~166 s); the same with
NRLMSIS 2.1 (one fly-through call) 1.4 s.  The remaining loop cost is ~25 us per pass plus
~55 ns per member-pass (mostly the per-block density draws and first-touch writes of the records).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import choice, in_range, positive
from ..constants import MU_EARTH, R_EARTH
from ..models.earth import geodetic_from_eci, local_solar_time
from ..models.generic_torque import TorqueCoefficients
from ..models.sun import in_eclipse, sun_aspect_angle, sun_position
from ..models.variability import DensityVariability
from . import j2
from .drag_decay import drag_decay_per_pass
from .kick import (MIN_PERIGEE_ALTITUDE, WARN_TOL, KickArrays, asymptotic_kick_arrays, cone_clock_angles,
                   kick_from_coefficients)
from .orbit import KeplerElements, perigee_frame, perigee_position, propagate_kepler
from .state import ACTIVE, END_EPOCH, REENTERED, EnsembleState

KICK_METHODS = ("asymptotic", "quadrature")
DRAG_METHODS = ("king-hele", "quadrature")
DENSITY_SAMPLING = ("member", "reference")

RECORD_FIELDS: dict[str, tuple[tuple[int, ...], str, str, str]] = {
    # name: (trailing shape, dtype, unit, meaning)
    "epoch": ((), "datetime64[ns]", "UTC", "epoch of the pass (mean-perigee passage)"),
    "mean_elements": ((6,), "float64", "m, -, rad, rad, rad, rad",
                      "J2 mean a, e, i, raan, argp, M at the pass (before drag decay)"),
    "osculating_elements": ((6,), "float64", "m, -, rad, rad, rad, rad",
                            "osculating a, e, i, raan, argp, M at the pass (feed the kick)"),
    "altitude": ((), "float64", "m", "WGS 84 geodetic altitude of the actual perigee"),
    "latitude": ((), "float64", "rad", "geodetic latitude of the perigee"),
    "longitude": ((), "float64", "rad", "east longitude of the perigee"),
    "local_solar_time": ((), "float64", "h", "local solar time at the perigee"),
    "density": ((), "float64", "kg/m^3", "rho_p used by the kick (model x multiplier x factor)"),
    "scale_height": ((), "float64", "m", "H_p at the perigee"),
    "density_factor": ((), "float64", "-", "variability factor exp(x_k) of this pass"),
    "beta": ((), "float64", "-", "beta = a e / H_p, Eq. (47)"),
    "lam_p": ((), "float64", "rad", "cone angle lambda_p of z from eta_p, Eq. (48)"),
    "mu_p": ((), "float64", "rad", "clock angle mu_p, Eq. (48)"),
    "delta_z": ((3,), "float64", "-", "spin-axis change z+ - z-, EME2000, Eq. (60)"),
    "delta_z_norm": ((), "float64", "rad", "|delta z|, Eq. (62)"),
    "kick_error_estimate": ((), "float64", "rad", "estimated absolute error of delta_z (kick.py)"),
    "spin_axis_before": ((3,), "float64", "-", "unit spin axis before the pass, EME2000"),
    "spin_axis_after": ((3,), "float64", "-", "unit spin axis after the pass, EME2000"),
    "ra": ((), "float64", "rad", "right ascension of the spin axis after the pass, in [0, 2 pi)"),
    "dec": ((), "float64", "rad", "declination of the spin axis after the pass"),
    "sun_direction": ((3,), "float64", "-", "unit Sun direction at the pass, EME2000"),
    "sun_aspect": ((), "float64", "rad", "Sun aspect angle arccos(z+ . s), Eq. (63)"),
    "eclipse": ((), "bool", "-", "perigee in the Earth's shadow"),
    "status": ((), "int8", "-", "status code after the pass (propagator/state.py)"),
}
"""Every per-pass quantity :func:`propagate_ensemble` can record: arrays (n_passes, N, ...)."""

class _KickRecord:
    """One kick's recordable quantities (``kick.KickArrays``); the cone and clock angles computed once."""

    def __init__(self, kick: KickArrays):
        self.kick = kick
        self._angles = None

    def cone_clock(self) -> tuple[np.ndarray, np.ndarray]:
        """(lam_p, mu_p) of Eq. (48), from the axis in the perigee frame (one rotation per kick)."""
        if self._angles is None:
            self._angles = cone_clock_angles(self.kick.spin_axis_perigee)
        return self._angles


_KICK_FIELDS = {
    "delta_z": lambda r: r.kick.delta_z, "delta_z_norm": lambda r: r.kick.delta_z_norm, "beta": lambda r: r.kick.beta,
    "lam_p": lambda r: r.cone_clock()[0], "mu_p": lambda r: r.cone_clock()[1],
    "kick_error_estimate": lambda r: r.kick.error_estimate,
}
"""Record fields that come from the kick, from a `_KickRecord` of its ``kick.KickArrays``."""
_PASS_FIELDS = {"epoch": "epoch", "osculating_elements": "osc", "altitude": "alt", "latitude": "lat",
                "longitude": "lon", "local_solar_time": "lst", "sun_direction": "sun", "eclipse": "eclipse"}
"""Record fields that are properties of the pass (the orbit), with their key in the geometry dict."""
_NOT_REPEATED = ("delta_z", "delta_z_norm", "status", "spin_axis_before", "spin_axis_after")
"""Fields whose rows are not copied from the previous pass for members that did not make it."""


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
        if self.ballistic_coefficient is not None:
            object.__setattr__(self, "ballistic_coefficient",
                               positive("ballistic_coefficient", self.ballistic_coefficient, unit="m^2/kg"))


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
    units: dict[str, str] = field(default_factory=lambda: {k: v[2] for k, v in RECORD_FIELDS.items()})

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
    names = list(RECORD_FIELDS) if record is None else list(record)
    unknown = [n for n in names if n not in RECORD_FIELDS]
    if unknown:
        raise ValueError(f"record: unknown field {unknown[0]!r}; allowed: {', '.join(RECORD_FIELDS)}")
    n = initial.n_members
    if n < 1:
        raise ValueError("initial must hold at least one member, got 0")
    _check_member_arrays(model, n)
    generators = [rng] if isinstance(rng, np.random.Generator) else list(rng)
    if not generators or not all(isinstance(g, np.random.Generator) for g in generators):
        raise ValueError("rng must be a numpy.random.Generator or a non-empty sequence of them")
    block = -(-n // len(generators)) if rng_block is None else int(rng_block)
    if block < 1 or -(-n // block) != len(generators):
        raise ValueError(f"rng: {len(generators)} generators do not cover N = {n} members in blocks of {block}")
    blocks = [slice(start, min(start + block, n)) for start in range(0, n, block)]
    end_ns = None if end_epoch is None else np.datetime64(end_epoch, "ns")

    records = {
        name: np.empty((n_revolutions, n) + RECORD_FIELDS[name][0], dtype=RECORD_FIELDS[name][1]) for name in names
    }
    cur = _Members(initial)
    loop = _Loop(model, generators, blocks, end_ns, records)
    if model.ballistic_coefficient is None and n_revolutions > 0 and _single_orbit(initial.elements):
        loop.shared_orbit(cur, _schedule(initial.elements[:1], model, n_revolutions, end_ns), progress)
    else:
        for k in range(n_revolutions):
            loop.perigee_pass(k, cur, _geometry(cur.elements(), model))
            if progress is not None:
                progress(1)
    loop.warn_if_inaccurate()
    return History(records, initial, cur.state())


def _check_member_arrays(model: PropagationModel, n: int) -> None:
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


_ELEMENT_FIELDS = ("a", "e", "i", "raan", "argp", "mean_anomaly")


class _Members:
    """Writable arrays of the ensemble inside the loop (validated once, as EnsembleState at the end)."""

    def __init__(self, state: EnsembleState):
        self.el = {f: np.array(getattr(state.elements, f)) for f in _ELEMENT_FIELDS}
        self.epoch = np.array(state.elements.epoch)
        self.z = np.array(state.spin_axis)
        self.H = np.array(state.angular_momentum)
        self.log_factor = np.array(state.log_factor)
        self.passes = np.array(state.passes)
        self.status = np.array(state.status)

    @property
    def n(self) -> int:
        return self.z.shape[0]

    def elements(self) -> KeplerElements:
        """The members' mean elements; one 1-member record when all share one orbit."""
        el = KeplerElements(*(self.el[f] for f in _ELEMENT_FIELDS), epoch=self.epoch, element_type="mean")
        return el[:1] if _single_orbit(el) else el

    def state(self) -> EnsembleState:
        el = KeplerElements(*(self.el[f] for f in _ELEMENT_FIELDS), epoch=self.epoch, element_type="mean")
        return EnsembleState(el, self.z, self.H, self.log_factor, self.passes, self.status)


def _single_orbit(el: KeplerElements) -> bool:
    """True when every member has the same mean elements and epoch (geometry computed once)."""
    return all(bool(np.all(x == x[0])) for x in (el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly, el.epoch))


def _mean_anomaly_rate(el: KeplerElements, model: PropagationModel) -> np.ndarray:
    if model.j2:
        return j2.secular_rates(el.a, el.e, el.i, mu=model.mu)[2]
    return np.sqrt(model.mu / el.a**3)


def _move(el: KeplerElements, dt, model: PropagationModel) -> KeplerElements:
    """Mean elements dt seconds later, with M set to 0 (dt always ends at a mean perigee)."""
    moved = j2.propagate_mean_elements(el, dt, mu=model.mu) if model.j2 else propagate_kepler(el, dt, mu=model.mu)
    return moved.with_(mean_anomaly=np.zeros(moved.shape))


def _geometry(mean_now: KeplerElements, model: PropagationModel, dt=None) -> dict:
    """Perigee geometry of the next pass (or, with ``dt``, of the passes dt seconds ahead).

    Without ``dt``: the next mean-perigee passage strictly after the epoch, dt = (2 pi - M)/Mdot
    (a full period at M = 0).  Returns arrays with the leading size of the input (or of dt).
    """
    if dt is None:
        dt = (2.0 * np.pi - mean_now.mean_anomaly) / _mean_anomaly_rate(mean_now, model)
    mean = _move(mean_now, dt, model)
    osc = j2.mean_to_osculating(mean) if model.j2 else mean.with_(element_type="osculating")
    r_p = perigee_position(osc)
    lat, lon, alt = geodetic_from_eci(r_p, mean.epoch)
    sun_m = sun_position(mean.epoch)  # once, for the direction and the shadow
    sun = sun_m / np.linalg.norm(sun_m, axis=-1, keepdims=True)
    return {
        "epoch": mean.epoch, "a": mean.a, "e": mean.e, "i": mean.i, "raan": mean.raan, "argp": mean.argp,
        "osc": np.stack([osc.a, osc.e, osc.i, osc.raan, osc.argp, osc.mean_anomaly], axis=-1),
        "A": perigee_frame(osc), "lat": lat, "lon": lon, "alt": alt,
        # below the re-entry altitude (geodetic) or the kick's 100-km limit (spherical)
        "below": (alt < model.reentry_altitude) | (osc.a * (1.0 - osc.e) - R_EARTH < MIN_PERIGEE_ALTITUDE),
        "sun": sun, "eclipse": in_eclipse(r_p, mean.epoch, sun=sun_m),
        "lst": local_solar_time(lon, mean.epoch, np.arctan2(sun[..., 1], sun[..., 0])),
    }


def _schedule(el1: KeplerElements, model: PropagationModel, n_passes: int, end_ns) -> dict:
    """Geometry and density of all passes of one shared orbit without drag, in one vector call each.

    Without drag the orbit does not depend on the attitude, so pass k is at
    t_k = t_0 + (2 pi - M_0)/Mdot + k 2 pi/Mdot.  The atmosphere is called once (fly-through
    over the passes) for the passes before the first stop (end epoch or re-entry).
    """
    m_dot = _mean_anomaly_rate(el1, model)
    dt = (2.0 * np.pi - el1.mean_anomaly[0]) / m_dot[0] + np.arange(n_passes) * (2.0 * np.pi / m_dot[0])
    geo = _geometry(el1[0], model, dt)
    stop = geo["below"] | (geo["epoch"] > end_ns if end_ns is not None else False)
    made = n_passes if not stop.any() else int(np.argmax(stop))
    geo["made"] = made  # passes before the first stop, and the status it sets (end epoch first)
    ended = made < n_passes and end_ns is not None and geo["epoch"][made] > end_ns
    geo["stop_status"] = END_EPOCH if ended else REENTERED
    # (n_passes, 1), or (n_passes, N) for an atmosphere with per-member indices
    columns = getattr(model.atmosphere, "n_members", None) or 1
    geo["rho"], geo["H_p"] = np.zeros((n_passes, columns)), np.zeros((n_passes, columns))
    if made:
        # every member flies the same perigees: "member" sampling whatever density_sampling says
        geo["rho"][:made], geo["H_p"][:made] = _density(
            model, geo["alt"][:made, None], geo["lat"][:made, None], geo["lon"][:made, None],
            geo["epoch"][:made, None], members=slice(None), sampling="member")
    return geo


def _density(model: PropagationModel, alt, lat, lon, epoch, *, members, sampling=None) -> tuple[np.ndarray, np.ndarray]:
    """rho_p, H_p from the atmosphere at the given perigees (``density_sampling`` decides how).

    ``members`` (slice or index array) are the members the perigees belong to; an
    atmosphere with per-member indices (``n_members`` not None, e.g.
    ``NRLMSISAtmosphere.with_member_indices``) is cut to them with ``take``, and its indices
    broadcast against the points (one point of shape (1,) serves every member).  In
    "reference" sampling each member's own indices are used at the reference perigee.
    The model's output is checked here (> 0, finite), once per call: the kick downstream
    does not validate its inputs.
    """
    atmosphere = model.atmosphere
    if getattr(atmosphere, "n_members", None) is not None and not (isinstance(members, slice)
                                                                    and members == slice(None)):
        atmosphere = atmosphere.take(members)
    if (sampling or model.density_sampling) == "member" or alt.shape[0] == 1:
        rho, H = atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=epoch)
    else:
        ref = int(np.argsort(alt)[alt.shape[0] // 2])  # the median perigee
        rho_ref, H_ref = atmosphere.density_and_scale_height(
            alt[ref:ref + 1], latitude=lat[ref:ref + 1], longitude=lon[ref:ref + 1], epoch=epoch[ref:ref + 1]
        )
        # rho(h) = rho_ref exp(-(h - h_ref)/H_ref), Eq. (46) about the reference perigee
        rho, H = rho_ref * np.exp(-(alt - alt[ref]) / H_ref), np.broadcast_to(H_ref, np.broadcast_shapes(
            alt.shape, np.shape(H_ref)))
    return (positive("rho_p (density model at perigee)", rho, unit="kg/m^3"),
            positive("H_p (density model at perigee)", H, unit="m"))


def _repeat_last(values: np.ndarray, rows: int, active: np.ndarray, all_active: bool) -> None:
    """Rows >= ``rows`` of the active members repeat row rows - 1; other members repeat row 0 (in place)."""
    if rows < values.shape[0]:
        if all_active:
            values[rows:] = values[rows - 1]
        else:
            values[rows:, active] = values[rows - 1, active]
    if not all_active and values.shape[0] > 1:
        values[1:, ~active] = values[0, ~active]


def _coefficient_table(fields, n: int) -> np.ndarray:
    """(C0, C1, C2, C3) as a float64 array (1, 4) when shared by all members, else (n, 4)."""
    if all(np.ndim(c) == 0 for c in fields):
        return np.array([[float(c) for c in fields]])
    return np.stack([np.broadcast_to(c, (n,)) for c in fields], axis=-1).astype(float)


def _take(value, n: int, sel):
    """Members ``sel`` of a scalar-or-(N,) parameter (scalars stay scalars)."""
    return value if np.ndim(value) == 0 else np.broadcast_to(value, (n,))[sel]


def _take_coefficients(coeffs: TorqueCoefficients, n: int, sel) -> TorqueCoefficients:
    fields = ("C0", "C1", "C2", "C3", "C0_below", "C1_below", "C2_below", "C3_below")
    if all(np.ndim(getattr(coeffs, f)) == 0 for f in fields):
        return coeffs
    return TorqueCoefficients(*(_take(getattr(coeffs, f), n, sel) for f in fields))


class _Loop:
    """One revolution after another: the per-pass work on the members, writing into ``records``.

    Inputs were validated by :func:`propagate_ensemble` and the state arrays by
    :class:`_Members`; the kick is called through its non-validating entry point.
    """

    def __init__(self, model: PropagationModel, generators, blocks, end_ns, records: dict):
        self.model, self.generators, self.blocks, self.end_ns, self.records = model, generators, blocks, end_ns, records
        self.worst = (0.0, 0.0, 0)  # largest error estimate / |Delta z| of the asymptotic kick, its beta, count
        self.coefficients, self.n = model.coefficients, blocks[-1].stop
        # (C0, C1, C2, C3) of both face sets as (1, 4) tables when shared, else (N, 4)
        self.C_upper, self.C_lower = (_coefficient_table(c, self.n) for c in (model.coefficients.upper,
                                                                              model.coefficients.lower))

    def log_factors(self, cur: _Members) -> np.ndarray:
        """ln(factor) of this pass: stationary draw for a member's first pass, AR(1) step after."""
        var = self.model.variability
        if var is None:
            return cur.log_factor
        x = np.empty(cur.n)
        first = cur.passes == 0
        any_first = first.any()
        for gen, block in zip(self.generators, self.blocks):
            x[block] = var.step(cur.log_factor[block], gen)
            if any_first and first[block].any():
                x[block] = np.where(first[block], var.initial(gen, block.stop - block.start), x[block])
        return x

    def perigee_pass(self, k: int, cur: _Members, geo: dict) -> None:
        """Pass k from the geometry ``geo`` of :func:`_geometry`: updates ``cur``, writes row k.

        ``geo`` holds the perigee geometry for one shared orbit (leading size 1) or per member;
        the atmosphere, the kick and the drag decay are evaluated only for the members that
        make the pass.  Members that do not make it keep
        the values of their previous row (zero kick).
        """
        model, n, rec = self.model, cur.n, self.records
        shared_geo = geo["alt"].shape[0] == 1
        epoch = geo["epoch"]
        active = cur.status == ACTIVE
        ended = active & (epoch > self.end_ns) if self.end_ns is not None else np.zeros(n, dtype=bool)
        reentered = active & ~ended & geo["below"]
        go = active & ~ended & ~reentered
        all_go = bool(go.all())
        sel = slice(None) if all_go else np.flatnonzero(go)
        x = self.log_factors(cur)  # drawn for every member: streams do not depend on status
        factor = np.exp(x)
        rho, H_p = np.zeros(n), np.zeros(n)
        if all_go or go.any():
            where = slice(None) if shared_geo else sel
            # shape (1,) for one shared orbit and atmosphere: broadcast to the members on assignment
            rho[sel], H_p[sel] = _density(model, geo["alt"][where], geo["lat"][where], geo["lon"][where],
                                          geo["epoch"][where], members=sel)
        rho_eff = rho * model.density_multiplier * factor
        if "spin_axis_before" in rec:
            rec["spin_axis_before"][k] = cur.z
        kick = None
        if all_go or go.any():
            kick = self.kick(cur, geo, sel, rho_eff, H_p, shared_geo)
            self.advance(cur, geo, sel, rho_eff, H_p, kick, x)
        cur.status[ended] = END_EPOCH
        cur.status[reentered] = REENTERED
        self.write(k, cur, geo, sel, go, all_go, kick, rho_eff, H_p, factor)

    def kick(self, cur: _Members, geo: dict, sel, rho_eff, H_p, shared_geo: bool):
        """``kick.KickArrays`` of the members ``sel`` at the perigee ``geo``."""
        # one shared orbit: pass its (1,)-shaped geometry and let the kick broadcast
        pick = (lambda v: v) if shared_geo else (lambda v: v[sel])
        return self.kick_members(sel, pick(geo["osc"][:, 0]), pick(geo["osc"][:, 1]), pick(geo["A"]), rho_eff[sel],
                                 H_p[sel], cur.z[sel], cur.H[sel])

    def kick_members(self, sel, a, e, frame, rho_p, H_p, z, H):
        """The kick of the members ``sel`` (their inputs given): ``kick.KickArrays``.

        The asymptotic kick goes through the non-validating ``kick.asymptotic_kick_arrays``
        (inputs were checked once by :func:`propagate_ensemble`); the quadrature through
        ``kick_from_coefficients``.
        """
        model = self.model
        if model.kick_method == "quadrature":
            coeffs = self.coefficients if isinstance(sel, slice) else _take_coefficients(self.coefficients, self.n, sel)
            r = kick_from_coefficients(coeffs, a=a, e=e, perigee_frame=frame, rho_p=rho_p, H_p=H_p, spin_axis=z,
                                       angular_momentum=H, mu=model.mu, method="quadrature")
            return KickArrays(r.delta_h, r.spin_axis_new, r.delta_z_norm, r.error_estimate, r.spin_axis,
                              r.perigee_frame, r.beta)
        upper, lower = self.C_upper, self.C_lower
        if upper.shape[0] > 1 and not isinstance(sel, slice):
            upper, lower = upper[sel], lower[sel]
        # z / |z| as kick_from_coefficients and EnsembleState do: a run continued from its final state
        # then repeats the numbers of one long run bit for bit
        z = z / np.linalg.norm(z, axis=-1)[:, None]
        out = asymptotic_kick_arrays(z, frame, a, e, rho_p, H_p, H, upper, lower, model.mu)
        self.track_error(out.error_estimate, out.delta_z_norm, out.beta)
        return out

    def shared_orbit(self, cur: _Members, sch: dict, progress) -> None:
        """All passes of members that share one orbit without drag (``sch`` from :func:`_schedule`).

        The orbit and the stops do not depend on the attitude, so only the density draws and
        the axis update run pass by pass (one kick call per pass for all members); the pass
        quantities are copied into the records in one operation per field.  Member by member
        the arithmetic is that of :meth:`perigee_pass` (the tests compare both).
        """
        model, rec, n_pass, n = self.model, self.records, sch["epoch"].shape[0], cur.n
        active = cur.status == ACTIVE
        all_active = bool(active.all())
        made = sch["made"] if active.any() else 0
        rows = max(made, 1)  # rows computed; later rows repeat the last pass made (row 0 if none)
        sel = slice(None) if all_active else np.flatnonzero(active)
        H_p = np.broadcast_to(sch["H_p"], (n_pass, n))
        kicked = [name for name in _KICK_FIELDS if name in rec]
        before, after = rec.get("spin_axis_before"), rec.get("spin_axis_after")
        if after is None and any(name in rec for name in ("ra", "dec", "sun_aspect")):
            after = np.empty((n_pass, n, 3))
        osc_a, osc_e, frame, H = sch["osc"][:, 0], sch["osc"][:, 1], sch["A"], cur.H[sel]
        for k in range(n_pass):
            x = self.log_factors(cur)  # drawn for every member and pass: the streams do not depend on status
            if k < made:
                if model.variability is not None:
                    cur.log_factor[sel] = x[sel]
                cur.passes[sel] += 1
            factor = np.exp(x)
            if "density_factor" in rec:
                rec["density_factor"][k] = factor
            if before is not None:
                before[k] = cur.z
            if k < rows:
                rho_eff = sch["rho"][k] * model.density_multiplier * factor
                if "density" in rec:
                    rec["density"][k] = rho_eff
                for name in kicked:
                    if k >= made or not all_active:
                        rec[name][k] = 0.0
            if k < made:
                out = self.kick_members(sel, osc_a[k:k + 1], osc_e[k:k + 1], frame[k:k + 1], rho_eff[sel],
                                        H_p[k][sel], cur.z[sel], H)
                cur.z[sel] = out.spin_axis_new
                view = _KickRecord(out)
                for name in kicked:
                    rec[name][k][sel] = _KICK_FIELDS[name](view)
            if after is not None:
                after[k] = cur.z
            if progress is not None:
                progress(1)
        for name in ("delta_z", "delta_z_norm"):  # zero kick after the stop
            if name in rec:
                rec[name][rows:] = 0.0
        for name, key in _PASS_FIELDS.items():
            if name in rec:
                rec[name][:rows] = sch[key][:rows, None]
        if "mean_elements" in rec:
            for j, f in enumerate(("a", "e", "i", "raan", "argp")):
                rec["mean_elements"][:rows, :, j] = sch[f][:rows, None]
            rec["mean_elements"][:rows, :, 5] = 0.0
        if "scale_height" in rec:
            rec["scale_height"][:rows] = H_p[:rows]
        for name in ("density", "scale_height"):  # members never kicked used no density (as in perigee_pass)
            if name in rec and not all_active:
                rec[name][0, ~active] = 0.0
        for name, out in rec.items():
            if name not in _NOT_REPEATED and name not in ("ra", "dec", "sun_aspect"):
                _repeat_last(out, rows, active, all_active)
        if "ra" in rec:
            rec["ra"][...] = np.mod(np.arctan2(after[..., 1], after[..., 0]), 2.0 * np.pi)
        if "dec" in rec:
            rec["dec"][...] = np.arcsin(np.clip(after[..., 2], -1.0, 1.0))
        if "sun_aspect" in rec:
            sun = rec.get("sun_direction")
            if sun is None:
                sun = np.empty((n_pass, n, 3))
                sun[:rows] = sch["sun"][:rows, None]
                _repeat_last(sun, rows, active, all_active)
            rec["sun_aspect"][...] = sun_aspect_angle(after, sun)
        if made < n_pass:
            cur.status[active] = sch["stop_status"]
        if "status" in rec:
            rec["status"][:made] = np.where(active, ACTIVE, cur.status)
            rec["status"][made:] = cur.status
        if made:
            last = made - 1
            for f in ("a", "e", "i", "raan", "argp"):
                cur.el[f][sel] = sch[f][last]
            cur.el["mean_anomaly"][sel] = 0.0
            cur.epoch[sel] = sch["epoch"][last]

    def track_error(self, error, delta_z_norm, beta) -> None:
        ratio = error / np.maximum(delta_z_norm, 1e-300)
        big = int(np.count_nonzero(ratio > WARN_TOL))
        if big:
            j = int(np.argmax(ratio))
            if ratio[j] > self.worst[0]:
                self.worst = (float(ratio[j]), float(np.broadcast_to(beta, ratio.shape)[j]), self.worst[2])
            self.worst = (self.worst[0], self.worst[1], self.worst[2] + big)

    def warn_if_inaccurate(self) -> None:
        """One warning per run when some asymptotic kick's error estimate exceeded 1 % of |Delta z|."""
        worst, beta, count = self.worst
        if count:
            warnings.warn(
                f"beta = {beta:.4g} is too small for method='asymptotic': the estimated error of Delta z reaches "
                f"{100.0 * worst:.3g} % of |Delta z| in {count} member-pass(es) (> {100.0 * WARN_TOL:g} %); "
                "use kick_method='quadrature'", stacklevel=3,
            )

    def advance(self, cur: _Members, geo: dict, sel, rho_eff, H_p, kick, x) -> None:
        """New axis, orbit (mean elements at this perigee, after drag decay), epoch and AR(1) state."""
        model, n = self.model, cur.n
        cur.z[sel] = kick.spin_axis_new
        new_a, new_e = (np.broadcast_to(geo[f], (n,))[sel] for f in ("a", "e"))
        if model.ballistic_coefficient is not None:
            decay = drag_decay_per_pass(
                new_a, new_e, rho_p=rho_eff[sel], H_p=H_p[sel],
                ballistic_coefficient=_take(model.ballistic_coefficient, n, sel), method=model.drag_method,
                mu=model.mu,
            )
            new_a, new_e = new_a + decay.delta_a, np.maximum(new_e + decay.delta_e, 0.0)
        cur.el["a"][sel], cur.el["e"][sel] = new_a, new_e
        for f in ("i", "raan", "argp"):
            cur.el[f][sel] = geo[f] if geo[f].shape[0] == 1 else geo[f][sel]
        cur.el["mean_anomaly"][sel] = 0.0
        cur.epoch[sel] = geo["epoch"] if geo["epoch"].shape[0] == 1 else geo["epoch"][sel]
        if model.variability is not None:
            cur.log_factor[sel] = x[sel]
        cur.passes[sel] += 1

    def write(self, k, cur: _Members, geo: dict, sel, go, all_go: bool, kick, rho_eff, H_p, factor) -> None:
        """Row k of every recorded field; members that did not make the pass repeat row k - 1."""
        rec, z = self.records, cur.z
        view = None if kick is None else _KickRecord(kick)
        for name, out in rec.items():
            row = out[k]
            if name in _PASS_FIELDS:  # shared orbit: shape (1,), broadcast on writing
                row[...] = geo[_PASS_FIELDS[name]]
            elif name in _KICK_FIELDS:
                if not all_go:
                    row[...] = 0.0
                if view is not None:
                    row[sel] = _KICK_FIELDS[name](view)
            elif name == "mean_elements":
                for j, f in enumerate(("a", "e", "i", "raan", "argp")):
                    row[:, j] = geo[f]
                row[:, 5] = 0.0
            elif name == "spin_axis_after":
                row[...] = z
            elif name == "ra":
                row[...] = np.mod(np.arctan2(z[:, 1], z[:, 0]), 2.0 * np.pi)
            elif name == "dec":
                row[...] = np.arcsin(np.clip(z[:, 2], -1.0, 1.0))
            elif name == "sun_aspect":
                row[...] = sun_aspect_angle(z, np.broadcast_to(geo["sun"], z.shape))
            elif name == "status":
                row[...] = cur.status
            elif name != "spin_axis_before":  # written before the kick
                row[...] = {"density": rho_eff, "scale_height": H_p, "density_factor": factor}[name]
        if all_go or k == 0:
            return
        stay = ~go
        for name, out in rec.items():
            if name not in _NOT_REPEATED:
                out[k][stay] = out[k - 1][stay]
