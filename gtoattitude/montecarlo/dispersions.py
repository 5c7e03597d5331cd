"""Dispersion specifications: which inputs of a scenario are random, and how.

A scenario's ``[dispersions]`` table names dispersed inputs; each entry is a distribution
(normal, truncated normal, uniform, log-normal) of that input, stated in the unit carried by
the input's name (``perigee_altitude_km`` in km, ``sigma_d`` dimensionless).  That is the
TOML's edge: :func:`parse_dispersions` builds every distribution in SI (metres, radians) under
the input's SI name (``perigee_altitude``; ``scenarios.records.DISPERSED_INPUTS``), the TOML's
numbers times the input's factor, and from there the draws, the models' nominal inputs and the
result files are SI.  Messages about a dispersion name its TOML key
(``dispersions.perigee_altitude_km``) and give values in its unit.  A centre value (``mean`` of
a normal, ``median`` of a log-normal) that is left out defaults to the scenario's nominal
value (SI, the model's own number), so ``sigma = 0`` everywhere reproduces the deterministic
run bit for bit.
The table's keys, ranges and rules are declared in ``scenarios/schema.py``
(``MONTECARLO_SECTIONS``) and checked when the scenario is loaded; this module builds the
distributions and checks what needs the scenario's models (:func:`parse_dispersions`).

Two entries are not scalar distributions:

* ``initial_attitude`` -- a 2-D angular error of the initial spin axis about its nominal
  direction, in the tangent plane: ``distribution = "normal"`` with ``sigma_deg`` per axis
  (circular Gaussian), ``"uniform"`` over a disc of radius ``max_deg``, or ``"covariance"``
  with ``covariance_deg2 = [[P_EE, P_EN], [P_NE, P_NN]]`` in the East/North basis at the
  nominal axis (an attitude-determination covariance);
* ``density_variability`` -- the pass-to-pass log-normal density variability of the
  perigee density (``sigma_ln``, and ``correlation`` between consecutive passes), drawn by
  the propagator at every perigee pass.

Example (TOML)::

    [dispersions.angular_momentum_Nms]
    distribution = "normal"
    sigma = 24.0

    [dispersions.perigee_altitude_km]     # drawn in metres: a normal of sigma 2000 m
    distribution = "normal"
    sigma = 2.0

    [dispersions.sigma_d]
    distribution = "truncated_normal"
    sigma = 0.03
    low = 0.85
    high = 1.0

    [dispersions.density_multiplier]
    distribution = "lognormal"
    sigma_ln = 0.3

    [dispersions.initial_attitude]
    distribution = "normal"
    sigma_deg = 0.2

    [dispersions.density_variability]
    sigma_ln = 0.2
    correlation = 0.5
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr, ndtri

from .._validation import choice, in_range, non_negative, positive
from ..models.variability import DensityVariability
from ..propagator.torques.between_passes import TORQUES
from ..scenarios.records import DISPERSED_INPUTS, DispersedInput, dispersions_from_table

#: Standard deviations beyond which an unbounded distribution is taken never to reach: a
#: normal input whose physical domain lies outside mean +- this many sigma is accepted
#: without truncation (P(|x| > 8 sigma) = 1.2e-15 per sample).
UNBOUNDED_REACH_SIGMA = 8.0

#: Largest probability mass a log-normal may lose when it is cut at its input's domain; a
#: wider one is refused (its shape would no longer be the log-normal that was asked for).
LOGNORMAL_CUT_MAX = 1e-3


#: Every scalar input a dispersion may name, by SI name, with its TOML key, factor and domain
#: (``scenarios/records.py``, from the ``[dispersions]`` table of ``scenarios/schema.py``).  Which of
#: them a given model supports is the model's ``nominal_inputs()`` (SI values).
SCALAR_INPUTS: dict[str, DispersedInput] = DISPERSED_INPUTS

#: Prefix of the factor on one environmental torque's impulse (``torque_scale_<name>``, ``torques.TORQUES``).
TORQUE_SCALE = "torque_scale_"
_CONSTANT_MSIS = 'atmosphere.model = "nrlmsis" with constant indices (f107_sfu, f107a_sfu, ap; no space_weather_csv)'
_HYPERTHERMAL = 'flow.model = "hyperthermal" (the exact model\'s panel fit is not vectorized)'
_FACES = ('flow.model = "hyperthermal" and body.type "box" or "cylinder" (the top and side faces of Table 1; a '
          'panel or mesh body has none)')
#: What a scenario needs for the inputs that only some models list in ``nominal_inputs()``.
INPUT_REQUIREMENTS: dict[str, str] = {
    "f107": _CONSTANT_MSIS, "f107a": _CONSTANT_MSIS, "ap": _CONSTANT_MSIS,
    **{name: _HYPERTHERMAL for name in ("sigma_d", "speed_ratio", "temperature_ratio", "cm_offset_z")},
    **{name: _FACES for name in ("area_factor_top", "area_factor_side")},
    **{f"{TORQUE_SCALE}{name}": f"[torques] with the {name} torque on" for name in TORQUES},
}

ATTITUDE_INPUT = "initial_attitude"
VARIABILITY_INPUT = "density_variability"


@dataclass(frozen=True, slots=True)
class Normal:
    """Normal distribution N(mean, sigma^2); ``sigma = 0`` gives ``mean`` exactly."""

    mean: float
    sigma: float

    def __post_init__(self):
        in_range("mean", self.mean)
        non_negative("sigma", self.sigma)

    @property
    def support(self) -> tuple[float, float]:
        """Interval that samples can reach (mean +- UNBOUNDED_REACH_SIGMA sigma)."""
        reach = UNBOUNDED_REACH_SIGMA * self.sigma
        return self.mean - reach, self.mean + reach

    @property
    def std(self) -> float:
        """Standard deviation."""
        return float(self.sigma)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples, shape (n,); consumes ``n`` standard normals of ``rng``."""
        return self.mean + self.sigma * rng.standard_normal(n)


@dataclass(frozen=True, slots=True)
class TruncatedNormal:
    """Normal N(mean, sigma^2) restricted to [low, high], sampled by inverting the CDF."""

    mean: float
    sigma: float
    low: float
    high: float

    def __post_init__(self):
        in_range("mean", self.mean)
        non_negative("sigma", self.sigma)
        in_range("low", self.low)
        in_range("high", self.high)
        if not self.low < self.high:
            raise ValueError(f"truncated_normal needs low < high, got low = {self.low!r}, high = {self.high!r}")
        in_range("mean", self.mean, self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        """Interval that samples can reach."""
        return float(self.low), float(self.high)

    @property
    def std(self) -> float:
        """Standard deviation of the truncated distribution."""
        if self.sigma == 0.0:
            return 0.0
        a, b = (self.low - self.mean) / self.sigma, (self.high - self.mean) / self.sigma
        z = ndtr(b) - ndtr(a)
        pa, pb = np.exp(-0.5 * a * a), np.exp(-0.5 * b * b)
        phi = 1.0 / np.sqrt(2.0 * np.pi)
        mean_shift = phi * (pa - pb) / z
        second = 1.0 + phi * (a * pa - b * pb) / z
        return float(self.sigma * np.sqrt(second - mean_shift**2))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples, shape (n,); consumes ``n`` uniforms of ``rng``."""
        u = rng.random(n)
        if self.sigma == 0.0:
            return np.full(n, float(self.mean))
        a, b = (self.low - self.mean) / self.sigma, (self.high - self.mean) / self.sigma
        # x = mean + sigma Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))
        p = ndtr(a) + u * (ndtr(b) - ndtr(a))
        x = self.mean + self.sigma * ndtri(p)
        return np.clip(x, self.low, self.high)


@dataclass(frozen=True, slots=True)
class Uniform:
    """Uniform distribution on [low, high)."""

    low: float
    high: float

    def __post_init__(self):
        in_range("low", self.low)
        in_range("high", self.high)
        if not self.low < self.high:
            raise ValueError(f"uniform needs low < high, got low = {self.low!r}, high = {self.high!r}")

    @property
    def support(self) -> tuple[float, float]:
        """Interval that samples can reach."""
        return float(self.low), float(self.high)

    @property
    def std(self) -> float:
        """Standard deviation (high - low) / sqrt(12)."""
        return float((self.high - self.low) / np.sqrt(12.0))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples, shape (n,); consumes ``n`` uniforms of ``rng``."""
        return self.low + (self.high - self.low) * rng.random(n)


@dataclass(frozen=True, slots=True)
class LogNormal:
    """Log-normal distribution: x = median exp(sigma_ln g), g ~ N(0, 1), optionally cut to [low, high].

    With the default bounds (0, inf) it is the plain log-normal.  :func:`parse_dispersions`
    cuts one whose +- UNBOUNDED_REACH_SIGMA reach leaves its input's domain at the domain's
    bounds, when the probability mass it loses there is at most LOGNORMAL_CUT_MAX (Ap: median
    15, sigma_ln 0.5 reaches 15 e^4 = 819 > 400, a mass of 2.5e-11 above 400): g is then
    normal truncated to [ln(low / median), ln(high / median)] / sigma_ln.
    """

    median: float
    sigma_ln: float
    low: float = 0.0
    high: float = float("inf")

    def __post_init__(self):
        positive("median", self.median)
        non_negative("sigma_ln", self.sigma_ln)
        in_range("low", self.low, 0.0)
        inside = self.low < self.median < self.high
        if not inside and not (self.sigma_ln == 0.0 and self.low <= self.median <= self.high):
            raise ValueError(f"lognormal needs low < median < high, got low = {self.low!r}, median = "
                             f"{self.median!r}, high = {self.high!r}")

    @property
    def truncated(self) -> bool:
        """Whether the bounds cut the distribution (not the plain (0, inf))."""
        return self.low > 0.0 or self.high < np.inf

    def _bounds_g(self) -> tuple[float, float]:
        """The bounds as standard-normal values of g (+-inf for 0 and inf)."""
        with np.errstate(divide="ignore"):
            a = -np.inf if self.low == 0.0 else np.log(self.low / self.median) / self.sigma_ln
            b = np.inf if self.high == np.inf else np.log(self.high / self.median) / self.sigma_ln
        return float(a), float(b)

    @property
    def support(self) -> tuple[float, float]:
        """Interval that samples can reach (open at zero)."""
        reach = UNBOUNDED_REACH_SIGMA * self.sigma_ln
        return (float(max(self.median * np.exp(-reach), self.low)), float(min(self.median * np.exp(reach), self.high)))

    @property
    def std(self) -> float:
        """Standard deviation: median sqrt(exp(s^2) (exp(s^2) - 1)) untruncated.

        Cut to g in [a, b]: E[x^k] = median^k exp(k^2 s^2 / 2) (Phi(b - k s) - Phi(a - k s)) / Z,
        Z = Phi(b) - Phi(a).
        """
        s = self.sigma_ln
        if not self.truncated or s == 0.0:
            s2 = s**2
            return float(self.median * np.sqrt(np.exp(s2) * np.expm1(s2)))
        a, b = self._bounds_g()
        z = ndtr(b) - ndtr(a)
        m1 = np.exp(0.5 * s * s) * (ndtr(b - s) - ndtr(a - s)) / z
        m2 = np.exp(2.0 * s * s) * (ndtr(b - 2.0 * s) - ndtr(a - 2.0 * s)) / z
        return float(self.median * np.sqrt(max(m2 - m1 * m1, 0.0)))

    def cut_mass(self) -> float:
        """Probability mass of the plain log-normal outside [low, high]."""
        if self.sigma_ln == 0.0:
            return 0.0
        a, b = self._bounds_g()
        return float(ndtr(a) + ndtr(-b))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples, shape (n,); consumes ``n`` standard normals of ``rng`` (``n`` uniforms when cut)."""
        if not self.truncated or self.sigma_ln == 0.0:
            return self.median * np.exp(self.sigma_ln * rng.standard_normal(n))
        a, b = self._bounds_g()
        u = rng.random(n)
        # upper tail by symmetry (Phi^-1 near 1 loses the digits that 1 - Phi keeps)
        g = -ndtri(ndtr(-a) - u * (ndtr(-a) - ndtr(-b)))
        return np.clip(self.median * np.exp(self.sigma_ln * g), self.low, self.high)


Distribution = Normal | TruncatedNormal | Uniform | LogNormal


@dataclass(frozen=True, slots=True)
class AttitudeError:
    """2-D angular error of the initial spin axis in the tangent plane at its nominal direction.

    Parameters
    ----------
    distribution : {"normal", "uniform", "covariance"}
        ``"normal"``: circular Gaussian with standard deviation ``sigma`` (rad) per axis, so
        the error angle is Rayleigh distributed.  ``"uniform"``: uniform over a disc of
        radius ``max_angle`` (rad).  ``"covariance"``: zero-mean Gaussian with the full 2 x 2
        ``covariance`` (rad^2) in the (East, North) basis of ``models.tangent_plane`` at
        the nominal axis (an attitude-determination result, ``firing.handoff``).
    sigma : float, rad, >= 0
    max_angle : float, rad, in (0, pi/2]; only for ``"uniform"``.
    covariance : tuple of two (float, float) rows, rad^2; only for ``"covariance"``:
        symmetric positive semi-definite.
    """

    distribution: str
    sigma: float = 0.0
    max_angle: float = 0.0
    covariance: tuple | None = None

    def __post_init__(self):
        choice("initial_attitude.distribution", self.distribution, ATTITUDE_KINDS)
        non_negative("initial_attitude.sigma_deg", np.degrees(self.sigma))
        if self.distribution == "uniform":
            in_range("initial_attitude.max_deg", np.degrees(self.max_angle), 0.0, 90.0, low_inclusive=False)
        if self.distribution == "covariance":
            object.__setattr__(self, "covariance", _covariance_rows(self.covariance))

    @property
    def covariance_matrix(self) -> np.ndarray:
        """The (East, North) covariance, rad^2, shape (2, 2), of every kind."""
        if self.distribution == "covariance":
            return np.array(self.covariance, dtype=float)
        return np.eye(2) * self.std**2

    @property
    def std(self) -> float:
        """Standard deviation per tangent-plane axis, rad (RMS of the two for ``"covariance"``)."""
        if self.distribution == "normal":
            return float(self.sigma)
        if self.distribution == "covariance":
            return float(np.sqrt(0.5 * np.trace(np.array(self.covariance))))
        return float(self.max_angle / 2.0)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Offsets (east, north) in the tangent plane, shape (n, 2), rad."""
        if self.distribution == "normal":
            return self.sigma * rng.standard_normal((n, 2))
        if self.distribution == "covariance":
            # d = g S^T with S S^T = P from the eigen-decomposition (P may be singular)
            vals, vecs = np.linalg.eigh(np.array(self.covariance))
            root = vecs * np.sqrt(np.maximum(vals, 0.0))
            return rng.standard_normal((n, 2)) @ root.T
        u = rng.random((n, 2))
        radius = self.max_angle * np.sqrt(u[:, 0])
        phase = 2.0 * np.pi * u[:, 1]
        return np.stack([radius * np.cos(phase), radius * np.sin(phase)], axis=-1)


ATTITUDE_KINDS = ("normal", "uniform", "covariance")

#: Relative asymmetry |P_12 - P_21| / max|P| and negative eigenvalue -lambda_min / max|P| of an
#: attitude covariance accepted as round-off of a filter's output.
COVARIANCE_ROUNDOFF = 1e-9


def _covariance_rows(value) -> tuple:
    """``value`` as ((P11, P12), (P21, P22)) floats after checking it is a symmetric PSD 2 x 2 matrix."""
    where = "initial_attitude.covariance"
    try:
        p = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a 2 x 2 matrix of numbers, got {value!r}") from None
    if p.shape != (2, 2) or not np.isfinite(p).all():
        raise ValueError(f"{where} must be a finite 2 x 2 matrix, got {value!r}")
    scale = max(float(np.abs(p).max()), 1e-300)
    if abs(p[0, 1] - p[1, 0]) > COVARIANCE_ROUNDOFF * scale:
        raise ValueError(f"{where} must be symmetric, got off-diagonal {p[0, 1]!r} and {p[1, 0]!r}")
    p = 0.5 * (p + p.T)
    low = float(np.linalg.eigvalsh(p)[0])
    if low < -COVARIANCE_ROUNDOFF * scale:
        raise ValueError(f"{where} must be positive semi-definite, got the eigenvalue {low!r}")
    return tuple(tuple(float(x) for x in row) for row in p)


@dataclass(frozen=True, slots=True)
class DispersionSpec:
    """All dispersions of one Monte Carlo run.

    Parameters
    ----------
    scalars : tuple of (name, Distribution)
        Dispersed scalar inputs by SI name, their distributions in SI (m, rad), in the order
        they are drawn (the order of ``SCALAR_INPUTS``, so the random stream does not depend on
        the order of the TOML table).
    attitude : AttitudeError or None
        Initial-attitude error; ``None`` for an exact initial attitude.
    variability : DensityVariability or None
        Pass-to-pass density variability; ``None`` for none.
    """

    scalars: tuple[tuple[str, Distribution], ...] = ()
    attitude: AttitudeError | None = None
    variability: DensityVariability | None = field(default=None)

    def __post_init__(self):
        names = [name for name, _ in self.scalars]
        for name in names:
            choice("dispersed input", name, tuple(SCALAR_INPUTS))
        order = sorted(names, key=list(SCALAR_INPUTS).index)
        if names != order or len(set(names)) != len(names):
            raise ValueError(f"scalars must be unique and in the order of SCALAR_INPUTS, got {names}")
        for name, dist in self.scalars:
            _check_support(name, dist)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the dispersed inputs, including ``initial_attitude`` and ``density_variability``."""
        names = tuple(name for name, _ in self.scalars)
        if self.attitude is not None:
            names += (ATTITUDE_INPUT,)
        if self.variability is not None and self.variability.sigma_ln > 0.0:
            names += (VARIABILITY_INPUT,)
        return names

    def only(self, name: str) -> DispersionSpec:
        """This spec with every input but ``name`` held at its nominal value."""
        choice("input", name, self.names)
        keep = tuple((n, d) for n, d in self.scalars if n == name)
        return DispersionSpec(
            scalars=keep,
            attitude=self.attitude if name == ATTITUDE_INPUT else None,
            variability=self.variability if name == VARIABILITY_INPUT else None,
        )

    def as_dict(self) -> dict:
        """A plain, JSON-serialisable description (for fingerprints): SI names and values, as drawn."""
        out: dict = {name: {"distribution": _kind(d), **_fields(d)} for name, d in self.scalars}
        if self.attitude is not None:
            out[ATTITUDE_INPUT] = _fields(self.attitude)
        if self.variability is not None:
            out[VARIABILITY_INPUT] = _fields(self.variability)
        return out


def _fields(obj) -> dict:
    """The dataclass's fields; a log-normal's bounds only when they cut it (plain ones as before)."""
    out = {name: getattr(obj, name) for name in obj.__slots__}
    if isinstance(obj, LogNormal) and not obj.truncated:
        del out["low"], out["high"]
    return out


def _kind(dist: Distribution) -> str:
    return {Normal: "normal", TruncatedNormal: "truncated_normal", Uniform: "uniform", LogNormal: "lognormal"}[
        type(dist)
    ]


def _check_support(name: str, dist: Distribution, where=None) -> None:
    given = SCALAR_INPUTS[name]
    low, high = dist.support
    if given.domain.contains(low) and given.domain.contains(high):
        return
    hint = ""
    if isinstance(dist, Normal):
        hint = (
            f" (a normal is accepted when mean +- {UNBOUNDED_REACH_SIGMA:g} sigma stays inside; "
            "use distribution = 'truncated_normal' with low/high inside the domain)"
        )
    key = given.toml_name
    raise ValueError(
        f"{(where or _plain)(f'dispersions.{key}')}: a {_kind(dist)} distribution reaching "
        f"[{given.to_user(low):g}, {given.to_user(high):g}] leaves the allowed range {given.key.range_text()} of "
        f"{key}{hint}"
    )


def _plain(dotted: str) -> str:
    return dotted


def _scalar(given: DispersedInput, entry, nominal: float) -> Distribution:
    """The distribution of the ``[dispersions.<input>]`` record ``entry`` in SI: its numbers times the
    input's factor, an omitted centre the SI ``nominal`` itself (so sigma = 0 gives it bit for bit).

    Raises ValueError, in the TOML's unit, for an omitted centre outside the entry's bounds (the
    schema has checked the numbers the entry gives).
    """
    f = given.factor
    kind = entry.distribution

    def si(value):
        return value * f if value is not None and f != 1.0 else value

    if kind == "normal":
        return Normal(mean=_or(si(entry.mean), nominal), sigma=si(entry.sigma))
    if kind == "truncated_normal":
        if entry.mean is None:
            in_range("mean", given.to_user(nominal), entry.low, entry.high)
        return TruncatedNormal(mean=_or(si(entry.mean), nominal), sigma=si(entry.sigma), low=si(entry.low),
                               high=si(entry.high))
    if kind == "uniform":
        return Uniform(low=si(entry.low), high=si(entry.high))
    if entry.median is None:
        positive("median", given.to_user(nominal))
    return _cut_to_domain(given, LogNormal(median=_or(si(entry.median), nominal), sigma_ln=entry.sigma_ln))


def _cut_to_domain(given: DispersedInput, dist: LogNormal) -> LogNormal:
    """``dist`` (SI) cut at the domain bounds of the input that its reach crosses (none: itself)."""
    domain = given.domain
    low, high = dist.support
    if domain.contains(low) and domain.contains(high):
        return dist
    def inside(bound: float, inclusive: bool, toward: float) -> float:
        return bound if inclusive else float(np.nextafter(bound, toward))

    cut_low = dist.low if domain.contains(low) else max(inside(domain.low, domain.low_inclusive, np.inf), 0.0)
    cut_high = dist.high if domain.contains(high) else inside(domain.high, domain.high_inclusive, -np.inf)
    if not cut_low < dist.median < cut_high:
        return dist  # the median itself is outside: _check_support refuses it
    cut = LogNormal(dist.median, dist.sigma_ln, cut_low, cut_high)
    mass = cut.cut_mass()
    if mass > LOGNORMAL_CUT_MAX:
        raise ValueError(f"a lognormal distribution of median {given.to_user(dist.median):g} and sigma_ln "
                         f"{dist.sigma_ln:g} puts {mass:.2g} of its probability outside the allowed range "
                         f"{given.key.range_text()} of {given.toml_name} (at most {LOGNORMAL_CUT_MAX:g} is cut off at the "
                         "bounds); use a smaller sigma_ln or distribution = 'truncated_normal'")
    return cut


def _or(value, default):
    return default if value is None else value


def _attitude(record) -> AttitudeError:
    """The ``[dispersions.initial_attitude]`` record (SI: rad, rad^2) as an AttitudeError."""
    if record.distribution == "normal":
        return AttitudeError("normal", sigma=float(record.sigma))
    if record.distribution == "covariance":
        return AttitudeError("covariance", covariance=np.array(record.covariance))
    return AttitudeError("uniform", max_angle=float(record.max))


def _variability(record) -> DensityVariability:
    return DensityVariability(sigma_ln=record.sigma_ln, correlation=record.correlation,
                              normalisation=record.normalisation)


def parse_dispersions(record, nominal: Mapping[str, float], where=None) -> DispersionSpec:
    """Build a ``DispersionSpec`` from a scenario's ``[dispersions]`` record (``scenarios/records.py``).

    The table's keys, types, ranges and rules (low < high, ...) are checked by the scenario
    schema (``scenarios/schema.py``, ``MONTECARLO_SECTIONS``); what needs the scenario's
    models is checked here.

    Parameters
    ----------
    record : DispersionsRecord, mapping or None
        ``Scenario.dispersions`` (``None`` or empty: no dispersion); its scalar entries in the
        unit of their input's TOML name (with the factor to SI), the initial attitude in
        radians.  A mapping is the table as TOML holds it
        (``{"sigma_d": {"distribution": "normal", ...}}``), checked by the schema.
    nominal : mapping of str to float
        Nominal value of every scalar input the model supports, by SI name, in SI (the model's
        ``nominal_inputs()``); it supplies omitted means/medians and defines which inputs may be
        dispersed.
    where : callable, optional
        ``where(dotted_key)`` -> location prefix of messages (``Scenario.where``).

    Returns
    -------
    DispersionSpec
        Its distributions in SI, under the inputs' SI names.

    Raises
    ------
    ValueError
        Naming the TOML key, with values in its unit: for an input the model does not support
        (naming what it needs, ``INPUT_REQUIREMENTS``), a nominal centre outside a truncated
        normal's bounds, or a distribution that reaches outside the input's physical domain.
    """
    where = where or _plain
    if isinstance(record, Mapping):  # the table as TOML holds it: through the schema first
        record = dispersions_from_table(record)
    table = {} if record is None else {entry.name: entry for entry in record.scalars}
    allowed = tuple(n for n in SCALAR_INPUTS if n in nominal)
    for name, entry in table.items():
        key = entry.input
        if name not in allowed and name in INPUT_REQUIREMENTS:
            raise ValueError(f"{where(f'dispersions.{key}')}: needs {INPUT_REQUIREMENTS[name]}; this scenario does "
                             "not have it")
        if name not in allowed:
            raise ValueError(f"{where(f'dispersions.{key}')}: unknown or unsupported input {key!r} "
                             f"(allowed: {', '.join(SCALAR_INPUTS[n].toml_name for n in allowed)})")
    scalars = []
    for name in (n for n in SCALAR_INPUTS if n in table):
        given = SCALAR_INPUTS[name]
        try:
            dist = _scalar(given, table[name], float(nominal[name]))
        except ValueError as exc:
            raise ValueError(f"{where(f'dispersions.{given.toml_name}')}: {exc}") from None
        _check_support(name, dist, where)
        scalars.append((name, dist))
    given = None if record is None else record.initial_attitude
    try:
        attitude = None if given is None else _attitude(given)
    except ValueError as exc:
        raise ValueError(f"{where(f'dispersions.{ATTITUDE_INPUT}')}: {exc}") from None
    given = None if record is None else record.density_variability
    variability = None if given is None else _variability(given)
    return DispersionSpec(scalars=tuple(scalars), attitude=attitude, variability=variability)
