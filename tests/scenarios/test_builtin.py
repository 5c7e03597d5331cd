"""The built-in scenarios build and behave as their files say (Table 3, storm, factor of 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gtoattitude.constants import DEG
from gtoattitude.models.atmosphere import ExponentialAtmosphere, NRLMSISAtmosphere
from gtoattitude.models.geometry import Box, Cylinder
from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame
from gtoattitude.propagator.loop.state import ACTIVE, END_EPOCH
from gtoattitude.models.vectors import unit_from_radec
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario


def test_marecs_a_is_table_3():
    setup = build_setup(load_scenario("marecs-a"))
    assert isinstance(setup.body, Box) and isinstance(setup.model.atmosphere, ExponentialAtmosphere)
    # Table 3 (printed digits)
    assert (setup.body.R_x, setup.body.R_y, setup.body.R_z, setup.body.R0) == (0.809, 0.809, 0.215, 0.762)
    assert setup.flow.speed_ratio == pytest.approx(10.2e3 / 950.0)
    assert setup.angular_momentum == pytest.approx(2412, abs=0.5)  # 352.7 kg m^2 x 65.3 rpm
    assert setup.model.atmosphere.rho_ref == 2.4e-10 and setup.model.atmosphere.scale_height == 37.5e3
    assert setup.n_revolutions == 3


def test_marecs_axis_is_lambda_162_6_mu_270():
    """The RA/Dec in the file are lambda_p = 162.6 deg, mu_p = 270 deg in the frame of the file's elements."""
    el = KeplerElements(24363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0, np.datetime64("1981-12-20"))
    zp = perigee_frame(el) @ unit_from_radec(358.703 * DEG, -6.877 * DEG)
    assert np.degrees(np.arccos(zp[1])) == pytest.approx(162.6, abs=1e-3)  # RA/Dec printed to 1e-3 deg
    assert np.degrees(np.arctan2(zp[2], zp[0])) % 360 == pytest.approx(270.0, abs=1e-2)


def test_gto_ariane_builds_a_cylinder_with_msis():
    setup = build_setup(load_scenario("gto-ariane"))
    assert isinstance(setup.body, Cylinder) and isinstance(setup.model.atmosphere, NRLMSISAtmosphere)
    r_p = setup.elements.a * (1 - setup.elements.e)
    assert r_p - 6378137.0 == pytest.approx(250e3, abs=1.0)  # mean elements given: 250 km perigee
    assert setup.angular_momentum == pytest.approx(2.0e4 * 3.0 * 2 * np.pi / 60)


def test_density_storm_raises_density_and_stops_at_table_end():
    setup = build_setup(load_scenario("density-storm"), n_revolutions=60)
    hist = run_scenario(setup, n_members=1, seed=1, record=["epoch", "density", "density_factor", "status"])
    model_rho = hist["density"][:, 0] / hist["density_factor"][:, 0]
    epoch = hist["epoch"][:, 0]
    quiet = model_rho[epoch < np.datetime64("2003-10-25")]
    storm = model_rho[(epoch >= np.datetime64("2003-10-29")) & (epoch < np.datetime64("2003-10-31"))]
    # NRLMSIS at 250 km, Ap 200-250 against Ap ~ 12: the storm raises rho_p by > 40 % (measured 1.6x)
    assert storm.min() > 1.4 * quiet.max()
    status = hist["status"][:, 0]
    assert status[0] == ACTIVE and status[-1] == END_EPOCH  # the CSV ends 2003-11-10: 60 passes do not fit
    assert epoch[status == ACTIVE].max() < np.datetime64("2003-11-11")


def test_density_storm_variability_gives_the_papers_factor_of_3():
    """Fig. 7b: low and high density change the kick by ~3; here the +-1 sigma kicks differ by exp(2 x 0.549)."""
    setup = build_setup(load_scenario("density-storm"), n_revolutions=1)
    hist = run_scenario(setup, n_members=8000, seed=2, record=["delta_z_norm"])
    dz = hist["delta_z_norm"][0]
    ratio = np.percentile(dz, 84.134) / np.percentile(dz, 15.866)
    # exp(2 sigma_ln) = 3.00; sampling error of the two percentiles with 8000 members ~ 2 %
    assert ratio == pytest.approx(3.0, rel=0.06)


def test_space_weather_file_errors_name_key_and_range(tmp_path):
    from gtoattitude.scenarios.schema import ScenarioError

    base = Path(__file__).resolve().parents[2] / "gtoattitude" / "scenarios" / "builtin" / "marecs-a-1981.toml"
    text = base.read_text()
    late = tmp_path / "late.toml"
    late.write_text(text.replace("epoch = 1981-12-20T00:00:00Z", "epoch = 2030-01-01T00:00:00Z"))
    with pytest.raises(ScenarioError, match=r"orbit.epoch 2030-01-01.* outside the span of atmosphere.space_weather "
                                            r"\[1957-10-03T09:00:00.000000000, 2025-07-21T00:00:00.000000000\)"):
        build_setup(load_scenario(late))
    missing = tmp_path / "missing.toml"
    missing.write_text(text.replace('space_weather = "celestrak"', 'space_weather = "SW-nothing.txt"'))
    with pytest.raises(FileNotFoundError, match=r"atmosphere.space_weather file .*SW-nothing.txt.* does not exist"):
        build_setup(load_scenario(missing))
    both = tmp_path / "both.toml"
    both.write_text(text.replace('space_weather = "celestrak"', 'space_weather = "celestrak"\nspace_weather_csv = "x.csv"'))
    # the schema's rule: `scenario check` names the file and line
    with pytest.raises(ScenarioError, match=r"both.toml, line \d+, key 'atmosphere.space_weather_csv': give at most one"):
        load_scenario(both)
