"""Text summaries of a run file: derived per-pass series and the tables of ``gtoattitude summary``.

Degrees, km and dates appear here (an edge); the run file holds SI units and radians.
"""

from __future__ import annotations

import numpy as np

from ..propagator.loop.state import ACTIVE, STATUS
from ..propagator.torques.between_passes import TORQUES
from ..store.run_file import RunFile

PERCENTILES = (5.0, 50.0, 95.0)


def drift_angle(run: RunFile) -> np.ndarray:
    """Angle between the spin axis after each pass and the initial axis, rad, shape (n_passes, N)."""
    z0 = run.initial["spin_axis"]
    z = run.records["spin_axis_after"]
    # atan2(|z0 x z|, z0 . z) keeps full precision for the small angles of a few passes
    return np.arctan2(np.linalg.norm(np.cross(z0[None], z), axis=-1), np.sum(z0[None] * z, axis=-1))


def active_mask(run: RunFile) -> np.ndarray:
    """True where a member made the pass (status active), shape (n_passes, N)."""
    return run.records["status"] == ACTIVE


def _fmt_row(cells, widths) -> str:
    return "  ".join(str(c).rjust(w) for c, w in zip(cells, widths))


def _table(header, rows) -> list[str]:
    widths = [max(len(str(h)), *(len(str(r[k])) for r in rows)) if rows else len(str(h)) for k, h in enumerate(header)]
    return [_fmt_row(header, widths), _fmt_row(["-" * w for w in widths], widths)] + [_fmt_row(r, widths) for r in rows]


def header_lines(run: RunFile) -> list[str]:
    """Who, what and how big: scenario, version, seed, sizes, time span, status counts."""
    a = run.attrs
    lines = [
        f"scenario   {a['scenario_name']}  ({a['scenario_source']})",
        f"written by gtoattitude {a['gtoattitude_version']} on {a['created_utc']}, seed {a['seed']}",
        f"members    {run.n_members}   passes {run.n_passes}",
    ]
    if run.n_passes:
        epochs = run.records["epoch"]
        lines.append(f"epochs     {str(epochs.min())[:19]} .. {str(epochs.max())[:19]} UTC")
    final = run.final["status"]
    counts = ", ".join(f"{STATUS[c]} {int((final == c).sum())}" for c in STATUS if (final == c).any())
    lines.append(f"final      {counts}")
    if "manoeuvre_apogee" in a:  # written by `propagate` for a scenario's [[manoeuvre]] chain, one entry each
        names = ("apogee", "epoch", "path", "n_pulses", "delta_z_deg", "end_ra_deg", "end_dec_deg")
        for apogee, epoch, path, n, dz, ra, dec in zip(*(np.atleast_1d(a[f"manoeuvre_{k}"]) for k in names)):
            lines.append(f"manoeuvre  applied at apogee {apogee} ({epoch} UTC): {path}, {n} pulses (nominal), "
                         f"{dz:.4f} deg to RA {ra:.4f} Dec {dec:.4f} deg")
    if "burn_burn" in a:  # written by `propagate` for a scenario's [[apogee_burn]] campaign, one entry each
        from .campaign_report import COLUMNS, campaign_lines

        n = len(np.atleast_1d(a["burn_burn"]))
        rows = [{key: _scalar(np.atleast_1d(a[f"burn_{key}"])[k]) for _, key, _ in COLUMNS} for k in range(n)]
        lines += ["apogee-engine burns flown (nominal plan; post-burn orbit osculating at cut-off, EME2000):",
                  *campaign_lines(rows)]
    return lines


def _scalar(value):
    """A run-file attribute entry as a Python int, float or str."""
    if isinstance(value, bytes):
        return value.decode()
    return value.item() if hasattr(value, "item") else value


def per_pass_lines(run: RunFile, member: int = 0) -> list[str]:
    """One row per pass for one member."""
    r = run.records
    drift = np.degrees(drift_angle(run)[:, member])
    rows = []
    for k in range(run.n_passes):
        rows.append([
            k + 1, str(r["epoch"][k, member])[:19], f"{r['altitude'][k, member] / 1e3:.2f}",
            f"{r['density'][k, member]:.3e}", f"{r['scale_height'][k, member] / 1e3:.2f}",
            f"{r['density_factor'][k, member]:.3f}", f"{r['beta'][k, member]:.1f}",
            f"{np.degrees(r['lam_p'][k, member]):.3f}", f"{np.degrees(r['mu_p'][k, member]) % 360.0:.3f}",
            f"{np.degrees(r['delta_z_norm'][k, member]):.5f}", f"{drift[k]:.5f}",
            f"{np.degrees(r['ra'][k, member]):.4f}", f"{np.degrees(r['dec'][k, member]):.4f}",
            f"{np.degrees(r['sun_aspect'][k, member]):.3f}", "yes" if r["eclipse"][k, member] else "no",
            STATUS[int(r["status"][k, member])],
        ])
    header = ["pass", "epoch (UTC)", "h_p km", "rho_p kg/m3", "H_p km", "factor", "beta", "lam_p deg",
              "mu_p deg", "|dz| deg", "drift deg", "RA deg", "Dec deg", "sun asp deg", "eclipse", "status"]
    return [f"per pass, member {member}:"] + _table(header, rows)


def ensemble_lines(run: RunFile) -> list[str]:
    """Per-pass percentiles of |dz| and of the drift angle over the members that made the pass."""
    mask = active_mask(run)
    dz = np.degrees(run.records["delta_z_norm"])
    drift = np.degrees(drift_angle(run))
    rows = []
    for k in range(run.n_passes):
        m = mask[k]
        if not m.any():
            rows.append([k + 1, 0] + ["-"] * 6)
            continue
        p_dz = np.percentile(dz[k, m], PERCENTILES)
        p_dr = np.percentile(drift[k, m], PERCENTILES)
        rows.append([k + 1, int(m.sum())] + [f"{v:.5f}" for v in p_dz] + [f"{v:.5f}" for v in p_dr])
    header = ["pass", "members", "|dz| p5", "|dz| p50", "|dz| p95", "drift p5", "drift p50", "drift p95"]
    return ["per pass, over the members that made it (deg):"] + _table(header, rows)


def final_lines(run: RunFile) -> list[str]:
    """Statistics of the final state over all members."""
    if run.n_passes == 0:
        return ["no passes recorded"]
    drift = np.degrees(drift_angle(run)[-1])
    total = np.degrees(run.records["delta_z_norm"].sum(axis=0))
    from .sky import unwrap_ra

    ra = np.degrees(run.records["ra"][-1])
    ra = unwrap_ra(ra, float(np.mod(ra[0], 360.0)))  # one piece across RA = 0; mean and percentiles wrapped below
    dec = np.degrees(run.records["dec"][-1])
    z0 = run.initial["spin_axis"][0]
    rows = []
    for name, values in (("drift from initial axis deg", drift), ("sum of |dz| deg", total),
                         ("final RA deg", ra), ("final Dec deg", dec)):
        p = np.percentile(values, PERCENTILES)
        mean = values.mean()
        if name == "final RA deg":
            mean, p = mean % 360.0, p % 360.0
        rows.append([name, f"{mean:.5f}", f"{values.std():.5f}"] + [f"{v:.5f}" for v in p])
    ra0 = np.degrees(np.arctan2(z0[1], z0[0])) % 360.0
    dec0 = np.degrees(np.arcsin(np.clip(z0[2], -1.0, 1.0)))
    return [f"initial spin axis RA {ra0:.4f} deg, Dec {dec0:.4f} deg (member 0)",
            "final state:"] + _table(["quantity", "mean", "std", "p5", "p50", "p95"], rows)


def torque_budget(run: RunFile) -> dict[str, np.ndarray]:
    """|Delta z| per pass (rad), median over the members that made it: the FMF kick and each torque.

    Returns ``{"fmf_kick": (n_passes,), <torque name>: (n_passes,), ...}`` for the torques
    with a non-zero entry (``propagator.torques.between_passes.TORQUES``); empty without torque records.
    """
    r = run.records
    if "torque_delta_z" not in r or run.n_passes == 0:
        return {}
    mask = active_mask(run)
    ok = mask.any(axis=1)

    def median(values):
        out = np.zeros(run.n_passes)
        out[ok] = np.nanmedian(np.where(mask, values, np.nan)[ok], axis=1)
        return out

    norms = np.linalg.norm(r["torque_delta_z"], axis=-1)  # (n_passes, N, n_torques)
    budget = {"fmf_kick": median(r["delta_z_norm"])}
    for j, name in enumerate(TORQUES):
        if np.any(norms[..., j] > 0.0):
            budget[name] = median(norms[..., j])
    return budget


def torque_budget_lines(run: RunFile) -> list[str]:
    """The per-pass torque budget of ``gtoattitude summary`` (deg, spin rate in rpm)."""
    budget = torque_budget(run)
    if len(budget) < 2:
        return []
    names = list(budget)
    header = ["pass"] + [n.replace("_", " ") for n in names] + ["others / FMF"]
    has_rate = "spin_rate" in run.records
    if has_rate:
        header.append("spin rpm")
        rate = np.median(run.records["spin_rate"], axis=1) * 60.0 / (2.0 * np.pi)
    rows = []
    for k in range(run.n_passes):
        others = sum(budget[n][k] for n in names[1:])
        share = f"{others / budget['fmf_kick'][k]:.3f}" if budget["fmf_kick"][k] > 0 else "-"
        row = [k + 1] + [f"{np.degrees(budget[n][k]):.6f}" for n in names] + [share]
        rows.append(row + ([f"{rate[k]:.5f}"] if has_rate else []))
    return ["torque budget per pass, |dz| in deg (median over members; torques over the arc since the previous "
            "pass):"] + _table(header, rows)


def summary_text(run: RunFile, *, per_pass: bool | None = None) -> str:
    """The report of ``gtoattitude summary``: header, per-pass table, final statistics.

    ``per_pass`` None means: the per-pass table of member 0 for a single satellite, the
    per-pass percentiles for an ensemble.
    """
    lines = header_lines(run) + [""]
    if run.n_passes:
        single = run.n_members == 1 if per_pass is None else per_pass
        lines += (per_pass_lines(run) if single else ensemble_lines(run)) + [""]
        budget = torque_budget_lines(run)
        lines += budget + ([""] if budget else [])
    lines += final_lines(run)
    return "\n".join(lines)
