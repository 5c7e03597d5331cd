"""The campaign plan file (HDF5) of ``gtoattitude plan`` on a scenario with ``[[apogee_burn]]`` tables.

Layout::

    /                       attrs: format, format_version, and the header (scenario_name,
                            scenario_text, seed, n_members, the burn errors, the dispersed and
                            the not-dispersed inputs), as given; ``plan --initial-from``: the
                            estimate's ``estimate_epoch``, ``estimate_source``, ``estimate_scale_factor``,
                            ``estimate_scale_factor_sigma``, ``estimate_spin_axis`` (3,) and
                            ``estimate_covariance`` (2, 2) rad^2 (``firing.plan_file.estimate_attributes``)
    /burns/<key>            (n_burns,)   the nominal burns, one dataset a column of
                                         ``firing.campaign.BurnRecord.as_row`` (edge units in the name)
    /budget/<key>           (n_burns,)   the per-burn dispersion rows (``firing.campaign_plan.budget_rows``)
    /members/<k>/<key>      (n_members,) burn k's member values (edge units in the name)
    /final/<key>            (n_loops,)   the final orbit's dispersion, one row a loop ("closed", then
                                         "open" when the plan flew both; ``firing.campaign_plan.final_rows``)
    /constraints/<key>      (n_checks,)  one row a check of a burn's window (``firing.campaign_constraints.
                                         constraint_rows``: event, window, check, worst value and when, the
                                         allowed band, decides, ok, the violated interval); absent when not
                                         evaluated
    /admissible/<key>       (n_no_go,)   one row a NO-GO burn: its nearest admissible axis, offset and cost
                                         (``firing.campaign_constraints.admissible_rows``); absent when every
                                         burn is GO
    /coast/<key>            (1,)         ``montecarlo`` only: the orbit at the end of the run, the members flown
                                         on after the last burn (``firing.campaign_coast.coast_tables``:
                                         passes, after_burns, n_completed, end_utc, <quantity>_{nominal,mean,
                                         sigma,p99}); absent when the run ends at the last burn
    /coast_members/<key>    (n_members,) the members' values at the end of the run (edge units in the name)
    /chain/<key>            (n_budgets,) ``plan`` with ``[[manoeuvre]]`` tables: the manoeuvre chain's budget at the
                                         first ignition, one row a budget (``firing.closed_loop.chain_rows``:
                                         loop "closed"/"open", method "monte carlo"/"linear", n_samples,
                                         cone_{50,99}_deg and their standard errors, penalty_{50,99}_m_s, the
                                         1-sigma major/minor, delta_v_m_s); absent without a chain
    /chain_determinations/<key> (n_det,) one row a ``[[determination]]`` of the chain
                                         (``firing.closed_loop.determination_rows``: apogee, start_h, end_h,
                                         sigma_major_deg, sigma_minor_deg); absent without one

Everything is stored in edge units (UTC strings, deg, km, kg, m/s), as the tables print it:
``gtoattitude summary`` reprints the plan from the file alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import h5py
import numpy as np

from .paths import atomic_hdf5

FORMAT = "gtoattitude-campaign-plan"
FORMAT_VERSION = 1


@dataclass(frozen=True, slots=True)
class CampaignPlanTables:
    """A campaign plan as stored: header attributes, burn rows, budget rows, member columns, final-orbit rows,
    constraint rows, the admissible-axis rows of the NO-GO burns, the orbit at the end of a ``montecarlo`` run
    (row and members), the ``[[manoeuvre]]`` chain's budget rows and its determinations' rows."""

    header: dict
    burns: list[dict]
    budget: list[dict]
    members: list[dict[str, np.ndarray]]
    final: list[dict] = field(default_factory=list)
    constraints: list[dict] = field(default_factory=list)
    admissible: list[dict] = field(default_factory=list)
    coast: dict = field(default_factory=dict)
    coast_members: dict = field(default_factory=dict)
    chain: list[dict] = field(default_factory=list)
    chain_determinations: list[dict] = field(default_factory=list)


def _columns(group, rows: list[dict]) -> None:
    for key in rows[0]:
        values = [row[key] for row in rows]
        if isinstance(values[0], str):
            group.create_dataset(key, data=np.array(values, dtype=h5py.string_dtype()))
        else:
            group.create_dataset(key, data=np.asarray(values))


def _rows(group) -> list[dict]:
    keys = list(group.attrs["order"])
    data = {k: group[k][()] for k in keys}
    n = len(data[keys[0]])

    def value(x):
        if isinstance(x, bytes):
            return x.decode()
        return x.item() if isinstance(x, np.generic) else x

    return [{k: value(data[k][j]) for k in keys} for j in range(n)]


def write_campaign_plan(path, tables: CampaignPlanTables, *, overwrite: bool) -> None:
    """Write ``tables`` to ``path`` atomically (``store.paths.atomic_hdf5``)."""
    with atomic_hdf5(path, overwrite=overwrite) as f:
        f.attrs["format"], f.attrs["format_version"] = FORMAT, FORMAT_VERSION
        for key, value in tables.header.items():
            f.attrs[key] = value
        for name, rows in (("burns", tables.burns), ("budget", tables.budget), ("final", tables.final),
                           ("constraints", tables.constraints), ("admissible", tables.admissible),
                           ("chain", tables.chain), ("chain_determinations", tables.chain_determinations)):
            if not rows:
                continue
            g = f.create_group(name)
            _columns(g, rows)
            g.attrs["order"] = list(rows[0])
        if tables.coast:
            g = f.create_group("coast")
            _columns(g, [tables.coast])
            g.attrs["order"] = list(tables.coast)
            g = f.create_group("coast_members")
            for key, values in tables.coast_members.items():
                g.create_dataset(key, data=np.asarray(values, dtype=float), compression="gzip")
        for k, columns in enumerate(tables.members):
            g = f.create_group(f"members/{k}")
            for key, values in columns.items():
                g.create_dataset(key, data=np.asarray(values, dtype=float), compression="gzip")


def read_campaign_plan(path) -> CampaignPlanTables:
    """The tables of a campaign plan file."""
    with h5py.File(path, "r") as f:
        header = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()
                  if k not in ("format", "format_version")}
        header = {k: (list(v) if isinstance(v, np.ndarray) and v.dtype.kind in "OSU" else v)
                  for k, v in header.items()}
        burns, budget = _rows(f["burns"]), _rows(f["budget"])
        final = _rows(f["final"]) if "final" in f else []
        members = [{key: g[key][()] for key in g} for g in (f["members"][str(k)] for k in range(len(burns)))]
        constraints = _rows(f["constraints"]) if "constraints" in f else []
        admissible = _rows(f["admissible"]) if "admissible" in f else []
        coast = _rows(f["coast"])[0] if "coast" in f else {}
        coast_members = {key: f["coast_members"][key][()] for key in f["coast_members"]} if "coast_members" in f else {}
        chain, determinations = (_rows(f[name]) if name in f else [] for name in ("chain", "chain_determinations"))
    return CampaignPlanTables(header, burns, budget, members, final, constraints, admissible, coast, coast_members,
                              chain, determinations)
