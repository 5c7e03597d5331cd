"""The campaign plan's Monte Carlo (firing/campaign_plan.py) on spinner-leop, against independent checks."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.constants import DEG, G0, MU_EARTH
from gtoattitude.firing.campaign import fly_on_members
from gtoattitude.firing import campaign_plan
from gtoattitude.firing.campaign_plan import BurnErrors, burn_statistics, plan_campaign_montecarlo
from gtoattitude.firing.retarget import Retargeting
from gtoattitude.models.engine import EngineModel
from gtoattitude.montecarlo.sampling import attitude_offset_of
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.store.campaign_file import read_campaign_plan
from gtoattitude.store.kinds import result_kind


def test_with_every_error_zero_each_member_is_the_nominal(leop):
    scenario, setup, campaign, nominal = leop
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=3, seed=5, errors=BurnErrors(),
                                  nominal=nominal, retargeting=Retargeting())  # closed loop, exact determination
    for rec, burn in zip(nominal.records, mc.burns, strict=True):
        assert np.max(np.abs(burn.osculating.a - rec.osculating.a)) < 1e-3  # m
        assert np.max(np.abs(burn.osculating.e - rec.osculating.e)) < 1e-12
        assert np.max(np.abs(burn.osculating.i - rec.osculating.i)) < 1e-12
        assert np.max(np.abs(burn.mean.a - rec.mean.a)) < 1e-3
        # closed loop: burns 2 and 3 are re-planned, their command rebuilt from (yaw, duration) in the member's
        # local frame, which round-off alone moves from the nominal
        assert np.allclose(burn.direction, rec.direction, atol=1e-13, rtol=0)
        assert np.max(burn.miss) < 1e-6  # the nominal command meets the target at once
        assert np.allclose(burn.mass_after, rec.mass_after, atol=1e-9, rtol=0)
        assert np.allclose(burn.delta_v, rec.delta_v, atol=1e-9, rtol=0)
    stats = burn_statistics(mc)
    assert stats[-1]["orbit"]["perigee_altitude_km"]["sigma"] < 1e-6
    assert stats[0]["pointing_cone_deg"] < 1e-6


def _chain(setup, campaign, nominal, scales) -> np.ndarray:
    """Mean semi-major axis after each burn (m), the burns flown by fly_on_members with thrust x scales[j].

    An independent chain: the revolution loop and the campaign's own one-member burn
    (``fly_on_members`` with an engine of that thrust and the nominal Isp), the mass carried here.
    """
    state, done, mass, out = setup.initial_state(1), 0, campaign.mass.wet_mass, []
    model = dataclasses.replace(setup.model, variability=None)
    for rec, s in zip(nominal.records, scales, strict=True):
        state = propagate_ensemble(state, model, n_revolutions=rec.passes_before - done,
                                   rng=np.random.default_rng(0)).final
        done = rec.passes_before
        engine = EngineModel(campaign.engine.thrust * s, campaign.engine.isp)
        state = fly_on_members(state, dataclasses.replace(rec, mass_before=mass), engine, model)
        mass -= float(engine.propellant(rec.duration))
        out.append(float(state.elements.a[0]))
    return np.array(out)


def test_thrust_error_alone_gives_the_linear_dispersion(leop):
    """Each member's semi-major axis after each burn against sum_j (da/ds_j) (s_j - 1) (finite differences).

    The derivatives come from the chain of ``_chain`` (thrust of burn j times 1 + 1e-3).  With
    0.3 % thrust errors the second-order terms are 0.2 %, 0.3 % and 3.5 % of the deviations after
    burns 1, 2, 3 (measured; 0.7, 1.0 and 13 % at 1 %: they scale with sigma, as second-order
    terms do; the last burn's ignition lies off the member's apogee by the period change the
    earlier errors made).  (The final perigee height
    of the near-circular orbit is not linear in the errors: a(1 - |e|) has a corner at e = 0.)
    The reported drift-rate sigma is checked against d(drift)/da = -3/2 n / a times sigma_a.
    """
    scenario, setup, campaign, nominal = leop
    sigma, h, n = 0.003, 1e-3, 48
    base = _chain(setup, campaign, nominal, [1.0, 1.0, 1.0])
    assert np.allclose(base, [float(r.mean.a) for r in nominal.records], atol=1.0, rtol=0)  # the chain is the nominal
    slopes = np.array([(_chain(setup, campaign, nominal, [1.0 + h * (k == j) for k in range(3)]) - base) / h
                       for j in range(3)])  # slopes[j, b]: d a_after_burn_b / d s_j
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=n, seed=11,
                                  errors=BurnErrors(thrust=sigma), nominal=nominal,
                                  retargeting=Retargeting(closed_loop=False))  # the commanded burns' chain
    # the thrust factors the members flew: the first draws of the input stream (no scenario dispersions)
    stream = np.random.default_rng(np.random.SeedSequence(11, spawn_key=(campaign_plan.INPUT_STREAM,)))
    scales = 1.0 + sigma * stream.standard_normal((3, n))
    for b in range(3):
        dev = np.asarray(mc.burns[b].mean.a) - base[b]
        predicted = slopes[:, b] @ (scales - 1.0)
        rms = np.sqrt(np.mean(dev**2))
        assert rms > 1e4  # m: 0.3 % of thrust moves a by tens of km
        assert np.sqrt(np.mean((dev - predicted) ** 2)) < (0.005, 0.006, 0.05)[b] * rms
    # burn 1 flies from the wet mass for everyone: Delta v = g0 Isp ln(m0 / (m0 - s mdot T)), member by member
    rec, m0 = nominal.records[0], campaign.mass.wet_mass
    exact = G0 * campaign.engine.isp * np.log(m0 / (m0 - scales[0] * campaign.engine.steady_mass_flow * rec.duration))
    assert np.allclose(mc.burns[0].delta_v, exact, rtol=1e-12, atol=0)
    final = burn_statistics(mc)[-1]["orbit"]["drift_deg_per_day"]
    a = base[-1]
    rate = 1.5 * np.sqrt(MU_EARTH / a**3) / a * np.degrees(1.0) * 86400.0  # deg/day per m
    assert final["sigma"] == pytest.approx(rate * np.std(np.asarray(mc.burns[-1].mean.a), ddof=1), rel=0.02)


@pytest.mark.slow  # 400 members through three burns
def test_pointing_error_alone_gives_the_rayleigh_cone(leop):
    """99 % cone of a circular normal error of sigma per axis: sigma sqrt(-2 ln 0.01) = 3.035 sigma."""
    scenario, setup, campaign, nominal = leop
    sigma = 0.2 * DEG
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=400, seed=3,
                                  errors=BurnErrors(pointing=sigma), nominal=nominal,
                                  retargeting=Retargeting(closed_loop=False))  # the commanded durations
    for row in burn_statistics(mc):
        assert row["pointing_cone_deg"] == pytest.approx(0.2 * np.sqrt(-2.0 * np.log(0.01)), rel=0.12)
        assert row["pointing_sigma_deg"][0] == pytest.approx(0.2, rel=0.15)
        # the previous burn's pointing error is not carried; nothing else disperses the axis here
        assert row["axis_cone_deg"] < 1e-3
        assert row["delta_v"]["sigma"] < 1e-6  # m/s: pointing does not change |Delta v|


def test_plan_prints_stores_and_exports_the_campaign(tmp_path, capsys, leop, monkeypatch, serve_solve):
    nominal = leop[3]
    served = serve_solve(monkeypatch, leop)  # the nominal campaign: the session's solve of spinner-leop (conftest)
    out, table, report = tmp_path / "p.h5", tmp_path / "b.csv", tmp_path / "r.txt"
    products = tmp_path / "ccsds"
    products.mkdir()
    # 8 members: what is printed, stored and exported, not the sample size, is tested
    assert main(["plan", "spinner-leop", "--samples", "8", "--seed", "2", "-o", str(out), "--burns-csv", str(table),
                 "--report", str(report), "--plots", str(tmp_path / "pl"), "--ccsds-dir", str(products)]) == 0
    assert len(served) == 1
    text = capsys.readouterr().out
    for needle in ("3 apogee-engine burns, Monte Carlo of 8 members", "thrust 1 %, Isp 0.3 %, pointing 0.2 deg",
                   "pointing budget at ignition", "orbit after burn 3 (the final orbit of the campaign)",
                   "drift deg/day", nominal.records[0].as_row()["ignition_utc"],
                   "final orbit of the campaign (after burn 3; closed loop: burns 2, 3 re-targeted",
                   "orbit determined to 1000 m and 0.1 m/s per axis", "closed 1 sigma",
                   f"wrote {report}\n", f"wrote {table}\n", f"wrote {products / 'campaign.opm'}\n"):
        assert needle in text
    assert (tmp_path / "pl_campaign_orbit.png").stat().st_size > 0
    with open(table, newline="") as fh:
        rows = list(csv.DictReader(fh))
    # the one burn-list layout of store/csv_tables (as the single firing's): "name [unit]" headers
    assert list(rows[0])[:4] == ["burn [-]", "ignition [UTC]", "cutoff [UTC]", "duration [s]"]
    assert [r["ignition [UTC]"][:23] for r in rows] == [rec.as_row()["ignition_utc"] for rec in nominal.records]
    assert [float(r["duration [s]"]) for r in rows] == pytest.approx([rec.duration for rec in nominal.records],
                                                                      abs=1e-6)
    for r, rec in zip(rows, nominal.records, strict=True):
        row = rec.as_row()
        for column, key in (("perigee_altitude_after [km]", "perigee_altitude_km"),
                            ("inclination_after [deg]", "inclination_deg"), ("mass_after [kg]", "mass_after_kg"),
                            ("arc_loss_delta_v [m/s]", "arc_loss_delta_v_m_s"), ("propellant [kg]", "propellant_kg")):
            assert float(r[column]) == pytest.approx(row[key], abs=1e-9)
    assert (products / "burns.csv").read_text() == table.read_text()
    opm = (products / "campaign.opm").read_text()
    ignitions = [line.split("=")[1].strip() for line in opm.splitlines() if line.startswith("MAN_EPOCH_IGNITION")]
    assert [t[:23] for t in ignitions] == [rec.as_row()["ignition_utc"] for rec in nominal.records]
    durations = [float(line.split("=")[1].split()[0]) for line in opm.splitlines() if line.startswith("MAN_DURATION")]
    assert durations == pytest.approx([rec.duration for rec in nominal.records], abs=1e-9)
    assert result_kind(out) == "campaign"
    stored = read_campaign_plan(out)
    assert [len(m["perigee_altitude_km"]) for m in stored.members] == [8, 8, 8]
    # the final orbit closed loop (the budget's last row) and open loop
    assert [row["loop"] for row in stored.final] == ["closed", "open"]
    assert stored.final[0]["perigee_altitude_km_sigma"] == pytest.approx(stored.budget[-1]["perigee_altitude_km_sigma"])
    assert stored.header["closed_loop"] == 1 and stored.header["od_velocity_sigma_m_s"] == 0.1
    assert main(["summary", str(out)]) == 0
    summary = capsys.readouterr().out
    assert summary.strip() == report.read_text().split("\nwrote ")[0].strip()  # the same plan, from the file alone
    assert main(["plot", str(out), "-o", str(tmp_path / "plots"), "--quiet"]) == 0
    assert (tmp_path / "plots" / "p_campaign_orbit.png").exists()


def test_without_engine_sigmas_the_campaign_has_no_dispersion(tmp_path, capsys):
    """spinner-leop-fixed gives no [engine] sigmas (schema defaults 0) and no [dispersions]: every sigma is 0."""
    assert main(["plan", "spinner-leop-fixed", "--samples", "4", "-o", str(tmp_path / "p.h5"), "--quiet"]) == 0
    stored = read_campaign_plan(tmp_path / "p.h5")
    assert stored.header["dispersed"] == ""
    for row in stored.budget:
        assert row["pointing_cone_deg"] < 1e-6 and row["delta_v_sigma_m_s"] < 1e-9
        assert row["perigee_altitude_km_sigma"] < 1e-6


def test_an_initial_attitude_error_is_carried_into_the_first_burn_only(leop):
    """0.1 deg per axis at the epoch: the first burn flies it (the epoch's axis is its attitude); the later ones
    are planned from the attitude determined after the previous burn, and nothing disperses the drift between
    (no air above 1000 km), so they carry ~0."""
    scenario, setup, campaign, nominal = leop
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=300, seed=4, nominal=nominal,
                                  errors=BurnErrors(),
                                  dispersions={"initial_attitude": {"distribution": "normal", "sigma_deg": 0.1}})
    assert mc.dispersed == ("initial_attitude",)
    first = mc.burns[0]
    flown = attitude_offset_of(nominal.records[0].direction, first.direction)
    assert np.max(np.abs(flown - first.carried)) < 1e-12  # rad: the thrust direction is the carried offset
    stats = burn_statistics(mc)
    # three passes of FMF kicks and torques map a 0.1-deg offset nearly unchanged (sampling error of 300: ~6 %)
    assert np.sqrt(np.mean(np.square(stats[0]["axis_sigma_deg"]))) == pytest.approx(0.1, rel=0.12)
    assert stats[1]["axis_cone_deg"] < 1e-4 and stats[2]["axis_cone_deg"] < 1e-4
