"""The ``[[manoeuvre]]`` chain a ``propagate`` run flies: the moves, the impulses and the run file's attributes.

The sequences are the nominal ones of ``plan`` and ``montecarlo`` (``operations.nominal_manoeuvres``,
from the scenario's records and the ``ScenarioSetup`` the run already built); with a mass
(``commands.manoeuvre_mass``) each entry carries the impulse of its pulses for the orbit
(``propellant.manoeuvre_impulses``).  For a transfer campaign (:func:`campaign_run_chain`) they
are the chain ``plan`` pushes its nominal campaign with (``closed_loop.pushed_chain``), flown
open loop: a trim after a ``[[determination]]`` flies its nominal commands, where ``plan``
plans it member by member from each member's determined axis.  Angles in the attributes are
degrees, as the run file's layout (docs/hdf5-layout.md) has them; epochs UTC.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..models.vectors import radec_from_unit
from .commands import manoeuvre_mass
from .propellant import PropellantBudget, manoeuvre_impulses, propellant_budget


@dataclass(frozen=True, slots=True)
class ManoeuvreChain:
    """The chain of a run (empty without ``[[manoeuvre]]``).

    Attributes
    ----------
    stages : tuple of (int, callable, (datetime64, ndarray (3,)) or None)
        ``(apogee, move, impulse)`` per manoeuvre, as ``scenarios.build.propagate_chunks`` takes them.
    attrs : dict
        The run file's root attributes of the chain (one entry per manoeuvre).
    plans : tuple of ManoeuvrePlan
    budget : PropellantBudget or None
    """

    stages: tuple = ()
    attrs: dict = field(default_factory=dict)
    plans: tuple = ()
    budget: PropellantBudget | None = None


def run_chain(scenario, setup) -> ManoeuvreChain:
    """The nominal ``[[manoeuvre]]`` chain of ``scenario`` for a run of ``setup`` (its ``n_revolutions``).

    Raises
    ------
    ValueError
        A manoeuvre at or beyond the run's last pass (``setup.n_revolutions``, which a
        ``--revolutions`` may have shortened below the scenario's own ``propagation.revolutions``).
    """
    if not scenario.manoeuvres:
        return ManoeuvreChain()
    from .operations import nominal_manoeuvres  # scipy.stats with it: only when there is a chain

    _check_apogees(scenario, setup)
    return _chain(scenario, nominal_manoeuvres(scenario, setup))


def campaign_run_chain(scenario, setup, campaign) -> tuple:
    """(the chain, the nominal ``campaign.FlownCampaign``) a ``propagate`` of the campaign ``campaign`` flies.

    The chain (empty without ``[[manoeuvre]]``) and the campaign are ``plan``'s
    (``closed_loop.pushed_chain``): the burns solved on the orbit the chain's pulses push, with the
    mass they leave; the budget counts the burns' propellant too.  Raises as :func:`run_chain`.
    """
    from .campaign import plan_campaign

    if not scenario.manoeuvres:
        return ManoeuvreChain(), plan_campaign(campaign, setup)
    from .closed_loop import pushed_chain
    from .operations import planned_moves

    _check_apogees(scenario, setup)
    plans, nominal = pushed_chain(scenario, setup, campaign)
    return _chain(scenario, planned_moves(plans), nominal.records), nominal


def _check_apogees(scenario, setup) -> None:
    n_revolutions = setup.n_revolutions
    for k, table in enumerate(scenario.manoeuvres):
        if table.apogee >= n_revolutions:
            raise ValueError(f"{scenario.where(f'manoeuvre[{k}].apogee')}: apogee {table.apogee} lies at or beyond "
                             f"the end of the run (revolutions = {n_revolutions}); the manoeuvre needs revolutions "
                             f">= {table.apogee + 1}")


def _chain(scenario, chain, burns=()) -> ManoeuvreChain:
    """The run's chain of the planned ``(plan, move)`` pairs ``chain``; ``burns`` the campaign's ``BurnRecord``s."""
    plans = tuple(m for m, _ in chain)
    impulses = manoeuvre_impulses(plans, manoeuvre_mass(scenario.records)) or (None,) * len(chain)
    ends = [radec_from_unit(m.sequence.axes[-1]) for m in plans]
    attrs = {"manoeuvre_apogee": np.array([m.event.apogee for m in plans]),
             "manoeuvre_path": [m.sequence.path for m in plans],
             "manoeuvre_n_pulses": np.array([m.sequence.n_pulses for m in plans]),
             "manoeuvre_delta_z_deg": np.degrees([m.sequence.length for m in plans]),
             "manoeuvre_end_ra_deg": np.degrees([ra for ra, _ in ends]),
             "manoeuvre_end_dec_deg": np.degrees([dec for _, dec in ends]),
             "manoeuvre_epoch": [str(np.datetime_as_string(m.epoch, unit="ms")) for m in plans],
             "manoeuvre_propellant_kg": np.array([m.sequence.propellant for m in plans])}
    budget = propellant_budget(plans, burns, scenario.records)
    attrs["propellant_total_kg"] = budget.total
    if budget.margin is not None:
        attrs["propellant_margin_kg"] = budget.margin
    if impulses[0] is not None:  # a mass is known: the pulses' Delta v is applied to the orbit
        attrs["manoeuvre_delta_v_m_s"] = np.array([dv for _, dv in impulses])
        attrs["manoeuvre_impulse_epoch"] = [str(np.datetime_as_string(t, unit="ns")) for t, _ in impulses]
    stages = tuple((m.event.apogee, move, impulse) for (m, move), impulse in zip(chain, impulses))
    return ManoeuvreChain(stages, attrs, plans, budget)
