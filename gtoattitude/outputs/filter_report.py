"""Text summary of a filter file (``gtoattitude summary filt.h5``, and the last lines of ``gtoattitude filter``).

Per method: status, measurements used and gated, the final estimate of the spin axis
(RA/Dec, EME2000) with its 1-sigma East/North uncertainty, of the FMF scale factor ``k``
(the multiplier of the modelled kick that the filter estimates: 1 = the model's torque) and
of the sensor bias; with the simulated truth also the final axis error and the mean NEES.
Degrees here; the file holds radians.
"""

from __future__ import annotations

import numpy as np

from ..models.vectors import radec_from_unit


def final_estimate_line(method: str, *, status: int, status_name: str, message: str, n_measurements: int,
                        n_gated: int, spin_axis, covariance, scale_factor: float, state_names) -> str:
    """One line: status, counts, final axis RA/Dec and its 1-sigma East/North, k with its 1-sigma."""
    ra, dec = np.degrees(radec_from_unit(spin_axis))
    sigma = np.sqrt(np.diag(np.asarray(covariance, dtype=float)))
    names = list(state_names)
    k_text = f"k {scale_factor:.3f}"
    if "k" in names:
        k_text += f" +- {sigma[names.index('k')]:.3f}"
    return (f"{method}: status {status} ({status_name if status == 0 else message}); {n_measurements} measurements, "
            f"{n_gated} gated; final axis RA {ra:.3f} deg, Dec {dec:.3f} deg, 1-sigma East "
            f"{np.degrees(sigma[0]):.4f} / North {np.degrees(sigma[1]):.4f} deg, {k_text} (FMF scale factor)")


def filter_summary_text(f: dict) -> str:
    """The summary of a filter file read by ``filter_hdf5.read_filter_file``."""
    a = f["attrs"]
    names = [n.strip() for n in str(a["state_names"]).split(",")]
    m = f["measurements"]
    lines = [
        f"scenario   {a['scenario_name']}  ({a['scenario_source']})",
        f"written by gtoattitude {a['gtoattitude_version']} on {a['created_utc']}, seed {a['seed']}",
        f"data       {a['measurements_source']}: {m['time'].size} measurements used, "
        f"{int(m['attrs']['n_invalid'])} unusable rows dropped, {int(m['attrs']['n_eclipse'])} in eclipse, "
        f"{int(m['attrs']['n_out_of_range'])} outside the field of view",
        f"state      {', '.join(names)}  (d_1, d_2: East/North axis offsets; k: FMF scale factor; b: sensor bias)",
        "",
    ]
    for method in [s.strip() for s in str(a["methods"]).split(",")]:
        g = f[method]
        ga = g["attrs"]
        lines.append(final_estimate_line(
            method, status=int(ga["status"]), status_name=str(ga["status_name"]), message=str(ga["message"]),
            n_measurements=int(m["time"].size), n_gated=int(ga["n_gated"]), spin_axis=g["spin_axis"][-1],
            covariance=g["covariance"][-1], scale_factor=float(g["scale_factor"][-1]), state_names=names))
        if g["nis"].size:
            lines.append(f"  mean NIS {np.mean(g['nis']):.3f} (1 for a consistent filter)")
        if "error" in g:
            error = np.degrees(np.hypot(g["error"][-1, 0], g["error"][-1, 1]))
            lines.append(f"  final axis error {error:.4f} deg against the simulated truth; mean NEES "
                         f"{np.mean(g['nees']):.3f} ({len(names)} for a consistent filter)")
    return "\n".join(lines)
