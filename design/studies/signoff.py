"""The release criteria of one axis's gains, computed from the stage outputs they come from: each row's
limit with its basis (a requirement, or an assumption with its reason: each threshold's docstring, the
report's basis page in full), the measured value and pass/FAIL, or stated (shown, never counted as a
pass). The report prints :func:`criteria` on its first page; the tests read them back from the PDF."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config import GAIN_NAMES, AxisConfig
from ..fit.paper import TABLE2_ENVELOPE
from ..fit.selection import GRID_LIMITS, gate_failures, relative_error
from ..model.loop import DiskMargin
from ..runtime.schedule import GainSchedule
from .capacity import RUNS, climbed_peaks
from .causes import KNOWN_CAUSES
from .front import front_limit
from .margins import domain_margins, level_margins, robust_ms
from .x1 import in_range, x1_range

__all__ = ["Criterion", "Limit", "causes", "KNOWN_CAUSES", "MS_TOLERANCE", "COST_LIMIT_PCT",
           "SETTLE_LIMIT_S", "X3_ERROR_LIMITS", "SATURATED_BOXES_SHARE", "criteria", "verdict", "scored",
           "bases", "robust_ms", "level_margins", "domain_margins", "floors", "x1_range", "loading_sag"]

MS_TOLERANCE = 1.005
"""Derived from the frequency grids, its size an assumption: the Ms constraint holds on the design's
``objective.frequency_points``, Ms is measured on 4000; the peak between two of them: up to 0.5 % above."""
COST_LIMIT_PCT = 2.0
"""Assumption (no requirement gives it): the scheduled gains may cost at most this much more than the
point optimum (%). J's tilt part is an ISE, so 2 % of J is about 1 % of RMS tilt (sqrt(1.02))."""
SETTLE_LIMIT_S = 2.0
"""Assumption: after a luggage change, the X3 estimate back within 5 % in at most this (s): the estimator's
target (``estimator.memory``'s reason), inside the envelope's 2.45 s settling, the gains there before it."""


@dataclass(frozen=True)
class Criterion:
    """One row: ``stated`` rows are shown, not scored (``ok`` meaningless); ``basis`` its limit's (:class:`Limit`)."""

    name: str
    limit: str
    value: str
    ok: bool
    stated: bool = False
    basis: str = ""

    @property
    def result(self) -> str:
        """What the page prints in the result column: pass, FAIL or stated."""
        return "stated" if self.stated else ("pass" if self.ok else "FAIL")


def floors(cfg: AxisConfig) -> dict[str, float]:
    """The floors the configuration sets on purpose, {"ki_lower": 2.5}: an optimised gain's lower bound above 0
    ([gains], its reason there). At 0 (it wants the other sign) or an upper bound the search's box stopped it."""
    return {f"{g}_lower": cfg.gains[g].lower for g in GAIN_NAMES
            if cfg.gains[g].fixed is None and cfg.gains[g].lower > 0}


def loading_sag(cfg: AxisConfig, table2) -> list[tuple[str, str, float]]:
    """(case, sensors, largest |theta| in deg) of every Table 2 case, exact and noisy sensors, while its
    luggage is loaded: Table 2's adaptive runs before the platform's start (the box level, the estimator at
    the empty box and the integrator empty at t = 0), their rows' ``sag_deg``."""
    return [(r["case"], r.get("sensors", "exact"), r["sag_deg"]) for r in table2.select(cfg.axis, "adaptive")]


@dataclass(frozen=True)
class Limit:
    """A release limit: ``value op bound`` passes; :meth:`label` is how the sign-off page prints it (the
    bound times ``scale`` with its ``unit``, or ``text``); ``basis`` the key of the note that argues it (the
    report's basis page). One object states and checks a limit: the page never prints one and tests another."""

    op: str
    bound: float
    unit: str = ""
    scale: float = 1.0
    text: str | None = None
    basis: str = ""

    def label(self) -> str:
        return self.text if self.text is not None else f"{self.op} {self.bound * self.scale:g}{self.unit}"

    def holds(self, value) -> bool:
        ops = {"<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, ">": lambda a, b: a > b, "==": lambda a, b: a == b}
        return bool(ops[self.op](value, self.bound))


INSIDE, OVERSHOOT = Limit("==", 1.0, text="100 %", basis="inside"), Limit("<=", TABLE2_ENVELOPE["overshoot_deg"],
                                                                          " deg", basis="envelope")
X3_ERROR_LIMITS = {"exact": 0.10, "noisy": 0.20}
"""Assumption: the X3 estimate's error at the end of a run, P95 over the Monte Carlo's boxes, by sensors;
noisy twice exact for the IMU's noise. Checked, not assumed, to be safe: the Ms-on-the-true-plant rows."""
COUPLED_TABLE2_X3_LIMITS = {"exact": 0.05, "noisy": 0.10}
"""Assumption: X3's error at the end of every coupled Table 2 case, by sensors, half the P95 limits: three named
boxes, each held at its own error (no tail to allow), the cases the design is shown on."""
ISE_OVER_ORACLE_LIMIT = 1.25
"""Assumption (no requirement gives it): Table 2, exact sensors, the adaptive ISE at most this times the
oracle's. ISE is the tilt squared, so 1.25 is 12 % more RMS tilt than gains made for the true box."""
OVERSHOOT_GAP_DEG = 0.2
"""Assumption: the Monte Carlo's P95 overshoot at most this above the true X's: a tenth of the envelope."""
PHASE_MARGIN_DEG, GAIN_MARGIN_DB = 29.0, 6.0
"""Derived: the margins Ms <= 2 guarantees, 2 asin(1/(2 Ms)) = 28.96 deg and 20 log10(Ms/(Ms - 1)) = 6.02 dB."""
DISK_MARGIN_LIMIT = 0.5
"""Assumption: the balanced disk margin alpha at every corner: +-4.4 dB of gain and +-28 deg of phase at
once (Ms <= 2 alone guarantees only alpha >= 0.4): room beyond the corners for what the box does not hold."""
TORQUE_LIMIT_SHARE = 0.01
"""Assumption: in a service run at most this share of the samples at the torque limit: a moment there is
ordinary (the integrator's clamp bounds the windup), beyond it the linear design no longer describes the loop."""
COUPLED_ISE_SHARE = 0.95
"""The Monte Carlo's P95 convention: this share of the coupled boxes' ISE within tolerance of the one-axis run."""
SATURATED_BOXES_SHARE = 0.05
"""The Monte Carlo's P95 convention (1 box in 20 may lie outside a P95 figure): in a service run at most
this share of the boxes reach the torque limit at all; more, and the scenario needs a stronger motor."""
FASTER_OUTSIDE_SHARE = 0.5
"""Assumption: the motion limit is tight when 10 % faster leaves the envelope for more (most) boxes than this."""



def scored(rows) -> list[Criterion]:
    """The rows the verdict counts: every row but the stated ones."""
    return [c for c in rows if not c.stated]


def verdict(rows) -> tuple[bool, list[str]]:
    """(releasable, the failing criteria's names): releasable when every scored row passes (stated: neither)."""
    failed = [c.name for c in scored(rows) if not c.ok]
    return not failed, failed


def bases(rows) -> list[str]:
    """The rows' distinct bases in the order of their first row: the page numbers them 1, 2, ..."""
    return list(dict.fromkeys(c.basis for c in rows if c.basis))


def causes(rows) -> list[str]:
    """"<criterion>: <cause>" per failing row (the first :data:`KNOWN_CAUSES` key in its name; once per cause)."""
    out: list[str] = []
    for c in (c for c in scored(rows) if not c.ok):
        key = next((k for k in KNOWN_CAUSES if k in c.name), None)  # the first cause that names the row
        if key is not None and f"{key}: {KNOWN_CAUSES[key]}" not in out:
            out.append(f"{key}: {KNOWN_CAUSES[key]}")
    return out


def _row(out: list, name: str, limit: Limit, measured, shown: str) -> None:
    out.append(Criterion(name, limit.label(), shown, limit.holds(measured), basis=limit.basis))


def _share(share: float, basis: str) -> Limit:
    return Limit("<=", share, text=f"<= {100 * share:g} %", basis=basis)


def _pc(share: float, digits: int = 1) -> str:
    return f"{100 * share:.{digits}f} %"


def _deg(value: float) -> str:
    return f"{value:.2f} deg"


def _stated(out: list, name: str, shown: str, basis: str = "stated") -> None:
    out.append(Criterion(name, "none", shown, True, stated=True, basis=basis))


def _grid_criteria(cfg: AxisConfig, doc: dict, schedule: GainSchedule, points: pd.DataFrame) -> list[Criterion]:
    out: list[Criterion] = []
    solver = doc.get("provenance", {}).get("solver", {})
    _row(out, "grid points solved", Limit("==", solver.get("points"), text="all", basis="solved"),
         solver.get("solved"), f"{solver.get('solved')} / {solver.get('points')}")
    floor = floors(cfg)
    hits = [set(filter(None, str(s).split(";"))) for s in points.get("at_bound", pd.Series(dtype=str))]
    stopped = sum(bool(h - set(floor)) for h in hits)
    _row(out, "grid points with a gain at a bound of the search (optimiser stopped)",
         Limit("==", 0, text="0", basis="bound"), stopped, str(stopped))
    for name, value in ((k, v) for k, v in floor.items() if any(k in h for h in hits)):
        _stated(out, f"grid points with {name.split('_')[0]} at its floor {value:g}, set on purpose ([gains])",
                f"{sum(name in h for h in hits)} of {len(points)}", "bound")
    ratio = float(np.max(points["ms"] / np.array([cfg.max_sensitivity_at(x) for x in points["x3"]])))
    _row(out, "Ms at the grid points / design bound, max", Limit("<=", MS_TOLERANCE, basis="tolerance"), ratio,
         f"{ratio:.4f}")
    if "ms_corners" in points:
        corner = cfg.objective.corner_max_sensitivity
        ratio = float(points["ms_corners"].max() / corner)
        _row(out, f"Ms at the 16 loop corners at the grid points / corner bound {corner:g}, max",
             Limit("<=", MS_TOLERANCE, basis="corner"), ratio, f"{ratio:.4f}")
    fitted = schedule.gains_array(points["x2"], points["x3"])
    for k, gain in enumerate(("kp", "ki", "kd")):
        if "model" not in doc["gains"][gain]:
            continue
        opt = points[gain].to_numpy()
        err = float(relative_error(fitted[k], opt, np.abs(opt).max()).max())
        _row(out, f"{gain} surface error at the grid points, max", _share(GRID_LIMITS[gain], "fit"), err, _pc(err, 2))
        band = gate_failures(gain, lambda x2, x3, k=k: schedule.gains_array(x2, x3)[k], points, schedule.domain)
        _row(out, f"{gain} between levels within 70-130 % of the neighbours' optima",
             Limit("==", 0, text="pass", basis="fit"), len(band), "pass" if not band else "fail")
    return out


def _validation_criteria(cfg: AxisConfig, validation) -> list[Criterion]:
    out: list[Criterion] = []
    service = Limit("<=", cfg.objective.service_max_sensitivity, basis="service")
    table = validation.to_frame()
    ms = float(table["ms"].max())
    _row(out, f"Ms of the schedule over the validation grid ({len(validation)} points), max", service, ms, f"{ms:.3f}")
    cost = float(table["cost_increase_pct"].max())
    _row(out, "cost of the schedule over the point optimum there, max",
         Limit("<=", COST_LIMIT_PCT, " %", basis="cost"), cost, f"{cost:.2g} %")
    return _robust_criteria(cfg, table, out) if "ms_corners" in table else out


def _margin_criteria(cfg: AxisConfig, schedule: GainSchedule, validation, points: pd.DataFrame) -> list[Criterion]:
    """The classical margins' worst over the domain: the validation grid where it was run, else the design
    grid (the points the margin maps page draws), each with the point where it sits."""
    out: list[Criterion] = []
    table = validation.to_frame() if validation is not None else None
    pts, kind = (table, "validation") if table is not None and "x1" in table else (points, "design")
    m, delay, where = domain_margins(cfg, schedule, pts), max(cfg.uncertainty.loop_delay), f"the {kind} grid"
    for col, name, limit, scale, unit in (
            ("phase_margin_deg", f"phase margin over {where} ({len(pts)} points), smallest |PM|, min",
             Limit(">=", PHASE_MARGIN_DEG, " deg", basis="margins"), 1.0, "deg"),
            ("gain_margin_db", "gain margin there, min", Limit(">=", GAIN_MARGIN_DB, " dB", basis="margins"), 1.0,
             "dB"),
            ("delay_margin_s", "delay margin there, min", Limit(">", delay, text=f"> {1e3 * delay:g} ms (delay range)",
                                                                basis="delay"), 1e3, "ms")):
        k = int(np.nanargmin(m[col].to_numpy()))
        v = float(m[col].iloc[k])
        _row(out, name, limit, v, f"{scale * v:.1f} {unit} at X2 {m.x2.iloc[k]:.3g}, X3 {m.x3.iloc[k]:.4g}")
    return out


def sag_limit(cfg: AxisConfig, front: dict | None) -> Limit:
    """The loading sag's limit: the envelope's overshoot, or where the loading front
    (:mod:`design.studies.front`) shows that no scheduled gain within the service Ms reaches it, the
    front's sag there (derived: the best any PID does with the box known from the start)."""
    if front is None:
        return OVERSHOOT
    best = front_limit(front, cfg.objective.service_max_sensitivity)
    if best is None or best <= OVERSHOOT.bound:
        return Limit("<=", OVERSHOOT.bound, " deg", basis="front")
    return Limit("<=", round(best, 2), " deg", basis="front")


def _table2_criteria(cfg: AxisConfig, schedule: GainSchedule, table2, front: dict | None = None) -> list[Criterion]:
    out: list[Criterion] = []
    rows = table2.select(cfg.axis, "adaptive")
    ovs, settle = max(r["overshoot_deg"] for r in rows), max(r["settling_s"] for r in rows)
    settled = all(r["settled"] for r in rows)
    _row(out, "Table 2, adaptive (exact and noisy sensors): overshoot, max", OVERSHOOT, ovs, _deg(ovs))
    _row(out, "Table 2, adaptive: settling, max", Limit("<=", TABLE2_ENVELOPE["settling_s"], " s", basis="envelope"),
         settle if settled else np.inf, f"{settle:.2f} s" if settled else "not settled")
    case, sensors, sag = max(loading_sag(cfg, table2), key=lambda s: s[2])
    _row(out, "Table 2 cases, adaptive: luggage sag while loaded, max",
         sag_limit(cfg, front), sag, f"{_deg(sag)} ({case}, {sensors})")
    ise = max(q["ise_adaptive_over_oracle"] for q in table2.ise_ratio if q["axis"] == cfg.axis)
    _row(out, "Table 2 (exact sensors): ISE adaptive / oracle, max",
         Limit("<=", ISE_OVER_ORACLE_LIMIT, basis="oracle"), ise, f"{ise:.3f}")
    return out


def _montecarlo_criteria(cfg: AxisConfig, schedule: GainSchedule, montecarlo: dict) -> list[Criterion]:
    out: list[Criterion] = []
    s, n = montecarlo.summary, montecarlo.runs
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        t2 = s[f"table2/{sensors}"]
        _row(out, f"Monte Carlo ({n} boxes, {sensors}): inside the envelope", INSIDE, t2["inside_envelope"],
             _pc(t2["inside_envelope"]))
        gap = t2["overshoot_p95_deg"] - t2["overshoot_p95_true_x_deg"]
        _row(out, f"Monte Carlo ({sensors}): P95 overshoot - with the true X",
             Limit("<=", OVERSHOOT_GAP_DEG, " deg", basis="gap"), gap, f"{round(gap, 3) + 0.0:+.3f} deg")
        _row(out, f"Monte Carlo ({sensors}): X3 error at the end, P95", _share(x3_limit, "x3"), t2["x3_error_end_p95"],
             _pc(t2["x3_error_end_p95"]))
    for sensors in X3_ERROR_LIMITS:
        lc = s[f"load-change/{sensors}"]
        key, what = ("x3_settle_max_s", "max") if sensors == "exact" else ("x3_settle_p95_s", "P95")
        _row(out, f"luggage change ({sensors}): X3 within 5 % after, {what}",
             Limit("<=", SETTLE_LIMIT_S, " s", basis="settle"), lc[key], f"{lc[key]:.2f} s")
    service = Limit("<=", cfg.objective.service_max_sensitivity, basis="service")
    for key, when in (("x3_error_end_p95", "end of the run"), ("x3_error_end_of_loading_p95", "end of loading")):
        error = s["table2/noisy"][key]
        ms, _, _, more = robust_ms(cfg, schedule, error)
        _row(out, f"Ms on the true plant, X2 and X3 off by +-{100 * error:.1f} % (noisy P95, {when})", service,
             ms, f"{ms:.3f} (+{more:.3f} over right X)")
    return out


def _robust_criteria(cfg: AxisConfig, table: pd.DataFrame, out: list[Criterion]) -> list[Criterion]:
    ms, alpha = float(table["ms_corners"].max()), float(table["disk_corners"].min())
    service, corner = cfg.objective.service_max_sensitivity, cfg.objective.corner_max_sensitivity
    _row(out, f"Ms at the 16 loop corners over the validation grid ({len(table)} points), max",
         Limit("<=", service, text=f"<= {service:g} (design {corner:g})", basis="corner"), ms,
         f"{ms:.3f} ({ms / corner:.4f} x {corner:g})")
    dm, at = DiskMargin.of(alpha), DiskMargin.of(DISK_MARGIN_LIMIT)
    _row(out, "disk margin alpha there (balanced), min",
         Limit(">=", DISK_MARGIN_LIMIT, text=f">= {DISK_MARGIN_LIMIT:g} ({at.gain_db:.1f} dB, {at.phase_deg:.0f} deg)",
               basis="disk"),
         alpha, f"{alpha:.3f} ({dm.gain_db:.1f} dB, {dm.phase_deg:.0f} deg)")
    return out


def _service_criteria(cfg: AxisConfig, montecarlo) -> list[Criterion]:
    out: list[Criterion] = []
    s = montecarlo.summary
    for sensors in X3_ERROR_LIMITS:
        if f"uncertain/{sensors}" not in s:
            continue
        u = s[f"uncertain/{sensors}"]
        _row(out, f"uncertainty MC ({montecarlo.runs} boxes, {sensors}, ramp >= limit): inside, of the boxes carried",
             INSIDE, u["inside_envelope"], f"{_pc(u['inside_envelope'])} (true X {_pc(u['inside_envelope_true_x'])})")
        if "carried_without_safe_motion" in u:
            _row(out, f"uncertainty MC ({sensors}): boxes carried whose true X has no safe motion",
                 Limit("==", 0.0, text="none", basis="refuse"), u["carried_without_safe_motion"],
                 f"{_pc(u['carried_without_safe_motion'])} ({_pc(u['refused_share'])} refused)")
    if "uncertain/exact" in s:
        u, v = s["uncertain/exact"], s.get("uncertain/noisy", s["uncertain/exact"])
        _stated(out, "uncertainty MC: boxes moved slower than the 1 s ramp (exact / noisy)",
                f"{100 * u['slower_than_nominal_share']:.0f} / {100 * v['slower_than_nominal_share']:.0f} %")
        _stated(out, "uncertainty MC: boxes refused, no safe motion (exact / noisy)",
                f"{100 * u.get('refused_share', 0.0):.1f} / {100 * v.get('refused_share', 0.0):.1f} %")
        if "x3_error_end_p95" in u:   # the gains and limits read there: what it costs is scored above (inside)
            _stated(out, "uncertainty MC: X3 error against the effective X3 at the end, P95 (exact / noisy)",
                    f"{_pc(u['x3_error_end_p95'])} / {_pc(v['x3_error_end_p95'])}")
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        st, lc = s[f"stairs/{sensors}"], s[f"load-change/{sensors}"]
        _row(out, f"stairs ({sensors}): overshoot, max", OVERSHOOT, st["overshoot_max_deg"],
             _deg(st["overshoot_max_deg"]))
        if "x3_error_end_of_motion_p95" in st:
            _row(out, f"stairs ({sensors}): X3 error at the end of the first motion, P95", _share(x3_limit, "x3"),
                 st["x3_error_end_of_motion_p95"], _pc(st["x3_error_end_of_motion_p95"]))
        if "overshoot_max_deg" in lc:
            _row(out, f"luggage change ({sensors}): overshoot, max", OVERSHOOT, lc["overshoot_max_deg"],
                 _deg(lc["overshoot_max_deg"]))
        _torque_criteria(cfg, montecarlo, sensors, out)
    lc = montecarlo.limit_check
    if lc:
        sm = lc["summary"]
        _row(out, f"motion limit at {lc['boxes']} random boxes: inside at every case (1024)", INSIDE,
             sm["inside_share"], _pc(sm["inside_share"], 0))
        faster, own = sm["faster_outside_share"], sm.get("faster_outside_share_own_depth")
        _row(out, "motion limit 10 % faster: outside at some case (any CG depth; own depth)",
             Limit(">", FASTER_OUTSIDE_SHARE, text=f"> {100 * FASTER_OUTSIDE_SHARE:.0f} %", basis="faster"),
             -1.0 if faster is None else faster,
             "-" if faster is None else f"{100 * faster:.0f} % ({100 * (own or 0):.0f} %)")
    return out


def _torque_criteria(cfg: AxisConfig, montecarlo, sensors: str, out: list) -> None:
    """The service runs' torque rows: the gains scored on the boxes the motor can hold level through the
    run at the step frequency each climbed (:func:`design.studies.capacity.service_peaks` within
    ``plant.torque_limit``); the boxes it cannot are the hardware's, and the product's answer there
    (the stair limit the planner climbs at, or a refusal) is scored on its own row: none carried
    beyond the motor."""
    if montecarlo.draws is None or "torque_limit_share" not in montecarlo.figures("stairs", sensors):
        return
    limit = cfg.plant.torque_limit
    planned = all("step_frequency_hz" in montecarlo.figures(run, sensors) for run in RUNS)
    for scenario, peak in climbed_peaks(cfg, montecarlo, sensors).items():
        f = montecarlo.figures(scenario, sensors)
        share = np.asarray(f["torque_limit_share"], dtype=float)
        refused = np.asarray(f.get("stairs_refused", np.zeros(len(share), bool)), dtype=bool)
        level = (peak <= limit) & ~refused
        n = f" (of {int(level.sum())} held level)"     # the boxes the motor can hold level at their climb
        for what, value, bound, digits in (
                ("samples at the torque limit, max", float(share[level].max()) if level.any() else 0.0,
                 _share(TORQUE_LIMIT_SHARE, "torque"), 2),
                ("boxes reaching the torque limit, share", float(np.mean(share[level] > 0)) if level.any() else 0.0,
                 _share(SATURATED_BOXES_SHARE, "p95"), 1)):
            _row(out, f"{scenario} ({sensors}): {what}", bound, value, _pc(value, digits) + n)
        beyond = float(np.mean((peak > limit) & ~refused))
        how = "at the stair limit" if planned else "at full speed (no stair limit)"
        _row(out, f"{scenario} ({sensors}): boxes carried beyond the motor, {how}",
             Limit("==", 0.0, text="none", basis="capacity"), beyond,
             f"{_pc(beyond)} (peak {peak[~refused].max() if (~refused).any() else 0.0:.2f} N m)")


def _beyond_criteria(cfg: AxisConfig, montecarlo) -> list[Criterion]:
    """The product beyond the main grid's runs: coloured, biased IMU noise (held to the noisy
    sensors' limits), and boxes outside the design domain (the clamp: safe, its envelope stated)."""
    out: list[Criterion] = []
    s = montecarlo.summary
    if "table2/coloured" in s:
        t2, st = s["table2/coloured"], s["stairs/coloured"]
        _row(out, "Monte Carlo, coloured and biased IMU noise: inside the envelope", INSIDE, t2["inside_envelope"],
             _pc(t2["inside_envelope"]))
        _row(out, "coloured and biased IMU noise: X3 error at the end, P95", _share(X3_ERROR_LIMITS["noisy"], "x3"),
             t2["x3_error_end_p95"], _pc(t2["x3_error_end_p95"]))
        _row(out, "stairs, coloured and biased IMU noise: overshoot, max", OVERSHOOT, st["overshoot_max_deg"],
             _deg(st["overshoot_max_deg"]))
    if "outside-table2/noisy" in s:
        o, st = s["outside-table2/noisy"], s["outside-stairs/noisy"]
        safe = o["finite"] and st["finite"] and max(o["max_torque"], st["max_torque"]) <= cfg.plant.torque_limit
        _row(out, f"{montecarlo.runs} boxes outside the domain (noisy): torque finite, in limit",
             Limit("==", True, text="always", basis="safe"), safe, "yes" if safe else "NO")
        _stated(out, "outside the domain, Table 2: inside the envelope",
                f"{100 * o['inside_envelope']:.1f} % (max {o['overshoot_max_deg']:.1f} deg)")
        _stated(out, "outside the domain, stairs: overshoot, max", _deg(st["overshoot_max_deg"]))
    return out


def _coupled_criteria(cfg: AxisConfig, coupled) -> list[Criterion]:
    out: list[Criterion] = []
    axis, mc, tol = cfg.axis, coupled.montecarlo, coupled.settings["ise_tolerance"]
    for sensors, x3_limit in X3_ERROR_LIMITS.items():
        c = mc["summary"][f"{sensors}/{axis}"]
        _row(out, f"coupled 2-DOF gimbal, Monte Carlo ({sensors}): inside the envelope", INSIDE, c["inside_coupled"],
             _pc(c["inside_coupled"]))
        _row(out, f"coupled 2-DOF gimbal ({sensors}): X3 error at the end, P95", _share(x3_limit, "x3"),
             c["x3_error_end_p95_coupled"], _pc(c["x3_error_end_p95_coupled"]))
    rows = [t for t in coupled.table2 if t["axis"] == axis]
    for sensors, x3_limit in COUPLED_TABLE2_X3_LIMITS.items():
        if errors := [abs(t["coupled"]["x3_error_end"]) for t in rows if t["sensors"] == sensors]:
            _row(out, f"coupled 2-DOF, Table 2 ({sensors}): X3 error at the end, every case", _share(x3_limit, "x3"),
                 max(errors), _pc(max(errors)))
    span = lambda r: f"{min(r):.3f} to {max(r):.3f}"  # noqa: E731
    boxes = lambda g: (f"{_pc(g['within_tolerance'])} ({round((1 - g['within_tolerance']) * mc['runs'])} out, "  # noqa: E731
                       f"{g['min']:.2f}-{g['max']:.2f})")
    band = Limit("<=", tol, text=f"{1 - tol:.2f} to {1 + tol:.2f}", basis="coupled")
    share = Limit(">=", COUPLED_ISE_SHARE, text=f">= {100 * COUPLED_ISE_SHARE:.0f} %", basis="coupled-boxes")
    for ratios, key, where in ((coupled.base_motion_ratios(), "base_motion", "same base motion"),  # the one scored
                               (coupled.joint_tilt_ratios(), "after_geometry", "at joint tilt")):
        put = _row if where == "same base motion" else lambda o, n, lim, m, shown: _stated(o, n, shown, lim.basis)
        if t2 := [v for (_, a), v in ratios.items() if a == axis]:
            put(out, f"coupled 2-DOF, Table 2 (exact): ISE / one-axis, {where}", band, max(abs(r - 1) for r in t2),
                span(t2))
        if (g := mc.get("split", {}).get(axis, {}).get(key)) is not None:
            put(out, f"coupled 2-DOF, MC (exact): ISE / one-axis, {where}, in band", share, g["within_tolerance"],
                boxes(g))
    _stated(out, "coupled 2-DOF, Table 2 (exact, noisy): ISE / one-axis at robot tilt",
            span([t["ise_ratio"] for t in rows]), basis="coupled")
    for sensors in X3_ERROR_LIMITS:
        if "ise_ratio_within_tolerance" in (c := mc["summary"][f"{sensors}/{axis}"]):
            _stated(out, f"coupled 2-DOF, MC ({sensors}): ISE / one-axis at robot tilt, in band",
                    boxes({k: c[f"ise_ratio_{k}"] for k in ("within_tolerance", "p95", "min", "max")}),
                    basis="coupled-boxes")
    return out


def _x1_criteria(cfg: AxisConfig, sensitivity: pd.DataFrame) -> list[Criterion]:
    """Leaving X1 unscheduled, at the X1 study's factors, beside the X1 range the luggage's CG depth implies."""
    out: list[Criterion] = []
    factors = sorted(set(float(f) for f in sensitivity.x1_factor) - {1.0})
    lo, hi = x1_range(cfg)
    perturbed = sensitivity[sensitivity.x1_factor != 1.0]
    inside = in_range(cfg, sensitivity)  # scored: the X1 the luggage's CG depth gives
    if inside is not None:
        cost = float(inside.cost_increase_pct.max())
        ends = sorted(set(float(f) for f in inside.x1_factor))
        _row(out, f"X1 at the CG-depth ends (x{ends[0]:g}, x{ends[-1]:g}): nominal gains' cost, max",
             Limit("<=", COST_LIMIT_PCT, " %", basis="x1"), cost, f"{cost:.2f} %")
        wide = perturbed[~perturbed.index.isin(inside.index)]
        if len(wide):
            spread, cost = max(abs(f - 1) for f in factors), float(wide.cost_increase_pct.max())
            _stated(out, f"X1 off by +-{100 * spread:.0f} % (beyond the CG-depth range): nominal gains' cost, max",
                    f"{cost:.2f} %", basis="x1")
    else:  # a study that does not reach the range's ends: held at its own factors
        spread, cost = max(abs(f - 1) for f in factors), float(perturbed.cost_increase_pct.max())
        _row(out, f"X1 off by +-{100 * spread:.0f} % (CG depth: x{lo:.2f}-{hi:.2f}): nominal gains' cost, max",
             Limit("<=", COST_LIMIT_PCT, " %", basis="x1"), cost, f"{cost:.2f} %")
    return out


def criteria(cfg: AxisConfig, doc: dict, schedule: GainSchedule, points: pd.DataFrame, validation, table2, montecarlo,
             sensitivity: pd.DataFrame | None = None, coupled=None, front: dict | None = None) -> list[Criterion]:
    """Every release criterion of the axis its inputs allow (an input None: its rows left out; the margins over
    the validation grid, else the design grid): ``validation`` a ValidationResult, ``table2`` a Table2Result
    (its adaptive rows' sag while loaded too, :func:`loading_sag`), ``montecarlo`` this axis's AxisMonteCarlo,
    ``sensitivity`` the X1 study (:func:`design.studies.x1.x1_sensitivity`), ``coupled`` a CoupledResult,
    ``front`` this axis's loading front (:func:`design.studies.front.loading_front`)."""
    out = _grid_criteria(cfg, doc, schedule, points)
    if validation is not None:
        out += _validation_criteria(cfg, validation)
    out += _margin_criteria(cfg, schedule, validation, points)
    if table2 is not None:
        out += _table2_criteria(cfg, schedule, table2, front)
    if montecarlo is not None:
        out += _montecarlo_criteria(cfg, schedule, montecarlo) + _service_criteria(cfg, montecarlo) \
            + _beyond_criteria(cfg, montecarlo)
    if sensitivity is not None:
        out += _x1_criteria(cfg, sensitivity)
    if coupled is not None:
        out += _coupled_criteria(cfg, coupled)
    return out
