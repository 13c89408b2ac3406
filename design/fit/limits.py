"""Safe motion limits: per box, the shortest platform ramp that keeps the envelope over the
uncertainty box (docs/method.md §14).

The gains keep the envelope (Table 2's: overshoot <= 2 deg, settling <= 2.45 s) on the design's
plant and motion. On the gimbal that ships, within ``[uncertainty]``, a heavy box with a large
offset leaves it on a fast ramp whatever the gains: the motor saturates, or the best PID for the
plant still lags. For such boxes the design exports the shortest ramp (s) at which the scheduled
gains keep the envelope at every case searched: every corner of the uncertainty box
(:data:`design.model.variant.PARAMETERS`) and the tilt's ends in both directions.

The search, per column of the exported table (:func:`limit_points`), all columns at once:

1. at the fastest ramp (``uncertainty.ramp[0]``), a coordinate ascent over the cases (flip one
   parameter at a time, keep the worst) from two starts: the columns that keep the envelope there
   have the fastest ramp as their limit;
2. for the others, a bisection in the ramp on the worst cases found so far (one set for the
   axis: the worst case of one column is often the worst of its neighbours);
3. at the ramp found, the ascent again; a worse case that breaks the envelope joins the set and
   the bisection resumes above; the slowest ramp considered (``motion_limits.slowest``) and the
   slowest ramp of the uncertainty box are checked the same way, so that a robot moving slower
   than the limit is inside too.

Each case runs the runtime's PID on the sampled loop (:class:`design.model.sampled.SampledLoop`),
the measurements delayed and biased, the box starting level with its luggage held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import AxisConfig
from ..model.luggage import boxes
from ..model.sampled import N_PARAMS, SampledLoop
from ..model.variant import PARAMETERS, ranges
from ..runtime.contract import MOTION_QUANTITY
from .paper import TABLE2_ENVELOPE

__all__ = ["LimitSearch", "worst_case", "LimitResult", "limit_points", "motion_limits", "CASE_NAMES",
           "envelope_violation", "limits_section", "axis_limits", "x1_range"]

CASE_NAMES = (*PARAMETERS, "x1", "tilt", "direction")
"""A case: one end of each parameter of the uncertainty box, of X1 (the luggage's centre of gravity,
shallow or deep: the schedule does not know it), the tilt's end and the direction."""
X1_CASE = CASE_NAMES.index("x1")
MAX_ROUNDS = 6
"""Bisections resumed after the ascent found a worse case, at most."""
MAX_PASSES = 4
"""Passes of the coordinate ascent, at most (one pass flips every coordinate once)."""
LADDER = 1.1
"""Ratio of the ramps checked above a limit found, up to the uncertainty box's slowest."""
POOL_SIZE = 6
"""Cases per point the bisection runs: the worst of the axis's pool for that point."""
SHORT_FACTOR = 1.1
"""The short loop covers ramps up to this factor times the uncertainty box's slowest."""
WINDOW_EXTRA = 0.15
"""s the return is watched beyond the settling the envelope allows (settling_s - margin)."""


@dataclass
class LimitResult:
    """The limits of an axis at its columns: ``ramp`` (s, per point), whether each point keeps the
    envelope at the slowest ramp considered (``feasible``), the worst case found at the limit
    (``cases``, binary, :data:`CASE_NAMES`), its overshoot (deg) and settling (s), and the number
    of simulated runs."""

    x: np.ndarray          # (3, n)
    gains: np.ndarray      # (3, n)
    ramp: np.ndarray       # (n,)
    feasible: np.ndarray   # (n,) bool
    cases: np.ndarray      # (n, len(CASE_NAMES)) of 0/1
    overshoot: np.ndarray  # (n,) deg at the limit, the worst case
    settling: np.ndarray   # (n,) s
    runs: int


def envelope_violation(overshoot, settling, cfg: AxisConfig, margins: bool = True) -> np.ndarray:
    """max(overshoot / its bound, settling / its bound), the bounds the envelope less the margins
    (``margins``) or the envelope itself: > 1 outside."""
    ml = cfg.motion_limits
    ov_m, st_m = (ml.overshoot_margin, ml.settling_margin) if margins else (0.0, 0.0)
    return np.maximum(np.asarray(overshoot) / (TABLE2_ENVELOPE["overshoot_deg"] - ov_m),
                      np.asarray(settling) / (TABLE2_ENVELOPE["settling_s"] - st_m))


class LimitSearch:
    """The runs of one axis: cases (binary rows, :data:`CASE_NAMES`) -> the sampled loop's parameters.
    Two compiled loops: one for ramps up to a little over the uncertainty box's slowest (most runs),
    one for ramps up to the slowest considered (a longer horizon)."""

    def __init__(self, cfg: AxisConfig):
        self.cfg = cfg
        window = TABLE2_ENVELOPE["settling_s"] - cfg.motion_limits.settling_margin + WINDOW_EXTRA
        self.short_max = min(SHORT_FACTOR * cfg.uncertainty.ramp[1], cfg.motion_limits.slowest)
        self.loops = (SampledLoop(cfg, self.short_max, window=window),
                      SampledLoop(cfg, cfg.motion_limits.slowest, window=window))
        ends = ranges(cfg)
        self.ends = np.array([ends[p] for p in PARAMETERS] + [(0.0, 1.0), cfg.uncertainty.tilt, (1.0, -1.0)],
                             dtype=float)
        self.tilt = math.radians(cfg.scenario.tilt_deg)
        self.runs = 0

    def params(self, gains, x, cases, ramp) -> np.ndarray:
        """(N_PARAMS, m) for m runs: gains (3, m), X (4, m: X1 at its shallow end, X2, X3, X1 at its
        deep end), cases (m, 11) of 0/1, ramps (m,)."""
        values = np.take_along_axis(self.ends[None, :, :], cases[:, :, None].astype(int), axis=2)[:, :, 0]
        p = np.empty((N_PARAMS, len(cases)))
        p[0:3], p[3], p[4:6] = gains, np.where(cases[:, X1_CASE] == 1, x[3], x[0]), x[1:3]
        p[6:14] = values[:, :len(PARAMETERS)].T
        p[14] = ramp
        p[15] = values[:, -2] * values[:, -1] * self.tilt
        return p

    def violation(self, gains, x, cases, ramp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(violation, overshoot deg, settling s) of each run (columns of gains and x, rows of cases)."""
        params = self.params(gains, x, cases, np.broadcast_to(ramp, (len(cases),)))
        ov, st = np.zeros(len(cases)), np.zeros(len(cases))
        short = params[14] <= self.short_max
        for loop, which in zip(self.loops, (short, ~short)):
            if which.any():
                ov[which], st[which] = loop.evaluate(params[:, which])
        self.runs += len(cases)
        return envelope_violation(ov, st, self.cfg), ov, st

    def worst(self, gains, x, pools, ramp) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The worst case of each point's pool (n, k, 10) at its ramp (n,): (cases, v, overshoot, settling)."""
        n, k = pools.shape[:2]
        owner = np.repeat(np.arange(n), k)
        v, ov, st = (a.reshape(n, k) for a in self.violation(gains[:, owner], x[:, owner],
                                                               pools.reshape(n * k, -1), np.repeat(ramp, k)))
        j, r = np.argmax(v, axis=1), np.arange(n)
        return pools[r, j], v[r, j], ov[r, j], st[r, j]

    def ascend(self, gains, x, start, ramp) -> tuple[np.ndarray, np.ndarray]:
        """Coordinate ascent of the violation from ``start`` (n, 10) for each point at its ramp: flip
        each coordinate, keep the worst flip, until none is worse. Returns (cases, v)."""
        n, m = start.shape
        cases = start.copy()
        v = self.violation(gains, x, cases, ramp)[0]
        active = np.arange(n)
        for _ in range(MAX_PASSES):
            if active.size == 0:
                break
            flips = np.repeat(cases[active], m, axis=0)
            flips[np.arange(len(flips)), np.tile(np.arange(m), active.size)] ^= 1
            owner = np.repeat(active, m)
            vf = self.violation(gains[:, owner], x[:, owner], flips, ramp[owner])[0].reshape(active.size, m)
            best = np.argmax(vf, axis=1)
            better = vf[np.arange(active.size), best] > v[active] * (1 + 1e-9)
            rows = np.nonzero(better)[0]
            cases[active[rows]] = flips[rows * m + best[rows]]
            v[active[rows]] = vf[rows, best[rows]]
            active = active[rows]
        return cases, v


def _starts(n: int) -> list[np.ndarray]:
    """Two starts of the ascent: the slowest, weakest motor with the highest pivot, the steep tilt
    in each direction, the biases with it and against it."""
    idx = {name: j for j, name in enumerate(CASE_NAMES)}
    base = np.zeros(len(CASE_NAMES), dtype=np.int8)
    for name in ("torque_lag", "damping", "friction", "pivot_height", "delay", "tilt"):
        base[idx[name]] = 1  # the high end
    other = base.copy()
    other[[idx["direction"], idx["imu_bias"], idx["gyro_bias"]]] = 1
    return [np.tile(base, (n, 1)), np.tile(other, (n, 1))]


def worst_case(search: LimitSearch, gains, x, ramp, pools=None) -> tuple[np.ndarray, np.ndarray]:
    """The ascent from the worst case of each point's pool (n, k, 10), or without pools from both
    :func:`_starts`: the worst case found for each point and its violation."""
    n = x.shape[1]
    starts = [search.worst(gains, x, pools, ramp)[0]] if pools is not None else _starts(n)
    best_c, best_v = None, None
    for start in starts:
        c, v = search.ascend(gains, x, start, ramp)
        if best_v is None:
            best_c, best_v = c, v
        else:
            worse = v > best_v
            best_c[worse], best_v[worse] = c[worse], v[worse]
    return best_c, best_v


def _pools(search: LimitSearch, gains, x, pool: np.ndarray, ramps) -> np.ndarray:
    """Per point, the :data:`POOL_SIZE` cases of the axis's ``pool`` (k, 10) that are worst for it at
    the ``ramps`` (each (n,)) given, in one array (n, POOL_SIZE, 10)."""
    n, k = x.shape[1], len(pool)
    if k <= POOL_SIZE:
        return np.broadcast_to(pool, (n, k, pool.shape[1])).copy()
    owner = np.repeat(np.arange(n), k)
    score = np.zeros((n, k))
    for ramp in ramps:
        v = search.violation(gains[:, owner], x[:, owner], np.tile(pool, (n, 1)), np.repeat(ramp, k))[0]
        score = np.maximum(score, v.reshape(n, k))
    keep = np.argsort(-score, axis=1)[:, :POOL_SIZE]
    return pool[keep]


def _ladder(lo, cfg: AxisConfig) -> list[np.ndarray]:
    """Per point, the ramps checked above ``lo`` up to the uncertainty box's slowest: ratio
    :data:`LADDER`, and that slowest ramp itself (a robot moving slower than its limit must be inside
    too: settling is measured from the motion's start, so the violation need not fall with the ramp)."""
    careful = cfg.uncertainty.ramp[1]
    out = []
    for r in np.atleast_1d(lo):
        rungs = [r * LADDER ** k for k in range(1, 64) if r * LADDER ** k < careful]
        out.append(np.array(rungs + ([careful] if careful > r else [])))
    return out


def _bisect(search: LimitSearch, gains, x, pools, lo, hi, tol: float) -> np.ndarray:
    """Per point, the shortest ramp in (lo, hi] at which its pool keeps the envelope, to ``tol``
    (inside at hi, outside at lo assumed)."""
    lo, hi = lo.copy(), hi.copy()
    idx = np.nonzero(hi / lo > tol)[0]
    while idx.size:
        mid = np.sqrt(lo[idx] * hi[idx])
        good = search.worst(gains[:, idx], x[:, idx], pools[idx], mid)[1] <= 1
        hi[idx[good]], lo[idx[~good]] = mid[good], mid[~good]
        idx = idx[hi[idx] / lo[idx] > tol]
    return hi


def _shortest_safe(search: LimitSearch, gains, x, pools, lo, cfg: AxisConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per point, the shortest ramp r >= ``lo`` at which every case of its pool keeps the envelope,
    at r and at every ramp of :func:`_ladder` above it; (ramp, found): the slowest considered and
    False where none is inside."""
    slowest, tol = cfg.motion_limits.slowest, 1 + cfg.motion_limits.resolution
    n = x.shape[1]
    limit, found = lo.copy(), np.zeros(n, bool)
    todo = np.ones(n, bool)
    while todo.any():
        idx = np.nonzero(todo)[0]
        inside = search.worst(gains[:, idx], x[:, idx], pools[idx], limit[idx])[1] <= 1
        # outside at the lower end: bisect up to the slowest, if the slowest is inside
        out = idx[~inside]
        if out.size:
            at_top = search.worst(gains[:, out], x[:, out], pools[out], np.full(out.size, slowest))[1] <= 1
            for i in out[~at_top]:
                limit[i], todo[i] = slowest, False
            up = out[at_top]
            if up.size:
                limit[up] = _bisect(search, gains[:, up], x[:, up], pools[up], limit[up], np.full(up.size, slowest),
                                    tol)
        # then every rung above the ramp found up to the careful ramp; the highest rung outside is the new lower end
        check = idx[inside].tolist() + [i for i in out if todo[i]]
        ladders = _ladder(limit[check], cfg)
        owner = np.concatenate([[i] * len(r) for i, r in zip(check, ladders)] + [[]]).astype(int)
        rungs = np.concatenate(ladders + [np.zeros(0)])
        bad = {}
        if owner.size:
            v = search.worst(gains[:, owner], x[:, owner], pools[owner], rungs)[1]
            for i, r, vv in zip(owner, rungs, v):
                if vv > 1:
                    bad[i] = max(bad.get(i, 0.0), r)
        for i in check:
            if i in bad:
                limit[i] = bad[i] * (1 + 1e-9)  # outside there: search above it
            else:
                found[i], todo[i] = True, False
    return limit, found


def motion_limits(cfg: AxisConfig, gains, x, x1_range=None) -> LimitResult:
    """The shortest ramp keeping the envelope at each of the points X (3, n) with their gains (3, n),
    over the uncertainty box and X1 in ``x1_range`` (2, n; default X's own), for that ramp and every
    slower one up to the uncertainty box's slowest (the module's docstring)."""
    gains, x3 = np.asarray(gains, float).reshape(3, -1), np.asarray(x, float).reshape(3, -1)
    ends = np.vstack([x3[0], x3[0]]) if x1_range is None else np.asarray(x1_range, float).reshape(2, -1)
    x = np.vstack([ends[0], x3[1:], ends[1]])
    n = x.shape[1]
    search = LimitSearch(cfg)
    fastest, careful = cfg.uncertainty.ramp[0], cfg.uncertainty.ramp[1]
    first = worst_case(search, gains, x, np.full(n, fastest))[0]
    pool = np.unique(first, axis=0)
    limit = np.full(n, fastest)
    todo = np.ones(n, bool)
    for _ in range(MAX_ROUNDS):
        idx = np.nonzero(todo)[0]
        if idx.size == 0:
            break
        g, xx = gains[:, idx], x[:, idx]
        pools = _pools(search, g, xx, pool, (limit[idx], np.sqrt(limit[idx] * careful), np.full(idx.size, careful)))
        limit[idx], found = _shortest_safe(search, g, xx, pools, limit[idx], cfg)
        # the ascent at the limit and at the careful ramp: a worse case joins the pool ...
        c1, v1 = worst_case(search, g, xx, limit[idx], pools)
        c2, v2 = worst_case(search, g, xx, np.maximum(limit[idx], careful), pools)
        new = np.vstack([c1[v1 > 1], c2[v2 > 1]])
        known = {tuple(c) for c in pool}
        new = np.unique(np.array([c for c in new if tuple(c) not in known], dtype=np.int8).reshape(-1, pool.shape[1]),
                        axis=0)
        todo[:] = False
        todo[idx[found & ((v1 > 1) | (v2 > 1))]] = True
        if len(new):
            # ... and every other point is checked against the new cases: the search resumes where they break it
            pool = np.vstack([pool, new])
            others = np.nonzero(~todo & (limit < cfg.motion_limits.slowest))[0]
            shared = np.broadcast_to(new, (others.size, *new.shape))
            for ramp in ((limit[others], np.maximum(limit[others], careful)) if others.size else ()):
                todo[others[search.worst(gains[:, others], x[:, others], shared, ramp)[1] > 1]] = True
    pools = _pools(search, gains, x, pool, (limit, np.maximum(limit, careful)))
    worst, v_limit, ov, st = search.worst(gains, x, pools, limit)
    v_slow = search.worst(gains, x, pools, np.maximum(limit, careful))[1]
    feasible = (v_limit <= 1) & (v_slow <= 1)
    return LimitResult(x3, gains, limit, feasible, worst, ov, st, search.runs)


def x1_range(cfg: AxisConfig, levels) -> np.ndarray:
    """(2, n): X1 of the luggage of each level at the shallowest and the deepest centre of gravity the
    Monte Carlo draws (``montecarlo.cg_depth``): the boxes a point of the table stands for."""
    mass = np.asarray(cfg.physical.luggage_mass, float)[np.asarray(levels)]
    zero = np.zeros(len(mass))
    return np.vstack([boxes(cfg, mass, zero + depth, zero)[0] for depth in cfg.montecarlo.cg_depth])


def limit_points(cfg: AxisConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The columns of the exported table: per level, u = X2 / a = linspace(-1, 1, columns). Returns
    (X (3, m) of the columns with u >= 0, the level of each, and its column index); the limit is
    even in X2 (the search covers both directions and both bias signs)."""
    ml, grid = cfg.motion_limits, cfg.grid
    u = np.linspace(-1.0, 1.0, ml.columns)
    half = np.nonzero(u >= -1e-12)[0]
    xs, levels, cols = [], [], []
    for level in range(len(grid.x3)):
        for j in half:
            xs.append(cfg.point(level, float(u[j]) * grid.x2_halfwidth[level]))
            levels.append(level)
            cols.append(int(j))
    return np.array(xs).T, np.array(levels), np.array(cols)



def limits_section(cfg: AxisConfig, result: LimitResult, level_of, columns) -> dict:
    """The ``motion_limits`` section of the surface JSON (docs/contract.md) from the limits at
    :func:`limit_points`'s columns (each point's level ``level_of`` and column index ``columns``): one row per level at
    u = linspace(-1, 1, columns), mirrored in X2; ramps rounded up to the millisecond."""
    ml, levels = cfg.motion_limits, len(cfg.grid.x3)
    values = np.full((levels, ml.columns), np.nan)
    row_of = [list(cfg.grid.domain.x3).index(v) for v in cfg.grid.x3]  # the table's rows: the domain's X3, ascending
    level_of = [row_of[level] for level in level_of]
    for level, col, ramp in zip(level_of, columns, result.ramp):
        values[level, col] = values[level, ml.columns - 1 - col] = math.ceil(ramp * 1000 - 1e-9) / 1000
    if np.isnan(values).any():
        raise ValueError(f"{cfg.axis}: motion limits missing at some columns of the table")
    infeasible = sorted({(int(level), int(c)) for level, col, ok in zip(level_of, columns, result.feasible) if not ok
                         for c in (col, ml.columns - 1 - col)})
    return {
        "quantity": MOTION_QUANTITY, "unit": "s",
        "tilt_deg": float(cfg.scenario.tilt_deg * cfg.uncertainty.tilt[1]),   # every tilt up to it
        "fastest": float(cfg.uncertainty.ramp[0]), "slowest": float(ml.slowest),
        "envelope": {"overshoot_deg": TABLE2_ENVELOPE["overshoot_deg"] - ml.overshoot_margin,
                     "settling_s": TABLE2_ENVELOPE["settling_s"] - ml.settling_margin},
        "values": [[min(max(float(v), cfg.uncertainty.ramp[0]), ml.slowest) for v in row] for row in values],
        "infeasible": [list(p) for p in infeasible],
    }


def axis_limits(cfg: AxisConfig, schedule) -> tuple[LimitResult, dict]:
    """The limits of an axis with the gains its schedule applies (``GainSchedule``) at the table's
    columns, and the JSON section."""
    x, levels, columns = limit_points(cfg)
    result = motion_limits(cfg, schedule.gains_array(x[1], x[2]), x, x1_range(cfg, levels))
    return result, limits_section(cfg, result, levels, columns)
