"""The campaign as ``plan`` and ``montecarlo`` fly it: the ``[[manoeuvre]]`` chain to the first burn, then the burns.

A scenario with ``[[apogee_burn]]`` tables is flown by :func:`run_campaign`:

* with a ``[[manoeuvre]]`` chain, the nominal campaign on the orbit the chain's pulses push
  (``closed_loop.pushed_campaign``), the chain's Monte Carlo (``closed_loop.campaign_chain``: closed
  loop through its determinations) and the campaign's members flown through the burns from the
  chain's members' axes at the first ignition (``campaign_plan.plan_campaign_montecarlo(first_axes=)``);
* with an estimate (``handoff.AttitudeEstimate``, ``plan --initial-from``), the same from the chain
  restarted at it (``firing/chain_restart.py``);
* else the campaign Monte Carlo from the epoch.

:func:`run_tables` gives the plan file's tables (``store.campaign_file``): the campaign's, the
chain's budget and determinations, and the estimate's attributes (``plan_file.estimate_attributes``,
the single-firing plan file's).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .campaign_plan import CampaignMonteCarlo, campaign_tables, plan_campaign_montecarlo
from .closed_loop import ClosedLoopChain, campaign_chain, chain_rows, determination_rows, pushed_campaign
from .handoff import AttitudeEstimate


@dataclass(frozen=True, slots=True)
class CampaignRun:
    """The members flown through the burns (``mc``), the chain to the first burn (None without one) and the
    estimate the chain restarted from (None: from the epoch)."""

    mc: CampaignMonteCarlo
    chain: ClosedLoopChain | None
    estimate: AttitudeEstimate | None = None

    @property
    def manoeuvres_to_fly(self) -> tuple:
        """The chain's manoeuvre plans still to fly: all of them, or those starting after the estimate (the ones
        before it are history)."""
        if self.chain is None:
            return ()
        if self.estimate is None:
            return tuple(self.chain.plans)
        t = np.datetime64(self.estimate.epoch, "ns")
        return tuple(p for p in self.chain.plans if np.datetime64(p.epoch, "ns") >= t)

    @property
    def determinations_to_come(self) -> tuple:
        """The chain's determinations (``closed_loop.DeterminationEvent``) still ahead: all, or those the restart kept."""
        return () if self.chain is None else tuple(self.chain.determinations)


def members_to_fly(scenario, n_members: int, estimate=None) -> int:
    """Members :func:`run_campaign` flies in all: the chain's closed and open loops (when it flies one), the burns."""
    return n_members * (3 if scenario.manoeuvres or estimate is not None else 1)


def run_campaign(scenario, setup, campaign, *, n_members: int, seed: int | None, dispersions=None, estimate=None,
                 progress=None) -> CampaignRun:
    """Fly the campaign of ``scenario`` (module docstring): ``n_members`` members, ``seed`` (None: fresh entropy).

    ``dispersions`` a ``--dispersions`` file's record (default the scenario's); ``estimate`` restarts the
    chain (``chain_restart.restarted_chain``); ``progress(k)`` is called after each block of k members flown
    (:func:`members_to_fly` in all).
    """
    seed = int(np.random.SeedSequence().entropy % (2**63)) if seed is None else int(seed)
    chain, nominal, start = None, None, None
    if estimate is not None:
        from .chain_restart import restarted_chain

        start, nominal = restarted_chain(scenario, setup, campaign, estimate)
    elif scenario.manoeuvres:
        nominal = pushed_campaign(scenario, setup, campaign)
    if nominal is not None:
        chain = campaign_chain(scenario, setup, nominal, n_members=n_members, seed=seed, dispersions=dispersions,
                               progress=progress, start=start)
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=n_members, seed=seed, dispersions=dispersions,
                                  progress=progress, nominal=nominal, first_axes=None if chain is None else chain.axes)
    return CampaignRun(mc, chain, estimate)


def run_tables(run: CampaignRun, scenario):
    """The run as ``store.campaign_file.CampaignPlanTables``: with the chain's rows and the estimate's attributes."""
    from .plan_file import estimate_attributes

    tables = campaign_tables(run.mc, scenario)
    if run.chain is not None:
        tables = dataclasses.replace(tables, chain=chain_rows(run.chain),
                                     chain_determinations=determination_rows(run.chain))
    if run.estimate is not None:
        tables = dataclasses.replace(tables, header={**tables.header, **estimate_attributes(run.estimate)})
    return tables
