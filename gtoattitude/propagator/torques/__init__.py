"""Environmental torques between perigee passes, per revolution."""
