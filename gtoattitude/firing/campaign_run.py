"""The campaign as ``plan`` and ``montecarlo`` fly it: the ``[[manoeuvre]]`` chain to the first burn, then the burns.

A scenario with ``[[apogee_burn]]`` tables is flown by :func:`fly_campaign`:

* with a ``[[manoeuvre]]`` chain, the nominal campaign on the orbit the chain's pulses push
  (``closed_loop.pushed_campaign``), the chain's Monte Carlo (``closed_loop.campaign_chain``: closed
  loop through its determinations) and the campaign's members flown through the burns from the
  chain's members' axes at the first ignition (``campaign_plan.plan_campaign_montecarlo(first_axes=)``);
* else the campaign Monte Carlo from the epoch.

:func:`run_tables` gives the plan file's tables (``store.campaign_file``): the campaign's, the
chain's budget and determinations.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .campaign_plan import CampaignMonteCarlo, campaign_tables, plan_campaign_montecarlo
from .closed_loop import ClosedLoopChain, campaign_chain, chain_rows, determination_rows, pushed_campaign


@dataclass(frozen=True, slots=True)
class CampaignRun:
    """The members flown through the burns (``mc``) and the chain to the first burn (None without one)."""

    mc: CampaignMonteCarlo
    chain: ClosedLoopChain | None


def members_to_fly(scenario, n_members: int) -> int:
    """Members :func:`fly_campaign` flies in all: the chain's closed and open loops (when it flies one), the burns."""
    return n_members * (3 if scenario.manoeuvres else 1)


def fly_campaign(scenario, setup, campaign, *, n_members: int, seed: int | None, dispersions=None,
                 progress=None) -> CampaignRun:
    """Fly the campaign of ``scenario`` (module docstring): ``n_members`` members, ``seed`` (None: fresh entropy).

    ``dispersions`` a ``--dispersions`` file's record (default the scenario's); ``progress(k)`` is called after each block of k members flown
    (:func:`members_to_fly` in all).
    """
    seed = int(np.random.SeedSequence().entropy % (2**63)) if seed is None else int(seed)
    chain, nominal = None, None
    if scenario.manoeuvres:
        nominal = pushed_campaign(scenario, setup, campaign)
        chain = campaign_chain(scenario, setup, nominal, n_members=n_members, seed=seed, dispersions=dispersions,
                               progress=progress)
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=n_members, seed=seed, dispersions=dispersions,
                                  progress=progress, nominal=nominal, first_axes=None if chain is None else chain.axes)
    return CampaignRun(mc, chain)


def run_tables(run: CampaignRun, scenario):
    """The run as ``store.campaign_file.CampaignPlanTables``: with the chain's rows."""
    tables = campaign_tables(run.mc, scenario)
    if run.chain is not None:
        tables = dataclasses.replace(tables, chain=chain_rows(run.chain),
                                     chain_determinations=determination_rows(run.chain))
    return tables
