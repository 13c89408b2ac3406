"""Sweep: optimise the gains at every grid point of one axis, in parallel, with a cache.

The unit of parallel work is one luggage level (a row of 41 points): within a row each
point is warm-started from its neighbour, outwards from X2 = 0, so that the optima follow
one smooth branch. Rows run on all cores through joblib (``backend="dask"`` runs them on a
dask.distributed cluster instead). Each solved point is written to the cache at once,
keyed by the configuration's digest and the point's position, so a second sweep with
nothing changed solves nothing and an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_write_text
from .config import AxisConfig
from .tuning import PointResult, SolveFailure, TuningProblem

__all__ = ["sweep", "row_order", "cache_key", "DEFAULT_CACHE", "SweepFailed", "POINT_COLUMNS"]

DEFAULT_CACHE = Path(".cache") / "points"
POINT_COLUMNS = [f.name for f in fields(PointResult)]


class SweepFailed(RuntimeError):
    """Some grid points failed; the message names each one. ``table`` holds every point
    that did solve (they are in the cache too)."""

    def __init__(self, message, table):
        super().__init__(message)
        self.table = table


def row_order(n: int) -> list[tuple[int, int | None]]:
    """(index, warm-start index) pairs of a row of ``n`` points: the middle first, then
    outwards on each side, each point starting from its inner neighbour."""
    mid = n // 2
    order = [(mid, None)]
    order += [(i, i - 1) for i in range(mid + 1, n)]
    order += [(i, i + 1) for i in range(mid - 1, -1, -1)]
    return order


_RESULT_MODULES = ("plant.py", "scenario.py", "loop.py", "tuning.py", "sweep.py")


def cache_key(cfg: AxisConfig) -> str:
    """Digest of the configuration and of the source of every module that shapes a point's
    result, so that changing the objective or the plant invalidates the cache."""
    h = hashlib.sha256(cfg.digest().encode())
    here = Path(__file__).parent
    for name in _RESULT_MODULES:
        h.update((here / name).read_bytes())
    return h.hexdigest()


def _cache_dir(cfg: AxisConfig, cache: Path | None) -> Path | None:
    return None if cache is None else Path(cache) / f"{cfg.axis}-{cache_key(cfg)[:16]}"


_PROBLEMS: dict[str, TuningProblem] = {}


def _problem(cfg: AxisConfig) -> TuningProblem:
    """The axis's NLP, built once per worker process and configuration."""
    key = cfg.digest()
    if key not in _PROBLEMS:
        _PROBLEMS[key] = TuningProblem(cfg)
    return _PROBLEMS[key]


def _failed_row(level, x, message) -> dict:
    row = {c: math.nan for c in POINT_COLUMNS}
    row.update(level=level, x1=x[0], x2=x[1], x3=x[2], status=f"failed: {message}", success=False,
               iterations=0, retries=-1, at_bound="", stable=False)
    return row


def _solve_row(cfg: AxisConfig, level: int, cache: Path | None, inject: frozenset):
    """Solve one luggage level; returns (rows, number solved now, failure messages)."""
    x3 = cfg.grid.x3[level]
    x1 = float(cfg.physical.x1(cfg.grid.x3)[level])
    x2s = np.linspace(-cfg.grid.x2_halfwidth[level], cfg.grid.x2_halfwidth[level], cfg.grid.x2_points)
    rows: dict[int, dict] = {}
    gains: dict[int, np.ndarray] = {}
    solved, failures = 0, []
    problem = None
    for index, warm_index in row_order(len(x2s)):
        x = np.array([x1, x2s[index], x3])
        path = None if cache is None else cache / f"L{level}_I{index:03d}.json"
        if path is not None and path.exists():
            row = json.loads(path.read_text())
        else:
            problem = problem or _problem(cfg)
            warm = gains.get(warm_index)
            try:
                row = problem.solve_point(x, warm, level, inject_failure=(level, index) in inject,
                                          explore=warm_index is None).to_row()
            except SolveFailure as exc:
                failures.append(str(exc))
                rows[index] = _failed_row(level, x, str(exc))
                continue
            solved += 1
            if path is not None:
                atomic_write_text(path, json.dumps(row, sort_keys=True))
        rows[index] = row
        gains[index] = np.array([row["kp"], row["ki"], row["kd"]])
    return [rows[i] for i in sorted(rows)], solved, failures


def sweep(cfg: AxisConfig, *, n_jobs: int = -1, backend: str = "loky", cache: Path | None = DEFAULT_CACHE,
          inject_failures=(), allow_failures: bool = False, progress: bool = True) -> pd.DataFrame:
    """Optimise the gains at every grid point of ``cfg``; one row per point.

    Parameters
    ----------
    cfg : AxisConfig
    n_jobs : int
        joblib workers (-1: all cores).
    backend : str
        joblib backend: "loky" (local processes), "sequential", or "dask" (needs a
        ``distributed.Client`` connected by the caller, see :mod:`design.cli`).
    cache : Path or None
        Root of the per-point cache; None disables it.
    inject_failures : iterable of (level, index)
        Points made to fail (fault-injection tests).
    allow_failures : bool
        Keep going when points fail; failed rows have ``success = False`` and NaN gains.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`POINT_COLUMNS`, ordered by level then X2. ``DataFrame.attrs`` holds
        ``solved`` (points solved in this call) and ``seconds`` (wall time).

    Raises
    ------
    SweepFailed
        If a point fails and ``allow_failures`` is false; every solved point stays cached.
    """
    from joblib import Parallel, delayed

    t0 = time.perf_counter()
    cache_dir = _cache_dir(cfg, cache)
    inject = frozenset(tuple(p) for p in inject_failures)
    levels = list(range(len(cfg.grid.x3)))
    jobs = (delayed(_solve_row)(cfg, level, cache_dir, inject) for level in levels)
    n_workers = 1 if backend == "sequential" else min(n_jobs if n_jobs > 0 else (os.cpu_count() or 1), len(levels))
    parallel = Parallel(n_jobs=n_workers, backend=backend, return_as="generator_unordered")
    all_rows, solved, failures = [], 0, []
    for done, (rows, n_solved, fails) in enumerate(parallel(jobs), start=1):
        all_rows += rows
        solved += n_solved
        failures += fails
        if progress:
            print(f"[{cfg.axis}] {done}/{len(levels)} levels, {len(all_rows)} points "
                  f"({solved} solved now), {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    table = pd.DataFrame(all_rows, columns=POINT_COLUMNS).sort_values(["level", "x2"], kind="stable")
    table = table.reset_index(drop=True)
    table.attrs.update(solved=solved, seconds=time.perf_counter() - t0)
    if failures and not allow_failures:
        raise SweepFailed(f"{len(failures)} grid point(s) failed:\n  " + "\n  ".join(sorted(failures)), table)
    return table
