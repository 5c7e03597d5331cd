"""The campaign's ``[[apogee_burn]]`` chain as known events for the estimators (``estimation/manoeuvres.py``).

Each burn is the nominal campaign's (``campaign.plan_campaign``: the one ``gtoattitude propagate``
flies): ignition and cut-off, the commanded attitude, the mean and osculating elements at
cut-off, the inertia and the spin rate after it.  The telemetry simulator continues the truth
on that orbit with that inertia; the estimators take the same orbit as known.
Times: s from the scenario epoch (UTC); elements EME2000 (mean: the loop's J2 mean elements).
"""

from __future__ import annotations

import numpy as np

from ..estimation.manoeuvres import KnownBurn
from .campaign import parse_campaign, plan_campaign

_FIELDS = ("a", "e", "i", "raan", "argp", "mean_anomaly")


def _row(elements) -> np.ndarray:
    return np.array([float(np.asarray(getattr(elements, f)).reshape(-1)[0]) for f in _FIELDS])


def known_burns(scenario, plan=None) -> tuple[KnownBurn, ...]:
    """The scenario's burns as :class:`~gtoattitude.estimation.manoeuvres.KnownBurn` (empty without one).

    ``plan``: a ``campaign.FlownCampaign`` already solved for ``scenario`` (solved here when None).
    """
    campaign = parse_campaign(scenario)
    if campaign is None:
        return ()
    from ..scenarios.build import build_setup

    setup = build_setup(scenario)
    plan = plan_campaign(campaign, setup) if plan is None else plan
    epoch0 = np.datetime64(setup.elements.epoch, "ns")

    def seconds(t):
        return float((np.datetime64(t, "ns") - epoch0) / np.timedelta64(1, "s"))

    return tuple(KnownBurn(int(r.passes_before), seconds(r.ignition), seconds(r.cutoff), _row(r.mean),
                           _row(r.osculating), float(r.axial_inertia),
                           None if r.transverse_inertia is None else float(r.transverse_inertia), float(r.spin_rate),
                           r.direction) for r in plan.records)
