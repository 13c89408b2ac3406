"""Review reports: reports/<axis>.pdf and reports/reproduction.pdf (matplotlib, PdfPages).

The only module that imports matplotlib. Tables are text (pdftotext finds the numbers),
every axis carries its unit, pages are A4, and the PDFs carry no dates, so rebuilding with
nothing changed gives byte-identical files. Files are written atomically.
"""

from __future__ import annotations

import hashlib
import io
import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from ..atomic import atomic_write_bytes
from ..config import CONFIG_DIR, GAIN_NAMES, AxisConfig
from ..fit.paper import PAPER_FIXED_PID, TABLE2_ENVELOPE
from ..runtime.schedule import GainSchedule

__all__ = ["AxisInputs", "axis_report", "reproduction_report", "A4"]

A4 = (8.27, 11.69)
GAIN_LABEL = {"kp": "Kp (N m/rad)", "ki": "Ki (N m/(rad s))", "kd": "Kd (N m s/rad)"}
_RC = {"pdf.fonttype": 42, "font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8, "legend.fontsize": 7,
       "xtick.labelsize": 7, "ytick.labelsize": 7, "figure.dpi": 100}
_METADATA = {"Creator": None, "Producer": None, "CreationDate": None}


class _Pdf:
    """PdfPages into memory, written atomically on close; page count kept."""

    def __init__(self, path: Path, title: str):
        self.path, self.buffer, self.pages = Path(path), io.BytesIO(), 0
        self.pdf = PdfPages(self.buffer, metadata={**_METADATA, "Title": title})

    def save(self, fig):
        self.pdf.savefig(fig)
        plt.close(fig)
        self.pages += 1

    def close(self):
        self.pdf.close()
        atomic_write_bytes(self.path, self.buffer.getvalue())


def _text_pages(doc: _Pdf, title: str, lines: list[str], size: float = 7.0, width: int = 118):
    """Monospace text over as many pages as it needs: long lines wrapped (continuations
    indented), as many lines per page as fit between the title and the bottom margin."""
    wrapped = []
    for line in lines:
        indent = " " * min(len(line) - len(line.lstrip()) + 4, 40)
        wrapped += textwrap.wrap(line, width, subsequent_indent=indent, drop_whitespace=False) or [""]
    fit = lambda sz: int((0.935 - 0.04) * A4[1] * 72 / (sz * 1.2 * 1.03))  # noqa: E731  (line spacing 1.2)
    # a few lines over a page: a slightly smaller font rather than a page of three lines
    sizes = [round(float(sz), 1) for sz in np.arange(size, 6.19, -0.2)]
    fewest = len(_paginate(wrapped, fit(sizes[-1])))
    size = next(sz for sz in sizes if len(_paginate(wrapped, fit(sz))) == fewest)
    for k, (start, end) in enumerate(_paginate(wrapped, fit(size))):
        fig = plt.figure(figsize=A4)
        fig.text(0.06, 0.965, title + (" (continued)" if k else ""), fontsize=12, weight="bold", va="top")
        fig.text(0.06, 0.935, "\n".join(wrapped[start:end]), fontsize=size, family="monospace", va="top")
        doc.save(fig)


def _paginate(lines: list[str], per_page: int) -> list[tuple[int, int]]:
    """(start, end) of each page: at most ``per_page`` lines, and an indented line (a key's comment
    block, a wrapped line) kept with the line above it: the break goes before the block, unless
    the block is longer than half a page."""
    pages, start = [], 0
    while start < len(lines) or not pages:
        end = min(start + per_page, len(lines))
        back = end
        while back < len(lines) and lines[back][:1] == " " and back > start + per_page // 2:
            back -= 1
        if back < end and lines[back][:1] != " ":
            end = back
        pages.append((start, end))
        start = end if end > start else start + 1
    return pages


def _para(fig, x: float, y: float, text: str, size: float = 8.0, width: int = 120):
    """A paragraph wrapped to the page width (matplotlib's wrap=True does not wrap in PDFs)."""
    fig.text(x, y, textwrap.fill(text, width), fontsize=size, va="top")


def _table(ax, header: list[str], rows: list[list], title: str | None = None, size: float = 7.0, widths=None,
           row_scale: float = 1.25, title_size: float | None = None):
    """A table of text cells (numbers as 4 significant digits) in ``ax``, header rows with a line
    break twice as tall; ``row_scale`` stretches the rows, ``title_size`` None: the axes' title size."""
    ax.axis("off")
    cells = [[v if isinstance(v, str) else f"{v:.4g}" for v in r] for r in rows]
    t = ax.table(cellText=cells, colLabels=header, loc="upper center", cellLoc="center", colWidths=widths)
    t.auto_set_font_size(False)
    t.set_fontsize(size)
    t.scale(1, row_scale)
    if any("\n" in h for h in header):
        for k in range(len(header)):
            t[0, k].set_height(2 * t[0, k].get_height())
    if title:
        ax.set_title(title, loc="left", **({} if title_size is None else {"fontsize": title_size}))


# --------------------------------------------------------------------------------------
# Axis report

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

    @classmethod
    def load(cls, cfg: AxisConfig, surfaces: Path, validation=None, sensitivity=None, montecarlo=None,
             table2=None, coupled=None) -> "AxisInputs":
        doc_path = surfaces / f"{cfg.axis}.json"
        schedule = GainSchedule.load(doc_path)
        return cls(cfg, doc_path, schedule.document, schedule, GainSchedule.load(surfaces / "paper" / f"{cfg.axis}.json"),
                   pd.read_csv(surfaces / f"{cfg.axis}_points.csv", keep_default_na=False), validation, sensitivity,
                   montecarlo, table2, coupled)

    @property
    def scheduled(self) -> list[str]:
        """The gains that are surfaces (not fixed)."""
        return [g for g in GAIN_NAMES if "model" in self.doc["gains"][g]]


def axis_report(cfg: AxisConfig, path: Path, surfaces: Path = Path("surfaces"), validation: pd.DataFrame | None = None,
                sensitivity: pd.DataFrame | None = None, montecarlo: dict | None = None,
                table2: dict | None = None, coupled: dict | None = None) -> int:
    """Write the review report of one axis; returns the page count. ``montecarlo``: this
    axis's part of :func:`design.studies.montecarlo.run`; ``table2``: :func:`design.studies.table2.table2`."""
    r = AxisInputs.load(cfg, Path(surfaces), validation, sensitivity, montecarlo, table2, coupled)
    with plt.rc_context(_RC):
        out = _Pdf(Path(path), f"Gain surfaces, {cfg.axis} axis")
        _signoff_page(out, r)
        _cover_page(out, r)
        _text_pages(out, f"Configuration design/axes/{cfg.axis}.toml",
                    (CONFIG_DIR / f"{cfg.axis}.toml").read_text().splitlines())
        for g in r.scheduled:
            _surface_page(out, r, g)
        _slices_page(out, r)
        _fit_page(out, r)
        if "selection" in r.doc.get("provenance", {}):
            _selection_page(out, r)
        if validation is not None:
            _validation_map_page(out, r)
            _validation_table_page(out, r)
        if table2 is not None or montecarlo is not None:
            _table2_montecarlo_page(out, r)
        if montecarlo is not None:
            _robustness_page(out, r)
        _margins_page(out, r)
        _paper_page(out, r)
        if sensitivity is not None:
            _x1_page(out, r)
        _coefficient_pages(out, r)
        out.close()
    return out.pages


def _signoff_page(out: _Pdf, r: AxisInputs) -> None:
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
    _para(fig, 0.06, 0.925, f"Surfaces {r.doc_path} ({r.doc['schema']}) sha256 {digest[:16]}... (as in "
          f"surfaces/{r.cfg.axis}.h and on the coefficient pages), configuration sha256 "
          f"{r.doc.get('provenance', {}).get('config_sha256', '?')[:16]}... " + verdict, size=8, width=125)
    _table(fig.add_axes([0.04, 0.19, 0.92, 0.665]), ["criterion", "limit", "measured", "result"],
           [[c.name, c.limit, c.value, "pass" if c.ok else "FAIL"] for c in rows], size=7,
           widths=[0.6, 0.14, 0.14, 0.12])
    _para(fig, 0.06, 0.17, "Sources: the points table (grid), the validation between grid points (a grid 2x denser "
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
        f" - {points['phase_margin_deg'].max():.1f} deg   design-scenario overshoot <= {points['overshoot_deg'].max():.2f} deg",
        "",
        "Gains: " + ", ".join(f"{g} {doc['gains'][g].get('model', 'fixed ' + str(doc['gains'][g].get('fixed')))}"
                              for g in GAIN_NAMES) + "   (units: N m/rad, N m/(rad s), N m s/rad)",
    ]
    failed = doc.get("failed_points") or []
    if failed:
        lines.append("FAILED POINTS, fitted without (--allow-failures): " +
                     "; ".join(f"level {int(p[0])} X2 = {p[1]:.4g} X3 = {p[2]:.4g}" for p in failed))
    return lines


def _cover_page(out: _Pdf, r: AxisInputs) -> None:
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.95, f"Gain-surface design review: {r.cfg.axis} axis", fontsize=16, weight="bold", va="top")
    fig.text(0.06, 0.90, "\n".join(textwrap.fill(line, 130) for line in _cover_lines(r)), fontsize=8, va="top")
    fit = r.doc["fit"]
    _table(fig.add_axes([0.06, 0.55, 0.88, 0.2]), ["gain", "model", "R2 (-)", "RMSE (gain unit)", "max error (gain unit)"],
           [[g, f"{r.doc['gains'][g]['model']} in {r.doc['gains'][g].get('coordinate', 'x3')}", fit[g]["r2"], fit[g]["rmse"], fit[g]["max_error"]] for g in r.scheduled],
           "Fit of the surfaces to the optimised points")
    if r.validation is not None:
        v = r.validation
        service = r.cfg.objective.service_max_sensitivity
        violations = int((v.ms > service).sum())
        tighter = int((~v["meets_ms"]).sum())
        _table(fig.add_axes([0.06, 0.30, 0.88, 0.2]),
               ["points", "density (x grid)", "re-solved", f"Ms > {service:g}", "past design Ms", "median %", "max %",
                "Ms max (-)", "PM min (deg)"],
               [[str(len(v)), f"{v.attrs.get('density', '?')}x", str(v.attrs.get("resolved", 0)), str(violations),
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


def _pad(ax, x, y, share: float = 0.04) -> None:
    """Limits a little beyond the data, so that the outer rows of points stay off the spines."""
    for lim, v in ((ax.set_xlim, np.asarray(x)), (ax.set_ylim, np.asarray(y))):
        span = v.max() - v.min()
        lim(v.min() - share * span, v.max() + share * span)


def _xy_labels(ax) -> None:
    ax.set_xlabel("X2 (1/s^2)")
    ax.set_ylabel("X3 (1/(kg m^2))")


def _domain_grid(r: AxisInputs, n3: int = 60, n2: int = 81) -> tuple[np.ndarray, np.ndarray]:
    """(X2, X3) as 2-D arrays over the domain: n3 rows in X3, n2 columns across each row."""
    domain = r.schedule.domain
    x3 = np.linspace(domain.x3[0], domain.x3[-1], n3)
    a = np.array([domain.halfwidth(c) for c in x3])
    return np.linspace(-1, 1, n2)[None, :] * a[:, None], np.repeat(x3[:, None], n2, axis=1)


def _surface_page(out: _Pdf, r: AxisInputs, g: str) -> None:
    X2, X3 = _domain_grid(r)
    Z = r.schedule.gains_array(X2.ravel(), X3.ravel())[GAIN_NAMES.index(g)].reshape(X2.shape)
    points, model = r.points, r.doc["gains"][g]["model"]
    fig = plt.figure(figsize=A4)
    ax = fig.add_subplot(2, 1, 1, projection="3d")
    ax.plot_surface(X2, X3, Z, cmap="viridis", alpha=0.75, linewidth=0)
    ax.scatter(points["x2"], points["x3"], points[g], s=3, c="k", depthshade=False, label="optimised points")
    _xy_labels(ax)
    ax.set_zlabel(GAIN_LABEL[g])
    ax.set_title(f"{r.cfg.axis}: {g} surface ({model}) and optimised points")
    ax.legend(loc="upper left")
    ax = fig.add_subplot(2, 1, 2)
    cs = ax.contourf(X2, X3, Z, levels=15, cmap="viridis")
    ax.contour(X2, X3, Z, levels=15, colors="k", linewidths=0.3)
    ax.plot(points["x2"], points["x3"], "k.", ms=1.5)
    fig.colorbar(cs, ax=ax, label=GAIN_LABEL[g])
    _xy_labels(ax)
    _pad(ax, points["x2"], points["x3"])
    ax.set_title(f"{g} over the X2-X3 domain (black dots: the design grid)")
    fig.tight_layout()
    out.save(fig)


def _fit_page(out: _Pdf, r: AxisInputs) -> None:
    fig, axes = plt.subplots(len(r.scheduled), 1, figsize=A4, squeeze=False)
    fitted = r.schedule.gains_array(r.points["x2"], r.points["x3"])
    for ax, g in zip(axes[:, 0], r.scheduled):
        res = r.points[g].to_numpy() - fitted[GAIN_NAMES.index(g)]
        lim = np.max(np.abs(res))
        lim = lim if lim > 0 else 1.0  # all zero: a symmetric scale, not a degenerate one
        sc = ax.scatter(r.points["x2"], r.points["x3"], c=res, cmap="coolwarm", vmin=-lim, vmax=lim, s=12)
        bar = fig.colorbar(sc, ax=ax, label=f"residual {GAIN_LABEL[g]}")
        bar.formatter.set_powerlimits((-3, 3))
        bar.ax.yaxis.get_offset_text().set(x=3.5, fontsize=6.5)  # the 1e-16 beside the bar, not on the title
        f = r.doc["fit"][g]
        unit = GAIN_LABEL[g].split(" ", 1)[1]  # "(N m/rad)"
        exact = "\nlookup table: exact to the points table's 10 digits, the colours show rounding" \
            if r.doc["gains"][g].get("model") == "lut" else ""
        ax.set_title(f"{GAIN_LABEL[g].split(' ')[0]} optimised - surface {unit}: R2 {f['r2']:.4f}, RMSE {f['rmse']:.3g}, "
                     f"max {f['max_error']:.3g}{exact}", fontsize=7.5)
        _xy_labels(ax)
    fig.tight_layout()
    out.save(fig)


def _selection_page(out: _Pdf, r: AxisInputs) -> None:
    """Per gain: the chosen model, the paper's, and the closed-loop shortlist, with their scores."""
    from ..fit.selection import BAND, FLOOR, GRID_LIMITS, score_rows

    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.96, "Model selection: relative error at the grid points, leave-one-level-out, closed loop",
             fontsize=11, weight="bold", va="top")
    pct = lambda v: "-" if v is None else f"{100 * v:.2f}"  # noqa: E731
    num = lambda v: "-" if v is None else f"{v:.3g}"  # noqa: E731
    selection = r.doc["provenance"]["selection"]
    height = 0.84 / max(len(selection), 1)
    for k, (gain, entry) in enumerate(selection.items()):
        rows = score_rows(entry)
        chosen = (entry["model"], entry["coordinate"])
        keep = [x for x in rows if (x["model"], x["coordinate"]) == chosen or x["paper"] or x["ms_violations"] is not None]
        keep.sort(key=lambda x: ((x["model"], x["coordinate"]) != chosen, not x["paper"], x["lolo_rms"] or 1e9))
        table = [[("* " if (x["model"], x["coordinate"]) == chosen else "") + x["model"]
                  + (" (paper)" if x["paper"] else ""), x["coordinate"], pct(x["grid_max"]), pct(x["grid_median"]),
                  pct(x["lolo_max"]), pct(x["lolo_rms"]), str(x["gates"]), num(x["cost_mean_abs_pct"]),
                  num(x["grid_cost_mean_abs_pct"]), "-" if x["ms_violations"] is None else str(x["ms_violations"])]
                 for x in keep[:9]]
        _table(fig.add_axes([0.04, 0.9 - (k + 1) * height + 0.02, 0.92, height - 0.05]),
               ["model", "coordinate", "grid max %", "grid median %", "LOLO max %", "LOLO RMS %", "gate fails",
                "|cost| betw. %", "|cost| grid %", "Ms viol."], table,
               f"{GAIN_LABEL[gain]}: chosen {entry['model']} in {entry['coordinate']}", size=6.5)
    note = (f"Relative error |surface - optimum| / max(|optimum|, {FLOOR:g} x the gain's largest optimum). LOLO: "
            "leave one interior luggage level out, fit the others, predict it. Gates: grid error <= "
            + ", ".join(f"{g} {100 * v:.0f} %" for g, v in GRID_LIMITS.items())
            + f"; on a 4x denser sampling within {BAND[0]:.0%}-{BAND[1]:.0%} of the neighbouring levels' optima. "
            "Closed loop (shortlist): mean |cost change| of the gain predicted without each interior level (between) "
            "and fitted to all levels (at grid), the other gains at their optima; Ms viol.: points above the "
            "service Ms bound. Chosen: fewest Ms violations, then the smallest mean of the two costs. The 'between' "
            "costs are at twice the level spacing (a level left out), so pessimistic: the schedule's own cost between "
            "its levels is the validation's (cover page). "
            "'-': not computed (a model the remaining levels cannot determine, or not on the shortlist).")
    fig.text(0.04, 0.1, textwrap.fill(note, 160), fontsize=6.5, va="top")
    out.save(fig)


def _slices_page(out: _Pdf, r: AxisInputs) -> None:
    """Each gain along X3 at X2 = 0 and +-half the half-width, with the grid optima there: the
    view that shows whether a surface dips between levels."""
    domain = r.schedule.domain
    x3 = np.linspace(domain.x3[0], domain.x3[-1], 400)
    a = np.array([domain.halfwidth(c) for c in x3])
    n = r.cfg.grid.x2_points
    fig, axes = plt.subplots(len(r.scheduled), 1, figsize=A4, squeeze=False)
    for ax, g in zip(axes[:, 0], r.scheduled):
        k = GAIN_NAMES.index(g)
        for u, color, style in ((-0.5, "C0", "--"), (0.0, "C1", "-"), (0.5, "C2", ":")):
            ax.plot(x3, r.schedule.gains_array(u * a, x3)[k], style, color=color, label=f"schedule, X2 = {u:+g} a(X3)")
            at = [r.points[np.isclose(r.points["x3"], lvl)].sort_values("x2").iloc[int(round((u + 1) / 2 * (n - 1)))]
                  for lvl in domain.x3]
            ax.plot([q.x3 for q in at], [q[g] for q in at], "o", color=color, mfc="none", ms=6,
                    label=f"optima, X2 = {u:+g} a")
        if "model" in r.paper.document["gains"][g]:
            ax.plot(x3, r.paper.gains_array(0 * x3, x3)[k], "k--", lw=0.8, label="paper's surface, X2 = 0")
        coord = r.doc["gains"][g].get("coordinate", "x3")
        ax.set_title(f"{GAIN_LABEL[g]} along X3 ({r.doc['gains'][g]['model']} in "
                     f"{'1/X3' if coord == 'inverse_x3' else 'X3'}); a(X3): the domain's half-width; "
                     "+-0.5 a coincide (the gains are even in X2)", fontsize=7.5)
        ax.set_xlabel("X3 (1/(kg m^2))")
        ax.set_ylabel(GAIN_LABEL[g])
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=6.5)
    fig.tight_layout()
    out.save(fig)


def _table2_montecarlo_page(out: _Pdf, r: AxisInputs) -> None:
    """Table 2 of this axis beside the paper's, and the Monte Carlo's summary, on one page."""
    fig = plt.figure(figsize=A4)
    if r.table2 is not None:
        _axis_table2(fig, r)
    if r.montecarlo is not None:
        _montecarlo_table(fig, r, top=0.565 if r.table2 is not None else 0.92)
    out.save(fig)


def _axis_table2(fig, r: AxisInputs) -> None:
    """Table 2 of this axis: ours (exact and noisy sensors, the oracle) beside the paper's measured values."""
    from ..studies.table2 import settling_text

    t2, axis = r.table2, r.cfg.axis
    rows = []
    for case in r.cfg.cases:
        got = {(q["controller"], q["sensors"]): q for q in t2["rows"] if q["axis"] == axis and q["case"] == case.name}
        for label, key in (("adaptive", ("adaptive", "exact")), ("adaptive, noisy sensors", ("adaptive", "noisy")),
                           ("oracle (gains for the true X)", ("oracle", "exact")), ("fixed PID", ("fixed", "exact"))):
            q = got[key]
            rows.append([case.name, label, f"{q['overshoot_deg']:.2f}", settling_text(q), f"{q['ise']:.3e}"])
        paper = t2["paper"][axis][case.name]
        rows.append([case.name, "paper, measured (Sim & Jin Table 2)", f"{paper['overshoot_deg']:.2f}",
                     f"{paper['settling_s']:.2f}", "-"])
    env = t2["envelope"]
    _table(fig.add_axes([0.05, 0.6, 0.9, 0.35]), ["case", "controller", "overshoot (deg)", "settling (s)",
                                                  "ISE (rad^2 s)"], rows,
           f"Table 2, {axis}: the platform test (paper envelope: overshoot <= {env['overshoot_deg']:g} deg, settling "
           f"<= {env['settling_s']:g} s)", size=7, widths=[0.12, 0.4, 0.16, 0.16, 0.16])
    _para(fig, 0.05, 0.64, "Settling: from the start of each platform motion to the last exit from the band (5 % of "
          "the platform tilt), the longer of tilt and return; 'none': the box never left the band; 'not settled': "
          f"it had not come back when the run ended. Fixed PID: the paper's {_pid_text()}. Simulation on this "
          "toolchain's plant; the paper's values are its measurements on the hardware.", size=7.5, width=130)


def _robustness_page(out: _Pdf, r: AxisInputs) -> None:
    """Robustness in service: the Monte Carlo's distributions, and Ms when the estimate is wrong."""
    from ..studies.signoff import robust_ms

    mc, env = r.montecarlo, TABLE2_ENVELOPE
    fig, axes = plt.subplots(3, 2, figsize=A4)
    worst = max(100 * np.max(np.abs(mc["per_run"][f"table2/{sensors}/adaptive"][f"x3_error_{n}"]))
                for sensors in ("exact", "noisy") for n in ("end_of_loading", "end_of_motion", "end"))
    x3_bins = np.linspace(0, max(10.0, 10 * np.ceil(worst / 10)), 41)  # every box on the axis, the worst too
    for col, sensors in enumerate(("exact", "noisy")):
        run = mc["per_run"][f"table2/{sensors}/adaptive"]
        true = mc["per_run"][f"table2/{sensors}/true-x"]
        ax = axes[0, col]
        bins = np.linspace(0, env["overshoot_deg"], 41)
        ax.hist(run["overshoot_deg"], bins, alpha=0.7, label="adaptive")
        ax.hist(true["overshoot_deg"], bins, histtype="step", color="k", label="true X given")
        ax.axvline(env["overshoot_deg"], color="r", ls=":")
        ax.set(xlabel="overshoot (deg)", ylabel="boxes", title=f"Table 2 test, {sensors} sensors")
        ax.legend(loc="upper left", fontsize=6.5)
        ax = axes[1, col]
        ax.hist(run["settling_s"], np.linspace(0, env["settling_s"], 41), alpha=0.7)
        ax.axvline(env["settling_s"], color="r", ls=":")
        ax.set(xlabel="settling (s)", ylabel="boxes", title=f"settling, {sensors} sensors (0: never left the band)")
        ax = axes[2, col]
        for name, label in (("end_of_loading", "end of loading"), ("end_of_motion", "end of the tilt"),
                            ("end", "end of the run")):
            ax.hist(100 * np.abs(run[f"x3_error_{name}"]), x3_bins, histtype="step", label=label)
        ax.set_yscale("log")  # the few boxes of the tail stay visible
        ax.set(xlabel="|X3 estimate / X3 - 1| (%)", ylabel="boxes (log scale)", title=f"X3 estimate error, {sensors} sensors")
        ax.legend(loc="upper right", fontsize=6.5)
    error = mc["summary"]["table2/noisy"]["x3_error_end_p95"]
    ms, x2, x3 = robust_ms(r.cfg, r.schedule, error)
    ms3, x23, x33 = robust_ms(r.cfg, r.schedule, 3 * error)
    load = mc["summary"]["table2/noisy"]["x3_error_end_of_loading_p95"]
    ms_load, _, _ = robust_ms(r.cfg, r.schedule, load)
    title = (f"Robustness in service: {mc['runs']} random boxes (reports/montecarlo.json); red dotted: the envelope's "
             f"limit. Ms on the true plant with the scheduler's X3 off by +-{100 * error:.1f} % (the noisy sensors' "
             f"P95 error at the end of the run): <= {ms:.3f} (at X2 {x2:.3g} 1/s^2, X3 {x3:.4g} 1/(kg m^2)); off by "
             f"3 x that, +-{300 * error:.1f} %: <= {ms3:.3f}; off by +-{100 * load:.1f} % (the P95 error at the end of "
             f"the loading, as the platform starts): <= {ms_load:.3f}.")
    fig.suptitle(textwrap.fill(title, 125), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.945))
    out.save(fig)


def _margins_page(out: _Pdf, r: AxisInputs) -> None:
    """Bode plot of L(jw) with the scheduled gains at each luggage level (X2 = 0), and the margins."""
    from ..model.loop import dense_grid, is_stable, loop_response
    from ..studies.signoff import level_margins

    lm = level_margins(r.cfg, r.schedule)
    w = dense_grid(1e-1, 1e3, 2000)
    fig = plt.figure(figsize=A4)
    mag_ax, ph_ax = fig.add_axes([0.1, 0.77, 0.62, 0.18]), fig.add_axes([0.1, 0.55, 0.62, 0.18])
    for q, color in zip(lm.itertuples(), plt.cm.plasma(np.linspace(0, 0.85, len(lm)))):
        re, im = loop_response(q.kp, q.ki, q.kd, q.x1, q.x3, w, r.cfg.loop_constants)
        mag_ax.semilogx(w, 20 * np.log10(np.hypot(re, im)), color=color, label=f"{q.mass_kg:g} kg, {q.x3:g}")
        ph_ax.semilogx(w, np.degrees(np.unwrap(np.arctan2(im, re))), color=color)
    mag_ax.axhline(0, color="k", lw=0.5)
    ph_ax.axhline(-180, color="k", lw=0.5)
    c = r.cfg.loop_constants
    mag_ax.set(xlabel="frequency (rad/s)", ylabel="|L(jw)| (dB)",
               title=f"{r.cfg.axis}: open loop L = C P lag e^(-s Td), scheduled gains, X2 = 0")
    ph_ax.set(xlabel="frequency (rad/s)", ylabel="phase of L (deg)")
    mag_ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=6.5, title="luggage, X3 (1/(kg m^2))",
                  title_fontsize=6.5)
    _table(fig.add_axes([0.05, 0.24, 0.9, 0.19]),
           ["luggage\n(kg)", "X3\n(1/(kg m^2))", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))", "Kd\n(N m s/rad)",
            "gain margin\n(dB)", "phase margin\n(deg)", "at crossover\n(rad/s)", "delay margin\n(ms)", "Ms\n(-)"],
           [[f"{q.mass_kg:g}", q.x3, q.kp, q.ki, q.kd, q.gain_margin_db, q.phase_margin_deg, q.crossover,
             1e3 * q.delay_margin_s, q.ms] for q in lm.itertuples()],
           "Margins at each luggage level: the phase margin at the crossover where it is smallest in magnitude,\n"
           "the delay margin the smallest over all crossovers (python-control's margin() and stability_margins()\n"
           "agree, tests/test_signoff.py)",
           size=6.5)
    join = lambda values, fmt: " / ".join(fmt.format(v) for v in values)  # noqa: E731
    rows = [[f"{q.mass_kg:g}", str(len(q.crossovers)), join([w_ for w_, _ in q.crossovers], "{:.4g}"),
             join([pm for _, pm in q.crossovers], "{:.4g}"),
             join([1e3 * np.radians(pm % 360) / w_ for w_, pm in q.crossovers], "{:.4g}"),
             "yes" if is_stable(q.kp, q.ki, q.kd, q.x1, q.x3, c) else "NO"] for q in lm.itertuples()]
    _table(fig.add_axes([0.05, 0.08, 0.9, 0.16]), ["luggage (kg)", "crossovers", "frequencies (rad/s)",
                                                   "phase margins (deg)", "delay margins (ms)", "closed loop stable"],
           rows, "Every gain crossover (|L| = 1) at each level, in the order of frequency", size=6.5,
           widths=[0.1, 0.09, 0.22, 0.22, 0.22, 0.15])
    _para(fig, 0.05, 0.07, "A crossover's phase margin is 180 deg + arg L wrapped to (-180, 180] (MATLAB's allmargin, "
          "python-control): a negative one where |L| rises through 1 over the pendulum's resonance is no instability "
          "(the closed loop's poles decide, last column); a delay turns L clockwise only, so there it must add "
          f"360 deg + PM. C: PID with a derivative filter of {1e3 * c.d_filter:g} ms; P: the pendulum of the level's X; "
          f"lag: the motor's torque lag, {1e3 * c.torque_lag:g} ms; Td: the loop delay, {1e3 * c.delay:g} ms.", size=7)
    out.save(fig)


def _coefficient_pages(out: _Pdf, r: AxisInputs) -> None:
    """The numbers firmware gets, per gain, as the JSON (and the C header) carries them."""
    fixed = [f"{GAIN_LABEL[g].split(' ')[0]} = {r.doc['gains'][g]['fixed']!r} {GAIN_LABEL[g].split(' ', 1)[1]}"
             for g in GAIN_NAMES if "fixed" in r.doc["gains"][g]]
    fixed_line = ("Fixed over the whole domain: " + ", ".join(fixed) + ". ") if fixed else ""
    domain = r.schedule.domain
    x3_check = round(0.5 * (domain.x3[0] + domain.x3[1]), 3)  # between the two first levels, off the grid
    x2_check = round(0.3 * domain.halfwidth(x3_check), 3)
    check = r.schedule.gains(x2_check, x3_check)
    check_line = (f"Check value for a firmware port: X2 = {x2_check!r}, X3 = {x3_check!r} gives Kp, Ki, Kd = "
                  + ", ".join(repr(float(v)) for v in check) + ". ")
    pages = [g for g in GAIN_NAMES if "fixed" not in r.doc["gains"][g]] or GAIN_NAMES[:1]
    for g in pages:
        entry = r.doc["gains"][g]
        fig = plt.figure(figsize=A4)
        title = f"Coefficients firmware gets: {r.cfg.axis} {GAIN_LABEL[g]}"
        if "fixed" in entry:  # every gain fixed: this page names them all
            fig.text(0.06, 0.95, f"Coefficients firmware gets: {r.cfg.axis}", fontsize=11, weight="bold", va="top")
            _para(fig, 0.06, 0.92, fixed_line + check_line)
        elif entry["model"] == "lut":
            coord = "1/X3" if entry["coordinate"] == "inverse_x3" else "X3"
            levels = r.schedule.domain.x3
            n = len(entry["values"][0])
            u = np.linspace(-1, 1, n)
            _table(fig.add_axes([0.04, 0.03, 0.92, 0.85]), ["u = X2/a (-)"] + [f"X3 = {v:g} 1/(kg m^2)" for v in levels],
                   [[f"{u[i]:+.2f}"] + [f"{entry['values'][k][i]:.9e}" for k in range(len(levels))] for i in range(n)],
                   None, size=5.5)
            fig.text(0.06, 0.97, title + f" (lookup table in {coord})", fontsize=11, weight="bold", va="top")
            _para(fig, 0.06, 0.945, "Evaluation: clamp (X2, X3) into the domain; a = the domain's half-width at X3, "
                  "linear in X3 between the levels' (" + ", ".join(f"{h:g}" for h in domain.x2_halfwidth) +
                  f" 1/s^2); u = X2 / a (rows); then bilinear in (u, {coord}) between the neighbouring rows and "
                  f"luggage levels (columns), the levels' {coord} as the second coordinate. Values in "
                  f"{GAIN_LABEL[g].split(' ', 1)[1]}, from {r.doc_path.name} sha256 "
                  f"{hashlib.sha256(r.doc_path.read_bytes()).hexdigest()[:16]}... ({r.doc['schema']}). "
                  + (fixed_line + check_line if g == pages[0] else ""), size=6.5, width=150)
        else:
            coord = "1/X3" if entry.get("coordinate") == "inverse_x3" else "X3"
            _table(fig.add_axes([0.1, 0.1, 0.8, 0.75]), ["term", "i (x power)", "j (y power)", "coefficient"],
                   [[f"p{i}{j}", str(i), str(j), repr(c)] for i, j, c in entry["terms"]], None, size=7)
            fig.text(0.06, 0.95, title + f" ({entry['model']} in {coord})", fontsize=11, weight="bold", va="top")
            _para(fig, 0.06, 0.92, f"x = (X2 - {entry['x']['mean']!r}) / {entry['x']['std']!r}, y = ({coord} - "
                  f"{entry['y']['mean']!r}) / {entry['y']['std']!r}; gain = sum c x^i y^j in MATLAB's term order. "
                  + (fixed_line + check_line if g == pages[0] else ""), size=7.5)
        out.save(fig)


def _validation_map_page(out: _Pdf, r: AxisInputs) -> None:
    v = r.validation
    fig, axes = plt.subplots(3, 1, figsize=A4)
    cost = v["cost_increase_pct"]
    # negative costs (gains past the point's tighter Ms bound) and positive ones apart: white at 0
    # (a few 1e-8 % below 0 are the solver's tolerance, not a bound: they stay on the one-sided scale)
    norm = (matplotlib.colors.TwoSlopeNorm(0.0, float(cost.min()), float(cost.max()))
            if cost.min() < -1e-3 and cost.max() > 0 else None)
    for ax, col, label, cmap in ((axes[0], "cost_increase_pct", "cost increase against the point optimum (%)",
                                  "RdBu_r" if norm is not None else "magma_r"),
                                 (axes[1], "ms", "Ms of the scheduled gains (-)", "viridis"),
                                 (axes[2], "phase_margin_deg", "phase margin of the scheduled gains (deg)", "viridis")):
        sc = ax.scatter(v["x2"], v["x3"], c=v[col], cmap=cmap, s=6, norm=norm if col == "cost_increase_pct" else None)
        fig.colorbar(sc, ax=ax, label=label)
        _xy_labels(ax)
        _pad(ax, v["x2"], v["x3"])
        ax.set_title(label)
    worst = v.nlargest(8, "cost_increase_pct")
    axes[0].plot(worst["x2"], worst["x3"], "o", mfc="none", mec="k" if norm is not None else "r", ms=9)
    axes[0].set_title("cost increase against the point optimum (%); circles: the 8 worst points"
                      + ("\nblue: below 0, where the gains break the point's tighter Ms bound" if norm is not None else ""))
    fig.tight_layout()
    out.save(fig)


def _validation_table_page(out: _Pdf, r: AxisInputs) -> None:
    v = r.validation
    worst = v.nlargest(8, "cost_increase_pct")
    fig = plt.figure(figsize=A4)
    cols = ["x2", "x3", "kp", "ki", "kd", "kp_opt", "ki_opt", "kd_opt", "cost_increase_pct", "ms", "phase_margin_deg"]
    _table(fig.add_axes([0.04, 0.5, 0.92, 0.45]),
           ["X2\n(1/s^2)", "X3\n(1/(kg m^2))", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))", "Kd\n(N m s/rad)",
            "Kp opt\n(N m/rad)", "Ki opt\n(N m/(rad s))", "Kd opt\n(N m s/rad)", "cost\n(+%)", "Ms\n(-)", "PM\n(deg)"],
           worst[cols].to_numpy().tolist(), f"Worst points of the validation grid ({len(v)} points)", size=6.5,
           widths=[0.07, 0.09] + [0.092] * 6 + [0.09, 0.05, 0.05])
    _para(fig, 0.05, 0.735, "Gains in N m/rad (Kp), N m/(rad s) (Ki), N m s/rad (Kd); scheduled and optimised at "
          "the point ('opt'). cost: the closed-loop cost of the scheduled gains over the point optimum's, in %.",
          size=7.5)
    out.save(fig)


def _paper_page(out: _Pdf, r: AxisInputs) -> None:
    levels = sorted(r.cfg.grid.x3, reverse=True)
    gains = [g for g in GAIN_NAMES if g in r.scheduled or "model" in r.paper.document["gains"][g]]
    fig, axes = plt.subplots(len(gains), 2, figsize=A4, squeeze=False)
    colors = plt.cm.plasma(np.linspace(0, 0.85, len(levels)))
    for row, g in enumerate(gains):
        k = GAIN_NAMES.index(g)
        for col, (sched, name) in enumerate(((r.schedule, "ours"), (r.paper, "the paper's, as printed"))):
            ax = axes[row, col]
            for lvl, c in zip(levels, colors):
                half = sched.domain.halfwidth(lvl)
                x2 = np.linspace(-half, half, 81)
                ax.plot(x2, sched.gains_array(x2, np.full_like(x2, lvl))[k], color=c, label=f"X3 = {lvl:g}")
            ax.set_title(f"{g}, {name}")
            ax.set_xlabel("X2 (1/s^2)")
            ax.set_ylabel(GAIN_LABEL[g])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.065), ncol=len(levels), fontsize=7,
               title="luggage level, X3 in 1/(kg m^2)", title_fontsize=7)
    x2, x3 = r.schedule.domain.samples(2)
    ours, paper = r.schedule.gains_array(x2, x3), r.paper.gains_array(x2, x3)
    ratios = ", ".join(f"{g} {np.median(ours[GAIN_NAMES.index(g)] / paper[GAIN_NAMES.index(g)]):.3g}"
                       f" ({np.min(ours[GAIN_NAMES.index(g)] / paper[GAIN_NAMES.index(g)]):.3g} to "
                       f"{np.max(ours[GAIN_NAMES.index(g)] / paper[GAIN_NAMES.index(g)]):.3g})" for g in gains)
    fig.suptitle(f"{r.cfg.axis}: gains along X2 for each luggage level, ours against the paper's surfaces", fontsize=9)
    fig.text(0.06, 0.045, textwrap.fill(
        f"Ours / paper's over the domain, median (range): {ratios}. The paper does not state the angle unit of its "
        "gains; both are plotted as printed in SI per radian. Its plant, torque limit and filters are not published "
        "in full, so its gains are not the optima of this toolchain's plant (Table 2 runs both on it).", 150),
        fontsize=7, va="top")
    fig.tight_layout(rect=(0, 0.1, 1, 0.97))
    out.save(fig)


def _x1_page(out: _Pdf, r: AxisInputs) -> None:
    s = r.sensitivity
    fig = plt.figure(figsize=A4)
    masses = dict(zip(range(len(r.cfg.grid.x3)), r.cfg.physical.luggage_mass))
    _table(fig.add_axes([0.04, 0.35, 0.92, 0.6]),
           ["luggage\n(kg)", "X2\n(1/s^2)", "X1\nfactor (-)", "X1\n(1/s^2)", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))",
            "Kd\n(N m s/rad)", "dKp\n(%)", "dKi\n(%)", "dKd\n(%)", "cost\n(+%)"],
           [[f"{masses[int(q.level)]:g}", q.x2, q.x1_factor, q.x1, q.kp, q.ki, q.kd, q.dkp_pct, q.dki_pct, q.dkd_pct,
             q.cost_increase_pct] for q in s.itertuples()],
           "Sensitivity of the optimised gains to X1 (the reason X1 is not a scheduling variable)", size=6.5)
    pert = s[s.x1_factor != 1.0]
    bounds = {g: r.cfg.gains[g].bounds for g in GAIN_NAMES if r.cfg.gains[g].fixed is None}
    at_bound = sorted({g for g, (lo, hi) in bounds.items() for v in pert[g] if v <= lo + 1e-6 * max(1, hi - lo)
                       or v >= hi - 1e-6 * max(1, hi - lo)})
    negative = float(pert.cost_increase_pct.min())
    _para(fig, 0.06, 0.33, f"X1 = -g m l / J (negative: the box hangs below its axis). dKp, dKi, dKd: change of the "
          f"optimised gains against X1 factor 1; cost +%: the closed-loop cost of keeping the nominal gains on the "
          f"perturbed plant, against its own optimum. With X1 scaled by {sorted(set(pert.x1_factor))}, the optimised "
          f"gains change by at most {pert[['dkp_pct', 'dki_pct', 'dkd_pct']].abs().max().max():.1f} %, and keeping the "
          f"nominal gains costs at most {pert.cost_increase_pct.max():.2f} %."
          + (f" Some perturbed optima sit at a gain bound ({', '.join(at_bound)}): there the change is limited by the "
             "bound, not a measure of the sensitivity." if at_bound else "")
          + (" A negative cost: the nominal gains break the perturbed plant's Ms bound, which its own optimum must "
             "meet, and so cost less." if negative < -0.01 else ""), width=125)
    out.save(fig)


def _montecarlo_table(fig, r: AxisInputs, top: float) -> None:
    """The Monte Carlo's summary below ``top`` (a share of the page height)."""
    mc, env = r.montecarlo, TABLE2_ENVELOPE
    rows = []
    for key, s in mc["summary"].items():
        if key.startswith("load-change"):
            continue
        rows.append([key, f"{100 * s['inside_envelope']:.1f}" if "inside_envelope" in s else "-",
                     s["overshoot_p95_deg"], s["overshoot_p95_true_x_deg"], s["overshoot_max_deg"],
                     s.get("settling_p95_s", "-"), 100 * s["x3_error_end_median"], 100 * s["x3_error_end_p95"],
                     s.get("ise_over_oracle_p95", "-")])
    _table(fig.add_axes([0.04, top - 0.16, 0.92, 0.16]),
           ["test / sensors", "inside\n(%)", "P95 overshoot\n(deg)", "P95 overshoot,\ntrue X (deg)",
            "max overshoot\n(deg)", "P95 settling\n(s)", "X3 error\nmedian (%)", "X3 error\nP95 (%)",
            "ISE / oracle\nP95 (-)"], rows,
           f"Monte Carlo of the whole chain: {mc['runs']} random boxes (seed {mc['seed']})", size=6.5,
           widths=[0.14, 0.08, 0.11, 0.12, 0.11, 0.1, 0.11, 0.11, 0.12])
    st = mc["settings"]
    lines = [f"Luggage drawn uniformly: mass {st['mass'][0]:g}-{st['mass'][1]:g} kg, centre of gravity "
             f"{st['cg_depth'][0]:g}-{st['cg_depth'][1]:g} m below the axis, holding torque "
             f"{st['offset'][0]:g} to {st['offset'][1]:g} of the domain's at that load.",
             f"table2: loading, {r.cfg.experiment.settle:g} s settling, the platform test of Table 2; inside: overshoot "
             f"<= {env['overshoot_deg']:g} deg and settling <= {env['settling_s']:g} s. stairs: the stair profile of "
             "the configuration. exact: every sensor exact; noisy: IMU angle 0.05 deg, gyro 0.25 deg/s, no "
             "measured angular acceleration. true X: the same runs with the box's true X given to the scheduler. "
             "X3 error: |X3 estimate / X3 - 1| at the end of the run. ISE / oracle: against the design NLP's gains "
             "for the box's true X."]
    for sensors in ("exact", "noisy"):
        s = mc["summary"][f"load-change/{sensors}"]
        lines.append(f"Load change mid-climb ({st['change_mass']:g} kg), {sensors} sensors: X3 estimate within 5 % "
                     f"after P95 {s['x3_settle_p95_s']:.2f} s, at most {s['x3_settle_max_s']:.2f} s; "
                     f"{100 * s['settled_share']:.0f} % of the runs within 5 % at the end.")
    y = top - 0.14
    for line in lines:
        _para(fig, 0.06, y, line, size=7.5, width=130)
        y -= 0.0125 * (1 + len(textwrap.wrap(line, 130)))


# --------------------------------------------------------------------------------------
# Reproduction report

def reproduction_report(path: Path, table1: dict, table1_series: pd.DataFrame, table2: dict,
                        case_logs: dict, coupled: dict | None = None) -> int:
    """Figure 3 and Table 1, Figures 9-11 and Table 2 of the paper, reproduced; with ``coupled``
    (reports/coupled.json) the check of the decoupling assumption on the 2-DOF gimbal."""
    with plt.rc_context(_RC):
        out = _Pdf(Path(path), "Reproduction of Sim & Jin (2022), Tables 1 and 2")
        _figure3_page(out, table1, table1_series)
        _table1_page(out, table1)
        for axis in ("pitch", "roll"):
            for case, log in case_logs.get(axis, {}).items():
                row = next((q for q in table2["rows"] if q["axis"] == axis and q["case"] == case
                            and q["controller"] == "adaptive" and q.get("sensors", "exact") == "exact"), None)
                _case_page(out, axis, case, log, row)
        _table2_page(out, table2)
        if coupled is not None:
            from .coupled import coupled_page

            coupled_page(out, coupled)
        out.close()
    return out.pages


def _pid_text() -> str:
    return " / ".join(f"{g:g}" for g in PAPER_FIXED_PID)


def _tilt_panel(ax, t, theta, platform, platform_label: str, title: str):
    """Box tilt against the platform (robot) tilt, in degrees."""
    ax.plot(t, np.degrees(theta), label="box tilt")
    ax.plot(t, np.degrees(platform), "--", label=platform_label)
    ax.set_ylabel("angle (deg)")
    ax.legend()
    ax.set_title(title)


def _figure3_page(out: _Pdf, t1: dict, series: pd.DataFrame) -> None:
    fig, axes = plt.subplots(4, 1, figsize=A4, sharex=True)
    t = series["time"]
    _tilt_panel(axes[0], t, series["theta"], series["platform"], "robot tilt",
                f"Figure 3: section 2.4 simulation (roll, loaded box, fixed PID {_pid_text()})")
    axes[1].plot(t, series["torque"])
    axes[1].set_ylabel("motor torque (N m)")
    for k, ax in enumerate(axes[2:], start=1):
        ax.plot(t, series[f"plain_x{k + 1}"], label="X estimated (least squares)")
        ax.plot(t, series[f"nss_x{k + 1}"], label="X estimated (NSS)")
        ax.axhline(t1["x_loaded"][k], color="k", ls=(0, (4, 3)), lw=1.0, zorder=5, label="X loaded (true)")
        ax.set_ylabel(f"X{k + 1} ({'1/s^2' if k == 1 else '1/(kg m^2)'})")
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))  # the reference line off the spines
        ax.legend(loc="right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout(rect=(0, 0.075, 1, 1))
    _para(fig, 0.06, 0.07, "The paper's section 2.4: the loaded box on the roll axis under the fixed PID (Kp N m/rad, "
          "Ki N m/(rad s), Kd N m s/rad), the robot stepping 15 deg. X estimated from every sample with the empty box's "
          "X as the prior: least squares (paper eq. 8) and with the null-space refinement (NSS, eq. 9-15). One sample "
          "has one equation for three unknowns: least squares corrects the prior along the sample's regressor and "
          "stays wrong, the null-space refinement corrects it along its weights, towards the loaded X (Table 1, next "
          "page).", size=7.5,
          width=130)
    out.save(fig)


def _table1_page(out: _Pdf, t1: dict) -> None:
    from ..studies.table1 import PAPER_TABLE1

    fig = plt.figure(figsize=A4)
    rows = [["X_empty", *t1["x_empty"], "", "", "", ""], ["X_loaded", *t1["x_loaded"], "", "", "", ""]]
    for form, label in (("plain", "X_est"), ("nss", "X_est NSS")):
        rows.append([f"{label} ours", *t1[form]["x"], *t1[form]["error_pct"], t1[form]["rmse"]])
        rows.append([f"{label} paper", *PAPER_TABLE1[form]["x"], *PAPER_TABLE1[form]["error_pct"], PAPER_TABLE1[form]["rmse"]])
    rows = [[r[0]] + [v if isinstance(v, str) else f"{v + 0.0:.3f}" if abs(v) > 1e-6 or v == 0 else f"{v:.3e}" for v in r[1:]]  # + 0.0: no "-0.000"
            for r in rows]
    _table(fig.add_axes([0.05, 0.7, 0.9, 0.25]), ["X", "X1\n(1/s^2)", "X2\n(1/s^2)", "X3\n(1/(kg m^2))", "err X1\n(%)",
                                                 "err X2\n(%)", "err X3\n(%)", "RMS error\n(rad/s^2)"],
           rows, f"Table 1: estimator check, values at t = {t1['time_s']:g} s (ours beside the paper's)")
    _para(fig, 0.05, 0.78, "X_est: least squares (paper eq. 8); X_est NSS: with the null-space refinement (eq. 9-15). "
          "RMS error: the root mean square over the run of theta'' - N^T X_est, the measured acceleration against the "
          "model at each sample's estimate (the paper's column). Both forms fit each sample exactly (one equation, "
          "three unknowns), so the RMS error cannot tell them apart; they correct the prior in different directions: "
          "least squares along the sample's regressor N (the smallest correction), the null-space form along its "
          "weights w (1.5, 0.5, 6), which here points towards the loaded X. Error %: |X_est - X_loaded| / "
          "|X_loaded|. The printed plain error rates 31.960 and 399.427 % are not reached at one instant of the "
          "simulation: 31.960 holds until t = 218.08 s, 399.427 only from t = 219.06 s.")
    out.save(fig)


def _case_page(out: _Pdf, axis: str, case: str, log: pd.DataFrame, row: dict | None = None) -> None:
    """One case of Table 2 with the adaptive controller (exact sensors): tilt, the box's
    acceleration against the models at the estimated X, the scheduled gains, the torque."""
    from ..config import load_axis
    from ..studies.table2 import settling_text
    from ..model.plant import box_acceleration

    cfg = load_axis(axis)
    t = log["time"].to_numpy()
    phi, dphi, ddphi = cfg.experiment_profile()(t)
    x_est = log[["x1_est", "x2_est", "x3_est"]].to_numpy().T
    full = box_acceleration(x_est, log["theta"].to_numpy(), log["theta_dot"].to_numpy(), log["torque"].to_numpy(),
                            phi, dphi, ddphi, cfg.plant.damping, cfg.plant.pivot_height)
    real = log["theta_ddot"].to_numpy()
    moving = (t >= cfg.experiment_profile().start) & (t <= cfg.experiment_profile().end)
    fig, axes = plt.subplots(6, 1, figsize=A4, sharex=True)
    _tilt_panel(axes[0], t, log["theta"], log["platform"], "platform tilt",
                f"{axis}, {case}: adaptive controller with our surfaces (Figures 9-11 of the paper)")
    axes[1].plot(t, real, label="real", lw=1.6)
    axes[1].plot(t, full, "--", color="k", lw=0.9, label="plant model at the estimated X")
    axes[1].plot(t, log["theta_ddot_model"], ":", color="C3", label="paper eq. 4 at the estimated X")
    axes[1].set_ylabel("theta'' (rad/s^2)")
    # between the loading's transient and the platform's motion (t = 1.5 .. 4.5 s), where every curve is flat
    axes[1].legend(loc="lower left", bbox_to_anchor=(0.12, 0.02), fontsize=6, framealpha=0.9)
    for ax, g in zip(axes[2:5], GAIN_NAMES):
        ax.plot(t, log[g])
        ax.set_ylabel(f"scheduled {GAIN_LABEL[g]}", fontsize=7)
        lo, hi = float(log[g].min()), float(log[g].max())
        pad = max(0.05 * (hi - lo), 0.02 * max(abs(hi), 1e-3))  # a constant gain: a flat line, not its rounding
        ax.set_ylim(lo - pad, hi + pad)
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    axes[5].plot(t, log["torque"])
    axes[5].set_ylabel("motor torque (N m)")
    axes[5].set_xlabel("time (s)")
    fig.tight_layout(rect=(0, 0.075, 1, 1))
    rms = lambda e: float(np.sqrt(np.mean(e[moving] ** 2)))  # noqa: E731
    caption = (f"During the platform's motion the real theta'' differs from the plant's model at the estimated X by "
               f"{rms(real - full):.2g} rad/s^2 RMS (the estimate explains the motion; the dashed curve hides the "
               "real one), from the paper's eq. 4 by "
               f"{rms(real - log['theta_ddot_model'].to_numpy()):.2g} rad/s^2 RMS: eq. 4 has no term for the "
               f"gimbal's pivot, {cfg.plant.pivot_height:g} m above the robot's axis, which the tilting robot "
               "accelerates (the identifying estimator's regressor has it, design/runtime/identifier.py).")
    if row is not None:
        settling = settling_text(row)
        settling = {"none": "none (the box never left the band)", "not settled": "not settled"}.get(settling,
                                                                                                  settling + " s")
        caption = (f"Table 2: overshoot {row['overshoot_deg']:.2f} deg, settling {settling}, ISE "
                   f"{row['ise']:.3e} rad^2 s; X3 estimate off by {100 * row['x3_error_end_of_loading']:.1f} % at the "
                   f"end of the loading, {100 * row['x3_error_end']:.1f} % at the end. " + caption)
    _para(fig, 0.06, 0.065, caption, size=7.5, width=130)
    out.save(fig)


def _table2_page(out: _Pdf, t2: dict) -> None:
    """Table 2, one page per axis: every controller and the paper's measured values per case."""
    from ..studies.table2 import settling_text

    env = t2.get("envelope", TABLE2_ENVELOPE)
    for axis in dict.fromkeys(r["axis"] for r in t2["rows"]):
        rows, cases = [], list(dict.fromkeys(r["case"] for r in t2["rows"] if r["axis"] == axis))
        for case in cases:
            for r in (q for q in t2["rows"] if q["axis"] == axis and q["case"] == case):
                rows.append([case, r["controller"] + (", noisy" if r.get("sensors") == "noisy" else ""),
                             f"{r['overshoot_deg']:.2f}", settling_text(r), f"{r['ise']:.3e}"])
            p = t2.get("paper", {}).get(axis, {}).get(case)
            if p is not None:
                rows.append([case, "paper, measured", f"{p['overshoot_deg']:.2f}", f"{p['settling_s']:.2f}", "-"])
        ratios = ", ".join(f"{q['case']} {q['ise_adaptive_over_oracle']:.2f}" for q in t2["ise_ratio"]
                           if q["axis"] == axis)
        fig = plt.figure(figsize=A4)
        _table(fig.add_axes([0.05, 0.52, 0.9, 0.42]),
               ["case", "controller", "overshoot (deg)", "settling (s)", "ISE (rad^2 s)"], rows,
               f"Table 2, {axis}: platform experiments in simulation (paper envelope: overshoot <= "
               f"{env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s)\nISE adaptive / oracle: {ratios}",
               size=6.5)
        d = t2["definitions"][axis]
        _para(fig, 0.05, 0.5, f"Platform: {d['ramp_s']:g} s quintic ramps, {d['hold_s']:g} s hold, after "
              f"{d['settle_before_s']:g} s settling with the luggage loaded. Band: {d['band']}. Settling: {d['settling']};"
              f" 'none': the box never left the band; 'not settled': not back in it when the run ended. Controllers: "
              "adaptive: our surfaces with the identifying estimator (the product), exact sensors or, 'noisy', IMU "
              "angle 0.05 deg and gyro 0.25 deg/s with no measured acceleration; adaptive-paper-estimator: our "
              "surfaces with the paper's estimator; paper: the paper's surfaces and estimator; fixed: the paper's "
              f"fixed PID {_pid_text()}; oracle: gains optimised by the design NLP for the case's true plant; paper, "
              "measured: the paper's Table 2 on the hardware.", size=7.5, width=130)
        out.save(fig)
