"""The `surfaces` stage end to end on reduced grids: files, schema, cache, determinism."""

import json
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from conftest import reduced_config
from design.pipeline import run_surfaces
from design.runtime import GainSchedule

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / "surfaces" / "schema.json").read_text())


def _validate(path):
    jsonschema.validate(json.loads(Path(path).read_text()), SCHEMA, cls=jsonschema.Draft202012Validator)


@pytest.fixture(scope="module")
def small_configs():
    return [reduced_config("pitch", levels=(0, 2, 5), points=5),
            # poly45 is degree 5 in y: on fewer than 41 points a row the fit through all six
            # levels swings below 0 between the two lightest (the stage then refuses to
            # export, as it must); four levels keep the reduced fit well posed
            reduced_config("roll", levels=(0, 2, 3, 5), points=9)]


@pytest.fixture(scope="module")
def first_run(small_configs, tmp_path_factory):
    out = tmp_path_factory.mktemp("surfaces")
    cache = tmp_path_factory.mktemp("cache")
    t0 = time.perf_counter()
    results = run_surfaces(small_configs, out, cache=cache, progress=False)
    return out, cache, results, time.perf_counter() - t0


def test_reduced_pipeline_end_to_end(first_run):
    out, _, results, seconds = first_run
    assert seconds < 60, seconds
    for axis, n in (("pitch", 15), ("roll", 36)):
        table = results[axis]["table"]
        assert len(table) == n and table["success"].all()
        for column in ("x2", "x3", "kp", "ki", "kd", "success", "at_bound", "objective", "status",
                       "iterations", "seconds", "ms", "phase_margin_deg"):
            assert column in table.columns
        for path in (out / f"{axis}.json", out / "paper" / f"{axis}.json"):
            _validate(path)
            schedule = GainSchedule.load(path)
            assert all(np.isfinite(schedule.gains(0.0, float(np.mean(schedule.x3_levels)))))
        csv = (out / f"{axis}_points.csv").read_text().splitlines()
        assert len(csv) == n + 1 and csv[0].startswith("level,x1,x2,x3,kp,ki,kd")
        # the exported surface reproduces its own points to within the fit's max error
        doc = json.loads((out / f"{axis}.json").read_text())
        schedule = GainSchedule(doc)
        fitted = schedule.gains_array(table["x2"], table["x3"])
        for k, gain in enumerate(("kp", "ki", "kd")):
            if gain in doc.get("fit", {}):
                err = np.max(np.abs(fitted[k] - table[gain].to_numpy()))
                assert err == pytest.approx(doc["fit"][gain]["max_error"], rel=1e-6)
    assert json.loads((out / "roll.json").read_text())["gains"]["kp"] == {"fixed": 1.2}


def test_second_run_solves_nothing_and_is_byte_identical(first_run, small_configs, tmp_path):
    out, cache, _, _ = first_run
    out2 = tmp_path / "again"
    results = run_surfaces(small_configs, out2, cache=cache, progress=False)
    assert all(r["table"].attrs["solved"] == 0 for r in results.values())
    for name in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json",
                 "pitch_points.csv", "roll_points.csv"):
        assert (out2 / name).read_bytes() == (out / name).read_bytes(), name


def test_committed_surfaces_validate():
    for path in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json"):
        _validate(ROOT / "surfaces" / path)
        GainSchedule.load(ROOT / "surfaces" / path).check_domain()


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_design_meets_acceptance(axis):
    """Issue criteria on the committed surfaces: every point solved, <= 5 % at a bound,
    R2 >= 0.98 for every scheduled gain, positive over the domain."""
    import pandas as pd

    from design.config import load_axis
    from design.pipeline import domain_samples

    table = pd.read_csv(ROOT / "surfaces" / f"{axis}_points.csv", keep_default_na=False)
    assert len(table) == 246 and table["success"].all()
    assert (table["at_bound"] != "").mean() <= 0.05
    doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
    assert doc["failed_points"] == []
    assert doc["provenance"]["config_sha256"] == load_axis(axis).digest()  # surfaces match the config
    for gain, fit in doc["fit"].items():
        assert fit["r2"] >= 0.98, (gain, fit)
    cfg = load_axis(axis)
    x2, x3 = domain_samples(cfg, density=8)
    schedule = GainSchedule(doc)
    assert schedule.gains_array(x2, x3).min() > 0
    # robustness between grid points: Ms of the scheduled gains <= 2 over a 4x denser sampling
    from design.loop import sensitivity_peak
    from design.tuning import loop_constants

    x2, x3 = domain_samples(cfg, density=4)
    order = np.argsort(cfg.grid.x3)
    x1 = np.interp(x3, np.asarray(cfg.grid.x3)[order], cfg.physical.x1(cfg.grid.x3)[order])
    gains = schedule.gains_array(x2, x3)
    ms = [sensitivity_peak(*gains[:, k], x1[k], x3[k], loop_constants(cfg)) for k in range(0, x2.size, 5)]
    assert max(ms) <= 2.0, max(ms)
