"""Validation between grid points: the dense grid takes the design grid's points as solved."""

import numpy as np
import pandas as pd
import pytest

from design.config import load_axis
from design.runtime import GainSchedule
from design.studies.validation import dense_config, design_points_in, validate_between
from design.tuning.problem import TuningProblem
from design.tuning.sweep import sweep

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


def test_dense_validation_reuses_the_design_points_and_solves_the_rest(reduced_run, reduced_configs):
    """On a reduced pitch grid (3 levels x 5 points; dense: 5 x 9): the 15 design points enter
    the dense table as they are, only the others are solved (X2 >= 0, mirrored): 2 new levels x
    5 points + 3 design levels x 2 gaps = 16 solves instead of 25, and every point solved from a
    design neighbour lands on the optimum the full warm-start chain finds."""
    out, _, results = reduced_run
    cfg = reduced_configs[0]
    design = pd.read_csv(out / f"{cfg.axis}_points.csv", keep_default_na=False)
    known = design_points_in(cfg, design)
    assert len(known) == 15 and {lvl for lvl, _ in known} == {0, 2, 4} and {i for _, i in known} == {0, 2, 4, 6, 8}
    dense = dense_config(cfg)
    table = sweep(dense, n_jobs=2, cache=None, progress=False, known=known)
    assert table.attrs["solved"] == 16 and len(table) == 45 and table["success"].all()
    for (level, index), row in known.items():  # the design optimum itself, at its place in the dense grid
        got = table[table["level"] == level].sort_values("x2").iloc[index]
        assert got["kp"] == row["kp"] and got["ki"] == row["ki"] and got["objective"] == row["objective"]
    full = sweep(dense, n_jobs=2, cache=None, progress=False)
    assert full.attrs["solved"] == 25
    cols = ["kp", "ki", "kd", "objective"]
    np.testing.assert_allclose(table[cols].to_numpy(), full[cols].to_numpy(), rtol=2e-4)
    # the validation on that table: the schedule is exact at its grid points (lookup tables)
    schedule = GainSchedule.load(out / f"{cfg.axis}.json")
    v = validate_between(cfg, schedule, table=table).to_frame()
    at_design = np.zeros(len(v), bool)
    for level, index in known:
        at_design[np.flatnonzero(table["level"].to_numpy() == level)[index]] = True
    if all(schedule.document["gains"][g].get("model") in (None, "lut") for g in ("kp", "ki", "kd")):
        assert np.abs(v["cost_increase_pct"][at_design]).max() < 1e-6
    assert np.isfinite(v["cost_increase_pct"]).all()


def test_design_points_of_another_grid_are_refused(reduced_run, reduced_configs):
    out, _, _ = reduced_run
    cfg = reduced_configs[0]
    design = pd.read_csv(out / f"{cfg.axis}_points.csv", keep_default_na=False)
    with pytest.raises(ValueError, match="rows, the grid"):
        design_points_in(cfg, design.iloc[:-1])
    moved = design.assign(x3=design["x3"] * 1.01)
    with pytest.raises(ValueError, match="configuration differ"):
        design_points_in(cfg, moved)


def test_x1_study_from_the_design_optimum_equals_the_explored_one(reduced_run, reduced_configs):
    """The X1 study's nominal point taken from the design grid gives the rows of the study that
    solves it again from every start (the same optimum to IPOPT's tolerance)."""
    from design.studies.x1 import x1_point

    out, _, _ = reduced_run
    cfg = reduced_configs[1]  # roll: a fixed Kp, the per-level Ms bound
    design = pd.read_csv(out / f"{cfg.axis}_points.csv", keep_default_na=False)
    given = pd.DataFrame(x1_point(cfg, 1, 0.5, design=design))
    solved = pd.DataFrame(x1_point(cfg, 1, 0.5))
    cols = ["kp", "ki", "kd", "dkp_pct", "dki_pct", "dkd_pct", "cost_increase_pct"]
    np.testing.assert_allclose(given[cols].to_numpy(), solved[cols].to_numpy(), rtol=1e-4, atol=1e-4)
    with pytest.raises(ValueError, match="no solved design point"):
        x1_point(cfg, 1, 0.5, design=design.assign(x1=design["x1"] * 1.1))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_corner_robustness_is_the_problems_corner_ms_and_disk_margin(axis):
    """The validation's one loop response of all corners gives the largest Ms and the smallest disk
    margin the tuning problem gives corner by corner, to the last bit, on random gains and plants."""
    from design.model.loop import stacked
    from design.model.variant import loop_corners
    from design.studies.validation import corner_robustness

    cfg = load_axis(axis)
    problem, stack, rng = TuningProblem(cfg), stacked(loop_corners(cfg)), np.random.default_rng(3)
    for _ in range(20):
        gains = rng.uniform([1.0, 0.1, 0.05], [20.0, 15.0, 1.5])
        x = np.array([rng.uniform(-5, 5), rng.uniform(-30, 10), rng.uniform(6, 100)])
        ms, alpha = corner_robustness(gains, x, stack)
        assert ms == problem.corner_sensitivity(gains, x)
        assert alpha == problem.corner_disk_margin(gains, x)
