"""The pages of an axis report that show the surfaces: each gain, its fit, the model selection, slices,
the coefficients firmware gets, and the comparison with the paper's surfaces."""

from __future__ import annotations

import hashlib
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..config import GAIN_NAMES  # noqa: E402
from .inputs import AxisInputs
from .pdf import A4, GAIN_LABEL, MIN_FONT_PT, Pdf, pad, para, plain_log_ticks, table, xy_labels

EDGE_U = 0.75
"""The domain's edge band: |u| = |X2| / a(X3) >= this (the outer quarter of the half-width)."""


def edge_roughness(r: AxisInputs, g: str) -> dict:
    """How jagged gain ``g`` is along X2 at the grid's nodes: the largest |second difference| between
    neighbouring nodes of a level (% of the level's largest |gain|), in the edge band |u| >= EDGE_U (or the
    outermost nodes, on a grid too coarse for it) and inside it (None: no node inside), where the largest is,
    and the validation's cost of the schedule over the point optimum in both bands (None without one)."""
    domain, n = r.schedule.domain, max(r.cfg.grid.x2_points, 3)
    u = np.linspace(-1, 1, n)
    k = GAIN_NAMES.index(g)
    z = np.array([r.schedule.gains_array(u * domain.halfwidth(lvl), np.full(n, lvl))[k] for lvl in domain.x3])
    d2 = 100 * np.abs(np.diff(z, 2, axis=1)) / np.maximum(np.abs(z).max(axis=1, keepdims=True), 1e-12)
    band = min(EDGE_U, float(np.abs(u[1:-1]).max()))
    edge = np.abs(u[1:-1]) >= band - 1e-9
    i, j = np.unravel_index(np.argmax(np.where(edge, d2, -1.0)), d2.shape)
    out = {"band_u": band, "edge_pct": float(d2[:, edge].max()),
           "interior_pct": float(d2[:, ~edge].max()) if (~edge).any() else None,
           "at_x3": float(domain.x3[i]), "at_u": float(u[j + 1]), "cost_edge_pct": None, "cost_interior_pct": None,
           "gain_edge_pct": None}
    if r.validation is not None:
        v = r.validation.to_frame()
        vu = v["x2"].to_numpy() / np.array([domain.halfwidth(c) for c in v["x3"]])
        inband = np.abs(vu) >= band - 1e-9
        cost = v["cost_increase_pct"].to_numpy()
        out["cost_edge_pct"] = float(cost[inband].max()) if inband.any() else None
        out["cost_interior_pct"] = float(cost[~inband].max()) if (~inband).any() else None
        if f"{g}_opt" in v and inband.any():
            opt = v[f"{g}_opt"].to_numpy()
            rel = 100 * np.abs(v[g].to_numpy() - opt) / np.maximum(np.abs(opt), 1e-3 * np.abs(opt).max())
            out["gain_edge_pct"] = float(rel[inband].max())
    return out


def _num(v, fmt: str = ".2g") -> str:
    return "-" if v is None else format(v, fmt)


def _ratio(e: dict) -> str:
    return "-" if not e["interior_pct"] else f"{e['edge_pct'] / e['interior_pct']:.3g}"


def _edge_text(r: AxisInputs, g: str) -> str:
    """What the surface shows at the domain's edges, why, and what it costs in closed loop."""
    from ..studies.signoff import COST_LIMIT_PCT

    e, name = edge_roughness(r, g), GAIN_LABEL[g].split(" ")[0]
    lut = r.doc["gains"][g].get("model") == "lut"
    text = (f"Edges: along X2 the largest second difference of {name} between neighbouring grid nodes is "
            f"{e['edge_pct']:.2g} % of the level's largest {name} in the band |u| >= {e['band_u']:g} (at X3 = "
            f"{e['at_x3']:g}, u = {e['at_u']:+.2f}) against {_num(e['interior_pct'])} % inside it ({_ratio(e)} x). ")
    text += ("A lookup table passes exactly through the optimum of each grid point, solved point by point: where "
             "the optima scatter from one X2 to the next, near the edges, so do the gains; nothing smooths them. "
             if lut else "The fitted surface does not pass through the optima: it smooths their scatter. ")
    if e["cost_edge_pct"] is None:
        return text + "Closed-loop cost between the nodes: the validation, not run for this report."
    ok = max(e["cost_edge_pct"], e["cost_interior_pct"] or 0.0) <= COST_LIMIT_PCT
    gain = (f"the scheduled {name} differs from the point's optimum by up to {e['gain_edge_pct']:.2g} %, yet "
            if e["gain_edge_pct"] is not None else "")
    return text + (f"What it costs: at the validation's points in the edge band {gain}the closed-loop cost of the "
                   f"schedule over the point optimum is at most {e['cost_edge_pct']:.2g} % (inside the band "
                   f"{_num(e['cost_interior_pct'])} %), {'within' if ok else 'OVER'} the limit of "
                   f"{COST_LIMIT_PCT:g} %: the cost is flat in the gains there (the surface-check page maps it).")


def _domain_grid(r: AxisInputs, n3: int = 60, n2: int = 81) -> tuple[np.ndarray, np.ndarray]:
    """(X2, X3) as 2-D arrays over the domain: n3 rows in X3, n2 columns across each row."""
    domain = r.schedule.domain
    x3 = np.linspace(domain.x3[0], domain.x3[-1], n3)
    a = np.array([domain.halfwidth(c) for c in x3])
    return np.linspace(-1, 1, n2)[None, :] * a[:, None], np.repeat(x3[:, None], n2, axis=1)


def surface_page(out: Pdf, r: AxisInputs, g: str) -> None:
    X2, X3 = _domain_grid(r)
    Z = r.schedule.gains_array(X2.ravel(), X3.ravel())[GAIN_NAMES.index(g)].reshape(X2.shape)
    points, model = r.points, r.doc["gains"][g]["model"]
    fig = plt.figure(figsize=A4)
    ax = fig.add_subplot(2, 1, 1, projection="3d")
    ax.plot_surface(X2, X3, Z, cmap="viridis", alpha=0.75, linewidth=0)
    ax.scatter(points["x2"], points["x3"], points[g], s=3, c="k", depthshade=False, label="optimised points")
    xy_labels(ax)
    ax.set_zlabel(GAIN_LABEL[g])
    ax.set_title(f"{r.cfg.axis}: {g} surface ({model}) and optimised points")
    ax.legend(loc="upper left")
    ax = fig.add_subplot(2, 1, 2)
    cs = ax.contourf(X2, X3, Z, levels=15, cmap="viridis")
    ax.contour(X2, X3, Z, levels=15, colors="k", linewidths=0.3)
    ax.plot(points["x2"], points["x3"], "k.", ms=1.5)
    fig.colorbar(cs, ax=ax, label=GAIN_LABEL[g])
    xy_labels(ax)
    pad(ax, points["x2"], points["x3"])
    ax.set_title(f"{g} over the X2-X3 domain (black dots: the design grid)")
    fig.tight_layout(rect=(0, 0.075, 1, 1))
    para(fig, 0.06, 0.07, _edge_text(r, g), size=MIN_FONT_PT + 0.5, width=135)
    out.save(fig)


def fit_page(out: Pdf, r: AxisInputs) -> None:
    """Residuals of the fitted surfaces at the grid points; a lookup table passes through them by construction,
    so for a table the page shows the check that matters: the scheduled gain against the gain optimised at the
    validation's points between the nodes."""
    luts = [g for g in r.scheduled if r.doc["gains"][g].get("model") == "lut"]
    fig, axes = plt.subplots(len(r.scheduled), 1, figsize=A4, squeeze=False)
    between = None
    if r.validation is not None:
        v = r.validation.to_frame()
        on_grid = np.zeros(len(v), bool)
        for lvl in r.schedule.domain.x3:
            on_grid |= np.isclose(v["x3"].to_numpy(), lvl)
        between = v[~on_grid] if (~on_grid).any() else v
    fitted = r.schedule.gains_array(r.points["x2"], r.points["x3"])
    for ax, g in zip(axes[:, 0], r.scheduled):
        f = r.doc["fit"][g]
        unit = GAIN_LABEL[g].split(" ", 1)[1]  # "(N m/rad)"
        name = GAIN_LABEL[g].split(" ")[0]
        if g in luts and between is not None and f"{g}_opt" in between:
            opt = between[f"{g}_opt"].to_numpy()
            rel = 100 * (between[g].to_numpy() - opt) / np.maximum(np.abs(opt), 1e-3 * np.abs(opt).max())
            lim = float(np.max(np.abs(rel))) or 1.0
            sc = ax.scatter(between["x2"], between["x3"], c=rel, cmap="coolwarm", vmin=-lim, vmax=lim, s=8)
            fig.colorbar(sc, ax=ax, label=f"{name} scheduled / optimised - 1 (%)")
            cost = between["cost_increase_pct"]
            ax.set_title(f"{name}, lookup table: exact at its {len(r.points)} nodes by construction (R2 1, no "
                         "residual to show).\nBetween the nodes, at the validation's "
                         f"{len(between)} points off the levels: scheduled vs optimised {name},\n|difference| "
                         f"median {np.median(np.abs(rel)):.2g} %, max {lim:.3g} %; closed-loop cost there: median "
                         f"{cost.median():.2g} %, max {cost.max():.2g} % over the point optimum", fontsize=7)
            pad(ax, between["x2"], between["x3"])
        elif g in luts:
            ax.axis("off")
            ax.text(0, 0.5, f"{name}: lookup table, exact at the grid nodes by construction (residual 0); its check is "
                    "the validation between grid points, not run for this report.", fontsize=8)
            continue
        else:
            res = r.points[g].to_numpy() - fitted[GAIN_NAMES.index(g)]
            lim = np.max(np.abs(res))
            lim = lim if lim > 0 else 1.0  # all zero: a symmetric scale, not a degenerate one
            sc = ax.scatter(r.points["x2"], r.points["x3"], c=res, cmap="coolwarm", vmin=-lim, vmax=lim, s=12)
            bar = fig.colorbar(sc, ax=ax, label=f"residual {GAIN_LABEL[g]}")
            bar.formatter.set_powerlimits((-3, 3))
            bar.ax.yaxis.get_offset_text().set(x=3.5, fontsize=MIN_FONT_PT)
            ax.set_title(f"{name} optimised - surface {unit}: R2 {f['r2']:.4f}, RMSE {f['rmse']:.3g}, max "
                         f"{f['max_error']:.3g}", fontsize=7.5)
        xy_labels(ax)
    fig.suptitle(f"{r.cfg.axis}: surface check at and between the grid points", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    out.save(fig)


def selection_page(out: Pdf, r: AxisInputs) -> None:
    """Per gain: the closed-loop shortlist, the chosen model and the paper's, with their scores (a table), and
    the score of every candidate (a plot): all from the surface file's provenance."""
    from ..fit.selection import BAND, FLOOR, GRID_LIMITS, score_rows

    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, "Model selection: relative error at the grid points, leave-one-level-out, closed loop",
             fontsize=11, weight="bold", va="top")
    selection = r.doc["provenance"]["selection"]
    height = 0.83 / max(len(selection), 1)
    for k, (gain, entry) in enumerate(selection.items()):
        top, rows = 0.935 - k * height, score_rows(entry)
        shown = _selection_rows(entry, rows)
        t_height = 0.0125 * (len(shown) + 2)  # the rows' own height (7 pt text), the header's two lines
        _selection_table(fig.add_axes([0.04, top - t_height, 0.92, t_height]), gain, entry, rows, shown)
        bottom = top - height + 0.058
        _selection_plots(fig, [0.08, bottom, 0.86, top - t_height - 0.05 - bottom], gain, entry, rows)
    note = (f"Relative error |surface - optimum| / max(|optimum|, {FLOOR:g} x the gain's largest optimum). LOLO: "
            "leave one interior luggage level out, fit the others, predict it. Gates: grid error <= "
            + ", ".join(f"{g} {100 * v:.0f} %" for g, v in GRID_LIMITS.items())
            + f"; on a 4x denser sampling within {BAND[0]:.0%}-{BAND[1]:.0%} of the neighbouring levels' optima. "
            "Closed loop (shortlist: the best by LOLO RMS that pass the gates, and the lookup table): |cost| betw.: "
            "mean |cost change| of the gain predicted without each interior level, the other gains at their optima; "
            "max betw.: its largest; |cost| grid: the same fitted to all levels, at the grid points; score: the mean "
            "of the two means, the ranking after the Ms violations (points above the service Ms bound). The 'between' "
            "costs are at twice the level spacing (a level left out), so pessimistic: the schedule's own cost between "
            "its levels is the validation's (cover page). '-': not computed (a model the remaining levels cannot "
            "determine, or not on the shortlist). Figures as the selection stored them, to 4 significant digits.")
    para(fig, 0.04, 0.085, note, size=MIN_FONT_PT, width=150)
    out.save(fig)


def _key(x: dict) -> tuple:
    return x["model"], x["coordinate"]


def _score(x: dict) -> float | None:
    """The closed-loop ranking's figure: the mean of the mean |cost change| between levels and at the grid."""
    if x["cost_mean_abs_pct"] is None or x["grid_cost_mean_abs_pct"] is None:
        return None
    return 0.5 * (x["cost_mean_abs_pct"] + x["grid_cost_mean_abs_pct"])


def _selection_rows(entry: dict, rows: list[dict]) -> list[dict]:
    """The rows the table shows: the chosen model, the paper's, the closed-loop shortlist (by score)."""
    chosen = (entry["model"], entry["coordinate"])
    keep = [x for x in rows if _key(x) == chosen or x["paper"] or x["ms_violations"] is not None]
    keep.sort(key=lambda x: (_key(x) != chosen, not x["paper"], _score(x) if _score(x) is not None else 1e9))
    return keep[:7]


def _selection_table(ax, gain: str, entry: dict, rows: list[dict], shown: list[dict]) -> None:
    """The chosen model, the paper's and the closed-loop shortlist of one gain, with every score."""
    pct = lambda v: "-" if v is None else f"{100 * v:.2f}"  # noqa: E731
    num = lambda v: "-" if v is None else f"{v:.3g}"  # noqa: E731
    chosen = (entry["model"], entry["coordinate"])
    cells = [[("* " if _key(x) == chosen else "") + x["model"] + (" (paper)" if x["paper"] else ""),
              "1/X3" if x["coordinate"] == "inverse_x3" else "X3", pct(x["grid_max"]), pct(x["lolo_max"]),
              pct(x["lolo_rms"]), str(x["gates"]), num(x["cost_mean_abs_pct"]), num(x["cost_max_pct"]),
              num(x["grid_cost_mean_abs_pct"]), num(x["grid_cost_max_pct"]), num(_score(x)),
              "-" if x["ms_violations"] is None else str(x["ms_violations"])] for x in shown]
    shortlist = sum(x["ms_violations"] is not None for x in rows)
    table(ax, ["model", "coord.", "grid\nmax %", "LOLO\nmax %", "LOLO\nRMS %", "gate\nfails", "|cost|\nbetw. %",
               "max\nbetw. %", "|cost|\ngrid %", "max\ngrid %", "score\n%", "Ms\nviol."], cells,
          f"{GAIN_LABEL[gain]}: chosen {entry['model']} in {entry['coordinate']} (*); {len(rows)} candidates "
          f"scored, {shortlist} in closed loop", size=MIN_FONT_PT, title_size=8, row_scale=1.15,
          widths=[0.13] + [0.079] * 11)


def _selection_plots(fig, box: list[float], gain: str, entry: dict, rows: list[dict]) -> None:
    """Left: LOLO RMS of every candidate in the chosen coordinate, ranked; right: the closed-loop score of
    the shortlist (both coordinates), the chosen model's bar dark."""
    x0, y0, w, h = box
    left, right = fig.add_axes([x0, y0, 0.5 * w, h]), fig.add_axes([x0 + 0.66 * w, y0, 0.34 * w, h])
    chosen = (entry["model"], entry["coordinate"])
    same = sorted((x for x in rows if x["coordinate"] == entry["coordinate"] and x["lolo_rms"] is not None),
                  key=lambda x: x["lolo_rms"])
    groups = (("fails a gate", lambda x: x["gates"] > 0, dict(color="0.6", marker="x")),
              ("passes the gates", lambda x: x["gates"] == 0 and x["ms_violations"] is None, dict(color="C0",
                                                                                                   marker="o")),
              ("closed loop (right)", lambda x: x["ms_violations"] is not None, dict(color="C1", marker="s")))
    for label, test, style in groups:
        idx = [i for i, x in enumerate(same) if test(x)]
        left.plot(idx, [100 * same[i]["lolo_rms"] for i in idx], ls="none", ms=4, label=label, **style)
    for i, x in enumerate(same):
        if _key(x) == chosen or x["paper"]:
            left.annotate(("chosen " if _key(x) == chosen else "paper's ") + x["model"], (i, 100 * x["lolo_rms"]),
                          xytext=(6, 6) if _key(x) == chosen else (10, -14), textcoords="offset points",
                          fontsize=MIN_FONT_PT,
                          arrowprops={"arrowstyle": "-", "lw": 0.5})
    left.set_yscale("log")
    plain_log_ticks(left, subs=(1.0, 2.0, 5.0))
    left.set(xlabel=f"candidates in {'1/X3' if entry['coordinate'] == 'inverse_x3' else 'X3'}, ranked by LOLO "
             "RMS (-)", ylabel="LOLO RMS (%)")
    left.legend(loc="upper left", fontsize=MIN_FONT_PT)
    short = sorted((x for x in rows if _score(x) is not None), key=_score)
    names = [f"{x['model']} {'1/X3' if x['coordinate'] == 'inverse_x3' else 'X3'}" for x in short]
    right.barh(range(len(short)), [_score(x) for x in short],
               color=["C3" if _key(x) == chosen else "C1" for x in short])
    right.set_yticks(range(len(short)), names)
    right.invert_yaxis()
    right.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
    right.set(xlabel="closed-loop score (%)", title=f"{gain}: score per candidate")


def slices_page(out: Pdf, r: AxisInputs) -> None:
    """Each gain along X3 at X2 = 0, +-half the half-width and the domain's edge, with the grid optima
    there: the view that shows whether a surface dips between levels; below, how jagged each gain is
    along X2 at the edges and what that costs in closed loop."""
    domain = r.schedule.domain
    x3 = np.linspace(domain.x3[0], domain.x3[-1], 400)
    a = np.array([domain.halfwidth(c) for c in x3])
    n = r.cfg.grid.x2_points
    fig, axes = plt.subplots(len(r.scheduled), 1, figsize=A4, squeeze=False)
    for ax, g in zip(axes[:, 0], r.scheduled):
        k = GAIN_NAMES.index(g)
        for u, color, style in ((-0.5, "C0", "--"), (0.0, "C1", "-"), (0.5, "C2", ":"), (1.0, "C3", "-.")):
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
                     "+-0.5 a coincide (the gains are even in X2); +1 a: the edge", fontsize=7.5)
        ax.set_xlabel("X3 (1/(kg m^2))")
        ax.set_ylabel(GAIN_LABEL[g])
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=MIN_FONT_PT)
    bottom = 0.06 + 0.018 * (len(r.scheduled) + 2)
    fig.tight_layout(rect=(0, bottom + 0.07, 1, 1))
    _edge_table(fig, r, bottom)
    out.save(fig)


def _edge_table(fig, r: AxisInputs, top: float) -> None:
    """The jaggedness of each gain along X2 at the domain's edges against inside, and the closed-loop
    cost of the schedule there (the validation's points), in a table under the slices."""
    from ..studies.signoff import COST_LIMIT_PCT

    rows, band = [], EDGE_U
    for g in r.scheduled:
        e = edge_roughness(r, g)
        band = e["band_u"]
        rows.append([GAIN_LABEL[g].split(" ")[0], r.doc["gains"][g]["model"], f"{e['edge_pct']:.2g}",
                     _num(e["interior_pct"]), _ratio(e), f"{e['at_x3']:g}, {e['at_u']:+.2f}", _num(e["gain_edge_pct"]),
                     _num(e["cost_edge_pct"]), _num(e["cost_interior_pct"]), f"{COST_LIMIT_PCT:g}"])
    table(fig.add_axes([0.04, 0.06, 0.92, top - 0.06]),
          ["gain", "model", f"2nd diff.\n|u| >= {band:g} (%)", f"2nd diff.\n|u| < {band:g} (%)", "edge /\ninside",
           "largest at\nX3, u", f"|gain - opt.|\n|u| >= {band:g} (%)", f"cost +%\n|u| >= {band:g}",
           f"cost +%\n|u| < {band:g}", "cost limit\n(%)"], rows,
          "Jagged at the edges: how much, and what it costs", size=MIN_FONT_PT, title_size=8,
          widths=[0.06, 0.08, 0.11, 0.11, 0.08, 0.11, 0.12, 0.11, 0.11, 0.09])
    para(fig, 0.05, 0.055, "2nd diff.: the largest |g(u - du) - 2 g(u) + g(u + du)| between neighbouring grid nodes "
         "along X2 (du the grid's step in u = X2 / a), % of the level's largest |g|, in the edge band and inside it. "
         "A lookup table interpolates the optima of the grid points exactly, each solved on its own, so their scatter "
         "near the edges is the table's. |gain - opt.|, cost +%: at the validation's points (between the nodes), the "
         "scheduled gain against the gain optimised there, and the closed-loop cost of the schedule over that "
         "optimum (one cost for all the gains at once, so the same on every row); the limit is the sign-off's. "
         "'-': no validation in this report, or no node inside the band.", size=MIN_FONT_PT, width=150)


DIGITS = 6
"""Significant digits of the coefficient pages' numbers (the JSON and the C header carry them in full)."""


def _sig(v: float) -> str:
    return f"{float(v):#.{DIGITS}g}".rstrip(".")


def coefficient_pages(out: Pdf, r: AxisInputs) -> None:
    """The numbers firmware gets, per gain, to DIGITS significant digits (the JSON and the C header carry
    them in full)."""
    fixed = [f"{GAIN_LABEL[g].split(' ')[0]} = {r.doc['gains'][g]['fixed']:.{DIGITS}g} {GAIN_LABEL[g].split(' ', 1)[1]}"
             for g in GAIN_NAMES if "fixed" in r.doc["gains"][g]]
    fixed_line = ("Fixed over the whole domain: " + ", ".join(fixed) + ". ") if fixed else ""
    domain = r.schedule.domain
    x3_check = round(0.5 * (domain.x3[0] + domain.x3[1]), 3)  # between the two first levels, off the grid
    x2_check = round(0.3 * domain.halfwidth(x3_check), 3)
    check = r.schedule.gains(x2_check, x3_check)
    check_line = (f"Check value for a firmware port: X2 = {x2_check!r}, X3 = {x3_check!r} gives Kp, Ki, Kd = "
                  + ", ".join(_sig(v) for v in check) + ". ")
    digest = hashlib.sha256(r.doc_path.read_bytes()).hexdigest()[:16]
    precision = (f"Printed to {DIGITS} significant digits, enough to check a port against; {r.doc_path.name} "
                 f"(sha256 {digest}..., {r.doc['schema']}) and surfaces/{r.cfg.axis}.h carry every value at the file's "
                 "full precision: firmware takes the numbers from them, not from this page. ")
    pages = [g for g in GAIN_NAMES if "fixed" not in r.doc["gains"][g]] or GAIN_NAMES[:1]
    for g in pages:
        entry = r.doc["gains"][g]
        fig = plt.figure(figsize=A4)
        title = f"Coefficients firmware gets: {r.cfg.axis} {GAIN_LABEL[g]}"
        extra = fixed_line + check_line if g == pages[0] else ""
        if "fixed" in entry:  # every gain fixed: this page names them all
            fig.text(0.06, 0.95, f"Coefficients firmware gets: {r.cfg.axis}", fontsize=11, weight="bold", va="top")
            para(fig, 0.06, 0.92, fixed_line + check_line + precision)
        elif entry["model"] == "lut":
            _lut_page(fig, r, g, title, precision + extra)
        else:
            coord = "1/X3" if entry.get("coordinate") == "inverse_x3" else "X3"
            table(fig.add_axes([0.1, 0.1, 0.8, 0.72]), ["term", "i (x power)", "j (y power)", "coefficient"],
                  [[f"p{i}{j}", str(i), str(j), _sig(c)] for i, j, c in entry["terms"]], None, size=MIN_FONT_PT)
            fig.text(0.06, 0.95, title + f" ({entry['model']} in {coord})", fontsize=11, weight="bold", va="top")
            para(fig, 0.06, 0.92, f"x = (X2 - {_sig(entry['x']['mean'])}) / {_sig(entry['x']['std'])}, y = ({coord} - "
                 f"{_sig(entry['y']['mean'])}) / {_sig(entry['y']['std'])}; gain = sum c x^i y^j in MATLAB's term "
                 f"order. " + precision + extra, size=7.5)
        out.save(fig)


def _lut_page(fig, r: AxisInputs, g: str, title: str, notes: str) -> None:
    """A lookup table's values: one row per u, one column per luggage level."""
    entry, domain = r.doc["gains"][g], r.schedule.domain
    coord = "1/X3" if entry["coordinate"] == "inverse_x3" else "X3"
    levels = domain.x3
    n = len(entry["values"][0])
    u = np.linspace(-1, 1, n)
    unit = GAIN_LABEL[g].split(" ", 1)[1]
    table(fig.add_axes([0.06, 0.03, 0.88, 0.79]), ["u = X2/a\n(-)"] + [f"X3 = {v:g}\n1/(kg m^2)" for v in levels],
          [[f"{u[i]:+.2f}"] + [_sig(entry["values"][k][i]) for k in range(len(levels))] for i in range(n)],
          None, size=MIN_FONT_PT + 0.5, row_scale=1.2)
    fig.text(0.06, 0.975, title + f" (lookup table in {coord})", fontsize=11, weight="bold", va="top")
    para(fig, 0.06, 0.945, "Evaluation: clamp (X2, X3) into the domain; a = the domain's half-width at X3, "
         "linear in X3 between the levels' (" + ", ".join(f"{h:g}" for h in domain.x2_halfwidth) +
         f" 1/s^2); u = X2 / a (rows); then bilinear in (u, {coord}) between the neighbouring rows and "
         f"luggage levels (columns), the levels' {coord} as the second coordinate. Values in {unit}. " + notes,
         size=MIN_FONT_PT + 0.5, width=135)


def paper_page(out: Pdf, r: AxisInputs) -> None:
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
