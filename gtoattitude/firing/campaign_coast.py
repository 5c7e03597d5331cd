"""The campaign Monte Carlo's members flown on after the last burn, to the scenario's revolution count.

``firing.campaign_plan.plan_campaign_montecarlo`` flies every member from the epoch to the last
burn's cut-off.  :func:`coast_after_burns` continues each member from its own post-burn state
with the revolution loop (``propagator/loop/revolutions.py``: FMF kick, torques, J2 + Sun + Moon
mean elements) until the loop has made ``[propagation] revolutions`` passes in all, as
``gtoattitude propagate`` continues after a burn (``firing.campaign.fly_campaign``):

* mean elements: those the member's last burn left (``MemberBurn.mean``: the osculating state at
  cut-off converted by ``luni_solar.osculating_to_mean``);
* spin axis: its thrust direction of that burn; H: its drawn angular momentum (the input draws of
  the Monte Carlo, drawn again from the same seed stream: ``SeedSequence(seed, spawn_key=
  (INPUT_STREAM,))``), kept through every burn;
* the loop's model after the last burn (``FlownCampaign.model``: the torques' inertia at the
  mass left), with the Monte Carlo's density variability;
* the density-variability state restarts at 0 (ln factor) and draws from new streams,
  ``SeedSequence(seed, spawn_key=(COAST_STREAM,))`` spawned by block of
  ``scenarios.build.BLOCK_MEMBERS`` members (the streams of the burns' arcs are not carried
  over); above ``pass_geometry.AIRLESS_ALTITUDE`` (1000 km), where the burns put the perigee,
  the loop has no air and this changes nothing;
* the members' status after the last burn (a member stopped before it stays stopped).

The nominal member is ``FlownCampaign.state`` flown on with the nominal model (no variability).
The orbit at the end is reported as after a burn (``campaign_plan.orbit_quantities``):
osculating hp, ha, i and node of each member's final mean elements (``ephemeris.
osculating_elements``, EME2000, at the member's epoch after its last pass) and the drift rate of
the mean ones.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..propagator.ephemeris import osculating_elements
from ..propagator.loop.revolutions import propagate_ensemble
from ..propagator.loop.state import ACTIVE, EnsembleState
from ..propagator.orbit.kepler import KeplerElements
from ..scenarios.build import BLOCK_MEMBERS
from .campaign_plan import (
    INPUT_STREAM,
    QUANTILE,
    SIGMA_KEYS,
    BurnErrors,
    CampaignMonteCarlo,
    scenario_draws,
    orbit_quantities,
)

COAST_STREAM = 2**31 - 2
"""Spawn key of the density-variability streams after the last burn (module notes)."""


@dataclass(frozen=True, slots=True)
class CampaignCoast:
    """The members at the end of the run, after the last burn.

    Parameters
    ----------
    passes : int
        Loop passes of the whole run (the scenario's revolutions).
    after_burns : int
        Passes flown after the last burn.
    nominal : (KeplerElements, KeplerElements)
        The nominal member's (osculating, mean) elements at the end, shape (1,).
    osculating, mean : KeplerElements, shape (N,)
        Every member's at the end (EME2000; epochs UTC, each member's own).
    status : ndarray (N,) int
        Status codes at the end (``propagator.loop.state.STATUS``).
    """

    passes: int
    after_burns: int
    nominal: tuple
    osculating: KeplerElements
    mean: KeplerElements
    status: np.ndarray


def _coast_generators(seed: int, n_members: int) -> list[np.random.Generator]:
    n_blocks = max(1, -(-n_members // BLOCK_MEMBERS))
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed, spawn_key=(COAST_STREAM,)).spawn(n_blocks)]


def coast_after_burns(mc: CampaignMonteCarlo, setup, scenario, *, dispersions=None) -> CampaignCoast | None:
    """Fly the members of ``mc`` on from their last burn to ``setup.n_revolutions`` passes (module notes).

    ``dispersions``: the table that replaced the scenario's ``[dispersions]`` in the Monte Carlo.
    None when the run ends at or before the last burn's pass.
    """
    last = mc.nominal.records[-1]
    todo = int(setup.n_revolutions) - int(last.passes_before)
    if todo <= 0:
        return None
    n, burn = mc.n_members, mc.burns[-1]
    errors = mc.errors if isinstance(mc.errors, BurnErrors) else BurnErrors.from_scenario(scenario)
    stream = np.random.default_rng(np.random.SeedSequence(mc.seed, spawn_key=(INPUT_STREAM,)))
    draws, spec, _, _ = scenario_draws(scenario, setup, n, len(mc.nominal.records), errors, stream, dispersions)
    state = EnsembleState(burn.mean, burn.direction, draws.angular_momentum, np.zeros(n),
                          np.full(n, int(last.passes_before)), np.asarray(mc.status))
    model = dataclasses.replace(mc.nominal.model, variability=spec.variability or setup.model.variability)
    final = propagate_ensemble(state, model, n_revolutions=todo, rng=_coast_generators(mc.seed, n),
                               end_epoch=setup.end_epoch, record=("status",), rng_block=BLOCK_MEMBERS).final
    nominal = propagate_ensemble(mc.nominal.state, mc.nominal.model, n_revolutions=todo,
                                 rng=np.random.default_rng(0), end_epoch=setup.end_epoch, record=("status",)).final
    return CampaignCoast(int(setup.n_revolutions), todo,
                         (osculating_elements(nominal.elements, mc.nominal.model), nominal.elements),
                         osculating_elements(final.elements, model), final.elements, np.asarray(final.status))


def coast_tables(coast: CampaignCoast) -> tuple[dict, dict[str, np.ndarray]]:
    """(one row of statistics, the members' columns) of the orbit at the end, edge units.

    The row: ``passes``, ``after_burns``, ``n_completed``, ``end_utc`` (the nominal member's
    epoch after its last pass) and ``<quantity>_{nominal,mean,sigma,p99}`` of
    ``campaign_plan.orbit_quantities`` over the members still active (node modulo 360 deg about
    the nominal, as after a burn); the columns the members' quantities and ``status``.
    """
    from ..store.ccsds import utc

    ok = coast.status == ACTIVE
    nominal = {k: float(np.ravel(v)[0]) for k, v in orbit_quantities(*coast.nominal).items()}
    members = orbit_quantities(coast.osculating, coast.mean)
    row = {"passes": coast.passes, "after_burns": coast.after_burns, "n_completed": int(ok.sum()),
           "end_utc": utc(np.ravel(coast.nominal[1].epoch)[0])}
    for key, values in members.items():
        x = np.asarray(values, dtype=float)[ok]
        if key == "raan_deg":
            x = nominal[key] + np.mod(x - nominal[key] + 180.0, 360.0) - 180.0
        stats = {"nominal": nominal[key], "mean": np.nan, "sigma": np.nan, "p99": np.nan}
        if len(x) >= 2:
            stats.update(mean=float(np.mean(x)), sigma=float(np.std(x, ddof=1)),
                         p99=float(np.quantile(np.abs(x - nominal[key]), QUANTILE)))
        row.update({f"{key}_{s}": stats[s] for s in SIGMA_KEYS})
    columns = {k: np.asarray(v, dtype=float) for k, v in members.items()}
    columns["status"] = coast.status.astype(float)
    return row, columns
