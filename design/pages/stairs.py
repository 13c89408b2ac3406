"""The service-runs page of an axis report: the Monte Carlo's stair profile and its luggage change
mid-climb (reports/montecarlo.json), each figure with the definition and the limit the sign-off
scores it by (design/studies/signoff.py)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fit.paper import TABLE2_ENVELOPE  # noqa: E402
from ..studies.capacity import climbed_peaks  # noqa: E402
from .inputs import AxisInputs
from .pdf import A4, Pdf, mark_rows, para, table

SENSOR_STYLE = {"exact": {"color": "tab:blue"}, "noisy": {"color": "tab:orange"}}
"""One colour per sensor set, on every panel of the page."""
FONT = 7.5
"""The page's panel titles and labels (pt); ticks and legends 7."""


def service_figures(mc) -> dict:
    """Per (test, sensors) the per-box figures the page plots and the statistic the sign-off scores of
    each, computed from the Monte Carlo's per-run figures (``test`` "stairs" or "load-change")."""
    out = {}
    for test in ("stairs", "load-change"):
        for sensors in SENSOR_STYLE:
            run = mc.figures(test, sensors)
            f = {"peak_deg": np.asarray(run["overshoot_deg"], dtype=float),
                 "at_limit_pct": 100 * np.asarray(run["torque_limit_share"], dtype=float)}
            f["peak_max_deg"] = float(f["peak_deg"].max())
            f["at_limit_max_pct"] = float(f["at_limit_pct"].max())
            f["boxes_at_limit_pct"] = 100 * float(np.mean(f["at_limit_pct"] > 0))
            if test == "stairs":
                f["x3_motion_pct"] = 100 * np.abs(np.asarray(run["x3_error_end_of_motion"], dtype=float))
                f["x3_motion_p95_pct"] = float(np.percentile(f["x3_motion_pct"], 95))
            else:
                f["settle_s"] = np.asarray(run["x3_settle_s"], dtype=float)
                f["settle_p95_s"] = float(np.percentile(f["settle_s"], 95))
                f["settle_max_s"] = float(f["settle_s"].max())
            out[test, sensors] = f
    return out


def _limit(ax, value: float, label: str, vertical: bool = True, color: str = "r") -> None:
    (ax.axvline if vertical else ax.axhline)(value, color=color, ls=":", lw=1.2, label=label)


def _peak_panel(ax, figs: dict, test: str, what: str) -> None:
    """Histogram of the peak tilt of ``test``, exact and noisy, with the envelope's limit."""
    env = TABLE2_ENVELOPE["overshoot_deg"]
    top = max(env, max(figs[test, s]["peak_max_deg"] for s in SENSOR_STYLE))
    bins = np.linspace(0, np.ceil(10 * top * 1.02) / 10, 41)
    for sensors, style in SENSOR_STYLE.items():
        f = figs[test, sensors]
        ax.hist(f["peak_deg"], bins, histtype="step", lw=1.3, **style,
                label=f"{sensors}: max {f['peak_max_deg']:.2f} deg")
    _limit(ax, env, f"limit: max <= {env:g} deg")
    ax.set_ylim(0, 1.5 * ax.get_ylim()[1])  # the legend above the bars
    ax.set_xlabel("peak tilt |theta| max (deg)", fontsize=FONT)
    ax.set_ylabel("boxes", fontsize=FONT)
    ax.set_title(f"{what}: peak tilt of the box", fontsize=FONT, loc="left")
    ax.legend(loc="upper left", fontsize=7)


def _cdf(ax, values, label: str, style: dict) -> None:
    v = np.sort(values)
    ax.step(v, 100 * np.arange(1, len(v) + 1) / len(v), where="post", lw=1.3, label=label, **style)


def _x3_panel(ax, figs: dict) -> None:
    """The stairs' X3 error at the end of the first motion, as the share of boxes below each
    error, with P95 and the sensor sets' limits."""
    from ..studies.signoff import X3_ERROR_LIMITS

    for sensors, style in SENSOR_STYLE.items():
        f, limit = figs["stairs", sensors], 100 * X3_ERROR_LIMITS[sensors]
        _cdf(ax, f["x3_motion_pct"], f"{sensors}: P95 {f['x3_motion_p95_pct']:.1f} % (limit {limit:g} %)", style)
        _limit(ax, limit, None, color=style["color"])
        ax.plot(f["x3_motion_p95_pct"], 95, "o", mfc="none", ms=6, **style)
    ax.axhline(95, color="0.4", lw=0.8, ls="--", label="95 % of the boxes")
    top = max(100 * max(X3_ERROR_LIMITS.values()), max(figs["stairs", s]["x3_motion_pct"].max() for s in SENSOR_STYLE))
    _share_axes(ax, top, "|X3 estimate / X3 - 1| at the end of the first motion (%)",
                "Stairs: X3 estimate error (dotted: each sensor set's limit on P95)")


def _share_axes(ax, top: float, xlabel: str, title: str) -> None:
    """The frame of a panel of the share of boxes at or below a figure, 0 to ``top``, and its legend."""
    ax.set_xlim(0, 1.05 * top)
    ax.set_ylim(0, 102)
    ax.set_xlabel(xlabel, fontsize=FONT)
    ax.set_ylabel("boxes at or below (%)", fontsize=FONT)
    ax.set_title(title, fontsize=FONT, loc="left")
    ax.legend(loc="lower right", fontsize=7)


def _torque_panel(ax, r: AxisInputs, figs: dict, needed: dict, test: str, what: str) -> None:
    """Each box's share of samples at the torque limit against the torque that holds it level through the
    run as climbed (``needed``: per sensor set :func:`design.studies.capacity.climbed_peaks`), with the
    limits and the motor's torque."""
    from ..studies.signoff import SATURATED_BOXES_SHARE, TORQUE_LIMIT_SHARE

    motor = r.cfg.plant.torque_limit
    ax.axvline(motor, color="k", ls="--", lw=0.8)
    ax.text(motor, 0.98, " motor", transform=ax.get_xaxis_transform(), fontsize=7, va="top")
    for (sensors, style), marker in zip(SENSOR_STYLE.items(), ("o", "x")):
        f = figs[test, sensors]
        ax.plot(needed[sensors][test], f["at_limit_pct"], marker, ms=3.5, mfc="none", ls="none", **style,
                label=f"{sensors}, all boxes: max {f['at_limit_max_pct']:.2f} %, boxes reaching it "
                      f"{f['boxes_at_limit_pct']:.1f} %")
    _limit(ax, 100 * TORQUE_LIMIT_SHARE, f"limits: max <= {100 * TORQUE_LIMIT_SHARE:g} % of a run's samples, "
                                         f"<= {100 * SATURATED_BOXES_SHARE:g} % of the boxes", vertical=False)
    top = max(100 * TORQUE_LIMIT_SHARE, max(figs[test, s]["at_limit_max_pct"] for s in SENSOR_STYLE))
    ax.set_ylim(-0.04 * top, 1.8 * top)  # the legend above the boxes at the limit
    ax.set_xlabel("torque that holds the box level through the run as climbed, peak (N m)"
                  + (", the larger box" if test != "stairs" else ""), fontsize=FONT)
    ax.set_ylabel("samples at the torque limit (%)", fontsize=FONT)
    ax.set_title(f"{what}: torque at its limit (+-{r.cfg.plant.torque_limit:g} N m)", fontsize=FONT, loc="left")
    ax.legend(loc="upper center", fontsize=7)


def _settle_panel(ax, figs: dict) -> None:
    """The re-identification time after the luggage change, exact (scored at its max) and noisy (P95)."""
    from ..studies.signoff import SETTLE_LIMIT_S

    for sensors, style in SENSOR_STYLE.items():
        f = figs["load-change", sensors]
        _cdf(ax, f["settle_s"], f"{sensors}: P95 {f['settle_p95_s']:.2f} s, max {f['settle_max_s']:.2f} s", style)
        at = ("settle_max_s", 100) if sensors == "exact" else ("settle_p95_s", 95)
        ax.plot(f[at[0]], at[1], "o", mfc="none", ms=6, **style)
    ax.axhline(95, color="0.4", lw=0.8, ls="--", label="95 % of the boxes")
    _limit(ax, SETTLE_LIMIT_S, f"limit {SETTLE_LIMIT_S:g} s (exact: max, noisy: P95)")
    top = max(SETTLE_LIMIT_S, max(figs["load-change", s]["settle_max_s"] for s in SENSOR_STYLE))
    _share_axes(ax, top, "re-identification time: X3 estimate within 5 % of the new X3 after (s)",
                "Luggage change: re-identification time")


def _rows(r: AxisInputs) -> list:
    """The sign-off's criteria of the stair profile and the luggage change, as the sign-off page states them."""
    rows = r.criteria()
    stairs = [c for c in rows if c.name.startswith("stairs")]
    return stairs + [c for c in rows if c.name.startswith(("luggage change", "load-change"))]


def result(c) -> str:
    """A sign-off row's result as the sign-off page prints it: pass, FAIL, or stated (shown, not scored)."""
    return getattr(c, "result", "pass" if c.ok else "FAIL")


def _definitions(r: AxisInputs) -> str:
    """What the page's figures are, from the configuration and the study's constants."""
    from ..studies.montecarlo import SETTLE_X3
    from ..studies.uncertain import TORQUE_AT_LIMIT

    mc, st, cfg = r.montecarlo, r.montecarlo.stairs or {}, r.cfg
    start = cfg.experiment.settle
    change = start + st.get("ramp", cfg.stairs.ramp) + st.get("climb", cfg.stairs.climb) / 2
    return (f"Definitions (the sign-off's): peak tilt: the largest |theta|, the box's tilt in the world, from the "
            f"robot's start onto the flight (after the {start:g} s with the luggage loaded) to the end of the run. X3 "
            f"error: |X3 estimate / X3 - 1| of the smoothed estimate the scheduler reads, at the end of the ramp onto "
            f"the flight; held at its P95 over the boxes. Samples at the torque limit: a run's share of samples from "
            f"the start with |torque| within {100 * TORQUE_AT_LIMIT:g} % of the limit, held at its max over the "
            f"boxes; boxes reaching it: the share of boxes with any such sample. Re-identification time: from the "
            f"change (t = {change:g} s, mid-climb) to the last instant the X3 estimate is more than "
            f"{100 * SETTLE_X3:g} % off the new X3 (0: never that far off). {mc.runs} boxes (seed {mc.seed}), the "
            f"same in every run; exact: every sensor exact; noisy: IMU angle and gyro noise, no measured angular "
            f"acceleration. The Monte Carlo file keeps per-box figures only, no time series.")


def stairs_page(out: Pdf, r: AxisInputs) -> None:
    """The stair profile and the luggage change of the Monte Carlo: distributions over the boxes of the
    figures the sign-off scores, each with its limit, and the sign-off's rows of them."""
    mc, cfg = r.montecarlo, r.cfg
    st = mc.stairs or {}
    figs = service_figures(mc)
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, f"Service runs, {cfg.axis} axis: the stairs and a luggage change mid-climb", fontsize=13,
             weight="bold", va="top")
    sm = mc.settings or {}
    tilt, ramp = st.get("tilt_deg", cfg.stairs.tilt_deg), st.get("ramp", cfg.stairs.ramp)
    onto = (f"the robot tilts {tilt:g} deg about {cfg.axis} over {ramp:g} s onto the flight" if tilt else
            f"the robot takes {ramp:g} s onto the flight, with no tilt about {cfg.axis}")
    para(fig, 0.06, 0.952, f"Stair profile (reports/montecarlo.json, as [stairs] gives it): after the luggage "
         f"settles, {onto}, the steps rock it "
         f"+-{st.get('amplitude_deg', 0):g} deg at "
         f"{st.get('frequency', 0):g} Hz for {st.get('climb', 0):g} s (or slower: the stair limit read off the "
         f"controller's estimate as the motion starts, the capacity page; faded in and out over {st.get('fade', 0):g} "
         f"s), it leaves the flight as it came and {st.get('after', 0):g} s are simulated after. Luggage change: "
         f"the same climb, {sm.get('change_mass', cfg.montecarlo.change_mass):g} kg added mid-climb (removed from a "
         f"box carrying more than {sm.get('mass', cfg.montecarlo.mass)[1] - sm.get('change_mass', 0):g} kg). Each "
         "panel: both sensor sets over the same boxes; red dotted: the sign-off's limit.", size=7.5, width=140)
    grid = fig.add_gridspec(3, 2, left=0.08, right=0.97, top=0.872, bottom=0.43, hspace=0.55, wspace=0.25)
    axes = [[fig.add_subplot(grid[k, j]) for j in range(2)] for k in range(3)]
    _peak_panel(axes[0][0], figs, "stairs", "Stairs")
    _x3_panel(axes[0][1], figs)
    needed = {s: climbed_peaks(cfg, mc, s) for s in SENSOR_STYLE}   # N m, the nominal gimbal's, as climbed
    _torque_panel(axes[1][0], r, figs, needed, "stairs", "Stairs")
    _torque_panel(axes[1][1], r, figs, needed, "load-change", "Luggage change")
    _peak_panel(axes[2][0], figs, "load-change", "Luggage change")
    _settle_panel(axes[2][1], figs)
    for ax in np.ravel(axes):
        ax.tick_params(labelsize=7)
    rows = _rows(r)
    t = table(fig.add_axes([0.05, 0.1, 0.9, 0.265]), ["criterion (sign-off)", "limit", "measured", "result"],
              [[c.name, c.limit, c.value, result(c)] for c in rows],
              "The sign-off's rows of these runs (failing: red, bold)", size=7, widths=[0.56, 0.14, 0.2, 0.1],
              row_scale=1.0, title_size=FONT)
    mark_rows(t, [k for k, c in enumerate(rows) if result(c) == "FAIL"], 4)
    fig.canvas.draw()  # the table's rows are as tall as their font: the definitions go below its last one
    bottom = t.get_window_extent(fig.canvas.get_renderer()).y0 / fig.bbox.height
    para(fig, 0.06, bottom - 0.008, _definitions(r), size=7, width=150)
    out.save(fig)


