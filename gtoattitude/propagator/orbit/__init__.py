"""Orbit between passes: Kepler elements, J2, the Sun and Moon, drag decay."""
