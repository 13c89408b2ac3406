"""Gain-surface design toolchain for the adaptive 2-axis gimbal controller of Sim & Jin (2022).

Pipeline: plant -> scenario -> tuning -> sweep -> surface -> export -> report; the runtime
(:mod:`design.runtime`) stands alone on numpy.
"""

__version__ = "0.1.0"
