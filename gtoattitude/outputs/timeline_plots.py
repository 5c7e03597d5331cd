"""The timeline as a Gantt-like PNG (``gtoattitude timeline --plot``).

One lane per kind of interval (the shadow of each body, the chain's manoeuvres, determination arcs and burns, each
station), the intervals as bars on a UTC axis, perigees and instant events as ticks on their
own lane (apogees are left out: half-way between the perigees).  Written to a temporary file
and moved into place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import dates as mdates
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .png import save_png

_COLOURS = {"umbra": "#222222", "penumbra": "#888888", "annular": "#aa7722", "pass": "#1f5fa8",
            "manoeuvre": "#2e8b57", "determination": "#d4a017", "burn": "#b22222"}


def _lane(e) -> str:
    if e.event == "pass":
        return e.station
    if e.body:
        return f"{e.body} {e.event}"
    return e.event


def _dates(t) -> float:
    return float(mdates.date2num(np.asarray(t, dtype="datetime64[ms]")))


def plot_timeline(timeline, path, *, title: str) -> Path:
    """Gantt-like PNG of a ``propagator.timeline.Timeline`` over its UTC span at ``path``."""
    events, start, end = timeline.events, timeline.start, timeline.end

    def group(e) -> int:  # shadows, then the chain's windows and perigees, then the stations
        return 0 if e.body else 2 if e.event == "pass" else 1

    shown = [e for e in events if e.event != "apogee"]
    order = []
    for e in sorted(shown, key=lambda e: (group(e), _lane(e))):
        if _lane(e) not in order:
            order.append(_lane(e))
    fig = Figure(figsize=(10, 1.2 + 0.4 * max(len(order), 1)), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for e in shown:
        y, t0 = order.index(_lane(e)), _dates(e.start)
        colour = _COLOURS.get(e.event, "#6a5acd")
        if e.end is None:  # an instant: a tick across its lane
            ax.plot([t0, t0], [y - 0.35, y + 0.35], color=colour if e.event != "perigee" else "#b22222",
                    linewidth=1.0)
        else:
            ax.broken_barh([(t0, max(_dates(e.end) - t0, 1e-6))], (y - 0.35, 0.7), color=colour)
    ax.set_yticks(range(len(order)), order)
    ax.set_ylim(len(order) - 0.5, -0.5)
    locator = mdates.AutoDateLocator()
    ax.xaxis.set_major_locator(locator)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(locator))
    ax.set_xlabel("UTC")
    ax.grid(True, axis="x", alpha=0.3)
    ax.set_xlim(_dates(start), _dates(end))
    span = " .. ".join(np.datetime_as_string(np.asarray([start, end], dtype="datetime64[m]"))) + " UTC"
    ax.set_title(f"{title}\n{span}", fontsize=11)
    target = Path(path)
    save_png(fig, target)
    return target
