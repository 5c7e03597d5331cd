"""NRLMSIS for members with their own perigees (and indices): tables about a reference perigee.

With the injection orbit dispersed, every member of an ensemble has its own perigee point (and,
with dispersed space weather, its own indices), so one MSIS call per pass no longer serves the
ensemble, nor does the index table of ``index_grid`` (members sharing one point): a direct
call costs three MSIS evaluations per member and pass.  The members'
k-th perigees, however, lie close to the nominal orbit's k-th perigee in inertial space (the
apsides drift alike); they differ mostly in altitude (km), epoch (hours, from the spread of
the periods) and indices, and a point fixed in inertial space moves west along its parallel
at the Earth's rate omega_E.  About a reference perigee (epoch t_r, altitude h_r, latitude
phi_r, longitude lambda_r), a member at (h, phi, lambda, t = t_r + tau) with indices
I = (F10.7, F10.7a, sqrt(Ap)) takes, for q = ln rho and q = ln H,

    q = T(h, I) + [G(h, tau) - G(h, 0)] + [S(tau) - S(0)] . (I - I0) + g(tau) . (dphi, dlambda)      (1)

* T(h, I): q at the reference point (phi_r, lambda_r, t_r), altitude h, the member's indices:
  cubic Lagrange in h on the nodes h_r + j ``H_STEP`` (j = -3..3) times the tricubic index
  grid of ``index_grid`` (4 x 64 nodes per member);
* G(h, tau): q at the atmosphere's own indices I0 along the reference's time line
  (phi_r, lambda_r - omega_E tau, t_r + tau), bicubic on the h nodes times the tau nodes
  k ``TAU_STEP`` (k = -13..13);
* S(tau) = dq/dI at I0 on the line at h_r (central differences of ``INDEX_STEPS``), cubic in
  tau: the first-order change with time of q's sensitivity to the indices;
* g(tau) = dq/d(phi, lambda) at I0 on the line at h_r (central differences of
  ``POSITION_STEP``), cubic in tau, times the member's offset from the line:
  dphi = phi - phi_r, dlambda = lambda - (lambda_r - omega_E tau) (wrapped to +-pi).

Each term is exact in its own variables up to its interpolation; (1) neglects the
second-order cross terms (indices x time beyond first order, altitude x time x indices, the
position offsets x anything).  Measured against direct calls (NRLMSIS 2.1, 4000 members per
reference uniform over the limits below and over F10.7 90-250 sfu, F10.7a 110-200 sfu, Ap 4-60
about I0 = (150, 150, 15)): at most 0.27 % in rho and 0.14 % in H for reference perigees at
140-250 km, 0.42 % and 0.25 % at 300 km; tests/models/test_perigee_table.py holds them to
0.5 %.  Without the S term the error reaches ~1.1 % at 250 km, without the g term ~0.5 %.

A member uses the reference nearest to its epoch when that reference is at most
``MAX_REFERENCE_ALTITUDE`` high (above, the neglected terms grow: 0.6 % at 400 km, 1.1 % at
600 km, mostly indices x time), |tau| <= ``MAX_TAU``,
|h - h_r| <= ``MAX_ALTITUDE_OFFSET`` and |dphi|, |dlambda| <= ``MAX_POSITION_OFFSET``;
any other member, and one whose stencil reaches a node where MSIS overflows, is evaluated
directly.  Every node's value is a function of the node alone, so a member's values depend
only on its own point and indices and on the reference perigees, never on the other members
of the call: results do not depend on how an ensemble is chunked.

At the atmosphere's own indices (no per-member indices) I = I0 and T(h, I0) = G(h, 0), so (1)
is G(h, tau) + g(tau) . (dphi, dlambda): no index grid (measured as above: <= 0.08 % in rho,
<= 0.04 % in H).

Cost per reference and call: MSIS at (index nodes the members need) x (altitude nodes) x 3
(the index changes cost a full evaluation, the altitude steps ~0.1 of one) plus ~460 points
of the time line; per member ~600 multiply-adds (``perigee_table_kernel``, ~0.3 us compiled).
For an ensemble call of thousands of members this replaces three MSIS evaluations per member
(~15 us; measured: ``scripts/bench_montecarlo_realistic.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import _jit
from .._validation import as_epochs, as_finite, in_range
from ..constants import OMEGA_EARTH
from . import index_grid, perigee_table_kernel
from .atmosphere import MSIS_ALTITUDE_RANGE, MSIS_F107_RANGE, NRLMSISAtmosphere

#: m, spacing of the altitude nodes h_r + j H_STEP, j in ``H_NODES``.
H_STEP = 5e3
H_NODES = np.arange(-3, 4)
#: s, spacing of the time-line nodes k TAU_STEP, k in ``TAU_NODES``.
TAU_STEP = 1800.0
TAU_NODES = np.arange(-13, 14)
#: Half-steps of the central differences of S: F10.7 (sfu), F10.7a (sfu), sqrt(Ap).
INDEX_STEPS = (10.0, 10.0, 0.2)
#: rad, half-step of the central differences of g in latitude and longitude.
POSITION_STEP = np.radians(0.25)
#: m, highest reference perigee the tables serve (their error is measured up to it; above, direct calls).
MAX_REFERENCE_ALTITUDE = 300e3
#: Limits of a member about its reference: s, m, rad.
MAX_TAU = 6 * 3600.0
MAX_ALTITUDE_OFFSET = 10e3
MAX_POSITION_OFFSET = np.radians(0.5)

#: References whose tables ``PerigeeTableAtmosphere.cache`` keeps (the latest ones: a run's passes go forward).
CACHED_REFERENCES = 4

_GRID_SIZE = int(np.prod(index_grid.GRID_SHAPE))
_STENCIL = np.arange(4)
_US = 1e6  # microseconds per second


@dataclass(frozen=True, slots=True)
class ReferencePerigees:
    """Perigee points of a reference orbit (the nominal orbit of an ensemble), epochs increasing.

    Attributes
    ----------
    epoch : ndarray of datetime64[us], shape (P,), UTC
    altitude : ndarray (P,), m above the WGS 84 ellipsoid (those outside
        [``MSIS_ALTITUDE_RANGE[0]`` + 15 km, ``MAX_REFERENCE_ALTITUDE``] serve no member)
    latitude, longitude : ndarray (P,), rad, geodetic latitude and east longitude (ITRF)
    """

    epoch: np.ndarray
    altitude: np.ndarray
    latitude: np.ndarray
    longitude: np.ndarray

    def __post_init__(self):
        epoch = as_epochs("reference epoch", self.epoch, "us")
        h = as_finite("reference altitude", self.altitude)
        lat = in_range("reference latitude", self.latitude, -np.pi / 2, np.pi / 2, unit="rad")
        lon = as_finite("reference longitude", self.longitude)
        if epoch.ndim != 1 or epoch.size == 0 or not (epoch.shape == h.shape == lat.shape == lon.shape):
            raise ValueError("reference perigees: epoch, altitude, latitude and longitude must be 1-D of one "
                             f"non-zero length, got shapes {epoch.shape}, {h.shape}, {lat.shape}, {lon.shape}")
        if (np.diff(epoch) <= np.timedelta64(0, "us")).any():
            raise ValueError("reference perigees: epochs must be strictly increasing")
        for name, value in (("epoch", epoch), ("altitude", h), ("latitude", lat), ("longitude", lon)):
            object.__setattr__(self, name, value)

    def nearest(self, epoch: np.ndarray) -> np.ndarray:
        """Index of the reference nearest in time to each epoch (the earlier one on a tie)."""
        if self.epoch.size == 1:
            return np.zeros(epoch.shape, dtype=np.int64)
        after = np.clip(np.searchsorted(self.epoch, epoch), 1, self.epoch.size - 1)
        later = (self.epoch[after] - epoch) < (epoch - self.epoch[after - 1])
        return np.where(later, after, after - 1)


@dataclass(frozen=True, slots=True)
class PerigeeTableAtmosphere:
    """NRLMSIS with per-member indices at per-member perigees, by Eq. (1) of the module docstring.

    Parameters
    ----------
    atmosphere : NRLMSISAtmosphere
        Constant indices (no ``epochs``), daily-Ap mode, with per-member indices
        (``with_member_indices``) or without (every point at the atmosphere's own indices
        I0: then T(h, I0) = G(h, 0) and Eq. (1) is G(h, tau) + g(tau) . (dphi, dlambda), no
        index grid); points outside the tables' limits are evaluated by it directly (its
        ``member_indices`` is set to "direct" for that).
    references : ReferencePerigees
    cache : dict, optional
        Tables already built (the time lines and the nodes of T computed so far, by reference and
        nominal indices): a function of the references and the indices alone, so shared with the
        copies ``take`` makes; a reference serves the passes whose members are nearest to it in
        time (one to three consecutive passes of a run), and its tables are built once for all of
        them.  Only the last :data:`CACHED_REFERENCES` references are kept.
    """

    atmosphere: NRLMSISAtmosphere
    references: ReferencePerigees
    cache: dict | None = dataclasses.field(default=None, repr=False, compare=False)

    def __post_init__(self):
        atm = self.atmosphere
        if not isinstance(atm, NRLMSISAtmosphere):
            raise ValueError(f"PerigeeTableAtmosphere needs an NRLMSISAtmosphere, got {type(atm).__name__}")
        if atm.epochs is not None or atm.three_hourly_ap is not None:
            raise ValueError("PerigeeTableAtmosphere needs constant indices in daily-Ap mode (no epochs table, "
                             "no three_hourly_ap)")
        if not isinstance(self.references, ReferencePerigees):
            raise ValueError(f"references must be a ReferencePerigees, got {type(self.references).__name__}")
        object.__setattr__(self, "atmosphere", dataclasses.replace(atm, member_indices="direct"))
        if self.cache is None:
            object.__setattr__(self, "cache", {})

    @property
    def n_members(self) -> int | None:
        """Member count N of the per-member indices, or None when every point has the atmosphere's own."""
        return self.atmosphere.n_members

    def take(self, members) -> PerigeeTableAtmosphere:
        """A copy with the per-member indices of ``members`` (an index array or slice) only."""
        return dataclasses.replace(self, atmosphere=self.atmosphere.take(members))

    def density_and_scale_height(self, altitude, *, latitude, longitude, epoch) -> tuple[np.ndarray, np.ndarray]:
        """rho (kg/m^3) and H (m) at the points: shape of the points, broadcast with (N,) with per-member indices.

        Points are checked as ``NRLMSISAtmosphere.density_and_scale_height`` checks them.
        """
        h = in_range("altitude", altitude, *MSIS_ALTITUDE_RANGE, unit="m")
        lat = in_range("latitude", latitude, -np.pi / 2, np.pi / 2, unit="rad")
        lon = as_finite("longitude", longitude)
        t = as_epochs("epoch", epoch, "us")
        n = self.n_members
        try:
            h, lat, lon, t, member = np.broadcast_arrays(h, lat, lon, t, np.zeros((), dtype=np.int64) if n is None
                                                         else np.arange(n))
        except ValueError:
            raise ValueError(f"altitude, latitude, longitude, epoch (shapes {np.shape(h)}, {np.shape(lat)}, "
                             f"{np.shape(lon)}, {np.shape(t)}) do not broadcast with the N = {n} members") from None
        shape = h.shape
        h, lat, lon, t, member = (x.ravel() for x in (h, lat, lon, t, member))
        indices = self.atmosphere.member_offsets
        logs = np.full((2, h.size), np.nan)
        ref = self.references.nearest(t)
        offsets = self._offsets(ref, h, lat, lon, t)
        near = self._within_limits(ref, offsets)
        for r in np.unique(ref[near]):
            at = np.flatnonzero(near & (ref == r))
            logs[:, at] = self._about(int(r), *(x[at] for x in offsets), None if indices is None else indices[member[at]])
        with np.errstate(over="ignore", invalid="ignore"):
            rho, H = np.exp(logs)
        direct = ~(np.isfinite(rho) & np.isfinite(H) & (rho > 0.0) & (H > 0.0))
        if direct.any():
            k = np.flatnonzero(direct)
            atm = self.atmosphere if indices is None else self.atmosphere.take(member[k])
            rho[k], H[k] = atm.density_and_scale_height(h[k], latitude=lat[k], longitude=lon[k], epoch=t[k])
        return rho.reshape(shape), H.reshape(shape)

    def _offsets(self, ref, h, lat, lon, t):
        """tau (s), h - h_r (m), dphi, dlambda (rad) of flat points about their references ``ref``."""
        refs = self.references
        tau = (t - refs.epoch[ref]).astype(np.int64) / _US
        line = refs.longitude[ref] - OMEGA_EARTH * tau
        dlon = np.mod(lon - line + np.pi, 2.0 * np.pi) - np.pi
        return tau, h - refs.altitude[ref], lat - refs.latitude[ref], dlon

    def _within_limits(self, ref, offsets) -> np.ndarray:
        """Points whose offsets are within the limits, about a reference the tables serve."""
        tau, dh, dphi, dlon = offsets
        h_r = self.references.altitude[ref]
        return ((np.abs(tau) <= MAX_TAU) & (np.abs(dh) <= MAX_ALTITUDE_OFFSET)
                & (np.abs(dphi) <= MAX_POSITION_OFFSET) & (np.abs(dlon) <= MAX_POSITION_OFFSET)
                & (h_r + H_NODES[0] * H_STEP >= MSIS_ALTITUDE_RANGE[0]) & (h_r <= MAX_REFERENCE_ALTITUDE))

    def _about(self, r, tau, dh, dphi, dlon, member_offsets, path=None) -> np.ndarray:
        """(2, n): ln rho and ln H of n points about reference ``r`` by Eq. (1); ``path`` as ``_jit``'s switch.

        ``member_offsets`` (n, 3), or None for points at the atmosphere's own indices (the time line alone).
        """
        if member_offsets is None:
            j0, w_h = index_grid.cubic_stencil(dh / H_STEP - H_NODES[0], H_NODES.size)
            k0, w_t = index_grid.cubic_stencil(tau / TAU_STEP - TAU_NODES[0], TAU_NODES.size)
            G, _, g = self._time_line(r)
            return contract_line(j0, w_h, k0, w_t, (dphi, dlon), G.reshape(2, -1), g)
        args = self._stencils_and_tables(r, tau, dh, dphi, dlon, member_offsets)
        if _jit.chosen_path(tau.size, perigee_table_kernel.THRESHOLD, path) == "compiled":
            return perigee_table_kernel.contract(*args, path="compiled")
        return contract_reference(*args)  # the same bits (perigee_table_kernel)

    def _stencils_and_tables(self, r, tau, dh, dphi, dlon, member_offsets) -> tuple:
        """The arguments of ``contract`` for n members about reference ``r``."""
        atm = self.atmosphere
        f107, f107a, ap = (base + member_offsets[:, c] for c, base in enumerate((atm.f107, atm.f107a, atm.ap)))
        j0, w_h = index_grid.cubic_stencil(dh / H_STEP - H_NODES[0], H_NODES.size)
        k0, w_t = index_grid.cubic_stencil(tau / TAU_STEP - TAU_NODES[0], TAU_NODES.size)
        starts, weights = index_grid.grid_coordinates(f107, f107a, ap)
        changes = np.stack([f107 - float(atm.f107), f107a - float(atm.f107a), np.sqrt(ap) - np.sqrt(float(atm.ap)),
                            dphi, dlon], axis=-1)
        G, S, g = self._time_line(r)
        return (j0, w_h, k0, w_t, starts, weights, changes, self._reference_table(r, j0, starts), G.reshape(2, -1),
                S, g)

    def _reference_table(self, r, j0, starts) -> np.ndarray:
        """T of Eq. (1) at its nodes: ln rho, ln H (2, altitude nodes x grid size) at the reference point, NaN
        at the nodes no stencil of the members (altitude ``j0``, indices ``starts``) reaches and no earlier call
        needed (``cache``)."""
        refs = self.references
        table, done = self._cached("table", r, lambda: (np.full((2, H_NODES.size, _GRID_SIZE), np.nan),
                                                        np.zeros((H_NODES.size, _GRID_SIZE), dtype=bool)))
        nodes = index_grid.stencil_nodes(starts)
        first = np.flatnonzero(np.bincount(j0, minlength=H_NODES.size - 3))  # the distinct stencil starts
        layers = np.unique(first[:, None] + _STENCIL)  # the altitude nodes some member's stencil needs
        nodes = nodes[~done[layers[:, None], nodes[None, :]].all(axis=0)]  # those not evaluated yet
        if nodes.size:
            f, fa, a = (np.repeat(v, layers.size) for v in index_grid.node_values(nodes))
            h = np.tile(refs.altitude[r] + H_NODES[layers] * H_STEP, nodes.size)  # node-major: altitude consecutive
            rho, H = self._msis(np.full(h.size, refs.latitude[r]), np.full(h.size, refs.longitude[r]),
                                np.full(h.size, refs.epoch[r]), h, f, fa, a)
            with np.errstate(divide="ignore", invalid="ignore"):
                table[:, layers[None, :], nodes[:, None]] = np.log(np.stack([rho, H]).reshape(2, nodes.size,
                                                                                              layers.size))
            done[layers[None, :], nodes[:, None]] = True
        return table.reshape(2, -1)

    def _cached(self, kind: str, r: int, build):
        """``build()`` for reference r, or what an earlier call built (``cache``; the oldest references dropped)."""
        atm = self.atmosphere
        key = (kind, int(r), float(atm.f107), float(atm.f107a), float(atm.ap), atm.version)
        value = self.cache.get(key)
        if value is None:
            value = self.cache[key] = build()
            for old in [k for k in self.cache if k[1] <= r - CACHED_REFERENCES]:
                del self.cache[old]
        return value

    def _time_line(self, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """G (2, h nodes, tau nodes), S (2, 3, tau nodes), g (2, 2, tau nodes) of Eq. (1) on reference r's line."""
        return self._cached("line", r, lambda: self._build_time_line(r))

    def _build_time_line(self, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        atm, refs = self.atmosphere, self.references
        tau = TAU_NODES * TAU_STEP
        t = refs.epoch[r] + (TAU_NODES * int(TAU_STEP * _US)).astype("timedelta64[us]")
        lat, lon, h_r = refs.latitude[r], refs.longitude[r] - OMEGA_EARTH * tau, refs.altitude[r]
        I0 = np.array([float(atm.f107), float(atm.f107a), np.sqrt(float(atm.ap))])
        # the central differences' two index values, kept inside the validity range
        f_lo = np.clip(I0[:2] - INDEX_STEPS[0], MSIS_F107_RANGE[0], MSIS_F107_RANGE[1] - 2 * INDEX_STEPS[0])
        u_lo = np.clip(I0[2] - INDEX_STEPS[2], 0.0, 20.0 - 2 * INDEX_STEPS[2])
        lat_lo = np.clip(lat - POSITION_STEP, -np.pi / 2, np.pi / 2 - 2 * POSITION_STEP)
        # one row per variant, tau nodes along the row: (lat, lon offset, h, f107, f107a, u)
        variants = [(lat, 0.0, h_r + j * H_STEP, *I0) for j in H_NODES]
        for c in range(3):
            for lo in ((f_lo[c] if c < 2 else u_lo), (f_lo[c] if c < 2 else u_lo) + 2 * INDEX_STEPS[c]):
                index = I0.copy()
                index[c] = lo
                variants.append((lat, 0.0, h_r, *index))
        variants += [(lat_lo, 0.0, h_r, *I0), (lat_lo + 2 * POSITION_STEP, 0.0, h_r, *I0),
                     (lat, -POSITION_STEP, h_r, *I0), (lat, POSITION_STEP, h_r, *I0)]
        v = np.array(variants)  # (V, 6)
        n_tau, n_v = tau.size, v.shape[0]
        # tau-major, so the altitude variants of a node are consecutive (MSIS's cache)
        rho, H = self._msis(np.tile(v[:, 0], n_tau),
                            np.repeat(lon, n_v) + np.tile(v[:, 1], n_tau), np.repeat(t, n_v),
                            np.tile(v[:, 2], n_tau), np.tile(v[:, 3], n_tau), np.tile(v[:, 4], n_tau),
                            np.tile(v[:, 5], n_tau) ** 2)
        q = np.log(np.stack([rho, H])).reshape(2, n_tau, n_v).transpose(0, 2, 1)  # (2, V, tau)
        n_h = H_NODES.size
        G = q[:, :n_h]
        pairs = q[:, n_h:n_h + 6].reshape(2, 3, 2, n_tau)
        S = (pairs[:, :, 1] - pairs[:, :, 0]) / (2.0 * np.array(INDEX_STEPS))[None, :, None]
        ends = q[:, n_h + 6:].reshape(2, 2, 2, n_tau)
        g = (ends[:, :, 1] - ends[:, :, 0]) / (2.0 * POSITION_STEP)
        return G, S, g

    def _msis(self, lat, lon, t, h, f107, f107a, ap):
        """rho, H at flat points with their indices (radians here, degrees at the pymsis edge)."""
        return self.atmosphere.at_nodes(h, np.degrees(lat), np.mod(np.degrees(lon), 360.0), t, f107, f107a, ap)


def contract_reference(j0, w_h, k0, w_t, starts, weights, changes, T, G, S, g) -> np.ndarray:
    """(2, n) ln rho, ln H of Eq. (1): the readable numpy form of ``perigee_table_kernel.contract`` (same bits).

    ``j0``, ``w_h``: the altitude stencil; ``k0``, ``w_t``: the tau stencil; ``starts``,
    ``weights``: the index grid's (``index_grid.grid_coordinates``); ``changes`` (n, 5): the
    index changes (F10.7, F10.7a, sqrt(Ap)) and the offsets (dphi, dlambda); ``T``, ``G``,
    ``S``, ``g``: the tables (``G`` flat over altitude x tau nodes, tau the inner axis).
    """
    zero = (S.shape[2] - 1) // 2  # the node tau = 0
    n_tau = S.shape[2]
    with np.errstate(invalid="ignore", over="ignore"):
        out = sum(w_h[:, a] * np.stack([index_grid.interpolate(T[q], starts, weights, offset=(j0 + a) * _GRID_SIZE)
                                        for q in range(2)]) for a in range(4))
        for a in range(4):
            row = (j0 + a) * n_tau
            along = sum(w_t[:, b] * G[:, row + k0 + b] for b in range(4))
            out = out + w_h[:, a] * (along - G[:, row + zero])
        for c in range(5):
            terms = S[:, c] if c < 3 else g[:, c - 3]  # (2, tau nodes)
            at_tau = sum(w_t[:, b] * terms[:, k0 + b] for b in range(4))  # (2, n)
            out = out + (at_tau - terms[:, zero][:, None] if c < 3 else at_tau) * changes[:, c]
    return out


def contract_line(j0, w_h, k0, w_t, offsets, G, g) -> np.ndarray:
    """(2, n) ln rho, ln H of Eq. (1) at the atmosphere's own indices: G(h, tau) + g(tau) . (dphi, dlambda).

    There T(h, I0) = G(h, 0) (the line's node tau = 0 is the reference point), so the index grid
    and S drop out.  Arguments as ``contract_reference``; ``offsets`` = (dphi, dlambda).
    """
    n_tau = g.shape[2]
    out = sum(w_h[:, a] * sum(w_t[:, b] * G[:, (j0 + a) * n_tau + k0 + b] for b in range(4)) for a in range(4))
    for c in range(2):
        out = out + sum(w_t[:, b] * g[:, c, k0 + b] for b in range(4)) * offsets[c]
    return out
