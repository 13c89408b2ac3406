"""Sweep: optimise the gains at every grid point, for one or more axes, in parallel, with a cache.

Within a luggage level (a row of points along X2) each point is warm-started from its inner
neighbour, outwards from X2 = 0, so that the optima follow one smooth branch. The work runs
in two rounds on one pool of workers for all axes: first the middle point of every row
(solved from every configured start, the lowest optimum kept), then the two half-rows of
every row, each a chain of warm starts from that middle point. Half-rows are small and
similar in size, so both cores stay busy to the end. Rows run through joblib on local
processes (``backend="dask"`` runs them on a dask.distributed cluster instead). Each solved
point is written to the cache at once, keyed by the configuration's digest and the point's
position, so a second sweep with nothing changed solves nothing and an interrupted sweep
resumes where it stopped.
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

__all__ = ["sweep", "sweep_axes", "row_order", "row_chains", "cache_key", "DEFAULT_CACHE", "SweepFailed", "POINT_COLUMNS"]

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
    return [(i, w) for chain in row_chains(n) for i, w in chain]


def row_chains(n: int) -> list[list[tuple[int, int | None]]]:
    """:func:`row_order` as three chains: the middle point, then each half-row outwards."""
    mid = n // 2
    return [[(mid, None)], [(i, i - 1) for i in range(mid + 1, n)], [(i, i + 1) for i in range(mid - 1, -1, -1)]]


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


def _solve_chain(cfg: AxisConfig, level: int, chain, start: dict, cache: Path | None, inject: frozenset):
    """Solve a chain of points of one level, each warm-started from the gains of the point
    named in the chain (from ``start`` or solved earlier in the chain); returns
    (rows by index, number solved now, failure messages)."""
    x3 = cfg.grid.x3[level]
    x1 = float(cfg.physical.x1(cfg.grid.x3)[level])
    x2s = np.linspace(-cfg.grid.x2_halfwidth[level], cfg.grid.x2_halfwidth[level], cfg.grid.x2_points)
    rows: dict[int, dict] = {}
    gains = dict(start)
    solved, failures = 0, []
    problem = None
    for index, warm_index in chain:
        x = np.array([x1, x2s[index], x3])
        path = None if cache is None else cache / f"L{level}_I{index:03d}.json"
        if path is not None and path.exists():
            row = json.loads(path.read_text())
        else:
            problem = problem or _problem(cfg)
            try:
                row = problem.solve_point(x, gains.get(warm_index), level, inject_failure=(level, index) in inject,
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
    return rows, solved, failures


def _chain_task(cfg, level, chain, start, cache, inject):
    return (cfg.axis, level, *_solve_chain(cfg, level, chain, start, cache, inject))


def sweep_axes(cfgs: list[AxisConfig], *, n_jobs: int = -1, backend: str = "loky", cache: Path | None = DEFAULT_CACHE,
               inject_failures: dict | None = None, allow_failures: bool = False,
               progress: bool = True) -> dict[str, pd.DataFrame]:
    """Optimise the gains at every grid point of every axis in ``cfgs``, in one pool.

    Parameters
    ----------
    cfgs : list of AxisConfig
        One configuration per axis (axis names must differ).
    n_jobs : int
        joblib workers (-1: all cores).
    backend : str
        joblib backend: "loky" (local processes), "sequential", or "dask" (needs a
        ``distributed.Client`` connected by the caller, see :mod:`design.cli`).
    cache : Path or None
        Root of the per-point cache; None disables it.
    inject_failures : dict, optional
        Axis name -> iterable of (level, index): points made to fail (fault-injection tests).
    allow_failures : bool
        Keep going when points fail; failed rows have ``success = False`` and NaN gains.

    Returns
    -------
    dict of axis name -> pandas.DataFrame
        Columns :data:`POINT_COLUMNS`, ordered by level then X2. ``DataFrame.attrs`` holds
        ``solved`` (points solved in this call) and ``seconds`` (wall time of the sweep).

    Raises
    ------
    SweepFailed
        If a point fails and ``allow_failures`` is false; every solved point stays cached.
        ``table`` is the first failing axis's table.
    """
    from joblib import Parallel, delayed, parallel_config

    t0 = time.perf_counter()
    names = [c.axis for c in cfgs]
    if len(set(names)) != len(names):
        raise ValueError(f"sweep_axes: axis names must differ, got {names}")
    inject = {c.axis: frozenset(tuple(p) for p in (inject_failures or {}).get(c.axis, ())) for c in cfgs}
    dirs = {c.axis: _cache_dir(c, cache) for c in cfgs}
    levels = [(c, level) for level in range(max(len(c.grid.x3) for c in cfgs)) for c in cfgs if level < len(c.grid.x3)]
    n_tasks = 2 * len(levels)
    if backend == "sequential":
        n_workers = 1
    elif backend == "dask":
        n_workers = n_jobs  # -1: every worker of the cluster
    else:
        n_workers = min(n_jobs if n_jobs > 0 else (os.cpu_count() or 1), n_tasks)
    # through parallel_config, which registers joblib's dask backend on first use
    with parallel_config(backend=backend, n_jobs=n_workers):
        parallel = Parallel(return_as="generator_unordered", batch_size=1)
    rows = {c.axis: {} for c in cfgs}
    solved = dict.fromkeys(names, 0)
    failures = {c.axis: [] for c in cfgs}
    chains = {(c.axis, level): row_chains(c.grid.x2_points) for c, level in levels}
    open_chains = {key: len(chain) for key, chain in chains.items()}  # chains not yet returned, per row

    def collect(results):
        for axis, level, chain_rows, n_solved, fails in results:
            rows[axis].update({(level, i): r for i, r in chain_rows.items()})
            solved[axis] += n_solved
            failures[axis] += fails
            open_chains[axis, level] -= 1
            if progress and open_chains[axis, level] == 0:
                done = sum(1 for (a, _), n in open_chains.items() if a == axis and n == 0)
                total = sum(1 for a, _ in open_chains if a == axis)
                print(f"[{axis}] {done}/{total} levels, {len(rows[axis])} points ({solved[axis]} solved now), "
                      f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)

    def task(cfg, level, chain, start):
        return delayed(_chain_task)(cfg, level, chain, start, dirs[cfg.axis], inject[cfg.axis])

    # round 1: the middle point of every row; round 2: the half-rows, warm-started from it
    collect(parallel(task(c, level, chains[c.axis, level][0], {}) for c, level in levels))
    seeds = {}
    for c, level in levels:
        mid = chains[c.axis, level][0][0][0]
        r = rows[c.axis][level, mid]
        seeds[c.axis, level] = {mid: np.array([r["kp"], r["ki"], r["kd"]])} if r["success"] else {}
    collect(parallel(task(c, level, chains[c.axis, level][side], seeds[c.axis, level])
                     for c, level in levels for side in (1, 2)))
    seconds = time.perf_counter() - t0
    tables = {}
    for axis in names:
        table = pd.DataFrame([rows[axis][k] for k in sorted(rows[axis])], columns=POINT_COLUMNS)
        table = table.sort_values(["level", "x2"], kind="stable").reset_index(drop=True)
        table.attrs.update(solved=solved[axis], seconds=seconds)
        tables[axis] = table
    failing = [axis for axis in names if failures[axis]]
    if failing and not allow_failures:
        fails = sorted(f for axis in failing for f in failures[axis])
        raise SweepFailed(f"{len(fails)} grid point(s) failed:\n  " + "\n  ".join(fails), tables[failing[0]])
    return tables


def sweep(cfg: AxisConfig, *, n_jobs: int = -1, backend: str = "loky", cache: Path | None = DEFAULT_CACHE,
          inject_failures=(), allow_failures: bool = False, progress: bool = True) -> pd.DataFrame:
    """:func:`sweep_axes` for one axis; ``inject_failures`` is an iterable of (level, index)."""
    return sweep_axes([cfg], n_jobs=n_jobs, backend=backend, cache=cache,
                      inject_failures={cfg.axis: inject_failures}, allow_failures=allow_failures,
                      progress=progress)[cfg.axis]
