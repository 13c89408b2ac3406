"""reports/<axis>.pdf: the sign-off page, the cover, then the surface and service pages in review order."""

from __future__ import annotations

import hashlib
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..artefacts import SURFACES  # noqa: E402
from ..config import CONFIG_DIR, GAIN_NAMES, AxisConfig  # noqa: E402
from ..runtime.pair import PAIR_FILTER  # noqa: E402
from .bases import limit_bases
from .capacity import capacity_page
from .envelope import envelope_page
from .front import front_page
from .inputs import AxisInputs
from .pdf import A4, RC, Pdf, mark_rows, para, pid_text, table, text_pages
from .service import (
    margin_maps_page,
    margins_page,
    robustness_page,
    table2_montecarlo_page,
    validation_map_page,
    validation_table_page,
    x1_page,
)
from .stairs import stairs_page
from .surfaces import coefficient_pages, fit_page, paper_page, selection_page, slices_page, surface_page


def axis_report(cfg: AxisConfig, path: Path, surfaces: Path = SURFACES, validation: pd.DataFrame | None = None,
                sensitivity: pd.DataFrame | None = None, montecarlo: dict | None = None,
                table2: dict | None = None, coupled: dict | None = None, front: dict | None = None) -> int:
    """Write the review report of one axis; returns the page count. ``montecarlo``: this
    axis's part of :func:`design.studies.montecarlo.run`; ``table2``: :func:`design.studies.table2.table2`."""
    r = AxisInputs.load(cfg, Path(surfaces), validation, sensitivity, montecarlo, table2, coupled, front)
    with plt.rc_context(RC):
        out = Pdf(Path(path), f"Gain surfaces, {cfg.axis} axis")
        rows = _signoff_page(out, r)
        _cover_page(out, r)
        _glossary_page(out, r)
        _basis_page(out, r, rows)
        text_pages(out, f"Configuration design/axes/{cfg.axis}.toml",
                    (CONFIG_DIR / f"{cfg.axis}.toml").read_text().splitlines())
        for g in r.scheduled:
            surface_page(out, r, g)
        slices_page(out, r)
        fit_page(out, r)
        if "selection" in r.doc.get("provenance", {}):
            selection_page(out, r)
        if validation is not None:
            validation_map_page(out, r)
            validation_table_page(out, r)
        if table2 is not None or montecarlo is not None:
            table2_montecarlo_page(out, r)
        if montecarlo is not None:
            robustness_page(out, r)
            stairs_page(out, r)
            if r.montecarlo.draws is not None:
                capacity_page(out, r)
        if r.front is not None:
            front_page(out, r)
            if montecarlo.summary.get("uncertain/exact") is not None:
                envelope_page(out, r)
        margins_page(out, r)
        if validation is None:  # else on the validation table's page
            margin_maps_page(out, r)
        paper_page(out, r)
        if sensitivity is not None:
            x1_page(out, r)
        coefficient_pages(out, r)
        out.close()
    return out.pages


def config_file_digest(cfg: AxisConfig) -> str:
    """SHA-256 of the bytes of design/axes/<axis>.toml, the file the configuration pages print (what
    ``sha256sum`` gives)."""
    return hashlib.sha256((CONFIG_DIR / f"{cfg.axis}.toml").read_bytes()).hexdigest()


def _config_line(r: AxisInputs) -> str:
    """The configuration file's digest, and whether the surfaces were made from its content."""
    from ..config import load_axis

    path = CONFIG_DIR / f"{r.cfg.axis}.toml"
    made = r.doc.get("provenance", {}).get("config_sha256")
    try:
        same = load_axis(path).digest() == made
    except Exception:  # noqa: BLE001  (an unreadable file: the page says so rather than failing)
        same = False
    return (f"Configuration design/axes/{r.cfg.axis}.toml: file sha256 {config_file_digest(r.cfg)} (of the file's "
            f"bytes, as sha256sum gives); the surfaces were made from "
            + ("this file's content" if same else "a configuration other than this file's content")
            + f" (their provenance's parsed-configuration digest {made or '?'}).")


GLOSSARY_PAGE, BASIS_PAGE = 3, 4
"""Where the axis report puts its glossary and the limits' bases (:func:`axis_report`'s order)."""


def _signoff_page(out: Pdf, r: AxisInputs) -> list:
    """The release verdict in a box at the top, then every criterion (:func:`design.studies.signoff.criteria`):
    limit, measured, pass/FAIL or stated, the number of its limit's basis (:func:`_basis_page`), the failing rows
    marked. Returns the rows."""
    from ..studies.signoff import MS_TOLERANCE, bases, scored, verdict

    rows = r.criteria()
    releasable, failed = verdict(rows)
    n, stated = len(scored(rows)), len(rows) - len(scored(rows))
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, f"Sign-off: {r.cfg.axis} axis gains", fontsize=15, weight="bold", va="top")
    extra = f" ({stated} rows stated, not counted)" if stated else ""
    if releasable:
        head, body = "RELEASABLE", f"All {n} criteria pass{extra}."
    else:
        head, body = "NOT RELEASABLE", f"{len(failed)} of {n} criteria FAIL{extra}: " + "; ".join(failed) + "."
    color = "#d8f0d8" if releasable else "#f6c6c6"
    fig.text(0.06, 0.94, head, fontsize=14, weight="bold", va="top", color="darkgreen" if releasable else "darkred",
             bbox={"boxstyle": "square,pad=0.4", "facecolor": color, "edgecolor": "k", "linewidth": 1.0})
    lines = textwrap.wrap(body, 125, break_on_hyphens=False)
    fig.text(0.06, 0.905, "\n".join(lines), fontsize=7.5, va="top", weight="bold")
    y = 0.905 - 0.0122 * len(lines) - 0.006
    digest = hashlib.sha256(r.doc_path.read_bytes()).hexdigest()
    para(fig, 0.06, y, f"Surfaces {r.doc_path} ({r.doc['schema']}): file sha256 {digest[:16]}... (as in "
          f"surfaces/{r.cfg.axis}.h and on the coefficient pages). Configuration design/axes/{r.cfg.axis}.toml: file "
          f"sha256 {config_file_digest(r.cfg)[:16]}... (of the file's bytes; in full on the next page).", size=7.5,
          width=130)
    y -= 0.032
    bottom, number = 0.085, {key: k for k, key in enumerate(bases(rows), 1)}
    t = table(fig.add_axes([0.04, bottom, 0.92, y - bottom]), ["criterion", "limit", "measured", "result", "basis"],
              [[c.name, c.limit, c.value, c.result, f"[{number[c.basis]}]"] for c in rows],
              size=7, widths=[0.53, 0.155, 0.215, 0.055, 0.045],
              row_scale=min(1.25, 46 / len(rows)))
    mark_rows(t, [k for k, c in enumerate(rows) if not c.ok and not c.stated], 5)
    for k in (k for k, c in enumerate(rows) if c.stated):
        for j in range(5):
            t[k + 1, j].set_facecolor("#e8e8e8")
            t[k + 1, j].get_text().set_style("italic")
    para(fig, 0.06, 0.075, "Failing rows: red, bold; stated rows (grey, italic): what the product does where no "
          "requirement holds it, neither pass nor failure, not counted. Sources: the points table (grid), the "
          "validation between grid points (a grid 2x denser in X2 and X3, every point counted), Table 2 and the Monte "
          "Carlo (reports/montecarlo.json) on the simulated plant, the coupled gimbal (reports/coupled.json); margins "
          "of the linearised loop with the scheduled gains, the worst over the validation grid and where it sits "
          f"(the margin maps page). Ms at the grid points may exceed its bound by up to {100 * (MS_TOLERANCE - 1):.1f} "
          f"% (that is the constraint met). basis: why each limit is what it is (page {BASIS_PAGE}); every term: the "
          f"glossary (page {GLOSSARY_PAGE}). "
          + ("Signed: ____________________   date: ____________" if releasable else
             "NOT RELEASABLE until every criterion passes.") + " The figures are the simulated plant's, not yet "
          "anchored to the hardware (reproduction report): a pass releases the gains to a bench test on the robot, "
          "not to service.", size=7, width=150)
    out.save(fig)
    return rows


GLOSSARY = [
    ("X = [X1, X2, X3]", "the plant parameters the scheduler is given (paper eq. 4): theta'' = X1 sin(theta) + "
     "X2 cos(theta) + X3 (Tm - Dm alpha'). M: mass of the moving part with the luggage (kg), J: its inertia about "
     "the axis (kg m^2), CP, CH: vertical and horizontal position of its centre of gravity from the axis (m), "
     "g = 9.81 m/s^2 (design/model/plant.py, docs/method.md section 1)."),
    ("X1 (1/s^2)", "= -M g CP / J: gravity's stiffness (negative: the box hangs below its axis and gravity "
     "restores it). Not a scheduling variable: the estimator cannot see it at rest (sin theta ~ 0); the X1 page "
     "shows what that costs."),
    ("X2 (1/s^2)", "= -M g CH / J: the luggage's horizontal offset; -X2 / X3 = M g CH is the torque (N m) the "
     "motor holds to keep the box level. First scheduling coordinate."),
    ("X3 (1/(kg m^2))", "= 1 / J: the inverse inertia, set by the luggage; second scheduling coordinate. A luggage "
     "level is one X3 of the design grid (its mass in kg beside it)."),
    ("a(X3), u", "a: the domain's half-width in X2 at X3 (the largest holding torque there); u = X2 / a (-1 to 1)."),
    ("Kp, Ki, Kd", "the PID gains: N m/rad, N m/(rad s), N m s/rad."),
    ("L, S, Ms", "L(jw): the open loop (PID, pendulum, torque lag, delay); S = 1 / (1 + L); Ms = max |S(jw)|, the "
     "sensitivity peak (-): Ms <= 2 guarantees gain margin >= 6 dB and phase margin >= 29 deg."),
    ("design Ms bound / service Ms bound", "design: the Ms bound each grid point's optimum is constrained to "
     "(objective.max_sensitivity, per level where a list); service: the bound the scheduled gains must keep "
     "everywhere (objective.service_max_sensitivity)."),
    ("past design Ms", "validation points where the scheduled gains break a design Ms constraint of the point "
     "optima on its frequencies: the nominal loop's bound, or only the corner bound (objective.corner_max_sensitivity"
     ") at the uncertainty box's corners; within the service bound unless counted as Ms > service."),
    ("GM, PM, delay margin", "gain margin (dB), phase margin (deg) at the crossover |L| = 1, delay margin (ms): the "
     "extra dead time that brings L onto -1."),
    ("disk margin alpha", "balanced disk margin: gain and phase may vary together by the stated dB and deg."),
    ("ISE (rad^2 s)", "integral of theta^2 (the box's tilt squared) from the platform's start."),
    ("cost, cost +%", "the design's closed-loop objective J (tilt ISE of the design scenario plus effort and noise "
     "terms); +%: of the scheduled gains over the gains optimised at that point."),
    ("oracle", "gains optimised by the design NLP for the box's true X (the best a schedule could do)."),
    ("true X", "the same Monte Carlo run with the box's true X given to the scheduler instead of the estimate."),
    ("exact / noisy sensors", "exact: every sensor exact; noisy: IMU angle 0.05 deg and gyro 0.25 deg/s (1 sigma), "
     "no measured angular acceleration."),
    ("envelope", "the paper's measured worst in Table 2: overshoot <= 2 deg and settling <= 2.45 s."),
    ("P95", "95th percentile over the Monte Carlo's random boxes."),
    ("X3 error", "|X3 estimate / X3 - 1| at the stated time (end of loading, end of the first motion: the tilt, or "
                  "where the stairs only sway the axis the sway's end; end of the run)."),
    ("saturation", "the motor torque at its limit: samples at the limit (share of a run's samples) and boxes "
     "reaching it (share of the Monte Carlo's boxes)."),
    ("LUT", "lookup table: the gains at the grid's nodes, bilinear in (u, X3 or 1/X3) between them; exact at the "
     "nodes by construction."),
    ("polyIJ", "a polynomial of degree I in X2 and J in X3 (or 1/X3), MATLAB's poly fit naming (poly45: I = 4, "
     "J = 5)."),
    ("LOLO", "leave one (interior luggage) level out: fit without it, predict it; the model selection's "
     "cross-validation."),
    ("grid / LOLO max %, median %, RMS %", "relative error of a surface against the optima, at the grid or at the "
     "left-out level."),
    ("gate fails", "the gates a model fails: grid error limits, and 70-130 % of the neighbouring levels' optima "
     "between them."),
    ("|cost| betw. %, |cost| grid %", "mean |closed-loop cost change| of a model's gains against the optima: "
     "between levels (predicted with the level left out) and at the grid (fitted to all levels)."),
    ("Ms viol.", "points where a model's gains exceed the service Ms bound."),
    ("re-solved", "validation points where the scheduled gains beat the dense sweep's optimum, solved again from "
     "them (the lower optimum kept)."),
    ("NSS", "null-space refinement of the paper's estimator (eq. 9-15); least squares: eq. 8."),
    ("fixed PID", f"the paper's fixed gains Kp / Ki / Kd = {pid_text()}."),
    ("coupled 2-DOF gimbal", "both axes on one rigid-body model (reports/coupled.json): ISE coupled / one-axis "
     "compares the same box and case on it and on the one-axis plant. 'no real rigid body': a draw with a central "
     "moment of inertia below 0; 'no rigid parcel': one whose luggage (its inertia less the empty box's) is none; "
     "both counted in every figure here, their number stated (the reproduction report: real rigid bodies only "
     "too). Same base motion: the one-axis run on the joint's base as the gimbal moves it (tilt, centre's "
     "acceleration, turning; true X); at joint tilt: that tilt alone; at robot tilt: the robot's own. The pair "
     f"estimator's filter stages: {PAIR_FILTER:g} s."),
    ("alpha'", "the motor shaft's rate (rad/s), the encoder's: the box against the robot; Dm alpha' the damping."),
    ("channels, theta_a-f", "the design scenario's closed loops, J sums their tilt ISE (int theta_x^2): a, b the "
     "platform tilting up and down, the box holding its luggage; c the luggage's offset arriving with the "
     "integrator empty (the loading); d an unmodelled constant torque; e, f the platform test on the heaviest "
     "level's plant; the variant channels: on the worst gimbal of the uncertainty box (docs/method.md sec. 11, 14)."),
    ("filtered form", "the identifying estimator without a measured theta'': both sides of its equation through the "
     "same low-pass 1/(tau s + 1)^2 (estimator.filter), so nothing is differentiated unfiltered."),
    ("directional forgetting", "the estimator forgets old data only in the direction a new sample carries "
     "(estimator.memory): at rest it neither winds up nor forgets what the robot's motion taught it."),
    ("corner", "every range of the [uncertainty] box at one of its ends; the 16 loop corners: torque lag, extra delay,"
     " damping and torque constant, where Ms and the disk margin are held."),
    ("motion limit", "the shortest ramp onto a tilt that keeps the envelope over the whole uncertainty box, per X2, "
     "X3 (in the surface file); the robot's planner slows to it."),
    ("inside (the envelope)", "a run whose overshoot and settling are both within the envelope."),
    ("refused", "a box whose estimate is where even the slowest ramp considered leaves the envelope (no safe motion):"
     " the planner does not move it."),
    ("sag (while loaded)", "the largest |theta| while the luggage is loaded onto the level box, before the "
     "platform moves (Table 2's cases: the estimator at the empty box, the integrator empty at t = 0)."),
    ("MC, IMU, CG, DOF", "Monte Carlo; inertial measurement unit (the box's angle and gyro); centre of gravity; "
     "degrees of freedom. R2, RMSE: a fit's coefficient of determination, root mean square error. NLP, IPOPT: the "
     "nonlinear program of each point's gains and the interior-point solver that solves it."),
    ("stated, basis", f"stated: a sign-off row shown, not scored (neither pass nor failure, not counted); basis: why "
     f"a limit is what it is, a requirement, derived, or an assumption with its reason (page {BASIS_PAGE})."),
]
"""Every term and abbreviation the axis report uses, with its unit: the glossary page."""


def _glossary_page(out: Pdf, r: AxisInputs) -> None:
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Glossary: the terms of the {r.cfg.axis} report", fontsize=13, weight="bold", va="top")
    y = 0.935
    for term, meaning in GLOSSARY:
        terms = textwrap.wrap(term, 30, break_on_hyphens=False)
        lines = textwrap.wrap(meaning, 108, break_on_hyphens=False)
        fig.text(0.05, y, "\n".join(terms), fontsize=7, weight="bold", va="top")
        fig.text(0.27, y, "\n".join(lines), fontsize=7, va="top")
        y -= 0.0100 * max(len(lines), len(terms)) + 0.0035
    out.save(fig)


def _bound_text(r: AxisInputs) -> str:
    """How many grid points have a gain at a bound of the search, and at each floor set on purpose."""
    from ..studies.signoff import floors

    hits = [set(filter(None, str(s).split(";"))) for s in r.points.get("at_bound", pd.Series(dtype=str))]
    floor = floors(r.cfg)
    return ", ".join([f"of the search {sum(bool(h - set(floor)) for h in hits)}"]
                     + [f"{k.split('_')[0]} at its floor {v:g} {sum(k in h for h in hits)}" for k, v in floor.items()
                        if any(k in h for h in hits)])


def _cover_lines(r: AxisInputs) -> list[str]:
    cfg, doc, points = r.cfg, r.doc, r.points
    prov = doc.get("provenance", {})
    solver = prov.get("solver", {})
    lines = [
        f"Surfaces: {r.doc_path}   schema {doc['schema']}   source {doc['source']}",
        _config_line(r),
        "Tools: " + ", ".join(f"{k} {v}" for k, v in prov.get("tools", {}).items()),
        "",
        f"Grid: {len(cfg.grid.x3)} luggage levels x {cfg.grid.x2_points} X2 values = {len(points)} points",
        f"Solved {solver.get('solved', '?')} / {solver.get('points', '?')}, failed {solver.get('failed', '?')}, "
        f"retried {solver.get('retried', '?')}, with a gain at a bound {solver.get('at_bound', '?')} "
        f"({_bound_text(r)}), "
        f"IPOPT iterations {solver.get('iterations', '?')} (solve times: reports/bench.json)",
        f"Ms {points['ms'].min():.2f} - {points['ms'].max():.2f}   phase margin {points['phase_margin_deg'].min():.1f}"
        f" - {points['phase_margin_deg'].max():.1f} deg   design-scenario overshoot <= "
        f"{points['overshoot_deg'].max():.2f} deg",
        "",
        "Gains: " + ", ".join(f"{g} {doc['gains'][g].get('model', 'fixed ' + str(doc['gains'][g].get('fixed')))}"
                              for g in GAIN_NAMES) + "   (units: N m/rad, N m/(rad s), N m s/rad)",
    ]
    failed = doc.get("failed_points") or []
    if failed:
        lines.append("FAILED POINTS, fitted without (--allow-failures): " +
                     "; ".join(f"level {int(p[0])} X2 = {p[1]:.4g} X3 = {p[2]:.4g}" for p in failed))
    return lines


def _levels_table(fig, r: AxisInputs) -> None:
    """The luggage levels of the design grid: what X1, X3 and the X2 range mean in mass, inertia and torque."""
    pts = r.points
    rows = []
    for k, level in enumerate(r.cfg.grid.x3):
        at = pts[np.isclose(pts["x3"], level)]
        a = float(at["x2"].abs().max()) if len(at) else float("nan")
        rows.append([f"{r.cfg.physical.luggage_mass[k]:g}", float(at["x1"].iloc[0]) if len(at) else float("nan"),
                     level, 1 / level, a, a / level, str(len(at)), float(at["ms"].max()) if len(at) else float("nan")])
    table(fig.add_axes([0.06, 0.05, 0.88, 0.14]),
          ["luggage\n(kg)", "X1\n(1/s^2)", "X3\n(1/(kg m^2))", "J = 1/X3\n(kg m^2)", "X2 range +-a\n(1/s^2)",
           "holding torque\n+-a/X3 (N m)", "grid points\n(-)", "Ms max at\nthe points (-)"], rows,
          f"The luggage levels of the design grid (X1, X2, X3: the glossary, page {GLOSSARY_PAGE})", size=7)


def _design_breaks(cfg: AxisConfig, v: pd.DataFrame) -> tuple[int, int]:
    """(points breaking the nominal loop's design Ms bound, points breaking only the corner bound) of the
    validation table ``v``: its ``meets_ms`` is both constraints on the design's frequencies, to IPOPT's
    feasibility; the nominal one is measured here on the same frequencies."""
    from ..model.loop import sensitivity_peak
    from ..tuning.problem import FEASIBILITY

    w, c = cfg.objective.frequencies(), cfg.loop_constants
    nominal = np.array([1 / sensitivity_peak(q.kp, q.ki, q.kd, q.x1, q.x3, c, w=w) ** 2
                        - 1 / cfg.max_sensitivity_at(q.x3) ** 2 < -FEASIBILITY for q in v.itertuples()], dtype=bool)
    return int(nominal.sum()), int((~v["meets_ms"].to_numpy(dtype=bool) & ~nominal).sum())


def _cover_page(out: Pdf, r: AxisInputs) -> None:
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.95, f"Gain-surface design review: {r.cfg.axis} axis", fontsize=16, weight="bold", va="top")
    text = [part for line in _cover_lines(r) for part in (textwrap.wrap(line, 118, break_on_hyphens=False) or [""])]
    fig.text(0.06, 0.90, "\n".join(text), fontsize=8, va="top")
    top = 0.90 - 0.0135 * len(text) - 0.045  # the fit table's title below the last line
    fit = r.doc["fit"]
    table(fig.add_axes([0.06, top - 0.15, 0.88, 0.15]), ["gain", "model", "R2 (-)", "RMSE (gain unit)",
                                                  "max error (gain unit)"],
           [[g, f"{r.doc['gains'][g]['model']} in {r.doc['gains'][g].get('coordinate', 'x3')}",
             (f"{fit[g]['r2']:.4g} (by construction)" if r.doc["gains"][g]["model"] == "lut" else fit[g]["r2"]),
             fit[g]["rmse"], fit[g]["max_error"]] for g in r.scheduled],
           "Fit of the surfaces to the optimised points"
           + ("\n(a lookup table passes through them: its check is between the nodes, on the surface-check page)"
              if any(r.doc["gains"][g]["model"] == "lut" for g in r.scheduled) else ""))
    if r.validation is not None:
        result = r.validation
        v = result.to_frame()
        service = r.cfg.objective.service_max_sensitivity
        violations = int((v.ms > service).sum())
        nominal, corners = _design_breaks(r.cfg, v)
        corner = r.cfg.objective.corner_max_sensitivity
        table(fig.add_axes([0.06, 0.30, 0.88, 0.2]),
               ["points", "density\n(x grid)", "re-solved", f"Ms > {service:g}", "past design Ms\nnominal / corner",
                "median %", "max %", "Ms max (-)", "corner Ms\nmax (-)", "PM min\n(deg)"],
               [[str(len(v)), f"{result.density}x", str(result.resolved), str(violations), f"{nominal} / {corners}",
                 float(v.cost_increase_pct.median()), float(v.cost_increase_pct.max()), float(v.ms.max()),
                 float(v.ms_corners.max()) if "ms_corners" in v else "-", float(v.phase_margin_deg.min())]],
               "Validation between grid points: cost increase of the scheduled gains against the point optimum",
               widths=[0.08, 0.09, 0.09, 0.07, 0.15, 0.1, 0.09, 0.1, 0.11, 0.09])
        ms = r.cfg.objective.max_sensitivity
        levels = list(ms) if isinstance(ms, (tuple, list)) else [ms]
        bound = f"{ms:g}" if len(levels) == 1 else "(" + ", ".join(f"{m:g}" for m in levels) + " by level)"
        design = (f"Past design Ms: points where the scheduled gains break a constraint of the point optima on their "
                  f"{r.cfg.objective.frequency_points} frequencies: nominal, the nominal loop's Ms bound {bound}"
                  + (f" (here the service bound, so the same points as Ms > {service:g})" if all(
                      m >= service for m in levels) else f", tighter than the service bound {service:g}")
                  + f"; corners, only the corner bound {corner:g} at the 16 loop corners of the uncertainty box "
                  f"(corner Ms max, on 4000 frequencies, against the service bound {service:g}: the sign-off's corner "
                  "row). "
                  "There they can cost less than the constrained optimum, by robustness: a negative cost increase. ")
        note = (f"Statistics over all {len(v)} points of the denser grid. Ms > {service:g}: points where the scheduled "
                f"gains break the service Ms bound (objective.service_max_sensitivity), Ms violations. " + design +
                "re-solved: points where the scheduled gains beat the dense sweep's optimum, solved again from "
                "the scheduled gains; the lower optimum is kept. PM: phase margin.")
        fig.text(0.06, 0.42, textwrap.fill(note, 150), fontsize=7, va="top")
    _levels_table(fig, r)
    fig.text(0.06, 0.03, "Every assumption is listed, with its reason, in the configuration (from page "
             f"{BASIS_PAGE + 1}), after the glossary and the sign-off limits' bases.", fontsize=8)
    out.save(fig)
def _basis_page(out: Pdf, r: AxisInputs, rows) -> None:
    """The basis of every limit on the sign-off page, numbered as its 'basis' column."""
    from ..studies.signoff import bases

    text = limit_bases(r)
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Sign-off: the basis of each limit, {r.cfg.axis} axis", fontsize=13, weight="bold",
             va="top")
    para(fig, 0.06, 0.94, "Numbered as the sign-off page's 'basis' column. requirement: what the product must do; "
         "derived: computed from a requirement or from the configuration; assumption: ours, with its reason.",
         size=7.5, width=130)
    y = 0.91
    for k, key in enumerate(bases(rows), 1):
        lines = textwrap.wrap(text[key], 122, break_on_hyphens=False)
        fig.text(0.05, y, f"[{k}]", fontsize=7.5, weight="bold", va="top")
        fig.text(0.09, y, "\n".join(lines), fontsize=7.5, va="top")
        y -= 0.0122 * len(lines) + 0.006
    out.save(fig)
