"""Geomagnetic field along the orbit and the magnetic torques on a spinning body.

Field models (``FIELD_MODELS``):

``"igrf"``
    The International Geomagnetic Reference Field, 14th generation (Alken et al. 2025,
    Earth Planets Space), evaluated as the maintained ``ppigrf`` package's geocentric
    ``igrf_gc`` does (all degrees to 13; its coefficient file, Legendre functions and
    operations, the file read once rather than at every call); valid 1900-2030.  This module is the only place that
    imports ppigrf, and only when a field is evaluated (ppigrf brings pandas: ~0.4 s of a CLI
    start that needs no field).
``"dipole"``
    The centred dipole of IGRF's degree-1 Gauss coefficients g10, g11, h11 at the epoch:
    B = (a/r)^3 [3 (g . r_hat) r_hat - g], g = (g11, h11, g10) in Earth-fixed axes,
    a = 6371.2 km (the IGRF reference radius).  The cheap option; it differs from the full
    IGRF by ~10 % at GTO perigee heights and by < 1 % beyond ~3 Earth radii.

Earth-fixed axes are those of ``models/earth.py`` (R3(GMST) P of EME2000, < 40 arcsec);
the field is returned in EME2000 axes.  Gauss coefficients are interpolated linearly in time
between the IGRF epochs (ppigrf's rule), at dates rounded to ``COEFFICIENT_STEP_DAYS``
(secular variation < 0.2 %/yr, so the rounding changes B by < 3e-5 relative).

Torques on a body spinning at rate omega about z (Wertz, Spacecraft Attitude Determination
and Control, 1978, Sect. 17.2):

    residual dipole m z:   T = m z x B  (a dipole along the spin axis is unchanged by the
                           spin; transverse dipole components average out over a spin),
    eddy currents:         T = k_e (omega x B) x B = k_e omega [(z . B) B - |B|^2 z],

k_e (N m s T^-2) the eddy-current coefficient of the body's conducting shell.  The eddy
torque's axial part -k_e omega |B x z|^2 despins the body, its transverse part
k_e omega (z . B) B_perp moves the axis.  Revolution integrals are in
``propagator/torques/between_passes.py``.

Symbols: B (T), r (m), m residual dipole (A m^2), k_e (N m s T^-2), omega (rad/s).
"""

from __future__ import annotations

import datetime as _dt
import functools

import numpy as np

from .._validation import as_epochs, as_finite, choice
from .earth import eci_to_ecef_matrix

FIELD_MODELS = ("igrf", "dipole")
R_IGRF = 6371.2e3  # m, IGRF reference radius a (Alken et al. 2021, IGRF-13, Sect. 2)
NANOTESLA = 1e-9  # T per nT
COEFFICIENT_STEP_DAYS = 10  # coefficient dates are rounded to this grid (see module notes)
IGRF_RANGE = (np.datetime64("1900-01-01", "ns"), np.datetime64("2030-01-01", "ns"))  # IGRF-14 coverage


def _coefficient_dates(epoch) -> np.ndarray:
    """Epochs rounded to the COEFFICIENT_STEP_DAYS grid, after checking they lie in the IGRF range."""
    t = as_epochs("epoch", epoch, "ns")
    bad = (t < IGRF_RANGE[0]) | (t > IGRF_RANGE[1])
    if bad.any():
        first = t.flat[np.flatnonzero(bad)[0]]
        raise ValueError(f"epoch must be within the IGRF-14 range [1900-01-01, 2030-01-01] for the geomagnetic "
                         f"field, got {first}")
    step = np.timedelta64(COEFFICIENT_STEP_DAYS, "D").astype("timedelta64[ns]")
    return IGRF_RANGE[0] + ((t - IGRF_RANGE[0] + step // 2) // step) * step


def _to_datetime(t: np.datetime64) -> _dt.datetime:
    return t.astype("datetime64[us]").item()


def _ecef_to_eci(b_ecef, epoch) -> np.ndarray:
    return np.einsum("...ji,...j->...i", eci_to_ecef_matrix(epoch), b_ecef)


@functools.lru_cache(maxsize=1)
def _igrf_table():
    """ppigrf's IGRF-14 coefficient table, read once: (n, m) row vectors, the table's epochs as
    int64 in its index unit, that unit, and [g | h] per epoch, shape (n_epochs, 2 K)."""
    from ppigrf.ppigrf import read_shc, shc_fn

    g, h = read_shc(shc_fn)
    n, m = np.array(list(g.columns)).T
    return (n.reshape((1, -1)), m.reshape((1, -1)), list(g.columns), g.index.asi8, g.index.unit,
            np.hstack((g.to_numpy(dtype=float), h.to_numpy(dtype=float))))


@functools.lru_cache(maxsize=256)
def _igrf_coefficients(date_i8: int) -> np.ndarray:
    """[g | h] at ``date_i8`` (the table's index unit), shape (1, 2 K): ppigrf's time interpolation.

    ppigrf interpolates with pandas' ``method="time"``, i.e. ``np.interp`` over the int64 epochs
    of the index, column by column; the same call here gives the same numbers.
    """
    _, _, _, known, _, gh = _igrf_table()
    x = np.array([date_i8], dtype=np.int64)
    return np.array([[np.interp(x, known, gh[:, j])[0] for j in range(gh.shape[1])]])


def _igrf_gc(r_km, theta, phi, date: _dt.datetime):
    """``ppigrf.igrf_gc`` for one date and 1-D coordinates (km, colatitude deg, longitude deg), with
    the coefficient table read once: the same operations on the same arrays, so the same (B_r,
    B_theta, B_phi) in nT, each shape (N,), bit for bit (tests/models/test_magnetic.py)."""
    import pandas as pd
    from ppigrf.ppigrf import RE, get_legendre

    n, m, keys, _, unit, _ = _igrf_table()
    coefficients = _igrf_coefficients(int(pd.DatetimeIndex([date]).as_unit(unit).asi8[0]))
    r, theta, phi = (np.asarray(x, dtype=float).reshape((-1, 1)) for x in (r_km, theta, phi))
    P, dP = get_legendre(theta, keys)
    phi_rad = np.radians(phi)
    cosmphi, sinmphi = np.cos(phi_rad * m), np.sin(phi_rad * m)
    nn, mm = np.tile(n, 2), np.tile(m, 2)
    N_map = ((nn >= 1) & (nn <= 13)).astype(int)
    G = N_map * (RE / r) ** (nn + 2) * (nn + 1) * np.hstack((P * cosmphi, P * sinmphi))
    Br = G.dot(coefficients.T).T
    G = - N_map * (RE / r) ** (nn + 1) * np.hstack((dP * cosmphi, dP * sinmphi)) * RE / r
    Btheta = G.dot(coefficients.T).T
    sinth, costh = np.sin(np.radians(theta)), np.cos(np.radians(theta))
    where_poles = (sinth == 0).flatten()
    P_over_sinth = np.empty_like(P)
    P_over_sinth[~where_poles] = P[~where_poles] / sinth[~where_poles]
    P_over_sinth[where_poles] = dP[where_poles] * costh[where_poles]
    numerator = np.hstack((-P_over_sinth * sinmphi, P_over_sinth * cosmphi))
    G = - N_map * (RE / r) ** (nn + 1) * mm * numerator * RE / r
    Bphi = G.dot(coefficients.T).T
    return Br[0], Btheta[0], Bphi[0]


def igrf_field(r_eci, epoch) -> np.ndarray:
    """IGRF-14 field vector (T) at EME2000 positions, EME2000 axes, shape (..., 3).

    Parameters
    ----------
    r_eci : array_like, shape (..., 3), m
        Geocentric positions (|r| > 0; IGRF is a model of the field above the surface).
    epoch : array_like of numpy.datetime64, UTC, broadcasting with r_eci[..., 0]
        In [1900-01-01, 2030-01-01].
    """
    r = as_finite("r_eci", r_eci)
    t = np.broadcast_to(as_epochs("epoch", epoch, "ns"), r.shape[:-1])
    dates = _coefficient_dates(t)
    x = np.einsum("...ij,...j->...i", eci_to_ecef_matrix(t), r)
    rn = np.linalg.norm(x, axis=-1)
    colat = np.degrees(np.arccos(np.clip(x[..., 2] / rn, -1.0, 1.0)))
    lon = np.degrees(np.arctan2(x[..., 1], x[..., 0]))
    b_sph = np.empty(r.shape)
    for date in np.unique(dates):  # one evaluation per coefficient date
        sel = dates == date
        b_sph[sel] = np.stack(_igrf_gc(rn[sel] / 1e3, colat[sel], lon[sel], _to_datetime(date)), axis=-1)
    # (B_r, B_theta, B_phi) -> Earth-fixed xyz: r_hat, theta_hat (south), phi_hat (east)
    th, ph = np.radians(colat), np.radians(lon)
    ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    br, bt, bp = b_sph[..., 0], b_sph[..., 1], b_sph[..., 2]
    b_ecef = np.stack([br * st * cp + bt * ct * cp - bp * sp, br * st * sp + bt * ct * sp + bp * cp,
                       br * ct - bt * st], axis=-1)
    return NANOTESLA * _ecef_to_eci(b_ecef, t)


def dipole_coefficients(epoch) -> np.ndarray:
    """(g11, h11, g10) of IGRF-14 at ``epoch`` (T), shape epoch.shape + (3,): the Earth-fixed vector g."""
    from ppigrf.ppigrf import read_shc, shc_fn

    dates = _coefficient_dates(epoch)
    g, h = read_shc(shc_fn)
    known = g.index.values.astype("datetime64[ns]").astype(np.int64).astype(float)
    x = dates.astype(np.int64).astype(float)
    columns = (g[(1, 1)], h[(1, 1)], g[(1, 0)])
    return NANOTESLA * np.stack([np.interp(x, known, c.to_numpy(dtype=float)) for c in columns], axis=-1)


def dipole_field(r_eci, epoch) -> np.ndarray:
    """Centred-dipole field (T) of IGRF's degree-1 terms at EME2000 positions, EME2000 axes, (..., 3)."""
    r = as_finite("r_eci", r_eci)
    t = np.broadcast_to(as_epochs("epoch", epoch, "ns"), r.shape[:-1])
    g = _ecef_to_eci(dipole_coefficients(t), t)
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    r_hat = r / rn
    # B = (a/r)^3 [3 (g . r_hat) r_hat - g]  (B = -grad V, V = a^3 g . r / r^3)
    return (R_IGRF / rn) ** 3 * (3.0 * np.sum(g * r_hat, axis=-1, keepdims=True) * r_hat - g)


def geomagnetic_field(r_eci, epoch, model: str = "igrf") -> np.ndarray:
    """Field vector (T), EME2000 axes, of ``model`` in FIELD_MODELS (see the module notes)."""
    choice("field_model", model, FIELD_MODELS)
    return igrf_field(r_eci, epoch) if model == "igrf" else dipole_field(r_eci, epoch)


def dipole_torque(spin_axis, field, *, dipole) -> np.ndarray:
    """Spin-averaged torque m z x B (N m) of a residual dipole m (A m^2) along the spin axis z."""
    return np.asarray(dipole, dtype=float)[..., None] * np.cross(spin_axis, field)


def eddy_current_torque(spin_axis, field, *, spin_rate, coefficient) -> np.ndarray:
    """Eddy-current torque k_e omega [(z . B) B - |B|^2 z] (N m); spin_rate omega rad/s, k_e N m s T^-2."""
    b = np.asarray(field, dtype=float)
    zb = np.sum(spin_axis * b, axis=-1, keepdims=True)
    k = (np.asarray(coefficient, dtype=float) * np.asarray(spin_rate, dtype=float))[..., None]
    return k * (zb * b - np.sum(b * b, axis=-1, keepdims=True) * spin_axis)
