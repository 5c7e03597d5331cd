"""A stand-in ensemble model for the Monte Carlo tests: the leading-order kick of Eq. (57b).

Per pass the axis moves by eps (z x eta_p) with eps proportional to the density factor and
to 1/H (Eq. 57c), and the argument of perigee advances by a fixed J2-like rate; nonlinear in
the attitude (z x eta_p), smooth in every input.  It implements the ``EnsembleModel`` protocol
of ``gtoattitude.montecarlo.runner`` in a few lines, so the runner, engines, checkpointing and
planning can be tested quickly and independently of the full propagator.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from gtoattitude.models.vectors import unit_from_radec
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET, apply_attitude_offset

NOMINAL_H = 2412.0  # N m s, Table 3 of the paper


def _perigee_eta(i, raan, argp):
    """eta_p (row 2 of A, Eq. 59b) for arrays of angles, rad -> (n, 3)."""
    ci, si, cO, sO, cw, sw = np.cos(i), np.sin(i), np.cos(raan), np.sin(raan), np.cos(argp), np.sin(argp)
    return np.stack([-sw * cO - cw * sO * ci, -sw * sO + cw * cO * ci, cw * si], axis=-1)


@dataclass(frozen=True)
class StandInModel:
    n_revolutions: int = 5
    initial_axis: np.ndarray = field(default_factory=lambda: unit_from_radec(np.radians(30.0), np.radians(-20.0)))
    eps0: float = 2e-3  # rad per pass at nominal inputs (a few x the MARECS-A 0.05 deg, to be visible)
    argp_rate: float = np.radians(0.4)  # rad per revolution, a GTO-like J2 rate
    label: str = "stand-in"

    def nominal_inputs(self):
        return {"density_multiplier": 1.0, "sigma_d": 0.95, "angular_momentum": NOMINAL_H,
                "arg_perigee": np.radians(174.8)}  # SI, as ScenarioEnsembleModel

    def identity(self):
        return {"model": "stand-in", "n_revolutions": self.n_revolutions, "axis": self.initial_axis.tolist(),
                "eps0": self.eps0, "argp_rate": self.argp_rate}

    def with_initial_axis(self, axis):
        return dataclasses.replace(self, initial_axis=np.asarray(axis, dtype=float))

    def with_revolutions(self, n):
        return dataclasses.replace(self, n_revolutions=int(n))

    def evaluate(self, inputs, *, variability, rngs, block_sizes):
        z0 = apply_attitude_offset(self.initial_axis, inputs[ATTITUDE_OFFSET])
        n = len(z0)
        base = self.eps0 * inputs["density_multiplier"] * (NOMINAL_H / inputs["angular_momentum"]) * (
            0.5 + 0.5 * inputs["sigma_d"])
        argp = inputs["arg_perigee"]
        starts = np.cumsum([0] + list(block_sizes))
        x = np.zeros(n)
        z, path = z0.copy(), np.zeros(n)
        for k in range(self.n_revolutions):
            if variability is not None:
                for rng, a, b in zip(rngs, starts[:-1], starts[1:]):
                    x[a:b] = variability.initial(rng, b - a) if k == 0 else variability.step(x[a:b], rng)
            eta = _perigee_eta(np.radians(10.565), np.radians(273.7), argp + k * self.argp_rate)
            dz = (base * np.exp(x))[:, None] * np.cross(z, eta)
            z = z + dz
            z /= np.linalg.norm(z, axis=-1, keepdims=True)
            path += np.linalg.norm(dz, axis=-1)
        change = np.arctan2(np.linalg.norm(np.cross(z0, z), axis=-1), np.sum(z0 * z, axis=-1))
        return {"z_initial": z0, "z_final": z, "attitude_change": change, "path_length": path,
                "status": np.zeros(n, dtype=np.int8)}
