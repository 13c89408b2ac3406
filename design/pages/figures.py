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

MC_VARIANTS = ("table2/exact", "table2/noisy", "stairs/noisy", "load-change/noisy", "uncertain/noisy")


def _read(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def _pct(v) -> str:
    """A share as a percentage: 100.0 %, 99.5 %, 2.8 %, 0.018 % (never 1e+02 %)."""
    if v is None:
        return "-"
    return f"{100 * v:.1f} %" if abs(v) >= 0.01 else f"{100 * v:.2g} %"


def _num(v, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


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
        limited = sum(v > limits.get("fastest", 0) for v in values)
        rows.append([axis, f"{solver['solved']}/{solver['points']}", str(solver["at_bound"]), ", ".join(models),
                     f"{limited} of {len(values)} ({len(limits.get('infeasible', []))} beyond the slowest)"])
    return ["## Surfaces (surfaces/<axis>.json)", ""] + _table(
        ["axis", "solved", "at a gain bound", "models", "points with a motion limit"], rows)


def _montecarlo(mc: dict) -> list[str]:
    rows = []
    for axis, a in mc["axes"].items():
        for variant in MC_VARIANTS:
            s = a["summary"].get(variant)
            if s is None:
                continue
            rows.append([axis, variant, str(a["runs"]), _pct(s.get("inside_envelope")),
                         _num(s.get("overshoot_p95_deg")), _num(s.get("overshoot_max_deg")),
                         _num(s.get("settling_p95_s")), _pct(s.get("x3_error_end_p95"))])
    return ["## Monte Carlo (reports/montecarlo.json)", ""] + _table(
        ["axis", "test / sensors", "boxes", "inside the envelope", "overshoot P95 (deg)", "max (deg)",
         "settling P95 (s)", "X3 error at the end, P95"], rows)


def _coupled(coupled: dict) -> list[str]:
    rows = []
    for key, s in coupled["montecarlo"]["summary"].items():
        sensors, axis = key.split("/")
        if axis == "both":
            continue
        rows.append([axis, sensors, _pct(s.get("inside_coupled")), _num(s.get("overshoot_p95_coupled_deg")),
                     _num(s.get("ise_ratio_median")), _num(s.get("ise_ratio_p95"))])
    return ["## Coupled 2-DOF gimbal (reports/coupled.json)", "", f"{coupled['montecarlo']['runs']} boxes, both "
            "platform motions at once; ISE ratio: coupled over one-axis at the robot's tilt.", ""] + _table(
        ["axis", "sensors", "inside the envelope", "overshoot P95 (deg)", "ISE ratio median", "ISE ratio P95"], rows)


def _bench(b: dict) -> list[str]:
    m, s = b["machine"], b.get("surfaces_machine") or b["machine"]
    rows = [["one NLP per point, CasADi/IPOPT against SciPy", f"{b['casadi_s_per_point']:.3g} s against "
             f"{b['scipy_s_per_point']:.3g} s ({b['speedup']:.0f}x)", m["date"]],
            ["sweep, both axes, cold / warm", f"{b['sweep_cold_s']:.1f} s / {b['sweep_warm_s']:.2f} s", m["date"]],
            ["`surfaces` stage cold (sweep, selection, limits, export)", f"{b['surfaces_cold_s']:.1f} s (sweep "
             f"{b['surfaces_sweep_s']:.1f} s)", s["date"]],
            ["AdaptiveController.step (Python)", f"{b['step_us']:.1f} us", m["date"]],
            ["gimbal_controller_step (C, double)", f"{b['c_step_ns']:.0f} ns", m["date"]]]
    return ["## Benchmarks (reports/bench.json, `make bench`)", "", f"Machine: {m['cpu']}, {m['cores']} cores, "
            f"Python {m['python']}, CasADi {m['casadi']}.", ""] + _table(["what", "figure", "measured"], rows)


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
