"""The per-burn table of a transfer campaign (``firing/campaign.py``), as ``gtoattitude propagate`` prints it.

It takes the rows of ``BurnRecord.as_row`` (UTC strings, deg, km, kg, m/s, rpm: an edge).  The
post-burn orbit is osculating at cut-off, EME2000; the arc loss is the finite burn minus the
impulsive one of the same Delta v at the burn's centre (``firing/finite_burn.arc_loss``).
"""

from __future__ import annotations

COLUMNS = (
    ("burn", "burn", "{:d}"),
    ("ignition UTC", "ignition_utc", "{}"),
    ("cut-off UTC", "cutoff_utc", "{}"),
    ("dur s", "duration_s", "{:.1f}"),
    ("RA deg", "ra_deg", "{:.3f}"),
    ("Dec deg", "dec_deg", "{:.3f}"),
    ("prop kg", "propellant_kg", "{:.1f}"),
    ("dv m/s", "delta_v_m_s", "{:.2f}"),
    ("loss m/s", "arc_loss_delta_v_m_s", "{:.3f}"),
    ("loss hp km", "arc_loss_perigee_km", "{:.2f}"),
    ("loss i deg", "arc_loss_inclination_deg", "{:.4f}"),
    ("hp km", "perigee_altitude_km", "{:.1f}"),
    ("ha km", "apogee_altitude_km", "{:.1f}"),
    ("i deg", "inclination_deg", "{:.4f}"),
    ("mass kg", "mass_after_kg", "{:.1f}"),
    ("spin rpm", "spin_rate_rpm", "{:.2f}"),
)
"""(header, row key, format) of each column."""


def campaign_lines(rows: list[dict]) -> list[str]:
    """The table's lines: a header, a rule and one line per burn, right-aligned columns."""
    cells = [[fmt.format(row[key]) for _, key, fmt in COLUMNS] for row in rows]
    headers = [h for h, _, _ in COLUMNS]
    widths = [max(len(h), *(len(c[k]) for c in cells)) if cells else len(h) for k, h in enumerate(headers)]

    def line(items):
        return "  ".join(str(x).rjust(w) for x, w in zip(items, widths, strict=True))

    return [line(headers), line("-" * w for w in widths)] + [line(c) for c in cells]


ORBIT_ROWS = (("perigee_altitude_km", "hp km", "{:.1f}"), ("apogee_altitude_km", "ha km", "{:.1f}"),
              ("inclination_deg", "i deg", "{:.4f}"), ("raan_deg", "node deg", "{:.3f}"),
              ("drift_deg_per_day", "drift deg/day", "{:.3f}"))
"""(budget key, label, format) of the orbit quantities of the campaign plan (``firing/campaign_plan.py``)."""


def _table(headers, cells) -> list[str]:
    widths = [max(len(h), *(len(c[k]) for c in cells)) for k, h in enumerate(headers)]

    def line(items):
        return "  ".join(str(x).rjust(w) for x, w in zip(items, widths, strict=True))

    return [line(headers), line("-" * w for w in widths)] + [line(c) for c in cells]


def allowed_band_text(row) -> str:
    """The allowed band of one constraint row, as the report and the sheet print it."""
    unit = " deg" if row["unit"] == "deg" else ""
    if row["check"] == "eclipse":
        return "no shadow (visible Sun fraction 1)"
    if row["check"] == "station visibility":
        return "some station above its mask"
    if row["check"].startswith("moon in field"):
        return f"> {row['low']:.2f}{unit} from the sensor's cone"
    return f"{row['low']:.2f} .. {row['high']:.2f}{unit}"


def violated_text(row) -> str:
    """" from <first> .. <last> failing sample (<n> of <samples> samples)" of a failed check row.

    "" when it passes or the row has no interval (a file written before the rows had one).
    """
    if row["ok"] or not row.get("violated_from_utc"):
        return ""
    return (f" from {row['violated_from_utc'][:19]} .. {row['violated_to_utc'][:19]} "
            f"({row['violated_samples']} of {row['samples']} samples)")


def admissible_line(row) -> str:
    """One line on a NO-GO burn's nearest admissible axis (a row of the plan file's ``/admissible``)."""
    if not row["found"]:
        return f"{row['event']}: no admissible axis: {row['reason']}"
    return (f"{row['event']}: nearest admissible axis RA {row['ra_deg']:.3f} deg, Dec {row['dec_deg']:.3f} deg, "
            f"{row['offset_deg']:.2f} deg from the planned one (rings every {row['step_deg']:g} deg): burn re-solved "
            f"along it, Delta v {row['delta_v_cost_m_s']:+.3f} m/s, inclination error {row['inclination_error_deg']:+.4f} "
            "deg")


def constraint_lines(rows: list[dict], admissible: list[dict] = ()) -> list[str]:
    """The checks over each manoeuvre's and burn's window and the GO/NO-GO, from the plan file's constraint rows.

    ``admissible``: the plan file's admissible-axis rows of the NO-GO burns.
    """
    if not rows:
        return []
    out = ["", "constraints over each manoeuvre and burn (worst sample of the window; a burn's on the trajectory "
           "flown with the thrust; firing/campaign_constraints.py):"]
    event = None
    for r in rows:
        if r["event"] != event:
            event = r["event"]
            mine = [x for x in rows if x["event"] == event]
            go = all(x["ok"] for x in mine if x["decides"])
            out.append(f"  {event}: {r['start_utc'][:19]} .. {r['end_utc'][:19]} ({r['samples']} samples every "
                       f"{r['step_s']:g} s): {'GO' if go else 'NO-GO'}")
        worst = f"{r['worst']:.3f}" + (" deg" if r["unit"] == "deg" else "")
        result = "ok" if r["ok"] else "violated" if r["decides"] else "not met (does not decide)"
        out.append(f"    {r['check']:24s} worst {worst:>11s} at {r['at_utc'][:19]}, "
                   f"allowed {allowed_band_text(r)}: {result}"
                   + violated_text(r))
    failed = [f"{r['event']}: {r['check']}" for r in rows if r["decides"] and not r["ok"]]
    out.append("  plan: " + ("GO" if not failed else "NO-GO (" + "; ".join(failed) + ")"))
    out += [f"  {admissible_line(a)}" for a in admissible]
    return out


def campaign_plan_text(tables) -> str:
    """The campaign plan (``store.campaign_file.CampaignPlanTables``) as ``gtoattitude plan`` prints it.

    The attitude estimate the plan started from (``plan --initial-from``, ``plan_report.estimate_lines``), the
    ``[[manoeuvre]]`` chain's budget at the first ignition when the plan flew one
    (``outputs.closed_loop_report.closed_loop_text``), the burns (nominal), then per burn the pointing budget (the carried axis offset at ignition
    and the thrust direction flown, 99 % cones and 1-sigma), the Delta v and propellant
    dispersion, and the orbit after the burn (osculating at cut-off, EME2000; drift rate of the
    mean elements); the orbit after the last burn is the campaign's final orbit.
    """
    h, burns, budget = tables.header, tables.burns, tables.budget
    what = "campaign Monte Carlo" if h.get("command") == "montecarlo" else "campaign plan"
    out = [f"{what}: scenario {h['scenario_name']}, {len(burns)} apogee-engine burns, Monte Carlo of "
           f"{h['n_members']} members ({h['n_completed']} completed), seed {h['seed']}",
           f"execution errors per burn (1 sigma): thrust {h['thrust_sigma_percent']:g} %, Isp "
           f"{h['isp_sigma_percent']:g} %, pointing {h['pointing_sigma_deg']:g} deg per axis; dispersed: "
           f"{h['dispersed'] or 'nothing'}" + (f"; not applied by the campaign: {h['not_dispersed']}"
                                               if h["not_dispersed"] else "")]
    from ..firing.plan_file import estimate_from_attributes

    estimate = estimate_from_attributes(h)
    if estimate is not None:
        from .plan_report import estimate_lines

        out += [""] + estimate_lines(estimate)
    if tables.chain:
        from .closed_loop_report import closed_loop_text

        out += [""] + closed_loop_text(tables.chain, tables.chain_determinations).splitlines()
    out += ["", "nominal burns (post-burn orbit osculating at cut-off, EME2000):"]
    out += campaign_lines(burns)
    out += _prebias_lines(burns)
    out += ["", "pointing budget at ignition (deg; axis: the drift offset carried into the burn, thrust: the "
            "direction flown about the commanded one, mean offset: the angle of its mean from the commanded one):"]
    cells = [[str(b["burn"]), f"{b['axis_cone_deg']:.4f}", f"{b['axis_sigma_major_deg']:.4f}",
              f"{b['axis_sigma_minor_deg']:.4f}", f"{b['pointing_cone_deg']:.4f}",
              f"{b['pointing_sigma_major_deg']:.4f}", f"{b['pointing_sigma_minor_deg']:.4f}",
              f"{b['pointing_mean_offset_deg']:.4f}"] for b in budget]
    out += _table(["burn", "axis 99%", "axis 1s maj", "axis 1s min", "thrust 99%", "thrust 1s maj",
                   "thrust 1s min", "mean offset"], cells)
    out += ["", "Delta v and propellant (nominal, mean, 1 sigma, 99 % |x - nominal|):"]
    cells = [[str(b["burn"])] + [f"{b[f'delta_v_{s}_m_s']:.2f}" for s in ("nominal", "mean", "sigma", "p99")]
             + [f"{b[f'propellant_{s}_kg']:.2f}" for s in ("nominal", "mean", "sigma", "p99")] for b in budget]
    out += _table(["burn", "dv m/s", "mean", "1 sigma", "99%", "prop kg", "mean", "1 sigma", "99%"], cells)
    for b in budget:
        last = b is budget[-1]
        out += ["", f"orbit after burn {b['burn']}" + (" (the final orbit of the campaign)" if last else "") + ":"]
        cells = [[label] + [fmt.format(b[f"{key}_{s}"]) for s in ("nominal", "mean", "sigma", "p99")]
                 for key, label, fmt in ORBIT_ROWS]
        out += _table(["", "nominal", "mean", "1 sigma", "99% |x - nom|"], cells)
    out += _final_lines(tables)
    coast = getattr(tables, "coast", None)
    if coast:
        out += ["", f"orbit at the end of the run ({coast['passes']} passes: the members flown on "
                f"{coast['after_burns']} passes after the last burn, {coast['n_completed']} active; nominal epoch "
                f"{coast['end_utc'][:19]} UTC; firing/campaign_coast.py):"]
        cells = [[label] + [fmt.format(coast[f"{key}_{s}"]) for s in ("nominal", "mean", "sigma", "p99")]
                 for key, label, fmt in ORBIT_ROWS]
        out += _table(["", "nominal", "mean", "1 sigma", "99% |x - nom|"], cells)
    out += constraint_lines(tables.constraints, tables.admissible)
    return "\n".join(out)


def _prebias_lines(burns) -> list[str]:
    """Each burn's pre-biased attitude and the drift of the arc before it (``BurnRecord.as_row``)."""
    if not burns or "prebias_ra_deg" not in burns[0]:
        return []
    cells = [[str(b["burn"]), f"{b['prebias_ra_deg']:.4f}", f"{b['prebias_dec_deg']:.4f}", f"{b['drift_deg']:.4f}"]
             for b in burns]
    return ["", "pre-bias (the axis the reorientation aims at, at the epoch or the previous cut-off, so that the "
                "drift of the arc brings it to the burn's RA/Dec at ignition; EME2000):"] + _table(
        ["burn", "pre RA deg", "pre Dec deg", "drift deg"], cells)


def _final_lines(tables) -> list[str]:
    """The final orbit's dispersion, closed loop against open loop (``firing.campaign_plan.final_rows``)."""
    h, rows = tables.header, tables.final
    if not rows:
        return []
    if h.get("closed_loop"):
        od = (f"orbit determined to {h['od_position_sigma_m']:g} m and {h['od_velocity_sigma_m_s']:g} m/s per axis"
              if h["od_position_sigma_m"] or h["od_velocity_sigma_m_s"] else "orbit determined exactly")
        what = (f"closed loop: burns {h['retargeted_burns'] or '-'} re-targeted for each member from its orbit "
                f"after the burn before ({od}); open loop: every burn as the nominal plan commands it")
    else:
        what = "open loop: every burn as the nominal plan commands it"
    out = ["", f"final orbit of the campaign (after burn {len(tables.burns)}; {what}):"]
    cells = [[label, fmt.format(rows[0][f"{key}_nominal"])]
             + [fmt.format(row[f"{key}_{s}"]) for row in rows for s in ("sigma", "p99")]
             for key, label, fmt in ORBIT_ROWS]
    heads = [f"{row['loop']} {s}" for row in rows for s in ("1 sigma", "99%")]
    return out + _table(["", "nominal"] + heads, cells)


def write_campaign_plots(tables, stem, *, overwrite: bool = False) -> dict:
    """``<stem>_campaign_orbit.png``: each burn's members, perigee height against inclination after the burn.

    Returns {name: path}; an existing file is refused without ``overwrite``, before drawing.
    """
    from pathlib import Path

    from matplotlib.figure import Figure

    from .png import save_png

    stem = Path(stem)
    path = stem.with_name(stem.name + "_campaign_orbit.png")
    if path.exists() and not overwrite:
        raise FileExistsError(f"plot file {str(path)!r} exists; use --overwrite to replace it")
    stem.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(4.0 * len(tables.burns), 3.6), layout="constrained")
    axes = fig.subplots(1, len(tables.burns), squeeze=False)[0]
    for ax, row, members in zip(axes, tables.burns, tables.members, strict=True):
        ax.plot(members["inclination_deg"], members["perigee_altitude_km"], ".", ms=2, alpha=0.5, label="members")
        ax.plot([row["inclination_deg"]], [row["perigee_altitude_km"]], "r+", ms=10, label="nominal")
        ax.set_xlabel("inclination after the burn, deg")
        ax.set_ylabel("perigee altitude, km")
        ax.set_title(f"burn {row['burn']} (osculating at cut-off)", fontsize=9)
        ax.legend(fontsize=7)
    return {"campaign_orbit": save_png(fig, path, dpi=110)}
