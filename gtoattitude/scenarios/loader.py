"""Reading a scenario: a built-in name or a TOML path -> a validated :class:`Scenario`.

``tomllib`` reports line numbers for syntax errors only, so :func:`locate_keys` scans the
text for table headers and ``key = value`` lines to name the line of every dotted key in
validation messages ("gto.toml, line 14, key 'orbit.e': must be in [0, 0.99), got 1.2").
Every table of the file -- the filter's and the Monte Carlo's too -- is validated here against
``schema.TABLES`` and becomes a frozen SI record (``scenarios/records.py``); the layers above
read the records (``scenario.attitude.spin_rate``, ``scenario.manoeuvres``) and
:meth:`Scenario.where` to name a line in their own messages.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .records import ATTRIBUTES, Records, build_records
from .schema import SECTION_BY_NAME, ScenarioError, validate

_PACKAGE = "gtoattitude.scenarios"
_BUILTIN_FOLDER = "builtin"  # package data (pyproject.toml [tool.setuptools.package-data])

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-\"'.]+)\s*=")


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
        ``scenario.name``.
    description : str
        ``scenario.description``.
    source : str
        Where it came from: ``"builtin:<name>"`` or the file path.
    text : str
        The TOML text as read (stored in every output file).
    values : dict
        Validated values by table and key, defaults filled in, units as in the key names
        (every table of ``schema.TABLES`` present in the file, and the optional ones whose keys
        all have defaults).
    base_dir : Path or None
        Folder against which relative file names (``space_weather_csv``) are resolved;
        ``None`` for built-in scenarios (resolved among the shipped files).
    records : Records
        Every table as a frozen record in SI units and radians (``scenarios/records.py``), also
        reachable as an attribute named after the table: ``scenario.attitude.spin_rate`` (rad/s),
        ``scenario.firing`` (None when absent), ``scenario.manoeuvres`` (a tuple for
        ``[[manoeuvre]]``; ``stations``, ``apogee_burns`` likewise).
    """

    name: str
    description: str
    source: str
    text: str
    values: dict
    base_dir: Path | None
    records: Records | None = None

    def __post_init__(self):
        if self.records is None:
            object.__setattr__(self, "records", build_records(self.values))

    def __getitem__(self, section: str) -> dict:
        return self.values[section]

    def __getattr__(self, name: str):
        if name not in ATTRIBUTES:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return self.records.get(ATTRIBUTES[name])

    def where(self, dotted: str) -> str:
        """Location prefix of a dotted key for messages: ``"<source>, line N, key '<dotted>'"``."""
        return locator(self.text, self.source)(dotted)


def locate_keys(text: str) -> dict[str, int]:
    """Map each table name and dotted key of a TOML text to its 1-based line number."""
    lines: dict[str, int] = {}
    arrays: dict[str, int] = {}
    table = ""
    for number, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            table = header.group(2).replace(" ", "").replace('"', "").replace("'", "")
            if header.group(1) == "[[":  # the n-th [[table]] is table[n]
                arrays[table] = arrays.get(table, -1) + 1
                table = f"{table}[{arrays[table]}]"
            parts = table.split(".")
            for n in range(1, len(parts) + 1):  # [a.b] also defines the table a
                lines.setdefault(".".join(parts[:n]), number)
            continue
        assign = _ASSIGN.match(line)
        if assign:
            key = assign.group(1).replace('"', "").replace("'", "")
            lines.setdefault(f"{table}.{key}" if table else key, number)
    return lines


def read_toml(text: str, source: str) -> dict:
    """The TOML document ``text`` as a dict; a syntax error becomes a ScenarioError naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: malformed TOML: {exc}") from None


def locator(text: str, source: str):
    """``where(dotted)`` -> ``"<source>, line N, key '<dotted>'"``, N the line of the longest located prefix."""
    located = locate_keys(text)

    def where(dotted: str) -> str:
        parts = dotted.split(".")
        line = next((located[k] for k in (".".join(parts[:n]) for n in range(len(parts), 0, -1)) if k in located),
                    None)
        at = f", line {line}" if line else ""
        return f"{source}{at}, key '{dotted}'"

    return where


def parse_scenario(text: str, source: str, base_dir: Path | None = None) -> Scenario:
    """Parse and validate scenario TOML ``text``; ``source`` names it in messages."""
    values = validate(read_toml(text, source), locator(text, source))
    return Scenario(values["scenario"]["name"], values["scenario"]["description"], source, text, values, base_dir)


def builtin_names() -> list[str]:
    """Names of the shipped scenarios, sorted."""
    files = builtin_data_path("").iterdir()
    return sorted(f.name[: -len(".toml")] for f in files if f.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of built-in scenario ``name``."""
    if name not in builtin_names():
        raise ScenarioError(f"unknown scenario {name!r}; built-in scenarios: {', '.join(builtin_names())} "
                            "(or give a path to a .toml file)")
    return builtin_data_path(f"{name}.toml").read_text(encoding="utf-8")


def builtin_data_path(file_name: str):
    """A file shipped beside the built-in scenarios (e.g. a space-weather CSV); "" is the folder."""
    folder = resources.files(_PACKAGE).joinpath(_BUILTIN_FOLDER)
    return folder.joinpath(file_name) if file_name else folder


def read_toml_text(path: Path) -> str:
    """The text of a TOML file (UTF-8, a leading byte-order mark dropped); ScenarioError if it is not UTF-8."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start]:#04x})") from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario TOML file by path.

    A string ending in ``.toml`` or containing a path separator is a path; anything else is
    looked up among the built-in names.

    Raises
    ------
    ScenarioError
        Unknown name, malformed TOML or a schema violation (message names file, line and key).
    FileNotFoundError
        The path does not exist.
    """
    text_name = str(name_or_path)
    if isinstance(name_or_path, Path) or text_name.endswith(".toml") or "/" in text_name or "\\" in text_name:
        path = Path(name_or_path)
        if not path.is_file():
            raise FileNotFoundError(f"scenario file {str(path)!r} does not exist")
        return parse_scenario(read_toml_text(path), str(path), path.resolve().parent)
    return parse_scenario(builtin_text(text_name), f"builtin:{text_name}")


def load_tables(path: str | Path, names: tuple[str, ...]) -> dict:
    """The validated tables ``names`` of another TOML file (e.g. ``--dispersions FILE``).

    Any other table in the file is an error, so a misspelt table name is not silently ignored.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"file {str(path)!r} does not exist")
    text = read_toml_text(path)
    return validate(read_toml(text, str(path)), locator(text, str(path)), tuple(SECTION_BY_NAME[n] for n in names))
