"""No absurd percentage or ratio where the denominator is negligible (a high or post-burn perigee).

A MARECS-A box on a 30 000 km x e = 0.5 orbit has its perigee 8 622 km up: rho_p ~ 1e-108
kg/m^3 in the exponential atmosphere, |Delta z| ~ 1e-100 rad per pass.  The asymptotic error
estimate divided by it read "9.76e+224 %", and the torque budget's "others / FMF" 4e10; both are
now bounded (checks.ERROR_FLOOR, run_report.SHARE_MAX), while a real small-beta pass still warns.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.outputs.run_report import SHARE_MAX, _share
from gtoattitude.propagator.kick.checks import ERROR_FLOOR, WARN_TOL, inaccurate, share_text
from gtoattitude.scenarios.loader import builtin_text


def test_share_text_is_bounded():
    assert share_text(0.0123) == "1.23 %"
    assert share_text(1.0) == "100 %"
    assert share_text(9.76e222) == "more than 100 %"
    assert _share(0.5, 1.0) == "0.500"
    assert _share(4e10, 1.0) == f"> {SHARE_MAX:.0f}" and _share(1.0, 0.0) == f"> {SHARE_MAX:.0f}"
    assert _share(0.0, 0.0) == "-"


def test_inaccurate_needs_a_non_negligible_error():
    err = np.array([1e-100, 1e-11, 1e-11, 5e-13])
    dz = np.array([1e-300, 1e-8, 1e-10, 0.0])
    # 1e-11 / 1e-8 = 0.1 %: fine; 1e-11 / 1e-10 = 10 %: inaccurate; the others below ERROR_FLOOR
    np.testing.assert_array_equal(inaccurate(err, dz), [False, False, True, False])
    assert WARN_TOL * 1e-10 < 1e-11 and 5e-13 < ERROR_FLOOR


def test_high_perigee_run_has_no_absurd_numbers(tmp_path, capsys):
    text = builtin_text("marecs-a").replace("a_km = 24363.0\ne = 0.73", "a_km = 30000.0\ne = 0.5", 1)
    assert "e = 0.5" in text
    path = tmp_path / "high.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # the "beta too small" warning was raised here
        assert main(["propagate", str(path), "-o", str(tmp_path / "high.h5"), "--quiet"]) == 0
    assert main(["summary", str(tmp_path / "high.h5")]) == 0
    out = capsys.readouterr().out
    budget = out.split("torque budget per pass")[1].split("\n\n")[0].splitlines()[3:]
    assert len(budget) == 3
    shares = [row.split()[-2] for row in budget]  # the column before "spin rpm"
    # pass 2 and 3: whole-revolution torques of ~1e-3 deg against an FMF kick of ~1e-100 deg
    assert shares[1:] == ["1000"] * 2 and all(row.split()[-3] == ">" for row in budget[1:]), budget
    assert not re.search(r"e\+(?!00)\d\d", out), out  # no 1e+10 anywhere in the summary (a zero density: 0.000e+00)


def test_small_beta_still_warns_with_a_bounded_percentage():
    from gtoattitude.models.generic_torque import TorqueCoefficients
    from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients

    coeffs = TorqueCoefficients(1.0, 0.5, 0.2, 0.1)
    a, e = 24363e3, 0.73
    with pytest.warns(UserWarning, match=r"reaches \d[\d.]* % of \|Delta z\|"):
        kick_from_coefficients(coeffs, a=a, e=e, perigee_frame=np.eye(3), rho_p=2.4e-10, H_p=a * e / 15.0,
                               spin_axis=[0.0, 0.6, 0.8], angular_momentum=2412.0)
