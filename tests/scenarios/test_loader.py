"""Scenario loading and validation: every message names the file, the line and the dotted key."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest
from scenario_edits import edit, line_of

from gtoattitude.scenarios.loader import builtin_names, builtin_text, load_scenario, locate_keys, parse_scenario
from gtoattitude.scenarios.schema import TABLES, ScenarioError, schema_markdown

BUILTINS = ("density-storm", "gto-ariane", "marecs-a")


@pytest.fixture
def marecs() -> str:
    return builtin_text("marecs-a")


def test_builtin_scenarios_are_listed_and_valid():
    assert set(BUILTINS) <= set(builtin_names())  # other layers ship theirs too (filter-tuning)
    for name in builtin_names():
        scenario = load_scenario(name)
        assert scenario.name == name  # the file name and scenario.name agree
        assert scenario.source == f"builtin:{name}"
        assert scenario.description


def test_locate_keys_finds_tables_and_keys():
    text = "[orbit]\n# c\na_km = 1\n\n[ body ]  # x\ntype = 'box'\n"
    assert locate_keys(text) == {"orbit": 1, "orbit.a_km": 3, "body": 5, "body.type": 6}


def test_unknown_key_names_line_and_key(marecs):
    text = edit(marecs, "e = 0.73", "e = 0.73\necc = 0.7")
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line_of(text, 'ecc =')}, key 'orbit.ecc': unknown key"):
        parse_scenario(text, "x.toml")


def test_unknown_section(marecs):
    with pytest.raises(ScenarioError, match=r"line \d+, key 'orbits': unknown section \[orbits\]"):
        parse_scenario(marecs + "\n[orbits]\nx = 1\n", "x.toml")


def test_missing_required_key(marecs):
    text = edit(marecs, "element_type = \"osculating\"", "#")
    with pytest.raises(ScenarioError, match=r"key 'orbit': missing required key 'orbit.element_type' "
                                            r"for input = 'elements' \(one of 'osculating', 'mean'\)"):
        parse_scenario(text, "x.toml")


def test_missing_section(marecs):
    start = marecs.index("[flow]")
    end = marecs.index("[atmosphere]")
    with pytest.raises(ScenarioError, match=r"missing required section \[flow\]"):
        parse_scenario(marecs[:start] + marecs[end:], "x.toml")


@pytest.mark.parametrize(
    ("old", "new", "key", "message"),
    [
        ("e = 0.73", "e = 1.2", "orbit.e", r"must be in \[0, 0.99\), got 1.2"),
        ("e = 0.73", "e = \"0.73\"", "orbit.e", r"must be a number, got '0.73'"),
        ("i_deg = 10.565", "i_deg = 190.0", "orbit.i_deg", r"must be in \[0, 180\] deg, got 190.0"),
        ("spin_rate_rpm = 65.3", "spin_rate_rpm = -1.0", "attitude.spin_rate_rpm", r"must be in \(0, 1000\] rpm"),
        ("sigma_d = 1.0", "sigma_d = 1.5", "flow.sigma_d", r"must be in \[0, 1\], got 1.5"),
        ("type = \"box\"", "type = \"sphere\"", "body.type", r"must be one of 'box', 'cylinder', 'panels', 'mesh', got 'sphere'"),
        ("revolutions = 3", "revolutions = 3.5", "propagation.revolutions", r"must be an integer, got 3.5"),
        ("revolutions = 3", "revolutions = -2", "propagation.revolutions", r"must be in \[0, 1e\+06\], got -2"),
        ("j2 = true", "j2 = 1", "propagation.j2", r"must be true or false, got 1"),
        ("epoch = 1981-12-20T00:00:00Z", "epoch = \"yesterday\"", "orbit.epoch", r"must be a UTC date-time"),
        ("scale_height_km = 37.5", "scale_height_km = inf", "atmosphere.scale_height_km", r"must be finite"),
    ],
)
def test_wrong_value_names_line_key_and_range(marecs, old, new, key, message):
    text = edit(marecs, old, new)
    line = line_of(text, new)
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line}, key '{re.escape(key)}': {message}"):
        parse_scenario(text, "x.toml")


def test_variant_keys_are_checked_against_the_variant(marecs):
    text = edit(marecs, "A1_m2 = 1.770", "radius_m = 1.0\nA1_m2 = 1.770")
    with pytest.raises(ScenarioError, match=r"unknown key 'body.radius_m' for type = 'box'; allowed: type, A1_m2"):
        parse_scenario(text, "x.toml")


def test_orbit_needs_exactly_one_size_pair(marecs):
    both = edit(marecs, "a_km = 24363.0", "a_km = 24363.0\nperigee_altitude_km = 200.0\napogee_altitude_km = 3e4")
    with pytest.raises(ScenarioError, match=r"give exactly one of \(a_km, e\) or \(perigee_altitude_km, apogee"):
        parse_scenario(both, "x.toml")
    half = edit(marecs, "e = 0.73", "#")
    with pytest.raises(ScenarioError, match=r"key 'orbit.a_km': 'orbit.e' is needed with 'orbit.a_km'"):
        parse_scenario(half, "x.toml")


def test_nrlmsis_indices_out_of_range():
    text = edit(builtin_text("gto-ariane"), "f107_sfu = 150.0", "f107_sfu = 900.0")
    with pytest.raises(ScenarioError, match=r"key 'atmosphere.f107_sfu': must be in \[60, 400\] sfu, got 900.0"):
        parse_scenario(text, "x.toml")
    text = edit(builtin_text("gto-ariane"), "ap = 15.0", "ap = -3.0")
    with pytest.raises(ScenarioError, match=r"key 'atmosphere.ap': must be in \[0, 400\], got -3.0"):
        parse_scenario(text, "x.toml")


def test_tables_of_other_layers_are_validated_too(marecs):
    scenario = parse_scenario(marecs + "\n[sensor]\nnoise_sigma_deg = 0.05\n", "x.toml")
    assert scenario["sensor"]["noise_sigma_deg"] == 0.05 and scenario["firing"]["apogee"] == 3
    with pytest.raises(ScenarioError, match=r"line \d+, key 'dispersions.x': unknown key 'dispersions.x'"):
        parse_scenario(marecs + "\n[dispersions]\nx = 1\n", "x.toml")


def test_malformed_toml_reports_syntax_line():
    with pytest.raises(ScenarioError, match=r"x.toml: malformed TOML: .*line 2"):
        parse_scenario("[orbit]\na_km = = 3\n", "x.toml")


def test_unknown_builtin_name_lists_the_choices():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'marecs'; built-in scenarios: density-storm, .*"
                                            r"gto-ariane, marecs-a.* \(or give a path"):
        load_scenario("marecs")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"scenario file .*nope.toml' does not exist"):
        load_scenario(tmp_path / "nope.toml")


def test_defaults_are_filled(marecs):
    text = marecs[: marecs.index("[propagation]")]
    values = parse_scenario(text, "x.toml").values
    assert values["propagation"] == {"revolutions": 10, "end_epoch": None, "reentry_altitude_km": 100.0,
                                     "kick_method": "asymptotic", "j2": True, "luni_solar": True,
                                     "member_orbits": "map", "record": None}
    assert "variability" not in values and "drag" not in values


def test_docs_list_every_key():
    doc = (Path(__file__).parents[2] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    # docs/scenarios.md embeds the generated tables verbatim
    assert schema_markdown() in doc, "docs/scenarios.md is stale: run scripts/make_scenario_docs.py"
    sections = list(TABLES)
    while sections:  # every table, sub-table and entry shape, every key and entry name
        section = sections.pop()
        sections += list(section.subsections) + ([section.entry] if section.entry else [])
        for key in section.keys + tuple(k for ks in section.variants.values() for k in ks) + section.entries:
            assert f"`{key.name}`" in doc


def test_docs_script_rewrites_only_the_keys_part(tmp_path, capsys):
    namespace = runpy.run_path(str(Path(__file__).parents[2] / "scripts" / "make_scenario_docs.py"), run_name="docs")
    committed = namespace["DOC"].read_text(encoding="utf-8")
    stale = tmp_path / "scenarios.md"
    stale.write_text(committed.replace("| `e` |", "| `ecc` |"), encoding="utf-8")
    namespace["main"].__globals__["DOC"] = stale
    assert namespace["main"]([]) == 0 and "updated" in capsys.readouterr().out
    assert stale.read_text(encoding="utf-8") == committed  # the committed file is what the script writes
