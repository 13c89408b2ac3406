"""What the pages of one axis report read (:class:`AxisInputs`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import pandas as pd  # noqa: E402

from ..artefacts import Artefacts  # noqa: E402
from ..config import GAIN_NAMES, AxisConfig  # noqa: E402
from ..runtime.schedule import GainSchedule  # noqa: E402


@dataclass
class AxisInputs:
    """Everything the pages of one axis report read."""

    cfg: AxisConfig
    doc_path: Path
    doc: dict
    schedule: GainSchedule
    paper: GainSchedule
    points: pd.DataFrame
    validation: pd.DataFrame | None = None
    sensitivity: pd.DataFrame | None = None
    montecarlo: dict | None = None
    table2: dict | None = None
    coupled: dict | None = None
    front: dict | None = None
    _criteria: list | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def load(cls, cfg: AxisConfig, surfaces: Path, validation=None, sensitivity=None, montecarlo=None,
             table2=None, coupled=None, front=None) -> "AxisInputs":
        files = Artefacts(surfaces)
        doc_path = files.surface(cfg.axis)
        schedule = GainSchedule.load(doc_path)
        return cls(cfg, doc_path, schedule.document, schedule, GainSchedule.load(files.surface(cfg.axis, "paper")),
                   pd.read_csv(files.points(cfg.axis), keep_default_na=False), validation, sensitivity,
                   montecarlo, table2, coupled, front)

    def criteria(self) -> list:
        """The sign-off's criteria of these inputs (:func:`design.studies.signoff.criteria`), computed once (the
        sign-off, service and envelope pages print them)."""
        from ..studies.signoff import criteria

        if self._criteria is None:
            self._criteria = criteria(self.cfg, self.doc, self.schedule, self.points, self.validation, self.table2,
                                      self.montecarlo, self.sensitivity, self.coupled, self.front)
        return self._criteria

    @property
    def scheduled(self) -> list[str]:
        """The gains that are surfaces (not fixed)."""
        return [g for g in GAIN_NAMES if "model" in self.doc["gains"][g]]
