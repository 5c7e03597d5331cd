"""Data files shipped with the package (see each consumer's docstring for provenance).

``SW-All.txt.gz``: CelesTrak's space-weather file (https://celestrak.org/SpaceData/),
read by :mod:`gtoattitude.models.space_weather`.
"""
