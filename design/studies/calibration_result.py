"""The calibration's result (:mod:`design.studies.calibration`) as committed in reports/calibration.json:
the dataclass, its file and its summary as printed."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from ..atomic import atomic_write_text, study_json
from ..config import load_axis
from ..runtime.contract import AXES

__all__ = ["CalibrationResult", "write", "load", "summary_lines"]


@dataclass
class CalibrationResult:
    """``hypotheses``: per discrete choice its best vector, figures, residuals and cost; ``best``: the
    name of the lowest; ``identifiability``, ``profiles``, ``plausible`` and ``conflicts`` of the best one;
    ``ours``: our surfaces on the best plant (:func:`ours_on`);
    ``today``: the paper's controller on the design's plant (its Table 2 runs: loaded, per radian);
    ``paper``: the measured figures; ``names``, ``ranges`` (with reasons), ``tolerance``; ``seconds``."""

    hypotheses: dict
    best: str
    identifiability: dict
    profiles: dict
    plausible: dict
    conflicts: list
    ours: dict
    today: dict
    paper: dict
    names: list
    ranges: dict
    tolerance: list
    samples: dict
    seconds: float

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "CalibrationResult":
        return cls(**d)

    def vector(self, name: str | None = None) -> dict:
        """{parameter: value} of a hypothesis's best (default: the best's)."""
        return dict(zip(self.names, self.hypotheses[name or self.best]["vector"]))


def write(result: CalibrationResult, path: Path) -> None:
    """reports/calibration.json, atomically; the run time is printed, not stored (it differs run to run)."""
    d = result.to_dict()
    d.pop("seconds")
    atomic_write_text(path, study_json(d))


def load(path: Path) -> CalibrationResult:
    d = json.loads(Path(path).read_text())
    return CalibrationResult.from_dict({**d, "seconds": math.nan})


def summary_lines(r: CalibrationResult) -> list[str]:
    """The fit as a reader takes it: per figure the paper, the calibrated plant and today's plant."""
    cases = {a: [c.name for c in load_axis(a).cases] for a in AXES}
    best = r.hypotheses[r.best]
    lines = [f"Calibration of the plant to the paper's Table 2 (residuals in units of {r.tolerance[0]:g} deg, "
             f"{r.tolerance[1]:g} s)"]
    for name, h in r.hypotheses.items():
        lines.append(f"  {name:22s} cost {h['cost']:8.2f}  ({h['evaluations']} plants)" + ("  <- best" if name == r.best
                                                                                           else ""))
    lines.append(f"{'axis':6s} {'case':11s} {'figure':10s} {'paper':>7s} {'calibrated':>11s} {'today':>7s}")
    for a in AXES:
        for i, c in enumerate(cases[a]):
            for k, what in enumerate(("overshoot", "settling")):
                lines.append(f"{a:6s} {c:11s} {what:10s} {r.paper[a][i][k]:7.2f} {best['figures'][a][i][k]:11.2f} "
                             f"{r.today['figures'][a][i][k]:7.2f}")
    ident = r.identifiability
    lines.append(f"Jacobian: rank {ident['rank']} of {ident['parameters']}, condition {ident['condition']:.3g}")
    for n, v in r.vector().items():
        lo, hi = r.plausible[n]
        lines.append(f"  {n:22s} {v:9.4f}   plausible {lo:.4f} - {hi:.4f}   sensitivity "
                     f"{ident['sensitivity'][n]:.3g}")
    return lines
