"""Burn-phase budget terms: the [burn] table and each term alone against its analytic 1 sigma."""

import numpy as np
import pytest

from gtoattitude.firing.burn_budget import TERMS, ignition_axes, parse_burn
from gtoattitude.models.vectors import angle_between, unit_from_radec
from gtoattitude.firing.planning import attitude_statistics
from gtoattitude.scenarios.schema import SECTION_BY_NAME, validate

TABLE = dict(thrust_N=400.0, duration_s=40.0, nozzle_arm_m=0.8, transverse_inertia_kg_m2=250.0,
             misalignment_sigma_deg=0.1, com_offset_sigma_mm=3.0, nutation_sigma_deg=0.2)
SPIN = 65.3 * 2 * np.pi / 60  # MARECS-A, Table 3
TERM_RTOL = 0.03  # the 3 %; 1e5 samples: sampling error of an RMS ~0.3 %


@pytest.mark.parametrize("term, key", [("thrust_misalignment", "misalignment_sigma_deg"),
                                       ("com_offset", "com_offset_sigma_mm"),
                                       ("residual_nutation", "nutation_sigma_deg")])
def test_each_term_alone_reproduces_its_analytic_sigma(term, key):
    only = {**TABLE, **{k: 0.0 for k in ("misalignment_sigma_deg", "com_offset_sigma_mm", "nutation_sigma_deg")},
            key: TABLE[key]}
    terms = parse_burn(_burn(only), axial_inertia=352.7, spin_rate=SPIN)
    axis = unit_from_radec(np.radians(359.14), np.radians(-9.83))
    axes, draws = ignition_axes(np.tile(axis, (100_000, 1)), terms, seed=5)
    sigma = terms.sigmas()[term]
    # the analytic 1 sigma per axis: sigma_cause |gain| (spinning-burn theory, tests/propagator/test_spinning_burn.py)
    stats = attitude_statistics(axes)
    assert np.sqrt(0.5 * stats.total_variance) == pytest.approx(sigma, rel=TERM_RTOL)
    assert np.sqrt(np.mean(angle_between(axes, axis) ** 2)) == pytest.approx(np.sqrt(2) * sigma, rel=TERM_RTOL)
    assert all(np.all(draws[t] == 0.0) for t in TERMS if t != term)


def test_same_seed_same_draws():
    terms = parse_burn(_burn(TABLE), axial_inertia=352.7, spin_rate=SPIN)
    z = np.tile([1.0, 0.0, 0.0], (10, 1))
    np.testing.assert_array_equal(ignition_axes(z, terms, 1)[0], ignition_axes(z, terms, 1)[0])
    assert not np.array_equal(ignition_axes(z, terms, 1)[0], ignition_axes(z, terms, 2)[0])


def _burn(table):
    """``table`` validated by the scenario schema, as its SI record (what parse_burn receives)."""
    from gtoattitude.scenarios.records import build_records

    return build_records(validate({"burn": table}, sections=(SECTION_BY_NAME["burn"],))).burn


@pytest.mark.parametrize("change, message", [
    ({"duration_s": 0.0}, r"key 'burn.duration_s': must be in \(0, inf\) s, got 0.0"),
    ({"nutation_sigma_deg": -1.0}, r"key 'burn.nutation_sigma_deg': must be in \[0, inf\) deg, got -1.0"),
    ({"thrust_N": "big"}, r"key 'burn.thrust_N': must be a number in N"),
    ({"colour": 1.0}, r"unknown key 'burn.colour'"),
])
def test_bad_burn_tables(change, message):
    with pytest.raises(ValueError, match=message):
        _burn({**TABLE, **change})
    assert parse_burn(None, axial_inertia=352.7, spin_rate=SPIN) is None
