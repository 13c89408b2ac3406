"""What a PID can do for the loading sag at all: the front between the sag and the corner Ms.

When the luggage is placed (the box level, the integrator empty) the box sags under its holding
torque until the integrator has taken it up; the adaptive controller meets the sag with the gains of
the box as it was estimated before, so the gains that decide it are one fixed PID from the start.
Here every PID of a log-spaced grid of (Kp, Ki, Kd) meets Table 2's worst loading case with the true X
and no estimator (the best any scheduled gain could do there, the estimator's delay aside), and its
sensitivity peak Ms is taken at the 16 loop corners of ``[uncertainty]`` on the loaded box and on the
empty one (the gains run on both). The front: per Ms bound the smallest sag any PID of the grid
reaches within it. Where the front at Ms 2 lies above the 2 deg target, no PID reaches the target
without giving up the robustness the design keeps; that is a limit with a derived basis.
"""

from __future__ import annotations

import numpy as np

from ..config import AxisConfig
from ..model.loop import dense_grid, is_stable, loop_response, stacked
from ..model.variant import loop_corners
from ..runtime.schedule import GainSchedule
from .simulate import EXACT, GivenGainsBatch, PlantSetup, simulate_batch

__all__ = ["loading_front", "front_limit", "as_array", "run", "main", "MS_BOUNDS", "GRID"]

MS_BOUNDS = (1.5, 1.75, 2.0, 2.5, 3.0, 4.0)
"""The Ms bounds the front is read at."""
GRID = {"kp": (0.3, 60.0, 17), "ki": (0.3, 300.0, 16), "kd": (0.02, 5.0, 11)}
"""Per gain (lowest, highest, points, log-spaced): the PIDs tried."""
SAG_TIME = 2.0
"""s simulated after the luggage is placed (the sag's peak comes within the first second)."""
FREQUENCIES = 600
"""Points of the log frequency grid the corner Ms is taken on."""


def _pids() -> np.ndarray:
    axes = [np.geomspace(lo, hi, n) for lo, hi, n in GRID.values()]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1)


def _worst_case(cfg: AxisConfig):
    """The Table 2 case with the largest holding torque (the worst sag)."""
    return max(cfg.cases, key=lambda c: abs(c.x[1] / c.x[2]))


def loading_front(cfg: AxisConfig, doc: dict) -> dict:
    """The front for the axis's worst Table 2 loading case (``doc``: the axis's surface document, for the
    runtime's PID constants): per PID of :func:`_pids` its sag (deg) and corner Ms on the loaded box and
    on the empty one (max over the 16 corners; inf where a corner loop is unstable), and two fronts: per
    bound of :data:`MS_BOUNDS` the smallest sag within it and its PID, with Ms on the loaded box
    ("loaded": the loaded box's gains from the start, as with an estimator that knows the box at once)
    and on both ("both": one PID through the loading, as with no identification before the peak), and the
    first within the configuration's gain bounds ("design_box": what the design may choose today)."""
    case, gains = _worst_case(cfg), _pids()
    n = gains.shape[1]
    schedule = GainSchedule(doc)
    dt = cfg.controller.sample_time
    x = np.repeat(np.asarray(case.x, float)[:, None], n, axis=1)
    ctrl = GivenGainsBatch(schedule, n, dt, gains=gains)
    still = cfg.experiment_profile()          # the platform still until its start: the loading alone
    duration = min(SAG_TIME, still.start)
    log = simulate_batch(PlantSetup.from_config(cfg, x), ctrl, still, duration, dt, sensors=EXACT)
    sag = np.degrees(np.abs(log.theta).max(axis=0))
    corners = loop_corners(cfg)
    ms = {name: _corner_ms(gains, xb, corners) for name, xb in
          (("loaded", np.asarray(case.x, float)), ("empty", np.asarray(schedule.x_empty, float)))}
    both = np.maximum(ms["loaded"], ms["empty"])
    boxed = _in_design_box(cfg, gains)
    fronts = {"loaded": _front(sag, ms["loaded"], gains), "both": _front(sag, both, gains),
              "design_box": _front(np.where(boxed, sag, np.nan), ms["loaded"], gains)}
    return {"case": case.name, "holding_nm": float(abs(case.x[1] / case.x[2])), "gains": gains.tolist(),
            "sag_deg": _json_list(sag), "ms_loaded": _json_list(ms["loaded"]), "ms_empty": _json_list(ms["empty"]),
            "fronts": fronts}


def _in_design_box(cfg: AxisConfig, gains) -> np.ndarray:
    """Per PID whether it lies within the configuration's gain bounds ([gains]); a fixed gain (roll's Kp
    at the paper's 1.2) at the grid's value nearest to it."""
    keep = np.ones(gains.shape[1], dtype=bool)
    for k, name in enumerate(("kp", "ki", "kd")):
        g = cfg.gains[name]
        if g.fixed is not None:
            values = np.unique(gains[k])
            keep &= gains[k] == values[np.argmin(np.abs(values - g.fixed))]
        else:
            keep &= (gains[k] >= g.lower) & (gains[k] <= g.upper)
    return keep


def _json_list(values) -> list:
    """A list for JSON: None where a value is not finite (an unstable loop's Ms)."""
    return [float(v) if np.isfinite(v) else None for v in values]


def as_array(values) -> np.ndarray:
    """:func:`_json_list`'s list back as an array: inf where None."""
    return np.array([np.inf if v is None else v for v in values], dtype=float)


CHUNK = 128
"""PIDs whose corner responses are evaluated at once (memory: 16 corners times the frequencies each)."""


def _corner_ms(gains, x, corners) -> np.ndarray:
    """Per PID the largest Ms over the corner loops on the box X (inf where a corner loop is unstable)."""
    c, kt = stacked(corners)
    w = dense_grid(n=FREQUENCIES)[None, None, :]
    out = np.empty(gains.shape[1])
    for k in range(0, gains.shape[1], CHUNK):
        g = gains[:, k:k + CHUNK][:, :, None, None] * kt[None, None, :, :]          # (3, n, m, 1)
        re, im = loop_response(g[0], g[1], g[2], x[0], x[2], w, c)
        out[k:k + CHUNK] = (1 / np.sqrt(np.min((1 + re) ** 2 + im ** 2, axis=2))).max(axis=1)
    for j in range(gains.shape[1]):
        kp, ki, kd = gains[:, j]
        if not all(is_stable(t * kp, t * ki, t * kd, x[0], x[2], lc) for lc, t in corners):
            out[j] = np.inf
    return out


def _front(sag, ms, gains) -> list[dict]:
    """Per bound of :data:`MS_BOUNDS` the smallest sag within it, its PID and Ms (None: no PID within it)."""
    out = []
    for bound in MS_BOUNDS:
        inside = np.flatnonzero((ms <= bound) & np.isfinite(sag))
        if len(inside) == 0:
            out.append({"ms_bound": bound, "sag_deg": None, "gains": None, "ms": None})
            continue
        j = int(inside[np.argmin(sag[inside])])
        out.append({"ms_bound": bound, "sag_deg": float(sag[j]), "gains": gains[:, j].tolist(), "ms": float(ms[j])})
    return out



def run(n_jobs: int = 2) -> dict:
    """The front of both axes with the committed surfaces: {"axes": {axis: :func:`loading_front`}, "settings"}."""
    from joblib import Parallel, delayed

    from ..artefacts import SURFACES, Artefacts
    from ..config import load_axis
    from ..runtime.contract import AXES
    from ..runtime.reading import read_document

    docs = {a: read_document(Artefacts(SURFACES).surface(a)) for a in AXES}
    parts = Parallel(n_jobs=min(n_jobs, len(AXES)))(delayed(loading_front)(load_axis(a), docs[a]) for a in AXES)
    return {"axes": dict(zip(AXES, parts)),
            "settings": {"grid": {k: list(v) for k, v in GRID.items()}, "ms_bounds": list(MS_BOUNDS),
                         "sag_time_s": SAG_TIME, "frequencies": FREQUENCIES}}


def front_limit(axis_front: dict, bound: float, front: str = "loaded") -> float | None:
    """The smallest sag (deg) the ``front`` reaches within Ms ``bound`` ("loaded": the best any scheduled
    gain can do there), interpolated in Ms between the bounds the front is read at; None where none is."""
    pts = [(f["ms_bound"], f["sag_deg"]) for f in axis_front["fronts"][front] if f["sag_deg"] is not None]
    if not pts or bound < pts[0][0]:
        return None
    ms, sag = zip(*pts)
    return float(np.interp(bound, ms, sag))


def main(out=None, n_jobs: int = 2) -> int:
    import sys
    import time

    from ..atomic import atomic_write_text, study_json

    t0 = time.perf_counter()
    result = run(n_jobs)
    if out is not None:
        atomic_write_text(out, study_json(result))
    for axis, r in result["axes"].items():
        line = ", ".join(f"Ms {f['ms_bound']:g}: {f['sag_deg']:.2f} deg" for f in r["fronts"]["loaded"]
                         if f["sag_deg"] is not None)
        print(f"{axis} ({r['case']}, {r['holding_nm']:.2f} N m): {line}")
    print(f"front: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0
