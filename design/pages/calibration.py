"""The reproduction report's calibration pages: the plant fitted to the paper's measured Table 2
(reports/calibration.json, :mod:`design.studies.calibration`), per figure and per parameter, and the
cost's profiles."""

from __future__ import annotations

import math
import textwrap

import matplotlib.pyplot as plt
import numpy as np

from ..runtime.contract import AXES
from .pdf import A4, MIN_FONT_PT, Pdf, mark_rows, para, table, table_bottom

__all__ = ["calibration_pages", "calibration_summary", "calibration_text", "fit_rows"]

_CASES = ("empty", "3kg-offset", "5kg")
_UNITS = {"ramp": ("s", 1.0), "rest": ("s", 1.0), "blend": ("of the ramp", 1.0), "torque_lag": ("ms", 1e3),
          "delay": ("ms", 1e3), "friction": ("N m", 1.0), "damping": ("N m s/rad", 1.0), "pivot_height": ("m", 1.0)}


def fit_rows(r, cases=_CASES) -> tuple[list[list[str]], list[int]]:
    """Per figure: axis, case, figure, the paper's, the calibrated plant's and its residual, today's
    plant's; and the rows outside the tolerance."""
    best, rows, off = r.hypotheses[r.best], [], []
    tol = r.tolerance
    for a in AXES:
        for i, c in enumerate(cases[:len(r.paper[a])]):
            for k, (what, unit) in enumerate((("overshoot", "deg"), ("settling", "s"))):
                cal, paper = best["figures"][a][i][k], r.paper[a][i][k]
                if abs(cal - paper) > tol[k]:
                    off.append(len(rows))
                today = r.today["figures"][a][i][k]
                rows.append([a, c, f"{what} ({unit})", f"{paper:.2f}", f"{cal:.2f}", f"{cal - paper:+.2f}",
                             _settling(today) if k else f"{today:.2f}"])
    return rows, off


def calibration_summary(r) -> dict:
    """The fit in brief: the best reading, its cost, and per axis how many of its figures the calibrated plant
    gives within the tolerance and which not ("3kg-offset settling 0.79 s (paper 2.11)")."""
    best, tol = r.hypotheses[r.best], r.tolerance
    axes = {}
    for a in AXES:
        off, n = [], 0
        for i, c in enumerate(_CASES[:len(r.paper[a])]):
            for k, (what, unit) in enumerate((("overshoot", "deg"), ("settling", "s"))):
                n += 1
                cal, paper = best["figures"][a][i][k], r.paper[a][i][k]
                if abs(cal - paper) > tol[k]:
                    off.append(f"{c} {what} {cal:.2f} {unit} (paper {paper:.2f})")
        axes[a] = {"figures": n, "within": n - len(off), "off": off}
    return {"best": r.best, "cost": best["cost"], "today_cost": r.today["cost"], "tolerance": list(tol), "axes": axes}


def calibration_text(c: dict) -> str:
    """One paragraph: how close the plant fitted to the paper's Table 2 comes, and what that means."""
    within = sum(e["within"] for e in c["axes"].values())
    total = sum(e["figures"] for e in c["axes"].values())
    return (f"Fitted to the paper's Table 2 (the calibration pages), the best plant ({c['best']}) gives {within} of "
            f"{total} figures within {c['tolerance'][0]:g} deg / {c['tolerance'][1]:g} s of the paper's (cost "
            f"{c['cost']:.1f} against {c['today_cost']:.0f} on today's plant)"
            + (": the design's plant is kept, not anchored." if within < total else "."))


def _parameter(name: str) -> tuple[str, float]:
    return _UNITS[name.split(".")[-1]]


def _settling(v: float, window: float = 4.99) -> str:
    """A settling time as read: "none" (never left the band), "not settled" (out at the window's end)."""
    return "none" if v == 0 else "not settled" if v >= window else f"{v:.2f}"


def _value(name: str, v: float) -> str:
    """A parameter in its page unit; a delay in the whole samples the simulation uses."""
    unit, f = _parameter(name)
    return f"{round(f * v):d}" if name.endswith(".delay") else f"{f * v:.3g}"


def _parameter_rows(r) -> list[list[str]]:
    rows = []
    ident = r.identifiability
    for j, name in enumerate(r.names):
        unit, _ = _parameter(name)
        lo, hi, _ = r.ranges[name]
        v = r.hypotheses[r.best]["vector"][j]
        plo, phi = r.plausible[name]
        at = " (bound)" if min(v - lo, hi - v) <= 0.01 * (hi - lo) else ""
        today = "-" if name in ("rest", "blend") else _value(name, r.today["vector"][j])   # a loaded quintic run
        rows.append([name, unit, _value(name, v) + at, today, f"{_value(name, plo)} - {_value(name, phi)}",
                     f"{_value(name, lo)} - {_value(name, hi)}", f"{ident['sensitivity'][name]:.3g}",
                     f"{ident['unidentified'][name]:.2f}"])
    return rows


def _figure_names(r) -> list[str]:
    return [f"{a} {c} {what}" for a in AXES for c in _CASES[:len(r.paper[a])] for what in ("overshoot", "settling")]


def conflict_rows(r) -> list[list[str]]:
    """Per figure: the residuals the plants tried reach, how many reproduce it, and the lowest cost of the
    other eleven among those against the lowest without that condition."""
    rows = []
    for name, c in zip(_figure_names(r), r.conflicts):
        with_ = "-" if c["others_cost_with"] is None else f"{c['others_cost_with']:.1f}"
        rows.append([name, f"{c['reached'][0]:+.1f} to {c['reached'][1]:+.1f}", str(c["within"]), with_,
                     f"{c['others_cost_free']:.1f}"])
    return rows


def ours_rows(r) -> list[list[str]]:
    """Our surfaces (the product) on the calibrated plant: Table 2 per case and the loop's Ms."""
    rows = []
    for a in AXES:
        ms = r.ours["ms"][a]
        for i, c in enumerate(_CASES[:len(r.paper[a])]):
            o, st = r.ours["figures"][a][i]
            above = " (> bound)" if ms["calibrated_max"] > ms["bound"] else ""
            rows.append([a, c, f"{r.ours['rest_deg'][a][i]:.2f}", f"{o:.2f}", _settling(st),
                         f"{ms['calibrated_max']:.2f}{above}" if i == 0 else "",
                         f"{ms['design_max']:.2f}" if i == 0 else ""])
    return rows


def calibration_pages(out: Pdf, r) -> None:
    """Three pages: the fit per figure, per reading and per parameter; what conflicts, identifiability, and
    our surfaces on the calibrated plant; the profiles of the cost."""
    _fit_page(out, r)
    _conflict_page(out, r)
    _profile_page(out, r)


def _fit_page(out: Pdf, r) -> None:
    fig = plt.figure(figsize=A4)
    rows, off = fit_rows(r)
    best = r.hypotheses[r.best]
    verdict = ("REPRODUCED: every figure within the tolerance" if not off else
               f"NOT REPRODUCED: {len(rows) - len(off)} of {len(rows)} figures within the tolerance; the design's "
               "plant is kept")
    fig.text(0.05, 0.99, verdict, fontsize=10, weight="bold", va="top", color="black" if not off else "#b00000")
    t = table(fig.add_axes([0.05, 0.575, 0.9, 0.355]),
              ["axis", "case", "figure", "paper,\nmeasured", "calibrated\nplant", "calibrated\n- paper",
               "today's\nplant"], rows,
              f"Calibration: the paper's controller (its surfaces and estimator, exact sensors) on the simulated plant "
              f"fitted to its Table 2\nbest reading: {r.best}, cost {best['cost']:.1f} (residuals in units of "
              f"{r.tolerance[0]:g} deg and {r.tolerance[1]:g} s; red: off by more than that)", size=MIN_FONT_PT,
              row_scale=1.0)
    mark_rows(t, off, 7)
    top = table_bottom(fig, t) - 0.02
    hyp = [[name, f"{h['cost']:.1f}", str(h["evaluations"])] for name, h in r.hypotheses.items()]
    t = table(fig.add_axes([0.05, top - 0.12, 0.6, 0.11]), ["gains / start / ramp profile", "cost", "plants tried"],
              hyp + [["today's plant (per_radian/loaded/quintic)", f"{r.today['cost']:.1f}", "1"],
                     ["today's plant, the best fit's experiment",
                      f"{r.today['best_protocol']['cost']:.1f}", "1"]],
              "Each reading of the gains' unit, the runs' start and the ramp's profile, fitted", size=MIN_FONT_PT,
              row_scale=1.0, widths=[0.6, 0.2, 0.2])
    top = table_bottom(fig, t) - 0.02
    t = table(fig.add_axes([0.05, top - 0.32, 0.9, 0.31]),
              ["parameter", "unit", "calibrated", "today", "plausible set", "range searched", "sensitivity",
               "not pinned"],
              _parameter_rows(r), "The fitted parameters (the best reading; (bound): at the end of its range)",
              size=MIN_FONT_PT, row_scale=1.0)
    top = table_bottom(fig, t) - 0.015
    para(fig, 0.05, top, (
        "Sensitivity: the residuals' change, in tolerances, over the whole range of the parameter. Not pinned: the "
        "parameter's share in the Jacobian's directions beyond its rank (0: the figures pin it; 1: not at all). "
        "Plausible set: every plant tried whose cost is within 12 of the best (about one tolerance more per figure): "
        "where the search sampled, not a confidence region; a parameter whose set spans its range is not told by "
        "Table 2. Delays in whole 1 ms samples, on top of the design's 1.5 ms. Today's plant runs loaded on quintic "
        "ramps: rest and blend do not apply. Settling times jump where a peak crosses the band's "
        "edge: the fit searches (Latin hypercube, then rounds about the best four), then takes Gauss-Newton steps "
        "of finite differences. The ranges' reasons: reports/calibration.json and docs/calibration.md."),
        size=7.5, width=130)
    out.save(fig)


def _conflict_page(out: Pdf, r) -> None:
    fig = plt.figure(figsize=A4)
    t = table(fig.add_axes([0.05, 0.62, 0.9, 0.34]),
              ["figure", "residuals reached", "plants within\nthe tolerance", "others' cost,\nthose plants",
               "others' cost,\nany plant"], conflict_rows(r),
              "What conflicts: per figure, over every plant tried of the best reading (residuals in tolerances)",
              size=MIN_FONT_PT, row_scale=1.0)
    top = table_bottom(fig, t) - 0.015
    names = _figure_names(r)
    forced = "; ".join(
        f"{names[c['figure']]}: " + (f"held, the others then cost {c['others_cost']:.1f} with "
                                    + (", ".join(names[i] for i in c["off"]) or "none") + " off"
                                    if c["held"] else "not held by any plant tried")
        for c in r.constrained)
    para(fig, 0.05, top, (
        "A figure the plants tried reproduce only where the other eleven cost far more than they can is in conflict "
        "with them: no plant tried gives both. Each figure the best plant leaves off, held within its tolerance by a "
        f"search of its own (a penalty beyond it, rounds about the best so far; the best fit's others cost "
        f"{r.hypotheses[r.best]['cost']:.1f} at most): {forced}."), size=7.5, width=130)
    top -= 0.0108 * len(textwrap.wrap(forced, 130)) + 0.06
    ident = r.identifiability
    weak = sorted(ident["weakest_direction"].items(), key=lambda kv: -abs(kv[1]))[:3]
    para(fig, 0.05, top, (
        f"Identifiability: the Jacobian of the 12 residuals over the {ident['parameters']} parameters (per unit of "
        f"each range, central differences of 5 % of it) has rank {ident['rank']} (singular values above 1 % of the "
        f"largest), condition {ident['condition']:.3g}: at most 12 of {ident['parameters']} can be told by 12 "
        "figures, and the search's plausible set shows which are not. Its weakest direction is mostly "
        + ", ".join(f"{n} ({v:+.2f})" for n, v in weak) + "."), size=7.5, width=130)
    top -= 0.09
    t = table(fig.add_axes([0.05, top - 0.25, 0.9, 0.24]),
              ["axis", "case", "rested at (deg),\npaper's run", "overshoot (deg)", "settling (s)",
               "Ms, calibrated\nloop (grid max)", "Ms, design's\nloop (grid max)"], ours_rows(r),
              "Our surfaces (identifying estimator, exact sensors) on the calibrated plant, in the design's Table 2 "
              "protocol\n(luggage loaded, 5 s, the calibrated ramps); Ms of our scheduled gains at every grid point",
              size=MIN_FONT_PT, row_scale=1.0)
    top = table_bottom(fig, t) - 0.015
    loop = {a: r.ours["ms"][a]["loop"] for a in AXES}
    loops = "; ".join(f"{a}: lag {1e3 * c['torque_lag']:.0f} ms, delay {1e3 * c['delay']:.1f} ms, damping "
                      f"{c['damping']:.3f}" for a, c in loop.items())
    spread = "; ".join(
        f"{a}: {m['plausible']['min']:.2f}-{m['plausible']['max']:.2f} (median {m['plausible']['median']:.2f}), "
        f"{100 * m['plausible']['above_bound']:.0f} % above {m['bound']:g}, over {m['plausible']['plants']} plants"
        for a, m in r.ours["ms"].items() if "plausible" in m)
    para(fig, 0.05, top, f"The calibrated loops: {loops} N m s/rad (delay in total). Ms of our gains over the "
         f"plausible set: {spread}. Rested at: the angle each box of the paper's runs sat at when the platform "
         "started, the sag the integrator had not yet taken over (a few tenths of a degree: the fit cannot tell it "
         "from an IMU offset or a levelling error). The paper's envelope: overshoot <= 2 deg, settling <= 2.45 s; "
         "'none': the box never left the band (1 deg pitch, 0.75 deg roll).", size=7.5, width=130)
    out.save(fig)


def _profile_page(out: Pdf, r) -> None:
    fig, axes = plt.subplots(4, 4, figsize=A4)
    best = r.hypotheses[r.best]["cost"]
    for ax, name in zip(axes.flat, r.names):
        unit, f = _parameter(name)
        p = r.profiles[name]
        c = np.array([math.nan if v is None else v for v in p["cost"]], dtype=float)
        ax.plot(f * np.array(p["centres"]), c, "o-", ms=3)
        v = r.hypotheses[r.best]["vector"][r.names.index(name)]
        ax.axvline(f * v, color="C3", lw=0.8)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(unit)
        ax.axhline(best + 12.0, color="0.5", lw=0.6, ls="--")
        ax.set_ylim(0, 5 * best + 15)
    for ax in axes.flat[len(r.names):]:
        ax.axis("off")
    axes.flat[-1].text(0, 0.9, "Profiles of the cost: per\nparameter, the lowest cost\namong the plants tried with\n"
                       "its value in each bin, the\nothers free (red: the\ncalibrated value; dashed:\n"
                       "the plausible set's cost).\nWhere the search sampled,\nnot a likelihood. Flat:\n"
                       "Table 2 cannot tell it.",
                       va="top", fontsize=7)
    fig.suptitle("Calibration: profiles of the cost (sum of squared residuals in tolerances)", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    out.save(fig)
