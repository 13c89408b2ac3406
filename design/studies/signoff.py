"""The release criteria of one axis's gains: every figure the sign-off depends on, its limit,
the measured value and pass/fail, computed from the stage outputs it comes from (the surface
JSON, the points CSV, the validation between grid points, Table 2 and the Monte Carlo).

The report prints :func:`criteria` on its first page; the tests read the numbers back from
the PDF and compare them with these outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config import AxisConfig
from ..model.loop import margins, sensitivity_peak
from ..fit.paper import TABLE2_ENVELOPE
from ..runtime.schedule import GainSchedule
from ..fit.selection import GRID_LIMITS, gate_failures, relative_error

__all__ = ["Criterion", "MS_TOLERANCE", "COST_LIMIT_PCT", "criteria", "robust_ms", "level_margins"]

MS_TOLERANCE = 1.005
"""The design's Ms constraint holds on 120 frequencies; Ms is measured on 4000, where the peak
can sit between two constrained frequencies: up to 0.5 % above the bound is the constraint met."""
COST_LIMIT_PCT = 2.0
"""Largest accepted cost increase of the scheduled gains over the point optimum between grid points (%)."""
SETTLE_LIMIT_S = 2.0
"""After a luggage change, the X3 estimate back within 5 % in at most this (s)."""


@dataclass(frozen=True)
class Criterion:
    name: str
    limit: str
    value: str
    ok: bool


def robust_ms(cfg: AxisConfig, schedule: GainSchedule, error: float) -> tuple[float, float, float]:
    """Largest Ms on the true plant when the scheduler is given X3 off by +-``error`` (relative),
    over every grid level at X2 = -a, 0, a: (Ms, X2, X3 of the true plant)."""
    worst = (0.0, 0.0, 0.0)
    for level, a in zip(schedule.domain.x3, schedule.domain.x2_halfwidth):
        for x2 in (-a, 0.0, a):
            x1 = cfg.point(cfg.grid.x3.index(level), x2)[0]
            for wrong in (level * (1 - error), level * (1 + error)):
                ms = sensitivity_peak(*schedule.gains(x2, wrong), x1, level, cfg.loop_constants)
                worst = max(worst, (ms, x2, level))
    return worst


def level_margins(cfg: AxisConfig, schedule: GainSchedule) -> pd.DataFrame:
    """Classical margins of the scheduled gains at each luggage level, X2 = 0."""
    rows = []
    for k, level in enumerate(cfg.grid.x3):
        x1 = cfg.point(k, 0.0)[0]
        gains = schedule.gains(0.0, level)
        m = margins(*gains, x1, level, cfg.loop_constants)
        rows.append({"level": k, "mass_kg": cfg.physical.luggage_mass[k], "x1": x1, "x3": level,
                     "kp": gains[0], "ki": gains[1], "kd": gains[2], **m._asdict()})
    return pd.DataFrame(rows)


def _fmt(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}g}"


def criteria(cfg: AxisConfig, doc: dict, schedule: GainSchedule, points: pd.DataFrame,
             validation: pd.DataFrame | None, table2: dict | None, montecarlo: dict | None,
             sensitivity: pd.DataFrame | None = None, coupled: dict | None = None) -> list[Criterion]:
    """Every release criterion of the axis that its inputs allow (a missing input: its rows are left out):
    ``sensitivity`` the X1 study (design.studies.validation.x1_sensitivity), ``coupled`` reports/coupled.json."""
    out: list[Criterion] = []
    solver = doc.get("provenance", {}).get("solver", {})
    out.append(Criterion("grid points solved", "all", f"{solver.get('solved')} / {solver.get('points')}",
                         solver.get("solved") == solver.get("points")))
    out.append(Criterion("grid points with a gain at a bound", "0", str(solver.get("at_bound")),
                         solver.get("at_bound") == 0))
    bound = np.array([cfg.max_sensitivity_at(x) for x in points["x3"]])
    ratio = float(np.max(points["ms"] / bound))
    out.append(Criterion("Ms at the grid points / design bound, max", f"<= {MS_TOLERANCE:g}", f"{ratio:.4f}",
                         ratio <= MS_TOLERANCE))
    fitted = schedule.gains_array(points["x2"], points["x3"])
    for k, gain in enumerate(("kp", "ki", "kd")):
        if "model" not in doc["gains"][gain]:
            continue
        opt = points[gain].to_numpy()
        err = float(relative_error(fitted[k], opt, np.abs(opt).max()).max())
        out.append(Criterion(f"{gain} surface error at the grid points, max", f"<= {100 * GRID_LIMITS[gain]:.0f} %",
                             f"{100 * err:.2f} %", err <= GRID_LIMITS[gain]))
        band = gate_failures(gain, lambda x2, x3, k=k: schedule.gains_array(x2, x3)[k], points, schedule.domain)
        out.append(Criterion(f"{gain} between levels within 70-130 % of the neighbours' optima", "pass",
                             "pass" if not band else "fail", not band))
    service = cfg.objective.service_max_sensitivity
    if validation is not None:
        ms = float(validation["ms"].max())
        out.append(Criterion(f"Ms of the schedule over the validation grid ({len(validation)} points), max",
                             f"<= {service:g}", f"{ms:.3f}", ms <= service))
        cost = float(validation["cost_increase_pct"].max())
        out.append(Criterion("cost of the schedule over the point optimum there, max", f"<= {COST_LIMIT_PCT:g} %",
                             f"{cost:.2g} %", cost <= COST_LIMIT_PCT))
    lm = level_margins(cfg, schedule)
    out.append(Criterion("phase margin at the luggage levels (X2 = 0), smallest |PM| over the crossovers", ">= 29 deg",
                         f"{lm.phase_margin_deg.min():.1f} deg", lm.phase_margin_deg.min() >= 29))
    out.append(Criterion("gain margin there, min", ">= 6 dB", f"{lm.gain_margin_db.min():.1f} dB",
                         lm.gain_margin_db.min() >= 6))
    dt = cfg.controller.sample_time
    out.append(Criterion("delay margin there, min", f"> {1e3 * dt:g} ms (1 sample)",
                         f"{1e3 * lm.delay_margin_s.min():.1f} ms", lm.delay_margin_s.min() > dt))
    env = TABLE2_ENVELOPE
    if table2 is not None:
        rows = [r for r in table2["rows"] if r["axis"] == cfg.axis and r["controller"] == "adaptive"]
        ovs, settle = max(r["overshoot_deg"] for r in rows), max(r["settling_s"] for r in rows)
        settled = all(r["settled"] for r in rows)
        out.append(Criterion("Table 2, adaptive (exact and noisy sensors): overshoot, max",
                             f"<= {env['overshoot_deg']:g} deg", f"{ovs:.2f} deg", ovs <= env["overshoot_deg"]))
        out.append(Criterion("Table 2, adaptive: settling, max", f"<= {env['settling_s']:g} s",
                             f"{settle:.2f} s" if settled else "not settled", settled and settle <= env["settling_s"]))
        ise = max(q["ise_adaptive_over_oracle"] for q in table2["ise_ratio"] if q["axis"] == cfg.axis)
        out.append(Criterion("Table 2 (exact sensors): ISE adaptive / oracle, max", "<= 1.25", f"{ise:.3f}", ise <= 1.25))
    if montecarlo is not None:
        s, n = montecarlo["summary"], montecarlo["runs"]
        for sensors, x3_limit in (("exact", 0.10), ("noisy", 0.20)):
            t2 = s[f"table2/{sensors}"]
            out.append(Criterion(f"Monte Carlo ({n} boxes, {sensors}): inside the envelope", "100 %",
                                 f"{100 * t2['inside_envelope']:.1f} %", t2["inside_envelope"] == 1.0))
            gap = t2["overshoot_p95_deg"] - t2["overshoot_p95_true_x_deg"]
            out.append(Criterion(f"Monte Carlo ({sensors}): P95 overshoot - with the true X", "<= 0.2 deg",
                                 f"{round(gap, 3) + 0.0:+.3f} deg", gap <= 0.2))
            out.append(Criterion(f"Monte Carlo ({sensors}): X3 error at the end, P95", f"<= {100 * x3_limit:.0f} %",
                                 f"{100 * t2['x3_error_end_p95']:.1f} %", t2["x3_error_end_p95"] <= x3_limit))
        for sensors in ("exact", "noisy"):
            lc = s[f"load-change/{sensors}"]
            key, what = ("x3_settle_max_s", "max") if sensors == "exact" else ("x3_settle_p95_s", "P95")
            out.append(Criterion(f"luggage change ({sensors}): X3 within 5 % after, {what}",
                                 f"<= {SETTLE_LIMIT_S:g} s", f"{lc[key]:.2f} s", lc[key] <= SETTLE_LIMIT_S))
        for key, when in (("x3_error_end_p95", "end of the run"), ("x3_error_end_of_loading_p95", "end of loading")):
            error = s["table2/noisy"][key]
            ms, _, _ = robust_ms(cfg, schedule, error)
            out.append(Criterion(f"Ms on the true plant, X3 estimate off by +-{100 * error:.1f} % (noisy P95, {when}), max",
                                 f"<= {service:g}", f"{ms:.3f}", ms <= service))
    if sensitivity is not None:
        cost = float(sensitivity.loc[sensitivity.x1_factor != 1.0, "cost_increase_pct"].max())
        out.append(Criterion("X1 off by +-50 %: cost of the nominal gains over the plant's optimum, max",
                             f"<= {COST_LIMIT_PCT:g} %", f"{cost:.2f} %", cost <= COST_LIMIT_PCT))
    if coupled is not None:
        for sensors, x3_limit in (("exact", 0.10), ("noisy", 0.20)):
            c = coupled["montecarlo"]["summary"][f"{sensors}/{cfg.axis}"]
            out.append(Criterion(f"coupled 2-DOF gimbal, Monte Carlo ({sensors}): inside the envelope", "100 %",
                                 f"{100 * c['inside_coupled']:.1f} %", c["inside_coupled"] == 1.0))
            out.append(Criterion(f"coupled 2-DOF gimbal ({sensors}): X3 error at the end, P95",
                                 f"<= {100 * x3_limit:.0f} %", f"{100 * c['x3_error_end_p95_coupled']:.1f} %",
                                 c["x3_error_end_p95_coupled"] <= x3_limit))
        tolerance = coupled["settings"]["ise_tolerance"]
        ratio = max(t["ise_ratio"] for t in coupled["table2"] if t["axis"] == cfg.axis)
        out.append(Criterion("coupled 2-DOF gimbal, Table 2: ISE coupled / one-axis, max",
                             f"<= {1 + tolerance:.2f}", f"{ratio:.3f}", ratio <= 1 + tolerance))
    return [Criterion(c.name, c.limit, c.value, bool(c.ok)) for c in out]
