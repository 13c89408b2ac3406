"""Surface models that follow their optima: the scheduling coordinate, the lookup table, model
selection by cross-validation, the export gates and byte-stable output."""

import copy
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from design.config import load_axis
from design.fit.export import dumps, rounded, surface_document
from design.fit.paper import PAPER_MODELS
from design.fit.pipeline import PipelineError, check_gates, fit_axis
from design.fit.selection import BAND, GRID_LIMITS, gate_failures, relative_error, score_rows
from design.fit.surface import fit_surface, fit_table
from design.runtime import GainSchedule
from design.runtime.models import Poly, Table

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not

ROOT = Path(__file__).resolve().parents[1]


def _points(axis):
    return pd.read_csv(ROOT / "surfaces" / f"{axis}_points.csv", keep_default_na=False)


@pytest.mark.parametrize("coord", ["x3", "inverse_x3"])
def test_lookup_table_is_exact_at_every_grid_point_and_bilinear_between(coord):
    cfg, table = load_axis("roll"), _points("roll")
    lut = fit_table(table["x2"], table["x3"], table["ki"], cfg.grid.domain, coord)
    got = lut(table["x2"].to_numpy(), table["x3"].to_numpy())
    assert np.max(np.abs(got - table["ki"].to_numpy())) <= 1e-9 * table["ki"].abs().max()  # 10 digits, as the CSV
    # the scalar path is the array path, sample for sample
    runtime = Table(cfg.grid.domain.x3, cfg.grid.domain.x2_halfwidth, lut.values, coord)
    x2, x3 = cfg.grid.domain.samples(3)
    arr = runtime(x2, x3)
    assert all(runtime(float(a), float(b)) == v for a, b, v in zip(x2[::37], x3[::37], arr[::37]))
    # halfway between two levels in the coordinate, at X2 = 0: the mean of the two levels' values
    lo, hi = cfg.grid.domain.x3[1], cfg.grid.domain.x3[2]
    s = {"x3": lambda v: v, "inverse_x3": lambda v: 1 / v}[coord]
    mid = 1 / (0.5 * (1 / lo + 1 / hi)) if coord == "inverse_x3" else 0.5 * (lo + hi)
    assert s(mid) == pytest.approx(0.5 * (s(lo) + s(hi)))
    n = cfg.grid.x2_points // 2
    assert runtime(0.0, mid) == pytest.approx(0.5 * (lut.values[1][n] + lut.values[2][n]), rel=1e-12)


def test_polynomial_in_the_inverse_coordinate_is_fitted_and_evaluated_in_one_over_x3():
    rng = np.random.default_rng(3)
    x2, x3 = rng.uniform(-5, 5, 200), rng.uniform(20, 100, 200)
    values = 1.0 + 0.1 * x2 + 40.0 / x3
    s = fit_surface(x2, x3, values, "poly11", coord="inverse_x3")
    assert s.max_error < 1e-12  # exact in (X2, 1/X3), a poly11 there
    p = Poly((s.norm.x_mean, s.norm.x_std, s.norm.y_mean, s.norm.y_std), s.terms, "inverse_x3")
    assert p(1.0, 50.0) == pytest.approx(1.0 + 0.1 + 0.8, rel=1e-12)


def test_gates_refuse_a_poor_model_naming_gain_point_and_figure():
    """A poly11 of roll's Kd (a plane in X2, X3) is 81 % off its optimum at X2 0, X3 98.04 and leaves
    the band of the neighbouring levels' optima between levels: both gates say so, and the pipeline
    refuses to export it. (The paper's roll Ki poly45, which these gates refused on the nominal
    design's optima, passes on the robust design's: its Ki is flat at its floor on most levels.)"""
    cfg, table = load_axis("roll"), _points("roll")
    plane = fit_surface(table["x2"], table["x3"], table["kd"], "poly11")
    failures = gate_failures("kd", plane, table, cfg.grid.domain)
    assert len(failures) == 2
    assert "gains.kd: relative error 81.2% at the grid point X2 = 0, X3 = 98.04 (optimum 0.1783) exceeds 10%" \
        in failures[0]
    assert failures[1].startswith("gains.kd: ") and "of the optima of the neighbouring levels" in failures[1]
    chosen = json.loads((ROOT / "surfaces" / "roll.json").read_text())["provenance"]["selection"]  # as committed
    surfaces = {**fit_axis(cfg, table, chosen), "kd": plane}
    with pytest.raises(PipelineError, match=r"roll \(design\): gains.kd: relative error 81.2%.*not exported"):
        check_gates(cfg, table, surfaces, "roll (design)")


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_surfaces_pass_the_gates_and_have_no_dip(axis):
    """Every exported surface within GRID_LIMITS at every grid point, and on a sampling 8 times
    denser than the grid within BAND of the optima of its neighbouring levels."""
    cfg, table = load_axis(axis), _points(axis)
    schedule = GainSchedule.load(ROOT / "surfaces" / f"{axis}.json")
    gains = schedule.gains_array(table["x2"], table["x3"])
    x2, x3 = schedule.domain.samples(8)
    dense = schedule.gains_array(x2, x3)
    levels = np.array(schedule.domain.x3)
    k = np.clip(np.searchsorted(levels, x3, side="right") - 1, 0, len(levels) - 2)
    for row, gain in enumerate(("kp", "ki", "kd")):
        if cfg.gains[gain].fixed is not None:
            continue
        opt = table[gain].to_numpy()
        assert relative_error(gains[row], opt, np.abs(opt).max()).max() <= GRID_LIMITS[gain], gain
        per_level = [opt[np.isclose(table["x3"], v)] for v in levels]
        lo = BAND[0] * np.minimum([per_level[j].min() for j in k], [per_level[j + 1].min() for j in k])
        hi = BAND[1] * np.maximum([per_level[j].max() for j in k], [per_level[j + 1].max() for j in k])
        assert np.all(dense[row] >= lo) and np.all(dense[row] <= hi), gain


def test_roll_ki_between_the_lightest_levels_has_no_dip():
    """The dip of the paper's model (0.19 at X2 0, X3 86.7, between optima 1.80 and 1.38) is gone."""
    schedule = GainSchedule.load(ROOT / "surfaces" / "roll.json")
    light = schedule.domain.x3[-2:]  # the empty box and 1 kg
    x3 = np.linspace(*light, 200)
    ki = schedule.gains_array(np.zeros_like(x3), x3)[1]
    table = _points("roll")
    ends = [table.loc[np.isclose(table["x3"], v) & np.isclose(table["x2"], 0, atol=1e-9), "ki"].item() for v in light]
    assert min(ends) - 1e-9 <= ki.min() and ki.max() <= max(ends) + 1e-9  # monotone between the two optima


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_selection_is_recorded_with_its_scores(axis):
    doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
    cfg = load_axis(axis)
    for gain, entry in doc["provenance"]["selection"].items():
        rows = score_rows(entry)
        assert entry["coordinate"] == cfg.coordinate == doc["gains"][gain]["coordinate"]
        assert doc["gains"][gain]["model"] == entry["model"]
        scored = [r for r in rows if r["ms_violations"] is not None]
        chosen = [r for r in scored if (r["model"], r["coordinate"]) == (entry["model"], entry["coordinate"])]
        assert len(chosen) == 1 and chosen[0]["gates"] == 0 and chosen[0]["ms_violations"] == 0
        cost = lambda r: r["cost_mean_abs_pct"] + r["grid_cost_mean_abs_pct"]  # noqa: E731
        assert all(r["ms_violations"] > 0 or cost(chosen[0]) <= cost(r) * (1 + 1e-3) for r in scored)  # the best
        paper = [r for r in rows if r["paper"]]
        assert len(paper) == 1 and paper[0]["model"] == PAPER_MODELS[axis][gain] and paper[0]["coordinate"] == "x3"
        assert {r["coordinate"] for r in rows} == {"x3", "inverse_x3"} and len(rows) == 2 * 37


def test_rounding_removes_least_squares_noise_so_outputs_are_byte_stable():
    """Coefficients zero by symmetry come out 0, and the same fit from data perturbed at 1e-15
    (another machine's arithmetic) gives the same bytes."""
    cfg, table = load_axis("pitch"), _points("pitch")
    assert rounded([1.0, 3e-17, -2.5e-16]) == [1.0, 0.0, 0.0]
    docs = []
    for eps in (0.0, 1e-15):
        noisy = table.assign(kd=table["kd"] * (1 + eps * np.cos(np.arange(len(table)))))
        s = fit_surface(noisy["x2"], noisy["x3"], noisy["kd"], "poly31")
        docs.append(dumps(surface_document(cfg, {"kp": s, "ki": s, "kd": s})))
    assert docs[0] == docs[1]
    odd = [c for i, _, c in json.loads(docs[0])["gains"]["kd"]["terms"] if i % 2 == 1]
    assert odd and all(c == 0.0 for c in odd)  # the optima are even in X2


def test_version_2_documents_still_load_and_mean_x3():
    doc = json.loads((ROOT / "surfaces" / "paper" / "roll.json").read_text())
    old = copy.deepcopy(doc)
    old["schema"] = "gimbal-gain-surface/2"
    for g in old["gains"].values():
        g.pop("coordinate", None)
    a, b = GainSchedule(doc), GainSchedule(old)
    assert b.version == 2 and a.gains(3.0, 40.0) == b.gains(3.0, 40.0)
    old["gains"]["ki"] = {"model": "lut", "values": [[1.0, 1.0]] * 6}
    with pytest.raises(ValueError, match="gains.ki"):  # a table is version 3's
        GainSchedule(old)


def test_equal_scores_rank_by_simplicity_whatever_the_noise_or_the_order():
    """poly24 and poly34 of a gain even in X2 fit the same surface: their scores differ by
    rounding noise only, which may straddle any rounding boundary (0.2286 + 5e-7 +- 1e-15 to 6
    digits is 0.228601 or 0.2286). The simpler model ranks first whatever the noise's sign and
    the order the candidates came in; a real difference (1e-4) still decides."""
    from design.fit.selection import _ranked

    base = 0.22860050000000000
    for noise in (-1e-15, 0.0, 1e-15):
        rows = [{"model": "poly34", "coordinate": "x3", "lolo_rms": base + noise},
                {"model": "poly24", "coordinate": "x3", "lolo_rms": base - noise},
                {"model": "lut", "coordinate": "x3", "lolo_rms": base}]
        for order in (rows, rows[::-1]):
            assert [r["model"] for r in _ranked(order, lambda r: (r["lolo_rms"],))] == ["poly24", "poly34", "lut"]
    rows = [{"model": "poly34", "coordinate": "x3", "lolo_rms": 0.2285}, {"model": "poly24", "coordinate": "x3",
                                                                         "lolo_rms": 0.2286}]
    assert [r["model"] for r in _ranked(rows, lambda r: (r["lolo_rms"],))] == ["poly34", "poly24"]
    inf = [{"model": "poly24", "coordinate": "x3", "s": float("inf")},
           {"model": "poly34", "coordinate": "x3", "s": 1.0}]
    assert [r["model"] for r in _ranked(inf, lambda r: (r["s"],))] == ["poly34", "poly24"]
