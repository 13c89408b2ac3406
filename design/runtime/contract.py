"""Names of the surface-file contract (``surfaces/schema.json``), defined once."""

__all__ = ["SCHEMA_ID", "SCHEMA_IDS", "GAIN_NAMES", "GAIN_UNITS", "GAIN_LABELS", "AXES", "UNITS", "MAX_DEGREE",
           "MOTION_QUANTITY", "MAX_LEVELS", "MAX_POINTS", "MAX_DEPTH"]

SCHEMA_IDS = ("gimbal-gain-surface/1", "gimbal-gain-surface/2", "gimbal-gain-surface/3", "gimbal-gain-surface/4",
               "gimbal-gain-surface/5")
"""Every version the runtime reads; version 2 adds what the identifying estimator needs, version 3
the scheduling coordinate of every model and the lookup-table model, version 4 the safe motion
limits (``motion_limits``, optional: the paper's surfaces have none), version 5 the motor's torque
lag (``plant.torque_lag``: the estimators' model of the torque that acted when it is not measured)."""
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
MAX_LEVELS = 1000
"""The most X3 levels a surface file may have (``domain.x3``, and so the rows of every table). The
design's grids have one level per luggage mass of the configuration, 6 per axis, and each level
costs ``x2_points`` solves of the tuning problem: a thousand is beyond any grid a sweep would solve,
and it keeps every per-level computation of the runtime (the bounds' proof, one cell per level)
small."""
MAX_POINTS = 1001
"""The most X2 points per level (``domain.x2_points``) and values per row of a table (a gain's
lookup table, ``motion_limits.values``). The design's grids have 41 (the paper's); 1001 resolves a
five-hundredth of the half-width, 25 times finer. With :data:`MAX_LEVELS` a table holds at most
about a million values, so what a file asks the runtime to allocate stays proportional to the file
(a grid sampled 8 times denser at the limits would already be 64 million points)."""
MAX_DEPTH = 32
"""The deepest nesting of objects and arrays a surface file may have. The runtime's fields nest 4
deep (``gains.kp.terms[k][i]``), the design's free-form sections (``provenance``, ``fit``) 7; 32
leaves room for any such record and keeps every walk of a document far from Python's recursion
limit."""
MOTION_QUANTITY = "ramp_time"
"""What ``motion_limits`` limits: the platform's ramp time (s) to its tilt, the shortest that keeps
the envelope; a robot that takes longer for the same tilt is inside too."""
