"""Compiled pass geometry of mapped members: Eqs. (1)-(2) of ``orbit_map.py`` and the pass point, one loop.

Per member: the deviation from the nominal state before the pass and its test against
``orbit_map.LIMITS``; the maps of Eqs. (1)-(2) (sums in the order of ``orbit_map._quadratic``);
then, from the mapped values, the perigee frame and point, the Sun and the shadow by the helpers
of ``loop/geometry_kernel.py`` (``_perigee_point``, ``_store``).  The readable reference is
``OrbitMap.pass_geometry_reference`` (numpy, through ``pass_geometry.geometry_from_osculating``);
the two agree to rounding
(tests/propagator/test_orbit_map.py), not bit for bit (numpy's vectorised functions round
differently from libm).  A ``gtoattitude._jit.Kernel``: plain and compiled give the same bits, and
each member's result depends on its inputs and the map alone.
Elements J2 mean in (EME2000), osculating out; epochs UTC int64 ns; SI and rad.
"""

from __future__ import annotations

import numpy as np

from ..._jit import Kernel, helper
from ..orbit.luni_solar_kernel import _sun_position, _wrap
from .geometry_kernel import OUTPUTS, _perigee_point, _store

_PI = np.pi
_TWO_PI = 2.0 * np.pi


@helper
def _signed(x):
    """x wrapped to [-pi, pi) (``orbit_map._wrap``)."""
    return (x + _PI) % _TWO_PI - _PI


def _kernel(mean, epoch, before, before_epoch, limits, after, after_epoch, values, T, C, S, D, out, frame,
            r_perigee, at_pass, pass_epoch, inside):
    """Per member m: inside[m], out[m] (``OUTPUTS``), frame[m], r_perigee[m], at_pass[m] (e, i, Omega, omega) and
    pass_epoch[m]; for a member not inside, those of the nominal pass (with the member's a)."""
    dx, dz, y, o = np.empty(7), np.empty(6), np.empty(5), np.empty(10)
    for m in range(mean.shape[0]):
        for j in range(6):
            d = mean[m, j] - before[j]
            dx[j] = _signed(d) if j == 3 or j == 4 else d
        dx[6] = np.float64(epoch[m] - before_epoch) / 1e9
        ok = True
        for j in range(7):
            if not abs(dx[j]) <= limits[j]:
                ok = False
        inside[m] = ok
        if not ok:  # the nominal pass: valid numbers for the caller to replace
            for j in range(7):
                dx[j] = 0.0 * dx[j]
        for r in range(5):  # Eq. (1), in the order of orbit_map._quadratic
            acc, q = dx[0] * T[r, 0], (dx[0] * dx[0]) * C[r, 0]
            for j in range(1, 7):
                acc = acc + dx[j] * T[r, j]
            for j in range(1, 7):
                q = q + (dx[j] * dx[j]) * C[r, j]
            y[r] = acc + 0.5 * q
        t = after_epoch + np.int64(np.rint(y[4] * 1e9))
        pass_epoch[m] = t
        for r in range(4):
            at_pass[m, r] = after[r + 1] + y[r]
        dz[0] = dx[0]
        for r in range(5):
            dz[r + 1] = y[r]
        for r in range(10):  # Eq. (2)
            acc, q = dz[0] * S[r, 0], (dz[0] * dz[0]) * D[r, 0]
            for j in range(1, 6):
                acc = acc + dz[j] * S[r, j]
            for j in range(1, 6):
                q = q + (dz[j] * dz[j]) * D[r, j]
            o[r] = values[r] + (acc + 0.5 * q)
        raan, argp = _wrap(o[3]), _wrap(o[4])
        hours = _wrap(o[9]) * (12.0 / _PI)
        if hours >= 24.0:
            hours = 0.0 * hours
        A, px, py, pz = _perigee_point(o[0], o[1], o[2], raan, argp)
        sx, sy, sz = _sun_position(t)
        alt = o[0] * (1.0 - o[1]) + o[6]
        _store(m, A, px, py, pz, (o[0], o[1], o[2], raan, argp, _wrap(o[5]), alt, o[7], _signed(o[8]), hours), sx, sy,
               sz, out, frame, r_perigee)


THRESHOLD = 2_000
"""Member-passes (of the call, or of the job) from which "auto" compiles: ~0.25 ms each as plain Python
against ~0.5 s of loading from numba's cache."""
_KERNEL = Kernel(_kernel, threshold=THRESHOLD)


def mapped_geometry(mean, epoch_ns, k: int, orbit_map, limits, *, path=None):
    """Pass k of N members by the map: (inside (N,) bool, ``OUTPUTS`` (N, 14), frames (N, 3, 3), perigee positions
    (N, 3), mean e, i, Omega, omega at the pass (N, 4), pass epochs (N,) int64 ns); rows not inside hold the nominal
    pass.

    ``mean`` (N, 6) J2 mean elements and ``epoch_ns`` (N,) int64 before the pass; ``orbit_map`` an
    ``orbit_map.OrbitMap`` with k < its passes, ``limits`` its ``LIMITS``.
    """
    mean = np.ascontiguousarray(mean, dtype=np.float64)
    epoch_ns = np.ascontiguousarray(epoch_ns, dtype=np.int64)
    n = mean.shape[0]
    inside = np.empty(n, dtype=np.bool_)
    out, frame, r_perigee = np.empty((n, len(OUTPUTS))), np.empty((n, 3, 3)), np.empty((n, 3))
    at_pass, pass_epoch = np.empty((n, 4)), np.empty(n, dtype=np.int64)
    om = orbit_map
    _KERNEL.pick(n, path=path)(mean, epoch_ns, om.before[k], np.int64(om.before_epoch[k]), limits, om.after[k],
                               np.int64(om.after_epoch[k]), om.values[k], om.transition[k], om.transition_curvature[k],
                               om.sensitivity[k], om.sensitivity_curvature[k],
                               out, frame, r_perigee, at_pass, pass_epoch, inside)
    return inside, out, frame, r_perigee, at_pass, pass_epoch
