"""Names of the surface-file contract (``surfaces/schema.json``), defined once."""

__all__ = ["SCHEMA_ID", "GAIN_NAMES", "AXES", "UNITS"]

SCHEMA_ID = "gimbal-gain-surface/1"
GAIN_NAMES = ("kp", "ki", "kd")
AXES = ("pitch", "roll")
UNITS = {"angle": "rad", "torque": "N m", "time": "s"}
