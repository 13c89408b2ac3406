"""The operating-envelope page of an axis report: the exported motion limits as a map, the
uncertainty Monte Carlo, the limits' check at random boxes and the margins at the uncertainty
box's corners (docs/method.md §14)."""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .inputs import AxisInputs
from .pdf import A4, Pdf, para, table

BAND_STEPS = (0.05, 0.1, 0.2, 0.25, 0.5)
"""The colour bands of the motion-limit map (s): the finest of these that needs no more than MAX_BANDS."""
MAX_BANDS = 10
OVER_COLOUR = "#d62728"
"""The map's colour where there is no safe motion (the runtime's limit is ``inf``)."""


def limit_bands(values, infeasible=()) -> np.ndarray:
    """The colour bands' edges (s) for a motion-limit table: round steps spanning its points that have
    a safe motion (those in ``infeasible``, [level, column], hold the slowest ramp and are left out)."""
    table = np.asarray(values, dtype=float)
    keep = np.ones(table.shape, dtype=bool)
    for k, c in infeasible:
        keep[k, c] = False
    lo, hi = float(table[keep].min()), float(table[keep].max())
    for step in BAND_STEPS:
        first, last = np.floor(lo / step + 1e-9) * step, np.ceil(hi / step - 1e-9) * step
        if last <= first:
            last = first + step
        if round((last - first) / step) <= MAX_BANDS:
            break
    return np.round(np.arange(first, last + step / 2, step), 6)


def _limits_map(ax, r: AxisInputs) -> None:
    """The ramp-time limit over (X2, X3): the table's points, interpolated as the runtime reads it, in
    round colour bands over the limits of the points that have a safe motion."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    sch, dom = r.schedule, r.schedule.domain
    x3 = np.linspace(dom.x3[0], dom.x3[-1], 120)
    u = np.linspace(-1, 1, 121)
    a = np.interp(x3, dom.x3, dom.x2_halfwidth)
    x2 = u[None, :] * a[:, None]
    ramp = sch.motion_limit_array(x2.ravel(), np.repeat(x3, len(u))).reshape(x2.shape)
    ml = sch.motion_limits
    edges = limit_bands(ml.table.values, ml.infeasible)
    cmap = ListedColormap(plt.get_cmap("viridis")(np.linspace(0, 1, len(edges) - 1)))
    cmap.set_over(OVER_COLOUR)
    cmap.set_bad(OVER_COLOUR)       # inf: no safe motion (pcolormesh masks it)
    cmap.set_under("white")
    mesh = ax.pcolormesh(x2, np.repeat(x3[:, None], len(u), axis=1), ramp, shading="auto", cmap=cmap,
                         norm=BoundaryNorm(edges, cmap.N))
    finite = np.isfinite(ramp)
    cb = plt.colorbar(mesh, ax=ax, extend="max" if ramp[finite].max() > edges[-1] else "neither", ticks=edges)
    cb.ax.set_yticklabels([f"{v:g}" for v in edges])
    over = not finite.all()
    cb.set_label("shortest ramp time (s)" + ("; red: no safe motion" if over else ""), fontsize=7)
    n = len(ml.table.values[0])
    cols = np.linspace(-1, 1, n)
    for k, (level, half) in enumerate(zip(dom.x3, dom.x2_halfwidth)):
        ax.plot(cols * half, np.full(n, level), "k.", ms=3)
    if ml.infeasible:
        bad = np.array([(cols[c] * dom.x2_halfwidth[k], dom.x3[k]) for k, c in ml.infeasible])
        ax.plot(bad[:, 0], bad[:, 1], "x", color="k", ms=7, mew=1.5, clip_on=False)
    ax.set_xlabel("X2 (1/s^2)")
    ax.set_ylabel("X3 (1/(kg m^2))")
    span = dom.x3[-1] - dom.x3[0]
    ax.set_ylim(dom.x3[0] - 0.03 * span, dom.x3[-1] + 0.03 * span)  # the outer rows' points off the spines
    ax.set_xlim(-1.02 * max(dom.x2_halfwidth), 1.02 * max(dom.x2_halfwidth))
    lines = [f"Motion limit: the shortest platform ramp to <= {ml.tilt_deg:g} deg that keeps the envelope, in bands "
             f"of {edges[1] - edges[0]:g} s", f"(black dots: the table's points; {ml.fastest:g} s = the fastest ramp "
             "considered)"]
    if ml.infeasible:
        lines.append(f"black crosses: no safe motion even at {ml.slowest:g} s; red: the cells touching one, where the "
                     "runtime says no safe motion and the box is refused")
    ax.set_title("\n".join(lines), fontsize=8, loc="left")


def envelope_page(out: Pdf, r: AxisInputs) -> None:
    """The motion limits, the uncertainty Monte Carlo and the limit check, the corner margins."""
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Operating envelope, {r.cfg.axis} axis: plant tolerances and robot motion",
             fontsize=13, weight="bold", va="top")
    _limits_map(fig.add_axes([0.1, 0.6, 0.78, 0.29]), r)
    mc, un = r.montecarlo, r.cfg.uncertainty
    rows = []
    for sensors in ("exact", "noisy"):
        s = mc.summary.get(f"uncertain/{sensors}")
        if s is None:
            continue
        rows.append([sensors, f"{100 * s['inside_envelope']:.1f}", f"{100 * s['inside_envelope_true_x']:.1f}",
                     s["overshoot_p95_deg"], s["overshoot_max_deg"], s["overshoot_max_true_x_deg"],
                     s["settling_max_s"], f"{100 * s['slower_than_nominal_share']:.0f}",
                     f"{100 * s['torque_limit_share_max']:.2f}",
                     f"{100 * s['x3_error_end_p95']:.1f}" if "x3_error_end_p95" in s else "-"])
    if rows:
        table(fig.add_axes([0.04, 0.39, 0.92, 0.13]),
              ["sensors", "inside\n(%)", "inside,\ntrue X (%)", "P95 overshoot\n(deg)", "max overshoot\n(deg)",
               "max overshoot,\ntrue X (deg)", "max settling\n(s)", "slower than\nnominal (%)",
               "at the torque\nlimit, max (%)", "X3 error,\nend, P95 (%)"], rows,
              f"Uncertainty Monte Carlo: {mc.runs} random boxes, each on a random gimbal and motion", size=7,
              widths=[0.08, 0.07, 0.09, 0.1, 0.1, 0.11, 0.09, 0.1, 0.12, 0.14])
    lines = [f"Each box's gimbal drawn uniformly from [uncertainty]: torque lag {1e3 * un.torque_lag[0]:g}-"
             f"{1e3 * un.torque_lag[1]:g} ms, extra delay {1e3 * un.loop_delay[0]:g}-{1e3 * un.loop_delay[1]:g} ms "
             f"(whole samples), torque constant x{un.torque_constant[0]:g}-{un.torque_constant[1]:g}, damping "
             f"x{un.damping[0]:g}-{un.damping[1]:g}, Coulomb friction {un.friction[0]:g}-{un.friction[1]:g} N m, pivot "
             f"{un.pivot_height[0]:g}-{un.pivot_height[1]:g} m, IMU bias +-{un.imu_bias:g} deg and +-{un.gyro_bias:g} "
             f"deg/s; the robot asks for a ramp of {un.ramp[0]:g}-{un.ramp[1]:g} s to x{un.tilt[0]:g}-{un.tilt[1]:g} "
             "the nominal tilt, either way, and its planner lengthens it to the motion limit read off the controller's "
             "estimate as the motion starts (true X: the schedule and the limit at the true X). Inside: overshoot "
             "<= 2 deg and settling <= 2.45 s (5 % band of the tilt, never narrower than the design tilt's), "
             "of the boxes carried: a box whose estimate lies in a cell of the limits' table touching a point with "
             "no safe motion (the red cells) is refused "
             f"({100 * mc.summary['uncertain/exact'].get('refused_share', 0.0):.1f} % of the boxes with exact, "
             f"{100 * mc.summary.get('uncertain/noisy', {}).get('refused_share', 0.0):.1f} % with noisy sensors). "
             "Slower than nominal: the boxes whose ramp (the longer of the robot's request and the limit) was longer "
             "than the paper's 1 s. X3 error: the filtered X3 at the end of the run against the box's effective X3 "
             "(its X3 times its gimbal's torque constant factor), with which the gains and the limit are read.",
             "Terms: a box is one load of luggage (its X); a level is a luggage level of the design grid (a row of "
             "domain.x3); u = X2 / a(X3), a the domain's half-width at that X3; overshoot: the largest |theta| of the "
             "box (its tilt in the world) from the platform's start; the band: |theta| within 5 % of the platform's "
             "tilt. The limit holds for tilts of 0.8-1.2 times the nominal one, up to the map's tilt, either way, and "
             "for ramps from the limit up to the longest the robot asks for (1.5 s), read at the controller's "
             "estimate; the estimate's error is covered only by what the Monte Carlo measures."]
    ml = r.schedule.motion_limits
    if ml.infeasible:
        u = np.linspace(-1, 1, len(ml.table.values[0]))
        lines.append("No safe motion (the table's points in motion_limits.infeasible, at the slowest ramp on the map): "
                     + ", ".join(f"X3 {r.schedule.domain.x3[k]:g} u {u[c]:+.1f}" for k, c in ml.infeasible) + ".")
    lc = mc.limit_check
    if lc:
        sm = lc["summary"]
        own = sm.get("faster_outside_share_own_depth")
        lines.append(f"The limit checked at {lc['boxes']} random boxes (gains and limit read off the surface file at "
                     f"the true X): at the limit, every one of the 1024 cases of the uncertainty box (each parameter "
                     f"at an end, the tilt's ends, both directions) inside for {100 * sm['inside_share']:.0f} % of the "
                     f"boxes (worst overshoot {sm['worst_overshoot_deg']:.2f} deg, settling "
                     f"{sm['worst_settling_s']:.2f} s). 10 % faster, the worst case found leaves the envelope for "
                     f"{100 * (sm['faster_outside_share'] or 0):.0f} % of them, the luggage's centre of gravity "
                     "anywhere in its range (the limit is a function of X2 and X3 only)"
                     + (f"; at each box's own centre of gravity for {100 * own:.0f} %." if own is not None else "."))
    if r.validation is not None and "ms_corners" in r.validation.to_frame():
        v = r.validation.to_frame()
        lines.append(f"Margins at the 16 corners of the loop's uncertainty (torque lag, delay, damping and torque "
                     f"constant at their ends) over the validation grid ({len(v)} points): Ms at most "
                     f"{v['ms_corners'].max():.3f}, balanced disk margin at least {v['disk_corners'].min():.3f}.")
    from ..studies.signoff import causes

    failing = causes(r.criteria())
    if failing:
        lines.append("The sign-off's failing rows and their causes: " + "; ".join(failing) + ".")
    y = 0.37
    for line in lines:  # 7 pt at 150 characters: every paragraph on the page
        para(fig, 0.06, y, line, size=7, width=150)
        y -= 0.0112 * (1 + len(textwrap.wrap(line, 150)))
    out.save(fig)
