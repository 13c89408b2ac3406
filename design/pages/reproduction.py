"""reports/reproduction.pdf: the paper's Figure 3 and Table 1, Figures 9-11 and Table 2, reproduced."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..config import GAIN_NAMES  # noqa: E402
from ..runtime.contract import AXES
from .coupled import coupled_page
from .pdf import A4, GAIN_LABEL, RC, Pdf, para, pid_text, table


def reproduction_report(path: Path, table1: dict, table1_series: pd.DataFrame, table2: dict,
                        case_logs: dict, coupled: dict | None = None) -> int:
    """Figure 3 and Table 1, Figures 9-11 and Table 2 of the paper, reproduced; with ``coupled``
    (reports/coupled.json) the check of the decoupling assumption on the 2-DOF gimbal."""
    with plt.rc_context(RC):
        out = Pdf(Path(path), "Reproduction of Sim & Jin (2022), Tables 1 and 2")
        _figure3_page(out, table1, table1_series)
        _table1_page(out, table1, table1_series)
        for axis in AXES:
            for case, log in case_logs.get(axis, {}).items():
                row = next((q for q in table2.rows if q["axis"] == axis and q["case"] == case
                            and q["controller"] == "adaptive" and q.get("sensors", "exact") == "exact"), None)
                _case_page(out, axis, case, log, row)
        _table2_page(out, table2)
        if coupled is not None:
            coupled_page(out, coupled)
        out.close()
    return out.pages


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
    ax.legend(handles, [h.get_label() for h in handles], loc="right", fontsize=6.5)
    ax.set_title(title)


def _figure3_page(out: Pdf, t1: dict, series: pd.DataFrame) -> None:
    fig, axes = plt.subplots(4, 1, figsize=A4, sharex=True)
    t = series["time"]
    _tilt_panel(axes[0], t, series["theta"], series["platform"], "robot tilt",
                f"Figure 3: section 2.4 simulation (roll, loaded box, fixed PID {pid_text()})")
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
    para(fig, 0.06, 0.07, "The paper's section 2.4: the loaded box on the roll axis under the fixed PID (Kp N m/rad, "
          "Ki N m/(rad s), Kd N m s/rad), the robot stepping 15 deg. X estimated from every sample with the empty "
          "box's X as the prior: least squares (paper eq. 8) and with the null-space refinement (NSS, eq. 9-15). "
          "One sample has one equation for three unknowns: least squares corrects the prior along the sample's "
          "regressor and stays wrong, the null-space refinement corrects it along its weights, towards the loaded X "
          "(Table 1, next page).", size=7.5, width=130)
    out.save(fig)


def _table1_page(out: Pdf, t1: dict, series: pd.DataFrame | None = None) -> None:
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
          "simulation: 31.960 holds until t = 218.08 s, 399.427 only from t = 219.06 s.")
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
        ax.plot(t[w], series[f"nss_x{k + 1}"].to_numpy()[w], label="NSS")
        ax.axhline(t1["x_loaded"][k], color="k", ls=(0, (4, 3)), lw=1.0, label="loaded (true)")
        ax.set(ylabel=f"X{k + 1} ({'1/s^2' if k == 1 else '1/(kg m^2)'})", title=f"X{k + 1} estimated")
        ax.legend(fontsize=6)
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
    para(fig, 0.06, 0.065, caption, size=7.5, width=130)
    out.save(fig)


def _table2_page(out: Pdf, t2: dict) -> None:
    """Table 2, both axes on one page: every controller and the paper's measured values per case."""
    from ..studies.table2 import settling_text

    env = t2.envelope
    axes_ = list(dict.fromkeys(r["axis"] for r in t2.rows))
    fig = plt.figure(figsize=A4)
    height = 0.86 / max(len(axes_), 1)
    platform = []
    for k, axis in enumerate(axes_):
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
        top = 0.965 - k * height
        table(fig.add_axes([0.05, top - height + 0.02, 0.9, height - 0.04]),
              ["case", "controller", "overshoot (deg)", "settling (s)", "ISE (rad^2 s)"], rows,
              f"Table 2, {axis}: platform experiments in simulation (paper envelope: overshoot <= "
              f"{env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s)\nISE adaptive / oracle: {ratios}",
              size=6.5, row_scale=1.15)
        d = t2.definitions[axis]
        platform.append(f"{axis}: {d['ramp_s']:g} s quintic ramps, {d['hold_s']:g} s hold, after "
                        f"{d['settle_before_s']:g} s settling with the luggage loaded; band {d['band']}; settling "
                        f"{d['settling']}")
    para(fig, 0.05, 0.095, "Platform: " + "; ".join(platform) + ". 'none': the box never left the band; 'not "
          "settled': not back in it when the run ended. Controllers: adaptive: our surfaces with the identifying "
          "estimator (the product), exact sensors or, 'noisy', IMU angle 0.05 deg and gyro 0.25 deg/s with no "
          "measured acceleration; adaptive-paper-estimator: our surfaces with the paper's estimator; paper: the "
          f"paper's surfaces and estimator; fixed: the paper's fixed PID {pid_text()}; oracle: gains optimised by the "
          "design NLP for the case's true plant; paper, measured: the paper's Table 2 on the hardware.", size=7,
          width=140)
    out.save(fig)
