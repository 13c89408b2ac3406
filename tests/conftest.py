"""Shared fixtures: reduced configurations that keep end-to-end tests fast."""

import dataclasses

import numpy as np
import pytest

from design.config import load_axis


def reduced_config(axis: str, levels=(0, 2, 5), points: int = 5):
    """The axis configuration on a subset of its luggage levels and fewer X2 points."""
    cfg = load_axis(axis)
    pick = lambda seq: tuple(seq[k] for k in levels)  # noqa: E731
    grid = dataclasses.replace(cfg.grid, x3=pick(cfg.grid.x3), x2_halfwidth=pick(cfg.grid.x2_halfwidth),
                               x2_points=points)
    depth = cfg.physical.luggage_cg_depth
    physical = dataclasses.replace(cfg.physical, luggage_mass=pick(cfg.physical.luggage_mass),
                                   luggage_cg_depth=pick(depth) if isinstance(depth, tuple) else depth)
    return cfg.replace(grid=grid, physical=physical)


@pytest.fixture(scope="session")
def pitch_cfg():
    return load_axis("pitch")


@pytest.fixture(scope="session")
def roll_cfg():
    return load_axis("roll")


@pytest.fixture(scope="session")
def pitch_problem(pitch_cfg):
    from design.tuning import TuningProblem

    return TuningProblem(pitch_cfg)


@pytest.fixture(scope="session")
def roll_problem(roll_cfg):
    from design.tuning import TuningProblem

    return TuningProblem(roll_cfg)


@pytest.fixture
def rng():
    return np.random.default_rng(20221012)
