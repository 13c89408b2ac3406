"""reports/reproduction.pdf: the paper's Figure 3 and Table 1, Figures 9-11 and Table 2, reproduced."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..artefacts import SURFACES  # noqa: E402
from ..config import GAIN_NAMES  # noqa: E402
from ..runtime.contract import AXES
from .calibration import calibration_pages, calibration_summary, calibration_text
from .coupled import coupled_page
from .pdf import A4, GAIN_LABEL, MIN_FONT_PT, RC, Pdf, mark_rows, para, pid_text, table, table_bottom
from .plots import table2_overshoot

TABLE1_AXIS = "roll"
"""The axis of the paper's section 2.4 simulation (Figure 3, Table 1): the loaded box on the roll axis."""
X_AGREES = 1e-3
"""Our X estimates reproduce the paper's when each is within this share of the printed value."""


def reproduction_report(path: Path, table1: dict, table1_series: pd.DataFrame, table2: dict,
                        case_logs: dict, coupled: dict | None = None, surfaces: Path = SURFACES,
                        calibration=None) -> int:
    """A title and summary page, Figure 3 and Table 1, Figures 9-11 and Table 2 of the paper, reproduced;
    with ``calibration`` (:class:`design.studies.calibration.CalibrationResult`) the plant fitted to the paper's
    Table 2, with ``coupled`` (reports/coupled.json) the check of the decoupling assumption on the 2-DOF gimbal.
    ``surfaces``: where our and the paper's surfaces are (their gains compared on the summary)."""
    with plt.rc_context(RC):
        out = Pdf(Path(path), "Reproduction of Sim & Jin (2022), Tables 1 and 2")
        anchor = anchoring(table1, table2, Path(surfaces), calibration)
        _summary_page(out, table1, table2, anchor, sum(len(v) for v in case_logs.values()), coupled is not None)
        _figure3_page(out, table1, table1_series, anchor)
        _table1_page(out, table1, table1_series, anchor)
        for axis in AXES:
            for case, log in case_logs.get(axis, {}).items():
                row = next((q for q in table2.rows if q["axis"] == axis and q["case"] == case
                            and q["controller"] == "adaptive" and q.get("sensors", "exact") == "exact"), None)
                _case_page(out, axis, case, log, row)
        _table2_page(out, table2, anchor)
        if calibration is not None:
            calibration_pages(out, calibration)
        if coupled is not None:
            coupled_page(out, coupled)
        out.close()
    return out.pages


def anchoring(t1: dict, t2, surfaces: Path = SURFACES, calibration=None) -> dict:
    """What ties the simulated plant to the paper's, measured: per axis the paper's controller (its surfaces
    and estimator) and its fixed PID on this plant (cases inside the envelope, the worst case against the
    paper's measurement there), our Ki over the paper's (median and range over the domain, None without the
    surface files), where Table 1's loaded box lies against the design grid of its axis and, with
    ``calibration`` (:class:`design.studies.calibration.CalibrationResult`), how close the plant fitted to the
    paper's Table 2 comes (:func:`design.pages.calibration.calibration_summary`)."""
    from ..config import load_axis
    from ..runtime.schedule import GainSchedule

    env, out = t2.envelope, {"axes": {}}
    for axis in dict.fromkeys(r["axis"] for r in t2.rows):
        entry = {}
        for controller in ("paper", "adaptive-paper-estimator", "fixed"):
            rows = [r for r in t2.rows if r["axis"] == axis and r["controller"] == controller
                    and r.get("sensors", "exact") == "exact"]
            if not rows:
                continue
            worst = max(rows, key=lambda r: r["overshoot_deg"])
            entry[controller] = {"cases": len(rows), "inside": sum(_inside(r, env) for r in rows),
                                 "worst_case": worst["case"], "worst_deg": worst["overshoot_deg"],
                                 "paper_deg": t2.paper.get(axis, {}).get(worst["case"], {}).get("overshoot_deg")}
        ki = GAIN_NAMES.index("ki")
        try:
            ours = GainSchedule.load(Path(surfaces) / f"{axis}.json")
            paper = GainSchedule.load(Path(surfaces) / "paper" / f"{axis}.json")
            x2, x3 = ours.domain.samples(2)
            ratio = ours.gains_array(x2, x3)[ki] / paper.gains_array(x2, x3)[ki]
            entry["ki_ratio"] = (float(np.median(ratio)), float(ratio.min()), float(ratio.max()))
        except (OSError, KeyError, ValueError):
            entry["ki_ratio"] = None
        out["axes"][axis] = entry
    grid = load_axis(TABLE1_AXIS).grid.x3
    out["table1_x3"], out["grid_x3"] = float(t1["x_loaded"][2]), (float(min(grid)), float(max(grid)))
    out["table1_inside"] = out["grid_x3"][0] <= out["table1_x3"] <= out["grid_x3"][1]
    out["calibration"] = calibration_summary(calibration) if calibration is not None else None
    return out


def _inside(row: dict, env: dict) -> bool:
    """Inside the paper's envelope: overshoot and settling (a run that never settled is outside)."""
    return (row["overshoot_deg"] <= env["overshoot_deg"] and row.get("settled", True)
            and row["settling_s"] <= env["settling_s"])


def anchoring_text(a: dict) -> str:
    """The plant is not anchored to hardware, in measured numbers."""
    parts = []
    for axis, e in a["axes"].items():
        p = e.get("paper")
        if p:
            parts.append(f"{axis}: inside the envelope in {p['inside']} of {p['cases']} cases, {p['worst_deg']:.2f} "
                         f"deg in {p['worst_case']}" + (f" where the paper measured {p['paper_deg']:.2f} deg"
                                                        if p["paper_deg"] is not None else ""))
    ki = [f"{e['ki_ratio'][0]:.0f} ({axis})" for axis, e in a["axes"].items() if e.get("ki_ratio")]
    return ("Not anchored to hardware. The plant simulated here is this toolchain's model (its torque limit, lag, "
            "filters and X1 are the configuration's assumptions); nothing in this report was compared with a "
            "measurement on the robot. The paper's own controller (its surfaces and estimator) fails on this plant: "
            + "; ".join(parts) + "."
            + (f" The gains optimal on this plant have Ki {' and '.join(ki)} times the paper's surfaces' (median over "
               "the domain)." if ki else "")
            + " So the paper's plant (or the unit of its gains) is not this one."
            + (" " + calibration_text(a["calibration"]) if a.get("calibration") else "")
            + " What agrees with the paper below, "
            "the adaptive runs inside its envelope, is a property of the simulated loop: it says nothing about the "
            "gains on the hardware, which must be measured on the robot before the gains ship.")


def outside_grid_text(a: dict) -> str:
    """Where Table 1's loaded box lies against the design grid of its axis."""
    where = "inside" if a["table1_inside"] else "OUTSIDE"
    return (f"The loaded box of Table 1 has X3 = {a['table1_x3']:.1f} 1/(kg m^2): {where} {TABLE1_AXIS}'s design grid "
            f"(X3 {a['grid_x3'][0]:.2f} to {a['grid_x3'][1]:.2f})" + ("" if a["table1_inside"] else
            ": this case checks the estimator, not the schedule, which never sees a box this heavy") + ".")


def summary_rows(t1: dict, t2, a: dict) -> list[list[str]]:
    """The summary's rows: what, ours, the paper's, the verdict; computed from Table 1, Table 2 and ``a``
    (:func:`anchoring`)."""
    from ..studies.table1 import PAPER_TABLE1
    from ..studies.table2 import settling_text

    rows, env = [], t2.envelope
    fmt = lambda v: " / ".join(f"{x + 0.0:.3f}" for x in v)  # noqa: E731
    for form, name in (("plain", "least sq."), ("nss", "NSS")):
        ours, paper = np.asarray(t1[form]["x"]), np.asarray(PAPER_TABLE1[form]["x"])
        off = float(np.max(np.abs(ours - paper) / np.maximum(np.abs(paper), 1e-12)))
        verdict = "reproduced" if off <= X_AGREES else f"NOT reproduced ({100 * off:.2g} % off)"
        rows.append([f"Table 1: X_est {name}, X1 / X2 / X3", fmt(ours), fmt(paper), verdict])
        rows.append([f"Table 1: error of X_est {name} (%)", fmt(t1[form]["error_pct"]),
                     fmt(PAPER_TABLE1[form]["error_pct"]), verdict])
    grid = f"{a['grid_x3'][0]:.2f}-{a['grid_x3'][1]:.2f}"
    rows.append([f"Table 1: loaded box's X3, {TABLE1_AXIS}'s grid", f"{a['table1_x3']:.1f}", "-",
                 f"inside the grid ({grid})" if a["table1_inside"] else f"OUTSIDE the grid ({grid})"])
    for q in (q for q in t2.rows if q["controller"] == "adaptive" and q.get("sensors", "exact") == "exact"):
        p = t2.paper.get(q["axis"], {}).get(q["case"])
        rows.append([f"Table 2 {q['axis']} {q['case']} (deg / s)", f"{q['overshoot_deg']:.2f} / {settling_text(q)}",
                     "-" if p is None else f"{p['overshoot_deg']:.2f} / {p['settling_s']:.2f}",
                     "inside the envelope, as the paper's" if _inside(q, env) else "OUTSIDE the envelope"])
    for axis, e in a["axes"].items():
        for key, name in (("paper", "paper's controller"),
                          ("adaptive-paper-estimator", "paper's estimator"), ("fixed", "fixed PID")):
            c = e.get(key)
            if c:
                bad = key == "paper" and c["inside"] < c["cases"]
                verdict = (f"NOT reproduced: {c['inside']} of {c['cases']} inside" if bad else
                           f"OUTSIDE in {c['cases'] - c['inside']} of {c['cases']} cases" if c["inside"] < c["cases"]
                           else f"inside in all {c['cases']} cases")
                rows.append([f"Table 2 {axis}, {name}: worst", f"{c['worst_deg']:.2f} deg ({c['worst_case']})",
                             "-" if c["paper_deg"] is None or key != "paper" else f"{c['paper_deg']:.2f} deg", verdict])
        cal = (a.get("calibration") or {}).get("axes", {}).get(axis)
        if cal:
            verdict = "reproduced" if cal["within"] == cal["figures"] else "NOT reproduced: " + ", ".join(cal["off"])
            rows.append([f"Table 2 {axis}, paper's controller, calibrated plant",
                         f"{cal['within']} of {cal['figures']} figures within the tolerance", "-", verdict])
        if e.get("ki_ratio"):
            rows.append([f"Gains {axis}: our Ki / the paper's", f"{e['ki_ratio'][0]:.3g} ({e['ki_ratio'][1]:.3g}-"
                         f"{e['ki_ratio'][2]:.3g})", "1", "plant not the paper's"])
    return rows


def _summary_page(out: Pdf, t1: dict, t2, a: dict, cases: int, coupled: bool) -> None:
    """Page 1: the title, what the report reproduces, the reproduced figures beside the paper's with a
    verdict on each, and what the plant is (and is not) anchored to (``cases``: the case pages that follow
    Table 1's)."""
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, "Reproduction of Sim & Jin (2022)", fontsize=16, weight="bold", va="top")
    fig.text(0.06, 0.945, "Appl. Sci. 12, 9214: adaptive PID gains for the gimbal of a stair-climbing delivery robot",
             fontsize=9, va="top")
    para(fig, 0.06, 0.922, "What this report reproduces in simulation: the paper's section 2.4 (Figure 3 and Table 1, "
         "pages 2-3): the roll axis with the loaded box under the paper's fixed PID and the estimates of X with the "
         "paper's two estimators; and its Table 2 (Figures 9-11: "
         + (f"pages 4-{3 + cases}, " if cases else "") + f"the table: page {4 + cases}): the platform experiments on "
         "both axes, our surfaces with the identifying estimator beside the paper's controller, its fixed PID and "
         "the oracle" + (f", then the check of the decoupling assumption on the coupled 2-DOF gimbal (pages "
                         f"{5 + cases}-{6 + cases})" if coupled else "") + ". Table 2 in the paper was measured on "
         "the hardware; here every figure is the simulation's.", size=8, width=125)
    rows = summary_rows(t1, t2, a)
    t = table(fig.add_axes([0.03, 0.2, 0.94, 0.63]), ["reproduced figure", "ours", "paper", "verdict"],
              rows, "Summary: reproduced against the paper's figures", size=MIN_FONT_PT,
              widths=[0.3, 0.2, 0.2, 0.3], title_size=9)
    mark_rows(t, [k for k, r in enumerate(rows) if "NOT" in r[3] or "OUTSIDE" in r[3]], 4)
    y = table_bottom(fig, t) - 0.012
    para(fig, 0.06, y, f"Verdicts: X estimates reproduced when each is within {100 * X_AGREES:g} % of the printed "
         "value; Table 2 against the paper's envelope (every overshoot <= "
         f"{t2.envelope['overshoot_deg']:g} deg and settling <= {t2.envelope['settling_s']:g} s, its section 4), "
         "the only claim of a measurement a simulation can check. Red rows: not reproduced, or outside. Settling "
         "'none': the box never left the band; 'not settled': not back in it when the run ended. Paper's "
         "controller: its surfaces and estimator; paper's estimator: our surfaces with it; "
         f"fixed PID: its {pid_text()}; Ki ratio: median (range) over "
         "the domain.", size=MIN_FONT_PT + 0.5, width=130)
    text = anchoring_text(a) + " " + outside_grid_text(a)
    para(fig, 0.06, y - 0.065, text, size=8, width=122)
    below = y - 0.075 - 0.0116 * len(textwrap.wrap(text, 122))
    if below > 0.16:  # the overshoots per case beside the paper's measurement, as the axis reports draw them
        axes_ = list(dict.fromkeys(r["axis"] for r in t2.rows))
        for k, axis in enumerate(axes_):
            ax = fig.add_axes([0.08 + k * 0.47, 0.09, 0.4, below - 0.12])
            table2_overshoot(t2, axis, ax)
            handles, labels = ax.get_legend_handles_labels()
            ax.get_legend().remove()
        fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=MIN_FONT_PT, bbox_to_anchor=(0.5, 0.0))
    out.save(fig)


def _tilt_panel(ax, t, theta, platform, platform_label: str, title: str):
    """Box tilt (left axis, scaled to its own range) against the platform (robot) tilt (right axis), in degrees:
    a box tilt of a degree stays readable beside a platform tilt of 20."""
    box = np.degrees(np.asarray(theta, dtype=float))
    ax.plot(t, box, color="C0", label="box tilt (left axis)")
    lo, hi = float(np.min(box)), float(np.max(box))
    span = max(hi - lo, 0.1)
    ax.set_ylim(lo - 0.1 * span, hi + 0.1 * span)
    ax.set_ylabel("box tilt (deg)", color="C0")
    right = ax.twinx()
    right.plot(t, np.degrees(platform), "--", color="C1", label=platform_label + " (right axis)")
    right.set_ylabel(f"{platform_label} (deg)", color="C1")
    handles = ax.get_legend_handles_labels()[0] + right.get_legend_handles_labels()[0]
    ax.legend(handles, [h.get_label() for h in handles], loc="right", fontsize=MIN_FONT_PT)
    ax.set_title(title)


def _figure3_page(out: Pdf, t1: dict, series: pd.DataFrame, anchor: dict | None = None) -> None:
    fig, axes = plt.subplots(4, 1, figsize=A4, sharex=True)
    t = series["time"].to_numpy()
    _tilt_panel(axes[0], t, series["theta"], series["platform"], "robot tilt",
                f"Figure 3: section 2.4 simulation (roll, loaded box, fixed PID {pid_text()})")
    axes[1].plot(t, series["torque"])
    axes[1].set_ylabel("motor torque (N m)")
    for k, ax in enumerate(axes[2:], start=1):
        _estimate_panel(ax, t, series, k, t1["x_loaded"][k])
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    para(fig, 0.06, 0.085, "The paper's section 2.4: the loaded box on the roll axis under the fixed PID (Kp N m/rad, "
         "Ki N m/(rad s), Kd N m s/rad), the robot stepping 15 deg. X estimated from every sample with the empty "
         "box's X as the prior: least squares (paper eq. 8) and with the null-space refinement (NSS, eq. 9-15). "
         "One sample has one equation for three unknowns: least squares corrects the prior along the sample's "
         "regressor and stays wrong, the null-space refinement corrects it along its weights, towards the loaded X "
         "(Table 1, next page); at full scale the NSS curve (orange, squares) runs on the true line (black dashes): "
         "the insets magnify the band around the true X. "
         + (outside_grid_text(anchor) if anchor else ""), size=7.5, width=130)
    out.save(fig)


def _estimate_panel(ax, t: np.ndarray, series: pd.DataFrame, k: int, true: float) -> None:
    """X(k+1) estimated by both forms against the loaded X, with an inset magnifying the NSS estimate
    around the true value (at full scale the two lie on each other)."""
    plain, nss = series[f"plain_x{k + 1}"].to_numpy(), series[f"nss_x{k + 1}"].to_numpy()
    every = max(len(t) // 25, 1)
    unit = "1/s^2" if k == 1 else "1/(kg m^2)"
    ax.plot(t, plain, color="C0", label="X estimated (least squares)")
    ax.plot(t, nss, color="C1", lw=2.2, marker="s", ms=3.5, markevery=every, label="X estimated (NSS)")
    ax.axhline(true, color="k", ls=(0, (4, 3)), lw=1.0, zorder=5, label="X loaded (true)")
    ax.set_ylabel(f"X{k + 1} ({unit})")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))  # the reference line off the spines
    ax.legend(loc="center right", fontsize=MIN_FONT_PT)
    late = t >= t[0] + 0.1 * (t[-1] - t[0])
    off = float(np.max(np.abs(nss[late] - true))) if late.any() else 0.0
    half = max(1.5 * off, 1e-3 * max(abs(true), 1e-9))
    inset = ax.inset_axes([0.28, 0.3, 0.34, 0.33])  # between the two estimates, which part after the step
    inset.plot(t, nss, color="C1", lw=1.4, label="NSS")
    inset.axhline(true, color="k", ls=(0, (4, 3)), lw=1.0, label="true")
    inset.set_ylim(true - half, true + half)
    inset.set_xlim(t[0], t[-1])
    inset.tick_params(labelsize=MIN_FONT_PT)
    end = 100 * abs(nss[-1] - true) / max(abs(true), 1e-12)
    inset.set_title(f"zoom: true X{k + 1} +- {half:.2g} {unit}; NSS ends {end:.2g} % off", fontsize=MIN_FONT_PT)


def _table1_page(out: Pdf, t1: dict, series: pd.DataFrame | None = None, anchor: dict | None = None) -> None:
    from ..studies.table1 import PAPER_TABLE1

    fig = plt.figure(figsize=A4)
    rows = [["X_empty", *t1["x_empty"], "", "", "", ""], ["X_loaded", *t1["x_loaded"], "", "", "", ""]]
    for form, label in (("plain", "X_est"), ("nss", "X_est NSS")):
        rows.append([f"{label} ours", *t1[form]["x"], *t1[form]["error_pct"], t1[form]["rmse"]])
        rows.append([f"{label} paper", *PAPER_TABLE1[form]["x"], *PAPER_TABLE1[form]["error_pct"],
                     PAPER_TABLE1[form]["rmse"]])
    cell = lambda v: v if isinstance(v, str) else f"{v + 0.0:.3f}" if abs(v) > 1e-6 or v == 0 else f"{v:.3e}"  # noqa: E731
    rows = [[r[0]] + [cell(v) for v in r[1:]] for r in rows]  # + 0.0: no "-0.000"
    table(fig.add_axes([0.05, 0.7, 0.9, 0.25]), ["X", "X1\n(1/s^2)", "X2\n(1/s^2)", "X3\n(1/(kg m^2))", "err X1\n(%)",
                                                 "err X2\n(%)", "err X3\n(%)", "RMS error\n(rad/s^2)"],
           rows, f"Table 1: estimator check, values at t = {t1['time_s']:g} s (ours beside the paper's)")
    para(fig, 0.05, 0.78, "X_est: least squares (paper eq. 8); X_est NSS: with the null-space refinement (eq. 9-15). "
          "RMS error: the root mean square over the run of theta'' - N^T X_est, the measured acceleration against the "
          "model at each sample's estimate (the paper's column). Both forms fit each sample exactly (one equation, "
          "three unknowns), so the RMS error cannot tell them apart; they correct the prior in different directions: "
          "least squares along the sample's regressor N (the smallest correction), the null-space form along its "
          "weights w (1.5, 0.5, 6), which here points towards the loaded X. Error %: |X_est - X_loaded| / "
          "|X_loaded|. The printed plain error rates 31.960 and 399.427 % are not reached at one instant of the "
          "simulation: 31.960 holds until t = 218.08 s, 399.427 only from t = 219.06 s. "
          + (outside_grid_text(anchor) if anchor else ""))
    if series is not None:
        _figure3_transient(fig, t1, series)
    out.save(fig)


def _figure3_transient(fig, t1: dict, series: pd.DataFrame, until: float = 10.0) -> None:
    """Figure 3's first seconds, where the 0-220 s page compresses the step's transient."""
    t = series["time"].to_numpy()
    w = t <= until
    fig.text(0.05, 0.525, f"Figure 3, the first {until:g} s (the robot's step at t = 0; the previous page shows "
             "the whole 220 s run)", fontsize=9, va="top")
    panels = [fig.add_axes([0.1 + 0.46 * (k % 2), 0.30 - 0.245 * (k // 2), 0.35, 0.17]) for k in range(4)]
    panels[0].plot(t[w], np.degrees(series["theta"].to_numpy()[w]), label="box tilt")
    panels[0].set(ylabel="box tilt (deg)", title="box tilt")
    panels[1].plot(t[w], series["torque"].to_numpy()[w])
    panels[1].set(ylabel="motor torque (N m)", title="motor torque")
    for ax, k in zip(panels[2:], (1, 2)):
        ax.plot(t[w], series[f"plain_x{k + 1}"].to_numpy()[w], label="least squares")
        ax.plot(t[w], series[f"nss_x{k + 1}"].to_numpy()[w], lw=2.2, marker="s", ms=3, markevery=max(w.sum() // 20, 1),
                label="NSS")
        ax.axhline(t1["x_loaded"][k], color="k", ls=(0, (4, 3)), lw=1.0, zorder=5, label="loaded (true)")
        ax.set(ylabel=f"X{k + 1} ({'1/s^2' if k == 1 else '1/(kg m^2)'})", title=f"X{k + 1} estimated")
        ax.legend(fontsize=MIN_FONT_PT)
    for ax in panels:
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)


def _case_page(out: Pdf, axis: str, case: str, log: pd.DataFrame, row: dict | None = None) -> None:
    """One case of Table 2 with the adaptive controller (exact sensors): tilt, the box's
    acceleration against the models at the estimated X, the scheduled gains, the torque."""
    from ..config import load_axis
    from ..model.plant import box_acceleration
    from ..studies.table2 import settling_text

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
    axes[1].legend(loc="lower left", bbox_to_anchor=(0.12, 0.02), fontsize=MIN_FONT_PT, framealpha=0.9)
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
    para(fig, 0.06, 0.065, caption, size=7.5, width=130)
    out.save(fig)


def _table2_page(out: Pdf, t2: dict, anchor: dict | None = None) -> None:
    """Table 2, both axes on one page: every controller and the paper's measured values per case; with
    ``anchor`` (:func:`anchoring`) what the paper's controller on this plant says about the plant."""
    from ..studies.table2 import settling_text

    env = t2.envelope
    axes_ = list(dict.fromkeys(r["axis"] for r in t2.rows))
    fig = plt.figure(figsize=A4)
    top = 0.965
    platform = []
    for axis in axes_:
        rows, cases = [], list(dict.fromkeys(r["case"] for r in t2.rows if r["axis"] == axis))
        for case in cases:
            for r in (q for q in t2.rows if q["axis"] == axis and q["case"] == case):
                rows.append([case, r["controller"] + (", noisy" if r.get("sensors") == "noisy" else ""),
                             f"{r['overshoot_deg']:.2f}", settling_text(r), f"{r['ise']:.3e}"])
            p = t2.paper.get(axis, {}).get(case)
            if p is not None:
                rows.append([case, "paper, measured", f"{p['overshoot_deg']:.2f}", f"{p['settling_s']:.2f}", "-"])
        ratios = ", ".join(f"{q['case']} {q['ise_adaptive_over_oracle']:.2f}" for q in t2.ise_ratio
                           if q["axis"] == axis)
        t = table(fig.add_axes([0.05, top - 0.4, 0.9, 0.37]),
              ["case", "controller", "overshoot (deg)", "settling (s)", "ISE (rad^2 s)"], rows,
              f"Table 2, {axis}: platform experiments in simulation (paper envelope: overshoot <= "
              f"{env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s)\nISE adaptive / oracle: {ratios}",
              size=MIN_FONT_PT, row_scale=1.0)
        top = table_bottom(fig, t) - 0.015  # the next table under this one, however long
        d = t2.definitions[axis]
        platform.append(f"{axis}: {d['ramp_s']:g} s quintic ramps, {d['hold_s']:g} s hold, after "
                        f"{d['settle_before_s']:g} s settling with the luggage loaded; band {d['band']}; settling "
                        f"{d['settling']}")
    if anchor:
        para(fig, 0.05, top, anchoring_text(anchor), size=7.5, width=130)
        top -= 0.0108 * len(textwrap.wrap(anchoring_text(anchor), 130)) + 0.01
    para(fig, 0.05, min(top, 0.095), "Platform: " + "; ".join(platform) + ". 'none': the box never left the band; 'not "
          "settled': not back in it when the run ended. Controllers: adaptive: our surfaces with the identifying "
          "estimator (the product), exact sensors or, 'noisy', IMU angle 0.05 deg and gyro 0.25 deg/s with no "
          "measured acceleration; adaptive-paper-estimator: our surfaces with the paper's estimator; paper: the "
          f"paper's surfaces and estimator; fixed: the paper's fixed PID {pid_text()}; oracle: gains optimised by the "
          "design NLP for the case's true plant; paper, measured: the paper's Table 2 on the hardware.", size=7,
          width=140)
    out.save(fig)
