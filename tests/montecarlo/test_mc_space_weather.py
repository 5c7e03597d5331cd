"""Dispersed F10.7, F10.7a and Ap: mapping onto NRLMSIS per member, chunk identity, refusals."""

import dataclasses
import functools

import numpy as np
import pytest

from gtoattitude.models.perigee_table import PerigeeTableAtmosphere
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel, problem_from_scenario
from gtoattitude.montecarlo.runner import run_in_memory
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET
from gtoattitude.scenarios.loader import load_scenario

REVS = 2  # two perigee passes keep the per-member MSIS calls (3 per member-pass) fast
SPACE_WEATHER = {
    "f107": {"distribution": "truncated_normal", "sigma": 40.0, "low": 70.0, "high": 300.0},
    "f107a": {"distribution": "uniform", "low": 100.0, "high": 200.0},
    "ap": {"distribution": "lognormal", "sigma_ln": 0.3},  # 15 exp(+-8 x 0.3): [1.4, 165]
}


@pytest.fixture(scope="module")
def ariane():
    """gto-ariane: NRLMSIS 2.1 with constant indices 150 / 150 / 15."""
    return ScenarioEnsembleModel.from_scenario(load_scenario("gto-ariane"), n_revolutions=REVS)


def _problem(tmp_path, table, n, *, block_size=64, chunk=64, scenario="gto-ariane"):
    lines = []
    for name, entry in table.items():
        lines.append(f"[dispersions.{name}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in entry.items()]
    path = tmp_path / "disp.toml"
    path.write_text("\n".join(lines) + "\n")
    problem, _ = problem_from_scenario(scenario, n_samples=n, seed=5, chunk_size=chunk, block_size=block_size,
                                       dispersions_file=path, n_revolutions=REVS)
    return problem


def _inputs(model, n, **values):
    inputs = {k: np.full(n, v) for k, v in model.nominal_inputs().items()}
    inputs.update({k: np.asarray(v, dtype=float) for k, v in values.items()})
    inputs[ATTITUDE_OFFSET] = np.zeros((n, 2))
    return inputs


def test_nominal_space_weather_is_the_scenarios(ariane):
    nominal = ariane.nominal_inputs()
    # gto-ariane.toml: f107_sfu = 150, f107a_sfu = 150, ap = 15
    assert (nominal["f107"], nominal["f107a"], nominal["ap"]) == (150.0, 150.0, 15.0)


def test_member_k_is_propagated_with_its_own_indices(ariane):
    """Three members with their own F10.7/F10.7a/Ap = three one-member runs, bit for bit."""
    f107, f107a, ap = [70.0, 150.0, 250.0], [150.0, 120.0, 180.0], [15.0, 40.0, 4.0]
    together = ariane.evaluate(_inputs(ariane, 3, f107=f107, f107a=f107a, ap=ap), variability=None,
                               rngs=[np.random.default_rng(0)], block_sizes=[3])
    assert np.unique(together["attitude_change"]).size == 3  # space weather matters
    for k in range(3):
        alone = ariane.evaluate(_inputs(ariane, 1, f107=[f107[k]], f107a=[f107a[k]], ap=[ap[k]]), variability=None,
                                rngs=[np.random.default_rng(0)], block_sizes=[1])
        for key in ("z_final", "attitude_change", "path_length", "status"):
            np.testing.assert_array_equal(together[key][k], alone[key][0], err_msg=f"{key} of member {k}")
    # more solar activity -> denser thermosphere -> a larger attitude change (same orbit and axis)
    assert together["path_length"][0] < together["path_length"][2]


def test_zero_space_weather_dispersion_is_the_deterministic_run(tmp_path):
    zero = {"f107": {"distribution": "normal", "sigma": 0.0}, "ap": {"distribution": "lognormal", "sigma_ln": 0.0}}
    a = run_in_memory(_problem(tmp_path, zero, 40))
    b = run_in_memory(_problem(tmp_path, {"f107a": {"distribution": "normal", "sigma": 0.0}}, 40))
    np.testing.assert_array_equal(a["outputs/z_final"], b["outputs/z_final"])
    assert np.unique(a["outputs/z_final"][:, 0]).size == 1  # every member the nominal one


# per-member perigees and indices (perigee tables); one shared orbit (index table); per-member perigees at the
# scenario's indices (perigee tables without the index grid)
@pytest.mark.parametrize(("orbit", "indices"), [(True, True), (False, True), (True, False)])
def test_space_weather_file_does_not_depend_on_chunking(tmp_path, orbit, indices):
    table = dict(SPACE_WEATHER if indices else {}, initial_attitude={"sigma_deg": 0.05})
    if orbit:
        table["perigee_altitude_km"] = {"distribution": "normal", "sigma": 1.0}
    a = run_in_memory(_problem(tmp_path, table, 150, block_size=32, chunk=32))
    b = run_in_memory(_problem(tmp_path, table, 150, block_size=32, chunk=96))
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    if indices:
        f107 = a["inputs/f107"]
        assert f107.min() >= 70.0 and f107.max() <= 300.0 and np.unique(f107).size == 150


@pytest.mark.parametrize(
    ("table", "message"),
    [
        # 150 +- 8 x 20 reaches [-10, 310]: below the 60-sfu limit of NRLMSIS
        ({"f107": {"distribution": "normal", "sigma": 20.0}},
         r"dispersions.f107: a normal distribution reaching \[-10, 310\] leaves the allowed range \[60, 400\] of "
         r"f107.*truncated_normal"),
        # bounds outside the domain: the schema's range of the input (a dict goes through it)
        ({"f107a": {"distribution": "uniform", "low": 50.0, "high": 200.0}},
         r"key 'dispersions.f107a.low': must be in \[60, 400\] sfu, got 50.0"),
        ({"ap": {"distribution": "truncated_normal", "sigma": 10.0, "low": 0.0, "high": 450.0}},
         r"key 'dispersions.ap.high': must be in \[0, 400\], got 450.0"),
    ],
)
def test_space_weather_outside_the_msis_ranges_is_refused(ariane, table, message):
    with pytest.raises(ValueError, match=message):
        parse_dispersions(table, ariane.nominal_inputs())


@pytest.mark.parametrize("scenario", ["marecs-a", "density-storm"])  # exponential; NRLMSIS daily table
def test_space_weather_needs_a_constant_index_nrlmsis_atmosphere(tmp_path, scenario):
    with pytest.raises(ValueError, match=r"disp.toml, line 1, key 'dispersions.ap': needs atmosphere.model = "
                                         r".nrlmsis. with constant indices"):
        _problem(tmp_path, {"ap": {"distribution": "uniform", "low": 5.0, "high": 30.0}}, 10, scenario=scenario)


def test_lognormal_ap_of_sigma_ln_half_is_cut_at_400(ariane):
    """Ap median 15, sigma_ln 0.5 reaches 15 e^4 = 819 > 400: accepted, cut at NRLMSIS's 400.

    References: the mass above 400 is scipy.stats.lognorm's survival function; the cut
    distribution's std is scipy.integrate.quad of x^2 times its density; the samples pass a
    Kolmogorov-Smirnov test against the cut CDF built from scipy.stats.lognorm.
    """
    from scipy import integrate, stats

    spec = parse_dispersions({"ap": {"distribution": "lognormal", "sigma_ln": 0.5}}, ariane.nominal_inputs())
    (name, ap), = spec.scalars
    assert name == "ap" and (ap.low, ap.high) == (0.0, 400.0)
    plain = stats.lognorm(s=0.5, scale=15.0)
    assert ap.cut_mass() == pytest.approx(plain.sf(400.0), rel=1e-9) and ap.cut_mass() < 3e-11
    z = plain.cdf(400.0)
    m1 = integrate.quad(lambda x: x * plain.pdf(x) / z, 0.0, 400.0, points=[15.0], limit=200)[0]
    m2 = integrate.quad(lambda x: x * x * plain.pdf(x) / z, 0.0, 400.0, points=[15.0], limit=200)[0]
    assert ap.std == pytest.approx(np.sqrt(m2 - m1 * m1), rel=1e-9)
    x = ap.sample(20000, np.random.default_rng(3))
    assert x.max() <= 400.0 and x.min() > 0.0
    assert stats.kstest(x, lambda v: np.minimum(plain.cdf(v) / z, 1.0)).pvalue > 1e-3
    # a plain log-normal (inside the domain) is drawn from normals as before, bit for bit
    (_, small), = parse_dispersions({"ap": {"distribution": "lognormal", "sigma_ln": 0.3}},
                                    ariane.nominal_inputs()).scalars
    assert not small.truncated and "high" not in parse_dispersions(
        {"ap": {"distribution": "lognormal", "sigma_ln": 0.3}}, ariane.nominal_inputs()).as_dict()["ap"]
    np.testing.assert_array_equal(small.sample(5, np.random.default_rng(1)),
                                  15.0 * np.exp(0.3 * np.random.default_rng(1).standard_normal(5)))


def test_lognormal_ap_run_and_a_wide_one_refused(tmp_path, ariane):
    out = run_in_memory(_problem(tmp_path, {"ap": {"distribution": "lognormal", "sigma_ln": 0.5}}, 40))
    assert np.isfinite(out["outputs/z_final"]).all()
    assert out["inputs/ap"].max() <= 400.0 and np.unique(out["inputs/ap"]).size == 40
    # sigma_ln 2: 5 % of the mass above 400, more than LOGNORMAL_CUT_MAX = 1e-3
    with pytest.raises(ValueError, match=r"^dispersions.ap: a lognormal distribution of median 15 and sigma_ln 2 "
                                         r"puts 0.05 of its probability outside the allowed range \[0, 400\] of ap"):
        parse_dispersions({"ap": {"distribution": "lognormal", "sigma_ln": 2.0}}, ariane.nominal_inputs())


def test_the_index_table_serves_shared_orbits_and_the_perigee_tables_dispersed_ones(ariane):
    inputs = _inputs(ariane, 3, f107=[70.0, 150.0, 250.0])
    references = functools.cache(ariane.reference_perigees)
    assert ariane._atmosphere(inputs, slice(0, 3), references).member_indices == "table"
    inputs["raan"] = inputs["raan"] + np.radians([0.0, 0.0, 0.1])  # SI: rad
    # one member off the nominal orbit: every member of the call on the perigee tables (a lone member
    # would share its orbit), whose fallback is direct
    atm = ariane._atmosphere(inputs, slice(0, 3), references)
    assert isinstance(atm, PerigeeTableAtmosphere) and atm.atmosphere.member_indices == "direct"
    assert ariane._atmosphere(inputs, slice(0, 2), references).member_indices == "table"
    # the references: the nominal orbit's perigees, one more than the passes
    refs = references()
    assert refs.epoch.size == REVS + 1
    assert np.all(np.abs(refs.altitude - ariane.nominal_inputs()["perigee_altitude"]) < 5e3)


def _runs(ariane, inputs, n):
    """attitude_change of ``inputs`` with the scenario's atmosphere and with direct MSIS calls."""
    setup = ariane.setup
    direct_atm = dataclasses.replace(setup.model.atmosphere, member_indices="direct")
    direct = dataclasses.replace(ariane, setup=dataclasses.replace(
        setup, model=dataclasses.replace(setup.model, atmosphere=direct_atm)))
    runs = [m.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[n])
            for m in (ariane, direct)]
    return (r["attitude_change"] for r in runs)


def test_index_table_run_is_the_direct_run_within_its_error(ariane):
    """Attitude change with the table within 0.5 % of the direct calls' (the density's error, <= 0.17 %)."""
    rng = np.random.default_rng(11)
    n = 24
    inputs = _inputs(ariane, n, f107=rng.uniform(80.0, 250.0, n), f107a=rng.uniform(100.0, 200.0, n),
                     ap=rng.uniform(2.0, 60.0, n))
    change_t, change_d = _runs(ariane, inputs, n)
    assert np.max(np.abs(change_t / change_d - 1.0)) <= 5e-3
    assert not np.array_equal(change_t, change_d)  # the table really served the first run


@pytest.mark.parametrize("space_weather", [True, False], ids=["dispersed-indices", "nominal-indices"])
def test_perigee_tables_run_is_the_direct_run_within_their_error(ariane, space_weather):
    """Dispersed orbits and indices: attitude change within 0.5 % of direct calls' (the densities' bound)."""
    rng = np.random.default_rng(12)
    n = 24
    nominal = ariane.nominal_inputs()
    indices = dict(f107=rng.uniform(90.0, 250.0, n), f107a=rng.uniform(110.0, 200.0, n), ap=rng.uniform(4.0, 60.0, n))
    inputs = _inputs(ariane, n, **(indices if space_weather else {}),
                     perigee_altitude=nominal["perigee_altitude"] + rng.normal(0, 2e3, n),
                     apogee_altitude=nominal["apogee_altitude"] + rng.normal(0, 3e4, n),
                     raan=nominal["raan"] + np.radians(rng.normal(0, 0.1, n)))
    change_t, change_d = _runs(ariane, inputs, n)
    assert np.max(np.abs(change_t / change_d - 1.0)) <= 5e-3
    assert not np.array_equal(change_t, change_d)  # the tables really served the first run


def test_member_indices_key_is_checked_with_its_line():
    from importlib import resources

    from gtoattitude.scenarios.loader import parse_scenario
    from gtoattitude.scenarios.schema import ScenarioError

    text = resources.files("gtoattitude.scenarios.builtin").joinpath("gto-ariane.toml").read_text()
    text = text.replace("version = 2.1\n", 'version = 2.1\nmember_indices = "grid"\n')
    line = text.splitlines().index('member_indices = "grid"') + 1
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line}, key 'atmosphere.member_indices': must be one of "
                                            r"'table', 'direct', got 'grid'"):
        parse_scenario(text, "x.toml")


@pytest.mark.slow  # worker processes; the chunk-size and member-subset identities stay in the fast loop
def test_index_table_run_is_the_same_in_local_processes(tmp_path):
    """The index table holds no state between calls: two worker processes give the in-process numbers."""
    from gtoattitude.montecarlo.engines import ProcessEngine

    table = dict(SPACE_WEATHER, initial_attitude={"sigma_deg": 0.05})
    here = run_in_memory(_problem(tmp_path, table, 96, block_size=32, chunk=32))
    with ProcessEngine(2) as engine:
        there = run_in_memory(_problem(tmp_path, table, 96, block_size=32, chunk=64), engine=engine)
    for key in here:
        np.testing.assert_array_equal(here[key], there[key], err_msg=key)
