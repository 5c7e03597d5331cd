"""gtoattitude: free-molecular-flow spin-axis drift of spinning satellites in GTO.

Implements van der Ha, "Free-molecular flow induced attitude changes of spinning satellites
in elliptical orbits" (see ``docs/errata.md`` for where this code departs from the paper).

The names a user needs are importable from here (``from gtoattitude import perigee_kick``);
everything else is internal even if importable.  Each name is imported from its home module
on first use (PEP 562 ``__getattr__``), so ``import gtoattitude`` stays cheap: numba, scipy and
matplotlib load only with the names that need them.

=================  ======================================================================
topic              names
=================  ======================================================================
bodies, flow       ``Box``, ``Cylinder``, ``FlowConditions``, ``surface_coefficients``
atmosphere         ``ExponentialAtmosphere``, ``PiecewiseExponentialAtmosphere``,
                   ``NRLMSISAtmosphere``, ``DensityVariability``
orbit, frames      ``KeplerElements`` (osculating or J2 mean, EME2000, UTC epochs),
                   ``perigee_frame`` (Eq. 59b), ``state_vectors``, ``elements_from_state``,
                   ``sun_direction``
sky vectors        ``unit_from_radec``, ``radec_from_unit``, ``angle_between``
one perigee pass   ``perigee_kick``, ``KickResult``, ``spin_axis_from_cone_clock``,
                   ``cone_clock_angles``
revolutions        ``EnsembleState``, ``PropagationModel``, ``propagate_ensemble``, ``History``
scenarios          ``load_scenario``, ``builtin_names``, ``build_setup``, ``run_scenario``
Sun-sensor filter  ``load_filter_scenario``, ``FilterConfig``, ``run_filters``
Monte Carlo, plan  ``problem_from_scenario``, ``run_montecarlo``, ``plan_firing``,
                   ``attitude_statistics``
timeline           ``scenario_timeline`` (perigees, shadow, station passes, manoeuvres),
                   ``Station``
=================  ======================================================================

``run_filters`` is ``estimation.filter_monte_carlo.monte_carlo`` (truth, measurements and EKF/UKF runs).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_HOMES = {
    "Box": "models.geometry", "Cylinder": "models.geometry",
    "FlowConditions": "models.fmf", "surface_coefficients": "models.fmf",
    "ExponentialAtmosphere": "models.atmosphere", "PiecewiseExponentialAtmosphere": "models.atmosphere",
    "NRLMSISAtmosphere": "models.atmosphere", "DensityVariability": "models.variability",
    "sun_direction": "models.sun",
    "unit_from_radec": "models.vectors", "radec_from_unit": "models.vectors", "angle_between": "models.vectors",
    "KeplerElements": "propagator.orbit.kepler", "perigee_frame": "propagator.orbit.kepler", "state_vectors": "propagator.orbit.kepler",
    "elements_from_state": "propagator.orbit.kepler",
    "perigee_kick": "propagator.kick.perigee_kick", "KickResult": "propagator.kick.perigee_kick",
    "spin_axis_from_cone_clock": "propagator.kick.perigee_kick", "cone_clock_angles": "propagator.kick.perigee_kick",
    "EnsembleState": "propagator.loop.state", "PropagationModel": "propagator.loop.model",
    "propagate_ensemble": "propagator.loop.revolutions", "History": "propagator.loop.revolutions",
    "load_scenario": "scenarios.loader", "builtin_names": "scenarios.loader",
    "build_setup": "scenarios.build", "run_scenario": "scenarios.build",
    "load_filter_scenario": "estimation.config", "FilterConfig": "estimation.config",
    "run_filters": "estimation.filter_monte_carlo:monte_carlo",
    "problem_from_scenario": "montecarlo.propagation", "run_montecarlo": "montecarlo.runner",
    "plan_firing": "firing.planning", "attitude_statistics": "firing.planning",
    "scenario_timeline": "firing.timeline", "Station": "models.stations",
}
"""Public name -> home module (``module:attribute`` where the name differs)."""

__all__ = ["__version__", *_HOMES]


def __getattr__(name: str):
    """Import a public name from its home module on first use."""
    if name not in _HOMES:
        raise AttributeError(f"module 'gtoattitude' has no attribute {name!r}")
    module, _, attribute = _HOMES[name].partition(":")
    return getattr(importlib.import_module(f"{__name__}.{module}"), attribute or name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))
