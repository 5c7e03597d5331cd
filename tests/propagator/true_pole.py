"""The Earth's true pole of date from ERFA (IAU 1976 precession, full IAU 1980 nutation): the
independent reference for J2's axis (``j2._pole_of_date``) in the Cowell integrations."""

from __future__ import annotations

import erfa
import numpy as np


def true_pole(epoch) -> np.ndarray:
    """Unit vector(s) of the true celestial pole of date in EME2000, TT = UTC (as the library)."""
    days = (np.asarray(epoch, dtype="datetime64[ns]") - np.datetime64("2000-01-01T12:00:00", "ns")) / np.timedelta64(
        86400, "s")
    return erfa.pnm80(2451545.0, days)[..., 2, :]
