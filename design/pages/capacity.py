"""The capacity page of an axis report: the torque each box needs to stay level through Table 2's
platform test and the stairs, against the motor's (design/studies/capacity.py), and how fast the robot
may climb with the boxes the motor cannot carry at the configured speed."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.levelling import gimbals  # noqa: E402
from ..studies.capacity import capacity  # noqa: E402
from .inputs import AxisInputs  # noqa: E402
from .pdf import A4, Pdf, para, table, table_bottom  # noqa: E402

SCENARIOS = {"table2": "Table 2 platform test", "stairs": "stairs"}
MARKERS = ("o", "x", "+")


def capacity_page(out: Pdf, r: AxisInputs) -> None:
    """Per scenario and gimbal the torque needed against the motor; per box (the Monte Carlo's) the
    stairs' need and the share of the step frequency the motor allows."""
    cfg, mc = r.cfg, r.montecarlo
    x = np.asarray(mc.draws["x"], dtype=float).T
    c = capacity(cfg, x)
    motor, un = c["torque_limit"], cfg.uncertainty
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Capacity, {cfg.axis} axis: the torque each motion needs against the motor's",
             fontsize=13, weight="bold", va="top")
    para(fig, 0.06, 0.94, (
        "The torque that keeps a box exactly level through a motion follows from the plant's equation with theta = "
        "0 (design/studies/capacity.py): the holding torque -X2/X3, scaled by the pivot's vertical acceleration, "
        "plus the pivot's horizontal acceleration on X1, plus the joint's damping and friction dragged by the "
        f"platform's rate, over the torque constant. Its peak is what the motor ({motor:g} N m, plant.torque_limit) "
        "must deliver to hold the box level; a loop that lets it tilt by the envelope's 2 deg is helped by the "
        "pendulum's restoring torque, |X1| sin 2 deg / X3 (up to "
        f"{_relief(cfg):.2f} N m here), so a box beyond the motor by less than that may still stay inside: the "
        "sign-off counts it as beyond (the safe side). Where the peak exceeds the motor no gain holds the box: the "
        "robot must move "
        "slower with it or the motor must be larger; the stairs' rocking needs the pivot height times "
        "amplitude times (2 pi f)^2 of acceleration, so a lower step frequency needs less. Boxes: the Monte "
        f"Carlo's {x.shape[1]}. Table 2's test at its configured ramp ({cfg.scenario.ramp:g} s; the exported "
        "motion limits slow it where a box needs it, the envelope page); domain: the design grid's "
        f"{len(cfg.grid.x3) * cfg.grid.x2_points} points. Gimbals: "
        f"nominal, and the weakest of [uncertainty] (torque constant x{un.torque_constant[0]:g}, damping "
        f"x{un.damping[1]:g}, friction {un.friction[1]:g} N m) with the pivot at either end of "
        f"{un.pivot_height[0]:g}-{un.pivot_height[1]:g} m."), size=7.5, width=140)
    rows = []
    for name, label in SCENARIOS.items():
        for g in gimbals(cfg):
            s = c["scenarios"][name][g.name]
            rows.append([label, g.name, f"{s['peak_max_nm']:.3f}", f"{100 * s['beyond_share']:.1f}",
                         f"{s['domain_peak_nm']:.3f}", f"{100 * s['domain_beyond_share']:.1f}"])
    t = table(fig.add_axes([0.05, 0.63, 0.9, 0.16]),
              ["motion", "gimbal", "boxes: peak\nneeded (N m)", "boxes beyond\nthe motor (%)",
               "domain: peak\nneeded (N m)", "domain beyond\nthe motor (%)"], rows,
              f"Torque that holds the box level, peak, against the motor's {motor:g} N m", size=7,
              widths=[0.2, 0.24, 0.14, 0.14, 0.14, 0.14])
    top = table_bottom(fig, t) - 0.012
    sch, holding = r.schedule, np.asarray(c["holding_nm"])
    stairs = sch.stair_limits
    para(fig, 0.06, top, (
        f"A motor for the whole domain: {c['motor_for_domain_nm']:.2f} N m over the gimbals above "
        f"({c['motor_for_domain_nominal_nm']:.2f} N m in the nominal gimbal) against {motor:g} N m. "
        + ("The surface file carries no stair limits: every box climbs at the configured speed." if stairs is None else
           f"The stair limits (stair_limits, design/fit/stairs.py) give per box the highest step frequency at which "
           f"the torque that holds it level stays within {stairs.torque_share:g} of the motor as the controller's "
           "estimate sees the gimbals that need most (its X3 carries the torque constant; damping and friction at "
           "their upper ends, the pivot at either end); the robot's planner climbs no faster. At the Monte Carlo's "
           f"boxes they slow {100 * _slowed(sch, x):.1f} % and refuse {100 * _refused(sch, x):.1f} %.")),
        size=7.5, width=140)
    grid = fig.add_gridspec(1, 2, left=0.09, right=0.97, top=top - 0.1, bottom=0.08, wspace=0.28)
    ax = fig.add_subplot(grid[0, 0])
    for g, m in zip(gimbals(cfg), MARKERS):
        ax.plot(holding, c["scenarios"]["stairs"][g.name]["peak_nm"], m, ms=3.5, mfc="none", ls="none", label=g.name)
    ax.axhline(motor, color="r", ls=":", label=f"motor {motor:g} N m")
    ax.set(xlabel="holding torque -X2/X3 (N m)", ylabel="torque that holds it level on the stairs, peak (N m)",
           title="Stairs at the configured speed: the torque each box needs")
    ax.legend(fontsize=7, loc="upper left")
    if stairs is not None:
        ax = fig.add_subplot(grid[0, 1])
        ax.plot(holding, sch.stair_limit_array(x[1], x[2]), "o", ms=3.5, mfc="none", ls="none")
        ax.axhline(stairs.frequency, color="k", ls=":", lw=0.8)
        ax.set(xlabel="holding torque -X2/X3 (N m)", ylabel="stair limit at the box's X (Hz)",
               title=f"Stairs: the step frequency the limits allow\n(configured {stairs.frequency:g} Hz; 0: refused)",
               ylim=(-0.05 * stairs.frequency, 1.05 * stairs.frequency))
    for a in fig.axes[-2:]:
        a.title.set_fontsize(8)
        a.title.set_horizontalalignment("left")
        a.title.set_position((0, 1))
    out.save(fig)


def _relief(cfg) -> float:
    """N m: the largest pendulum restoring torque |X1| sin 2 deg / X3 over the grid's levels."""
    return max(abs(x1) / x3 for x1, x3 in zip(cfg.x1_levels, cfg.grid.x3)) * float(np.sin(np.radians(2.0)))


def _slowed(schedule, x) -> float:
    f = schedule.stair_limit_array(x[1], x[2])
    return float(np.mean((f > 0) & (f < schedule.stair_limits.frequency)))


def _refused(schedule, x) -> float:
    return float(np.mean(schedule.stair_limit_array(x[1], x[2]) == 0))
