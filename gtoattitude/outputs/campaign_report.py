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
