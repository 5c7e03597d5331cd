"""The closed-loop budget of a manoeuvre chain as text (``firing/closed_loop.py``): Monte Carlo, linear, open loop.

It takes the rows the campaign plan file stores (``firing.closed_loop.chain_rows`` and
``determination_rows``: deg, m/s, h; an edge), so ``plan`` prints and ``summary`` reprints the same text.
"""

from __future__ import annotations


def budget_label(row) -> str:
    """"closed loop, MC n=<N>", "closed loop, linear", ... of a budget row."""
    return f"{row['loop']} loop, " + (f"MC n={row['n_samples']}" if row["n_samples"] else "linear")


def _row(row) -> str:
    sample = f" +- {row['cone_99_error_deg']:.4f}" if row["n_samples"] else ""
    return (f"  {budget_label(row):<22} {row['cone_50_deg']:8.4f} {row['cone_99_deg']:8.4f}{sample:<10} "
            f"{row['sigma_major_deg']:8.4f} {row['sigma_minor_deg']:8.4f} {row['penalty_50_m_s']:8.2f} "
            f"{row['penalty_99_m_s']:8.2f}")


def cone_ratio(rows) -> float:
    """The closed loop's 99 % cone, Monte Carlo over linear (NaN for a zero linear cone)."""
    mc, linear = (next(r for r in rows if r["loop"] == "closed" and r["method"] == m) for m in ("monte carlo", "linear"))
    return mc["cone_99_deg"] / linear["cone_99_deg"] if linear["cone_99_deg"] > 0 else float("nan")


def determination_line(row) -> str:
    """One determination's arc and 1-sigma (a ``determination_rows`` row)."""
    return (f"determination for apogee {row['apogee']}: data {row['start_h']:.1f}-{row['end_h']:.1f} h after the "
            f"previous manoeuvre, 1-sigma {row['sigma_major_deg']:.4f} x {row['sigma_minor_deg']:.4f} deg")


def closed_loop_text(rows, determinations=()) -> str:
    """The budget at the first burn's ignition: closed-loop Monte Carlo, linear covariance, open loop (if flown).

    ``rows`` the budget rows (``chain_rows``), ``determinations`` the determination rows.
    """
    lines = [f"Manoeuvre chain to the first burn, axis at ignition about its attitude (Delta v "
             f"{rows[0]['delta_v_m_s']:.1f} m/s; penalty 2 dv sin(theta/2)):",
             f"  {'':<22} {'50% deg':>8} {'99% deg':>8}{'':<10} {'1s maj':>8} {'1s min':>8} {'dv50 m/s':>8} "
             f"{'dv99 m/s':>8}"]
    lines += [_row(r) for r in rows]
    lines.append(f"  99 % cone MC / linear: {cone_ratio(rows):.3f} (MC standard error +- shown, rank interval)")
    lines += [f"  {determination_line(d)}" for d in determinations]
    return "\n".join(lines) + "\n"
