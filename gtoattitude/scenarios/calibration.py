"""A scenario calibrated by a fitted FMF scale factor: the density multiplier scaled by k, its spread added.

The kick is linear in the density, so a batch fit's scale factor k (``estimation/batch.py``)
calibrates the atmosphere: ``atmosphere.density_multiplier`` becomes k times its value, and a
``[dispersions.density_multiplier]`` log-normal of sigma_ln = sigma_k / k (first order; the
median is the fitted value) carries the uncertainty of k into ``montecarlo`` and ``plan``.

The text is edited as a TOML document (``tomlkit``: the user's comments and layout kept), and the
result goes through the scenario schema (``loader.parse_scenario``) before it is returned, so a
calibrated file is always a valid scenario.
"""

from __future__ import annotations

import tomlkit

from .loader import parse_scenario
from .schema import ScenarioError


def calibrated_text(scenario, k: float, sigma_k: float) -> str:
    """The TOML text of ``scenario`` with its density multiplier scaled by ``k`` and a k-dispersion added.

    Raises
    ------
    ValueError
        ``k`` not positive and finite, ``sigma_k`` negative, or the scenario already disperses
        the density multiplier (the fit would replace the user's spread: remove it first).
    """
    if not (k > 0.0 and k < float("inf")):
        raise ValueError(f"the FMF scale factor must be positive and finite to calibrate, got k = {k!r}")
    if not sigma_k >= 0.0:
        raise ValueError(f"sigma_k must be >= 0, got {sigma_k!r}")
    doc = tomlkit.parse(scenario.text)
    dispersions = doc.get("dispersions", {})
    if "density_multiplier" in dispersions:
        raise ValueError(f"{scenario.source}: already has [dispersions.density_multiplier]; --calibrate writes "
                         "its own (log-normal, sigma_ln = sigma_k / k), remove the table first")
    if "atmosphere" not in doc:
        doc.add("atmosphere", tomlkit.table())
    atmosphere = doc["atmosphere"]
    nominal = scenario.values["atmosphere"]["density_multiplier"]
    atmosphere["density_multiplier"] = nominal * k
    atmosphere["density_multiplier"].comment(f"calibrated: {nominal!r} x k, k = {k:.5f} +- {sigma_k:.5f} (1 sigma)")
    spread = tomlkit.table()
    spread.add(tomlkit.comment(f"calibrated: sigma_ln = sigma_k / k = {sigma_k:.5f} / {k:.5f}"))
    spread.add("distribution", "lognormal")
    spread.add("sigma_ln", sigma_k / k)
    if "dispersions" not in doc:
        doc.add("dispersions", tomlkit.table(is_super_table=True))
    doc["dispersions"]["density_multiplier"] = spread
    text = tomlkit.dumps(doc)
    try:
        parse_scenario(text, f"{scenario.source} (calibrated)", scenario.base_dir)
    except ScenarioError as exc:  # a schema rule the calibrated values break: say so, write nothing
        raise ValueError(f"the calibrated scenario is not valid: {exc}") from None
    return text
