"""The operational products of a firing plan (``gtoattitude plan --ccsds-dir DIR``), written through ``store/``.

In ``DIR``:

=====================  ==========================================================================
``target.apm``         CCSDS APM of the target spin axis at the firing epoch: the scenario's spin
                       rate, object name and ID, the predicted axis's 2 x 2 covariance as comments
``firing.opm``         CCSDS OPM of the nominal osculating state at the firing apogee (the
                       ephemeris below at that epoch) with one maneuver block per reorientation
                       and the apogee-motor burn (``firing.commands``: a maneuver block with its
                       mass change when the scenario has an ``[engine]`` and a mass, else a
                       COMMENT saying what is missing)
``before-firing.oem``  CCSDS OEM of the nominal orbit from the last perigee pass before the
                       firing to the firing apogee (``propagator.ephemeris``, the plan's model)
``after-firing.oem``   CCSDS OEM of one revolution of the orbit the burn reaches (its post-burn
                       osculating state made mean and moved with the same model), with an AMF target
``pulses.csv``         command list of every reorientation pulse, with ``[[manoeuvre]]``
``burns.csv``          command list of the burns (the apogee-motor firing), with an AMF target
=====================  ==========================================================================

Frame EME2000, time scale UTC in every file; KVN messages.  The states are those of
``propagator.ephemeris`` (with the Sun's and Moon's part of a that ``luni_solar`` takes out
of the mean a): at MARECS-A's firing apogee they lie 73 m from the plan's own nominal state
(``apogee_state``, without that part), which moves the burn's Delta v by ~1e-6 of itself;
the burn's Delta v is the plan's.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..constants import R_EARTH
from ..propagator.ephemeris import osculating_states
from ..propagator.orbit import j2, luni_solar
from ..propagator.orbit.kepler import KeplerElements, elements_from_state
from ..store.ccsds import SpaceObject
from ..store.ccsds_apm import write_target_apm
from ..store.csv_tables import write_burns_csv, write_pulses_csv
from ..store.oem import write_oem
from ..store.opm import write_opm
from ..store.run_products import OEM_STEP, ephemeris_epochs
from .commands import (amf_burn_record, amf_engine_burn, amf_maneuver, manoeuvre_maneuvers, manoeuvre_mass,
                       pulse_records)


def plan_product_paths(directory, *, manoeuvres: bool, amf: bool, overwrite: bool) -> dict[str, Path]:
    """The files ``plan --ccsds-dir`` will write (module table); raises before any work if one is in the way.

    Raises
    ------
    FileNotFoundError
        ``directory`` is not an existing folder.
    FileExistsError
        One of the files exists and ``overwrite`` is False.
    """
    from ..store.paths import check_output

    folder = Path(directory)
    if not folder.is_dir():
        raise FileNotFoundError(f"--ccsds-dir {directory}: not an existing folder")
    names = ["target.apm", "firing.opm", "before-firing.oem"]
    names += ["pulses.csv"] if manoeuvres else []
    names += ["after-firing.oem", "burns.csv"] if amf else []
    return {name: check_output(folder / name, overwrite=overwrite, option="--ccsds-dir") for name in names}


def _one(elements: KeplerElements) -> KeplerElements:
    """Elements of shape () as shape (1,) (the starts of ``osculating_states``)."""
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    return KeplerElements(*(np.atleast_1d(getattr(elements, f)) for f in fields),
                          np.atleast_1d(np.asarray(elements.epoch, dtype="datetime64[ns]")),
                          element_type=elements.element_type)


def write_plan_products(paths: dict, plan, model, tables, *, step: float = OEM_STEP) -> list[Path]:
    """Write the products of ``plan`` (a ``FiringPlan``) to ``paths`` (:func:`plan_product_paths`).

    ``model`` is the plan's ``ScenarioEnsembleModel`` (propagating to the firing apogee),
    ``tables`` the scenario's records (``Scenario.records``: object, spin rate, masses, ``[burn]``).
    """
    space_object = SpaceObject.from_scenario(tables)
    spin_rate = tables.attitude.spin_rate
    engine_burn = amf_engine_burn(plan, tables) if plan.amf is not None else None
    written = [write_target_apm(paths["target.apm"], plan.target, epoch=plan.firing_epoch, space_object=space_object,
                                spin_rate=spin_rate, covariance=plan.stats.covariance,
                                comment=f"target spin axis of the firing plan of {plan.scenario}, apogee "
                                        f"{plan.firing_apogee}")]
    epoch, _, _, perigee = model.apogee_state(plan.firing_apogee)
    propagation = dataclasses.replace(model.setup.model, variability=None)
    epoch = np.datetime64(epoch, "us")  # the messages' resolution
    (r,), (v,) = osculating_states(_one(perigee), np.atleast_1d(epoch), propagation)
    maneuvers = []
    if plan.manoeuvres:
        maneuvers += manoeuvre_maneuvers(plan.manoeuvres, manoeuvre_mass(tables))
    if plan.amf is not None:
        maneuvers.append(amf_maneuver(plan, engine_burn))
    written.append(write_opm(paths["firing.opm"], space_object, epoch, r, v, maneuvers, mu=model.setup.model.mu,
                             comment=[f"nominal osculating state at the firing apogee {plan.firing_apogee}: the "
                                      "last state of before-firing.oem"]))
    epochs = ephemeris_epochs(perigee.epoch, epoch, step)
    rs, vs = osculating_states(_one(perigee), epochs, propagation)
    written.append(write_oem(paths["before-firing.oem"], space_object, epochs, rs, vs, comment=[
        f"nominal orbit from the perigee pass {plan.firing_apogee} to the firing apogee (mean elements of the "
        "revolution loop plus the J2 short-period terms)"]))
    if "pulses.csv" in paths:
        written.append(write_pulses_csv(paths["pulses.csv"], pulse_records(plan.manoeuvres)))
    if plan.amf is not None:
        after = elements_from_state(r, v + np.asarray(plan.amf.burn.delta_v, dtype=float), epoch,
                                    propagation.mu)
        if propagation.luni_solar:
            mean = luni_solar.osculating_to_mean(after, mu=propagation.mu)
        elif propagation.j2:
            mean = j2.osculating_to_mean(after)
        else:
            mean = after.with_(element_type="mean")
        period = 2.0 * np.pi * np.sqrt(float(mean.a) ** 3 / propagation.mu)
        epochs = ephemeris_epochs(epoch, np.datetime64(epoch, "ns") + np.timedelta64(int(period * 1e9), "ns"), step)
        rs, vs = osculating_states(_one(mean), epochs, propagation)
        written.append(write_oem(paths["after-firing.oem"], space_object, epochs, rs, vs, comment=[
            "one revolution of the orbit reached by the impulsive apogee-motor burn (post-burn osculating state "
            "made mean, moved as the revolution loop moves mean elements, plus the J2 short-period terms)"]))
        orbit_after = (float(after.a * (1.0 - after.e)) - R_EARTH, float(after.a * (1.0 + after.e)) - R_EARTH,
                       float(after.i), float(after.raan))
        written.append(write_burns_csv(paths["burns.csv"], [amf_burn_record(
            plan, engine_burn.duration, engine_burn.thrust, engine_burn.propellant, mass=engine_burn.mass,
            orbit_after=orbit_after)]))
    return written
