"""``gtoattitude timeline``: perigees, apogees, shadow, station passes, manoeuvres, determinations and burns over a span.

    gtoattitude timeline SCENARIO --days D -o timeline.csv [--plot timeline.png] [--station NAME ...]

The library call is ``firing.timeline.scenario_timeline`` (models and search:
``propagator/timeline.py``); the CSV is ``store/timeline_csv.py``, the plot
``outputs/timeline_plots.py``.  Output paths are checked before any work.
"""

from __future__ import annotations

import argparse


def _run(args: argparse.Namespace) -> int:
    from ..firing.timeline import scenario_timeline
    from ..models.stations import builtin_station
    from ..outputs.timeline_plots import plot_timeline
    from ..scenarios.loader import load_scenario
    from ..store.paths import check_output
    from ..store.timeline_csv import write_timeline_csv

    output = check_output(args.output, overwrite=args.overwrite, option="-o", suffixes=(".csv",))
    plot = None if args.plot is None else check_output(args.plot, overwrite=args.overwrite, option="--plot",
                                                        suffixes=(".png",))
    if plot is not None and plot.resolve() == output.resolve():
        raise ValueError(f"--plot {str(plot)!r} must differ from -o {str(output)!r}")
    scenario = load_scenario(args.scenario)
    stations = None if not args.station else [builtin_station(name) for name in args.station]
    found = scenario_timeline(scenario, args.days, stations=stations, step=args.step)
    write_timeline_csv(found.events, output)
    if plot is not None:
        plot_timeline(found, plot, title=f"{scenario.name}: timeline")
    counts = {}
    for e in found.events:
        key = f"{e.body} {e.event}" if e.body else e.event
        counts[key] = counts.get(key, 0) + 1
    listed = ", ".join(f"{n} {name}" for name, n in counts.items())
    seen = sorted({e.station for e in found.events if e.station})
    print(f"{output}: {len(found.events)} events over {args.days:g} days ({listed}); stations with passes: "
          f"{', '.join(seen) or 'none'}" + (f"; plot {plot}" if plot is not None else ""))
    return 0


def register(subparsers) -> None:
    """Add the ``timeline`` sub-command."""
    parser = subparsers.add_parser(
        "timeline",
        help="perigees, apogees, Earth/Moon shadow, station passes, manoeuvres, determinations and burns over a span "
             "(CSV, plot)",
        description="List every perigee and apogee, umbra and penumbra of the Earth and the Moon (conical shadow), "
                    "station pass (AOS, LOS, maximum elevation), manoeuvre, determination arc and apogee-motor burn of a "
                    "scenario over --days from its orbit epoch, as a CSV with columns event,body,station,start_utc,end_utc,"
                    "duration_s,max_elevation_deg (empty where a field does not apply), and optionally a Gantt-like "
                    "plot. Stations: --station, else the scenario's [[station]] tables, else the built-in Kourou, "
                    "New Norcia, Malargue and Villafranca (height 0, 5 deg mask).",
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or path to a scenario TOML file")
    parser.add_argument("--days", type=float, required=True, help="length of the span, days, in (0, 3660]")
    parser.add_argument("-o", "--output", required=True, help="CSV file to write")
    parser.add_argument("--plot", default=None, help="PNG file of the Gantt-like plot (UTC axis)")
    parser.add_argument("--station", action="append", metavar="NAME",
                        help="a built-in station (kourou, new-norcia, malargue, villafranca); repeat for several "
                             "(default: the scenario's [[station]] tables, else all four)")
    parser.add_argument("--step", type=float, default=30.0,
                        help="grid step of the event search, s, in [1, 600] (default 30; an interval shorter than "
                             "about two steps whose function has several extrema in it can be missed)")
    parser.add_argument("--overwrite", action="store_true", help="replace existing output files")
    parser.set_defaults(func=_run, compiles=True)
