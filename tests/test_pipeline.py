"""The `surfaces` stage end to end on reduced grids: files, schema, cache, determinism, refusals."""

import dataclasses
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pandas as pd
import pytest
from conftest import reduced_config

from design.cli import main as cli_main
from design.config import Physical, load_axis
from design.fit.export import dumps, write_document
from design.fit.pipeline import PipelineError, check_positive, fit_axis, run_surfaces
from design.model.loop import dense_grid, loop_response, sensitivity_peak
from design.runtime import GainSchedule, NoSafeMotion
from design.tuning.sweep import sweep

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / "surfaces" / "schema.json").read_text())


def _validate(path):
    jsonschema.validate(json.loads(Path(path).read_text()), SCHEMA, cls=jsonschema.Draft202012Validator)


def test_reduced_pipeline_end_to_end(reduced_run):
    out, _, results = reduced_run
    for axis, n in (("pitch", 15), ("roll", 15)):
        table = results[axis]["table"]
        assert len(table) == n and table["success"].all()
        header = (out / f"{axis}_points.csv").read_text().splitlines()[0]
        assert header == ",".join(c for c in table.columns if c != "seconds")  # solve times are not committed
        for path in (out / f"{axis}.json", out / "paper" / f"{axis}.json"):
            _validate(path)
            GainSchedule.load(path)  # parses and passes the domain check
        # the exported surface reproduces its own points to within the fit's max error
        doc = json.loads((out / f"{axis}.json").read_text())
        fitted = GainSchedule(doc).gains_array(table["x2"], table["x3"])
        for k, gain in enumerate(("kp", "ki", "kd")):
            if gain in doc["fit"]:
                err = np.max(np.abs(fitted[k] - table[gain].to_numpy()))
                if doc["gains"][gain]["model"] == "lut":  # the points to the points table's 10 digits
                    assert doc["fit"][gain]["max_error"] == 0 and err <= 1e-9 * np.abs(table[gain]).max()
                else:
                    assert err == pytest.approx(doc["fit"][gain]["max_error"], rel=1e-6)
        assert doc["provenance"]["solver"] == {"points": n, "solved": n, "failed": 0, "retried": 0,
                                               "at_bound": int((table["at_bound"] != "").sum()),
                                               "iterations": int(table["iterations"].sum())}
    assert json.loads((out / "roll.json").read_text())["gains"]["kp"] == {"fixed": 1.2}


def test_exported_motion_limits_are_the_searched_ones_at_their_points(reduced_run, reduced_configs):
    """At each point the limits were searched at, the runtime reads back the ramp found (rounded up to
    the millisecond), mirrored in X2; every row belongs to its level (the table's rows ascend in X3)."""
    out, _, results = reduced_run
    for cfg in reduced_configs:
        schedule = GainSchedule.load(out / f"{cfg.axis}.json")
        limits = results[cfg.axis]["limits"]
        ml = schedule.motion_limits
        assert ml is not None
        # a point where no ramp keeps the envelope is listed (with its mirror)
        assert len(ml.infeasible) == 2 * np.sum(~limits.feasible & (limits.x[1] != 0)) + np.sum(~limits.feasible
                                                                                              & (limits.x[1] == 0))
        expected = np.ceil(limits.ramp * 1000 - 1e-9) / 1000
        table = lambda a, b: float(np.clip(ml.table(a, b), ml.fastest, ml.slowest))  # noqa: E731  the table as exported
        for j in range(limits.x.shape[1]):
            x2, x3 = limits.x[1, j], limits.x[2, j]
            assert table(x2, x3) == pytest.approx(expected[j], abs=1e-12), (cfg.axis, x2, x3)
            assert table(-x2, x3) == pytest.approx(expected[j], abs=1e-12)
            if not limits.feasible[j]:      # the runtime says so there, whatever the table holds
                with pytest.raises(NoSafeMotion):
                    schedule.motion_limit(x2, x3)
        assert schedule.motion_limits.tilt_deg == pytest.approx(cfg.scenario.tilt_deg * cfg.uncertainty.tilt[1])


def test_second_run_solves_nothing_and_is_byte_identical(reduced_run, reduced_configs, tmp_path):
    out, cache, _ = reduced_run
    results = run_surfaces(reduced_configs, tmp_path, cache=cache, progress=False)
    assert all(r["table"].attrs["solved"] == 0 for r in results.values())
    for name in ("pitch.json", "roll.json", "pitch_points.csv", "roll_points.csv"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name


def test_optima_from_another_machine_leave_the_committed_bytes(reduced_run, reduced_configs, tmp_path, monkeypatch):
    """Another CPU or BLAS returns the points' optima a few 1e-10 apart (2.7e-10 relative seen in Kp on
    a second 2-core machine): every output of the stage made from them says what this machine's say
    within design.stages.TOLERANCE, so `make -B surfaces` there keeps the committed bytes (stages.run)."""
    from design import stages
    from design.fit import pipeline

    out, cache, _ = reduced_run
    exact = pipeline.sweep_axes
    rng = np.random.default_rng(5)

    def last_bits_apart(cfgs, **kwargs):   # an optimum at a bound or a fixed gain is the bound on any machine
        tables = exact(cfgs, **kwargs)
        for cfg in cfgs:
            table = tables[cfg.axis]
            free = (table["at_bound"].fillna("") == "").to_numpy()
            for col in [g for g in ("kp", "ki", "kd") if cfg.gains[g].fixed is None] + ["objective"]:
                table[col] = table[col] * (1 + 3e-10 * free * rng.choice([-1.0, 1.0], len(table)))
        return tables

    monkeypatch.setattr(pipeline, "sweep_axes", last_bits_apart)
    run_surfaces(reduced_configs[:1], tmp_path, cache=cache, progress=False)   # pitch: a stage's axes are apart
    differ = 0
    for name in ("pitch.json", "pitch_points.csv"):
        old, new = (out / name).read_bytes(), (tmp_path / name).read_bytes()
        differ += old != new
        assert stages.difference(name, old, new) is None, name
    assert differ >= 2   # the perturbation reached the files: the tolerance, not luck, keeps them


def test_cache_never_returns_a_stale_optimum(tmp_path, monkeypatch):
    """A change to a derivation that shapes the NLP's numbers (here X1 from the physical
    table, in config.py, with the configuration file unchanged) re-solves every point (the
    middle of each row: its other point, X2 < 0, is the mirror, design.tuning.sweep.MIRROR_X2)."""
    cfg = reduced_config("pitch", levels=(0, 5), points=2)
    cfg = cfg.replace(solver=dataclasses.replace(cfg.solver, starts=cfg.solver.starts[:1]))
    first = sweep(cfg, backend="sequential", cache=tmp_path, progress=False)
    assert first.attrs["solved"] == 2 and len(first) == 4
    assert sweep(cfg, backend="sequential", cache=tmp_path, progress=False).attrs["solved"] == 0
    original = Physical.x1
    monkeypatch.setattr(Physical, "x1", lambda self, x3: 1.01 * original(self, x3))
    changed = sweep(cfg, backend="sequential", cache=tmp_path, progress=False)
    assert changed.attrs["solved"] == 2
    np.testing.assert_allclose(changed["x1"], 1.01 * first["x1"], rtol=1e-15)
    assert not np.allclose(changed["kp"], first["kp"], rtol=1e-9)


def test_cache_key_covers_the_points_stage_source(monkeypatch):
    from design import stages
    from design.tuning import sweep as sweep_module

    cfg = reduced_config("pitch", levels=(0, 5), points=3)
    x = cfg.point(0, 0.0)
    key = sweep_module.point_key(cfg, "problem", stages.digest("points"), x, None, True)
    assert key != sweep_module.point_key(cfg, "problem", "other source", x, None, True)
    assert key != sweep_module.point_key(cfg, "problem", stages.digest("points"), x, ([1.0, 2.0, 3.0], None),
                                                 False)
    files = stages.files("points")
    for module in ("config/schema", "config/load", "model/plant", "model/closedloop", "tuning/problem", "model/loop",
                   "model/scenario",
                   "tuning/sweep", "model/integrate"):
        assert f"design/{module}.py" in files


def test_committed_surfaces_validate():
    for path in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json"):
        _validate(ROOT / "surfaces" / path)
        GainSchedule.load(ROOT / "surfaces" / path)


@pytest.mark.parametrize("axis", ["pitch", pytest.param("roll", marks=pytest.mark.xfail(
    strict=True, reason="known: roll's Ki sits at its floor of 2.5 at 171 of 246 points (docs/decisions.md: the floor "
    "keeps heavy boxes settling against joint friction, which the design's channels do not model); the sign-off "
    "page shows the same row failing"))])
def test_committed_design_meets_acceptance(axis):
    """Issue criteria on the committed surfaces: every point solved, <= 5 % at a bound,
    R2 >= 0.98 for every scheduled gain, positive over the domain, Ms <= 2 between points."""
    cfg = load_axis(axis)
    table = pd.read_csv(ROOT / "surfaces" / f"{axis}_points.csv", keep_default_na=False)
    assert len(table) == 246 and table["success"].all()
    assert (table["at_bound"] != "").mean() <= 0.05
    doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
    assert doc["failed_points"] == []
    assert doc["provenance"]["config_sha256"] == cfg.digest()  # surfaces match the config
    for gain, fit in doc["fit"].items():
        assert fit["r2"] >= 0.98, (gain, fit)
    schedule = GainSchedule(doc)
    x2, x3 = cfg.grid.domain.samples(8)
    assert schedule.gains_array(x2, x3).min() > 0
    # robustness between grid points: Ms of the scheduled gains <= 2 over a 4x denser sampling
    x2, x3 = cfg.grid.domain.samples(4)
    order = np.argsort(cfg.grid.x3)
    x1 = np.interp(x3, np.asarray(cfg.grid.x3)[order], cfg.x1_levels[order])
    gains = schedule.gains_array(x2, x3)
    # every sample screened on 1000 frequencies (spacing 1.4 %: the peak read at most ~0.1 %
    # low), the 20 highest then on sensitivity_peak's own 4000
    re, im = loop_response(*gains, x1, x3, dense_grid(n=1000)[:, None], cfg.loop_constants)
    screen = 1 / np.sqrt(np.min((1 + re) ** 2 + im**2, axis=0))
    top = np.argsort(screen)[-20:]
    ms = [sensitivity_peak(*gains[:, k], x1[k], x3[k], cfg.loop_constants) for k in top]
    assert screen.size == x2.size and max(ms) <= 2.0 and screen.max() <= 2.0, (max(ms), screen.max())
    assert max(ms) == pytest.approx(screen.max(), rel=2e-3)


def test_a_surface_not_positive_over_the_domain_is_not_exported(reduced_run, reduced_configs, tmp_path, monkeypatch,
                                                                  capsys):
    _, cache, results = reduced_run
    cfg = reduced_configs[0]
    surfaces = fit_axis(cfg, results["pitch"]["table"])
    lows = check_positive(cfg, surfaces, "pitch")
    assert all(v > 0 for v in lows.values())
    # the table's Ki lowered by more than its minimum: the fitted Ki surface dips below 0
    shifted = results["pitch"]["table"].assign(ki=lambda t: t["ki"] - 1.5 * t["ki"].min() - 1.0)
    with pytest.raises(PipelineError, match=r"pitch: surface ki is -[0-9.]+ <= 0 at X2 = .*; not exported"):
        check_positive(cfg, fit_axis(cfg, shifted), "pitch")
    # through the CLI: exit 1, one line, nothing written
    import design.fit.pipeline

    monkeypatch.setattr(design.fit.pipeline, "fit_axis", lambda c, t, s=None: fit_axis(c, shifted, s))
    monkeypatch.setattr("design.config.load_axis", lambda a: cfg)
    code = cli_main(["surfaces", "--axis", "pitch", "--out", str(tmp_path), "--cache", str(cache), "--backend",
                     "sequential"])
    err = capsys.readouterr().err
    assert code == 1 and "error: pitch (design): surface ki is" in err and "not exported" in err
    assert not (tmp_path / "pitch.json").exists() and not (tmp_path / "pitch_points.csv").exists()


def test_json_writer_refuses_non_finite_numbers(tmp_path):
    doc = json.loads((ROOT / "surfaces" / "paper" / "pitch.json").read_text())
    doc["gains"]["kp"]["terms"][0][2] = math.nan
    with pytest.raises(ValueError, match="not JSON compliant"):
        dumps(doc)
    with pytest.raises(ValueError):
        write_document(tmp_path / "x.json", doc)
    assert not (tmp_path / "x.json").exists() and list(tmp_path.iterdir()) == []  # no partial file left
