"""Shared fixtures: reduced configurations and one reduced `surfaces` run for the session."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis

ROOT = Path(__file__).resolve().parents[1]


def reduced_config(axis: str, levels=(0, 2, 5), points: int = 5, surfaces: dict | None = None):
    """The axis configuration on a subset of its luggage levels and fewer X2 points (and
    other surface models, if given)."""
    cfg = load_axis(axis)
    pick = lambda seq: tuple(seq[k] for k in levels)  # noqa: E731
    grid = dataclasses.replace(cfg.grid, x3=pick(cfg.grid.x3), x2_halfwidth=pick(cfg.grid.x2_halfwidth),
                               x2_points=points)
    depth = cfg.physical.luggage_cg_depth
    physical = dataclasses.replace(cfg.physical, luggage_mass=pick(cfg.physical.luggage_mass),
                                   luggage_cg_depth=pick(depth) if isinstance(depth, tuple) else depth)
    objective = cfg.objective
    if isinstance(objective.max_sensitivity, tuple):
        objective = dataclasses.replace(objective, max_sensitivity=pick(objective.max_sensitivity))
    limits = dataclasses.replace(cfg.motion_limits, columns=3)  # the limits at u = 0 and the edges only
    return cfg.replace(grid=grid, physical=physical, objective=objective, surfaces={**cfg.surfaces, **(surfaces or {})},
                       motion_limits=limits)


# 3 levels x 5 points each; each gain's model chosen by cross-validation as on the full grid
# (the paper's roll models are not determined by three levels, and fail the gates on any grid)
REDUCED = {"pitch": dict(levels=(0, 2, 5), points=5),
           "roll": dict(levels=(0, 2, 5), points=5)}


@pytest.fixture(scope="session")
def reduced_configs():
    return [reduced_config(a, **kw) for a, kw in REDUCED.items()]


@pytest.fixture(scope="session")
def reduced_run(reduced_configs, tmp_path_factory):
    """One `surfaces` stage on the reduced grids of both axes, with a cache:
    (output folder, cache folder, results of run_surfaces)."""
    from design.fit.paper import write_paper_surfaces
    from design.fit.pipeline import run_surfaces

    out = tmp_path_factory.mktemp("surfaces")
    cache = tmp_path_factory.mktemp("cache")
    results = run_surfaces(reduced_configs, out, cache=cache, progress=False)
    for cfg in reduced_configs:
        write_paper_surfaces(cfg, out)
    return out, cache, results


@pytest.fixture(scope="session")
def pitch_cfg():
    return load_axis("pitch")


@pytest.fixture(scope="session")
def roll_cfg():
    return load_axis("roll")


@pytest.fixture(scope="session")
def pitch_problem(pitch_cfg):
    from design.tuning.problem import TuningProblem

    return TuningProblem(pitch_cfg)


@pytest.fixture(scope="session")
def roll_problem(roll_cfg):
    from design.tuning.problem import TuningProblem

    return TuningProblem(roll_cfg)


_BACKGROUND: dict[str, subprocess.Popen] = {}


def _table1_command() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "design", "reproduce", "table1", "--json"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.hookimpl(trylast=True)  # after -m has deselected: no background run for a test that will not run
def pytest_collection_modifyitems(session, config, items):
    """The paper's section 2.4 simulation (220 s of plant, a few seconds of one core) starts
    through its command line as soon as a collected test needs it, beside the others."""
    if any("table1" in getattr(item, "fixturenames", ()) for item in items):
        _BACKGROUND["table1"] = _table1_command()


def pytest_sessionfinish(session, exitstatus):
    for proc in _BACKGROUND.values():
        if proc.poll() is None:
            proc.kill()


@pytest.fixture(scope="session")
def table1():
    """`python -m design reproduce table1 --json`, once per session."""
    proc = _BACKGROUND.pop("table1", None) or _table1_command()
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return json.loads(out)


@pytest.fixture
def rng():
    return np.random.default_rng(20221012)
