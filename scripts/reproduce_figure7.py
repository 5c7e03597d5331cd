"""Reproduce Figure 7 of the paper: |Delta z| over lam_p for the MARECS-A box (Table 3).

(a) perigee heights 200, 175, 150 km (mean density); (b) low / mean / high density at 200 km.
Writes figure7.png and figure7.csv under --output-dir (default outputs/) and prints the maxima
next to the paper's statements.  Face areas and the 175 km / low / high densities are our
choices (gtoattitude/scenarios/paper.py, docs/errata.md).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from gtoattitude.store.tables import write_columns_csv


def curves(lam_deg, mu_deg=0.0):
    """{label: |Delta z| in deg over lam_deg} for Figures 7a and 7b."""
    from gtoattitude.scenarios.paper import (
        DENSITY_TABLE,
        MARECS_A,
        marecs_a_atmosphere,
        marecs_a_box,
        marecs_a_flow,
        marecs_a_orbit,
    )
    from gtoattitude.propagator.kick.perigee_kick import perigee_kick, spin_axis_from_cone_clock
    from gtoattitude.propagator.orbit.kepler import perigee_frame

    lam, mu = np.radians(lam_deg), math.radians(mu_deg)
    out = {}
    cases = [("a", h, "mean") for h in (200.0, 175.0, 150.0)] + [("b", 200.0, d) for d in ("low", "mean", "high")]
    for panel, h, density in cases:
        orbit = marecs_a_orbit(h)
        axes = spin_axis_from_cone_clock(lam, mu, perigee_frame(orbit))
        result = perigee_kick(marecs_a_box(), orbit, axes, MARECS_A["angular_momentum"],
                              marecs_a_atmosphere(h, density), marecs_a_flow(),
                              co_rotation=False)  # the paper's non-rotating atmosphere
        rho, H_p = DENSITY_TABLE[h][density]
        label = f"({panel}) {h:.0f} km, {density}: rho_p = {rho:.3g} kg/m^3, H_p = {H_p / 1e3:.1f} km"
        out[label] = np.degrees(result.delta_z_norm)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=Path(__file__).resolve().parents[1] / "outputs")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lam_deg = np.linspace(1.0, 179.0, 357)
    data = curves(lam_deg)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    columns = {"lam_p_deg": lam_deg, **{f"delta_z_norm_deg {label}": v for label, v in data.items()}}
    write_columns_csv(columns, args.output_dir / "figure7.csv", decimals=8)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharex=True)
    for label, values in data.items():
        ax = axes[0] if label.startswith("(a)") else axes[1]
        ax.plot(lam_deg, values, label=label[4:])
        k = int(np.argmax(values))
        print(f"{label}: max |dz| = {values[k]:.4f} deg at lam_p = {lam_deg[k]:.1f} deg")
    for ax, title in zip(axes, ("(a) perigee height", "(b) density at 200 km")):
        ax.set_xlabel("cone angle lam_p between spin axis and perigee velocity [deg]")
        ax.set_ylabel("attitude change |Delta z| over one perigee pass [deg]")
        ax.set_title(f"Figure 7{title}")
        ax.set_xticks(range(0, 181, 30))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("MARECS-A box, Table 3 (mu_p = 0). Areas from lever arms: A1 = A2 = 1.77 m^2, A0 = 2.62 m^2, "
                 "bottom at 0.33 m; factor 1/2 of Eq. (55) restored", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.output_dir / "figure7.png", dpi=120)
    print("paper: max 0.15 deg (200 km) to 4.8 deg (150 km), near lam_p = 75 deg; factor 3 low/high density")
    print(f"wrote {args.output_dir / 'figure7.png'} and {args.output_dir / 'figure7.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
