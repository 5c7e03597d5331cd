"""Thermospheric density models behind one interface (Eq. 46 and NRLMSIS).

Every model answers ``density_and_scale_height(altitude, *, latitude, longitude, epoch)``
with the mass density rho (kg/m^3) and the local density scale height H = -rho / (d rho/dh)
(m) at the given geodetic points.  The perigee-pass kick uses rho_p and H_p at perigee
(Eq. 46: rho = rho_p exp(-(r - r_p)/H_p)).

Inputs: altitude (m, geodetic), latitude and longitude (rad, geodetic), epoch
(numpy.datetime64, UTC); all broadcast against each other and the outputs take the
broadcast shape.

Models
------
``ExponentialAtmosphere``
    One exponential, Eq. (46).
``PiecewiseExponentialAtmosphere``
    A table of (base altitude, density, scale height) bands; ``.vallado()`` is Vallado's
    Table 8-4 (0-1000 km).
``NRLMSISAtmosphere``
    NRLMSIS 2.1 / 2.0 / 00 through pymsis, with constant space weather, a daily table
    (``from_csv``) or the CelesTrak/CSSI file with 3-hourly ap in MSIS's storm-time mode
    (``from_space_weather``, models/space_weather.py), optionally per member
    (``with_member_indices``, for dispersed space weather).  pymsis is imported here only,
    lazily (STYLE.md section 1).

``most_probable_speed`` gives the flow's v_m = sqrt(2 k T / m) of a model at given points
(NRLMSIS's temperature and mean molecular mass, or the isothermal air of a model's scale height).

Comparison with the paper's Fig. 7 / Table 3 (SMAD-based, Wertz et al.):
rho_p = 2.4e-10 kg/m^3, H_p = 37.5 km at 200 km and rho_p = 17.3e-10 kg/m^3, H_p = 25.5 km
at 150 km.  Vallado's table gives 2.789e-10 kg/m^3, 37.1 km at 200 km (+16 %, -1 %) and
2.070e-9 kg/m^3, 22.5 km at 150 km (+20 %, -12 %).  The SMAD min/mean/max tables are not
shipped: their numbers could not be sourced reliably here.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from .._validation import as_epochs, as_finite, choice, in_range, positive
from ..constants import BOLTZMANN
from . import index_grid
from .space_weather import SpaceWeather, ThreeHourlyAp

#: Half-step (m) of the central difference that gives the NRLMSIS scale height.
#: pymsis computes in float32; measured at F10.7 = 150, Ap = 15 (2020-03-20, 0 N 0 E):
#: ln(rho) jitters by ~2e-6 between neighbouring altitudes, so the relative noise in H is
#: ~3e-6 H / (2 delta), while the truncation error grows as delta^2 (relative ~4.5e-4 per
#: km^2 at 100-130 km, 1.2e-4 at 150 km, < 1e-5 from 200 km up).  delta = 1 km, checked
#: against a Richardson extrapolation for F10.7 = 70, 150, 300: relative error <= 2e-4 from
#: 150 to 1000 km and <= 1e-3 over 90-130 km (the region of MSIS's temperature spline);
#: tests/models/test_atmosphere.py repeats the check.
MSIS_SCALE_HEIGHT_STEP = 1000.0

#: Points per pymsis call of the direct path (its memory: ~30 float64 per point).
MSIS_POINTS_PER_CALL = 1 << 16

#: NRLMSIS validity limits enforced by ``NRLMSISAtmosphere`` (see its Notes).
MSIS_ALTITUDE_RANGE = (90e3, 1000e3)  # m
MSIS_F107_RANGE = (60.0, 400.0)  # sfu (1e-22 W m^-2 Hz^-1)
MSIS_AP_RANGE = (0.0, 400.0)  # -, the ap/Ap scale ends at 400

_DAY = np.timedelta64(1, "D")
_MSIS_VERSIONS = {2.1: "2.1", 2.0: "2.0", 0.0: "0"}  # our version number -> pymsis's name
#: How ``NRLMSISAtmosphere`` evaluates per-member indices at a point all members share.
MEMBER_INDEX_MODES = ("table", "direct")


class DensityModel(Protocol):
    """What the kick and the propagator ask of an atmosphere model."""

    def density_and_scale_height(self, altitude, *, latitude, longitude, epoch) -> tuple[np.ndarray, np.ndarray]:
        """Density (kg/m^3) and local density scale height (m) at the given points."""
        ...


@dataclass(frozen=True, slots=True)
class ExponentialAtmosphere:
    """Exponential density model of Eq. (46): rho(h) = rho_ref exp(-(h - h_ref) / H).

    Parameters
    ----------
    rho_ref : float, kg/m^3, > 0
        Density at the reference altitude (the paper's rho_p when ``h_ref`` is the perigee).
    scale_height : float, m, > 0
        Constant density scale height H (the paper's H_p).
    h_ref : float, m, > 0
        Reference altitude.

    Notes
    -----
    Latitude, longitude and epoch are accepted for the common interface and ignored.
    """

    rho_ref: float
    scale_height: float
    h_ref: float

    def __post_init__(self):
        positive("rho_ref", self.rho_ref, unit="kg/m^3")
        positive("scale_height", self.scale_height, unit="m")
        positive("h_ref", self.h_ref, unit="m")

    def density_and_scale_height(self, altitude, *, latitude=None, longitude=None, epoch=None):
        """Density (kg/m^3) and scale height (m) at ``altitude`` (m); other inputs ignored."""
        h = as_finite("altitude", altitude)
        # rho = rho_p exp(-(h - h_p)/H_p), Eq. (46)
        rho = self.rho_ref * np.exp(-(h - self.h_ref) / self.scale_height)
        return rho, np.full_like(rho, self.scale_height)


# Vallado, Fundamentals of Astrodynamics and Applications (4th ed., 2013), Table 8-4
# "Exponential Atmospheric Model" (values after Wertz 1978 / CIRA-72):
# base altitude h0 (km), nominal density rho0 (kg/m^3), scale height H (km).
_VALLADO_TABLE_8_4 = (
    (0.0, 1.225, 7.249),
    (25.0, 3.899e-2, 6.349),
    (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382),
    (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549),
    (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877),
    (110.0, 9.661e-8, 7.263),
    (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636),
    (140.0, 3.845e-9, 16.149),
    (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740),
    (200.0, 2.789e-10, 37.105),
    (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628),
    (350.0, 9.518e-12, 53.298),
    (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828),
    (500.0, 6.967e-13, 63.822),
    (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667),
    (800.0, 1.170e-14, 124.64),
    (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
)


@dataclass(frozen=True, slots=True)
class PiecewiseExponentialAtmosphere:
    """Banded exponential model: rho = rho0_i exp(-(h - h0_i) / H_i) for h0_i <= h < h0_{i+1}.

    Parameters
    ----------
    base_altitude : sequence of float, m, strictly increasing, first >= 0
        Base altitude h0_i of each band.
    density : sequence of float, kg/m^3, > 0
        Nominal density rho0_i at each base altitude.
    scale_height : sequence of float, m, > 0
        Scale height H_i used within each band.

    Notes
    -----
    The last band extends upward without limit (Vallado's rule for h > 1000 km); altitudes
    below the first base are refused.  The scale height returned is the band's H_i, which is
    exactly -rho / (d rho/dh) inside the band; it steps at band boundaries.  The density of
    Vallado's table is continuous across boundaries to within 0.14 % (the printed digits;
    measured in ``test_vallado_density_is_nearly_continuous``).
    """

    base_altitude: tuple[float, ...]
    density: tuple[float, ...]
    scale_height: tuple[float, ...]

    def __post_init__(self):
        h0 = as_finite("base_altitude", self.base_altitude)
        rho0 = positive("density", self.density, unit="kg/m^3")
        H = positive("scale_height", self.scale_height, unit="m")
        if h0.ndim != 1 or h0.size == 0 or rho0.shape != h0.shape or H.shape != h0.shape:
            raise ValueError(
                "base_altitude, density and scale_height must be 1-D sequences of one equal, non-zero "
                f"length, got shapes {h0.shape}, {rho0.shape}, {H.shape}"
            )
        in_range("base_altitude", h0[:1], 0.0, unit="m")
        steps = np.diff(h0)
        if (steps <= 0).any():
            i = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise ValueError(
                f"base_altitude must be strictly increasing; index {i} has {float(h0[i])!r} m after {float(h0[i - 1])!r} m"
            )
        for name, arr in (("base_altitude", h0), ("density", rho0), ("scale_height", H)):
            object.__setattr__(self, name, tuple(float(x) for x in arr))

    @classmethod
    def vallado(cls) -> PiecewiseExponentialAtmosphere:
        """Vallado's Table 8-4 exponential atmosphere, 0-1000 km (28 bands)."""
        h0_km, rho0, H_km = zip(*_VALLADO_TABLE_8_4)
        return cls(
            base_altitude=tuple(1e3 * h for h in h0_km),
            density=rho0,
            scale_height=tuple(1e3 * h for h in H_km),
        )

    def density_and_scale_height(self, altitude, *, latitude=None, longitude=None, epoch=None):
        """Density (kg/m^3) and band scale height (m) at ``altitude`` (m); other inputs ignored."""
        h0 = np.asarray(self.base_altitude)
        h = in_range("altitude", altitude, h0[0], unit="m (the table's lowest base altitude and up)")
        band = np.searchsorted(h0, h, side="right") - 1
        H = np.asarray(self.scale_height)[band]
        rho = np.asarray(self.density)[band] * np.exp(-(h - h0[band]) / H)
        return rho, H


@dataclass(frozen=True, slots=True, eq=False)
class NRLMSISAtmosphere:
    """NRLMSIS total mass density and its local scale height, through pymsis.

    Parameters
    ----------
    f107 : float or array_like shape (n,), sfu, in [60, 400]
        F10.7 of the day before the epoch (the MSIS convention).
    f107a : float or array_like shape (n,), sfu, in [60, 400]
        81-day centred average of F10.7 for the epoch's day.
    ap : float or array_like shape (n,), in [0, 400]
        Daily Ap of the epoch's day (without ``three_hourly_ap``, MSIS's daily-Ap mode: all
        seven MSIS ap slots get it).
    version : {2.1, 2.0, 0}
        NRLMSIS version passed to ``pymsis.calculate`` (0 is NRLMSISE-00).
    epochs : array_like of numpy.datetime64, shape (n,), strictly increasing, optional
        For a time series: the UTC day each row of ``f107``, ``f107a``, ``ap`` applies to.
        ``None`` (default) means the three indices are constants.
    member_offsets : array_like shape (N, 3), optional
        Per-member offsets (F10.7 sfu, F10.7a sfu, Ap) added to the indices above, for an
        ensemble whose space weather is dispersed (``with_member_indices``); ``None``
        (default): one set of indices for every point.
    three_hourly_ap : ThreeHourlyAp, optional
        The 3-hourly ap series behind a daily table (``from_space_weather``): MSIS then runs
        in storm-time mode (``geomagnetic_activity = -1``) with ap[1:7] from this series
        (:meth:`ThreeHourlyAp.msis_history`); ``None`` (default): daily-Ap mode.
    member_indices : {"table", "direct"}
        With per-member indices, at points every member shares (point arrays whose last axis
        has size 1, or scalars): "table" (default) evaluates MSIS at the nodes of a fixed
        grid over (F10.7, F10.7a, Ap) around the members' indices and interpolates ln rho
        and ln H tricubically per member (``models/index_grid.py``); "direct" makes the
        three MSIS evaluations per member.  Points that differ per member, storm-time mode
        and ``density`` are always direct.

    Notes
    -----
    *Time-series rule* (step function, as pymsis's own ``interpolate_indices=False``): an
    epoch takes the row with the latest ``epochs[i]`` at or before it; the table covers
    ``[epochs[0], epochs[-1] + 1 day)`` and epochs outside are refused.

    *Validity.*  Altitudes are limited to 90-1000 km: below 90 km a satellite is
    re-entering and the flow is no longer free-molecular; above 1000 km NRLMSIS
    extrapolates its H/He profiles beyond the data it was fitted to.  F10.7 and F10.7a are
    limited to [60, 400] sfu (quiet-Sun daily values bottom out in the mid-60s; values
    above 400 sfu occur only on rare flare days, where an empirical model is no guide) and
    Ap to its scale, [0, 400].

    *Scale height* H = -rho / (d rho/dh) by a central difference of ln rho with half-step
    ``MSIS_SCALE_HEIGHT_STEP`` = 1 km (chosen from a noise-vs-truncation measurement, see
    that constant), so ``density_and_scale_height`` makes three MSIS evaluations per point.
    Measured on this machine (1e5 scattered points, one core): ``density`` ~9 us per point,
    ``density_and_scale_height`` ~11 us per point, because MSIS caches its horizontal and
    time terms while latitude, longitude and time stay unchanged and the three altitudes
    of a point are passed consecutively; points differing only in altitude cost ~0.9 us.

    *Per-member indices.*  With ``member_offsets`` of N rows, member k's indices are the
    constants (or the table's row) plus row k, and the offsets broadcast against the points
    like a fourth input of shape (N,): points of shape (N,) are member by member, points
    of shape (P, 1) or (1,) give outputs (P, N) or (N,) (every point for every member).
    ``take`` selects members.  Every table row plus every member's offset must stay in the
    ranges above (checked once, at construction).  Points with other indices cost a full
    MSIS evaluation each: MSIS's cache holds only while the indices stay the same too.

    *Index table* (``member_indices = "table"``).  At a shared point, MSIS runs at the grid
    nodes that the members' 4 x 4 x 4 interpolation stencils need (three altitudes each,
    for H as in the direct path), in one fly-through call for all the call's points; a
    member's values depend only on its own indices and the point, not on the other members
    of the call.  Interpolation error against direct calls, measured at 150-600 km over
    F10.7 and F10.7a 60-350 sfu (|F10.7 - F10.7a| <= 100 sfu) and Ap 0-100 at two
    geometries (tests/models/test_index_grid.py): <= 0.17 % in rho and <= 0.1 % in H (the
    bound asked for: 0.5 %), largest at 600 km.  Where MSIS overflows (F10.7 near 60 sfu
    with F10.7a near 400 sfu) a member whose stencil reaches such a node is evaluated
    directly.  Cost: MSIS at (nodes needed) x 3 per point instead of N x 3, plus ~64
    multiply-adds per member and point (measured: scripts/bench_montecarlo_realistic.py).

    *Inputs are float32 inside pymsis* (altitude resolution ~1 cm at 200 km).  All calls
    use pymsis's fly-through mode on the broadcast, flattened points (direct calls in pieces
    of ``MSIS_POINTS_PER_CALL`` points, so that points x members do not all sit in memory at
    once; the same numbers as one call), and always pass ``f107s``, ``f107as``, ``aps`` so
    pymsis never downloads space weather.
    """

    f107: np.ndarray
    f107a: np.ndarray
    ap: np.ndarray
    version: float = 2.1
    epochs: np.ndarray | None = None
    member_offsets: np.ndarray | None = None
    three_hourly_ap: ThreeHourlyAp | None = None
    member_indices: str = "table"

    def __post_init__(self):
        f107 = in_range("f107", self.f107, *MSIS_F107_RANGE, unit="sfu")
        f107a = in_range("f107a", self.f107a, *MSIS_F107_RANGE, unit="sfu")
        ap = in_range("ap", self.ap, *MSIS_AP_RANGE)
        if not isinstance(self.version, (int, float)) or float(self.version) not in _MSIS_VERSIONS:
            raise ValueError(f"version must be one of 2.1, 2.0, 0, got {self.version!r}")
        choice("member_indices", self.member_indices, MEMBER_INDEX_MODES)
        if self.epochs is None:
            if f107.ndim or f107a.ndim or ap.ndim:
                raise ValueError(
                    "f107, f107a and ap must be scalars when epochs is None; pass epochs for a time series"
                )
        else:
            epochs = as_epochs("epochs", self.epochs, "us")
            if epochs.ndim != 1 or epochs.size == 0 or not (f107.shape == f107a.shape == ap.shape == epochs.shape):
                raise ValueError(
                    "epochs, f107, f107a and ap must be 1-D of one equal, non-zero length, got shapes "
                    f"{epochs.shape}, {f107.shape}, {f107a.shape}, {ap.shape}"
                )
            steps = np.diff(epochs)
            if (steps <= np.timedelta64(0, "us")).any():
                i = int(np.flatnonzero(steps <= np.timedelta64(0, "us"))[0]) + 1
                raise ValueError(f"epochs must be strictly increasing; row {i} ({epochs[i]}) follows {epochs[i - 1]}")
            object.__setattr__(self, "epochs", epochs)
        if self.three_hourly_ap is not None:
            self._check_three_hourly()
        for name, arr in (("f107", f107), ("f107a", f107a), ("ap", ap)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if self.member_offsets is not None:
            object.__setattr__(self, "member_offsets", self._checked_offsets(self.member_offsets))

    def _check_three_hourly(self) -> None:
        """The 3-hourly series spans the daily table (``span`` starts once it has 57 h of history)."""
        series = self.three_hourly_ap
        if not isinstance(series, ThreeHourlyAp) or self.epochs is None:
            raise ValueError("three_hourly_ap must be a ThreeHourlyAp and needs a daily table (epochs)")
        if series.start > self.epochs[0] or series.end < self.epochs[-1] + _DAY:
            raise ValueError(f"three_hourly_ap must span the daily table [{self.epochs[0]}, {self.epochs[-1] + _DAY}); "
                             f"it spans [{series.start}, {series.end})")
        in_range("three_hourly_ap", series.values, *MSIS_AP_RANGE)

    def _checked_offsets(self, offsets) -> np.ndarray:
        """``member_offsets`` as a read-only float array (N, 3), every row x member in range."""
        d = as_finite("member_offsets", offsets)
        if d.ndim != 2 or d.shape[0] == 0 or d.shape[1] != 3:
            raise ValueError(f"member_offsets must have shape (N, 3) with N >= 1, got shape {d.shape}")
        limits = ((*MSIS_F107_RANGE, " sfu"), (*MSIS_F107_RANGE, " sfu"), (*MSIS_AP_RANGE, ""))
        ap_values = self.ap if self.three_hourly_ap is None else np.append(self.ap, self.three_hourly_ap.values)
        for j, (name, base, (lo, hi, unit)) in enumerate(zip(("f107", "f107a", "ap"), (self.f107, self.f107a, ap_values),
                                                             limits)):
            # extremes over the table: row + offset in range for every row iff for these two
            low, high = float(np.min(base)) + d[:, j], float(np.max(base)) + d[:, j]
            bad = (low < lo) | (high > hi)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                value = low[k] if low[k] < lo else high[k]
                rows = " at every row of the table" if self.epochs is not None else ""
                raise ValueError(
                    f"{name} plus its member offset must lie in [{lo:g}, {hi:g}]{unit}{rows}; {int(bad.sum())} of "
                    f"{d.shape[0]} members do not (first: member {k}, {name} = {value:g}{unit})"
                )
        d = d.copy()
        d.flags.writeable = False
        return d

    def with_member_indices(self, *, f107=0.0, f107a=0.0, ap=0.0) -> NRLMSISAtmosphere:
        """A copy with per-member space weather: member k's indices are these plus offset k.

        Parameters
        ----------
        f107, f107a : float or array_like shape (N,), sfu
            Offsets added to F10.7 and F10.7a (constants or every row of the table).
        ap : float or array_like shape (N,)
            Offset added to Ap.

        The three broadcast to one member count N (at least one of them an array).  For
        constant indices, member values x_k are ``f107=x - atm.f107``.  Raises ValueError
        when some row plus some member's offset leaves [60, 400] sfu or [0, 400].
        """
        cols = [as_finite(name, v) for name, v in (("f107", f107), ("f107a", f107a), ("ap", ap))]
        if all(c.ndim == 0 for c in cols) or any(c.ndim > 1 for c in cols):
            raise ValueError("with_member_indices needs f107, f107a or ap of shape (N,) (the others scalars "
                             f"or (N,)), got shapes {', '.join(str(c.shape) for c in cols)}")
        try:
            cols = np.broadcast_arrays(*cols)
        except ValueError:
            raise ValueError("with_member_indices: f107, f107a and ap must have one member count, got shapes "
                             f"{', '.join(str(c.shape) for c in cols)}") from None
        return dataclasses.replace(self, member_offsets=np.stack(cols, axis=-1))

    @property
    def n_members(self) -> int | None:
        """Member count N of the per-member indices, or None when all points share them."""
        return None if self.member_offsets is None else self.member_offsets.shape[0]

    def take(self, members) -> NRLMSISAtmosphere:
        """A copy with the per-member indices of ``members`` (an index array or slice) only."""
        if self.member_offsets is None:
            raise ValueError("take needs per-member indices (with_member_indices); this atmosphere has none")
        offsets = self.member_offsets[members]
        if offsets.ndim != 2 or offsets.shape[0] == 0:
            raise ValueError(f"take: members must select at least one of {self.n_members} members as a 1-D "
                             f"index or slice, got {members!r}")
        return dataclasses.replace(self, member_offsets=offsets)

    @classmethod
    def from_csv(cls, path, *, version: float = 2.1) -> NRLMSISAtmosphere:
        """Load a daily space-weather table.

        The file has a header row with the columns ``date`` (ISO 8601 UTC day, e.g.
        1981-12-01), ``f107`` (F10.7 of the previous day, sfu), ``f107a`` (81-day centred
        mean, sfu) and ``ap`` (daily Ap); other columns are ignored and lines starting with
        ``#`` are comments.  Each row holds from its date until the next row (class Notes).
        """
        path = Path(path)
        with path.open(newline="") as handle:
            rows = csv.DictReader(line for line in handle if not line.lstrip().startswith("#"))
            missing = {"date", "f107", "f107a", "ap"} - set(rows.fieldnames or ())
            if missing:
                raise ValueError(f"{path}: space-weather CSV lacks column(s) {', '.join(sorted(missing))}")
            table = [(r["date"], r["f107"], r["f107a"], r["ap"]) for r in rows]
        if not table:
            raise ValueError(f"{path}: space-weather CSV has no data rows")
        dates, f107, f107a, ap = zip(*table)
        try:
            values = [np.array(col, dtype=float) for col in (f107, f107a, ap)]
        except ValueError as exc:
            raise ValueError(f"{path}: f107, f107a and ap must be numbers ({exc})") from exc
        return cls(*values, version=version, epochs=as_epochs(f"{path}: date", list(dates), "us"))

    @classmethod
    def from_space_weather(cls, space_weather: SpaceWeather, *, version: float = 2.1) -> NRLMSISAtmosphere:
        """NRLMSIS driven by a CelesTrak/CSSI table (models/space_weather.py), in storm-time mode.

        F10.7 is the observed flux of the day before, F10.7a the observed centred 81-day mean,
        ap the daily Ap plus the 3-hourly history (module docstring of space_weather.py).  The
        table is usable from 57 h after the file's first day to the end of its last day.
        """
        days, f107, f107a, ap = space_weather.msis_rows()
        return cls(f107, f107a, ap, version=version, epochs=days.astype("datetime64[us]"),
                   three_hourly_ap=space_weather.three_hourly_ap())

    @property
    def span(self) -> tuple[np.datetime64, np.datetime64] | None:
        """[first, end) of the epochs this atmosphere has indices for; None for constant indices."""
        if self.epochs is None:
            return None
        first = self.epochs[0] if self.three_hourly_ap is None else max(self.epochs[0], self.three_hourly_ap.first_epoch)
        return first, self.epochs[-1] + _DAY

    def _check_span(self, epoch: np.ndarray) -> None:
        """Refuse epochs outside the table's span (naming how many and the first)."""
        if self.epochs is None:
            return
        first, end = self.span
        outside = (epoch < first) | (epoch >= end)
        if outside.any():
            bad = epoch.ravel()[np.flatnonzero(outside)[0]]
            raise ValueError(
                f"epoch must lie in the space-weather table's span [{first}, {end}); "
                f"{int(outside.sum())} of {epoch.size} do not (first: {bad})"
            )

    def _indices(self, epoch: np.ndarray, offsets) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f107s (n,), f107as (n,), aps (n, 7) for flat epochs (n,), by the step rule, plus ``offsets`` (n, 3)."""
        n = epoch.size
        if self.epochs is None:
            f107, f107a, ap = (np.full(n, float(x)) for x in (self.f107, self.f107a, self.ap))
        else:
            self._check_span(epoch)
            row = np.searchsorted(self.epochs, epoch, side="right") - 1
            f107, f107a, ap = self.f107[row], self.f107a[row], self.ap[row]
        if offsets is not None:
            f107, f107a, ap = f107 + offsets[:, 0], f107a + offsets[:, 1], ap + offsets[:, 2]
        if self.three_hourly_ap is None:
            return f107, f107a, np.repeat(ap[:, None], 7, axis=1)
        history = self.three_hourly_ap.msis_history(epoch, None if offsets is None else offsets[:, 2])
        return f107, f107a, np.concatenate((ap[:, None], history), axis=1)

    def _points(self, altitude, latitude, longitude, epoch, *, members=True):
        """Validated, broadcast inputs: (shape, h m, lat deg, lon deg, epoch, offsets (n, 3) or None) flat.

        ``members=False``: the points alone, not broadcast against the per-member indices.
        """
        shape, arrays = self._broadcast(altitude, latitude, longitude, epoch, members=members)
        return (shape, *self._flat(arrays, slice(None)))

    def _broadcast(self, altitude, latitude, longitude, epoch, *, members=True):
        """Validated inputs broadcast (views, no copies): (shape, (h m, lat rad, lon rad, epoch, member or None))."""
        if latitude is None or longitude is None or epoch is None:
            raise ValueError("NRLMSISAtmosphere needs latitude, longitude and epoch (got None)")
        h = in_range("altitude", altitude, *MSIS_ALTITUDE_RANGE, unit="m")
        lat = in_range("latitude", latitude, -np.pi / 2, np.pi / 2, unit="rad")
        lon = as_finite("longitude", longitude)
        t = as_epochs("epoch", epoch, "us")
        self._check_span(t)  # once, on the epochs given (the pieces of a direct call check theirs again)
        member = () if self.member_offsets is None or not members else (np.arange(self.member_offsets.shape[0]),)
        try:
            h, lat, lon, t, *member = np.broadcast_arrays(h, lat, lon, t, *member)
        except ValueError:
            raise ValueError(
                f"altitude, latitude, longitude, epoch (shapes {h.shape}, {lat.shape}, {lon.shape}, {t.shape}) and "
                f"the per-member indices (N = {self.n_members}, broadcast as shape ({self.n_members},)) do not broadcast"
            ) from None
        return h.shape, (h, lat, lon, t, member[0] if member else None)

    def _flat(self, arrays, piece: slice):
        """Flat points ``piece`` of broadcast ``arrays``: (h m, lat deg, lon deg, epoch, offsets (n, 3) or None)."""
        h, lat, lon, t, member = arrays
        if piece == slice(None):
            def take(x):
                return x.ravel()
        else:
            at = np.unravel_index(np.arange(piece.start, piece.stop), h.shape)

            def take(x):
                return x[at]
        offsets = None if member is None else self.member_offsets[take(member)]
        # km and degrees at the pymsis edge only
        return (take(h), np.degrees(take(lat)), np.mod(np.degrees(take(lon)), 360.0), take(t), offsets)

    def _pieces(self, shape):
        """Flat slices of at most ``MSIS_POINTS_PER_CALL`` points covering ``shape``."""
        n = int(np.prod(shape, dtype=np.int64))
        if n <= MSIS_POINTS_PER_CALL:
            return [slice(None)]
        return [slice(a, min(a + MSIS_POINTS_PER_CALL, n)) for a in range(0, n, MSIS_POINTS_PER_CALL)]

    def _msis(self, h, lat_deg, lon_deg, t, f107s, f107as, aps) -> np.ndarray:
        """pymsis total mass density (kg/m^3, float64) at flat points with their indices, altitude in m."""
        import pymsis

        # geomagnetic_activity: -1 is MSIS's storm-time mode (ap[1:7] used), 1 its daily-Ap mode
        storm = -1 if self.three_hourly_ap is not None else 1
        out = pymsis.calculate(t, lon_deg, lat_deg, h / 1e3, f107s, f107as, aps,
                               version=_MSIS_VERSIONS[float(self.version)], geomagnetic_activity=storm)
        return out[:, pymsis.Variable.MASS_DENSITY].astype(float)

    def temperature_and_mean_mass(self, altitude, *, latitude, longitude, epoch) -> tuple[np.ndarray, np.ndarray]:
        """Neutral temperature T (K) and mean molecular mass m = rho / n (kg) at the points.

        n is the sum of MSIS's species number densities (N2, O2, O, He, H, Ar, N, anomalous O,
        NO; m^-3, NaN entries of absent species taken as 0).
        """
        import pymsis

        shape, h, lat, lon, t, offsets = self._points(altitude, latitude, longitude, epoch)
        f107s, f107as, aps = self._indices(t, offsets)
        storm = -1 if self.three_hourly_ap is not None else 1
        out = pymsis.calculate(t, lon, lat, h / 1e3, f107s, f107as, aps, version=_MSIS_VERSIONS[float(self.version)],
                               geomagnetic_activity=storm).astype(float)
        V = pymsis.Variable
        species = [V.N2, V.O2, V.O, V.HE, V.H, V.AR, V.N, V.ANOMALOUS_O, V.NO]
        n = np.nansum(out[:, species], axis=1)
        return out[:, V.TEMPERATURE].reshape(shape), (out[:, V.MASS_DENSITY] / n).reshape(shape)

    def _mass_density(self, h, lat_deg, lon_deg, t, offsets) -> np.ndarray:
        """pymsis total mass density (kg/m^3, float64) at flat points, altitude in m."""
        return self._msis(h, lat_deg, lon_deg, t, *self._indices(t, offsets))

    def density(self, altitude, *, latitude, longitude, epoch) -> np.ndarray:
        """Total mass density (kg/m^3) only, one MSIS evaluation per point."""
        shape, arrays = self._broadcast(altitude, latitude, longitude, epoch)
        rho = np.empty(shape)
        for piece in self._pieces(shape):
            rho.reshape(-1)[piece] = self._mass_density(*self._flat(arrays, piece))
        return rho

    def _shared_by_members(self, altitude, latitude, longitude, epoch) -> bool:
        """True when the index table applies: per-member daily-Ap indices at points every member shares."""
        if self.member_offsets is None or self.member_indices != "table" or self.three_hourly_ap is not None:
            return False
        try:
            shape = np.broadcast_shapes(*(np.shape(x) for x in (altitude, latitude, longitude, epoch)))
        except ValueError:
            return False  # refused with its message by _points
        return len(shape) == 0 or shape[-1] == 1

    def density_and_scale_height(self, altitude, *, latitude, longitude, epoch):
        """Density (kg/m^3) and local scale height (m), shapes of the broadcast inputs.

        H = -2 delta / (ln rho(h + delta) - ln rho(h - delta)), delta = 1 km (class Notes);
        with per-member indices at shared points and ``member_indices = "table"``, both
        interpolated on the index grid (class Notes).
        """
        if self._shared_by_members(altitude, latitude, longitude, epoch):
            return self._from_index_table(altitude, latitude, longitude, epoch)
        shape, arrays = self._broadcast(altitude, latitude, longitude, epoch)
        rho, H = np.empty(shape), np.empty(shape)
        for piece in self._pieces(shape):  # memory bounded by the piece, whatever the points x members
            h, lat, lon, t, offsets = self._flat(arrays, piece)
            rho.reshape(-1)[piece], H.reshape(-1)[piece] = self._stencil(h, lat, lon, t, *self._indices(t, offsets))
        return rho, H

    def at_nodes(self, altitude, latitude_deg, longitude_deg, epoch, f107, f107a, ap) -> tuple[np.ndarray, np.ndarray]:
        """rho (kg/m^3) and H (m) at flat points (n,) with the daily indices given, for tables' nodes.

        Altitude in m, latitude and longitude in degrees (the pymsis edge), epochs datetime64,
        F10.7, F10.7a (sfu) and Ap (n,): MSIS's daily-Ap mode, three evaluations per point as
        ``density_and_scale_height``.  Unchecked: a caller building a table on this model's
        grids passes nodes in range, and gets NaN or inf where MSIS overflows (F10.7 near
        60 sfu with F10.7a near 400 sfu).
        """
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._stencil(altitude, latitude_deg, longitude_deg, epoch, f107, f107a,
                                 np.repeat(np.asarray(ap, dtype=float)[:, None], 7, axis=1))

    def _stencil(self, h, lat, lon, t, f107s, f107as, aps) -> tuple[np.ndarray, np.ndarray]:
        """rho and H at flat points with their indices: three MSIS evaluations each."""
        delta = MSIS_SCALE_HEIGHT_STEP
        # The three altitudes of a point are consecutive so MSIS reuses its horizontal and
        # time terms, which it caches while latitude, longitude and time are unchanged:
        # this makes the three evaluations cost ~1.25 of one (measured, class Notes).
        stencil = (h[:, None] + np.array([0.0, -delta, delta])).ravel()
        rho = self._msis(stencil, np.repeat(lat, 3), np.repeat(lon, 3), np.repeat(t, 3), np.repeat(f107s, 3),
                         np.repeat(f107as, 3), np.repeat(aps, 3, axis=0)).reshape(-1, 3)
        rho_0, rho_minus, rho_plus = rho[:, 0], rho[:, 1], rho[:, 2]
        # d ln(rho)/dh = -1/H, central difference
        return rho_0, -2.0 * delta / np.log(rho_plus / rho_minus)

    def _from_index_table(self, altitude, latitude, longitude, epoch) -> tuple[np.ndarray, np.ndarray]:
        """rho, H (points' shape with its last axis N) interpolated on the index grid per member.

        Points sharing their table row (all of them for constant indices) share the members'
        grid coordinates; MSIS runs once, fly-through, at every (point, needed node).
        """
        shape, h, lat, lon, t, _ = self._points(altitude, latitude, longitude, epoch, members=False)
        n = self.n_members
        out_shape = (*shape[:-1], n) if shape else (n,)
        f107s, f107as, aps = self._indices(t, None)
        base = np.stack((f107s, f107as, aps[:, 0]), axis=-1)  # (P, 3): each point's row of the table
        rows, which = np.unique(base, axis=0, return_inverse=True)
        which = which.ravel()
        rho, H = np.empty((h.size, n)), np.empty((h.size, n))
        for r, row in enumerate(rows):
            starts, weights = index_grid.grid_coordinates(*(row[c] + self.member_offsets[:, c] for c in range(3)))
            nodes = index_grid.stencil_nodes(starts)
            # points in groups of at most MSIS_POINTS_PER_CALL / 3 MSIS evaluations
            group = max(1, MSIS_POINTS_PER_CALL // (3 * nodes.size))
            of_row = np.flatnonzero(which == r)
            for points in (of_row[g:g + group] for g in range(0, of_row.size, group)):
                self._table_points(h, lat, lon, t, points, row, starts, weights, nodes, rho, H)
        return rho.reshape(out_shape), H.reshape(out_shape)

    def _table_points(self, h, lat, lon, t, points, row, starts, weights, nodes, rho, H) -> None:
        """rho[points], H[points] (members on the last axis) from MSIS at ``nodes`` around indices ``row``."""
        grid_size = int(np.prod(index_grid.GRID_SHAPE))
        f, fa, a = (np.tile(v, points.size) for v in index_grid.node_values(nodes))
        at = np.repeat(points, nodes.size)  # point-major, the nodes of one point consecutive
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            rho_n, H_n = self._stencil(h[at], lat[at], lon[at], t[at], f, fa, np.repeat(a[:, None], 7, axis=1))
        logs = np.full((2, grid_size), np.nan)  # ln rho, ln H at the grid's nodes (NaN where not needed)
        for i, p in enumerate(points):
            part = slice(i * nodes.size, (i + 1) * nodes.size)
            with np.errstate(divide="ignore", invalid="ignore"):
                logs[0, nodes], logs[1, nodes] = np.log(rho_n[part]), np.log(H_n[part])
            with np.errstate(invalid="ignore", over="ignore"):
                rho[p] = np.exp(index_grid.interpolate(logs[0], starts, weights))
                H[p] = np.exp(index_grid.interpolate(logs[1], starts, weights))
        # MSIS overflows at a corner of the index box (F10.7 near 60 sfu with F10.7a near 400):
        # members whose stencil reaches such a node are evaluated directly
        lost = ~(np.isfinite(rho[points]) & np.isfinite(H[points]))
        if lost.any():
            p, k = np.nonzero(lost)
            p = points[p]
            d = self.member_offsets[k]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # checked by the caller
                rho[p, k], H[p, k] = self._stencil(h[p], lat[p], lon[p], t[p], row[0] + d[:, 0], row[1] + d[:, 1],
                                                    np.repeat((row[2] + d[:, 2])[:, None], 7, axis=1))


def most_probable_speed(atmosphere, altitude, *, latitude, longitude, epoch, gravity) -> np.ndarray:
    """Most probable molecular speed v_m = sqrt(2 k T / m) (Eq. 2) of the model at the points, m/s.

    NRLMSIS: its neutral temperature and mean molecular mass
    (:meth:`NRLMSISAtmosphere.temperature_and_mean_mass`).  A model of density and scale
    height only (exponential, table): the isothermal atmosphere of that scale height,
    k T / m = g H (hydrostatic equilibrium), so v_m = sqrt(2 g H), with ``gravity`` g (m/s^2)
    at the points (MARECS-A's 37.5 km at 200 km: 831 m/s, the paper's Table 3 takes 950 m/s).
    """
    if hasattr(atmosphere, "temperature_and_mean_mass"):
        T, m = atmosphere.temperature_and_mean_mass(altitude, latitude=latitude, longitude=longitude, epoch=epoch)
        return np.sqrt(2.0 * BOLTZMANN * T / m)
    _, H = atmosphere.density_and_scale_height(altitude, latitude=latitude, longitude=longitude, epoch=epoch)
    return np.sqrt(2.0 * gravity * H)
