"""One frozen SI record per TOML table, built once from the schema.

The schema (``scenarios/schema.py``) gives every key a unit in its name (``spin_rate_rpm``,
``i_deg``, ``a_km``); :func:`build_records` turns each validated table into a frozen dataclass
whose fields carry the key's name without its unit and the value in SI units and radians:

==================  ===========================  =====================================
unit in the schema  field                        value
==================  ===========================  =====================================
deg                 ``spin_axis_ra_deg`` -> ``spin_axis_ra``   rad
deg^2               ``covariance_deg2`` -> ``covariance``      rad^2
rpm                 ``spin_rate_rpm`` -> ``spin_rate``         rad/s
km, km/s            ``a_km`` -> ``a``                          m, m/s
mm                  ``com_offset_sigma_mm`` -> ``com_offset_sigma``  m
h, deg/sqrt(h)      ``contact_windows_h`` -> ``contact_windows``     s, rad/sqrt(s)
deg/day             ``final_drift_deg_per_day`` -> ``final_drift``   rad/s
%                   ``thrust_sigma_percent`` -> ``thrust_sigma``     fraction
SI units            ``thrust_N`` -> ``thrust``, ``mass_kg`` -> ``mass``  unchanged
==================  ===========================  =====================================

Numbers lists become tuples (windows and 2 x 2 matrices tuples of tuples), date-times stay
``numpy.datetime64[ns]`` UTC, strings and booleans are unchanged.  Every key of every variant
of a table is a field (a key of a variant not chosen is None).  Sub-tables are nested records,
arrays of tables tuples of records; the ``[dispersions.<input>]`` tables are
:class:`ScalarDispersion` records in ``scalars``.  A dispersion's numbers are those of the TOML
(in the unit of its input's name, ``perigee_altitude_km``) with :attr:`ScalarDispersion.factor`
beside them: ``montecarlo.dispersions`` multiplies them by it once, and from there the Monte Carlo
runs in SI under the input's SI name (``perigee_altitude``).  :data:`DISPERSED_INPUTS` is the one
mapping between the two names (SI name -> TOML key, factor, SI unit).

The record types are made from the schema (:data:`RECORD_TYPES`, one per table, named after it:
``AttitudeRecord``, ``ManoeuvreRecord``, ...); :class:`Records` holds a scenario's records and
the loader hangs them on ``Scenario`` (``scenario.attitude.spin_rate``, ``scenario.manoeuvres``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .schema import DISPERSION_INPUTS, MONTECARLO_SECTIONS, TABLES, Key, Section

DEG = math.pi / 180.0

UNITS: dict[str, tuple[str, float, str]] = {
    "deg": ("_deg", DEG, "rad"),
    "deg^2": ("_deg2", DEG * DEG, "rad^2"),
    "rpm": ("_rpm", 2.0 * math.pi / 60.0, "rad/s"),
    "km": ("_km", 1e3, "m"),
    "km/s": ("_km_s", 1e3, "m/s"),
    "mm": ("_mm", 1e-3, "m"),
    "h": ("_h", 3600.0, "s"),
    "deg/sqrt(h)": ("_deg_per_sqrt_h", DEG, "rad/sqrt(s)"),  # then / 60 (DIVISORS)
    "deg/day": ("_deg_per_day", DEG / 86400.0, "rad/s"),
    "%": ("_percent", 1.0, "fraction"),  # then / 100
    "s": ("_s", 1.0, "s"),
    "m": ("_m", 1.0, "m"),
    "m/s": ("_m_s", 1.0, "m/s"),
    "m^2": ("_m2", 1.0, "m^2"),
    "kg": ("_kg", 1.0, "kg"),
    "kg m^2": ("_kg_m2", 1.0, "kg m^2"),
    "kg/m^3": ("_kg_m3", 1.0, "kg/m^3"),
    "N": ("_N", 1.0, "N"),
    "N m s": ("_Nms", 1.0, "N m s"),
    "A m^2": ("_A_m2", 1.0, "A m^2"),
    "sfu": ("_sfu", 1.0, "sfu"),
}
"""Schema unit -> (the suffix of the key names in it, the factor to SI / radians, the SI unit)."""

DIVISORS = {"deg/sqrt(h)": 60.0, "%": 100.0}
"""Units whose SI value is (value x factor) / divisor: sqrt(3600 s) per sqrt(h), 100 per percent."""

PLURAL = {"manoeuvre": "manoeuvres", "station": "stations", "apogee_burn": "apogee_burns", "panel": "panels",
          "determination": "determinations"}
"""Arrays of tables: the record field (tuple of records) of ``[[name]]``."""


def si_name(key: Key) -> str:
    """The record field of ``key``: its name without the unit suffix (``spin_rate_rpm`` -> ``spin_rate``)."""
    suffix = UNITS[key.unit][0] if key.unit in UNITS else ""
    return key.name[: -len(suffix)] if suffix and key.name.endswith(suffix) else key.name


def si_factor(unit: str) -> float:
    """The factor from the schema unit ``unit`` to SI / radians (1 for SI units and no unit)."""
    return UNITS[unit][1] if unit in UNITS else 1.0


def si_value(kind: str, value, factor: float, divisor: float = 1.0):
    """A validated value of a key of ``kind`` in SI: numbers times ``factor`` (then / ``divisor``), lists as tuples."""
    if value is None:
        return None

    def si(v):
        v = v * factor if factor != 1.0 else v
        return v / divisor if divisor != 1.0 else v

    if kind in ("float", "int"):
        return si(value)
    if kind == "floats":
        return tuple(si(float(v)) for v in value)
    if kind in ("windows", "matrix2"):
        return tuple(tuple(si(float(v)) for v in row) for row in value)
    if kind == "strs":
        return tuple(value)
    return value


def _record_name(table: str) -> str:
    return "".join(part.capitalize() for part in table.strip("<>").split("_")) + "Record"


def _all_keys(section: Section) -> dict[str, Key]:
    keys: dict[str, Key] = {}
    for key in section.keys + tuple(k for ks in section.variants.values() for k in ks):
        keys.setdefault(key.name, key)
    return keys


@dataclass(frozen=True, slots=True)
class ScalarDispersion:
    """One ``[dispersions.<input>]`` table: ``low``, ``high``, ``mean``, ``sigma``, ``median`` in the unit of
    the input's name, as the TOML gives them (module notes).

    ``input`` is that name (``perigee_altitude_km``), ``name`` the SI one (``perigee_altitude``);
    ``factor`` is SI per unit of the name (1e3 for km, pi / 180 for deg).  Keys the
    distribution does not take are None; ``sigma_ln`` is dimensionless.
    """

    input: str
    name: str
    factor: float
    distribution: str
    mean: float | None = None
    sigma: float | None = None
    low: float | None = None
    high: float | None = None
    median: float | None = None
    sigma_ln: float | None = None


@dataclass(frozen=True, slots=True)
class DispersedInput:
    """A scalar input a ``[dispersions.<input>]`` table may name: its SI name, its TOML key and the factor.

    ``name`` is the SI name (the record field, the Monte Carlo's input column ``inputs/<name>``,
    ``perigee_altitude``); ``key`` the schema key of the TOML (``perigee_altitude_km``, its domain
    in the key's unit); ``factor`` SI per unit of the key (1e3 for km, pi / 180 for deg); ``unit``
    the SI unit ("m", "rad"; the key's own for sfu and dimensionless inputs); ``domain`` the key
    with its bounds in SI (the bounds times the factor), for checking SI values.
    """

    name: str
    key: Key
    factor: float
    unit: str
    domain: Key

    @property
    def toml_name(self) -> str:
        """The key of the TOML (``perigee_altitude_km``), as messages and reports name the input."""
        return self.key.name

    def to_user(self, value):
        """``value`` (SI) in the unit of the TOML key."""
        return value / self.factor if self.factor != 1.0 else value


def _dispersed_input(key: Key) -> DispersedInput:
    factor, unit = si_factor(key.unit), UNITS[key.unit][2] if key.unit in UNITS else key.unit
    domain = dataclasses.replace(key, name=si_name(key), unit=unit, low=key.low * factor, high=key.high * factor)
    return DispersedInput(si_name(key), key, factor, unit, domain)


DISPERSED_INPUTS: dict[str, DispersedInput] = {si_name(k): _dispersed_input(k) for k in DISPERSION_INPUTS}
"""Every dispersible scalar input by SI name, in the order of ``schema.DISPERSION_INPUTS`` (the draw order)."""

_BY_TOML_NAME = {d.toml_name: d for d in DISPERSED_INPUTS.values()}


def toml_name(name: str) -> str:
    """The TOML key of the dispersed input ``name`` (SI); any other name (``initial_attitude``) as given."""
    return DISPERSED_INPUTS[name].toml_name if name in DISPERSED_INPUTS else name


def _scalar_dispersion(name: str, table: dict) -> ScalarDispersion:
    given = _BY_TOML_NAME[name]
    values = {k: table.get(k) for k in ("mean", "sigma", "low", "high", "median", "sigma_ln")}
    return ScalarDispersion(name, given.name, given.factor, table["distribution"], **values)


def _make_type(section: Section, path: str) -> type:
    """The frozen record type of ``section`` (nested types for its sub-tables, :data:`RECORD_TYPES`)."""
    fields, doc = [], []
    for key in _all_keys(section).values():
        unit = UNITS[key.unit][2] if key.unit in UNITS else key.unit
        fields.append((si_name(key), object, dataclasses.field(default=None)))
        doc.append(f"{si_name(key)} : {key.kind}{'' if unit in ('', '-') else ', ' + unit}\n    {key.doc}")
    for sub in section.subsections:
        _make_type(sub, f"{path}.{sub.name}")
        fields.append((PLURAL.get(sub.name, sub.name) if sub.array else sub.name, object,
                       dataclasses.field(default=() if sub.array else None)))
    if section.entry is not None:
        fields.append(("scalars", tuple, dataclasses.field(default=())))
    cls = dataclasses.make_dataclass(_record_name(path.split(".")[-1]), fields, frozen=True, slots=True)
    cls.__module__ = __name__
    cls.__doc__ = (f"The ``[{path}]`` table in SI units and radians (``scenarios.records``).\n\nAttributes\n"
                   "----------\n" + "\n".join(doc))
    RECORD_TYPES[path] = globals()[cls.__name__] = cls  # a module attribute: records pickle
    return cls


RECORD_TYPES: dict[str, type] = {}
"""The record type of each table and sub-table by dotted path (``"attitude"``, ``"body.panel"``)."""
for _section in TABLES:
    _make_type(_section, _section.name)


def build_record(section: Section, values: dict, path: str | None = None):
    """The frozen SI record of the validated table ``values`` of ``section``."""
    path = path or section.name
    keys = _all_keys(section)
    out = {}
    for name, value in values.items():
        if name in keys:
            key = keys[name]
            out[si_name(key)] = si_value(key.kind, value, si_factor(key.unit), DIVISORS.get(key.unit, 1.0))
    for sub in section.subsections:
        if sub.name not in values:
            continue
        given = values[sub.name]
        field = PLURAL.get(sub.name, sub.name) if sub.array else sub.name
        out[field] = (tuple(build_record(sub, v, f"{path}.{sub.name}") for v in given) if sub.array
                      else build_record(sub, given, f"{path}.{sub.name}"))
    if section.entry is not None:
        names = {e.name for e in section.entries}  # in the order of the file
        out["scalars"] = tuple(_scalar_dispersion(n, v) for n, v in values.items() if n in names)
    return RECORD_TYPES[path](**out)


@dataclass(frozen=True, slots=True)
class Records:
    """A scenario's tables as records: ``tables[name]`` the record (a tuple for an array of tables).

    An omitted optional table is None (an omitted array the empty tuple), as ``Scenario.values``
    leaves it out; a table whose keys all have defaults is there with them.  Each table is also
    an attribute (:data:`ATTRIBUTES`): ``records.attitude``, ``records.manoeuvres``.
    """

    tables: dict

    def __getitem__(self, name: str):
        return self.tables[name]

    def __getattr__(self, name: str):
        if name not in ATTRIBUTES:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return self.get(ATTRIBUTES[name])

    def get(self, name: str):
        """The record of table ``name`` (None, or () for an array, when absent)."""
        if name in self.tables:
            return self.tables[name]
        section = _BY_NAME[name]
        return () if section.array else None


_BY_NAME = {s.name: s for s in TABLES}
ATTRIBUTES = {PLURAL.get(s.name, s.name) if s.array else s.name: s.name for s in TABLES}
"""``Scenario`` attribute -> table (``scenario.manoeuvres`` is ``[[manoeuvre]]``)."""


def build_records(values: dict, sections: tuple[Section, ...] = TABLES) -> Records:
    """The records of every table of the validated document ``values`` (``schema.validate``)."""
    tables = {}
    for section in sections:
        if section.name not in values:
            continue
        given = values[section.name]
        tables[section.name] = (tuple(build_record(section, v) for v in given) if section.array
                                else build_record(section, given))
    return Records(tables)


def dispersions_record(values: dict):
    """The ``[dispersions]`` record of a validated document holding only that table (None if absent)."""
    section = next(s for s in MONTECARLO_SECTIONS if s.name == "dispersions")
    return build_record(section, values["dispersions"]) if "dispersions" in values else None


def dispersions_from_table(table: dict, where=None):
    """The record of a ``[dispersions]`` table given as a dict, as TOML would hold it (checked by the schema)."""
    from .schema import _plain, validate

    section = next(s for s in MONTECARLO_SECTIONS if s.name == "dispersions")
    return dispersions_record(validate({"dispersions": table}, where or _plain, (section,)))
