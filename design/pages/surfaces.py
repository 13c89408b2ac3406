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
from .pdf import A4, GAIN_LABEL, Pdf, pad, para, table, xy_labels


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
    fig.tight_layout()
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
            bar.ax.yaxis.get_offset_text().set(x=3.5, fontsize=6.5)
            ax.set_title(f"{name} optimised - surface {unit}: R2 {f['r2']:.4f}, RMSE {f['rmse']:.3g}, max "
                         f"{f['max_error']:.3g}", fontsize=7.5)
        xy_labels(ax)
    fig.suptitle(f"{r.cfg.axis}: surface check at and between the grid points", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    out.save(fig)


def selection_page(out: Pdf, r: AxisInputs) -> None:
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
        keep = [x for x in rows if (x["model"],
                                    x["coordinate"]) == chosen or x["paper"] or x["ms_violations"] is not None]
        keep.sort(key=lambda x: ((x["model"], x["coordinate"]) != chosen, not x["paper"], x["lolo_rms"] or 1e9))
        cells = [[("* " if (x["model"], x["coordinate"]) == chosen else "") + x["model"]
                  + (" (paper)" if x["paper"] else ""), x["coordinate"], pct(x["grid_max"]), pct(x["grid_median"]),
                  pct(x["lolo_max"]), pct(x["lolo_rms"]), str(x["gates"]), num(x["cost_mean_abs_pct"]),
                  num(x["grid_cost_mean_abs_pct"]), "-" if x["ms_violations"] is None else str(x["ms_violations"])]
                 for x in keep[:9]]
        table(fig.add_axes([0.04, 0.9 - (k + 1) * height + 0.02, 0.92, height - 0.05]),
               ["model", "coordinate", "grid max %", "grid median %", "LOLO max %", "LOLO RMS %", "gate fails",
                "|cost| betw. %", "|cost| grid %", "Ms viol."], cells,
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


def slices_page(out: Pdf, r: AxisInputs) -> None:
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


def coefficient_pages(out: Pdf, r: AxisInputs) -> None:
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
            para(fig, 0.06, 0.92, fixed_line + check_line)
        elif entry["model"] == "lut":
            coord = "1/X3" if entry["coordinate"] == "inverse_x3" else "X3"
            levels = r.schedule.domain.x3
            n = len(entry["values"][0])
            u = np.linspace(-1, 1, n)
            table(fig.add_axes([0.04, 0.03, 0.92, 0.85]), ["u = X2/a (-)"] + [f"X3 = {v:g} 1/(kg m^2)" for v in levels],
                   [[f"{u[i]:+.2f}"] + [f"{entry['values'][k][i]:.9e}" for k in range(len(levels))] for i in range(n)],
                   None, size=7)
            fig.text(0.06, 0.97, title + f" (lookup table in {coord})", fontsize=11, weight="bold", va="top")
            para(fig, 0.06, 0.945, "Evaluation: clamp (X2, X3) into the domain; a = the domain's half-width at X3, "
                  "linear in X3 between the levels' (" + ", ".join(f"{h:g}" for h in domain.x2_halfwidth) +
                  f" 1/s^2); u = X2 / a (rows); then bilinear in (u, {coord}) between the neighbouring rows and "
                  f"luggage levels (columns), the levels' {coord} as the second coordinate. Values in "
                  f"{GAIN_LABEL[g].split(' ', 1)[1]}, from {r.doc_path.name} sha256 "
                  f"{hashlib.sha256(r.doc_path.read_bytes()).hexdigest()[:16]}... ({r.doc['schema']}). "
                  + (fixed_line + check_line if g == pages[0] else ""), size=6.5, width=150)
        else:
            coord = "1/X3" if entry.get("coordinate") == "inverse_x3" else "X3"
            table(fig.add_axes([0.1, 0.1, 0.8, 0.75]), ["term", "i (x power)", "j (y power)", "coefficient"],
                   [[f"p{i}{j}", str(i), str(j), repr(c)] for i, j, c in entry["terms"]], None, size=7)
            fig.text(0.06, 0.95, title + f" ({entry['model']} in {coord})", fontsize=11, weight="bold", va="top")
            para(fig, 0.06, 0.92, f"x = (X2 - {entry['x']['mean']!r}) / {entry['x']['std']!r}, y = ({coord} - "
                  f"{entry['y']['mean']!r}) / {entry['y']['std']!r}; gain = sum c x^i y^j in MATLAB's term order. "
                  + (fixed_line + check_line if g == pages[0] else ""), size=7.5)
        out.save(fig)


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
