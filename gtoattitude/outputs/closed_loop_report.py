"""The closed-loop budget of a manoeuvre chain as text (``firing/closed_loop.py``): Monte Carlo, linear, open loop."""

from __future__ import annotations

import numpy as np


def _row(name: str, budget) -> str:
    cone = {p: np.degrees(v) for p, v in budget.cone.items()}
    error = {p: np.degrees(v) for p, v in budget.cone_error.items()}
    major, minor = np.degrees(np.sqrt(np.maximum(np.linalg.eigvalsh(budget.covariance)[::-1], 0.0)))
    sample = f" +- {error[0.99]:.4f}" if budget.n_samples else ""
    return (f"  {name:<22} {cone[0.5]:8.4f} {cone[0.99]:8.4f}{sample:<10} {major:8.4f} {minor:8.4f} "
            f"{budget.penalty[0.5]:8.2f} {budget.penalty[0.99]:8.2f}")


def closed_loop_text(chain) -> str:
    """The budget at the first burn's ignition: closed-loop Monte Carlo, linear covariance, open loop (if flown)."""
    lines = [f"Manoeuvre chain to the first burn, axis at ignition about its attitude (Delta v {chain.delta_v:.1f} m/s; "
             "penalty 2 dv sin(theta/2)):",
             f"  {'':<22} {'50% deg':>8} {'99% deg':>8}{'':<10} {'1s maj':>8} {'1s min':>8} {'dv50 m/s':>8} "
             f"{'dv99 m/s':>8}",
             _row(f"closed loop, MC n={chain.closed.n_samples}", chain.closed),
             _row("closed loop, linear", chain.linear)]
    if chain.open is not None:
        lines.append(_row(f"open loop, MC n={chain.open.n_samples}", chain.open))
    lines.append(_row("open loop, linear", chain.open_linear))
    ratio = chain.closed.cone[0.99] / chain.linear.cone[0.99] if chain.linear.cone[0.99] > 0 else float("nan")
    lines.append(f"  99 % cone MC / linear: {ratio:.3f} (MC standard error +- shown, rank interval)")
    for det, plan in zip(chain.determinations, [p for p in chain.plans if p.model.determination is not None]):
        s = np.degrees(np.sqrt(np.linalg.eigvalsh(plan.model.determination)))[::-1]
        lines.append(f"  determination for apogee {det.apogee}: data {det.start / 3600:.1f}-{det.end / 3600:.1f} h "
                     f"after the previous manoeuvre, 1-sigma {s[0]:.4f} x {s[1]:.4f} deg")
    return "\n".join(lines) + "\n"
