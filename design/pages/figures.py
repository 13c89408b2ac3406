"""docs/figures.md: the figures of the committed outputs, quoted from them (``make reports``).

A figure a document copies by hand goes stale the first time its output is regenerated; this page
is written from the outputs themselves (surfaces/<axis>.json, reports/montecarlo.json,
reports/coupled.json, reports/bench.json), so the documentation can point to it instead.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..artefacts import Artefacts
from ..atomic import atomic_write_text
from ..runtime.contract import AXES

__all__ = ["figures_page", "write_figures"]


def _read(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def _pct(v) -> str:
    """A share as a percentage: 100.0 %, 99.5 %, 2.8 %, 0.018 % (never an exponent)."""
    if v is None:
        return "-"
    return f"{100 * v:.1f} %" if abs(v) >= 0.01 else f"{100 * v:.3f} %"


def _fixed(v, decimals: int = 2) -> str:
    """A figure in its unit at a fixed precision (0.01 deg, 0.01 s, a ratio to 0.01)."""
    return "-" if v is None else f"{v:.{decimals}f}"


def _count(share, n: int) -> str:
    """Boxes inside as a count of the boxes run, and the share: 180/200 (90.0 %)."""
    return "-" if share is None else f"{round(share * n)}/{n} ({_pct(share)})"


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows]


def _surfaces(docs: dict) -> list[str]:
    rows = []
    for axis, d in docs.items():
        solver = d["provenance"]["solver"]
        models = []
        for gain, g in d["gains"].items():
            models.append(f"{gain} {g['fixed']:g} fixed" if "fixed" in g else
                          f"{gain} {g.get('model', 'poly')} in {g.get('coordinate', 'x3')}")
        limits = d.get("motion_limits") or {}
        values = [v for row in limits.get("values", []) for v in row]
        ramps = f"{min(values):.2f}-{max(values):.2f} s at {limits['tilt_deg']:g} deg" if values else "-"
        rows.append([axis, f"{solver['solved']}/{solver['points']}", f"{solver['at_bound']}/{solver['points']}",
                     ", ".join(models), ramps,
                     f"{len(limits.get('infeasible', []))}/{len(values)}"])
    return ["## Surfaces (surfaces/<axis>.json)", "", "Points: the design grid's. Motion limit: the shortest ramp "
            "onto the tilt named that keeps Table 2's envelope over the uncertainty box, per point of the exported "
            "table; beyond the slowest: no ramp up to the slowest considered does (the robot must not carry such a "
            "box over that tilt).", ""] + _table(
        ["axis", "points solved", "points with a gain at its bound", "models", "motion limit (ramp)",
         "beyond the slowest"], rows)


def _montecarlo(mc: dict) -> list[str]:
    rows = []
    for axis, a in mc["axes"].items():
        for variant, s in a["summary"].items():
            rows.append([axis, variant, _count(s.get("inside_envelope"), a["runs"]),
                         _fixed(s.get("overshoot_p95_deg")), _fixed(s.get("overshoot_max_deg")),
                         _fixed(s.get("settling_p95_s")), _pct(s.get("x3_error_end_p95"))])
    return ["## Monte Carlo (reports/montecarlo.json)", "", "Every test of the study; coloured: the IMU's noise "
            "coloured and biased; outside-*: boxes outside the design domain.", ""] + _table(
        ["axis", "test / sensors", "boxes inside the envelope", "overshoot P95 (deg)", "max (deg)",
         "settling P95 (s)", "X3 error at the end, P95"], rows)


def _coupled(coupled: dict) -> list[str]:
    mc, rows = coupled["montecarlo"], []
    for key, s in mc["summary"].items():
        sensors, axis = key.split("/")
        if axis == "both":
            continue
        rows.append([axis, sensors, _count(s.get("inside_coupled"), mc["runs"]),
                     _fixed(s.get("overshoot_p95_coupled_deg")), _fixed(s.get("ise_ratio_median")),
                     _fixed(s.get("ise_ratio_p95"))])
    return ["## Coupled 2-DOF gimbal (reports/coupled.json)", "", f"{mc['runs']} boxes ({mc['non_physical']} of them "
            "no real rigid body; the study's page gives the figures without them), both platform motions at once; "
            "ISE ratio: coupled over one-axis at the robot's tilt.", ""] + _table(
        ["axis", "sensors", "boxes inside the envelope", "overshoot P95 (deg)", "ISE ratio median", "ISE ratio P95"],
        rows)


def _bench(b: dict) -> list[str]:
    m, s = b["machine"], b.get("surfaces_machine") or b["machine"]
    where = lambda k: f"{k['date']}, {k['cpu']} {k['cores']} cores, {k['platform']}"  # noqa: E731
    rows = [["one NLP per point, CasADi/IPOPT against SciPy", f"{b['casadi_s_per_point']:.3f} s against "
             f"{b['scipy_s_per_point']:.1f} s ({b['speedup']:.0f}x)", where(m)],
            ["sweep, both axes, cold / warm", f"{b['sweep_cold_s']:.1f} s / {b['sweep_warm_s']:.2f} s", where(m)],
            ["`surfaces` stage cold (sweep, selection, limits, export)", f"{b['surfaces_cold_s']:.1f} s (sweep "
             f"{b['surfaces_sweep_s']:.1f} s)", where(s)],
            ["AdaptiveController.step (Python)", f"{b['step_us']:.1f} \u00b5s", where(m)],
            ["gimbal_controller_step (C, double)", f"{b['c_step_ns']:.0f} ns", where(m)]]
    return ["## Benchmarks (reports/bench.json, `make bench`)", "", f"Python {m['python']}, CasADi {m['casadi']}.",
            ""] + _table(["what", "figure", "measured"], rows)


def figures_page(artefacts: Artefacts = Artefacts()) -> str:
    """The page's Markdown, from the outputs under ``artefacts``."""
    docs = {a: _read(artefacts.surface(a)) for a in AXES}
    parts = [["# Figures of the committed outputs", "", "Written by `make reports` from the outputs themselves "
              "(design/pages/figures.py); do not edit. The review PDFs (reports/<axis>.pdf) carry the sign-off's "
              "verdict and every criterion."],
             _surfaces(docs), _montecarlo(_read(artefacts.montecarlo)), _coupled(_read(artefacts.coupled)),
             _bench(_read(artefacts.bench))]
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def write_figures(out: Path, artefacts: Artefacts = Artefacts()) -> Path:
    atomic_write_text(out, figures_page(artefacts))
    return out
