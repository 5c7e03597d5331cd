"""Every table of a scenario file goes through the schema: filter, dispersions, firing, arrays.

Each bad value below is an edit of a built-in scenario; the message must name the file, the
line of the edited key, the dotted key, the value and what is allowed (STYLE.md section 5).
"""

from __future__ import annotations

import re

import pytest
from scenario_edits import edit, line_of

from gtoattitude.cli import main
from gtoattitude.estimation.config import build_filter_scenario
from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.scenarios.loader import builtin_names, builtin_text, load_tables, locator, parse_scenario
from gtoattitude.scenarios.schema import Key, Ordered, ScenarioError, Section, validate


@pytest.mark.parametrize(
    ("scenario", "old", "new", "key", "message"),
    [
        # the four escapes of issue 14: correlation 2.0, low > high, a misspelt key, apogee = 0
        ("marecs-a", "correlation = 0.5", "correlation = 2.0", "dispersions.density_variability.correlation",
         r"must be in \(-1, 1\), got 2.0"),
        ("marecs-a", "high = 1.0", "high = 0.85", "dispersions.sigma_d.high",
         r"must be > 'dispersions.sigma_d.low' = 0.9, got 0.85"),
        ("marecs-a", "sigma_ln = 0.3", "sigmaln = 0.3", "dispersions.density_multiplier.sigmaln",
         r"unknown key 'dispersions.density_multiplier.sigmaln' for distribution = 'lognormal'; allowed: "
         r"distribution, median, sigma_ln"),
        ("marecs-a", "apogee = 3", "apogee = 0", "firing.apogee", r"must be in \[1, 1e\+06\], got 0"),
        # the rest of the dispersion entries
        ("marecs-a", "[dispersions.sigma_d]", "[dispersions.sigma_dd]", "dispersions.sigma_dd",
         r"unknown key 'dispersions.sigma_dd'; allowed: initial_attitude, density_variability, density_multiplier"),
        ("marecs-a", "low = 0.9", "low = -0.1", "dispersions.sigma_d.low", r"must be in \[0, 1\], got -0.1"),
        ("marecs-a", "sigma = 24.0", "sigma = -1.0", "dispersions.angular_momentum_Nms.sigma",
         r"must be in \[0, inf\) N m s, got -1.0"),
        ("marecs-a", 'distribution = "lognormal"', 'distribution = "gamma"', "dispersions.density_multiplier"
         ".distribution", r"must be one of 'normal', 'truncated_normal', 'uniform', 'lognormal', got 'gamma'"),
        ("marecs-a", "sigma_deg = 0.02", "max_deg = 0.02", "dispersions.initial_attitude.max_deg",
         r"unknown key 'dispersions.initial_attitude.max_deg' for distribution = 'normal'"),
        ("marecs-a", "sigma = 24.0", "#", "dispersions.angular_momentum_Nms",
         r"missing required key 'dispersions.angular_momentum_Nms.sigma' for distribution = 'normal' "
         r"\(\[0, inf\) N m s\)"),
        # a centre or bound outside the input's domain, intersected with the key's own range
        ("marecs-a", "sigma_ln = 0.3", "sigma_ln = 0.3\nmedian = 0.0", "dispersions.density_multiplier.median",
         r"must be in \(0, inf\), got 0.0"),
        ("marecs-a", "low = 0.9", "mean = 1.2\nlow = 0.9", "dispersions.sigma_d.mean", r"must be in \[0, 1\], got 1.2"),
        ("marecs-a", "sigma = 0.01", 'sigma = "big"', "dispersions.cm_offset_z_m.sigma",
         r"must be a number in m, got 'big'"),
        # firing
        ("marecs-a", "apogee = 3", "apogee = 3\nthrust = 1", "firing.thrust", r"unknown key 'firing.thrust'"),
        ("marecs-a", "apogee = 3", "apogee = 3\nepoch = 1982-01-01T00:00:00Z", "firing.epoch",
         r"give at most one of 'firing.apogee', 'firing.epoch'"),
        ("marecs-a", "target_dec_deg = -7.5", "target_dec_deg = -97.5", "firing.target_dec_deg",
         r"must be in \[-90, 90\] deg, got -97.5"),
        # filter tables
        ("filter-tuning", "noise_sigma_deg = 0.05", "noise_sigma = 0.05", "sensor.noise_sigma",
         r"unknown key 'sensor.noise_sigma'; allowed: noise_sigma_deg"),
        ("filter-tuning", "noise_sigma_deg = 0.05", "noise_sigma_deg = -1.0", "sensor.noise_sigma_deg",
         r"must be in \[0, 90\] deg, got -1.0"),
        ("filter-tuning", "aspect_max_deg = 175.0", "aspect_max_deg = 4.0", "sensor.aspect_max_deg",
         r"must be > 'sensor.aspect_min_deg' = 5.0, got 4.0"),
        ("filter-tuning", "contact_windows_h", "contact_windows_h = [[5.0, 1.0]] #", "sensor.contact_windows_h",
         r"windows must have start <= end, be sorted and not overlap"),
        ("filter-tuning", 'method = "both"', 'method = "pf"', "filter.method",
         r"must be one of 'ekf', 'ukf', 'both', got 'pf'"),
        ("filter-tuning", "divergence_count = 50", "divergence_count = 0", "filter.divergence_count",
         r"must be in \[1, 1e\+09\], got 0"),
        ("filter-tuning", "gate_probability = 0.9999", "gate_probability = 1.0", "filter.gate_probability",
         r"must be in \(0, 1\), got 1.0"),
        ("filter-tuning", "runs = 20", "runs = 2.5", "tuning.runs", r"must be an integer, got 2.5"),
    ],
)
def test_bad_value_in_any_table_names_file_line_key_and_range(scenario, old, new, key, message):
    text = edit(builtin_text(scenario), old, new)
    edited = [n for n in new.splitlines() if n.startswith(key.rsplit(".", 1)[-1] + " =")]
    # the line of the offending key, else of its table's header
    line = line_of(text, edited[0] if edited else f"[{key}]" if new == "#" else new.splitlines()[-1])
    location = rf"x.toml, line {line}, key '{re.escape(key)}'"
    with pytest.raises(ScenarioError, match=rf"^{location}: {message}"):
        parse_scenario(text, "x.toml")


# spinner-leop-loop's check (its chain planned, the campaign solved after the pushes) runs in the fast loop as
# tests/firing/test_propagate_chain.py::test_scenario_check_counts_the_propellant_plan_and_propagate_fly
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "spinner-leop-loop" else n
                                  for n in builtin_names()])
def test_every_builtin_scenario_checks_ok(name, capsys):
    assert main(["scenario", "check", name]) == 0
    assert capsys.readouterr().out.startswith(f"builtin:{name}: ok")


def test_scenario_check_refuses_a_bad_dispersion_with_its_line(tmp_path, capsys):
    text = edit(builtin_text("marecs-a"), "correlation = 0.5", "correlation = 2.0")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["scenario", "check", str(path)]) == 2
    line = line_of(text, "correlation = 2.0")
    assert f"bad.toml, line {line}, key 'dispersions.density_variability.correlation'" in capsys.readouterr().err


def test_scenario_check_runs_the_model_dependent_checks(tmp_path, capsys):
    # f107 is dispersible only with a constant-index NRLMSIS atmosphere; marecs-a's is exponential
    text = builtin_text("marecs-a") + '\n[dispersions.f107]\ndistribution = "normal"\nsigma = 10.0\n'
    path = tmp_path / "f107.toml"
    path.write_text(text)
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"f107.toml, line {line_of(text, '[dispersions.f107]')}, key 'dispersions.f107': needs atmosphere" in err


def test_filter_tables_are_validated_and_defaulted():
    scenario = parse_scenario(builtin_text("marecs-a"), "x.toml")  # no filter tables: all defaults
    assert scenario["sensor"]["contact_windows_h"] == [[1.0, 9.0]] and scenario["filter"]["method"] == "ekf"
    fsc = build_filter_scenario(parse_scenario(builtin_text("filter-tuning"), "f.toml"))
    assert fsc.methods == ("ekf", "ukf") and fsc.tuning_runs == 20


def test_zero_sensor_noise_without_a_filter_sigma_is_refused_with_its_line():
    text = builtin_text("marecs-a") + "\n[sensor]\nnoise_sigma_deg = 0.0\n"
    line = line_of(text, "noise_sigma_deg = 0.0")
    with pytest.raises(ValueError, match=rf"x.toml, line {line}, key 'sensor.noise_sigma_deg': the filter needs a "
                                         r"noise > 0 deg; give filter.measurement_sigma_deg"):
        build_filter_scenario(parse_scenario(text, "x.toml"))


def test_dispersions_file_is_validated_with_its_own_lines(tmp_path):
    path = tmp_path / "disp.toml"
    path.write_text('[dispersions.sigma_d]\ndistribution = "uniform"\nlow = 0.95\nhigh = 0.9\n')
    with pytest.raises(ScenarioError, match=r"disp.toml, line 4, key 'dispersions.sigma_d.high': must be > "):
        load_tables(path, ("dispersions",))
    path.write_text("[dispersion.sigma_d]\n")  # a misspelt table is not silently ignored
    with pytest.raises(ScenarioError, match=r"disp.toml, line 1, key 'dispersion': unknown section \[dispersion\]"):
        load_tables(path, ("dispersions",))


def test_model_dependent_dispersion_errors_name_the_line(tmp_path):
    text = edit(builtin_text("marecs-a"), "low = 0.9", "low = 0.5") .replace("high = 1.0", "high = 0.8", 1)
    path = tmp_path / "m.toml"
    path.write_text(text)
    # the schema accepts low < high; the nominal sigma_d = 1 (the omitted mean) lies outside [0.5, 0.8]
    with pytest.raises(ValueError, match=rf"m.toml, line {line_of(text, '[dispersions.sigma_d]')}, key "
                                         r"'dispersions.sigma_d': mean must be in \[0.5, 0.8\], got 1.0"):
        problem_from_scenario(path, n_samples=10, seed=0, chunk_size=10, block_size=10)


def test_array_of_tables_is_validated_item_by_item():
    burn = Section("burn", "A test array of tables.", (Key("start_h", "float", "Start.", unit="h", low=0.0),
                                                       Key("end_h", "float", "End.", unit="h", low=0.0)),
                   optional=True, rules=(Ordered("start_h", "end_h"),), array=True)
    text = "[[burn]]\nstart_h = 1.0\nend_h = 2.0\n\n[[burn]]\nstart_h = 3.0\nend_h = 2.5\n"
    import tomllib

    with pytest.raises(ScenarioError, match=r"t.toml, line 7, key 'burn\[1\].end_h': must be > 'burn\[1\].start_h'"):
        validate(tomllib.loads(text), locator(text, "t.toml"), (burn,))
    good = validate(tomllib.loads(text.replace("2.5", "4.0")), locator(text, "t.toml"), (burn,))
    assert good == {"burn": [{"start_h": 1.0, "end_h": 2.0}, {"start_h": 3.0, "end_h": 4.0}]}
    assert validate({}, sections=(burn,)) == {}  # an optional array may be absent
