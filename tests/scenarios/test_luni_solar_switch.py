"""The propagation.luni_solar switch of a scenario (issue 10): on by default, off on request, refused
without J2 or outside the Moon series' years."""

from __future__ import annotations

import pytest

from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError

MARECS = builtin_text("marecs-a")


def test_luni_solar_is_on_by_default_and_switchable():
    assert build_setup(parse_scenario(MARECS, "x.toml")).model.luni_solar is True
    off = MARECS.replace("j2 = true\n", "j2 = true\nluni_solar = false\n", 1)
    assert build_setup(parse_scenario(off, "x.toml")).model.luni_solar is False


def test_luni_solar_outside_the_moon_series_years():
    text = MARECS.replace("epoch = 1981-12-20T00:00:00Z", "epoch = 1949-12-20T00:00:00Z", 1)
    with pytest.raises(ScenarioError, match=r"^x.toml: orbit.epoch = 1949-12-20T00:00:00Z is outside 1950-2050, "
                                            r"where the Moon series of propagation.luni_solar is valid; set "
                                            r"luni_solar = false$"):
        build_setup(parse_scenario(text, "x.toml"))
    build_setup(parse_scenario(text.replace("j2 = true\n", "j2 = true\nluni_solar = false\n", 1), "x.toml"))


def test_luni_solar_needs_j2():
    text = MARECS.replace("j2 = true\n", "j2 = false\n", 1)
    with pytest.raises(ScenarioError, match=r"^x.toml, line \d+, key 'propagation.luni_solar': needs 'propagation.j2' "
                                            r"\(.*set luni_solar = false for a two-body run\); got False$"):
        parse_scenario(text, "x.toml")  # a schema rule: `scenario check` catches it
