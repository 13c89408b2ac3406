"""reports/<axis>.pdf: the sign-off page, the cover, then the surface and service pages in review order."""

from __future__ import annotations

import hashlib
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from ..artefacts import SURFACES  # noqa: E402
from ..config import CONFIG_DIR, GAIN_NAMES, AxisConfig  # noqa: E402
from .envelope import envelope_page
from .inputs import AxisInputs
from .pdf import A4, RC, Pdf, para, table, text_pages
from .service import (
    margins_page,
    robustness_page,
    table2_montecarlo_page,
    validation_map_page,
    validation_table_page,
    x1_page,
)
from .surfaces import coefficient_pages, fit_page, paper_page, selection_page, slices_page, surface_page


def axis_report(cfg: AxisConfig, path: Path, surfaces: Path = SURFACES, validation: pd.DataFrame | None = None,
                sensitivity: pd.DataFrame | None = None, montecarlo: dict | None = None,
                table2: dict | None = None, coupled: dict | None = None) -> int:
    """Write the review report of one axis; returns the page count. ``montecarlo``: this
    axis's part of :func:`design.studies.montecarlo.run`; ``table2``: :func:`design.studies.table2.table2`."""
    r = AxisInputs.load(cfg, Path(surfaces), validation, sensitivity, montecarlo, table2, coupled)
    with plt.rc_context(RC):
        out = Pdf(Path(path), f"Gain surfaces, {cfg.axis} axis")
        _signoff_page(out, r)
        _cover_page(out, r)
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
            if montecarlo.summary.get("uncertain/exact") is not None:
                envelope_page(out, r)
        margins_page(out, r)
        paper_page(out, r)
        if sensitivity is not None:
            x1_page(out, r)
        coefficient_pages(out, r)
        out.close()
    return out.pages


def _signoff_page(out: Pdf, r: AxisInputs) -> None:
    """The release criteria (:func:`design.studies.signoff.criteria`): limit, measured, pass/fail."""
    from ..studies.signoff import MS_TOLERANCE, criteria

    rows = criteria(r.cfg, r.doc, r.schedule, r.points, r.validation, r.table2, r.montecarlo, r.sensitivity,
                    r.coupled)
    failed = [c for c in rows if not c.ok]
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Sign-off: {r.cfg.axis} axis gains", fontsize=16, weight="bold", va="top")
    verdict = (f"All {len(rows)} criteria pass." if not failed else
               f"{len(failed)} of {len(rows)} criteria FAIL: " + "; ".join(c.name for c in failed) + ".")
    digest = hashlib.sha256(r.doc_path.read_bytes()).hexdigest()
    para(fig, 0.06, 0.925, f"Surfaces {r.doc_path} ({r.doc['schema']}) sha256 {digest[:16]}... (as in "
          f"surfaces/{r.cfg.axis}.h and on the coefficient pages), configuration sha256 "
          f"{r.doc.get('provenance', {}).get('config_sha256', '?')[:16]}... " + verdict, size=8, width=125)
    # the rows fit above the footnote whatever their number: 32 rows at the full height
    table(fig.add_axes([0.04, 0.19, 0.92, 0.665]), ["criterion", "limit", "measured", "result"],
           [[c.name, c.limit, c.value, "pass" if c.ok else "FAIL"] for c in rows], size=6.5 if len(rows) > 32 else 7,
           widths=[0.54, 0.14, 0.22, 0.1], row_scale=min(1.25, 1.25 * 32 / len(rows)))
    para(fig, 0.06, 0.17, "Sources: the points table (grid), the validation between grid points (a grid 2x denser "
          "in X2 and X3, every point counted), Table 2 and the Monte Carlo (reports/montecarlo.json) on the "
          "simulated plant; margins of the linearised loop with the scheduled gains at X2 = 0 of each luggage "
          f"level. Ms at the grid points: the design constrains |1 + L| on 120 frequencies, Ms is measured on "
          f"4000, so a peak between two constrained frequencies may exceed the bound by up to "
          f"{100 * (MS_TOLERANCE - 1):.1f} %: that is the constraint met. Ms <= 2 gives a gain margin >= 6 dB and a "
          "phase margin >= 29 deg. Luggage change: the mid-climb change of the Monte Carlo; with noisy sensors the "
          "95th percentile is held to the limit. Coupled: both axes on the 2-DOF gimbal (reports/coupled.json, "
          "the reproduction report's coupled gimbal pages). Terms: Ms = max |1 / (1 + L(jw))|, the sensitivity peak "
          "of the linearised loop L; envelope: Table 2's overshoot <= 2 deg and settling <= 2.45 s (the paper's "
          "measured worst); ISE: integral of theta^2 from the platform's start; oracle: gains optimised for the true "
          "plant; P95: 95th percentile over the Monte Carlo's boxes; X = [X1, X2, X3] the plant parameters (paper "
          "eq. 4). The lookup tables pass through the grid optima by construction: their grid errors are zero, "
          "the validation between grid points is their check. "
          + ("Signed: ____________________   date: ____________" if not failed else
             "NOT RELEASABLE until every criterion passes."), size=7.5, width=135)
    out.save(fig)


def _cover_lines(r: AxisInputs) -> list[str]:
    cfg, doc, points = r.cfg, r.doc, r.points
    prov = doc.get("provenance", {})
    solver = prov.get("solver", {})
    lines = [
        f"Surfaces: {r.doc_path}   schema {doc['schema']}   source {doc['source']}",
        f"Configuration: design/axes/{cfg.axis}.toml   sha256 {prov.get('config_sha256', '?')}",
        "Tools: " + ", ".join(f"{k} {v}" for k, v in prov.get("tools", {}).items()),
        "",
        f"Grid: {len(cfg.grid.x3)} luggage levels x {cfg.grid.x2_points} X2 values = {len(points)} points",
        f"Solved {solver.get('solved', '?')} / {solver.get('points', '?')}, failed {solver.get('failed', '?')}, "
        f"retried {solver.get('retried', '?')}, with a gain at a bound {solver.get('at_bound', '?')}, "
        f"IPOPT iterations {solver.get('iterations', '?')} (solve times: make bench)",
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


def _cover_page(out: Pdf, r: AxisInputs) -> None:
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.95, f"Gain-surface design review: {r.cfg.axis} axis", fontsize=16, weight="bold", va="top")
    fig.text(0.06, 0.90, "\n".join(textwrap.fill(line, 130) for line in _cover_lines(r)), fontsize=8, va="top")
    fit = r.doc["fit"]
    table(fig.add_axes([0.06, 0.55, 0.88, 0.2]), ["gain", "model", "R2 (-)", "RMSE (gain unit)",
                                                  "max error (gain unit)"],
           [[g, f"{r.doc['gains'][g]['model']} in {r.doc['gains'][g].get('coordinate', 'x3')}", fit[g]["r2"],
             fit[g]["rmse"], fit[g]["max_error"]] for g in r.scheduled],
           "Fit of the surfaces to the optimised points")
    if r.validation is not None:
        result = r.validation
        v = result.to_frame()
        service = r.cfg.objective.service_max_sensitivity
        violations = int((v.ms > service).sum())
        tighter = int((~v["meets_ms"]).sum())
        table(fig.add_axes([0.06, 0.30, 0.88, 0.2]),
               ["points", "density (x grid)", "re-solved", f"Ms > {service:g}", "past design Ms", "median %", "max %",
                "Ms max (-)", "PM min (deg)"],
               [[str(len(v)), f"{result.density}x", str(result.resolved), str(violations),
                 str(tighter), float(v.cost_increase_pct.median()), float(v.cost_increase_pct.max()),
                 float(v.ms.max()), float(v.phase_margin_deg.min())]],
               "Validation between grid points: cost increase of the scheduled gains against the point optimum")
        ms = r.cfg.objective.max_sensitivity
        bound = f"{ms:g}" if not isinstance(ms, tuple) else "(" + ", ".join(f"{m:g}" for m in ms) + " by level)"
        note = (f"Statistics over all {len(v)} points of the denser grid. Ms > {service:g}: points where the scheduled "
                f"gains break the service Ms bound (objective.service_max_sensitivity), Ms violations. Past design Ms: "
                f"points where they exceed the tighter bound the point optimum is designed to, {bound} (there they "
                f"can cost less than the constrained optimum, by robustness: a negative cost increase). "
                "re-solved: points where the scheduled gains beat the dense sweep's optimum, solved again from "
                "the scheduled gains; the lower optimum is kept.")
        fig.text(0.06, 0.27, textwrap.fill(note, 150), fontsize=7, va="top")
    fig.text(0.06, 0.12, "Every assumption is listed, with its reason, in the configuration on the next pages.",
             fontsize=8)
    out.save(fig)
