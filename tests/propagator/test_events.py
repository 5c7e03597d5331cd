"""The event search against closed-form roots and extrema (propagator/events.py)."""

import numpy as np
import pytest

from gtoattitude.propagator.events import XTOL, golden_minimum, interval_minima, negative_intervals, time_grid


def test_sign_changes_of_a_cosine_are_its_closed_form_roots():
    # cos(t / 7) + 0.3 < 0 between 7 arccos(-0.3) and 7 (2 pi - arccos(-0.3)), every 14 pi s
    t = time_grid(200.0, 10.0)
    found = negative_intervals(lambda s: np.cos(s / 7.0) + 0.3, t)
    first, period = 7.0 * np.arccos(-0.3), 14.0 * np.pi
    k = np.arange(5)  # five intervals in 200 s, the last still open at the grid's end
    expected = np.stack([period * k + first, np.minimum(period * (k + 1) - first, 200.0)], axis=1)
    assert found.shape == expected.shape
    assert np.max(np.abs(found - expected)) < XTOL


def test_an_interval_shorter_than_the_step_is_found_by_its_refined_extremum():
    # (t - 33.3)^2 - 0.01 < 0 on (33.2, 33.4): 0.2 s wide, no grid point of the 10 s grid inside
    found = negative_intervals(lambda s: (s - 33.3) ** 2 - 0.01, time_grid(100.0, 10.0))
    assert found == pytest.approx(np.array([[33.2, 33.4]]), abs=XTOL)
    # the mirror case: a short positive bump inside a negative stretch splits it in two
    found = negative_intervals(lambda s: 0.01 - (s - 66.6) ** 2, time_grid(100.0, 10.0))
    assert found == pytest.approx(np.array([[0.0, 66.5], [66.7, 100.0]]), abs=XTOL)


def test_golden_minimum_and_interval_minima_find_closed_form_minima():
    centres = np.array([0.3, 1.7, 5.0])
    x, f = golden_minimum(lambda s: (s - centres) ** 2, [0.0, 1.0, 0.0], [1.0, 2.0, 4.0])
    assert x == pytest.approx([0.3, 1.7, 4.0], abs=XTOL)  # the third is monotonic: its end
    assert f[2] == pytest.approx(1.0)
    t = time_grid(100.0, 10.0)
    x, f = interval_minima(lambda s: -np.sin(s / 10.0), t, [[0.0, 30.0], [60.0, 100.0]])
    assert x == pytest.approx([5 * np.pi, 25 * np.pi], abs=XTOL)  # the peaks of sin(t / 10) at 15.7 s and 78.5 s
    assert f == pytest.approx(-np.sin(x / 10.0))


def test_bad_grids_and_functions_are_refused():
    with pytest.raises(ValueError, match="step must be in"):
        time_grid(10.0, 20.0)
    with pytest.raises(ValueError, match="duration must be a positive"):
        time_grid(0.0, 1.0)
    with pytest.raises(ValueError, match="g must return finite values"):
        negative_intervals(lambda s: s * np.nan, time_grid(10.0, 1.0))
