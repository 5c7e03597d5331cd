"""Burn-phase terms of the pointing budget: the ``[burn]`` table, sampled onto the Monte Carlo axes.

A scenario may describe its apogee motor (keys declared in ``scenarios/schema.py``, ``MONTECARLO_SECTIONS``)::

    [burn]
    thrust_N = 400.0
    duration_s = 40.0
    nozzle_arm_m = 0.8               # centre of mass to nozzle throat
    transverse_inertia_kg_m2 = 250.0
    misalignment_sigma_deg = 0.1     # 1 sigma per transverse axis
    com_offset_sigma_mm = 3.0        # lateral, 1 sigma per axis
    nutation_sigma_deg = 0.2         # residual nutation at ignition, 1 sigma per axis

Each cause is a zero-mean circular Gaussian (2-D, ``sigma`` per axis); through the spinning-burn
gains of ``firing/spinning_burn.py`` it becomes a circular Gaussian error of the Delta v
direction with 1-sigma per axis sigma |gain|.  The ignition spin phase is unknown, so the error
is isotropic about each member's spin axis and is added in its East/North chart.  Draws come
from one generator spawned from the plan's seed with the spawn key ``BURN_STREAM`` (block
generators use keys (0,), (1,), ...; this one is beyond any block count).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.tangent_plane import exp_map, tangent_basis
from .spinning_burn import SpinningBurn

#: Spawn key of the burn-term generator (SeedSequence(seed, spawn_key=(BURN_STREAM,))).
BURN_STREAM = 2**31 - 1

#: Budget-term names of the three causes, in draw order.
TERMS = ("thrust_misalignment", "com_offset", "residual_nutation")


@dataclass(frozen=True, slots=True)
class BurnTerms:
    """The burn and the 1-sigma per axis of each cause (rad, m, rad)."""

    burn: SpinningBurn
    misalignment_sigma: float
    com_offset_sigma: float
    nutation_sigma: float

    def sigmas(self) -> dict[str, float]:
        """1-sigma per axis of the Delta v direction error of each term, rad."""
        b = self.burn
        return {"thrust_misalignment": self.misalignment_sigma * abs(b.misalignment_gain),
                "com_offset": self.com_offset_sigma * abs(b.com_offset_gain),
                "residual_nutation": self.nutation_sigma * abs(b.nutation_gain)}

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Delta v direction errors (n, 2) rad of each term, drawn in the order of ``TERMS``."""
        b = self.burn
        gains = (b.misalignment_gain, b.com_offset_gain, b.nutation_gain)
        sig = (self.misalignment_sigma, self.com_offset_sigma, self.nutation_sigma)
        out = {}
        for name, gain, s in zip(TERMS, gains, sig):
            g = rng.standard_normal((n, 2)) * s
            e = gain * (g[:, 0] + 1j * g[:, 1])
            out[name] = np.stack([e.real, e.imag], axis=-1)
        return out


def parse_burn(record, *, axial_inertia: float, spin_rate: float) -> BurnTerms | None:
    """The ``[burn]`` record (``Scenario.burn``, SI) as ``BurnTerms``; None when absent."""
    if record is None:
        return None
    burn = SpinningBurn(thrust=record.thrust, duration=record.duration, nozzle_arm=record.nozzle_arm,
                        axial_inertia=axial_inertia, transverse_inertia=record.transverse_inertia,
                        spin_rate=spin_rate)
    return BurnTerms(burn, record.misalignment_sigma, record.com_offset_sigma, record.nutation_sigma)


def ignition_axes(z, terms: BurnTerms, seed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Delta v directions (N, 3) at ignition: the spin axes ``z`` plus every burn term, and the terms' draws."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(BURN_STREAM,))))
    z = np.asarray(z, dtype=float)
    draws = terms.sample(len(z), rng)
    return exp_map(z, tangent_basis(z), sum(draws.values())), draws
