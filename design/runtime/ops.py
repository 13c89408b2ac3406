"""Element-wise operations for the runtime's kernels, so that one piece of code steps one
controller (Python floats) or many at once (numpy arrays of the same shape).

A kernel computes every branch and picks with ``where``; it never divides by a value that
could be zero or takes the square root of one that could be negative (``FLOAT`` would raise
where numpy returns inf or NaN). Both namespaces do the same IEEE arithmetic, so the two
paths agree to the last bit (tests/test_identifier.py::test_batch_controller_equals_single_controllers).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

__all__ = ["FLOAT", "ARRAY"]

FLOAT = SimpleNamespace(
    sin=math.sin, cos=math.cos, sqrt=math.sqrt, isfinite=math.isfinite, minimum=min, maximum=max,
    where=lambda c, a, b: a if c else b, both=lambda a, b: a and b, either=lambda a, b: a or b,
)
"""Plain floats: one controller, no numpy call per operation."""

ARRAY = SimpleNamespace(
    sin=np.sin, cos=np.cos, sqrt=np.sqrt, isfinite=np.isfinite, minimum=np.minimum, maximum=np.maximum,
    where=np.where, both=np.logical_and, either=np.logical_or,
)
"""numpy arrays: many controllers, one operation each for all of them."""
