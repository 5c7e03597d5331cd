"""The scenario schema: every TOML section and key, its type, unit, range and default.

A scenario file is TOML with the sections below.  Units live in the key names
(``a_km``, ``i_deg``, ``spin_rate_rpm``); the builder (``scenarios/build.py``) converts to SI
and radians once.  Sections whose content depends on a choice (``body.type``,
``atmosphere.model``) list their keys per variant.  ``docs/scenarios.md`` is generated from
this table by :func:`schema_markdown`, so the documentation cannot drift from the checks.

Validation (:func:`validate`) returns a new nested dict with defaults filled in, and raises
:class:`ScenarioError` naming the dotted key, its TOML line and the allowed values.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field

from .._validation import interval_text

REQUIRED = object()
"""Sentinel default of a key that must be given."""


class ScenarioError(ValueError):
    """A scenario file is malformed or violates the schema (message names file, line, key)."""


@dataclass(frozen=True, slots=True)
class Key:
    """One TOML key: its kind, unit, allowed range or choices, default and meaning.

    ``kind`` is one of "float", "int", "str", "bool", "datetime", "floats" (a non-empty list
    of numbers).  ``low``/``high`` bound numbers (and every element of "floats").
    """

    name: str
    kind: str
    doc: str
    default: object = REQUIRED
    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple = ()

    def range_text(self) -> str:
        """The allowed values in words, e.g. "[0, 1)" or "one of 'box', 'cylinder'"."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind not in ("float", "int", "floats") or (math.isinf(self.low) and math.isinf(self.high)):
            return "any" if self.kind in ("float", "int", "floats") else "-"
        return interval_text(self.low, self.high, low_inclusive=self.low_inclusive, high_inclusive=self.high_inclusive)


@dataclass(frozen=True, slots=True)
class Section:
    """A TOML table: common keys, plus per-variant keys selected by the ``selector`` key."""

    name: str
    doc: str
    keys: tuple[Key, ...]
    optional: bool = False
    selector: str = ""
    variants: dict[str, tuple[Key, ...]] = field(default_factory=dict)
    one_of: tuple[tuple[str, ...], ...] = ()

    def keys_for(self, variant: str | None) -> tuple[Key, ...]:
        """Common keys followed by those of ``variant`` (if the section has variants)."""
        return self.keys + self.variants.get(variant, ())


def _f(name, doc, default=REQUIRED, unit="", low=-math.inf, high=math.inf, lo_inc=True, hi_inc=True):
    return Key(name, "float", doc, default, unit, low, high, lo_inc, hi_inc)


_POS = dict(low=0.0, lo_inc=False)

SECTIONS: tuple[Section, ...] = (
    Section(
        "scenario",
        "What the scenario is.",
        (
            Key("name", "str", "Short name (shown by `gtoattitude scenarios`)."),
            Key("description", "str", "One-line description."),
        ),
    ),
    Section(
        "orbit",
        "Initial orbit. Give either `a_km` and `e`, or `perigee_altitude_km` and "
        "`apogee_altitude_km` (altitudes above the equatorial radius R_EARTH).",
        (
            Key("element_type", "str", "Whether the elements are osculating or J2 mean elements; "
                "osculating ones are converted to mean elements, which the propagator carries.",
                choices=("osculating", "mean")),
            Key("epoch", "datetime", "Epoch of the elements, UTC (TOML date-time, or ISO string)."),
            _f("a_km", "Semi-major axis a.", None, "km", 6478.137, 1.0e6),
            _f("e", "Eccentricity e.", None, "-", 0.0, 0.99, hi_inc=False),
            _f("perigee_altitude_km", "Perigee altitude r_p - R_EARTH (instead of a, e).", None, "km", 80.0, 1.0e6),
            _f("apogee_altitude_km", "Apogee altitude r_a - R_EARTH (instead of a, e).", None, "km", 80.0, 1.0e6),
            _f("i_deg", "Inclination i.", REQUIRED, "deg", 0.0, 180.0),
            _f("raan_deg", "Right ascension of the ascending node Omega.", REQUIRED, "deg", 0.0, 360.0),
            _f("argp_deg", "Argument of perigee omega.", REQUIRED, "deg", 0.0, 360.0),
            _f("mean_anomaly_deg", "Mean anomaly M at the epoch (180 = start at apogee).", 180.0, "deg", 0.0, 360.0),
        ),
        one_of=(("a_km", "e"), ("perigee_altitude_km", "apogee_altitude_km")),
    ),
    Section(
        "attitude",
        "Initial spin state. H = I_z * spin rate.",
        (
            _f("spin_axis_ra_deg", "Right ascension alpha of the spin axis z (EME2000).", REQUIRED, "deg", 0.0, 360.0),
            _f("spin_axis_dec_deg", "Declination delta of the spin axis z (EME2000).", REQUIRED, "deg", -90.0, 90.0),
            _f("spin_rate_rpm", "Spin rate.", REQUIRED, "rpm", **_POS, high=1000.0),
            _f("axial_inertia_kg_m2", "Axial moment of inertia I_z.", REQUIRED, "kg m^2", **_POS),
        ),
    ),
    Section(
        "body",
        "Body geometry (Table 1, Figs. 3-4). Lever arms are measured from the centre of mass.",
        (Key("type", "str", "Body shape.", choices=("box", "cylinder")),),
        selector="type",
        variants={
            "box": (
                _f("A1_m2", "Area of side face pair 1, A_1.", REQUIRED, "m^2", **_POS),
                _f("A2_m2", "Area of side face pair 2, A_2.", REQUIRED, "m^2", **_POS),
                _f("A0_m2", "Area of the top (and bottom) face, A_0.", REQUIRED, "m^2", low=0.0),
                _f("R_x_m", "Lever arm R_x of face 1 (half-width along x).", REQUIRED, "m", **_POS),
                _f("R_y_m", "Lever arm R_y of face 2 (half-width along y).", REQUIRED, "m", **_POS),
                _f("R_z_m", "Axial offset R_z of the side-face centres above the centre of mass.", REQUIRED, "m"),
                _f("R0_m", "Distance R_0 from the centre of mass to the top face.", REQUIRED, "m", **_POS),
                _f("R0_bottom_m", "Depth of the bottom face (area A_0) below the centre of mass; omit for an "
                   "open bottom.", None, "m", low=0.0),
            ),
            "cylinder": (
                _f("radius_m", "Cylinder radius a.", REQUIRED, "m", **_POS),
                _f("length_above_m", "Length l_1 of the shell above the centre of mass.", REQUIRED, "m", low=0.0),
                _f("length_below_m", "Length l_2 of the shell below the centre of mass.", REQUIRED, "m", low=0.0),
                Key("top", "bool", "Closed top disc.", True),
                Key("bottom", "bool", "Closed bottom disc.", True),
            ),
        },
    ),
    Section(
        "flow",
        "Free-molecular flow (Eqs. 9-15).",
        (
            Key("model", "str", "Surface coefficients: Eqs. (9-10) exact, or the hyperthermal "
                "limit of Eqs. (12-15) used by Table 1.", "hyperthermal", choices=("hyperthermal", "exact")),
            _f("incident_speed_km_s", "Incident speed v_i.", REQUIRED, "km/s", **_POS, high=20.0),
            _f("most_probable_speed_m_s", "Most probable molecular speed v_m (Eq. 2).", REQUIRED, "m/s",
               **_POS, high=5000.0),
            _f("temperature_ratio", "T_w / T_m (Eq. 10e).", REQUIRED, "-", **_POS, high=10.0),
            _f("sigma_d", "Diffusely re-emitted fraction sigma_d (Eq. 8).", REQUIRED, "-", 0.0, 1.0),
        ),
    ),
    Section(
        "atmosphere",
        "Density at perigee (Eq. 46 or NRLMSIS).",
        (
            Key("model", "str", "Density model.", choices=("exponential", "table", "nrlmsis")),
            _f("density_multiplier", "Constant factor applied to every density.", 1.0, "-", **_POS, high=100.0),
        ),
        selector="model",
        variants={
            "exponential": (
                _f("density_kg_m3", "Density rho_p at the reference altitude.", REQUIRED, "kg/m^3", **_POS),
                _f("scale_height_km", "Density scale height H_p.", REQUIRED, "km", **_POS, high=1000.0),
                _f("reference_altitude_km", "Reference altitude of density_kg_m3.", REQUIRED, "km", **_POS),
            ),
            "table": (
                Key("altitudes_km", "floats", "Increasing table altitudes.", REQUIRED, "km", 0.0, 5000.0),
                Key("densities_kg_m3", "floats", "Density at each table altitude.", REQUIRED, "kg/m^3",
                    0.0, math.inf, False),
            ),
            "nrlmsis": (
                _f("f107_sfu", "Daily F10.7 solar flux (ignored with space_weather_csv).", 150.0, "sfu", 60.0, 400.0),
                _f("f107a_sfu", "81-day mean F10.7 (ignored with space_weather_csv).", 150.0, "sfu", 60.0, 400.0),
                _f("ap", "Daily geomagnetic Ap (ignored with space_weather_csv).", 15.0, "-", 0.0, 400.0),
                Key("space_weather_csv", "str", "CSV time series (columns: date, f107, f107a, ap), "
                    "a path relative to the scenario file or a file shipped with the built-in scenarios.", ""),
                Key("space_weather", "str", "'celestrak' for the CelesTrak space-weather file shipped with the "
                    "package (observed 1957-10-01 to 2025-07-20), or a path (relative to the scenario file) to a file "
                    "in that CSSI format, e.g. a newer SW-All.txt or SW-Last5Years.txt: observed F10.7, its centred "
                    "81-day mean and 3-hourly ap in MSIS's storm-time mode (models/space_weather.py). Overrides "
                    "f107_sfu, f107a_sfu and ap; not with space_weather_csv.", ""),
                Key("version", "float", "NRLMSIS version (0 = NRLMSISE-00).", 2.1, choices=(2.1, 2.0, 0.0)),
            ),
        },
    ),
    Section(
        "variability",
        "Pass-to-pass density variability: log-normal factor with AR(1) correlation between "
        "passes (models/variability.py). Omit the section for none.",
        (
            _f("sigma_ln", "Standard deviation of ln(factor).", REQUIRED, "-", 0.0, 3.0),
            _f("correlation", "Lag-1 correlation of ln(factor) between successive passes (AR(1)).", 0.0, "-",
               -1.0, 1.0, lo_inc=False, hi_inc=False),
            Key("normalisation", "str", "Whether the factor has unit median or unit mean.", "median",
                choices=("mean", "median")),
        ),
        optional=True,
    ),
    Section(
        "drag",
        "Orbit decay by drag at each pass (propagator/drag_decay.py). Omit the section for none.",
        (
            _f("mass_kg", "Satellite mass m.", REQUIRED, "kg", **_POS),
            _f("drag_area_m2", "Drag area times drag coefficient, C_D A.", REQUIRED, "m^2", **_POS),
            Key("method", "str", "Per-pass decay formula.", "king-hele", choices=("king-hele", "quadrature")),
        ),
        optional=True,
    ),
    Section(
        "propagation",
        "Run control.",
        (
            Key("revolutions", "int", "Number of perigee passes to propagate.", 10, "-", 0, 1_000_000),
            Key("end_epoch", "datetime", "Stop at this epoch (UTC); empty = no limit.", None),
            _f("reentry_altitude_km", "A member whose perigee falls below this stops (status 1).", 100.0, "km",
               0.0, 1000.0),
            Key("kick_method", "str", "Per-pass kick: leading terms of Eq. (55) or quadrature of Eq. (52).",
                "asymptotic", choices=("asymptotic", "quadrature")),
            Key("j2", "bool", "Apply the J2 secular drift of Omega, omega, M between passes.", True),
        ),
        optional=True,
    ),
)

SECTION_BY_NAME = {s.name: s for s in SECTIONS}

OTHER_LAYER_SECTIONS = {
    "sensor": "gtoattitude.estimation.config", "filter": "gtoattitude.estimation.config",
    "truth": "gtoattitude.estimation.config", "tuning": "gtoattitude.estimation.config",
    "dispersions": "gtoattitude.montecarlo", "firing": "gtoattitude.montecarlo",
}
"""Tables that belong to the filter and Monte Carlo layers: :func:`validate` leaves them to
the modules named here (which check them) and does not return them."""


def _check_value(key: Key, value, where):
    """Return ``value`` converted to the key's kind, or raise ScenarioError."""
    kind = key.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {value!r}")
        if key.choices and value not in key.choices:
            raise ScenarioError(f"{where}: must be {key.range_text()}, got {value!r}")
        return value
    if kind == "datetime":
        return _check_datetime(value, where)
    if kind == "floats":
        if not isinstance(value, list) or not value:
            raise ScenarioError(f"{where}: must be a non-empty list of numbers, got {value!r}")
        return [_check_number(key, v, f"{where}[{n}]", float) for n, v in enumerate(value)]
    return _check_number(key, value, where, int if kind == "int" else float)


def _check_number(key: Key, value, where, kind):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and isinstance(value, float)):
        word = "an integer" if kind is int else "a number"
        unit = f" in {key.unit}" if key.unit and key.unit != "-" else ""
        raise ScenarioError(f"{where}: must be {word}{unit}, got {value!r}")
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    if key.choices:
        if value not in key.choices:
            raise ScenarioError(f"{where}: must be {key.range_text()}, got {value!r}")
        return kind(value)
    bad_low = value < key.low if key.low_inclusive else value <= key.low
    bad_high = value > key.high if key.high_inclusive else value >= key.high
    if bad_low or bad_high:
        unit = f" {key.unit}" if key.unit and key.unit != "-" else ""
        raise ScenarioError(f"{where}: must be in {key.range_text()}{unit}, got {value!r}")
    return kind(value)


def _check_datetime(value, where):
    """A TOML date-time (naive = UTC, or with offset) or an ISO string -> numpy.datetime64[ns] UTC."""
    import numpy as np

    if isinstance(value, str):
        try:
            value = _dt.datetime.fromisoformat(value.replace("Z", "+00:00"))
        except ValueError:
            raise ScenarioError(f"{where}: must be a UTC date-time such as 1981-12-20T00:00:00Z, got {value!r}") from None
    if isinstance(value, _dt.datetime):
        if value.tzinfo is not None:
            value = value.astimezone(_dt.timezone.utc).replace(tzinfo=None)
        return np.datetime64(value, "ns")
    if isinstance(value, _dt.date):
        return np.datetime64(value, "ns")
    raise ScenarioError(f"{where}: must be a UTC date-time such as 1981-12-20T00:00:00Z, got {value!r}")


def validate(document: dict, where) -> dict:
    """Check a parsed TOML document against :data:`SECTIONS`; return it with defaults filled in.

    Parameters
    ----------
    document : dict
        Output of ``tomllib.loads``.
    where : callable
        ``where(dotted_key)`` returns the location prefix for messages, e.g.
        ``"marecs-a.toml, line 12, key 'orbit.e'"``.

    Tables of :data:`OTHER_LAYER_SECTIONS` are skipped (their owners validate them).

    Raises
    ------
    ScenarioError
        On an unknown section or key, a missing required key, a wrong type, or a value out of
        range; the message names the key, its line and what is allowed.
    """
    out: dict = {}
    for name in document:
        if name in OTHER_LAYER_SECTIONS:
            continue
        if name not in SECTION_BY_NAME:
            raise ScenarioError(f"{where(name)}: unknown section [{name}]; allowed: "
                                + ", ".join([s.name for s in SECTIONS] + list(OTHER_LAYER_SECTIONS)))
        if not isinstance(document[name], dict):
            raise ScenarioError(f"{where(name)}: must be a table [{name}], got {document[name]!r}")
    for section in SECTIONS:
        if section.name not in document:
            if not section.optional:
                raise ScenarioError(f"{where(section.name)}: missing required section [{section.name}]")
            if any(k.default is REQUIRED for k in section.keys):
                continue
        out[section.name] = _validate_section(section, document.get(section.name, {}), where)
    return out


def _validate_section(section: Section, table: dict, where) -> dict:
    variant = None
    if section.selector:
        selector_key = section.keys[0]
        dotted = f"{section.name}.{section.selector}"
        if section.selector not in table:
            raise ScenarioError(f"{where(section.name)}: missing required key '{dotted}' "
                                f"({selector_key.range_text()})")
        variant = _check_value(selector_key, table[section.selector], where(dotted))
    keys = {k.name: k for k in section.keys_for(variant)}
    values = {}
    for name, value in table.items():
        dotted = f"{section.name}.{name}"
        if name not in keys:
            context = f" for {section.selector} = {variant!r}" if variant else ""
            raise ScenarioError(f"{where(dotted)}: unknown key '{dotted}'{context}; allowed: " + ", ".join(keys))
        values[name] = _check_value(keys[name], value, where(dotted))
    for group in section.one_of:
        given = [g for g in group if g in values]
        if given and len(given) != len(group):
            missing = [g for g in group if g not in values]
            raise ScenarioError(f"{where(section.name + '.' + given[0])}: '{section.name}.{missing[0]}' "
                                f"is needed with '{section.name}.{given[0]}'")
    if section.one_of:
        complete = [g for g in section.one_of if all(k in values for k in g)]
        if len(complete) != 1:
            options = " or ".join("(" + ", ".join(g) + ")" for g in section.one_of)
            raise ScenarioError(f"{where(section.name)}: give exactly one of {options}")
    for key in keys.values():
        if key.name in values:
            continue
        if key.default is REQUIRED:
            raise ScenarioError(f"{where(section.name)}: missing required key '{section.name}.{key.name}' "
                                f"({key.range_text()}{' ' + key.unit if key.unit not in ('', '-') else ''})")
        values[key.name] = key.default
    return values


def schema_markdown() -> str:
    """The schema as Markdown tables, one per section (the body of ``docs/scenarios.md``)."""
    lines = []
    for section in SECTIONS:
        flag = " (optional)" if section.optional else ""
        lines += [f"### [{section.name}]{flag}", "", section.doc, ""]
        groups = [("", section.keys)] + [(f"{section.selector} = \"{v}\"", ks) for v, ks in section.variants.items()]
        for title, keys in groups:
            if title:
                lines += [f"With `{title}`:", ""]
            lines += ["| key | type | unit | allowed | default | meaning |", "|---|---|---|---|---|---|"]
            for k in keys:
                default = "**required**" if k.default is REQUIRED else ("-" if k.default is None else repr(k.default))
                lines.append(f"| `{k.name}` | {k.kind} | {k.unit or '-'} | {k.range_text()} | {default} | {k.doc} |")
            lines.append("")
    return "\n".join(lines)
