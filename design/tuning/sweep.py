"""Sweep: optimise the gains at every grid point, for one or more axes, in parallel, with a cache.

Within a luggage level (a row of points along X2) each point is warm-started from its inner
neighbour, outwards from X2 = 0, so that the optima follow one smooth branch. The work runs
in two rounds on one pool of workers for all axes: first the middle point of every row
(solved from every configured start, the lowest optimum kept), then the two half-rows of
every row, each a chain of warm starts from that middle point. Half-rows are small and
similar in size, so both cores stay busy to the end. Rows run through joblib on local
processes (``backend="dask"`` runs them on a dask.distributed cluster instead).

Each solved point is written to the cache at once, keyed by everything that determines it:
the numbers the NLP is built from (:meth:`TuningProblem.fingerprint`), the point's
parameters, Ms bound and starting gains, and the source of every module of the ``points``
stage (:mod:`design.stages`). A second sweep with nothing changed solves nothing, an
interrupted sweep resumes where it stopped, and no change to the code or the configuration
can return a stale optimum.

Ctrl-C or SIGTERM stops the workers and raises :class:`SweepInterrupted`; the points solved
so far are cached (:mod:`design.parallel.workers`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import time
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd

from .. import stages
from ..atomic import atomic_write_text
from ..config import AxisConfig
from ..model.closedloop import scenario_params
from ..parallel import workers
from ..parallel.progress import Progress
from .problem import PointResult, SolveFailure, TuningProblem, fingerprint, variant_of

__all__ = ["sweep", "sweep_axes", "row_chains", "point_key", "DEFAULT_CACHE", "SweepFailed",
           "SweepInterrupted", "POINT_COLUMNS"]

DEFAULT_CACHE = Path(".cache") / "points"
POINT_COLUMNS = [f.name for f in fields(PointResult)]


class SweepFailed(RuntimeError):
    """Some grid points failed; the message names each one. ``table`` holds every point
    that did solve (they are in the cache too)."""

    def __init__(self, message, table):
        super().__init__(message)
        self.table = table


class SweepInterrupted(workers.Stopped):
    """The sweep was stopped by a signal after ``done`` of ``total`` points."""

    def __init__(self, done: int, total: int, signum: int, cached: bool):
        tail = "they are cached, run again to resume" if cached else "nothing was cached (no cache)"
        super().__init__(signum, f"interrupted after {done} of {total} points; {tail}")
        self.done, self.total = done, total


# --------------------------------------------------------------------------------------
# Work units and the cache key

def row_chains(n: int, known=frozenset()) -> list[list[list[tuple[int, int | None]]]]:
    """The (index, warm-start index) chains of a row of ``n`` points, as [middle, right, left]:
    the middle point (from no warm start), then each half-row outwards, each point starting
    from its inner neighbour. Points whose index is in ``known`` are not solved: they start the
    chain outside them (``known`` every other index: a chain of one point per gap)."""
    mid = n // 2

    def side(indices, step):
        chains = [[]]
        for i in indices:
            if i not in known:
                chains[-1].append((i, i - step))
            elif chains[-1]:  # a known point ends the chain inside it
                chains.append([])
        return [c for c in chains if c]

    return [[] if mid in known else [[(mid, None)]], side(range(mid + 1, n), 1), side(range(mid - 1, -1, -1), -1)]


MIRROR_X2 = True
"""Solve the half-rows X2 >= 0 only and mirror them. The design problem is even in X2: the
platform test runs tilt and return (channels a, b), the disturbance channel both signs, the
plant is odd in (theta, X2) and the Ms constraint does not see X2, so the point at -X2 is the
point at X2 with every signal negated, the same NLP term by term. Solved both ways, the two
half-rows agree in every column of the points table (gains, objective, iterations, Ms, ...;
tests/test_sweep.py), so the second half costs time and tells nothing."""


def _mirrored(row: dict, x2: float) -> dict:
    """The point at -X2 from the point at X2 (everything but X2 the same, see :data:`MIRROR_X2`)."""
    return {**row, "x2": x2}


def point_key(cfg: AxisConfig, problem: str, code: str, x, warm_start, explore: bool) -> str:
    """Cache key of one solve: the NLP's ``problem`` fingerprint, the ``code`` digest of the
    points stage, and everything the solve receives at this point (``warm_start``: the inner
    neighbour's (gains, variant), or None)."""
    gains, variant = warm_start if warm_start is not None else (None, None)
    starts = ([list(map(float, gains))] if gains is not None else []) + [list(s) for s in cfg.solver.starts]
    data = {"problem": problem, "code": code, "p": scenario_params(cfg, x, variant).tolist(),
            "ms": cfg.max_sensitivity_at(x[2]), "starts": starts, "explore": bool(explore)}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


_PROBLEMS: dict[str, TuningProblem] = {}


def _problem(cfg: AxisConfig, key: str) -> TuningProblem:
    """The axis's NLP, built once per worker process and fingerprint."""
    if key not in _PROBLEMS:
        _PROBLEMS[key] = TuningProblem(cfg)
    return _PROBLEMS[key]


def warm_start_of(row: dict) -> tuple[np.ndarray, np.ndarray]:
    """What a solved point hands its outer neighbour: its gains and the worst variant it found."""
    return np.array([row["kp"], row["ki"], row["kd"]]), variant_of(row)


def _failed_row(level, x, message) -> dict:
    row = {c: math.nan for c in POINT_COLUMNS}
    row.update(level=level, x1=x[0], x2=x[1], x3=x[2], status=f"failed: {message}", success=False,
               iterations=0, retries=-1, at_bound="", stable=False)
    return row


def _solve_chain(cfg: AxisConfig, level: int, chain, start: dict, cache: Path | None, keys: tuple[str, str], report):
    """Solve a chain of points of one level, each warm-started from the gains of the point
    named in the chain (from ``start`` or solved earlier in the chain); returns
    (rows by index, number solved now, failure messages). ``report(1)`` after each point."""
    x2s = cfg.grid.row(level)
    rows: dict[int, dict] = {}
    gains = dict(start)
    solved, failures = 0, []
    for index, warm_index in chain:
        workers.check_stop()
        x = cfg.point(level, x2s[index])
        warm, explore = gains.get(warm_index), warm_index is None
        path = None if cache is None else cache / f"{point_key(cfg, *keys, x, warm, explore)}.json"
        if path is not None and path.exists():
            row = {**json.loads(path.read_text()), "level": level, "x1": x[0], "x2": x[1], "x3": x[2]}
        else:
            try:
                row = _problem(cfg, keys[0]).solve_point(x, None if warm is None else warm[0], level, explore=explore,
                                                         stop=workers.stop_requested,
                                                         variant=None if warm is None else warm[1]).to_row()
            except SolveFailure as exc:
                failures.append(str(exc))
                rows[index] = _failed_row(level, x, str(exc))
                report(1)
                continue
            solved += 1
            if path is not None:
                atomic_write_text(path, json.dumps(row, sort_keys=True))
        rows[index] = row
        gains[index] = warm_start_of(row)
        report(1)
    return rows, solved, failures


def _chain_task(cfg, level, chain, start, cache, keys, endpoint, main_pid):
    workers.worker_setup(main_pid)
    if _code_digest() != keys[1]:
        raise RuntimeError(f"a worker (pid {os.getpid()}) runs other code of the points stage than the main process: "
                           "give the cluster's workers the same version of design/")
    return (cfg.axis, level, *_solve_chain(cfg, level, chain, start, cache, keys, workers.reporter(endpoint)))


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """The points stage's source digest as this process sees it (once per process)."""
    return stages.digest("points")


# --------------------------------------------------------------------------------------
# Main side

def _workers(backend: str, n_jobs: int, n_tasks: int) -> int:
    if backend == "sequential":
        return 1
    if backend == "dask":
        return n_jobs  # -1: every worker of the cluster
    return min(n_jobs if n_jobs > 0 else (os.cpu_count() or 1), n_tasks)


class _Run:
    """One sweep over several axes: its work units, what came back, and its pool."""

    def __init__(self, cfgs: list[AxisConfig], cache: Path | None, known: dict | None = None):
        code = stages.digest("points")
        known = known or {}
        self.cfgs, self.cached = cfgs, cache is not None
        self.bar = self.channel = None
        self.keys = {c.axis: (fingerprint(c), code) for c in cfgs}
        # absolute: a relative path would follow a worker thread's working directory
        self.dirs = {c.axis: None if cache is None else Path(cache).resolve() / c.axis for c in cfgs}
        for d in self.dirs.values():
            if d is not None:
                d.mkdir(parents=True, exist_ok=True)
        self.levels = [(c, level) for level in range(max(len(c.grid.x3) for c in cfgs)) for c in cfgs
                       if level < len(c.grid.x3)]
        self.known = {(c.axis, level): {i: row for (lvl, i), row in known.get(c.axis, {}).items() if lvl == level}
                      for c, level in self.levels}
        self.chains = {(c.axis, level): row_chains(c.grid.x2_points, frozenset(self.known[c.axis, level]))
                       for c, level in self.levels}
        self.sides = (1,) if MIRROR_X2 else (1, 2)
        self.total = sum(len(chain) for c, level in self.levels for side in (0, *self.sides)
                         for chain in self.chains[c.axis, level][side])
        self.rows = {c.axis: {(level, i): row for (c2, level), part in self.known.items() if c2 == c.axis
                              for i, row in part.items()} for c in cfgs}
        self.solved = {c.axis: 0 for c in cfgs}
        self.failures = {c.axis: [] for c in cfgs}

    def _task(self, cfg, level, chain, start):
        from joblib import delayed

        return delayed(_chain_task)(cfg, level, chain, start, self.dirs[cfg.axis], self.keys[cfg.axis],
                                    self.channel.endpoint, os.getpid())

    def _collect(self, results) -> None:
        for axis, level, chain_rows, n_solved, fails in results:
            self.rows[axis].update({(level, i): r for i, r in chain_rows.items()})
            self.solved[axis] += n_solved
            self.failures[axis] += fails
            if self.channel.endpoint is None:
                self.bar.update(len(chain_rows))

    def _seed(self, cfg, level) -> dict:
        """The warm starts of the half-rows: the known points' gains and the middle point's
        (a failed middle point gives none)."""
        seeds = {i: warm_start_of(r) for i, r in self.known[cfg.axis, level].items() if r["success"]}
        for chain in self.chains[cfg.axis, level][0]:
            r = self.rows[cfg.axis][level, chain[0][0]]
            if r["success"]:
                seeds[chain[0][0]] = warm_start_of(r)
        return seeds

    def execute(self, backend: str, n_jobs: int, progress: bool, label: str) -> None:
        """Both rounds on one pool, with a progress bar; on SIGINT or SIGTERM the workers are
        stopped and :class:`SweepInterrupted` raised."""
        from joblib import Parallel, parallel_config

        workers.block_ctrl_c_in_new_workers()
        with workers.interruptible():
            try:
                self.bar = Progress(self.total, label, enabled=progress)
                self.channel = workers.Channel(self.bar, local=backend != "dask")
                # through parallel_config, which registers joblib's dask backend on first use
                with parallel_config(backend=backend, n_jobs=_workers(backend, n_jobs, 2 * len(self.levels))):
                    self._rounds(Parallel(return_as="generator_unordered", batch_size=1))
                workers.check_stop()  # a stop asked for while the last points finished is still a stop
                self.channel.close(done=self.total)
            except BaseException:
                if not workers.stop_requested():
                    raise
                workers.ignore_signals()  # whatever the signal broke on its way (joblib, CasADi), it is a stop
                if self.channel is not None:
                    self.channel.close()
                    self.channel.stop_workers()
                done = self.bar.done if self.bar else 0
                raise SweepInterrupted(done, self.total, workers.stop_signal(), self.cached) from None
            finally:
                if self.bar is not None:
                    self.bar.close()

    def _rounds(self, parallel) -> None:
        """Round 1: the middle point of every row; round 2: the half-rows, warm-started from it."""
        self._collect(parallel(self._task(c, level, chain, {}) for c, level in self.levels
                               for chain in self.chains[c.axis, level][0]))
        seeds = {(c.axis, level): self._seed(c, level) for c, level in self.levels}
        self._collect(parallel(self._task(c, level, chain, seeds[c.axis, level])
                               for c, level in self.levels for side in self.sides for chain in self.chains[c.axis,
                                                                                                           level][side]))
        if MIRROR_X2:
            self._mirror()

    def _mirror(self) -> None:
        """The half-rows X2 < 0 from the half-rows X2 > 0 (:data:`MIRROR_X2`); a failed point's
        mirror is listed as failed too."""
        for c, level in self.levels:
            x2s, n = c.grid.row(level), c.grid.x2_points
            for index, _ in (point for chain in self.chains[c.axis, level][2] for point in chain):
                source = self.rows[c.axis][level, n - 1 - index]
                self.rows[c.axis][level, index] = _mirrored(source, float(x2s[index]))
                if not source["success"]:
                    x = c.point(level, x2s[index])
                    self.failures[c.axis].append(f"X2 = {x[1]:.6g}, X3 = {x[2]:.6g} (level {level}): as its "
                                                 f"mirror X2 = {source['x2']:.6g}")

    def tables(self, seconds: float) -> dict[str, pd.DataFrame]:
        tables = {}
        for cfg in self.cfgs:
            rows = self.rows[cfg.axis]
            table = pd.DataFrame([rows[k] for k in sorted(rows)], columns=POINT_COLUMNS)
            table = table.sort_values(["level", "x2"], kind="stable").reset_index(drop=True)
            table.attrs.update(solved=self.solved[cfg.axis], seconds=seconds)
            tables[cfg.axis] = table
        return tables


def sweep_axes(cfgs: list[AxisConfig], *, n_jobs: int = -1, backend: str = "loky", cache: Path | None = DEFAULT_CACHE,
               allow_failures: bool = False, progress: bool = True, label: str | None = None,
               known: dict | None = None) -> dict[str, pd.DataFrame]:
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
    allow_failures : bool
        Keep going when points fail; failed rows have ``success = False`` and NaN gains.
    progress : bool
        A progress bar (or log lines) per point on stderr, labelled ``label``.
    known : dict, optional
        axis name -> {(level, index): row}: points already solved (rows of :data:`POINT_COLUMNS`,
        e.g. the design grid's inside a denser one). They are not solved again: they enter the
        table as given and warm-start their outer neighbours (:func:`row_chains`).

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
    SweepInterrupted
        On SIGINT or SIGTERM; the workers are stopped and every solved point is cached.
    """
    names = [c.axis for c in cfgs]
    if len(set(names)) != len(names):
        raise ValueError(f"sweep_axes: axis names must differ, got {names}")
    t0 = time.perf_counter()
    run = _Run(cfgs, cache, known)
    run.execute(backend, n_jobs, progress, label or ", ".join(names))
    tables = run.tables(time.perf_counter() - t0)
    failing = [axis for axis in names if run.failures[axis]]
    if failing and not allow_failures:
        fails = sorted(f for axis in failing for f in run.failures[axis])
        raise SweepFailed(f"{len(fails)} grid point(s) failed:\n  " + "\n  ".join(fails), tables[failing[0]])
    return tables


def sweep(cfg: AxisConfig, *, n_jobs: int = -1, backend: str = "loky", cache: Path | None = DEFAULT_CACHE,
          allow_failures: bool = False, progress: bool = True, label: str | None = None,
          known: dict | None = None) -> pd.DataFrame:
    """:func:`sweep_axes` for one axis (``known``: {(level, index): row} of this axis)."""
    return sweep_axes([cfg], n_jobs=n_jobs, backend=backend, cache=cache, allow_failures=allow_failures,
                      progress=progress, label=label, known={cfg.axis: known} if known else None)[cfg.axis]
