"""Gain-surface design toolchain for the adaptive 2-axis gimbal controller of Sim & Jin (2022).

Stages, one subpackage each: :mod:`design.config` (the axis configurations) -> :mod:`design.model`
(plant, scenario, loop) -> :mod:`design.tuning` (the per-point NLP and the sweep) -> :mod:`design.fit`
(surfaces, model selection, JSON export) -> :mod:`design.firmware` (C headers) ->
:mod:`design.studies` (closed-loop proofs) -> :mod:`design.pages` (the review PDFs). The runtime
(:mod:`design.runtime`) stands alone on numpy; docs/pipeline.md maps the stages to their commands.
"""

__version__ = "0.1.0"
