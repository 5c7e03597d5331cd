"""Reproduce Figure 6 of the paper: normalised torque on the Table 2 cylinder against lambda.

<M> . y0 / (rho v^2/2) in m^3 for lambda in (0, 90) deg, split into the top disc, the shell's
normal (C_n) and tangential (C_t) forces and their total (hyperthermal closed form, Eqs. 19,
33-41), plus the exact-model total from the panel model.  Panel a: l1 = 1.192 m,
l2 = 0.762 m (R_z = +0.215 m); panel b: the lengths swapped (R_z = -0.215 m).  Writes
figure6.png and figure6.csv into --output-dir (default: outputs/ at the repository root).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gtoattitude.models.fmf import FlowConditions
from gtoattitude.models.geometry import Cylinder
from gtoattitude.store.tables import write_columns_csv

# Table 2 of the paper
RADIUS = 0.913  # m
LENGTHS = {"a": (1.192, 0.762), "b": (0.762, 1.192)}  # (l1, l2), m
FLOW = dict(incident_speed=10.2e3, most_probable_speed=950.0, temperature_ratio=0.3, sigma_d=1.0)


def compute(lam_deg: np.ndarray) -> dict[str, np.ndarray]:
    """CSV columns: lambda_deg and, per panel, the parts and totals in m^3."""
    hyper = FlowConditions.from_speeds(**FLOW, model="hyperthermal")
    exact = FlowConditions.from_speeds(**FLOW, model="exact")
    lam = np.radians(lam_deg)
    columns = {"lambda_deg": lam_deg}
    for panel, (l1, l2) in LENGTHS.items():
        body = Cylinder(RADIUS, l1, l2, bottom=False)  # the flow never reaches the bottom here
        parts = body.torque_parts(lam, hyper)
        columns[f"{panel}_top_m3"] = parts.discs
        columns[f"{panel}_shell_normal_m3"] = parts.shell_normal
        columns[f"{panel}_shell_tangential_m3"] = parts.shell_tangential
        columns[f"{panel}_total_hyperthermal_m3"] = parts.total
        columns[f"{panel}_total_exact_m3"] = body.spin_averaged_torque(lam, density=2.0, speed=1.0, flow=exact)[:, 1]
    return columns


def plot(columns: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True, constrained_layout=True)
    curves = (("top", "top disc", "tab:blue", "-"), ("shell_normal", "shell, normal (C_n)", "tab:orange", "-"),
              ("shell_tangential", "shell, tangential (C_t)", "tab:green", "-"),
              ("total_hyperthermal", "total, hyperthermal", "black", "-"), ("total_exact", "total, exact model", "tab:red", "--"))
    for ax, (panel, (l1, l2)) in zip(axes, LENGTHS.items()):
        for key, label, colour, style in curves:
            ax.plot(columns["lambda_deg"], columns[f"{panel}_{key}_m3"], style, color=colour, label=label)
        ax.axhline(0.0, color="grey", lw=0.6)
        ax.set_title(f"({panel}) l1 = {l1} m, l2 = {l2} m, R_z = {(l1 - l2) / 2:+.3f} m")
        ax.set_xlabel("angle λ between spin axis and velocity (deg)")
        ax.set_xlim(0, 90)
        ax.set_xticks(range(0, 91, 15))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("normalised torque  M·y0 / (ρv²/2)  (m³)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Figure 6: cylinder of Table 2 (a = 0.913 m, v_i/v_m = 10.74, T_w/T_m = 0.3, σ_d = 1)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=Path(__file__).resolve().parents[1] / "outputs")
    args = parser.parse_args(argv)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    columns = compute(np.linspace(0.5, 89.5, 179))
    write_columns_csv(columns, args.output_dir / "figure6.csv")
    plot(columns, args.output_dir / "figure6.png")
    print(f"wrote {args.output_dir / 'figure6.png'} and figure6.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
