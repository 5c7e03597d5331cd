"""Attitude estimation from Sun- and Earth-sensor data: batch, filters and smoother (filters built on filterpy)."""
