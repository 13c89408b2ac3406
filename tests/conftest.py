"""Shared fixtures: reduced configurations and one reduced `surfaces` run for the session."""

import contextlib
import dataclasses
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis

ROOT = Path(__file__).resolve().parents[1]


def cli(*argv) -> tuple[int, str, str]:
    """``python -m design ARGV`` in this process (its argument checks, its error lines and exit codes
    are the command's, without starting an interpreter): (exit code, stdout, stderr). An exception
    the command does not turn into its one line propagates, as its traceback would."""
    from design.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:   # argparse's refusals
            code = exc.code
    return code, out.getvalue(), err.getvalue()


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
    # the limits at u = 0 and the edges only, the ramp found to 25 % (the design's: 2 %)
    limits = dataclasses.replace(cfg.motion_limits, columns=3, resolution=0.25)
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


SHARED = ("reduced_run", "coupled_table2", "table1", "interrupted")
"""The session and module fixtures that cost most of a minute each (interrupted: test_reliability's
four stopped sweeps): under pytest-xdist (make test runs a worker per core) the tests that use one
run on one worker (its group), so it is computed once."""


@pytest.hookimpl(trylast=True)  # after -m has deselected: no background run for a test that will not run
def pytest_collection_modifyitems(session, config, items):
    """Each test of a shared fixture in that fixture's xdist group; the paper's section 2.4
    simulation (220 s of plant, a few seconds of one core) starts through its command line as soon
    as a collected test needs it, beside the others (on the worker that has its group)."""
    for item in items:
        used = [name for name in SHARED if name in getattr(item, "fixturenames", ())]
        if used:
            item.add_marker(pytest.mark.xdist_group(used[0]))
    xdist_worker = "PYTEST_XDIST_WORKER" in os.environ   # every worker collects: the fixture's own worker runs it
    if not xdist_worker and any("table1" in getattr(item, "fixturenames", ()) for item in items):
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


def coupled_table2_run(controller_class, sensors, box: str | None = None, **kwargs):
    """Table 2's three boxes (or the one named ``box``) on the coupled gimbal, both platform motions at
    once, with a pair controller class (the product's GimbalController or the C's CPairController, called
    as (schedules, sample_time, n=...)): the CoupledLog. Every box draws run 0's noise."""
    from design.config.coupled import load_coupled
    from design.model.bodies import table2_boxes
    from design.model.coupled import AXES, coupled_plant
    from design.runtime import GainSchedule
    from design.studies.coupled import _duration, _profiles
    from design.studies.coupled_sim import simulate_coupled

    cfgs = {a: load_axis(a) for a in AXES}
    boxes = table2_boxes(load_coupled(), cfgs["pitch"], cfgs["roll"])
    if box is not None:
        boxes = boxes.select([boxes.names.index(box)])
    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in AXES]
    ctrl = controller_class(schedules, cfgs["pitch"].controller.sample_time, n=boxes.n, **kwargs)
    return simulate_coupled(coupled_plant(True), boxes, cfgs, ctrl, _profiles(cfgs, "both"), _duration(cfgs),
                            sensors=sensors, seed=0, runs=[0] * boxes.n)


class OneBox:
    """A pair controller on floats (GimbalController with n None) driven as a batch of one box, as
    design.studies.coupled_sim.simulate_coupled drives a batch: ten times faster than a batch of one
    array, and equal to it to the bit (tests/test_pair.py::test_pair_controller_on_floats_equals_the_batch)."""

    def __init__(self, controller):
        self.controller = controller

    def step(self, theta, theta_dot, alpha, alpha_dot, robot_rate, torque=(None, None)):
        first = lambda q: tuple(None if v is None else float(np.asarray(v).reshape(-1)[0]) for v in q)  # noqa: E731
        out = self.controller.step(*(first(q) for q in (theta, theta_dot, alpha, alpha_dot, robot_rate, torque)))
        return tuple(np.array([v]) for v in out)

    @property
    def x_filtered(self):
        return {a: np.array(x)[:, None] for a, x in self.controller.x_filtered.items()}


@pytest.fixture(scope="session")
def coupled_table2():
    """``coupled_table2(sensors)``: the coupled Table 2 runs with the product's pair controller in
    Python (:func:`coupled_table2_run`), each sensor set simulated once for the session (a run is
    most of a minute of one core; exact sensors carry no noise, so each box's column is its run alone)."""
    from design.runtime.pair import GimbalController

    runs = {}

    def get(sensors):
        if sensors not in runs:
            runs[sensors] = coupled_table2_run(GimbalController, sensors)
        return runs[sensors]

    return get


@pytest.fixture
def rng():
    return np.random.default_rng(20221012)
