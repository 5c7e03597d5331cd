"""Reproduce Figure 2 of the paper: C_n and C_t against the incidence angle theta.

Inputs (text after Eq. 15): sigma_d = 0.9, 0.95, 1.0, T_w/T_m = 0.3, v_i/v_m = 10; both the
exact model (Eqs. 9-10, solid) and the hyperthermal limit (Eqs. 14-15, dashed).  Writes
figure2.png and figure2.csv into --output-dir (default: outputs/ at the repository root).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gtoattitude.models.fmf import surface_coefficients
from gtoattitude.store.tables import write_columns_csv

SIGMAS = (0.9, 0.95, 1.0)
SPEED_RATIO = 10.0  # v_i / v_m, paper text after Eq. (15)
TEMPERATURE_RATIO = 0.3  # T_w / T_m, same source


def compute(theta_deg: np.ndarray) -> dict[str, np.ndarray]:
    """Columns of the CSV: theta_deg and C_n, C_t for every sigma_d and model."""
    columns = {"theta_deg": theta_deg}
    for model in ("exact", "hyperthermal"):
        for sigma_d in SIGMAS:
            C_n, C_t = surface_coefficients(
                np.radians(theta_deg), speed_ratio=SPEED_RATIO, temperature_ratio=TEMPERATURE_RATIO,
                sigma_d=sigma_d, model=model,
            )
            columns[f"C_n_{model}_sigma{sigma_d:.2f}"] = C_n
            columns[f"C_t_{model}_sigma{sigma_d:.2f}"] = C_t
    return columns


def plot(columns: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    colours = dict(zip(SIGMAS, ("tab:blue", "tab:orange", "tab:green")))
    for ax, name in zip(axes, ("C_n", "C_t")):
        for sigma_d in SIGMAS:
            for model, style in (("exact", "-"), ("hyperthermal", "--")):
                ax.plot(columns["theta_deg"], columns[f"{name}_{model}_sigma{sigma_d:.2f}"], style,
                        color=colours[sigma_d], label=f"σ_d = {sigma_d:.2f}, {model}")
        ax.set_xlabel("incidence angle θ (deg)")
        ax.set_ylabel(f"{name} (dimensionless)")
        ax.set_xlim(0, 90)
        ax.set_xticks(range(0, 91, 15))
        ax.grid(alpha=0.3)
    axes[0].set_title("Normal coefficient C_n, Eqs. (9)-(15)")
    axes[1].set_title("Tangential coefficient C_t")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Figure 2: v_i/v_m = {SPEED_RATIO:g}, T_w/T_m = {TEMPERATURE_RATIO:g} (solid: exact, dashed: hyperthermal)")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=Path(__file__).resolve().parents[1] / "outputs")
    args = parser.parse_args(argv)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    columns = compute(np.linspace(0.0, 90.0, 181))
    write_columns_csv(columns, args.output_dir / "figure2.csv")
    plot(columns, args.output_dir / "figure2.png")
    print(f"wrote {args.output_dir / 'figure2.png'} and figure2.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
