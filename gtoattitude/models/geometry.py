"""Idealised spinning bodies (cylinder, box) and their FMF torque coefficients C0..C3.

Paper sections "Force and Torque Expressions" to "Generic Torque Expressions": the top disc
(Eq. 19), a side strip (Eqs. 20-37), the cylindrical shell (Eq. 38), a box side face
(Eq. 40), the assembled bodies (Eqs. 41-42) and Table 1.  Frame: (x0, y0, z0) of the paper,
z0 the spin axis, the velocity v = |v| (sin(lam) x0 + cos(lam) z0), y0 = z0 x x0; the body
spins about z0 and the spin-averaged torque lies along -y0 with magnitude (Eq. 43a)

    <M> . (-y0) = rho v^2 / 2 {C0 + sin(lam) [C1 + C2 sin(lam) + C3 cos(lam)]}.

For lam > pi/2 the flow reaches the bottom end instead of the top.  The paper turns the body
upside down there; here the coefficient record carries a second set (``C*_below``) valid
with the *same* z0.  Only C3 differs: the side faces' terms C0..C2 and their part of C3 hold
on all of (0, pi) (their exposure, Eq. 23, depends on sin(lam) only), while the top disc's
2 A0 R0 sigma_d is replaced by the bottom disc's 2 A0 R0_bottom sigma_d (zero when open).
Both statements are checked against `PanelBody` in tests/models/test_geometry.py.

Symbols: a radius, l1 = length_above, l2 = length_below (shell from -l2 to +l1 about the
centre of mass), l = l1 + l2; A0 top (and bottom) area, A1, A2 side areas at lever arms
(R_x, 0, R_z), (0, R_y, R_z); R0 top height, all in m and m^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import in_range, non_negative, positive
from .fmf import FlowConditions
from .generic_torque import TorqueCoefficients, generic_torque_magnitude
from .optics import BLACK, OpticalProperties
from .panels import PanelBody, dynamic_pressure

EXACT_N_FACETS = 8  # shell strips for the "exact" spin average: each strip's average is azimuth-independent


def _scalar(value):
    return float(value) if np.ndim(value) == 0 else value


def _check_optics(body, names) -> None:
    for name in names:
        if not isinstance(getattr(body, name), OpticalProperties):
            raise ValueError(f"{name} must be an OpticalProperties, got {type(getattr(body, name)).__name__}")


def _optics_arrays(optics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(absorbed, specular, diffuse) arrays, one entry per panel, from OpticalProperties records."""
    return tuple(np.array([getattr(o, f) for o in optics]) for f in ("absorbed", "specular", "diffuse"))


def _spin_averaged_torque(lam, density, speed, flow: FlowConditions, coeffs, panels) -> np.ndarray:
    """-(rho v^2/2) (Eq. 43a) y0 for the hyperthermal model, the panel average otherwise.

    ``coeffs`` and ``panels`` are callables returning the body's TorqueCoefficients and
    PanelBody; only the one the model needs is called.
    """
    if flow.model == "exact":
        return panels().spin_averaged_torque(lam, density=density, speed=speed, flow=flow)
    lam = in_range("lam", lam, 0.0, np.pi, unit="rad")
    q = dynamic_pressure(density, speed)
    magnitude = q * generic_torque_magnitude(lam, coeffs())
    # axial flow (lam = 0 or pi): zero by symmetry, as in generic_torque
    magnitude = np.where((lam == 0.0) | (lam == np.pi), 0.0, magnitude)
    zero = np.zeros_like(magnitude)
    return np.stack([zero, -magnitude, zero], axis=-1)


@dataclass(frozen=True, slots=True)
class CylinderTorqueParts:
    """y0 components of the normalised spin-averaged torque <M> . y0 / (rho v^2/2), m^3.

    Attributes
    ----------
    discs : ndarray
        Top disc for lam < pi/2 (Eq. 19/41a), bottom disc for lam > pi/2.
    shell_normal, shell_tangential : ndarray
        The shell's C_n n and C_t t forces (Eq. 14a,b), as split in Figure 6.
    """

    discs: np.ndarray
    shell_normal: np.ndarray
    shell_tangential: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Sum of the parts, equal to `Cylinder.spin_averaged_torque` . y0 / (rho v^2/2)."""
        return self.discs + self.shell_normal + self.shell_tangential


@dataclass(frozen=True, slots=True)
class Cylinder:
    """Cylindrical shell of radius a from -l2 to +l1 along the spin axis, with end discs.

    Parameters
    ----------
    radius : float, m, > 0
        a.
    length_above : float, m, >= 0
        l1, from the centre of mass to the top end (the top disc is at R0 = l1).
    length_below : float, m, >= 0
        l2, from the centre of mass to the bottom end (the bottom disc is at -l2).
    top, bottom : bool
        Whether the end discs (area pi a^2) are present.
    optics_shell, optics_top, optics_bottom : OpticalProperties
        Optical fractions of the shell and of the end discs for solar radiation pressure
        (``models/solar_pressure.py``); default black.

    Fields may be arrays (an ensemble) for `torque_coefficients` and the hyperthermal
    `spin_averaged_torque`; `to_panels` needs scalars.
    """

    radius: float
    length_above: float
    length_below: float
    top: bool = True
    bottom: bool = True
    optics_shell: OpticalProperties = BLACK
    optics_top: OpticalProperties = BLACK
    optics_bottom: OpticalProperties = BLACK

    def __post_init__(self):
        _check_optics(self, ("optics_shell", "optics_top", "optics_bottom"))
        object.__setattr__(self, "radius", _scalar(positive("radius", self.radius, unit="m")))
        l1 = non_negative("length_above", self.length_above, unit="m")
        l2 = non_negative("length_below", self.length_below, unit="m")
        if np.any(l1 + l2 <= 0.0):
            raise ValueError("length_above + length_below must be > 0 m (a shell needs a length), got 0")
        object.__setattr__(self, "length_above", _scalar(l1))
        object.__setattr__(self, "length_below", _scalar(l2))
        object.__setattr__(self, "top", bool(self.top))
        object.__setattr__(self, "bottom", bool(self.bottom))

    def torque_coefficients(self, flow: FlowConditions) -> TorqueCoefficients:
        """C0..C3 (m^3) of Table 1, cylinder column, hyperthermal closed form.

        Uses c0, c1, c2 of ``flow`` (Eq. 15) whatever ``flow.model``; for the best C0..C3 of
        the exact model fit ``self.to_panels()`` (`PanelBody.fit_torque_coefficients`).
        """
        a, l1, l2, sigma_d = self.radius, self.length_above, self.length_below, flow.sigma_d
        length = l1 + l2
        # a l (l1 - l2) = a (l1^2 - l2^2)                                  (38b, Table 1)
        K = a * (l1**2 - l2**2)
        disc = np.pi * a**2
        # C3 = pi a^2 (2 R0 - l) sigma_d, R0 = l1 (top) or l2 (bottom, lam > pi/2)
        return TorqueCoefficients(
            C0=K * flow.c0,
            C1=K * flow.c1 * np.pi / 4.0,
            C2=2.0 * K * (flow.c2 + sigma_d) / 3.0,
            C3=disc * (2.0 * l1 * self.top - length) * sigma_d,
            C3_below=disc * (2.0 * l2 * self.bottom - length) * sigma_d,
        )

    def spin_averaged_torque(self, lam, *, density, speed, flow: FlowConditions) -> np.ndarray:
        """Spin-averaged FMF torque, N m, in (x0, y0, z0), shape (..., 3).

        Parameters
        ----------
        lam : array_like, shape (...), rad, in [0, pi]
        density : array_like, kg/m^3, >= 0
        speed : array_like, m/s, > 0
        flow : FlowConditions

        Notes
        -----
        ``"hyperthermal"``: Eqs. (41a,b) through Eq. (43a) and `torque_coefficients`; zero at
        lam = 0 and pi exactly, where the limit lam -> 0+ is -(rho v^2/2) C0 y0 (thermal
        pressure on grazing faces, an artefact of the hyperthermal model).  ``"exact"``: the
        panel model (`to_panels`) averaged numerically over the spin phase.
        """
        return _spin_averaged_torque(
            lam, density, speed, flow, lambda: self.torque_coefficients(flow), lambda: self.to_panels(EXACT_N_FACETS)
        )

    def torque_parts(self, lam, flow: FlowConditions) -> CylinderTorqueParts:
        """Hyperthermal torque split into discs, shell normal and shell tangential parts.

        Parameters
        ----------
        lam : array_like, shape (...), rad, in (0, pi)
        flow : FlowConditions
            c0, c1, c2 and sigma_d are used (hyperthermal closed form).

        Notes
        -----
        From Eqs. (33)-(37): the shell's C_n n force averages to
        -a l (l1 - l2)[c0 + (pi/4) c1 sin + (2/3) c2 sin^2], its C_t t force, through
        2 sigma_d (U - N_2), to sigma_d [pi a^2 l sin cos - (2/3) a l (l1 - l2) sin^2].  The
        second term of the tangential part changes sign with l1 - l2, contrary to the
        paper's remark on Figure 6 (see docs/errata.md).
        """
        lam = in_range("lam", lam, 0.0, np.pi, unit="rad")
        a, l1, l2, sigma_d = self.radius, self.length_above, self.length_below, flow.sigma_d
        length, K = l1 + l2, a * (l1**2 - l2**2)
        s, c = np.sin(lam), np.cos(lam)
        arm = np.where(c >= 0.0, l1 * self.top, l2 * self.bottom)
        return CylinderTorqueParts(
            discs=-np.pi * a**2 * arm * sigma_d * 2.0 * s * c,
            shell_normal=-K * (flow.c0 + flow.c1 * np.pi / 4.0 * s + 2.0 / 3.0 * flow.c2 * s**2),
            shell_tangential=sigma_d * (np.pi * a**2 * length * s * c - 2.0 / 3.0 * K * s**2),
        )

    def to_panels(self, n_facets: int = 64) -> PanelBody:
        """The shell as ``n_facets`` flat strips plus one panel per end disc.

        Strip j has its centre on the shell (a cos psi_j, a sin psi_j, (l1 - l2)/2), inward
        normal -(cos psi_j, sin psi_j, 0) and area 2 pi a l / n_facets: the midpoint rule in
        the azimuth psi for the shell integral (not an inscribed prism), so the total area and
        every spin average equal those of the true cylinder.  Discs: area pi a^2 at
        (0, 0, l1) with normal -z0 and at (0, 0, -l2) with normal +z0.
        """
        if any(np.ndim(v) for v in (self.radius, self.length_above, self.length_below)):
            raise ValueError("to_panels needs a single cylinder (scalar radius and lengths), got arrays")
        if int(n_facets) != n_facets or n_facets < 3:
            raise ValueError(f"n_facets must be an integer >= 3, got {n_facets!r}")
        a, l1, l2 = self.radius, self.length_above, self.length_below
        psi = 2.0 * np.pi * np.arange(int(n_facets)) / n_facets
        ring = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=-1)
        areas = [np.full(psi.size, 2.0 * np.pi * a * (l1 + l2) / n_facets)]
        normals = [-ring]
        centres = [a * ring + [0.0, 0.0, 0.5 * (l1 - l2)]]
        optics = [self.optics_shell] * psi.size
        for present, height, sign, face in ((self.top, l1, -1.0, self.optics_top),
                                            (self.bottom, -l2, 1.0, self.optics_bottom)):
            if present:
                areas.append([np.pi * a**2])
                normals.append([[0.0, 0.0, sign]])
                centres.append([[0.0, 0.0, height]])
                optics.append(face)
        return PanelBody(np.concatenate(areas), np.concatenate(normals), np.concatenate(centres), *_optics_arrays(optics))


@dataclass(frozen=True, slots=True)
class Box:
    """Box-like body: four side faces, a top face and an optional bottom face.

    Parameters
    ----------
    A1, A2 : float, m^2, >= 0
        Areas of the two faces at +-R_x along x and of the two at +-R_y along y.
    A0 : float, m^2, >= 0
        Area of the top face (and of the bottom face when present).
    R_x, R_y : float, m, >= 0
        Distances of the side-face centres from the spin axis.
    R_z : float, m
        Height of all side-face centres above the centre of mass (may be negative).
    R0 : float, m, >= 0
        Height of the top face above the centre of mass.
    R0_bottom : float or None, m, >= 0
        Depth of the bottom face below the centre of mass; None for an open bottom.
    optics_sides, optics_top, optics_bottom : OpticalProperties
        Optical fractions of the four side faces, the top and the bottom face for solar
        radiation pressure (``models/solar_pressure.py``); default black.

    At least one area must be positive.  Fields may be arrays for `torque_coefficients`.
    """

    A1: float
    A2: float
    A0: float
    R_x: float
    R_y: float
    R_z: float
    R0: float
    R0_bottom: float | None = None
    optics_sides: OpticalProperties = BLACK
    optics_top: OpticalProperties = BLACK
    optics_bottom: OpticalProperties = BLACK

    def __post_init__(self):
        _check_optics(self, ("optics_sides", "optics_top", "optics_bottom"))
        for name in ("A1", "A2", "A0"):
            object.__setattr__(self, name, _scalar(non_negative(name, getattr(self, name), unit="m^2")))
        for name in ("R_x", "R_y", "R0"):
            object.__setattr__(self, name, _scalar(non_negative(name, getattr(self, name), unit="m")))
        object.__setattr__(self, "R_z", _scalar(in_range("R_z", self.R_z, unit="m")))
        if self.R0_bottom is not None:
            object.__setattr__(self, "R0_bottom", _scalar(non_negative("R0_bottom", self.R0_bottom, unit="m")))
        if np.any(self.A0 + self.A1 + self.A2 <= 0.0):
            raise ValueError("A0 + A1 + A2 must be > 0 m^2 (a body needs a surface), got 0")

    def torque_coefficients(self, flow: FlowConditions) -> TorqueCoefficients:
        """C0..C3 (m^3) of Table 1, box column, hyperthermal closed form.

        Four side faces of Eq. (40b) plus the top (Eq. 19) or, for lam > pi/2, the bottom
        face.  Uses c0, c1, c2 of ``flow`` whatever ``flow.model`` (see `Cylinder`).
        """
        sides = self.A1 + self.A2
        sigma_d = flow.sigma_d
        arms = self.A1 * self.R_x + self.A2 * self.R_y
        R0_bottom = 0.0 if self.R0_bottom is None else self.R0_bottom
        return TorqueCoefficients(
            C0=2.0 * sides * self.R_z * flow.c0 / np.pi,
            C1=self.R_z * sides * flow.c1 / 2.0,
            # 4 R_z (A1 + A2)(c2 + sigma_d) / (3 pi): Table 1 (Eq. 42a prints 2/3 for 4/3)
            C2=4.0 * self.R_z * sides * (flow.c2 + sigma_d) / (3.0 * np.pi),
            C3=(2.0 * self.A0 * self.R0 - arms) * sigma_d,
            C3_below=(2.0 * self.A0 * R0_bottom - arms) * sigma_d,
        )

    def spin_averaged_torque(self, lam, *, density, speed, flow: FlowConditions) -> np.ndarray:
        """Spin-averaged FMF torque, N m, in (x0, y0, z0), shape (..., 3).

        As `Cylinder.spin_averaged_torque`: Eq. (43a) with `torque_coefficients` for the
        hyperthermal model, the panel model averaged over the spin phase for ``"exact"``.
        """
        return _spin_averaged_torque(lam, density, speed, flow, lambda: self.torque_coefficients(flow), self.to_panels)

    def to_panels(self) -> PanelBody:
        """Six (or five, open bottom) panels at the face centres, inward normals."""
        if any(np.ndim(getattr(self, n)) for n in ("A1", "A2", "A0", "R_x", "R_y", "R_z", "R0")):
            raise ValueError("to_panels needs a single box (scalar fields), got arrays")
        R_x, R_y, R_z = self.R_x, self.R_y, self.R_z
        areas = [self.A1, self.A1, self.A2, self.A2, self.A0]
        normals = [[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1]]
        centres = [[R_x, 0, R_z], [-R_x, 0, R_z], [0, R_y, R_z], [0, -R_y, R_z], [0, 0, self.R0]]
        optics = [self.optics_sides] * 4 + [self.optics_top]
        if self.R0_bottom is not None:
            areas.append(self.A0)
            normals.append([0, 0, 1])
            centres.append([0, 0, -self.R0_bottom])
            optics.append(self.optics_bottom)
        return PanelBody(np.array(areas, float), np.array(normals, float), np.array(centres, float),
                         *_optics_arrays(optics))
