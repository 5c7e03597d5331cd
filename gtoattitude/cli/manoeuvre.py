"""``gtoattitude manoeuvre``: the reorientation pulse sequences of the scenario's manoeuvres, the last to the pre-biased target."""

from __future__ import annotations


def register(subparsers) -> None:
    """Add the ``manoeuvre`` sub-command."""
    parser = subparsers.add_parser(
        "manoeuvre", help="reorientation by axial-thruster pulses: rhumb line or great circle, checks, dispersion",
        description="Plan the scenario's [[manoeuvre]] tables in apogee order: each from the predicted (or "
                    "determined) axis at its apogee to its target, the last one's pre-biased for the drift to the "
                    "firing apogee ([firing] table), as pulses "
                    "of the axial thrusters: number, width, firing phase from the Sun pulse, duration, propellant; "
                    "Sun aspect, Earth-sensor visibility and eclipse along the path; the endpoint dispersion of the "
                    "execution errors (Monte Carlo and linear analysis).",
    )
    parser.add_argument("scenario", help="built-in scenario name or path to a scenario .toml with a [[manoeuvre]]")
    parser.add_argument("--path", choices=("rhumb", "great-circle"), help="override [[manoeuvre]].path (of every manoeuvre)")
    parser.add_argument("--initial-from", metavar="RESULT_H5",
                        help="start from a filter or batch file's last estimate before the manoeuvre")
    parser.add_argument("--filter-method", choices=("ekf", "ukf"), help="which estimate of a filter file's --initial-from")
    parser.add_argument("--to-ra-deg", type=float, help="last manoeuvre's target RA, deg (default: the pre-bias for [firing])")
    parser.add_argument("--to-dec-deg", type=float, help="last manoeuvre's target Dec, deg")
    parser.add_argument("--samples", type=int, default=10000, help="Monte Carlo samples of the execution errors "
                        "(default 10000; 0: none)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the execution-error Monte Carlo (default 0)")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Plan the manoeuvre and print its summary."""
    import numpy as np

    from ..firing.operations import manoeuvre_from_scenario
    from ..models.vectors import unit_from_radec
    from ..outputs.plan_report import format_manoeuvre

    from ._options import check_seed

    if args.samples < 0:
        raise ValueError(f"--samples must be >= 0, got {args.samples}")
    check_seed(args.seed)
    if (args.to_ra_deg is None) != (args.to_dec_deg is None):
        raise ValueError("give both --to-ra-deg and --to-dec-deg, or neither")
    if args.to_dec_deg is not None and not -90.0 <= args.to_dec_deg <= 90.0:
        raise ValueError(f"--to-dec-deg must be in [-90, 90] deg, got {args.to_dec_deg!r}")
    to = None if args.to_ra_deg is None else unit_from_radec(np.radians(args.to_ra_deg), np.radians(args.to_dec_deg))
    plans, prebias = manoeuvre_from_scenario(args.scenario, path=args.path, estimate_file=args.initial_from,
                                             filter_method=args.filter_method, target=to)
    ends = None
    if args.samples:
        from ..firing.reorientation import dispersed_endpoints

        # one generator per manoeuvre, spawned from the seed: each sequence's draws do not depend on the others
        rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(args.seed).spawn(len(plans))]
        ends = [dispersed_endpoints(m.sequence, m.model.sun, m.event.thrusters, m.event.errors, args.samples, rng)
                for m, rng in zip(plans, rngs)]
    print(format_manoeuvre(plans, prebias=prebias, ends=ends), end="")
    return 0
