"""Physical constants used throughout gtoattitude, each stated once with its source.

All values are SI (m, s, kg, rad).
"""

import math

MU_EARTH = 3.986004418e14  # m^3 s^-2, Earth's gravitational parameter (IERS Conventions 2010, Table 1.1; WGS 84)
R_EARTH = 6378137.0  # m, Earth's equatorial radius (WGS 84)
J2_EARTH = 1.08262668e-3  # -, Earth's second zonal harmonic (EGM96 / Vallado, 4th ed., Table D-1)
FLATTENING_EARTH = 1.0 / 298.257223563  # -, WGS 84 flattening
OMEGA_EARTH = 7.2921150e-5  # rad s^-1, Earth's mean rotation rate (IERS Conventions 2010)

MU_SUN = 1.32712440041e20  # m^3 s^-2, Sun's GM, TDB-compatible (IERS Conventions 2010, Table 1.1; DE421)
MU_MOON = 4.902800066e12  # m^3 s^-2, Moon's GM = 0.0123000371 MU_EARTH (IERS Conventions 2010, Table 1.1)

AU = 1.495978707e11  # m, astronomical unit (IAU 2012 Resolution B2)
R_SUN = 6.957e8  # m, nominal solar radius (IAU 2015 Resolution B3)
R_MOON = 1737.4e3  # m, Moon's mean radius (IAU WG on Cartographic Coordinates and Rotational Elements 2015)

SECONDS_PER_DAY = 86400.0  # s
BOLTZMANN = 1.380649e-23  # J K^-1, Boltzmann constant (exact, SI 2019 redefinition)
J2000_EPOCH = "2000-01-01T12:00:00"  # UTC label of the J2000.0 epoch used for angle series (TT-UTC ignored, < 70 s)

DEG = math.pi / 180.0  # rad per degree, for conversions at the edges only

PAPER_MU_EARTH = 3.986e14  # m^3 s^-2, value printed after Eq. (44) of the paper (used only to reproduce its numbers)
OBLIQUITY_J2000 = 84381.448 / 3600.0 * DEG  # rad, mean obliquity of the ecliptic at J2000.0 (IAU 1976; Lieske et al. 1977)
G0 = 9.80665  # m s^-2, standard gravity (CGPM 1901), for specific impulse in s

SPEED_OF_LIGHT = 299792458.0  # m s^-1, exact (SI definition of the metre)
SOLAR_IRRADIANCE_1AU = 1361.0  # W m^-2, nominal total solar irradiance at 1 AU (IAU 2015 Resolution B3)
