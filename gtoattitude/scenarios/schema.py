"""The scenario schema: every TOML table and key, its type, unit, range and default.

A scenario file is TOML with the tables below.  Units live in the key names (``a_km``,
``i_deg``, ``spin_rate_rpm``); the builders (``scenarios/build.py``, ``estimation/config.py``,
``montecarlo/``) convert to SI and radians once.  Every table of the file is declared here --
the scenario's physics (:data:`SECTIONS`), the filter's (:data:`FILTER_SECTIONS`) and the
Monte Carlo's (:data:`MONTECARLO_SECTIONS`) -- so ``gtoattitude scenario check`` validates all
of them and ``docs/scenarios.md`` is generated from them (:func:`schema_markdown`;
``scripts/make_scenario_docs.py`` rewrites its "Keys" part).

Validation (:func:`validate`) returns a new nested dict with defaults filled in, and raises
:class:`ScenarioError` naming the file, the TOML line, the dotted key, its value and what is
allowed.  The layers above read their tables as SI records (``scenarios/records.py``) and never
see raw TOML.

Declaring a table or a key
--------------------------
* A key: ``Key(name, kind, doc, default, unit, low, high, ...)`` (``_f(...)`` for a float);
  ``kind`` is "float", "int", "str", "bool", "datetime", "floats", "windows" or "matrix2";
  ``default=REQUIRED`` makes it mandatory, ``None`` optional without a value.
* A table: ``Section(name, doc, keys, optional=True, ...)`` appended to one of the tuples above.
  Keys that depend on a choice: ``selector="type", variants={"box": (...), ...}``.
  Rules across keys: ``rules=(Ordered("low", "high"), Exclusive(("a", "b")), Together(...), Sized(...),
  Monotonic(...), OnlyWith(...))``.
  Sub-tables ``[name.sub]``: ``subsections=(Section("sub", ...),)``; sub-tables named by the
  user from a list (``[dispersions.<input>]``): ``entries=(Key, ...)`` and one ``entry`` shape
  whose ``Key(..., from_entry="bounds")`` take the bounds and unit of the chosen entry.
  An array of tables ``[[name]]``: ``array=True`` (the value is a list of validated dicts);
  rules across its tables and against other tables: ``array_rules=(Increasing("apogee"), ...)``.
* The consumer reads the table's record (``scenarios/records.py``: ``scenario.attitude``, in SI):
  an omitted optional table is None unless all its keys have defaults (then it is there,
  defaults filled in); an omitted array is the empty tuple.
* Then run ``scripts/make_scenario_docs.py``; ``tests/scenarios/test_loader.py`` checks the docs.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field, replace

from .._validation import interval_text
from ..models.atmosphere import MSIS_AP_RANGE, MSIS_F107_RANGE

REQUIRED = object()
"""Sentinel default of a key that must be given."""


class ScenarioError(ValueError):
    """A scenario file is malformed or violates the schema (message names file, line, key)."""


@dataclass(frozen=True, slots=True)
class Key:
    """One TOML key: its kind, unit, allowed range or choices, default and meaning.

    ``kind`` is one of "float", "int", "str", "bool", "datetime", "floats" (a non-empty list
    of numbers), "strs" (a non-empty list of strings, checked by their user), "windows" (a non-empty list of sorted, non-overlapping ``[start, end]``
    pairs), "matrix2" (a 2 x 2 list of numbers, ``[[a, b], [c, d]]``).  ``low``/``high`` bound
    numbers (and every element of "floats", "windows" and "matrix2").
    ``from_entry`` (keys of an ``entry`` shape only): "unit" takes the unit of the entry chosen;
    "bounds" also intersects the key's bounds with the entry's (a dispersion's ``low`` lies in
    its input's domain).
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
    from_entry: str = ""

    def range_text(self) -> str:
        """The allowed values in words, e.g. "[0, 1)" or "one of 'box', 'cylinder'".

        >>> Key("e", "float", "Eccentricity.", low=0.0, high=0.99, high_inclusive=False).range_text()
        '[0, 0.99)'
        >>> Key("model", "str", "Density model.", choices=("exponential", "nrlmsis")).range_text()
        "one of 'exponential', 'nrlmsis'"
        """
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        numeric = self.kind in ("float", "int", "floats", "windows", "matrix2")
        own = "any" if math.isinf(self.low) and math.isinf(self.high) else interval_text(
            self.low, self.high, low_inclusive=self.low_inclusive, high_inclusive=self.high_inclusive)
        if self.from_entry == "bounds":
            return "the input's domain" + ("" if own == "any" else f" and {own}")
        return own if numeric else "-"

    def contains(self, value: float) -> bool:
        """Whether the number ``value`` lies within ``low``/``high`` (choices are not looked at)."""
        above = value >= self.low if self.low_inclusive else value > self.low
        below = value <= self.high if self.high_inclusive else value < self.high
        return bool(above and below)

    def within(self, domain: Key) -> Key:
        """This key with ``domain``'s unit and (for ``from_entry="bounds"``) bounds intersected with it."""
        if self.from_entry == "unit":
            return replace(self, unit=domain.unit, from_entry="")
        low, low_inc = max((self.low, not self.low_inclusive), (domain.low, not domain.low_inclusive))
        high, high_inc = min((self.high, self.high_inclusive), (domain.high, domain.high_inclusive))
        return replace(self, unit=domain.unit, low=low, high=high, low_inclusive=not low_inc,
                       high_inclusive=high_inc, from_entry="")


@dataclass(frozen=True, slots=True)
class Ordered:
    """Rule: key ``low`` < key ``high`` (``<=`` unless ``strict``), checked when both are given."""

    low: str
    high: str
    strict: bool = True

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.low}` {'<' if self.strict else '<='} `{self.high}`"

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError if both keys are given and out of order."""
        low, high = values.get(self.low), values.get(self.high)
        if low is None or high is None or (low < high if self.strict else low <= high):
            return
        raise ScenarioError(f"{where(f'{path}.{self.high}')}: must be {'>' if self.strict else '>='} "
                            f"'{path}.{self.low}' = {low!r}, got {high!r}")


@dataclass(frozen=True, slots=True)
class Exclusive:
    """Rule: at most one of the keys ``names`` is given (``blank``: an empty string counts as not given)."""

    names: tuple[str, ...]
    blank: bool = False

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return "at most one of " + ", ".join(f"`{n}`" for n in self.names)

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError if more than one of the keys is given."""
        given = [n for n in self.names if values.get(n) is not None and not (self.blank and values.get(n) == "")]
        if len(given) > 1:
            raise ScenarioError(f"{where(f'{path}.{given[1]}')}: give at most one of "
                                + ", ".join(f"'{path}.{n}'" for n in self.names) + f", got {', '.join(given)}")


@dataclass(frozen=True, slots=True)
class Together:
    """Rule: the keys ``names`` are given all together or not at all."""

    names: tuple[str, ...]

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return ", ".join(f"`{n}`" for n in self.names) + " together"

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError if some but not all of the keys are given."""
        given = [n for n in self.names if values.get(n) is not None]
        if given and len(given) != len(self.names):
            missing = next(n for n in self.names if n not in given)
            raise ScenarioError(f"{where(f'{path}.{given[0]}')}: '{path}.{missing}' is needed with "
                                f"'{path}.{given[0]}'")


@dataclass(frozen=True, slots=True)
class Sized:
    """Rule: each list key of ``names`` has ``length`` entries, or (``length`` 0) as many as the key ``like``."""

    names: tuple[str, ...]
    length: int = 0
    like: str = ""
    at_least: int = 0

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        keys = ", ".join(f"`{n}`" for n in self.names)
        if self.length:
            return f"{keys} with {self.length} entries"
        return f"{keys} with as many entries as `{self.like}`" + (f" (at least {self.at_least})" if self.at_least
                                                                  else "")

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError at the first list key of the wrong length."""
        want = self.length or (len(values[self.like]) if values.get(self.like) is not None else None)
        if want is None:
            return
        if self.at_least and want < self.at_least:
            raise ScenarioError(f"{where(f'{path}.{self.like}')}: must have at least {self.at_least} entries, "
                                f"got {want}")
        for name in self.names:
            value = values.get(name)
            if value is not None and len(value) != want:
                what = f"{want} entries" + (f" (one per entry of '{path}.{self.like}')" if self.like else "")
                raise ScenarioError(f"{where(f'{path}.{name}')}: must have {what}, got {len(value)}: {value!r}")


@dataclass(frozen=True, slots=True)
class Monotonic:
    """Rule: the list key ``name`` increases (``sign`` +1) or decreases (-1) strictly from entry to entry."""

    name: str
    sign: int = 1

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` strictly {'increasing' if self.sign > 0 else 'decreasing'}"

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError at the first entry out of order."""
        value = values.get(self.name) or ()
        for n in range(1, len(value)):
            if not self.sign * (value[n] - value[n - 1]) > 0:
                word = "above" if self.sign > 0 else "below"
                raise ScenarioError(f"{where(f'{path}.{self.name}')}: entry {n} = {value[n]!r} must be {word} "
                                    f"entry {n - 1} = {value[n - 1]!r} (strictly "
                                    f"{'increasing' if self.sign > 0 else 'decreasing'})")


@dataclass(frozen=True, slots=True)
class Unique:
    """Rule of an array of tables: key ``name`` differs from one table to every other."""

    name: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` differs from table to table"

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table repeating an earlier table's key."""
        seen: dict = {}
        for n, item in enumerate(items):
            value = item[self.name]
            if value in seen:
                raise ScenarioError(f"{where(f'{path}[{n}].{self.name}')}: {value!r} is also {path} [{seen[value]}]; "
                                    f"'{self.name}' must differ from table to table")
            seen[value] = n


@dataclass(frozen=True, slots=True)
class Requires:
    """Rule: when the key ``name`` is true, the key ``other`` ("key" of the same table or "table.key") is given
    (and true, for a switch)."""

    name: str
    other: str
    why: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` = true needs `{self.other}` ({self.why})"

    def check(self, values: dict, path: str, where, document: dict | None = None) -> None:
        """Raise ScenarioError if ``name`` is true and ``other`` is missing or false."""
        if values.get(self.name) is not True:
            return
        table, _, key = self.other.rpartition(".")
        other = (document.get(table) or {}).get(key) if table else values.get(key)
        if other is None or other is False:
            dotted = self.other if table else f"{path}.{self.other}"
            raise ScenarioError(f"{where(f'{path}.{self.name}')}: needs '{dotted}' ({self.why}); got "
                                f"{other!r}")


@dataclass(frozen=True, slots=True)
class OnlyWith:
    """Rule: the sub-table ``name`` is given only when the selector ``selector`` is ``value``."""

    name: str
    selector: str
    value: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` only with `{self.selector} = \"{self.value}\"`"

    def check(self, values: dict, path: str, where) -> None:
        """Raise ScenarioError for the sub-table under another choice of the selector."""
        if self.name in values and values.get(self.selector) != self.value:
            raise ScenarioError(f"{where(f'{path}.{self.name}')}: [[{path}.{self.name}]] tables need "
                                f"{path}.{self.selector} = {self.value!r}, got {values.get(self.selector)!r}")


@dataclass(frozen=True, slots=True)
class WithinRun:
    """Rule of ``[[manoeuvre]]``: key ``name`` < ``propagation.revolutions`` (the run's passes) unless
    ``[firing]`` gives the firing's apogee or epoch (then :class:`Below` bounds it) or the scenario has
    ``[[apogee_burn]]`` tables (then :class:`BurnSequence` puts the manoeuvres before the first burn;
    ``plan`` flies them, not the run)."""

    name: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return (f"`{self.name}` < `propagation.revolutions` (the manoeuvre lies within the run) when [firing] gives "
                "no `apogee` or `epoch` and there is no [[apogee_burn]]")

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table at or beyond the run's last pass."""
        firing = document.get("firing") or {}
        if firing.get("apogee") is not None or firing.get("epoch") is not None or document.get("apogee_burn"):
            return
        revolutions = (document.get("propagation") or {}).get("revolutions")
        for n, item in enumerate(items):
            if revolutions is not None and not item[self.name] < revolutions:
                raise ScenarioError(f"{where(f'{path}[{n}].{self.name}')}: apogee {item[self.name]} lies at or beyond "
                                    f"the end of the run ('propagation.revolutions' = {revolutions}); the manoeuvre "
                                    f"needs revolutions >= {item[self.name] + 1}")


@dataclass(frozen=True, slots=True)
class Increasing:
    """Rule of an array of tables: key ``name`` increases strictly from one table to the next."""

    name: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` increases from one table to the next"

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table whose key is not above the previous table's."""
        for n in range(1, len(items)):
            low, high = items[n - 1][self.name], items[n][self.name]
            if not low < high:
                raise ScenarioError(f"{where(f'{path}[{n}].{self.name}')}: must be > '{path}[{n - 1}].{self.name}' "
                                    f"= {low!r} (tables in order), got {high!r}")


@dataclass(frozen=True, slots=True)
class AllButLast:
    """Rule of an array of tables: the keys ``names`` are given in every table but the last, and not in the last."""

    names: tuple[str, ...]
    why: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return ", ".join(f"`{n}`" for n in self.names) + f" in every table but the last ({self.why})"

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError for a missing key before the last table, or one given in the last."""
        for n, item in enumerate(items):
            given = [k for k in self.names if item.get(k) is not None]
            if n < len(items) - 1 and not given:
                raise ScenarioError(f"{where(f'{path}[{n}]')}: missing required key '{path}[{n}].{self.names[0]}' "
                                    f"(every table but the last; {self.why})")
            if n == len(items) - 1 and given:
                raise ScenarioError(f"{where(f'{path}[{n}].{given[0]}')}: not allowed in the last table "
                                    f"[[{path}]] ({self.why})")


@dataclass(frozen=True, slots=True)
class Below:
    """Rule of an array of tables: key ``name`` of every table < the key ``other`` ("table.key") when given."""

    name: str
    other: str

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return f"`{self.name}` < `{self.other}` when that is given"

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table whose key is not below the other table's key."""
        table, key = self.other.split(".")
        bound = document.get(table, {}).get(key)
        for n, item in enumerate(items):
            if bound is not None and not item[self.name] < bound:
                raise ScenarioError(f"{where(f'{path}[{n}].{self.name}')}: must be < '{self.other}' = {bound!r}, "
                                    f"got {item[self.name]!r}")


@dataclass(frozen=True, slots=True)
class BurnSequence:
    """Rule of ``[[apogee_burn]]``: the campaign is complete, in time order, and its propellant suffices.

    * ``[engine]`` and ``[spacecraft]`` are given, and no impulsive ``[firing]`` target beside the
      burns; ``[[manoeuvre]]`` tables only before the first burn, given by its ``apogee`` (they
      bring the axis to the first burn's attitude, ``firing/closed_loop.py``);
    * the dry inertias of ``[spacecraft]`` do not exceed the wet ones of ``[attitude]``;
    * each burn has an ``apogee`` or an ``ignition_epoch``, increasing from one burn to the next;
    * the propellant (``models.engine.EngineModel``, with the start-up profile if any): a "fixed"
      burn spends P(T) (F T / (Isp g0) at constant thrust), a "delta_v" burn the propellant of
      the duration giving that Delta v (m0 (1 - exp(-Delta v / (Isp g0))) at constant thrust)
      from the mass m0 the burns before it leave; their sum must not exceed
      ``spacecraft.propellant_kg``.  An "orbit" burn's propellant is only known once it is solved
      (``firing/campaign.py`` checks it there); here it counts as zero, so this check is necessary,
      not sufficient.
    """

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return ("[engine] and [spacecraft] given, no [firing] target beside the burns, any [[manoeuvre]] before the "
                "first burn's `apogee`; `apogee` or "
                "`ignition_epoch` "
                "in every table, increasing; the propellant of the 'fixed' and 'delta_v' burns within "
                "`spacecraft.propellant_kg`")

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table (or key) that breaks the rule."""
        from ..models.engine import EngineModel

        if not items:
            return
        for name in ("engine", "spacecraft"):
            if name not in document:
                raise ScenarioError(f"{where(f'{path}[0]')}: [[{path}]] needs an [{name}] table")
        first = items[0]["apogee"]
        for n, item in enumerate(document.get("manoeuvre") or ()):
            if first is None or not item["apogee"] < first:
                raise ScenarioError(f"{where(f'manoeuvre[{n}].apogee')}: [[manoeuvre]] tables beside [[{path}]] "
                                    f"reorient the axis before the first burn (its apogee {first!r}; the last "
                                    "manoeuvre's target is the pre-bias for its attitude, the later burns' attitudes "
                                    f"are taken as reached), got {item['apogee']!r}")
        firing = document.get("firing") or {}
        given = [k for k in ("apogee", "epoch", "target_ra_deg", "target_inclination_deg") if firing.get(k) is not None]
        if given:
            raise ScenarioError(f"{where(f'firing.{given[0]}')}: give either [firing] (one impulsive firing) or "
                                f"[[{path}]] tables (finite burns), not both")
        engine, craft, attitude = document["engine"], document["spacecraft"], document.get("attitude", {})
        for axis in ("axial", "transverse"):
            dry, wet = craft[f"dry_{axis}_inertia_kg_m2"], attitude.get(f"{axis}_inertia_kg_m2")
            if wet is not None and dry > wet:
                raise ScenarioError(f"{where(f'spacecraft.dry_{axis}_inertia_kg_m2')}: must be <= "
                                    f"'attitude.{axis}_inertia_kg_m2' = {wet!r} (the wet value), got {dry!r}")
        try:
            model = EngineModel(engine["thrust_N"], engine["isp_s"], *(tuple(engine[k] or ()) for k in
                                ("profile_time_s", "profile_thrust_factor", "profile_isp_factor")))
        except ValueError as exc:
            raise ScenarioError(f"{where('engine.profile_time_s')}: {exc}") from None
        mass, left = craft["wet_mass_kg"], craft["propellant_kg"]
        for n, item in enumerate(items):
            here = f"{path}[{n}]"
            if item["apogee"] is None and item["ignition_epoch"] is None:
                raise ScenarioError(f"{where(here)}: give '{here}.apogee' or '{here}.ignition_epoch'")
            if n:
                before = items[n - 1]
                for key in ("apogee", "ignition_epoch"):
                    if item[key] is not None and before[key] is not None and not item[key] > before[key]:
                        raise ScenarioError(f"{where(f'{here}.{key}')}: must be after '{path}[{n - 1}].{key}' = "
                                            f"{before[key]!s} (burns in time order), got {item[key]!s}")
            if item["target"] in ("orbit", "campaign"):
                continue
            if item["target"] == "fixed":
                duration = item["duration_s"]
                what, key = f"the {duration:.1f}-s burn", "duration_s"
            else:
                duration = model.duration_for_delta_v(item["delta_v_m_s"], mass)
                what, key = f"the {item['delta_v_m_s']:g}-m/s burn (a {duration:.1f}-s burn at {engine['thrust_N']:g} N)", \
                    "delta_v_m_s"
            spent = float(model.propellant(duration))
            if spent > left:
                longest = model.duration_for_propellant(left)
                most = float(model.delta_v(longest, mass))
                raise ScenarioError(f"{where(f'{here}.{key}')}: {what} needs {spent:.1f} kg of propellant; "
                                    f"{left:.1f} kg are left of 'spacecraft.propellant_kg' after the burns before it, "
                                    f"enough for {longest:.1f} s or {most:.1f} m/s from {mass:.1f} kg")
            mass, left = mass - spent, left - spent


@dataclass(frozen=True, slots=True)
class DeterminationSequence:
    """Rule of ``[[determination]]``: each serves a ``[[manoeuvre]]`` after the first, at most one each, in order.

    A determination's ``apogee`` is that of the manoeuvre planned from it; its arc lies after the
    previous manoeuvre (``start_h`` >= 0 after that manoeuvre's apogee).  That the arc ends
    before the manoeuvre and after the last perigee before it needs the orbit
    (``firing/closed_loop.check_chain``, run by ``scenario check``, and ``campaign_chain``, run by ``plan``).
    """

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return ("`apogee` is that of a [[manoeuvre]] after the first (the manoeuvre planned from the determined "
                "axis), increasing from one table to the next")

    def check(self, items: list, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the first table that breaks the rule."""
        apogees = [m["apogee"] for m in document.get("manoeuvre") or ()]
        for n, item in enumerate(items):
            here = f"{path}[{n}].apogee"
            if item["apogee"] not in apogees[1:]:
                raise ScenarioError(f"{where(here)}: must be the apogee of a [[manoeuvre]] after the first (the "
                                    f"manoeuvre planned from the determined axis; manoeuvre apogees {apogees}), got "
                                    f"{item['apogee']!r}")
            if n and not item["apogee"] > items[n - 1]["apogee"]:
                raise ScenarioError(f"{where(here)}: must be > '{path}[{n - 1}].apogee' = {items[n - 1]['apogee']!r} "
                                    f"(one determination a manoeuvre, in order), got {item['apogee']!r}")


@dataclass(frozen=True, slots=True)
class CampaignSplit:
    """Rule of ``[campaign]`` and ``[[apogee_burn]]``: the burns with ``target = "campaign"`` and the table go together.

    The campaign burns are the last ones of the sequence (the final orbit is what the last burn
    leaves); ``delta_v_fractions`` and ``inclination_fractions`` have one entry a campaign burn
    and sum to 1 (within :data:`FRACTION_SUM_TOL`).
    """

    @property
    def text(self) -> str:
        """The rule in words (for the docs)."""
        return ("[campaign] given exactly when some [[apogee_burn]] has `target = \"campaign\"`; those burns last; "
                "one fraction a campaign burn, summing to 1")

    def check(self, items, path: str, where, document: dict) -> None:
        """Raise ScenarioError at the table or key that breaks the rule (run from either table)."""
        burns = document.get("apogee_burn") or []
        table = document.get("campaign")
        own = [n for n, b in enumerate(burns) if b["target"] == "campaign"]
        if own and table is None:
            raise ScenarioError(f"{where(f'apogee_burn[{own[0]}].target')}: target = 'campaign' needs a [campaign] "
                                "table (the final orbit)")
        if table is None:
            return
        if not own:
            raise ScenarioError(f"{where('campaign')}: [campaign] gives the final orbit of the [[apogee_burn]] tables "
                                "with target = 'campaign'; there are none")
        if own != list(range(len(burns) - len(own), len(burns))):
            late = next(n for n in range(own[0], len(burns)) if n not in own)
            raise ScenarioError(f"{where(f'apogee_burn[{late}].target')}: the burns with target = 'campaign' must be "
                                f"the last ones (their final orbit is the campaign's), got {burns[late]['target']!r}")
        for key in ("delta_v_fractions", "inclination_fractions"):
            values = table.get(key)
            if values is None:
                continue
            if len(values) != len(own):
                raise ScenarioError(f"{where(f'campaign.{key}')}: must have one entry a burn with target = "
                                    f"'campaign' ({len(own)}), got {len(values)}")
            if abs(sum(values) - 1.0) > FRACTION_SUM_TOL:
                raise ScenarioError(f"{where(f'campaign.{key}')}: must sum to 1, got {sum(values)!r}")


FRACTION_SUM_TOL = 1e-6
"""Largest departure from 1 of the sum of the ``[campaign]`` fractions."""


@dataclass(frozen=True, slots=True)
class Section:
    """A TOML table: common keys, per-variant keys selected by the ``selector`` key, rules, sub-tables.

    Parameters
    ----------
    name, doc : str
    keys : tuple of Key
        Keys of every variant (the selector, if any, first).
    optional : bool
        The table may be omitted (it is then absent from the result unless all its keys have
        defaults).
    selector : str
        Name of the key whose value picks ``variants[value]``.
    variants : dict of str to tuple of Key
    one_of : tuple of tuple of str
        Groups of keys of which exactly one group is given complete (only the groups whose keys
        belong to the selected variant count).
    rules : tuple of Ordered, Exclusive or Together
    subsections : tuple of Section
        Sub-tables with fixed names, ``[name.sub]``; each is optional.
    entries : tuple of Key
        Names the user may give to sub-tables of shape ``entry``, with their domains.
    entry : Section or None
    array : bool
        ``[[name]]``: an array of tables, each validated against this section.
    array_rules : tuple of Increasing, AllButLast, Below, Unique, WithinRun, BurnSequence, CampaignSplit,
        DeterminationSequence or Requires
        Rules across the tables of an array, or of a table against other tables (checked once
        every table is validated).
    """

    name: str
    doc: str
    keys: tuple[Key, ...]
    optional: bool = False
    selector: str = ""
    variants: dict[str, tuple[Key, ...]] = field(default_factory=dict)
    one_of: tuple[tuple[str, ...], ...] = ()
    rules: tuple = ()
    subsections: tuple[Section, ...] = ()
    entries: tuple[Key, ...] = ()
    entry: Section | None = None
    array: bool = False
    array_rules: tuple = ()

    def keys_for(self, variant: str | None) -> tuple[Key, ...]:
        """Common keys followed by those of ``variant`` (if the section has variants)."""
        return self.keys + self.variants.get(variant, ())


def _f(name, doc, default=REQUIRED, unit="", low=-math.inf, high=math.inf, lo_inc=True, hi_inc=True):
    return Key(name, "float", doc, default, unit, low, high, lo_inc, hi_inc)


_POS = dict(low=0.0, lo_inc=False)

_VARIABILITY_KEYS = (
    _f("sigma_ln", "Standard deviation of ln(factor).", REQUIRED, "-", 0.0, 3.0),
    _f("correlation", "Lag-1 correlation of ln(factor) between successive passes (AR(1)).", 0.0, "-",
       -1.0, 1.0, lo_inc=False, hi_inc=False),
    Key("normalisation", "str", "Whether the factor has unit median or unit mean.", "median",
        choices=("mean", "median")),
)
SECTIONS: tuple[Section, ...] = (
    Section(
        "scenario",
        "What the scenario is.",
        (
            Key("name", "str", "Short name (shown by `gtoattitude scenarios`)."),
            Key("description", "str", "One-line description."),
            Key("object_name", "str", "Satellite name of the CCSDS messages' OBJECT_NAME (default: `name`).", None),
            Key("object_id", "str", "International designator (COSPAR, YYYY-NNNP, e.g. \"1981-122A\") of the CCSDS "
                "messages' OBJECT_ID (default: UNKNOWN).", None),
        ),
    ),
    Section(
        "orbit",
        "Initial orbit, one of three inputs (`input`): Keplerian elements -- either `a_km` and `e`, or "
        "`perigee_altitude_km` and `apogee_altitude_km` (altitudes above the equatorial radius R_EARTH) --; "
        "an EME2000 state vector (`position_km`, `velocity_km_s`); or a CCSDS OPM file (`opm_file`, KVN or "
        "XML, EME2000, UTC). A state vector is osculating; it is converted to osculating and then to J2 mean "
        "elements (scenarios/orbit_state.py).",
        (Key("input", "str", "How the orbit is given.", "elements", choices=("elements", "state", "opm")),),
        selector="input",
        variants={
            "elements": (
                Key("element_type", "str", "Whether the elements are osculating or J2 mean elements; "
                    "osculating ones are converted to mean elements, which the propagator carries.",
                    choices=("osculating", "mean")),
                Key("epoch", "datetime", "Epoch of the elements, UTC (TOML date-time, or ISO string)."),
                _f("a_km", "Semi-major axis a.", None, "km", 6478.137, 1.0e6),
                _f("e", "Eccentricity e.", None, "-", 0.0, 0.99, hi_inc=False),
                _f("perigee_altitude_km", "Perigee altitude r_p - R_EARTH (instead of a, e).", None, "km", 80.0,
                   1.0e6),
                _f("apogee_altitude_km", "Apogee altitude r_a - R_EARTH (instead of a, e).", None, "km", 80.0, 1.0e6),
                _f("i_deg", "Inclination i.", REQUIRED, "deg", 0.0, 180.0),
                _f("raan_deg", "Right ascension of the ascending node Omega.", REQUIRED, "deg", 0.0, 360.0),
                _f("argp_deg", "Argument of perigee omega.", REQUIRED, "deg", 0.0, 360.0),
                _f("mean_anomaly_deg", "Mean anomaly M at the epoch (180 = start at apogee).", 180.0, "deg", 0.0,
                   360.0),
            ),
            "state": (
                Key("epoch", "datetime", "Epoch of the state vector, UTC (TOML date-time, or ISO string)."),
                Key("position_km", "floats", "Position [x, y, z] in EME2000.", REQUIRED, "km"),
                Key("velocity_km_s", "floats", "Velocity [vx, vy, vz] in EME2000.", REQUIRED, "km/s"),
            ),
            "opm": (
                Key("opm_file", "str", "CCSDS Orbit Parameter Message (KVN or XML), a path relative to the scenario "
                    "file; its state vector and epoch are used (CENTER_NAME EARTH, REF_FRAME EME2000, "
                    "TIME_SYSTEM UTC)."),
            ),
        },
        one_of=(("a_km", "e"), ("perigee_altitude_km", "apogee_altitude_km")),
        rules=(Ordered("perigee_altitude_km", "apogee_altitude_km", strict=False),
               Sized(("position_km", "velocity_km_s"), 3)),
    ),
    Section(
        "attitude",
        "Initial spin state. H = I_z * spin rate.",
        (
            _f("spin_axis_ra_deg", "Right ascension alpha of the spin axis z (EME2000).", REQUIRED, "deg", 0.0, 360.0),
            _f("spin_axis_dec_deg", "Declination delta of the spin axis z (EME2000).", REQUIRED, "deg", -90.0, 90.0),
            _f("spin_rate_rpm", "Spin rate.", REQUIRED, "rpm", **_POS, high=1000.0),
            _f("axial_inertia_kg_m2", "Axial moment of inertia I_z.", REQUIRED, "kg m^2", **_POS),
            _f("transverse_inertia_kg_m2", "Transverse moment of inertia I_t = (I_x + I_y) / 2, >= I_z / 2 "
               "(triangle inequality); needed by the gravity-gradient torque.", None, "kg m^2", **_POS),
            _f("nutation_time_constant_s", "Growth time constant of the nutation angle from energy dissipation "
               "(a minor-axis spinner, I_z < I_t, goes to a flat spin); shown in the flat-spin warning.", None, "s",
               **_POS),
            _f("mass_kg", "Satellite mass; gives the Delta v of the reorientation pulses, applied to the orbit by "
               "`propagate` and listed in the CCSDS OPM (`propagate --opm`, `plan --ccsds-dir`; default: "
               "[drag] mass_kg; [spacecraft] wet_mass_kg, when given, is the mass the pulses push).", None, "kg", **_POS),
        ),
    ),
    Section(
        "body",
        "Body geometry (Table 1, Figs. 3-4). Lever arms are measured from the centre of mass; the body z axis "
        "is the spin axis. A box or cylinder has the closed forms of Table 1; `panels` (flat panels, one "
        "`[[body.panel]]` table each) and `mesh` (an STL or OBJ file, one panel per triangle) go through the same "
        "spin-averaged FMF torque, with C0..C3 of Eq. (43) fitted to the panels' spin average "
        "(models/panels.py), and the same solar-pressure torque (models/solar_pressure.py). Panels do not shadow "
        "each other: exact for a convex body.",
        (Key("type", "str", "Body shape.", choices=("box", "cylinder", "panels", "mesh")),),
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
            "panels": (
                Key("optics", "floats", "[absorbed, specular, diffuse] fractions of every panel without its own "
                    "`optics` (for solar pressure), summing to 1; omitted: black [1, 0, 0].", None, "-", 0.0, 1.0),
            ),
            "mesh": (
                Key("file", "str", "Triangle mesh, STL or OBJ (read with trimesh), a path relative to the scenario "
                    "file; each triangle is a panel (area, outward normal from the vertex order, centroid). "
                    "Coordinates in the body frame, z the spin axis.", REQUIRED),
                _f("scale_m", "Metres per file unit (0.001 for a file in mm).", 1.0, "m", **_POS),
                Key("centre_of_mass", "floats", "Centre of mass [x, y, z] in the file's coordinates and units.",
                    [0.0, 0.0, 0.0]),
                Key("optics", "floats", "[absorbed, specular, diffuse] fractions of the whole mesh (for solar "
                    "pressure), summing to 1; omitted: black [1, 0, 0].", None, "-", 0.0, 1.0),
            ),
        },
        subsections=(
            Section(
                "panel",
                "One flat panel of a `type = \"panels\"` body (one table per panel, only with that type).",
                (
                    _f("area_m2", "Panel area.", REQUIRED, "m^2", **_POS),
                    Key("normal", "floats", "Outward normal [x, y, z] in the body frame (normalised on input).",
                        REQUIRED, "-"),
                    Key("centroid_m", "floats", "Panel centroid [x, y, z] from the centre of mass, body frame "
                        "(the force acts there).", REQUIRED, "m"),
                    Key("optics", "floats", "[absorbed, specular, diffuse] fractions of this panel; default "
                        "`body.optics`.", None, "-", 0.0, 1.0),
                ),
                array=True,
            ),
        ),
        rules=(OnlyWith("panel", "type", "panels"),),
    ),
    Section(
        "flow",
        "Free-molecular flow (Eqs. 9-15).",
        (
            Key("model", "str", "Surface coefficients: Eqs. (9-10) exact, or the hyperthermal "
                "limit of Eqs. (12-15) used by Table 1.", "hyperthermal", choices=("hyperthermal", "exact")),
            _f("incident_speed_km_s", "Incident speed v_i. Omitted: derived, the osculating speed at the first "
               "perigee pass, relative to the air v - omega_E x r_p when atmosphere.co_rotation (else inertial). "
               "A given value overrides it.", None, "km/s", **_POS, high=20.0),
            _f("most_probable_speed_m_s", "Most probable molecular speed v_m = sqrt(2 k T / m) (Eq. 2). Omitted: "
               "derived at the first perigee point, from NRLMSIS's temperature and mean molecular mass, or for an "
               "exponential or table atmosphere sqrt(2 g H_p) (the isothermal air of its scale height). A given "
               "value overrides it.", None, "m/s", **_POS, high=5000.0),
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
            Key("co_rotation", "bool", "The atmosphere rotates with the Earth (about the EME2000 z axis): the kick and "
                "the drag decay take the velocity relative to the air, v - omega_E x r (~9 % less rho v^2 at a GTO "
                "perigee). false: a non-rotating atmosphere, as the paper.", True),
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
                Key("member_indices", "str", "Monte Carlo: 'table' interpolates NRLMSIS, for dispersed f107, f107a "
                    "or ap on a fixed grid of the three indices when the members share their perigees (no orbit or "
                    "epoch dispersion and no drag decay), error <= 0.2 % in rho_p and H_p (models/index_grid.py), and "
                    "on tables about the nominal orbit's perigees when their orbits are dispersed, indices dispersed "
                    "or not (perigees up to 300 km, error <= 0.5 %; models/perigee_table.py); 'direct' calls NRLMSIS "
                    "for every member.", "table", choices=("table", "direct")),
            ),
        },
        rules=(Sized(("densities_kg_m3",), like="altitudes_km", at_least=2), Monotonic("altitudes_km"),
               Monotonic("densities_kg_m3", -1), Exclusive(("space_weather", "space_weather_csv"), blank=True)),
    ),
    Section(
        "variability",
        "Pass-to-pass density variability: log-normal factor with AR(1) correlation between "
        "passes (models/variability.py). Omit the section for none.",
        _VARIABILITY_KEYS,
        optional=True,
    ),
    Section(
        "drag",
        "Orbit decay by drag at each pass (propagator/orbit/drag_decay.py). Omit the section for none.",
        (
            _f("mass_kg", "Satellite mass m.", REQUIRED, "kg", **_POS),
            _f("drag_area_m2", "Drag area times drag coefficient, C_D A.", REQUIRED, "m^2", **_POS),
            Key("method", "str", "Per-pass decay formula.", "king-hele", choices=("king-hele", "quadrature")),
        ),
        optional=True,
    ),
    Section(
        "torques",
        "Environmental torques between perigee passes (propagator/torques/between_passes.py, docs/design/torques.md). Each switch "
        "left empty is on when the scenario gives what the torque needs; true demands those inputs.",
        (
            Key("gravity_gradient", "bool", "Gravity-gradient torque (needs attitude.transverse_inertia_kg_m2).", None),
            Key("solar_pressure", "bool", "Solar radiation pressure (needs at least one *_optics list).", None),
            Key("side_optics", "floats", "[absorbed, specular, diffuse] fractions of the side faces (box) or shell "
                "(cylinder), summing to 1; faces not given are black [1, 0, 0].", None, "-", 0.0, 1.0),
            Key("top_optics", "floats", "[absorbed, specular, diffuse] fractions of the top face or disc.", None, "-",
                0.0, 1.0),
            Key("bottom_optics", "floats", "[absorbed, specular, diffuse] fractions of the bottom face or disc.", None,
                "-", 0.0, 1.0),
            Key("shadow", "str", "Earth shadow model for solar pressure.", "conical", choices=("conical", "cylindrical")),
            _f("residual_dipole_A_m2", "Residual magnetic dipole along the spin axis (signed); 0 = none.", 0.0,
               "A m^2", -1.0e4, 1.0e4),
            _f("eddy_coefficient", "Eddy-current coefficient k_e of T = k_e (omega x B) x B; 0 = none.", 0.0,
               "N m s/T^2", 0.0, 1.0e9),
            Key("field_model", "str", "Geomagnetic field: IGRF-14 (ppigrf) or its centred dipole.", "igrf",
                choices=("igrf", "dipole")),
        ),
        optional=True,
        array_rules=(Requires("gravity_gradient", "attitude.transverse_inertia_kg_m2", "the gravity-gradient "
                              "torque"),),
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
            Key("luni_solar", "bool", "Apply the Sun and Moon perturbations of the mean elements between passes "
                "(propagator/orbit/luni_solar.py; needs j2 = true and epochs in 1950-2050).", True),
            Key("member_orbits", "str", "Monte Carlo with a dispersed injection orbit and no drag decay: "
                "'map' flies each member as the nominal orbit plus a map per pass, linear plus the square of "
                "each deviation (propagator/loop/orbit_map.py: perigee altitudes within 13 m of 'exact', median "
                "1 m, over 300 passes at 2 km / 30 km perigee / apogee dispersions; members beyond its limits "
                "exact), 'exact' steps every member's orbit.", "map", choices=("map", "exact")),
            Key("record", "strs", "Per-pass fields `propagate` writes (names of RECORD_FIELDS in "
                "propagator/loop/records.py; \"default\", \"all\"; epoch and status always); `--record` overrides; "
                "empty = every field for one satellite, the fields of `summary` and `plot` for an ensemble.", None),
        ),
        optional=True,
        rules=(Requires("luni_solar", "j2", "the Sun and Moon perturb the J2 mean elements; set luni_solar = "
                        "false for a two-body run"),),
    ),
    Section(
        "earth_sensors",
        "Pencil-beam infrared Earth horizon sensors (models/earth_sensor.py), named es1, es2, ... in the "
        "order of `mounting_angles_deg`; every list has one entry per sensor. They report the chord width "
        "and the Sun-to-Earth-mid dihedral angle at the Sun sensor's sample times. Omit the section for none.",
        (
            Key("mounting_angles_deg", "floats", "Nominal angle gamma between each line of sight and the spin axis.",
                REQUIRED, "deg", 0.0, 180.0, False, False),
            _f("noise_sigma_deg", "1-sigma timing noise of one horizon crossing, in spin phase.", 0.05, "deg", **_POS,
               high=10.0),
            Key("mounting_biases_deg", "floats", "True mounting-angle error of each sensor (simulation).", None,
                "deg", -5.0, 5.0),
            Key("azimuth_biases_deg", "floats", "True dihedral-angle bias of each sensor (simulation).", None,
                "deg", -5.0, 5.0),
            _f("trigger_bias_deg", "True horizon-trigger bias (chord 2x shorter), all sensors (simulation).", 0.0,
               "deg", -5.0, 5.0),
            _f("quantization_deg", "Phase step of the crossing times.", 0.0, "deg", 0.0, 10.0),
            _f("min_chord_deg", "Shorter chords (grazing scans) are not reported.", 2.0, "deg", 0.0, 180.0),
            _f("fov_half_width_deg", "Sun or Moon this close to the scan cone blanks the data.", 1.0, "deg", 0.0, 30.0),
            _f("horizon_height_km", "Height of the CO2-layer horizon over the WGS 84 ellipsoid.", 40.0, "km", 0.0,
               200.0),
            Key("dihedral", "bool", "Whether the sensors report the dihedral angle (else chord widths only).", True),
            Key("estimate_mounting_bias", "bool", "Estimate each sensor's mounting-angle bias.", True),
            _f("sigma_mounting_bias0_deg", "Prior 1-sigma of a mounting-angle bias (also draws the truth per "
               "Monte Carlo run when `mounting_biases_deg` is omitted).", 0.1, "deg", **_POS, high=5.0),
        ),
        optional=True,
        rules=(Sized(("mounting_biases_deg", "azimuth_biases_deg"), like="mounting_angles_deg"),),
    ),
    Section(
        "station",
        "A ground station of `gtoattitude timeline` (models/stations.py, scenarios/stations.py): its AOS/LOS and maximum "
        "elevation are listed. Any number; without one, the timeline uses the built-in ESTRACK examples (Kourou, "
        "New Norcia, Malargue, Villafranca; height 0, 5 deg mask).",
        (
            Key("name", "str", "Station name (the timeline's `station` column)."),
            _f("latitude_deg", "WGS 84 geodetic latitude (north positive).", REQUIRED, "deg", -90.0, 90.0),
            _f("longitude_deg", "East longitude (west negative).", REQUIRED, "deg", -180.0, 360.0),
            _f("height_m", "Height above the WGS 84 ellipsoid.", 0.0, "m", -500.0, 10000.0),
            _f("elevation_mask_deg", "Lowest elevation at which the station sees the satellite.", 5.0, "deg",
               -5.0, 90.0, hi_inc=False),
        ),
        optional=True,
        array=True,
        array_rules=(Unique("name"),),
    ),
)


FILTER_SECTIONS: tuple[Section, ...] = (
    Section(
        "sensor",
        "The Sun sensor (`gtoattitude filter`; models/sun_sensor.py): aspect angle between the spin axis "
        "and the Sun, sampled in ground-contact windows repeated every revolution.",
        (
            _f("noise_sigma_deg", "1-sigma Gaussian measurement noise.", 0.05, "deg", 0.0, 90.0),
            _f("sample_interval_s", "Time between samples in a contact window.", 60.0, "s", 1e-3, 86400.0),
            _f("bias_deg", "Constant sensor bias b.", 0.0, "deg", -90.0, 90.0),
            _f("quantization_deg", "Output step q (0: none).", 0.0, "deg", 0.0, 90.0),
            _f("outlier_probability", "Probability that a sample is an outlier.", 0.0, "-", 0.0, 1.0),
            _f("outlier_sigma_deg", "1-sigma extra error of an outlier.", 1.0, "deg", 0.0, 180.0),
            _f("aspect_min_deg", "Smallest aspect angle the sensor sees.", 5.0, "deg", 0.0, 180.0),
            _f("aspect_max_deg", "Largest aspect angle the sensor sees.", 175.0, "deg", 0.0, 180.0),
            Key("contact_windows_h", "windows", "Ground-contact windows [start, end] after each perigee.",
                [[1.0, 9.0]], "h", 0.0, 1000.0),
        ),
        optional=True,
        rules=(Ordered("aspect_min_deg", "aspect_max_deg"),),
    ),
    Section(
        "filter",
        "The EKF/UKF (estimation/config.py): state, initial uncertainty and process noise.",
        (
            Key("method", "str", "Filter(s) to run.", "ekf", choices=("ekf", "ukf", "both")),
            _f("measurement_sigma_deg", "Noise assumed by the filter (default: the sensor's).", None, "deg",
               **_POS, high=90.0),
            Key("estimate_scale_factor", "bool", "Estimate the FMF scale factor k.", True),
            Key("estimate_bias", "bool", "Estimate the sensor bias b.", False),
            _f("sigma_axis0_deg", "Initial 1-sigma of each axis component.", 0.5, "deg", 0.0, 90.0),
            _f("sigma_scale_factor0", "Initial 1-sigma of k.", 0.3, "-", 0.0, 10.0),
            _f("sigma_bias0_deg", "Initial 1-sigma of b.", 0.2, "deg", 0.0, 90.0),
            _f("sigma_ln", "Density variability assumed (default: [variability]).", None, "-", 0.0, 3.0),
            _f("axis_random_walk_deg_per_sqrt_h", "Axis random walk.", 0.0, "deg/sqrt(h)", 0.0, 10.0),
            _f("scale_factor_random_walk", "1-sigma change of k per pass.", 0.0, "-", 0.0, 10.0),
            _f("gate_probability", "Chi^2 gate probability of a measurement.", 0.9999, "-", 0.0, 1.0,
               lo_inc=False, hi_inc=False),
            Key("divergence_count", "int", "Consecutive gated measurements that mean divergence.", 50, "-",
                1, 10**9),
            Key("smoother", "bool", "Run the RTS smoother.", True),
            Key("torques", "str", "Environmental torques between passes ([torques]): move the estimate by them, "
                "or an axis random walk sized from them, or neither (estimation/torque_drift.py).", "model",
                choices=("model", "noise", "ignore")),
        ),
        optional=True,
    ),
    Section(
        "truth",
        "The simulated truth of `gtoattitude filter`.",
        (_f("scale_factor", "True kick / the filter's modelled kick (default: drawn from the filter's prior).",
            None, "-", 0.0, 100.0),),
        optional=True,
    ),
    Section(
        "tuning",
        "The grid of `gtoattitude filter --tuning` (estimation/tuning.py).",
        (
            Key("runs", "int", "Monte Carlo runs per grid point.", 20, "-", 1, 100_000),
            Key("measurement_sigma_factors", "floats", "Filter sigma / sensor sigma values of the grid.",
                [0.5, 1.0, 2.0], "-", 0.0, 1000.0),
            Key("sigma_ln_factors", "floats", "Filter sigma_ln / scenario sigma_ln values of the grid.",
                [0.0, 1.0, 2.0], "-", 0.0, 1000.0),
        ),
        optional=True,
    ),
)

_INF = math.inf

DISPERSION_INPUTS: tuple[Key, ...] = (
    _f("density_multiplier", "Constant factor on the perigee density of every pass.", None, "-", **_POS),
    _f("f107", "Daily F10.7 solar flux (NRLMSIS, constant indices).", None, "sfu", *MSIS_F107_RANGE),
    _f("f107a", "81-day mean F10.7 solar flux (NRLMSIS, constant indices).", None, "sfu", *MSIS_F107_RANGE),
    _f("ap", "Daily geomagnetic Ap index (NRLMSIS, constant indices).", None, "-", *MSIS_AP_RANGE),
    _f("sigma_d", "Diffuse reflection fraction sigma_d (Eq. 8).", None, "-", 0.0, 1.0),
    _f("speed_ratio", "Molecular speed ratio S = v_i / v_m (Eq. 2).", None, "-", **_POS),
    _f("temperature_ratio", "Wall-to-ambient temperature ratio T_w / T_m (Eq. 10e).", None, "-", **_POS),
    _f("cm_offset_z_m", "Shift of the centre of mass along the spin axis (changes R_z).", None, "m"),
    _f("area_factor_top", "Factor on the top/bottom face areas (A_0).", None, "-", **_POS),
    _f("area_factor_side", "Factor on the side face areas (A_1, A_2, shell).", None, "-", **_POS),
    _f("angular_momentum_Nms", "Spin angular momentum H = I_z omega.", None, "N m s", **_POS),
    _f("perigee_altitude_km", "Perigee altitude above the equatorial radius (J2 mean elements).", None, "km", **_POS),
    _f("apogee_altitude_km", "Apogee altitude above the equatorial radius (J2 mean elements).", None, "km", **_POS),
    _f("inclination_deg", "Orbit inclination (J2 mean elements).", None, "deg", 0.0, 180.0),
    _f("arg_perigee_deg", "Argument of perigee (J2 mean elements).", None, "deg"),
    _f("raan_deg", "Right ascension of the ascending node (J2 mean elements).", None, "deg"),
    _f("epoch_offset_s", "Shift of the injection epoch.", None, "s"),
    *(_f(f"torque_scale_{name}", f"Factor on the {text} torque's impulse ([torques]; negative reverses it).", None,
         "-") for name, text in (("gravity_gradient", "gravity-gradient"), ("solar_pressure", "solar-pressure"),
                                 ("residual_dipole", "residual-dipole"), ("eddy_current", "eddy-current"))),
)
"""Every scalar input a ``[dispersions.<input>]`` table may name, with its physical domain
(the unit is the one in the name).  Which of them a scenario supports is decided by its
models (``montecarlo/propagation.py``, ``nominal_inputs``)."""

DISTRIBUTION_KINDS = ("normal", "truncated_normal", "uniform", "lognormal")


def _centre(name: str, doc: str, **bounds) -> Key:
    return Key(name, "float", doc, None, from_entry="bounds", **bounds)


def _dispersion_entry() -> Section:
    sigma = Key("sigma", "float", "Standard deviation (before truncation).", REQUIRED, low=0.0, from_entry="unit")
    low = Key("low", "float", "Lower bound.", REQUIRED, from_entry="bounds")
    high = Key("high", "float", "Upper bound.", REQUIRED, from_entry="bounds")
    mean = _centre("mean", "Mean (default: the scenario's nominal value).")
    return Section(
        "<input>",
        "A dispersed scalar input, in the unit of its name. Allowed names and their domains:",
        (Key("distribution", "str", "Distribution of the input.", choices=DISTRIBUTION_KINDS),),
        selector="distribution",
        variants={
            "normal": (mean, sigma),
            "truncated_normal": (mean, sigma, low, high),
            "uniform": (low, high),
            "lognormal": (_centre("median", "Median (default: the scenario's nominal value).", low=0.0,
                                  low_inclusive=False),
                          _f("sigma_ln", "Standard deviation of ln(x).", REQUIRED, "-", 0.0)),
        },
        rules=(Ordered("low", "high"), Ordered("low", "mean", strict=False), Ordered("mean", "high", strict=False)),
    )


MONTECARLO_SECTIONS: tuple[Section, ...] = (
    Section(
        "dispersions",
        "Random inputs of `gtoattitude montecarlo` and `plan` (montecarlo/dispersions.py; docs/montecarlo.md): "
        "one sub-table per dispersed input. An input not named is held at its nominal value.",
        (),
        optional=True,
        subsections=(
            Section(
                "initial_attitude",
                "2-D angular error of the initial spin axis about its nominal direction, in the tangent plane.",
                (Key("distribution", "str", "Circular Gaussian, uniform over a disc, or a Gaussian of full "
                     "covariance (an attitude-determination result).", "normal",
                     choices=("normal", "uniform", "covariance")),),
                selector="distribution",
                variants={
                    "normal": (_f("sigma_deg", "1-sigma error per tangent-plane axis.", REQUIRED, "deg", 0.0, 90.0),),
                    "uniform": (_f("max_deg", "Radius of the disc.", REQUIRED, "deg", **_POS, high=90.0),),
                    "covariance": (Key("covariance_deg2", "matrix2", "Covariance [[P_EE, P_EN], [P_NE, P_NN]] in the "
                                       "East/North basis at the nominal axis; symmetric, positive semi-definite.",
                                       REQUIRED, "deg^2"),),
                },
            ),
            Section(
                "density_variability",
                "Pass-to-pass log-normal density variability drawn at every perigee (models/variability.py); "
                "replaces the scenario's [variability].",
                _VARIABILITY_KEYS,
            ),
        ),
        entries=DISPERSION_INPUTS,
        entry=_dispersion_entry(),
    ),
    Section(
        "firing",
        "The apogee-motor firing of `gtoattitude plan` (firing/planning.py); the command-line options "
        "override each key.",
        (
            Key("apogee", "int", "Fire at the apogee after this many perigee passes.", None, "-", 1, 1_000_000),
            Key("epoch", "datetime", "Fire at the apogee after the last nominal perigee before this epoch (UTC).",
                None),
            _f("target_ra_deg", "Target right ascension of the spin axis (EME2000).", None, "deg", 0.0, 360.0),
            _f("target_dec_deg", "Target declination of the spin axis (EME2000).", None, "deg", -90.0, 90.0),
            _f("target_inclination_deg", "Target orbit of the apogee-motor burn: circular at the apogee radius with "
               "this inclination (the target axis is then the ideal thrust direction unless RA/Dec are given; "
               "firing/amf_targeting.py).", None, "deg", 0.0, 180.0),
            _f("target_raan_deg", "Node of the target orbit (default: the plane needing the smaller burn).", None,
               "deg", -360.0, 360.0),
            _f("sun_aspect_min_deg", "Lowest allowed Sun aspect of the axis at ignition.", None, "deg", 0.0, 180.0),
            _f("sun_aspect_max_deg", "Highest allowed Sun aspect of the axis at ignition.", None, "deg", 0.0, 180.0),
        ),
        optional=True,
        rules=(Exclusive(("apogee", "epoch")), Together(("target_ra_deg", "target_dec_deg")),
               Ordered("sun_aspect_min_deg", "sun_aspect_max_deg")),
    ),
    Section(
        "manoeuvre",
        "A reorientation of the spin axis by axial-thruster pulses at an apogee before the firing "
        "(firing/manoeuvre.py, docs/design/firing-chain.md); used by `plan`, `manoeuvre`, `montecarlo` and `propagate` (nominal pulses). "
        "Any number, in apogee order: each turns the axis from where the drift since the previous event brought "
        "it to its target; the last one's target is the pre-bias for the `[firing]` target. With a mass (`[spacecraft] wet_mass_kg`, `[attitude]` or `[drag] mass_kg`) `propagate` applies "
        "the pulses' summed Delta v to the orbit at the mean pulse centre (the `plan` and `montecarlo` stages do "
        "not); `scenario check` counts their propellant against `[spacecraft] propellant_kg` "
        "(firing/propellant.py).",
        (
            Key("apogee", "int", "Apogee of the manoeuvre: after this many perigee passes.", REQUIRED, "-", 1,
                1_000_000),
            _f("target_ra_deg", "Right ascension of this manoeuvre's target axis (EME2000).", None, "deg", 0.0,
               360.0),
            _f("target_dec_deg", "Declination of this manoeuvre's target axis (EME2000).", None, "deg", -90.0, 90.0),
            _f("thrust_N", "Axial thrust of the pulsed thruster.", REQUIRED, "N", **_POS),
            _f("lever_arm_m", "Distance of the thrust line from the spin axis.", REQUIRED, "m", **_POS),
            _f("isp_s", "Specific impulse.", REQUIRED, "s", **_POS),
            Key("path", "str", "Rhumb line (constant firing phase from the Sun pulse) or great circle.", "rhumb",
                choices=("rhumb", "great-circle")),
            Key("thrust_direction", "str", "Body axis the thrusters push the satellite along (they fire parallel to "
                "the spin axis at lever_arm_m from it): +z (the side the apogee motor pushes) or -z; the sign of the "
                "pulses' Delta v on the orbit.", "+z", choices=("+z", "-z")),
            _f("max_pulse_deg", "Longest pulse, as a spin angle.", 60.0, "deg", 0.0, 180.0, lo_inc=False),
            _f("thrust_bias_sigma", "1-sigma relative thrust error common to all pulses.", 0.0, "-", 0.0),
            _f("thrust_sigma", "1-sigma relative thrust error of each pulse.", 0.0, "-", 0.0),
            _f("phase_sigma_deg", "1-sigma firing-phase error of each pulse.", 0.0, "deg", 0.0),
            _f("width_sigma", "1-sigma relative pulse-width error of each pulse.", 0.0, "-", 0.0),
            _f("sun_aspect_min_deg", "Lowest allowed Sun aspect along the path.", 0.0, "deg", 0.0, 180.0),
            _f("sun_aspect_max_deg", "Highest allowed Sun aspect along the path.", 180.0, "deg", 0.0, 180.0),
            _f("earth_sensor_mount_deg", "Angle of the Earth sensor's line of sight from the spin axis "
               "(none: no Earth-sensor check).", None, "deg", 0.0, 180.0, lo_inc=False, hi_inc=False),
        ),
        optional=True,
        array=True,
        rules=(Ordered("sun_aspect_min_deg", "sun_aspect_max_deg"), Together(("target_ra_deg", "target_dec_deg"))),
        array_rules=(Increasing("apogee"), Below("apogee", "firing.apogee"), WithinRun("apogee"),
                     AllButLast(("target_ra_deg", "target_dec_deg"),
                                "the last manoeuvre's target is the pre-bias for the [firing] target")),
    ),
    Section(
        "determination",
        "An attitude determination from an arc of data between two manoeuvres (firing/closed_loop.py, "
        "docs/design/firing-chain.md): the manoeuvre at `apogee` is planned from the determined axis, so it "
        "corrects the earlier manoeuvres' execution errors (the closed loop). The determination error is a 2-D "
        "Gaussian: the given `sigma_deg` per axis, or the inverse of the information matrix of the arc's "
        "measurements (the scenario's Sun sensor [sensor] and Earth sensors [earth_sensors], noise-free "
        "geometry on the nominal orbit and axis). `plan` draws each member's estimate from it.",
        (
            Key("apogee", "int", "Apogee of the [[manoeuvre]] planned from this determination.", REQUIRED, "-", 1,
                1_000_000),
            _f("start_h", "Start of the data arc, hours after the previous manoeuvre's apogee.", REQUIRED, "h",
               0.0, 1.0e4),
            _f("end_h", "End of the data arc, hours after the previous manoeuvre's apogee (before this "
               "manoeuvre's apogee and after the last perigee before it).", REQUIRED, "h", 0.0, 1.0e4),
            _f("sigma_deg", "Given 1-sigma determination error per axis (none: from the arc's information "
               "matrix).", None, "deg", 0.0, 10.0, lo_inc=False),
            Key("sensors", "strs", "Sensors whose data the arc uses: 'sun', 'earth' (default: those the scenario "
                "has).", None),
        ),
        optional=True,
        array=True,
        rules=(Ordered("start_h", "end_h"),),
        array_rules=(DeterminationSequence(),),
    ),
    Section(
        "burn",
        "The apogee motor's burn-phase pointing errors, terms of the pointing budget at ignition "
        "(firing/burn_budget.py, firing/spinning_burn.py).",
        (
            _f("thrust_N", "Apogee-motor thrust.", REQUIRED, "N", **_POS),
            _f("duration_s", "Burn duration.", REQUIRED, "s", **_POS),
            _f("nozzle_arm_m", "Distance from the centre of mass to the nozzle throat along -z.", REQUIRED, "m",
               **_POS),
            _f("transverse_inertia_kg_m2", "Transverse moment of inertia.", REQUIRED, "kg m^2", **_POS),
            _f("misalignment_sigma_deg", "1-sigma thrust misalignment per transverse axis.", 0.0, "deg", 0.0),
            _f("com_offset_sigma_mm", "1-sigma lateral centre-of-mass offset per axis.", 0.0, "mm", 0.0),
            _f("nutation_sigma_deg", "1-sigma residual nutation at ignition per axis.", 0.0, "deg", 0.0),
        ),
        optional=True,
    ),
    Section(
        "engine",
        "The apogee engine of the `[[apogee_burn]]` campaign (models/engine.py, firing/finite_burn.py): thrust "
        "along the spin axis, mass flow F / (Isp g0); constant, or with a start-up profile.",
        (
            _f("thrust_N", "Steady engine thrust F.", REQUIRED, "N", **_POS),
            _f("isp_s", "Steady specific impulse Isp.", REQUIRED, "s", **_POS, high=1.0e4),
            Key("profile_time_s", "floats", "Times from ignition of a start-up profile (0 first, increasing); "
                "thrust and Isp are linear between its points and hold their last values after it.", None, "s", 0.0),
            Key("profile_thrust_factor", "floats", "Thrust / thrust_N at those times.", None, "-", 0.0,
                low_inclusive=False),
            Key("profile_isp_factor", "floats", "Isp / isp_s at those times.", None, "-", 0.0, low_inclusive=False),
            _f("thrust_sigma_percent", "1-sigma thrust error of each burn, in percent of the thrust (the campaign "
               "Monte Carlo of `plan`, firing/campaign_plan.py).", 0.0, "%", 0.0, 20.0),
            _f("isp_sigma_percent", "1-sigma Isp error of each burn, in percent of the Isp.", 0.0, "%", 0.0, 20.0),
            _f("pointing_sigma_deg", "1-sigma thrust-pointing error of each burn per transverse axis (circular "
               "normal about the commanded direction).", 0.0, "deg", 0.0, 10.0),
        ),
        optional=True,
        rules=(Together(("profile_time_s", "profile_thrust_factor", "profile_isp_factor")),),
    ),
    Section(
        "spacecraft",
        "Mass and inertia of the `[[apogee_burn]]` campaign (firing/campaign.py). The inertia moves linearly in the "
        "propellant mass from the dry values to the wet ones of [attitude] (axial_inertia_kg_m2, "
        "transverse_inertia_kg_m2); H is kept through a burn, so the spin rate becomes H / I_z. With "
        "[[manoeuvre]] tables, wet_mass_kg is the mass the reorientation pulses push (their Delta v on the orbit) "
        "and propellant_kg bounds their propellant (`scenario check`, firing/propellant.py).",
        (
            _f("wet_mass_kg", "Mass at the scenario epoch.", REQUIRED, "kg", **_POS),
            _f("propellant_kg", "Propellant on board at the epoch (usable by the engine).", REQUIRED, "kg", **_POS),
            _f("dry_axial_inertia_kg_m2", "Axial moment of inertia with no propellant left.", REQUIRED, "kg m^2",
               **_POS),
            _f("dry_transverse_inertia_kg_m2", "Transverse moment of inertia with no propellant left.", REQUIRED,
               "kg m^2", **_POS),
        ),
        optional=True,
        rules=(Ordered("propellant_kg", "wet_mass_kg"),),
    ),
    Section(
        "apogee_burn",
        "A finite burn of the apogee engine ([engine], [spacecraft]; firing/campaign.py): "
        "constant thrust along the spin axis, the orbit integrated through it, the state, mass and spin carried to "
        "the next arc (docs/campaign.md); flown by `propagate`, solved by `scenario check`. Any number, in time "
        "order. Each is centred on an apogee (`apogee`) or starts at `ignition_epoch`, and has a `target`: an "
        "osculating orbit after the burn (its attitude and duration are solved), a Delta v along a given attitude, "
        "or a fixed duration and attitude. (Not the "
        "`[burn]` table, which holds the pointing-budget terms of the one impulsive `[firing]`.)",
        (
            Key("target", "str", "What the burn must do (\"campaign\": its share of the [campaign] final orbit).",
                REQUIRED, choices=("orbit", "delta_v", "fixed", "campaign")),
            Key("apogee", "int", "Centre the burn on this apogee: the N-th after the epoch (a scenario starting at "
                "perigee counts that perigee as pass 1; one starting at apogee does not count that apogee).", None,
                "-", 1, 1_000_000),
            Key("ignition_epoch", "datetime", "Ignition epoch (UTC) instead of an apogee.", None),
            _f("sun_aspect_min_deg", "Lowest allowed Sun aspect of the axis over the whole burn (the power/thermal "
               "band checked by `plan`, firing/campaign_constraints.py).", 0.0, "deg", 0.0, 180.0),
            _f("sun_aspect_max_deg", "Highest allowed Sun aspect of the axis over the whole burn.", 180.0, "deg", 0.0,
               180.0),
        ),
        optional=True,
        array=True,
        selector="target",
        variants={
            "orbit": (
                _f("target_perigee_altitude_km", "Osculating perigee altitude above R_EARTH after the burn.", REQUIRED,
                   "km", 80.0, 1.0e6),
                _f("target_inclination_deg", "Osculating inclination (EME2000) after the burn.", REQUIRED, "deg", 0.0,
                   180.0),
                _f("target_apogee_altitude_km", "Osculating apogee altitude after the burn (default: free; the thrust "
                   "then has no radial component at the burn's centre).", None, "km", 80.0, 1.0e6),
            ),
            "delta_v": (
                _f("delta_v_m_s", "Delta v g0 Isp ln(m0 / m1) of the burn (its duration follows).", REQUIRED, "m/s",
                   **_POS),
                _f("thrust_ra_deg", "Right ascension of the thrust (spin) axis, EME2000.", REQUIRED, "deg", 0.0, 360.0),
                _f("thrust_dec_deg", "Declination of the thrust (spin) axis, EME2000.", REQUIRED, "deg", -90.0, 90.0),
            ),
            "fixed": (
                _f("duration_s", "Burn duration.", REQUIRED, "s", **_POS),
                _f("thrust_ra_deg", "Right ascension of the thrust (spin) axis, EME2000.", REQUIRED, "deg", 0.0, 360.0),
                _f("thrust_dec_deg", "Declination of the thrust (spin) axis, EME2000.", REQUIRED, "deg", -90.0, 90.0),
            ),
            "campaign": (),
        },
        rules=(Exclusive(("apogee", "ignition_epoch")), Ordered("sun_aspect_min_deg", "sun_aspect_max_deg")),
        array_rules=(BurnSequence(), CampaignSplit()),
    ),
    Section(
        "campaign",
        "The final orbit of the `[[apogee_burn]]` burns with `target = \"campaign\"` (the last burns of the "
        "sequence) and how they share the way there (firing/sequence.py): the Delta v in `delta_v_fractions` "
        "(default equal shares), the inclination removal in `inclination_fractions` (default: the optimal split, "
        "every burn pushing along the one direction of the single burn, which spends the least impulsive Delta v). "
        "Each burn's target orbit follows; each is solved in order on the orbit, mass and axis the burns before "
        "it left (firing/campaign.py).",
        (
            _f("final_perigee_altitude_km", "Osculating perigee altitude above R_EARTH after the last burn.", REQUIRED,
               "km", 80.0, 1.0e6),
            _f("final_inclination_deg", "Osculating inclination (EME2000) after the last burn.", REQUIRED, "deg", 0.0,
               180.0),
            _f("final_apogee_altitude_km", "Osculating apogee altitude after the last burn (default: free; the "
               "burns' thrust then has no radial component at their centres).", None, "km", 80.0, 1.0e6),
            _f("final_drift_deg_per_day", "Mean-longitude drift rate after the last burn (J2 secular rates of the "
               "loop's mean elements, eastward > 0), instead of the apogee.", None, "deg/day", -100.0, 100.0),
            Key("delta_v_fractions", "floats", "Share of the campaign's impulsive Delta v of each campaign burn, in "
                "burn order (they sum to 1).", None, "-", 0.0, 1.0, low_inclusive=False),
            Key("inclination_fractions", "floats", "Share of the inclination removal of each campaign burn, in burn "
                "order (they sum to 1; default: the optimal split).", None, "-", 0.0, 1.0),
        ),
        optional=True,
        rules=(Exclusive(("final_apogee_altitude_km", "final_drift_deg_per_day")),),
        array_rules=(CampaignSplit(),),
    ),
    Section(
        "retargeting",
        "Closed-loop burns in the campaign Monte Carlo of `plan` (firing/retarget.py): after each burn, operations "
        "determine the orbit and re-plan the next \"orbit\" or \"campaign\" burn's attitude, duration and ignition "
        "for its target; each member is re-targeted from its own orbit, determined with these errors.",
        (
            Key("closed_loop", "bool", "Re-target each member's later burns (false: every member flies the nominal "
                "commands; `plan` then reports no open-loop comparison).", True),
            _f("od_position_sigma_m", "1-sigma orbit-determination error of each position axis (osculating EME2000, "
               "at the perigee pass before the burn), independent from burn to burn.", 0.0, "m", 0.0, 1.0e6),
            _f("od_velocity_sigma_m_s", "1-sigma orbit-determination error of each velocity axis.", 0.0, "m/s", 0.0,
               100.0),
        ),
        optional=True,
    ),
    Section(
        "constraints",
        "Spacecraft limits checked by `plan` over every manoeuvre, the burn and every [[apogee_burn]] "
        "(firing/constraints.py, firing/campaign_constraints.py): the power/thermal band of the angle between "
        "the spin axis and the Sun (solar-array illumination of the drum, thermal limits of its top and bottom), "
        "a check of its own beside the Sun-sensor band of each event (sun_aspect_min_deg / sun_aspect_max_deg).",
        (
            _f("power_sun_angle_min_deg", "Lowest allowed angle between the spin axis and the Sun (default 0 when "
               "only the highest is given; neither: no power/thermal check).", None, "deg", 0.0, 180.0),
            _f("power_sun_angle_max_deg", "Highest allowed angle between the spin axis and the Sun (default 180 "
               "when only the lowest is given).", None, "deg", 0.0, 180.0),
        ),
        optional=True,
        rules=(Ordered("power_sun_angle_min_deg", "power_sun_angle_max_deg"),),
    ),
)

TABLES: tuple[Section, ...] = SECTIONS + FILTER_SECTIONS + MONTECARLO_SECTIONS
"""Every table a scenario file may hold, in the order of the docs."""

SECTION_BY_NAME = {s.name: s for s in TABLES}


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
    if kind == "strs":
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise ScenarioError(f"{where}: must be a non-empty list of strings, got {value!r}")
        return list(value)
    if kind == "floats":
        if not isinstance(value, list) or not value:
            raise ScenarioError(f"{where}: must be a non-empty list of numbers, got {value!r}")
        return [_check_number(key, v, f"{where}[{n}]", float) for n, v in enumerate(value)]
    if kind == "windows":
        return _check_windows(key, value, where)
    if kind == "matrix2":
        if not (isinstance(value, list) and len(value) == 2 and all(isinstance(r, list) and len(r) == 2 for r in value)):
            raise ScenarioError(f"{where}: must be a 2 x 2 matrix [[a, b], [c, d]], got {value!r}")
        return [[_check_number(key, v, f"{where}[{i}][{j}]", float) for j, v in enumerate(row)]
                for i, row in enumerate(value)]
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
    if not key.contains(value):
        unit = f" {key.unit}" if key.unit and key.unit != "-" else ""
        raise ScenarioError(f"{where}: must be in {key.range_text()}{unit}, got {value!r}")
    return kind(value)


def _check_windows(key: Key, value, where) -> list[list[float]]:
    """A non-empty list of [start, end] pairs, start <= end, sorted and not overlapping."""
    if not isinstance(value, list) or not value or not all(isinstance(w, list) and len(w) == 2 for w in value):
        raise ScenarioError(f"{where}: must be a non-empty list of [start, end] pairs in {key.unit}, got {value!r}")
    windows = [[_check_number(key, x, where, float) for x in w] for w in value]
    for n, (start, end) in enumerate(windows):
        if end < start or (n and start < windows[n - 1][1]):
            raise ScenarioError(f"{where}: windows must have start <= end, be sorted and not overlap, "
                                f"got {value!r}")
    return windows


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


def _plain(dotted: str) -> str:
    return f"key '{dotted}'"


def validate(document: dict, where=_plain, sections: tuple[Section, ...] = TABLES) -> dict:
    """Check a parsed TOML document against ``sections``; return it with defaults filled in.

    Parameters
    ----------
    document : dict
        Output of ``tomllib.loads``.
    where : callable, optional
        ``where(dotted_key)`` returns the location prefix for messages, e.g.
        ``"marecs-a.toml, line 12, key 'orbit.e'"`` (default: ``"key 'orbit.e'"``).
    sections : tuple of Section, optional
        The tables allowed (default: every table, :data:`TABLES`).

    Raises
    ------
    ScenarioError
        On an unknown table or key, a missing required key, a wrong type, a value out of
        range or a broken rule; the message names the key, its line and what is allowed.
    """
    by_name = {s.name: s for s in sections}
    for name in document:
        if name not in by_name:
            raise ScenarioError(f"{where(name)}: unknown section [{name}]; allowed: " + ", ".join(by_name))
    out: dict = {}
    for section in sections:
        if section.name not in document:
            if not section.optional:
                raise ScenarioError(f"{where(section.name)}: missing required section [{section.name}]")
            if section.array or any(k.default is REQUIRED for k in section.keys_for(None)):
                continue
        out[section.name] = _validate_any(section, document.get(section.name, [] if section.array else {}),
                                          section.name, where)
    for section in sections:
        for rule in section.array_rules if section.name in out else ():
            rule.check(out[section.name], section.name, where, out)
    return out


def _validate_any(section: Section, value, path: str, where):
    if not section.array:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where(path)}: must be a table [{path}], got {value!r}")
        return _validate_table(section, value, path, where)
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ScenarioError(f"{where(path)}: must be an array of tables [[{path}]], got {value!r}")
    return [_validate_table(section, v, f"{path}[{n}]", where) for n, v in enumerate(value)]


def _validate_table(section: Section, table: dict, path: str, where, domain: Key | None = None) -> dict:
    variant = None
    if section.selector:
        selector_key = section.keys[0]
        dotted = f"{path}.{section.selector}"
        if section.selector in table:
            variant = _check_value(selector_key, table[section.selector], where(dotted))
        elif selector_key.default is REQUIRED:
            raise ScenarioError(f"{where(path)}: missing required key '{dotted}' ({selector_key.range_text()})")
        else:
            variant = selector_key.default
    keys = {k.name: (k.within(domain) if k.from_entry else k) for k in section.keys_for(variant)}
    tables = {s.name: s for s in section.subsections}
    entries = {e.name: e for e in section.entries}
    values = {}
    for name, value in table.items():
        dotted = f"{path}.{name}"
        if name in keys:
            values[name] = _check_value(keys[name], value, where(dotted))
        elif name in tables:
            values[name] = _validate_any(tables[name], value, dotted, where)
        elif name in entries:
            if not isinstance(value, dict):
                raise ScenarioError(f"{where(dotted)}: must be a table [{dotted}], got {value!r}")
            values[name] = _validate_table(section.entry, value, dotted, where, entries[name])
        else:
            context = f" for {section.selector} = {variant!r}" if variant else ""
            allowed = list(keys) + list(tables) + list(entries)
            raise ScenarioError(f"{where(dotted)}: unknown key '{dotted}'{context}; allowed: " + ", ".join(allowed))
    _check_one_of(section, values, path, where, keys)
    for key in keys.values():
        if key.name in values:
            continue
        if key.default is REQUIRED:
            unit = f" {key.unit}" if key.unit not in ("", "-") else ""
            context = f" for {section.selector} = {variant!r}" if variant and key not in section.keys else ""
            raise ScenarioError(f"{where(path)}: missing required key '{path}.{key.name}'{context} "
                                f"({key.range_text()}{unit})")
        values[key.name] = key.default
    for rule in section.rules:
        rule.check(values, path, where)
    return values


def _check_one_of(section: Section, values: dict, path: str, where, keys) -> None:
    groups = [g for g in section.one_of if all(k in keys for k in g)]  # those of the selected variant
    for group in groups:
        Together(group).check(values, path, where)
    if groups:
        complete = [g for g in groups if all(k in values for k in g)]
        if len(complete) != 1:
            options = " or ".join("(" + ", ".join(g) + ")" for g in groups)
            raise ScenarioError(f"{where(path)}: give exactly one of {options}")


def _key_table(keys) -> list[str]:
    lines = ["| key | type | unit | allowed | default | meaning |", "|---|---|---|---|---|---|"]
    for k in keys:
        default = "**required**" if k.default is REQUIRED else ("-" if k.default is None else repr(k.default))
        unit = "as the input" if k.from_entry else (k.unit or "-")
        lines.append(f"| `{k.name}` | {k.kind} | {unit} | {k.range_text()} | {default} | {k.doc} |")
    return lines + [""]


def _section_markdown(section: Section, path: str, level: int, entries: tuple[Key, ...] = ()) -> list[str]:
    brackets = ("[[", "]]") if section.array else ("[", "]")
    flag = " (optional)" if section.optional or level > 3 else ""
    lines = [f"{'#' * level} {brackets[0]}{path}{brackets[1]}{flag}", "", section.doc, ""]
    if entries:
        lines += ["| input | unit | domain | meaning |", "|---|---|---|---|"]
        lines += [f"| `{e.name}` | {e.unit or '-'} | {e.range_text()} | {e.doc} |" for e in entries] + [""]
    groups = [("", section.keys)] + [(f"{section.selector} = \"{v}\"", ks) for v, ks in section.variants.items()]
    for title, keys in groups:
        if title:
            lines += [f"With `{title}`:", ""]
        if keys:
            lines += _key_table(keys)
    if section.rules or section.array_rules:
        lines += ["Rules: " + "; ".join(rule.text for rule in section.rules + section.array_rules) + ".", ""]
    for sub in section.subsections:
        lines += _section_markdown(sub, f"{path}.{sub.name}", level + 1)
    if section.entry is not None:
        lines += _section_markdown(section.entry, f"{path}.{section.entry.name}", level + 1, section.entries)
    return lines


def schema_markdown() -> str:
    """The schema as Markdown tables, one per table (the "Keys" part of ``docs/scenarios.md``)."""
    lines = []
    for section in TABLES:
        lines += _section_markdown(section, section.name, 3)
    return "\n".join(lines)
