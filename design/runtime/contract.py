"""Names of the surface-file contract (``surfaces/schema.json``), defined once."""

__all__ = ["SCHEMA_ID", "SCHEMA_IDS", "GAIN_NAMES", "GAIN_UNITS", "GAIN_LABELS", "AXES", "UNITS", "MAX_DEGREE",
           "MOTION_QUANTITY", "STAIR_QUANTITY"]

SCHEMA_IDS = ("gimbal-gain-surface/1", "gimbal-gain-surface/2", "gimbal-gain-surface/3", "gimbal-gain-surface/4",
               "gimbal-gain-surface/5", "gimbal-gain-surface/6")
"""Every version the runtime reads; version 2 adds what the identifying estimator needs, version 3
the scheduling coordinate of every model and the lookup-table model, version 4 the safe motion
limits (``motion_limits``, optional: the paper's surfaces have none), version 5 the motor's torque
lag (``plant.torque_lag``: the estimators' model of the torque that acted when it is not measured),
version 6 the stair limits (``stair_limits``, optional: the highest step frequency per box)."""
SCHEMA_ID = SCHEMA_IDS[-1]
"""The version written."""
GAIN_NAMES = ("kp", "ki", "kd")
GAIN_UNITS = {"kp": "N m/rad", "ki": "N m/(rad s)", "kd": "N m s/rad"}
"""The units of the gains (the torque in N m, the angle in rad, the time in s)."""
GAIN_LABELS = {g: f"{g.capitalize()} ({unit})" for g, unit in GAIN_UNITS.items()}
"""A gain with its unit, as tables and plots name it: "Kp (N m/rad)"."""
AXES = ("pitch", "roll")
UNITS = {"angle": "rad", "torque": "N m", "time": "s"}
MAX_DEGREE = 9
"""The highest power of x or y a polyIJ model of a surface file may have (I, J <= 9; the C
runtime's ``GIMBAL_MAX_DEGREE`` sizes its power buffers by it)."""
MOTION_QUANTITY = "ramp_time"
"""What ``motion_limits`` limits: the platform's ramp time (s) to its tilt, the shortest that keeps
the envelope; a robot that takes longer for the same tilt is inside too."""
STAIR_QUANTITY = "step_frequency"
"""What ``stair_limits`` limits: the stairs' step frequency (Hz) at their amplitude, the highest at which
the motor holds the box level; a robot that climbs slower is inside too."""
