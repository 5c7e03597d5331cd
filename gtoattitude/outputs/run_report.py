"""Text summaries of a run file: derived per-pass series and the tables of ``gtoattitude summary``.

Degrees, km and dates appear here (an edge); the run file holds SI units and radians.
"""

from __future__ import annotations

import numpy as np

from ..models.vectors import radec_from_unit
from ..propagator.loop.state import ACTIVE, STATUS
from ..propagator.torques.between_passes import TORQUES
from ..store.run_file import RunFile

PERCENTILES = (5.0, 50.0, 95.0)


def recorded(run: RunFile, name: str):
    """The per-pass record ``name`` of ``run``, or None when the file lacks it (``propagate --record``).

    ``ra`` and ``dec`` not recorded are computed from ``spin_axis_after`` (the same function as
    the recorder's, ``models.vectors.radec_from_unit``); ``drift`` is :func:`drift_angle`.
    """
    r = run.records
    if name in r:
        return r[name]
    if name in ("ra", "dec", "drift") and "spin_axis_after" in r:
        if name == "drift":
            return drift_angle(run)
        return radec_from_unit(r["spin_axis_after"])[0 if name == "ra" else 1]
    return None


def not_recorded_line(names) -> list[str]:
    """One line naming the fields a report left out because the file lacks them (none: no line)."""
    names = list(dict.fromkeys(names))
    if not names:
        return []
    return [f"not recorded in this file (propagate --record): {', '.join(names)}"]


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


_PER_PASS_COLUMNS = (
    ("epoch (UTC)", "epoch", lambda v: str(v)[:19]),
    ("h_p km", "altitude", lambda v: f"{v / 1e3:.2f}"),
    ("rho_p kg/m3", "density", lambda v: f"{v:.3e}"),
    ("H_p km", "scale_height", lambda v: f"{v / 1e3:.2f}"),
    ("factor", "density_factor", lambda v: f"{v:.3f}"),
    ("beta", "beta", lambda v: f"{v:.1f}"),
    ("lam_p deg", "lam_p", lambda v: f"{np.degrees(v):.3f}"),
    ("mu_p deg", "mu_p", lambda v: f"{np.degrees(v) % 360.0:.3f}"),
    ("|dz| deg", "delta_z_norm", lambda v: f"{np.degrees(v):.5f}"),
    ("drift deg", "drift", lambda v: f"{np.degrees(v):.5f}"),
    ("RA deg", "ra", lambda v: f"{np.degrees(v):.4f}"),
    ("Dec deg", "dec", lambda v: f"{np.degrees(v):.4f}"),
    ("sun asp deg", "sun_aspect", lambda v: f"{np.degrees(v):.3f}"),
    ("eclipse", "eclipse", lambda v: "yes" if v else "no"),
    ("status", "status", lambda v: STATUS[int(v)]),
)
"""The per-pass table: header, field (or derived quantity of :func:`recorded`), cell format."""


def per_pass_lines(run: RunFile, member: int = 0) -> list[str]:
    """One row per pass for one member (the columns of the fields the file holds)."""
    columns, missing = [], []
    for header, name, cell in _PER_PASS_COLUMNS:
        values = recorded(run, name)
        if values is None:
            missing.append(name)
        else:
            columns.append((header, values[:, member], cell))
    rows = [[k + 1] + [cell(values[k]) for _, values, cell in columns] for k in range(run.n_passes)]
    return ([f"per pass, member {member}:"] + _table(["pass"] + [h for h, _, _ in columns], rows)
            + not_recorded_line(missing))


def ensemble_lines(run: RunFile) -> list[str]:
    """Per-pass percentiles of |dz| and of the drift angle over the members that made the pass."""
    mask = active_mask(run)
    series = [(label, np.degrees(values)) for label, values in
              (("|dz|", recorded(run, "delta_z_norm")), ("drift", recorded(run, "drift"))) if values is not None]
    missing = [name for name in ("delta_z_norm", "spin_axis_after") if name not in run.records]
    rows = []
    for k in range(run.n_passes):
        m = mask[k]
        if not m.any():
            rows.append([k + 1, 0] + ["-"] * (3 * len(series)))
            continue
        rows.append([k + 1, int(m.sum())] + [f"{v:.5f}" for _, values in series
                                             for v in np.percentile(values[k, m], PERCENTILES)])
    header = ["pass", "members"] + [f"{label} p{p:.0f}" for label, _ in series for p in PERCENTILES]
    return (["per pass, over the members that made it (deg):"] + _table(header, rows)
            + not_recorded_line(missing))


def final_lines(run: RunFile) -> list[str]:
    """Statistics of the final state over all members (the quantities the file holds)."""
    if run.n_passes == 0:
        return ["no passes recorded"]
    from .sky import unwrap_ra

    quantities, missing = [], []
    for label, name in (("drift from initial axis deg", "drift"), ("sum of |dz| deg", "delta_z_norm"),
                        ("final RA deg", "ra"), ("final Dec deg", "dec")):
        values = recorded(run, name)
        if values is None:
            missing.append("spin_axis_after" if name in ("drift", "ra", "dec") else name)
            continue
        values = np.degrees(values.sum(axis=0) if name == "delta_z_norm" else values[-1])
        if name == "ra":  # one piece across RA = 0; mean and percentiles wrapped below
            values = unwrap_ra(values, float(np.mod(values[0], 360.0)))
        quantities.append((label, values))
    z0 = run.initial["spin_axis"][0]
    rows = []
    for name, values in quantities:
        p = np.percentile(values, PERCENTILES)
        mean = values.mean()
        if name == "final RA deg":
            mean, p = mean % 360.0, p % 360.0
        rows.append([name, f"{mean:.5f}", f"{values.std():.5f}"] + [f"{v:.5f}" for v in p])
    ra0 = np.degrees(np.arctan2(z0[1], z0[0])) % 360.0
    dec0 = np.degrees(np.arcsin(np.clip(z0[2], -1.0, 1.0)))
    return ([f"initial spin axis RA {ra0:.4f} deg, Dec {dec0:.4f} deg (member 0)",
             "final state:"] + _table(["quantity", "mean", "std", "p5", "p50", "p95"], rows)
            + not_recorded_line(missing))


def torque_budget(run: RunFile) -> dict[str, np.ndarray]:
    """|Delta z| per pass (rad), median over the members that made it: the FMF kick and each torque.

    Returns ``{"fmf_kick": (n_passes,), <torque name>: (n_passes,), ...}`` for the torques
    with a non-zero entry (``propagator.torques.between_passes.TORQUES``); empty without torque records.
    """
    r = run.records
    if "torque_delta_z" not in r or "delta_z_norm" not in r or run.n_passes == 0:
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


SHARE_MAX = 1000.0
"""others / FMF above it prints as "> 1000": the FMF kick is then negligible (a high or post-burn
perigee: |dz| ~ 1e-15 deg against 1e-3 deg of the torques, a ratio of 4e10 says nothing more)."""


def _share(others: float, fmf: float) -> str:
    """others / FMF with 3 decimals, "> 1000" past SHARE_MAX, "-" when both are zero."""
    if others > SHARE_MAX * fmf:
        return f"> {SHARE_MAX:.0f}"
    return f"{others / fmf:.3f}" if fmf > 0 else "-"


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
        share = _share(others, budget["fmf_kick"][k])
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
