"""Names of the surface-file contract (``surfaces/schema.json``), defined once."""

__all__ = ["SCHEMA_ID", "SCHEMA_IDS", "GAIN_NAMES", "AXES", "UNITS"]

SCHEMA_IDS = ("gimbal-gain-surface/1", "gimbal-gain-surface/2", "gimbal-gain-surface/3")
"""Every version the runtime reads; version 2 adds what the identifying estimator needs, version 3
the scheduling coordinate of every model and the lookup-table model."""
SCHEMA_ID = SCHEMA_IDS[-1]
"""The version written."""
GAIN_NAMES = ("kp", "ki", "kd")
AXES = ("pitch", "roll")
UNITS = {"angle": "rad", "torque": "N m", "time": "s"}
