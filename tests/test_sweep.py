"""The sweep's mirror of the half-rows X2 < 0 (design.tuning.sweep.MIRROR_X2) is what solving them gives."""

import dataclasses

import pandas as pd
import pytest
from conftest import reduced_config

import design.tuning.sweep
from design.tuning.sweep import sweep

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


def test_mirrored_half_rows_equal_solved_ones(monkeypatch):
    """Both half-rows of two luggage levels solved, and the X2 < 0 half mirrored: every column
    of the points table the same but the solve times (gains, objective, iterations, Ms, ...)."""
    cfg = reduced_config("pitch", levels=(0, 5), points=5)
    cfg = cfg.replace(solver=dataclasses.replace(cfg.solver, starts=cfg.solver.starts[:1]))
    mirrored = sweep(cfg, backend="sequential", cache=None, progress=False)
    monkeypatch.setattr(design.tuning.sweep, "MIRROR_X2", False)
    solved = sweep(cfg, backend="sequential", cache=None, progress=False)
    assert solved.attrs["solved"] == 10 and mirrored.attrs["solved"] == 6
    columns = [c for c in solved.columns if c != "seconds"]
    pd.testing.assert_frame_equal(mirrored[columns], solved[columns], check_exact=False, rtol=1e-9, atol=1e-12)
    assert (mirrored["x2"] < 0).sum() == 4 and (mirrored["iterations"] == solved["iterations"]).all()
