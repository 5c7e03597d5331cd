"""The operational-product options of ``propagate`` (CCSDS OEM, AEM, OPM; CSV pulse list), checked before any work."""

from __future__ import annotations


def add_product_options(p) -> None:
    """Add ``--oem``, ``--oem-start``, ``--oem-stop``, ``--oem-step``, ``--aem``, ``--opm`` and ``--pulses-csv``."""
    p.add_argument("--oem", metavar="FILE", help="write member 0's orbit as a CCSDS OEM (FILE.xml: XML, else KVN; "
                                                 "through [[apogee_burn]] burns, a segment per coasting arc and burn)")
    p.add_argument("--oem-start", metavar="UTC", help="first epoch of the OEM (ISO, UTC; default: the run's start)")
    p.add_argument("--oem-stop", metavar="UTC", help="last epoch of the OEM (ISO, UTC; default: the last pass)")
    p.add_argument("--oem-step", type=float, metavar="S",
                   help="OEM state spacing, s (default: store.run_products.OEM_STEP, 10 s, for a degree-7 Lagrange "
                        "interpolation within 1e-6 of the states at a GTO perigee)")
    p.add_argument("--aem", metavar="FILE", help="write the spin axis as a CCSDS AEM, one segment a revolution: member 0's, "
                                                 "or with --samples > 1 the ensemble's mean and FILE.covariance.csv")
    p.add_argument("--opm", metavar="FILE", help="write the initial orbit as a CCSDS OPM with one maneuver block per "
                                                 "[[manoeuvre]] or [[apogee_burn]] flown")
    p.add_argument("--pulses-csv", metavar="FILE", help="write the command list of every reorientation pulse (CSV)")


def _utc(option: str, text):
    import numpy as np

    if text is None:
        return None
    try:
        return np.datetime64(str(text).replace("Z", ""), "ns")
    except ValueError:
        raise ValueError(f"{option} must be an ISO UTC date-time, got {text!r}") from None


def check_product_options(args, scenario, t0) -> dict:
    """The checked product paths and span; raises before any work (existing file, bad folder, bad value)."""
    import numpy as np

    from ..firing.commands import MASS_SOURCES, manoeuvre_mass
    from ..store.paths import check_output

    paths = {name: check_output(getattr(args, name), overwrite=args.overwrite, option=f"--{name.replace('_', '-')}",
                                suffixes=(".csv",) if name == "pulses_csv" else ())
             for name in ("oem", "aem", "opm", "pulses_csv") if getattr(args, name)}
    from ..store.run_products import OEM_STEP

    if "aem" in paths and args.samples > 1:  # the ensemble's AEM has its covariance beside it
        check_output(f"{paths['aem']}.covariance.csv", overwrite=args.overwrite, option="--aem")
    start, stop = _utc("--oem-start", args.oem_start), _utc("--oem-stop", args.oem_stop)
    step = OEM_STEP if args.oem_step is None else args.oem_step
    if not np.isfinite(step) or step <= 0.0:
        raise ValueError(f"--oem-step must be > 0 s, got {step!r}")
    if start is not None and start < t0:
        raise ValueError(f"--oem-start {args.oem_start} is before the scenario's epoch {np.datetime_as_string(t0)}")
    if start is not None and stop is not None and stop <= start:
        raise ValueError(f"--oem-stop {args.oem_stop} must be after --oem-start {args.oem_start}")
    if (start is not None or stop is not None or args.oem_step is not None) and "oem" not in paths:
        raise ValueError("--oem-start, --oem-stop and --oem-step need --oem FILE")
    if "opm" in paths and scenario.manoeuvres and manoeuvre_mass(scenario.records) is None:
        raise ValueError(f"--opm with [[manoeuvre]] needs the satellite mass: {MASS_SOURCES}")
    if "pulses_csv" in paths and not scenario.manoeuvres:
        raise ValueError("--pulses-csv needs a [[manoeuvre]] in the scenario: it has no reorientation pulses")
    return dict(paths=paths, start=start, stop=stop, step=float(step))


def check_campaign_products(checked: dict, args, scenario) -> None:
    """What a run through ``[[apogee_burn]]`` burns cannot write; raises before any work."""
    if "aem" in checked["paths"] and args.samples > 1:
        raise ValueError(f"--aem with --samples {args.samples}: a scenario with [[apogee_burn]] tables "
                         f"({scenario.name}) writes member 0's spin axis only; use --samples 1")
    for name in ("oem", "aem"):  # their segments are cut at the burns only, not at the chain's slews and pushes
        if name in checked["paths"] and scenario.manoeuvres:
            raise ValueError(f"--{name}: not written for a scenario with both [[apogee_burn]] and [[manoeuvre]] "
                             f"tables ({scenario.name}); --opm and --pulses-csv are")


def write_campaign_products(checked: dict, scenario, setup, run_arrays, flown, engine, plans=()) -> list:
    """Write the requested products of a run through a campaign (``flown``: ``firing.campaign.CampaignRun``;
    ``plans``: the ``ManoeuvrePlan`` chain flown before the burns)."""
    from ..firing import campaign_products as cp
    from ..firing.commands import manoeuvre_maneuvers, manoeuvre_mass
    from ..store.ccsds import SpaceObject

    paths, written = checked["paths"], []
    space_object = SpaceObject.from_scenario(scenario.records)
    burns = flown.plan.records[:flown.n_flown]
    if "oem" in paths:
        written.append(cp.write_campaign_oem(paths["oem"], space_object, run_arrays.initial, run_arrays.records, burns,
                                             engine, setup.model, start=checked["start"], stop=checked["stop"],
                                             step=checked["step"]))
    if "aem" in paths:
        written.append(cp.write_campaign_aem(paths["aem"], space_object, run_arrays.initial, run_arrays.records, burns,
                                             scenario.attitude.axial_inertia))
    if "opm" in paths:
        chain = manoeuvre_maneuvers(plans, manoeuvre_mass(scenario.records)) if plans else []
        written.append(_initial_opm(paths["opm"], space_object, run_arrays, setup,
                                    chain + cp.campaign_maneuvers(burns)))
    if "pulses_csv" in paths:
        written.append(_pulses_csv(paths["pulses_csv"], plans))
    return written


def _pulses_csv(path, plans):
    from ..firing.commands import pulse_records
    from ..store.csv_tables import write_pulses_csv

    return write_pulses_csv(path, pulse_records(plans))


def _initial_opm(path, space_object, run_arrays, setup, maneuvers):
    from ..store.opm import write_opm
    from ..store.run_products import member_mean_elements, osculating_states

    mean = member_mean_elements(run_arrays.initial, run_arrays.records)
    r, v = osculating_states(mean, mean.epoch[:1], setup.model)
    return write_opm(path, space_object, mean.epoch[0], r[0], v[0], maneuvers, mu=setup.model.mu,
                     comment=["initial osculating state of the run (the first state of its OEM)"])


def write_products(checked: dict, scenario, setup, run_arrays, plans) -> list:
    """Write the requested products of a finished run (``plans``: its ``ManoeuvrePlan`` chain); returns the paths."""
    from ..store.ccsds import SpaceObject

    paths, written = checked["paths"], []
    space_object = SpaceObject.from_scenario(scenario.records)
    if "oem" in paths:
        from ..store.run_products import write_run_oem

        from ..firing.commands import manoeuvre_mass
        from ..firing.propellant import manoeuvre_impulses

        written.append(write_run_oem(paths["oem"], space_object, run_arrays.initial, run_arrays.records, setup.model,
                                     start=checked["start"], stop=checked["stop"], step=checked["step"],
                                     impulses=manoeuvre_impulses(plans, manoeuvre_mass(scenario.records))))
    if "aem" in paths:
        from ..store.run_products import write_run_aem

        inertia = scenario.attitude.axial_inertia
        if run_arrays.n_members > 1:
            from ..store.run_products import write_ensemble_aem

            written += write_ensemble_aem(paths["aem"], space_object, run_arrays.initial, run_arrays.records, inertia)
        else:
            written.append(write_run_aem(paths["aem"], space_object, run_arrays.initial, run_arrays.records, inertia))
    if "opm" in paths:
        from ..firing.commands import manoeuvre_maneuvers, manoeuvre_mass

        maneuvers = manoeuvre_maneuvers(plans, manoeuvre_mass(scenario.records)) if plans else []
        written.append(_initial_opm(paths["opm"], space_object, run_arrays, setup, maneuvers))
    if "pulses_csv" in paths:
        written.append(_pulses_csv(paths["pulses_csv"], plans))
    return written
