"""Names of the surface-file contract (DESIGN.md, "The JSON contract"), defined once."""

__all__ = ["SCHEMA_ID", "GAIN_NAMES", "AXES"]

SCHEMA_ID = "gimbal-gain-surface/1"
GAIN_NAMES = ("kp", "ki", "kd")
AXES = ("pitch", "roll")
