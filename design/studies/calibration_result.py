"""The calibration's result (:mod:`design.studies.calibration`) as committed in reports/calibration.json:
the dataclass, its file and its summary as printed, and what the search's samples say about the fit
(identifiability, profiles, the plausible set, conflicts)."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text, study_json
from ..config import load_axis
from ..runtime.contract import AXES

__all__ = ["CalibrationResult", "write", "load", "summary_lines", "identifiability", "profiles", "conflicts",
           "plausible"]


@dataclass
class CalibrationResult:
    """``hypotheses``: per discrete choice its best vector, figures, residuals and cost; ``best``: the
    name of the lowest; ``identifiability``, ``profiles``, ``plausible`` and ``conflicts`` of the best one,
    ``constrained``: per figure it leaves off, the best of the others with that figure held
    (:func:`design.studies.calibration.constrained`);
    ``ours``: our surfaces on the best plant (:func:`ours_on`);
    ``today``: the paper's controller on the design's plant (its Table 2 runs: loaded, per radian);
    ``paper``: the measured figures; ``names``, ``ranges`` (with reasons), ``tolerance``; ``seconds``."""

    hypotheses: dict
    best: str
    identifiability: dict
    profiles: dict
    plausible: dict
    conflicts: list
    constrained: list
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


def identifiability(jac: np.ndarray, names) -> dict:
    """What the figures pin: the singular values of the residuals' Jacobian (per unit of each parameter's
    range; with fewer figures than parameters the missing ones are 0), its numerical rank (singular values
    above 1 % of the largest), the condition of its nonzero part, each parameter's sensitivity (the
    column's norm: the residual change, in tolerances, over the parameter's whole range), the weakest
    direction (the last right singular vector: a null direction where the rank is short) and per
    parameter its share in the directions beyond the rank (0: pinned by the figures, 1: not at all)."""
    jac = np.asarray(jac, dtype=float)
    _, sv, vt = np.linalg.svd(jac, full_matrices=True)
    n = jac.shape[1]
    sv = np.concatenate([sv, np.zeros(n - len(sv))])
    rank = int(np.sum(sv > 1e-2 * sv[0]))
    loose = np.linalg.norm(vt[rank:], axis=0) if rank < n else np.zeros(n)
    return {"singular_values": sv.tolist(), "condition": float(sv[0] / sv[rank - 1]), "rank": rank,
            "parameters": n, "sensitivity": dict(zip(names, np.linalg.norm(jac, axis=0).tolist())),
            "weakest_direction": dict(zip(names, vt[-1].tolist())), "unidentified": dict(zip(names, loose.tolist()))}


def profiles(samples: np.ndarray, costs: np.ndarray, names, lo, hi, bins: int = 12) -> dict:
    """Per parameter, the lowest cost among the samples in each of ``bins`` equal bins of its range
    (None where a bin holds none): a profile of the cost over the samples taken, the other parameters free.
    A flat profile is a parameter the figures cannot tell."""
    out = {}
    for j, name in enumerate(names):
        edges = np.linspace(lo[j], hi[j], bins + 1)
        idx = np.clip(np.searchsorted(edges, samples[:, j], side="right") - 1, 0, bins - 1)
        best = [float(costs[idx == b].min()) if np.any(idx == b) else None for b in range(bins)]
        out[name] = {"centres": ((edges[:-1] + edges[1:]) / 2).tolist(), "cost": best}
    return out


def conflicts(sample_residuals: np.ndarray) -> list[dict]:
    """Per figure (Table 2's order: pitch's then roll's cases, overshoot then settling), what the plants
    tried say about it: the range of residuals they reach, how many reproduce it within the tolerance,
    and the lowest cost of the other eleven figures among those, against the lowest without that
    condition. A figure some plants reproduce, but only at a much higher cost of the others, is in
    conflict with them: no plant tried gives both."""
    r = np.asarray(sample_residuals, dtype=float)
    out = []
    for i in range(r.shape[1]):
        others = np.sum(np.delete(r, i, axis=1) ** 2, axis=1)
        ok = np.abs(r[:, i]) <= 1.0
        out.append({"reached": [float(r[:, i].min()), float(r[:, i].max())], "within": int(ok.sum()),
                    "others_cost_with": float(others[ok].min()) if ok.any() else None,
                    "others_cost_free": float(others.min())})
    return out


def plausible(samples: np.ndarray, costs: np.ndarray, best_cost: float, names, margin: float) -> dict:
    """Per parameter, the [low, high] of the samples whose cost is within ``margin`` of the best
    (about one tolerance more per figure on the twelve): the plausible set, the range a parameter
    the data cannot pin keeps."""
    near = samples[costs <= best_cost + margin]
    return {name: [float(near[:, j].min()), float(near[:, j].max())] for j, name in enumerate(names)}
