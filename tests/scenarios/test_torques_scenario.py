"""The [torques] table and the transverse inertia: switches, defaults, one-line errors, flat-spin warning."""

import re

import pytest

from gtoattitude.models.spin_stability import flat_spin_warning
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError


def _setup(edit):
    return build_setup(parse_scenario(edit(builtin_text("marecs-a")), "mine.toml"))


def _drop_torques(text):
    return re.sub(r"\[torques\].*?(?=\n\[atmosphere\])", "", text, flags=re.S)


def test_builtin_scenarios_switch_on_what_they_give():
    assert _setup(lambda t: t).torques.enabled == ("gravity_gradient", "solar_pressure", "residual_dipole")
    gto = build_setup(parse_scenario(builtin_text("gto-ariane"), "gto"))
    assert gto.torques.enabled == ("gravity_gradient", "solar_pressure", "eddy_current")
    # without [torques] only the gravity gradient has its input (the transverse inertia)
    assert _setup(_drop_torques).torques.enabled == ("gravity_gradient",)
    no_inertia = _setup(lambda t: _drop_torques(t).replace("transverse_inertia_kg_m2 = 257.0\n", ""))
    assert no_inertia.torques.enabled == ()
    off = _setup(lambda t: t.replace("[torques]\n", "[torques]\ngravity_gradient = false\nsolar_pressure = false\n"))
    assert off.torques.enabled == ("residual_dipole",)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("transverse_inertia_kg_m2 = 257.0", "transverse_inertia_kg_m2 = 0.0"),
     r"mine.toml, line \d+, key 'attitude.transverse_inertia_kg_m2': must be in \(0, inf\) kg m\^2, got 0.0"),
    (lambda t: t.replace("transverse_inertia_kg_m2 = 257.0", "transverse_inertia_kg_m2 = 170.0"),
     r"key 'attitude.transverse_inertia_kg_m2': attitude.transverse_inertia_kg_m2 must be >= axial_inertia / 2 "
     r"\(triangle inequality"),
    (lambda t: t.replace("transverse_inertia_kg_m2 = 257.0\n", "").replace("[torques]\n", "[torques]\ngravity_gradient = true\n"),
     r"line \d+, key 'torques.gravity_gradient': needs 'attitude.transverse_inertia_kg_m2' \(the gravity-gradient"),
    (lambda t: _drop_torques(t).replace("[atmosphere]\n# Fig", "[torques]\nsolar_pressure = true\n\n[atmosphere]\n# Fig"),
     r"key 'torques.solar_pressure': solar pressure needs the optical fractions 'torques.side_optics'"),
    (lambda t: t.replace("side_optics = [0.8, 0.1, 0.1]", "side_optics = [0.8, 0.1, 0.2]"),
     r"line \d+, key 'torques.side_optics': torques.side_optics\[0\] \(absorbed\) \+ .* must sum to 1, got 1.1"),
    (lambda t: t.replace("side_optics = [0.8, 0.1, 0.1]", "side_optics = [0.8, 0.2]"),
     r"key 'torques.side_optics': must be \[absorbed, specular, diffuse\] \(3 numbers\), got 2"),
    (lambda t: t.replace("side_optics = [0.8, 0.1, 0.1]", "side_optics = [1.2, -0.1, -0.1]"),
     r"key 'torques.side_optics'\[0\]: must be in \[0, 1\], got 1.2"),
])
def test_bad_torque_input_is_one_line_naming_the_key(edit, message):
    with pytest.raises(ScenarioError, match=message) as info:
        _setup(edit)
    assert "\n" not in str(info.value)


def test_flat_spin_warning_for_minor_axis_spinners():
    gto = build_setup(parse_scenario(builtin_text("gto-ariane"), "gto"))
    assert len(gto.warnings) == 1 and "minor-axis spinner (I_z = 20000 < I_t = 24000 kg m^2)" in gto.warnings[0]
    assert "no nutation time constant given" in gto.warnings[0]
    # with tau = 2 h: 1 deg -> 90 deg of nutation in 2 ln(90) = 9.0 h
    assert "e-fold every 2 h, from 1 deg to a flat spin in 9 h" in flat_spin_warning(2.0e4, 2.4e4, 7200.0)
    assert flat_spin_warning(352.7, 257.0) is None
    assert _setup(lambda t: t).warnings == ()
