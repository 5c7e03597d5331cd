"""Dispersed orbits as the nominal orbit plus a map per pass, quadratic in each deviation.

Without drag decay an orbit does not depend on the attitude: a member's mean elements and
epoch at pass k are a function of its state before the pass alone.  For members near the
nominal orbit that function is replaced by its expansion about the nominal orbit's own state
x_ref(k) before pass k, linear plus the square of each component of the deviation
d = x_m - x_ref(k):

    x'_m = x'_ref(k) + T_k d + C_k (d * d) / 2,                                      (1)
    o_m  = o_ref(k)  + S_k d' + D_k (d' * d') / 2,   d' = x'_m - x'_ref(k),          (2)

x = (a, e, i, Omega, omega, M, t): the J2 mean elements (EME2000; Omega and omega differences
wrapped to (-pi, pi]) and the UTC epoch in s before the pass; x' = (a, e, i, Omega, omega, t)
at the pass (a is constant without drag, M = 0 there); o the osculating a, e, i, Omega,
omega, M at the pass and the perigee's WGS 84 coordinates and local solar time (:data:`VALUES`;
the altitude as its difference from the perigee radius a (1 - e), which is taken from the mapped a
and e: a (1 - e) is not linear in them).  T_k (5 x 7: e, i, Omega, omega, t of x') and S_k
(10 x 6) are central differences, half-width :data:`STEPS`, of the exact per-pass functions on
the nominal orbit (``pass_geometry.next_perigee_mean``: J2 and with ``model.luni_solar`` the Sun and
Moon; ``pass_geometry.geometry_at``), C_k and D_k the second differences of the same evaluations
(the diagonal of the Hessians).  The rest of the pass -- perigee frame and point, Sun, shadow,
stops -- is computed from the mapped values as the exact path computes it from its own
(``orbit_map_kernel.py``, with the geometry kernel's helpers; :meth:`OrbitMap.pass_geometry_reference`
in numpy).

What it neglects: the mixed second-order terms (d_i d_j) and the higher ones, which accumulate
over the passes.  Measured against the exact per-member path on gto-ariane (J2 + Sun + Moon;
tests/propagator/test_orbit_map.py), 1000 members over 300 passes: with the injection orbit
dispersed by 2 km in perigee and 30 km in apogee height, 0.03 deg in inclination and 0.1 deg
in node and perigee argument (1 sigma), the perigee altitudes are within 13 m of the exact ones
(99 % of the members within 8 m, the median member 1 m; 42 m without C and D), the pass
epochs within 0.02 s; with the deviations uniform over the whole of :data:`LIMITS` (epochs
+-1 h) within 108 m (99 % within 39 m): at a 40-km scale height ~0.3 % in rho_p.  A member
outside :data:`LIMITS` in any component at a pass, or a pass beyond the map's, or a
near-circular or near-equatorial nominal pass (omega or Omega ill-defined), takes the exact
path (``pass_geometry.next_pass_geometry``).

A member's numbers depend on its own state and on the map -- a function of the nominal orbit
alone -- and the sums of (1)-(2) run in a fixed order, so they do not depend on its chunk-mates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..orbit.kepler import KeplerElements
from .pass_geometry import PassGeometry, geometry_at, geometry_from_kernel, geometry_from_osculating, \
    next_pass_geometry, next_perigee_mean, shared_passes

STATE = ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch")
"""Components of x in Eq. (1) (SI, rad, s)."""
LIMITS = np.array([50e3, 2e-3, 0.005, 0.01, 0.01, 0.01, 12 * 3600.0])
"""|x_m - x_ref(k)| up to which a member is mapped, per component of :data:`STATE` (m, -, rad, rad, rad, rad, s)."""
VALUES = ("a", "e", "i", "raan", "argp", "mean_anomaly", "altitude_minus_radius", "latitude", "longitude",
          "local_solar_time")
"""Rows of o in Eq. (2): the osculating elements, the perigee's WGS 84 altitude minus its radius a (1 - e),
latitude and longitude (m, rad) and local solar time (in rad of the Earth's turn relative to the Sun, so that
its differences wrap as angles)."""
STEPS = np.array([10e3, 5e-4, 2e-3, 2e-3, 2e-3, 2e-3, 1800.0])
"""Half-widths of the central differences (T_k, S_k and their second differences C_k, D_k), per component of
:data:`STATE`."""
_WRAPPED = (3, 4)  # Omega, omega: differences to (-pi, pi]; M is compared within one revolution


def _wrap(x):
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def _deviation(x, x_ref):
    """x - x_ref of element rows (..., 6), Omega and omega wrapped."""
    d = x - x_ref
    d[..., _WRAPPED] = _wrap(d[..., _WRAPPED])
    return d


def _elements(rows, epoch_ns, element_type: str) -> KeplerElements:
    return KeplerElements(*rows.T, epoch=epoch_ns.astype("datetime64[ns]"), element_type=element_type)


def _rows(el: KeplerElements) -> np.ndarray:
    return np.stack([el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly], axis=-1)


def _quadratic(dx, jacobian, curvature):
    """J dx + C (dx * dx) / 2 of rows dx (N, n), J and C (m, n): sums over n in a fixed order (each row alone,
    not BLAS-blocked), the linear one first."""
    y = dx[:, :1] * jacobian[:, 0]
    for j in range(1, dx.shape[1]):
        y = y + dx[:, j:j + 1] * jacobian[:, j]
    q = (dx[:, :1] * dx[:, :1]) * curvature[:, 0]
    for j in range(1, dx.shape[1]):
        q = q + (dx[:, j:j + 1] * dx[:, j:j + 1]) * curvature[:, j]
    return y + 0.5 * q


def _differences(f, rows, epoch_ns, center, center_ns, inputs, wrapped):
    """First and diagonal second derivatives of f per state row: two arrays (L, m + 1, len(inputs)).

    f(rows (L, 6), epoch_ns (L,)) -> (values (L, m), epoch_ns (L,)); ``center``, ``center_ns``: its
    values at ``rows`` themselves.  ``inputs``: the columns of :data:`STATE` differenced (6: the
    epoch); the last output row is that of f's epoch (s).  ``wrapped``: output columns whose
    differences are angles.  Central differences of half-width :data:`STEPS`; where a step would
    leave an element's range (e, i or M below 0, M past 2 pi: a perigee just passed or a
    revolution later) the first derivative is one-sided and the second taken as 0.
    """
    L = rows.shape[0]
    first, second = [], []
    for j in inputs:
        lo, hi, t_lo, t_hi = rows.copy(), rows.copy(), epoch_ns, epoch_ns
        if j == 6:
            shift = round(STEPS[6] * 1e9)
            t_lo, t_hi, h = epoch_ns - shift, epoch_ns + shift, shift / 1e9
            width, central = np.full(L, 2.0 * h), np.ones(L, dtype=bool)
        else:
            x, h = rows[:, j], STEPS[j]
            lo[:, j] = np.where(x < h, x, x - h) if j in (1, 2, 5) else x - h
            hi[:, j] = np.where(x > 2.0 * np.pi - h, x, x + h) if j == 5 else x + h
            width = hi[:, j] - lo[:, j]
            central = (lo[:, j] != x) & (hi[:, j] != x)
        values, t = f(np.concatenate([hi, lo]), np.concatenate([t_hi, t_lo]))
        up, down = values[:L] - center, values[L:] - center
        up[:, wrapped], down[:, wrapped] = _wrap(up[:, wrapped]), _wrap(down[:, wrapped])
        up = np.concatenate([up, ((t[:L] - center_ns) / 1e9)[:, None]], axis=1)
        down = np.concatenate([down, ((t[L:] - center_ns) / 1e9)[:, None]], axis=1)
        first.append((up - down) / width[:, None])
        second.append(np.where(central[:, None], (up + down) / (h * h), 0.0))
    return np.stack(first, axis=-1), np.stack(second, axis=-1)


@dataclass(frozen=True, slots=True)
class OrbitMap:
    """The nominal orbit's passes and the derivatives of Eqs. (1)-(2), for passes 0 .. P-1 of a run.

    Build it with :meth:`of`; the revolution loop uses it through ``PropagationModel.orbit_map``
    (:meth:`pass_geometry`).  Arrays: P rows, SI and rad, epochs int64 ns of UTC.
    """

    before: np.ndarray
    """(P, 6) nominal mean a, e, i, Omega, omega, M before pass k."""
    before_epoch: np.ndarray
    """(P,) its epochs."""
    after: np.ndarray
    """(P, 6) nominal mean elements at pass k (M = 0)."""
    after_epoch: np.ndarray
    """(P,) the pass epochs."""
    values: np.ndarray
    """(P, 10) nominal :data:`VALUES` at pass k."""
    transition: np.ndarray
    """(P, 5, 7) T_k: d(e, i, Omega, omega, t at the pass) / d(x before it)."""
    transition_curvature: np.ndarray
    """(P, 5, 7) C_k: their second derivatives in each component of x alone (Eq. 1)."""
    sensitivity: np.ndarray
    """(P, 10, 6) S_k: d(:data:`VALUES`) / d(a, e, i, Omega, omega, t at the pass)."""
    sensitivity_curvature: np.ndarray
    """(P, 10, 6) D_k: their second derivatives in each component of x' alone (Eq. 2)."""
    built_for: tuple
    """(mu, j2, luni_solar) of the model the map was built with."""

    @classmethod
    def of(cls, elements: KeplerElements, model, n_passes: int) -> OrbitMap:
        """The map of the first ``n_passes`` passes of the orbit ``elements`` (mean, shape (1,)) under ``model``.

        ``model`` must have no drag decay (the map does not know the attitude).
        """
        if model.ballistic_coefficient is not None:
            raise ValueError("OrbitMap needs a model without drag decay (ballistic_coefficient None): with drag "
                             "a member's orbit depends on its attitude")
        el = elements[:1]
        after = shared_passes(el, model, n_passes)
        before = np.concatenate([_rows(el), _rows(after)[:-1]])
        before_epoch = np.concatenate([el.epoch, after.epoch[:-1]]).astype("datetime64[ns]").astype(np.int64)
        after_rows, after_epoch = _rows(after), after.epoch.astype("datetime64[ns]").astype(np.int64)

        def step(rows, epoch_ns):
            nxt = next_perigee_mean(_elements(rows, epoch_ns, "mean"), model)
            return _rows(nxt)[:, 1:5], nxt.epoch.astype("datetime64[ns]").astype(np.int64)

        def osculate(rows, epoch_ns):
            return _values(geometry_at(_elements(rows, epoch_ns, "mean"), model)), epoch_ns

        # near-circular or near-equatorial passes (omega or Omega ill-defined) and those after them stay exact
        regular = [(x[:, 1] > 2.0 * LIMITS[1]) & (np.abs(np.cos(x[:, 2])) < np.cos(2.0 * LIMITS[2]))
                   for x in (before, after_rows)]
        n = int(np.argmin(regular[0] & regular[1])) if not (regular[0] & regular[1]).all() else len(before)
        before, before_epoch, after, after_rows, after_epoch = (x[:n] for x in (before, before_epoch, after,
                                                                                  after_rows, after_epoch))
        values = _values(geometry_at(after, model))
        transition = _differences(step, before, before_epoch, after_rows[:, 1:5], after_epoch, range(7), [2, 3])
        sensitivity = _differences(osculate, after_rows, after_epoch, values, after_epoch, (0, 1, 2, 3, 4, 6),
                                   [3, 4, 5, 8, 9])
        return cls(before, before_epoch, after_rows, after_epoch, values, *transition, sensitivity[0][:, :-1],
                   sensitivity[1][:, :-1], (float(model.mu), bool(model.j2), bool(model.luni_solar)))

    @property
    def n_passes(self) -> int:
        return self.before.shape[0]

    def mapped(self, k: int, mean, epoch_ns) -> np.ndarray:
        """(N,) bool: the members (mean elements (N, 6), epochs int64 ns) within :data:`LIMITS` of pass k's state."""
        if k >= self.n_passes:
            return np.zeros(len(epoch_ns), dtype=bool)
        d = _deviation(mean, self.before[k])
        dt = (epoch_ns - self.before_epoch[k]) / 1e9
        return (np.abs(d) <= LIMITS[:6]).all(axis=1) & (np.abs(dt) <= LIMITS[6])

    def pass_geometry(self, k: int, mean, epoch, model, end_ns=None, *, path=None) -> PassGeometry:
        """The geometry of pass k of members with mean elements ``mean`` (N, 6) and epochs (N,) before it.

        Members within :data:`LIMITS` by Eqs. (1)-(2) in the loop of ``orbit_map_kernel.py`` (plain or
        compiled as ``path`` or ``gtoattitude._jit``'s switch says; :meth:`pass_geometry_reference` is its
        readable numpy twin), the others by ``next_pass_geometry``; ``model`` and ``end_ns`` as there.
        """
        from .orbit_map_kernel import mapped_geometry

        epoch_ns = np.asarray(epoch, dtype="datetime64[ns]").astype(np.int64)
        if k >= self.n_passes:
            return next_pass_geometry(_elements(mean, epoch_ns, "mean"), model, end_ns)
        inside, out, frame, _, at_pass, pass_ns = mapped_geometry(mean, epoch_ns, k, self, LIMITS, path=path)
        rows = np.concatenate([mean[:, :1], at_pass, np.zeros((len(mean), 1))], axis=1)
        geo = geometry_from_kernel(_elements(rows, pass_ns, "mean"), out, frame, model, end_ns)
        if not inside.all():
            exact = next_pass_geometry(_elements(mean[~inside], epoch_ns[~inside], "mean"), model, end_ns)
            geo = PassGeometry(*(_replaced(field, ~inside, value) for field, value in zip(geo, exact)))
        return geo

    def pass_geometry_reference(self, k: int, mean, epoch, model, end_ns=None) -> PassGeometry:
        """:meth:`pass_geometry` from numpy functions: Eqs. (1)-(2) as written, then
        ``pass_geometry.geometry_from_osculating``."""
        epoch_ns = np.asarray(epoch, dtype="datetime64[ns]").astype(np.int64)
        inside = self.mapped(k, mean, epoch_ns)
        if not inside.any():
            return next_pass_geometry(_elements(mean, epoch_ns, "mean"), model, end_ns)
        mean_in, ns_in = mean[inside], epoch_ns[inside]
        dx = np.concatenate([_deviation(mean_in, self.before[k]), ((ns_in - self.before_epoch[k]) / 1e9)[:, None]],
                            axis=1)
        y = _quadratic(dx, self.transition[k], self.transition_curvature[k])  # (N, 5): e, i, Omega, omega, t
        at_pass = np.concatenate([mean_in[:, :1], self.after[k, 1:5] + y[:, :4], np.zeros((len(y), 1))], axis=1)
        pass_ns = self.after_epoch[k] + np.rint(y[:, 4] * 1e9).astype(np.int64)
        dz = np.concatenate([dx[:, :1], y], axis=1)  # (N, 6): a, e, i, Omega, omega, t at the pass
        o = self.values[k] + _quadratic(dz, self.sensitivity[k], self.sensitivity_curvature[k])
        hours = np.mod(o[:, 9], 2.0 * np.pi) * (12.0 / np.pi)
        earth_fixed = (o[:, 0] * (1.0 - o[:, 1]) + o[:, 6], o[:, 7], _wrap(o[:, 8]),
                       np.where(hours >= 24.0, 0.0, hours))
        mapped = geometry_from_osculating(_elements(at_pass, pass_ns, "mean"), _elements(o[:, :6], pass_ns,
                                                                                          "osculating"),
                                          model, end_ns, earth_fixed)
        if inside.all():
            return mapped
        exact = next_pass_geometry(_elements(mean[~inside], epoch_ns[~inside], "mean"), model, end_ns)
        return PassGeometry(*(_merged(inside, a, b) for a, b in zip(mapped, exact)))


def _replaced(field, rows, value):
    """``field`` with ``rows`` set to ``value`` (in place when it is writable)."""
    out = field if field.flags.writeable else field.copy()
    out[rows] = value
    return out


def _values(geo: PassGeometry) -> np.ndarray:
    """:data:`VALUES` (L, 10) of a pass geometry."""
    radius = geo.osculating[:, 0] * (1.0 - geo.osculating[:, 1])
    return np.concatenate([geo.osculating, np.stack([geo.altitude - radius, geo.latitude, geo.longitude,
                                                     geo.local_solar_time * (np.pi / 12.0)], axis=-1)], axis=-1)


def _merged(inside, mapped, exact):
    """One field of the mapped members (``inside``) and the exact ones, in member order."""
    out = np.empty((inside.shape[0],) + mapped.shape[1:], dtype=mapped.dtype)
    out[inside], out[~inside] = mapped, exact
    return out
