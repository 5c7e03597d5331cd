"""Optical surface properties of a body face for solar radiation pressure.

A face absorbs a fraction ``absorbed`` of the incident sunlight, reflects ``specular`` like a
mirror and ``diffuse`` as a Lambertian emitter; the three fractions are in [0, 1] and sum to
1 (Montenbruck & Gill, Satellite Orbits, 2000, Sect. 3.4.2; the absorbed energy is assumed
re-radiated evenly, giving no net thermal force).  The force model using them is in
``models/solar_pressure.py``.

The default face is black (absorbed = 1): the radiation-pressure coefficient C_R = 1 of the
"cannonball" baseline, the least-informed choice when nothing is known about the finish.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import in_range

SUM_TOL = 1e-9  # |absorbed + specular + diffuse - 1| allowed (decimal inputs such as 0.1 + 0.2 + 0.7)


def check_fractions(absorbed, specular, diffuse, *, names=("absorbed", "specular", "diffuse")):
    """Return the three fractions as arrays after checking each is in [0, 1] and they sum to 1.

    ``names`` are how the three appear in the messages (e.g. TOML keys).
    """
    values = [in_range(n, v, 0.0, 1.0) for n, v in zip(names, (absorbed, specular, diffuse), strict=True)]
    total = values[0] + values[1] + values[2]
    bad = np.abs(total - 1.0) > SUM_TOL
    if bad.any():
        first = np.flatnonzero(bad)[0]
        raise ValueError(f"{' + '.join(names)} must sum to 1, got {float(np.ravel(total)[first])!r}"
                         + (f" (first offender: index {first})" if total.ndim else ""))
    return tuple(np.broadcast_arrays(*values))


@dataclass(frozen=True, slots=True)
class OpticalProperties:
    """Absorbed, specular and diffuse fractions of one face (each in [0, 1], sum 1)."""

    absorbed: float = 1.0
    specular: float = 0.0
    diffuse: float = 0.0

    def __post_init__(self):
        a, s, d = check_fractions(self.absorbed, self.specular, self.diffuse)
        object.__setattr__(self, "absorbed", float(a))
        object.__setattr__(self, "specular", float(s))
        object.__setattr__(self, "diffuse", float(d))


BLACK = OpticalProperties()
"""A fully absorbing face (the default of every body model)."""
