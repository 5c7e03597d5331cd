"""The shared plot axes (outputs/sky.py): sky convention, plain ticks, honest y ranges, dated pass axes."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from gtoattitude.outputs.sky import pass_axis, plain_y, sky_axes, unwrap_ra


def _axes():
    fig = Figure()
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _labels(fig, axis):
    fig.canvas.draw()
    return [t.get_text() for t in axis.get_ticklabels() if t.get_text()]


def test_ra_across_zero_is_one_piece_labelled_in_0_360_increasing_to_the_left():
    ra = unwrap_ra([359.0, 359.5, 0.2, 1.0], 359.5)
    np.testing.assert_allclose(ra, [359.0, 359.5, 360.2, 361.0], rtol=0, atol=1e-12)  # exact shifts of 360
    fig, ax = _axes()
    ax.plot(ra, [-7.0, -7.2, -7.4, -7.6])
    sky_axes(ax, ra, [-7.0, -7.6], dec_reference_deg=-7.3)
    assert ax.xaxis_inverted()
    values = [float(t) for t in _labels(fig, ax.xaxis)]
    assert values and all(0.0 <= v < 360.0 for v in values)
    # 2 deg x cos(7.3 deg) of RA against 0.6 deg of Dec: comparable, drawn at equal angular scale
    assert ax.get_aspect() == 1.0 / np.cos(np.radians(-7.3))


def test_no_equal_scale_when_the_extents_differ_by_more_than_twenty():
    fig, ax = _axes()
    ra, dec = [358.63, 358.70], [-6.8774, -6.8770]  # the MARECS-A track: 0.07 deg by 0.0004 deg
    ax.plot(ra, dec)
    sky_axes(ax, ra, dec, dec_reference_deg=-6.877)
    assert ax.get_aspect() == "auto"


def test_plain_ticks_and_a_minimum_span():
    fig, ax = _axes()
    altitude_km = [199.889, 199.882, 199.876]  # MARECS-A's three perigees
    ax.plot([1, 2, 3], altitude_km)
    plain_y(ax, altitude_km, min_span=10.0)
    fig.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() == ""
    low, high = ax.get_ylim()
    assert high - low >= 10.0 and low < min(altitude_km) and high > max(altitude_km)


def test_from_zero():
    fig, ax = _axes()
    plain_y(ax, [0.068, 0.069], from_zero=True)
    assert ax.get_ylim()[0] == 0.0


def test_pass_axis_shows_the_dates():
    fig, ax = _axes()
    epochs = np.array(["1981-12-20T00:00", "1981-12-20T10:27", "NaT"], dtype="datetime64[ns]")
    ax.plot([1, 2, 3], [0.0, 1.0, 2.0])
    pass_axis(ax, epochs)
    labels = _labels(fig, ax.xaxis)
    assert "1\n12-20 00:00" in labels and "2\n12-20 10:27" in labels and "3" in labels
    assert ax.get_xlabel() == "perigee pass and its date (MM-DD hh:mm UTC, 1981)"
