"""Review reports: reports/<axis>.pdf and reports/reproduction.pdf (matplotlib, PdfPages).

The only module that imports matplotlib. Tables are text (pdftotext finds the numbers),
every axis carries its unit, pages are A4, and the PDFs carry no dates, so rebuilding with
nothing changed gives byte-identical files. Files are written atomically.
"""

from __future__ import annotations

import io
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from .atomic import atomic_write_bytes  # noqa: E402
from .config import CONFIG_DIR, AxisConfig  # noqa: E402
from .runtime import GainSchedule  # noqa: E402

__all__ = ["axis_report", "reproduction_report", "A4"]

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


def _text_pages(doc: _Pdf, title: str, lines: list[str], size: float = 7.0, per_page: int = 95):
    for start in range(0, max(len(lines), 1), per_page):
        fig = plt.figure(figsize=A4)
        fig.text(0.06, 0.965, title + (" (continued)" if start else ""), fontsize=12, weight="bold", va="top")
        fig.text(0.06, 0.935, "\n".join(lines[start:start + per_page]), fontsize=size, family="monospace", va="top")
        doc.save(fig)


def _para(fig, x: float, y: float, text: str, size: float = 8.0, width: int = 120):
    """A paragraph wrapped to the page width (matplotlib's wrap=True does not wrap in PDFs)."""
    fig.text(x, y, textwrap.fill(text, width), fontsize=size, va="top")


def _table(ax, header: list[str], rows: list[list], title: str | None = None, size: float = 7.0):
    ax.axis("off")
    cells = [[v if isinstance(v, str) else f"{v:.4g}" for v in r] for r in rows]
    t = ax.table(cellText=cells, colLabels=header, loc="upper center", cellLoc="center")
    t.auto_set_font_size(False)
    t.set_fontsize(size)
    t.scale(1, 1.25)
    if title:
        ax.set_title(title, loc="left")


def _scheduled(doc: dict) -> list[str]:
    return [g for g in ("kp", "ki", "kd") if "model" in doc["gains"][g]]


# --------------------------------------------------------------------------------------
# Axis report

def axis_report(cfg: AxisConfig, path: Path, surfaces: Path = Path("surfaces"), validation: pd.DataFrame | None = None,
                sensitivity: pd.DataFrame | None = None) -> int:
    """Write the review report of one axis; returns the page count."""
    with plt.rc_context(_RC):
        return _axis_report(cfg, Path(path), Path(surfaces), validation, sensitivity)


def _axis_report(cfg, path, surfaces, validation, sensitivity) -> int:
    import json

    doc_path = surfaces / f"{cfg.axis}.json"
    doc = json.loads(doc_path.read_text())
    schedule = GainSchedule(doc, str(doc_path))
    paper = GainSchedule.load(surfaces / "paper" / f"{cfg.axis}.json")
    points = pd.read_csv(surfaces / f"{cfg.axis}_points.csv", keep_default_na=False)
    gains = _scheduled(doc)
    out = _Pdf(path, f"Gain surfaces, {cfg.axis} axis")

    # 1. cover
    prov = doc.get("provenance", {})
    solver = prov.get("solver", {})
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.95, f"Gain-surface design review: {cfg.axis} axis", fontsize=16, weight="bold", va="top")
    lines = [
        f"Surfaces: {doc_path}   schema {doc['schema']}   source {doc['source']}",
        f"Configuration: design/axes/{cfg.axis}.toml   sha256 {prov.get('config_sha256', '?')}",
        "Tools: " + ", ".join(f"{k} {v}" for k, v in prov.get("tools", {}).items()),
        "",
        f"Grid: {len(cfg.grid.x3)} luggage levels x {cfg.grid.x2_points} X2 values = {len(points)} points",
        f"Solved {solver.get('solved', '?')} / {solver.get('points', '?')}, failed {solver.get('failed', '?')}, "
        f"retried {solver.get('retried', '?')}, with a gain at a bound {solver.get('at_bound', '?')}, "
        f"IPOPT iterations {solver.get('iterations', '?')}, solver time {points['seconds'].sum():.1f} s",
        f"Ms {points['ms'].min():.2f} - {points['ms'].max():.2f}   phase margin {points['phase_margin_deg'].min():.1f}"
        f" - {points['phase_margin_deg'].max():.1f} deg   design-scenario overshoot <= {points['overshoot_deg'].max():.2f} deg",
        "",
        "Gains: " + ", ".join(f"{g} {doc['gains'][g].get('model', 'fixed ' + str(doc['gains'][g].get('fixed')))}"
                              for g in ("kp", "ki", "kd")) + "   (units: N m/rad, N m/(rad s), N m s/rad)",
    ]
    failed = doc.get("failed_points") or []
    if failed:
        lines.append("FAILED POINTS, fitted without (--allow-failures): " +
                     "; ".join(f"level {int(p[0])} X2 = {p[1]:.4g} X3 = {p[2]:.4g}" for p in failed))
    fig.text(0.06, 0.90, "\n".join(textwrap.fill(line, 130) for line in lines), fontsize=8, va="top")
    ax = fig.add_axes([0.06, 0.55, 0.88, 0.2])
    _table(ax, ["gain", "model", "R2", "RMSE", "max error"],
           [[g, doc["gains"][g]["model"], doc["fit"][g]["r2"], doc["fit"][g]["rmse"], doc["fit"][g]["max_error"]]
            for g in gains], "Fit of the surfaces to the optimised points")
    if validation is not None:
        ax = fig.add_axes([0.06, 0.30, 0.88, 0.2])
        v = validation
        feasible = v[v["meets_ms"]] if "meets_ms" in v else v
        _table(ax, ["points", "density", "re-solved", "beyond Ms", "median %", "max %", "Ms max", "PM min (deg)"],
               [[str(len(v)), f"{v.attrs.get('density', '?')}x", str(v.attrs.get("resolved", 0)),
                 str(len(v) - len(feasible)), float(feasible.cost_increase_pct.median()),
                 float(feasible.cost_increase_pct.max()), float(v.ms.max()), float(v.phase_margin_deg.min())]],
               "Validation between grid points: cost increase of the scheduled gains against the point optimum")
        ms = cfg.objective.max_sensitivity
        bound = f"{ms:g}" if not isinstance(ms, tuple) else "bound (" + ", ".join(f"{m:g}" for m in ms) + " by level)"
        note = (f"Cost increase over the points where the scheduled gains meet the design's Ms {bound} "
                f"({len(feasible)} of {len(v)}); beyond Ms: points where they do not "
                f"(there they cost less than the constrained optimum, by robustness; Ms max is over all points). "
                "re-solved: points where the scheduled gains beat the dense sweep's optimum, solved again from "
                "the scheduled gains; the lower optimum is kept.")
        fig.text(0.06, 0.27, textwrap.fill(note, 150), fontsize=7, va="top")
    fig.text(0.06, 0.12, "Every assumption is listed, with its reason, in the configuration on the next pages.",
             fontsize=8)
    out.save(fig)

    # configuration with its assumptions
    _text_pages(out, f"Configuration design/axes/{cfg.axis}.toml", (CONFIG_DIR / f"{cfg.axis}.toml").read_text().splitlines())

    # 2. surfaces: 3D with the optimised points, and contour over the domain
    x3g = np.linspace(min(cfg.grid.x3), max(cfg.grid.x3), 60)
    frac = np.linspace(-1, 1, 81)
    a = np.interp(x3g, schedule.x3_levels, schedule.x2_halfwidth)
    X2 = frac[None, :] * a[:, None]
    X3 = np.repeat(x3g[:, None], frac.size, axis=1)
    for g in gains:
        k = ("kp", "ki", "kd").index(g)
        Z = schedule.gains_array(X2.ravel(), X3.ravel())[k].reshape(X2.shape)
        fig = plt.figure(figsize=A4)
        ax = fig.add_subplot(2, 1, 1, projection="3d")
        ax.plot_surface(X2, X3, Z, cmap="viridis", alpha=0.75, linewidth=0)
        ax.scatter(points["x2"], points["x3"], points[g], s=3, c="k", depthshade=False, label="optimised points")
        ax.set_xlabel("X2 (1/s^2)")
        ax.set_ylabel("X3 (1/(kg m^2))")
        ax.set_zlabel(GAIN_LABEL[g])
        ax.set_title(f"{cfg.axis}: {g} surface ({doc['gains'][g]['model']}) and optimised points")
        ax.legend(loc="upper left")
        ax = fig.add_subplot(2, 1, 2)
        cs = ax.contourf(X2, X3, Z, levels=15, cmap="viridis")
        ax.contour(X2, X3, Z, levels=15, colors="k", linewidths=0.3)
        ax.plot(points["x2"], points["x3"], "k.", ms=1.5, label="design grid")
        fig.colorbar(cs, ax=ax, label=GAIN_LABEL[g])
        ax.set_xlabel("X2 (1/s^2)")
        ax.set_ylabel("X3 (1/(kg m^2))")
        ax.set_title(f"{g} over the X2-X3 domain")
        ax.legend(loc="upper right")
        fig.tight_layout()
        out.save(fig)

    # 3. fit diagnostics
    fig, axes = plt.subplots(len(gains), 1, figsize=A4, squeeze=False)
    fitted = schedule.gains_array(points["x2"], points["x3"])
    for ax, g in zip(axes[:, 0], gains):
        res = points[g].to_numpy() - fitted[("kp", "ki", "kd").index(g)]
        lim = np.max(np.abs(res))
        sc = ax.scatter(points["x2"], points["x3"], c=res, cmap="coolwarm", vmin=-lim, vmax=lim, s=12)
        fig.colorbar(sc, ax=ax, label=f"residual {GAIN_LABEL[g]}")
        f = doc["fit"][g]
        ax.set_title(f"{g}: optimised - surface   R2 {f['r2']:.4f}   RMSE {f['rmse']:.3g}   max {f['max_error']:.3g}")
        ax.set_xlabel("X2 (1/s^2)")
        ax.set_ylabel("X3 (1/(kg m^2))")
    fig.tight_layout()
    out.save(fig)

    # 4. validation between grid points
    if validation is not None:
        v = validation
        fig, axes = plt.subplots(3, 1, figsize=A4)
        for ax, col, label, cmap in ((axes[0], "cost_increase_pct", "cost increase against the point optimum (%)", "magma_r"),
                                     (axes[1], "ms", "Ms of the scheduled gains", "viridis"),
                                     (axes[2], "phase_margin_deg", "phase margin of the scheduled gains (deg)", "viridis")):
            sc = ax.scatter(v["x2"], v["x3"], c=v[col], cmap=cmap, s=6)
            fig.colorbar(sc, ax=ax, label=label)
            ax.set_xlabel("X2 (1/s^2)")
            ax.set_ylabel("X3 (1/(kg m^2))")
            ax.set_title(label)
        worst = v.nlargest(8, "cost_increase_pct")
        axes[0].plot(worst["x2"], worst["x3"], "o", mfc="none", mec="r", ms=9, label="worst 8")
        axes[0].legend(loc="upper right")
        fig.tight_layout()
        out.save(fig)
        fig = plt.figure(figsize=A4)
        ax = fig.add_axes([0.04, 0.5, 0.92, 0.45])
        cols = ["x2", "x3", "kp", "ki", "kd", "kp_opt", "ki_opt", "kd_opt", "cost_increase_pct", "ms", "phase_margin_deg"]
        _table(ax, ["X2", "X3", "kp", "ki", "kd", "kp opt", "ki opt", "kd opt", "cost +%", "Ms", "PM deg"],
               worst[cols].to_numpy().tolist(), f"Worst points of the validation grid ({len(v)} points)", size=6.5)
        out.save(fig)

    # 5. ours against the paper's
    levels = sorted(cfg.grid.x3, reverse=True)
    all_gains = [g for g in ("kp", "ki", "kd") if g in gains or "model" in paper.document["gains"][g]]
    fig, axes = plt.subplots(len(all_gains), 2, figsize=A4, squeeze=False)
    for row, g in enumerate(all_gains):
        k = ("kp", "ki", "kd").index(g)
        for col, (sched, name) in enumerate(((schedule, "ours"), (paper, "paper (as printed)"))):
            ax = axes[row, col]
            for lvl, c in zip(levels, plt.cm.plasma(np.linspace(0, 0.85, len(levels)))):
                half = float(np.interp(lvl, sched.x3_levels, sched.x2_halfwidth))
                x2 = np.linspace(-half, half, 81)
                ax.plot(x2, sched.gains_array(x2, np.full_like(x2, lvl))[k], color=c, label=f"X3 = {lvl:g}")
            ax.set_title(f"{g}, {name}")
            ax.set_xlabel("X2 (1/s^2)")
            ax.set_ylabel(GAIN_LABEL[g])
            if row == 0 and col == 0:
                ax.legend(ncol=2)
    fig.suptitle(f"{cfg.axis}: gains along X2 for each luggage level (paper: angle unit not stated)")
    fig.tight_layout()
    out.save(fig)

    # 6. sensitivity to X1
    if sensitivity is not None:
        s = sensitivity
        fig = plt.figure(figsize=A4)
        ax = fig.add_axes([0.04, 0.35, 0.92, 0.6])
        _table(ax, ["level", "X2", "X1 factor", "X1", "kp", "ki", "kd", "dkp %", "dki %", "dkd %", "cost +%"],
               [[str(int(r.level)), r.x2, r.x1_factor, r.x1, r.kp, r.ki, r.kd, r.dkp_pct, r.dki_pct, r.dkd_pct,
                 r.cost_increase_pct] for r in s.itertuples()],
               "Sensitivity of the optimised gains to X1 (the reason X1 is not a scheduling variable)", size=6.5)
        pert = s[s.x1_factor != 1.0]
        _para(fig, 0.06, 0.33, f"dkp, dki, dkd: change of the optimised gains against X1 factor 1; cost +%: the "
              f"closed-loop cost of keeping the nominal gains on the perturbed plant, against its own optimum. With X1 "
              f"scaled by {sorted(set(pert.x1_factor))}, the optimised gains change by at most "
              f"{pert[['dkp_pct', 'dki_pct', 'dkd_pct']].abs().max().max():.1f} %, and keeping the nominal gains costs at "
              f"most {pert.cost_increase_pct.max():.2f} %.")
        out.save(fig)
    out.close()
    return out.pages


# --------------------------------------------------------------------------------------
# Reproduction report

def reproduction_report(path: Path, table1: dict, table1_series: pd.DataFrame, table2: dict,
                        case_logs: dict) -> int:
    """Figure 3 and Table 1, Figures 9-11 and Table 2 of the paper, reproduced."""
    with plt.rc_context(_RC):
        return _reproduction_report(Path(path), table1, table1_series, table2, case_logs)


def _tilt_panel(ax, t, theta, platform, platform_label: str, title: str):
    """Box tilt against the platform (robot) tilt, in degrees."""
    ax.plot(t, np.degrees(theta), label="box tilt")
    ax.plot(t, np.degrees(platform), "--", label=platform_label)
    ax.set_ylabel("angle (deg)")
    ax.legend()
    ax.set_title(title)


def _reproduction_report(path, t1, series, t2, case_logs) -> int:
    from .reproduce import PAPER_TABLE1

    out = _Pdf(path, "Reproduction of Sim & Jin (2022), Tables 1 and 2")
    # Figure 3
    fig, axes = plt.subplots(4, 1, figsize=A4, sharex=True)
    t = series["time"]
    _tilt_panel(axes[0], t, series["theta"], series["platform"], "robot tilt",
                "Figure 3: section 2.4 simulation (roll, loaded box, fixed PID 1.2 / 0.2 / 0.5)")
    axes[1].plot(t, series["torque"])
    axes[1].set_ylabel("motor torque (N m)")
    for k, ax in enumerate(axes[2:], start=1):
        ax.plot(t, series[f"plain_x{k + 1}"], label="X estimated (least squares)")
        ax.plot(t, series[f"nss_x{k + 1}"], label="X estimated (NSS)")
        ax.axhline(t1["x_loaded"][k], color="k", ls=":", label="X loaded")
        ax.set_ylabel(f"X{k + 1} ({'1/s^2' if k == 1 else '1/(kg m^2)'})")
        ax.legend(loc="right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    out.save(fig)
    # Table 1
    fig = plt.figure(figsize=A4)
    ax = fig.add_axes([0.05, 0.55, 0.9, 0.4])
    rows = [["X_empty", *t1["x_empty"], "", "", "", ""], ["X_loaded", *t1["x_loaded"], "", "", "", ""]]
    for form, label in (("plain", "X_est"), ("nss", "X_est NSS")):
        rows.append([f"{label} ours", *t1[form]["x"], *t1[form]["error_pct"], t1[form]["rmse"]])
        rows.append([f"{label} paper", *PAPER_TABLE1[form]["x"], *PAPER_TABLE1[form]["error_pct"], PAPER_TABLE1[form]["rmse"]])
    rows = [[r[0]] + [v if isinstance(v, str) else f"{v + 0.0:.3f}" if abs(v) > 1e-6 or v == 0 else f"{v:.3e}" for v in r[1:]]  # + 0.0: no "-0.000"
            for r in rows]
    _table(ax, ["", "X1", "X2", "X3", "err X1 %", "err X2 %", "err X3 %", "RMS error"], rows,
           f"Table 1: estimator check, values at t = {t1['time_s']:g} s (ours beside the paper's)")
    _para(fig, 0.05, 0.5, "The printed plain error rates 31.960 and 399.427 % are not reached at one instant of the "
          "simulation: 31.960 holds until t = 218.08 s, 399.427 only from t = 219.06 s.")
    out.save(fig)
    # Figures 9-11
    for axis in ("pitch", "roll"):
        for case, log in case_logs.get(axis, {}).items():
            fig, axes = plt.subplots(4, 1, figsize=A4, sharex=True)
            t = log["time"]
            _tilt_panel(axes[0], t, log["theta"], log["platform"], "platform tilt",
                        f"{axis}, {case}: adaptive controller with our surfaces")
            axes[1].plot(t, log["theta_ddot"], label="theta'' real")
            axes[1].plot(t, log["theta_ddot_model"], "--", label="theta'' estimated (N^T X)")
            axes[1].set_ylabel("acceleration (rad/s^2)")
            axes[1].legend()
            for g in ("kp", "ki", "kd"):
                axes[2].plot(t, log[g], label=g)
            axes[2].set_ylabel("scheduled gains (SI)")
            axes[2].set_yscale("log")
            axes[2].legend(ncol=3)
            axes[3].plot(t, log["torque"])
            axes[3].set_ylabel("motor torque (N m)")
            axes[3].set_xlabel("time (s)")
            fig.tight_layout()
            out.save(fig)
    # Table 2
    fig = plt.figure(figsize=A4)
    ax = fig.add_axes([0.05, 0.3, 0.9, 0.65])
    _table(ax, ["axis", "case", "controller", "overshoot (deg)", "settling (s)", "ISE (rad^2 s)"],
           [[r["axis"], r["case"], r["controller"], r["overshoot_deg"], r["settling_s"], r["ise"]] for r in t2["rows"]],
           "Table 2: platform experiments in simulation (paper envelope: overshoot <= 2 deg, settling <= 2.45 s)",
           size=6.5)
    d = t2["definitions"]["pitch"]
    _para(fig, 0.05, 0.27, "ISE adaptive / oracle: " + ", ".join(f"{q['axis']} {q['case']} {q['ise_adaptive_over_oracle']:.2f}"
                                                               for q in t2["ise_ratio"]))
    _para(fig, 0.05, 0.21, f"Platform: {d['ramp_s']:g} s quintic ramps, {d['hold_s']:g} s hold, after {d['settle_before_s']:g} s "
          f"settling with the luggage loaded. Band: {d['band']}. Settling: {d['settling']}. Oracle: gains optimised by the "
          f"design NLP for the case's true plant; fixed: the paper's 1.2 / 0.2 / 0.5.")
    out.save(fig)
    out.close()
    return out.pages
