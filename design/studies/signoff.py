"""The release criteria of one axis's gains: every figure the sign-off depends on, its limit,
the measured value and pass/fail, computed from the stage outputs it comes from (the surface
JSON, the points CSV, the validation between grid points, Table 2 and the Monte Carlo).

The report prints :func:`criteria` on its first page; the tests read the numbers back from
the PDF and compare them with these outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config import AxisConfig
from ..fit.paper import TABLE2_ENVELOPE
from ..fit.selection import GRID_LIMITS, gate_failures, relative_error
from ..model.loop import DiskMargin, margins, sensitivity_peak
from ..runtime.schedule import GainSchedule

__all__ = ["Criterion", "Limit", "causes", "KNOWN_CAUSES", "MS_TOLERANCE", "COST_LIMIT_PCT", "SETTLE_LIMIT_S",
           "X3_ERROR_LIMITS", "SATURATED_BOXES_SHARE", "criteria", "verdict",
           "robust_ms", "level_margins"]

MS_TOLERANCE = 1.005
"""The design's Ms constraint holds on 120 frequencies; Ms is measured on 4000, where the peak
can sit between two constrained frequencies: up to 0.5 % above the bound is the constraint met."""
COST_LIMIT_PCT = 2.0
"""Largest accepted cost increase of the scheduled gains over the point optimum between grid points (%)."""
SETTLE_LIMIT_S = 2.0
"""After a luggage change, the X3 estimate back within 5 % in at most this (s)."""


@dataclass(frozen=True)
class Criterion:
    name: str
    limit: str
    value: str
    ok: bool


ROBUST_X2_POSITIONS = 5
"""True plants per luggage level at which the estimate's error is tried: X2 from -a to a."""


def robust_ms(cfg: AxisConfig, schedule: GainSchedule, error: float, x2_share: float | None = None) -> tuple:
    """Largest Ms on the true plant when the scheduler is given X wrong: X3 off by +-``error``
    (relative) and X2 off by +-``x2_share`` of the level's half-width a (default: the same share
    as ``error``), each alone and both at once, at every grid level and :data:`ROBUST_X2_POSITIONS`
    true X2 from -a to a. A wrong estimate outside the domain gets the gains the scheduler gives
    it (clamped), as in service. Returns (Ms, X2, X3 of that true plant, the largest increase of Ms
    over the right estimate's at the same plant): the increase says what the error costs where
    the worst Ms is the domain edge's own."""
    share = error if x2_share is None else x2_share
    worst, increase = (0.0, 0.0, 0.0), 0.0
    for k, (level, a) in enumerate(zip(schedule.domain.x3, schedule.domain.x2_halfwidth)):
        for x2 in np.linspace(-a, a, ROBUST_X2_POSITIONS):
            x1 = cfg.point(cfg.grid.x3.index(level), x2)[0]
            right = sensitivity_peak(*schedule.gains(x2, level), x1, level, cfg.loop_constants)
            for d2, d3 in ((0, -1), (0, 1), (-1, 0), (1, 0), (-1, -1), (-1, 1), (1, -1), (1, 1)):
                gains = schedule.gains(x2 + d2 * share * a, level * (1 + d3 * error))
                ms = sensitivity_peak(*gains, x1, level, cfg.loop_constants)
                worst, increase = max(worst, (ms, float(x2), level)), max(increase, ms - right)
    return (*worst, increase)


def level_margins(cfg: AxisConfig, schedule: GainSchedule) -> pd.DataFrame:
    """Classical margins of the scheduled gains at each luggage level, X2 = 0."""
    rows = []
    for k, level in enumerate(cfg.grid.x3):
        x1 = cfg.point(k, 0.0)[0]
        gains = schedule.gains(0.0, level)
        m = margins(*gains, x1, level, cfg.loop_constants)
        rows.append({"level": k, "mass_kg": cfg.physical.luggage_mass[k], "x1": x1, "x3": level,
                     "kp": gains[0], "ki": gains[1], "kd": gains[2], **m._asdict()})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class Limit:
    """A release limit: ``value op bound`` passes; :meth:`label` is how the sign-off page prints it
    (the bound times ``scale`` with its ``unit``, or ``text``). One object both states and checks a
    limit, so the page can never print one limit and test another."""

    op: str
    bound: float
    unit: str = ""
    scale: float = 1.0
    text: str | None = None

    def label(self) -> str:
        return self.text if self.text is not None else f"{self.op} {self.bound * self.scale:g}{self.unit}"

    def holds(self, value) -> bool:
        ops = {"<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, ">": lambda a, b: a > b, "==": lambda a, b: a == b}
        return bool(ops[self.op](value, self.bound))


X3_ERROR_LIMITS = {"exact": 0.10, "noisy": 0.20}
"""The X3 estimate's error at the end of a run, P95 over the Monte Carlo's boxes, by sensors."""
ISE_OVER_ORACLE_LIMIT = 1.25
"""Table 2 (exact sensors): the adaptive controller's ISE at most this times the oracle's."""
OVERSHOOT_GAP_DEG = 0.2
"""The Monte Carlo's P95 overshoot at most this above the same runs' with the true X given."""
PHASE_MARGIN_DEG, GAIN_MARGIN_DB = 29.0, 6.0
"""The classical margins Ms <= 2 guarantees (gain margin >= 6 dB, phase margin >= 29 deg)."""
PERCENT = {"unit": " %", "scale": 100.0}
CORNER_MS_LIMIT = 2.0
"""Ms at every corner of the uncertainty box (the loop's: torque lag, delay, damping, torque constant)."""
DISK_MARGIN_LIMIT = 0.5
"""The balanced disk margin alpha at every corner: +-4.4 dB of gain and +-28 deg of phase at once
(Ms <= 2 alone guarantees only alpha >= 0.4)."""
TORQUE_LIMIT_SHARE = 0.01
"""In a service run (the stairs, a load change), at most this share of the samples at the torque limit."""
COUPLED_ISE_SHARE = 0.95
"""On the coupled gimbal's Monte Carlo, at least this share of the boxes with the ISE within the coupled
study's tolerance of the one-axis run (the spread behind Table 2's three cases)."""
SATURATED_BOXES_SHARE = 0.05
"""In a service run, at most this share of the Monte Carlo's boxes reach the torque limit at all: a box
that saturates has no control authority left, so a 1-in-20 share is the most a service scenario may need
a stronger motor for."""
FASTER_OUTSIDE_SHARE = 0.5
"""The motion limit is tight: 10 % faster leaves the envelope at some case for more than this share of
the boxes checked (those whose limit is not the fastest ramp considered)."""


KNOWN_CAUSES = {
    "samples at the torque limit": "the heaviest offset boxes need nearly all of the motor to hold their luggage "
    "through the stair profile's motion (its tilt and sway), beyond the ramps the motion limits cover: the stair "
    "profile needs its own limit, or a "
    "stronger motor",
    "grid points with a gain at a bound": "roll's Ki sits at its floor of 2.5, which keeps a heavy box settling "
    "against the joint's friction after loading (docs/decisions.md); the design's channels do not model that creep",
    "X3 within 5 % after, P95": "with noisy sensors the filtered estimate of a heavy roll box needs a little over 2 s "
    "to find a luggage change",
    "X1 off by +-50 %": "the robust gains are farther from each X1's nominal optimum than the nominal design's were",
    "ISE coupled / one-axis": "not the estimator (its part of the excess is within 1.2 %, reports/coupled.json): "
    "pitch's design scenario has one rotation, and the gimbal centre's acceleration under both makes the empty box's "
    "run +26 % of its +37 %; roll's joint cancels 14.1 deg of the robot's 15 deg through the pitch joint, so its "
    "run has less to do (-8 to -12 %): the design scenario needs both rotations and the tilt the joint really cancels",
    "coloured and biased IMU noise": "the identifying estimator takes the IMU's noise for white: noise correlated "
    "over 20 ms and a constant bias enter its regression as a signal, and X3 is found less well than with white noise "
    "of the same size (reports/montecarlo.json)",
    "coupled 2-DOF gimbal": "roll's pair estimator leaves out inertia its X do not carry and differentiates the robot "
    "gyro's noise into its product columns (docs/results.md)",
}
"""Why a criterion that fails today fails, by a part of its name: printed under the failing rows."""


def verdict(rows) -> tuple[bool, list[str]]:
    """(releasable, the names of the failing criteria): releasable only when every row passes."""
    failed = [c.name for c in rows if not c.ok]
    return not failed, failed


def causes(rows) -> list[str]:
    """"<criterion>: <cause>" for every failing row whose cause is known (the first key of
    :data:`KNOWN_CAUSES` in its name; once per cause)."""
    out, seen = [], set()
    for c in rows:
        if c.ok:
            continue
        for key, why in KNOWN_CAUSES.items():  # the first cause that names the row
            if key in c.name:
                if key not in seen:
                    seen.add(key)
                    out.append(f"{key}: {why}")
                break
    return out


def _row(out: list, name: str, limit: Limit, measured, shown: str) -> None:
    out.append(Criterion(name, limit.label(), shown, limit.holds(measured)))


def _grid_criteria(cfg: AxisConfig, doc: dict, schedule: GainSchedule, points: pd.DataFrame) -> list[Criterion]:
    out: list[Criterion] = []
    solver = doc.get("provenance", {}).get("solver", {})
    _row(out, "grid points solved", Limit("==", solver.get("points"), text="all"), solver.get("solved"),
         f"{solver.get('solved')} / {solver.get('points')}")
    _row(out, "grid points with a gain at a bound", Limit("==", 0, text="0"), solver.get("at_bound"),
         str(solver.get("at_bound")))
    bound = np.array([cfg.max_sensitivity_at(x) for x in points["x3"]])
    ratio = float(np.max(points["ms"] / bound))
    _row(out, "Ms at the grid points / design bound, max", Limit("<=", MS_TOLERANCE), ratio, f"{ratio:.4f}")
    fitted = schedule.gains_array(points["x2"], points["x3"])
    for k, gain in enumerate(("kp", "ki", "kd")):
        if "model" not in doc["gains"][gain]:
            continue
        opt = points[gain].to_numpy()
        err = float(relative_error(fitted[k], opt, np.abs(opt).max()).max())
        _row(out, f"{gain} surface error at the grid points, max",
             Limit("<=", GRID_LIMITS[gain], text=f"<= {100 * GRID_LIMITS[gain]:.0f} %"), err, f"{100 * err:.2f} %")
        band = gate_failures(gain, lambda x2, x3, k=k: schedule.gains_array(x2, x3)[k], points, schedule.domain)
        _row(out, f"{gain} between levels within 70-130 % of the neighbours' optima", Limit("==", 0, text="pass"),
             len(band), "pass" if not band else "fail")
    return out


def _validation_criteria(cfg: AxisConfig, validation: pd.DataFrame) -> list[Criterion]:
    out: list[Criterion] = []
    service = Limit("<=", cfg.objective.service_max_sensitivity)
    table = validation.to_frame()
    ms = float(table["ms"].max())
    _row(out, f"Ms of the schedule over the validation grid ({len(validation)} points), max", service, ms, f"{ms:.3f}")
    cost = float(table["cost_increase_pct"].max())
    _row(out, "cost of the schedule over the point optimum there, max", Limit("<=", COST_LIMIT_PCT, " %"), cost,
         f"{cost:.2g} %")
    return out


def _margin_criteria(cfg: AxisConfig, schedule: GainSchedule) -> list[Criterion]:
    out: list[Criterion] = []
    lm = level_margins(cfg, schedule)
    pm, gm, dm = lm.phase_margin_deg.min(), lm.gain_margin_db.min(), lm.delay_margin_s.min()
    _row(out, "phase margin at the luggage levels (X2 = 0), smallest |PM| over the crossovers",
         Limit(">=", PHASE_MARGIN_DEG, " deg"), pm, f"{pm:.1f} deg")
    _row(out, "gain margin there, min", Limit(">=", GAIN_MARGIN_DB, " dB"), gm, f"{gm:.1f} dB")
    dt = cfg.controller.sample_time
    _row(out, "delay margin there, min", Limit(">", dt, text=f"> {1e3 * dt:g} ms (1 sample)"), dm, f"{1e3 * dm:.1f} ms")
    return out


def _table2_criteria(cfg: AxisConfig, table2: dict) -> list[Criterion]:
    out: list[Criterion] = []
    env = TABLE2_ENVELOPE
    rows = table2.select(cfg.axis, "adaptive")
    ovs, settle = max(r["overshoot_deg"] for r in rows), max(r["settling_s"] for r in rows)
    settled = all(r["settled"] for r in rows)
    _row(out, "Table 2, adaptive (exact and noisy sensors): overshoot, max", Limit("<=", env["overshoot_deg"], " deg"),
         ovs, f"{ovs:.2f} deg")
    _row(out, "Table 2, adaptive: settling, max", Limit("<=", env["settling_s"], " s"), settle if settled else np.inf,
         f"{settle:.2f} s" if settled else "not settled")
    ise = max(q["ise_adaptive_over_oracle"] for q in table2.ise_ratio if q["axis"] == cfg.axis)
    _row(out, "Table 2 (exact sensors): ISE adaptive / oracle, max", Limit("<=", ISE_OVER_ORACLE_LIMIT), ise,
         f"{ise:.3f}")
    return out


def _montecarlo_criteria(cfg: AxisConfig, schedule: GainSchedule, montecarlo: dict) -> list[Criterion]:
    out: list[Criterion] = []
    s, n = montecarlo.summary, montecarlo.runs
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        t2 = s[f"table2/{sensors}"]
        _row(out, f"Monte Carlo ({n} boxes, {sensors}): inside the envelope", Limit("==", 1.0, text="100 %"),
             t2["inside_envelope"], f"{100 * t2['inside_envelope']:.1f} %")
        gap = t2["overshoot_p95_deg"] - t2["overshoot_p95_true_x_deg"]
        _row(out, f"Monte Carlo ({sensors}): P95 overshoot - with the true X", Limit("<=", OVERSHOOT_GAP_DEG, " deg"),
             gap, f"{round(gap, 3) + 0.0:+.3f} deg")
        _row(out, f"Monte Carlo ({sensors}): X3 error at the end, P95",
             Limit("<=", x3_limit, text=f"<= {100 * x3_limit:.0f} %"), t2["x3_error_end_p95"],
             f"{100 * t2['x3_error_end_p95']:.1f} %")
    for sensors in X3_ERROR_LIMITS:
        lc = s[f"load-change/{sensors}"]
        key, what = ("x3_settle_max_s", "max") if sensors == "exact" else ("x3_settle_p95_s", "P95")
        _row(out, f"luggage change ({sensors}): X3 within 5 % after, {what}", Limit("<=", SETTLE_LIMIT_S, " s"),
             lc[key], f"{lc[key]:.2f} s")
    service = Limit("<=", cfg.objective.service_max_sensitivity)
    for key, when in (("x3_error_end_p95", "end of the run"), ("x3_error_end_of_loading_p95", "end of loading")):
        error = s["table2/noisy"][key]
        ms, _, _, more = robust_ms(cfg, schedule, error)
        _row(out, f"Ms on the true plant, X2 and X3 off by +-{100 * error:.1f} % (noisy P95, {when}), max", service,
             ms, f"{ms:.3f} (+{more:.3f} over the right X)")
    return out


def _robust_criteria(cfg: AxisConfig, validation) -> list[Criterion]:
    out: list[Criterion] = []
    table = validation.to_frame()
    if "ms_corners" not in table:
        return out
    ms, alpha = float(table["ms_corners"].max()), float(table["disk_corners"].min())
    n = len(table)
    _row(out, f"Ms at the 16 loop corners over the validation grid ({n} points), max",
         Limit("<=", CORNER_MS_LIMIT), ms, f"{ms:.3f}")
    dm = DiskMargin.of(alpha)
    _row(out, "disk margin alpha there (balanced), min", Limit(">=", DISK_MARGIN_LIMIT,
                                                             text=f">= {DISK_MARGIN_LIMIT:g} (4.4 dB, 28 deg)"),
         alpha, f"{alpha:.3f} ({dm.gain_db:.1f} dB, {dm.phase_deg:.0f} deg)")
    return out


def _service_criteria(cfg: AxisConfig, montecarlo) -> list[Criterion]:
    out: list[Criterion] = []
    s, env = montecarlo.summary, TABLE2_ENVELOPE
    for sensors in X3_ERROR_LIMITS:
        if f"uncertain/{sensors}" not in s:
            continue
        u = s[f"uncertain/{sensors}"]
        _row(out, f"uncertainty MC ({montecarlo.runs} boxes, {sensors}, ramp >= limit): inside, of the boxes carried",
             Limit("==", 1.0, text="100 %"),
             u["inside_envelope"],
             f"{100 * u['inside_envelope']:.1f} % (true X {100 * u['inside_envelope_true_x']:.1f} %)")
    if "uncertain/exact" in s:
        u, v = s["uncertain/exact"], s.get("uncertain/noisy", s["uncertain/exact"])
        _row(out, "uncertainty MC: boxes moved slower than the 1 s ramp (exact / noisy)",
             Limit("<=", 1.0, text="stated"), u["slower_than_nominal_share"],
             f"{100 * u['slower_than_nominal_share']:.0f} / {100 * v['slower_than_nominal_share']:.0f} %")
        _row(out, "uncertainty MC: boxes refused, no safe motion (exact / noisy)",
             Limit("<=", 1.0, text="stated"), u.get("refused_share", 0.0),
             f"{100 * u.get('refused_share', 0.0):.1f} / {100 * v.get('refused_share', 0.0):.1f} %")
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        st = s[f"stairs/{sensors}"]
        _row(out, f"stairs ({sensors}): overshoot, max", Limit("<=", env["overshoot_deg"], " deg"),
             st["overshoot_max_deg"], f"{st['overshoot_max_deg']:.2f} deg")
        if "x3_error_end_of_motion_p95" in st:
            _row(out, f"stairs ({sensors}): X3 error at the end of the motion, P95",
                 Limit("<=", x3_limit, text=f"<= {100 * x3_limit:.0f} %"), st["x3_error_end_of_motion_p95"],
                 f"{100 * st['x3_error_end_of_motion_p95']:.1f} %")
        lc = s[f"load-change/{sensors}"]
        if "overshoot_max_deg" in lc:
            _row(out, f"luggage change ({sensors}): overshoot, max", Limit("<=", env["overshoot_deg"], " deg"),
                 lc["overshoot_max_deg"], f"{lc['overshoot_max_deg']:.2f} deg")
        for scenario in ("stairs", "load-change"):
            if "torque_limit_share_max" in s[f"{scenario}/{sensors}"]:
                v = s[f"{scenario}/{sensors}"]["torque_limit_share_max"]
                _row(out, f"{scenario} ({sensors}): samples at the torque limit, max",
                     Limit("<=", TORQUE_LIMIT_SHARE, text=f"<= {100 * TORQUE_LIMIT_SHARE:g} %"), v, f"{100 * v:.2f} %")
            if "boxes_at_torque_limit" in s[f"{scenario}/{sensors}"]:
                v = s[f"{scenario}/{sensors}"]["boxes_at_torque_limit"]
                _row(out, f"{scenario} ({sensors}): boxes reaching the torque limit (saturation), share",
                     Limit("<=", SATURATED_BOXES_SHARE, text=f"<= {100 * SATURATED_BOXES_SHARE:g} %"), v,
                     f"{100 * v:.1f} %")
    lc = montecarlo.limit_check
    if lc:
        sm = lc["summary"]
        _row(out, f"motion limit at {lc['boxes']} random boxes: inside at every case (1024)",
             Limit("==", 1.0, text="100 %"), sm["inside_share"], f"{100 * sm['inside_share']:.0f} %")
        faster = sm["faster_outside_share"]
        own = sm.get("faster_outside_share_own_depth")
        _row(out, "motion limit 10 % faster: outside at some case (any luggage depth; own depth)",
             Limit(">", FASTER_OUTSIDE_SHARE, text=f"> {100 * FASTER_OUTSIDE_SHARE:.0f} %"),
             -1.0 if faster is None else faster,
             "-" if faster is None else f"{100 * faster:.0f} % ({100 * (own or 0):.0f} %)")
    return out


def _beyond_criteria(cfg: AxisConfig, montecarlo) -> list[Criterion]:
    """The product beyond the main grid's runs: coloured, biased IMU noise (held to the noisy
    sensors' limits), and boxes outside the design domain (the clamp: safe, its envelope stated)."""
    out: list[Criterion] = []
    s, env = montecarlo.summary, TABLE2_ENVELOPE
    if "table2/coloured" in s:
        t2, st = s["table2/coloured"], s["stairs/coloured"]
        _row(out, "Monte Carlo, coloured and biased IMU noise: inside the envelope", Limit("==", 1.0, text="100 %"),
             t2["inside_envelope"], f"{100 * t2['inside_envelope']:.1f} %")
        limit = X3_ERROR_LIMITS["noisy"]
        _row(out, "coloured and biased IMU noise: X3 error at the end, P95",
             Limit("<=", limit, text=f"<= {100 * limit:.0f} %"), t2["x3_error_end_p95"],
             f"{100 * t2['x3_error_end_p95']:.1f} %")
        _row(out, "stairs, coloured and biased IMU noise: overshoot, max", Limit("<=", env["overshoot_deg"], " deg"),
             st["overshoot_max_deg"], f"{st['overshoot_max_deg']:.2f} deg")
    if "outside-table2/noisy" in s:
        o, st = s["outside-table2/noisy"], s["outside-stairs/noisy"]
        safe = o["finite"] and st["finite"] and max(o["max_torque"], st["max_torque"]) <= cfg.plant.torque_limit
        _row(out, f"{montecarlo.runs} boxes outside the domain (noisy): torque finite, in limit",
             Limit("==", True, text="always"), safe, "yes" if safe else "NO")
        _row(out, "outside the domain, Table 2: inside the envelope", Limit("<=", 1.0, text="stated"),
             o["inside_envelope"], f"{100 * o['inside_envelope']:.1f} % (max {o['overshoot_max_deg']:.1f} deg)")
        _row(out, "outside the domain, stairs: overshoot, max", Limit("<=", 1.0e9, text="stated"),
             st["overshoot_max_deg"], f"{st['overshoot_max_deg']:.2f} deg")
    return out


def _coupled_criteria(cfg: AxisConfig, coupled: dict) -> list[Criterion]:
    out: list[Criterion] = []
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        c = coupled.montecarlo["summary"][f"{sensors}/{cfg.axis}"]
        _row(out, f"coupled 2-DOF gimbal, Monte Carlo ({sensors}): inside the envelope", Limit("==", 1.0, text="100 %"),
             c["inside_coupled"], f"{100 * c['inside_coupled']:.1f} %")
        _row(out, f"coupled 2-DOF gimbal ({sensors}): X3 error at the end, P95",
             Limit("<=", x3_limit, text=f"<= {100 * x3_limit:.0f} %"), c["x3_error_end_p95_coupled"],
             f"{100 * c['x3_error_end_p95_coupled']:.1f} %")
    tolerance = coupled.settings["ise_tolerance"]
    # both ways: a coupled run much better than the one-axis one is not the run the schedule was designed on either
    ratios = [t["ise_ratio"] for t in coupled.table2 if t["axis"] == cfg.axis]
    _row(out, "coupled 2-DOF gimbal, Table 2: ISE coupled / one-axis, every case",
         Limit("<=", tolerance, text=f"{1 - tolerance:.2f} to {1 + tolerance:.2f}"),
         max(abs(r - 1) for r in ratios), f"{min(ratios):.3f} to {max(ratios):.3f}")
    for sensors in X3_ERROR_LIMITS:
        c = coupled.montecarlo["summary"][f"{sensors}/{cfg.axis}"]
        if "ise_ratio_within_tolerance" not in c:
            continue
        # the spread over the random boxes, two-sided with the tolerance of Table 2's cases above: 95 % of the
        # boxes, as every other Monte Carlo figure is held at its 95th percentile
        _row(out, f"coupled 2-DOF gimbal, MC ({sensors}): ISE coupled / one-axis in {1 - tolerance:.2f}-"
             f"{1 + tolerance:.2f}, boxes", Limit(">=", COUPLED_ISE_SHARE, text=f">= {100 * COUPLED_ISE_SHARE:.0f} %"),
             c["ise_ratio_within_tolerance"],
             f"{100 * c['ise_ratio_within_tolerance']:.0f} % (P95 {c['ise_ratio_p95']:.3f}, "
             f"{c['ise_ratio_min']:.2f}-{c['ise_ratio_max']:.2f})")
    return out


def criteria(cfg: AxisConfig, doc: dict, schedule: GainSchedule, points: pd.DataFrame, validation, table2, montecarlo,
             sensitivity: pd.DataFrame | None = None, coupled=None) -> list[Criterion]:
    """Every release criterion of the axis that its inputs allow (a missing input, None: its rows are left
    out): ``validation`` (:class:`design.studies.validation.ValidationResult`), ``table2``
    (:class:`design.studies.table2.Table2Result`), ``montecarlo`` (this axis's
    :class:`design.studies.montecarlo.AxisMonteCarlo`), ``sensitivity`` the X1 study
    (:func:`design.studies.x1.x1_sensitivity`), ``coupled`` the
    :class:`design.studies.coupled_result.CoupledResult` (reports/coupled.json)."""
    out = _grid_criteria(cfg, doc, schedule, points)
    if validation is not None:
        out += _validation_criteria(cfg, validation) + _robust_criteria(cfg, validation)
    out += _margin_criteria(cfg, schedule)
    if table2 is not None:
        out += _table2_criteria(cfg, table2)
    if montecarlo is not None:
        out += _montecarlo_criteria(cfg, schedule, montecarlo) + _service_criteria(cfg, montecarlo) \
            + _beyond_criteria(cfg, montecarlo)
    if sensitivity is not None:
        cost = float(sensitivity.loc[sensitivity.x1_factor != 1.0, "cost_increase_pct"].max())
        _row(out, "X1 off by +-50 %: cost of the nominal gains over the plant's optimum, max",
             Limit("<=", COST_LIMIT_PCT, " %"), cost, f"{cost:.2f} %")
    if coupled is not None:
        out += _coupled_criteria(cfg, coupled)
    return out
