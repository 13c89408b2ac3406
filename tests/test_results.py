"""The studies' results as objects: their tables (to_frame) hold every run, their plots draw every
box, and their JSON reads back to the same object."""

import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from design.model.bodies import locked_x  # noqa: E402
from design.model.coupled import PRODUCT_ROWS  # noqa: E402
from design.pages.plots import coupled_response, montecarlo_distributions, table2_overshoot, validation_maps  # noqa: E402
from design.runtime.contract import AXES  # noqa: E402
from design.studies.coupled_result import CoupledResult  # noqa: E402
from design.studies.montecarlo import MonteCarloResult  # noqa: E402
from design.studies.signoff import COUPLED_ISE_SHARE  # noqa: E402
from design.studies.table2 import Table2Result  # noqa: E402
from design.studies.validation import ValidationResult  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _montecarlo() -> MonteCarloResult:
    return MonteCarloResult.from_dict(json.loads((ROOT / "reports" / "montecarlo.json").read_text()))


def test_montecarlo_result_round_trips_and_tabulates_every_box():
    data = json.loads((ROOT / "reports" / "montecarlo.json").read_text())
    result = MonteCarloResult.from_dict(data)
    assert result.to_dict() == data  # the committed JSON is exactly the object's
    for axis in AXES:
        mc = result.axes[axis]
        frame = mc.to_frame("table2/noisy/adaptive")
        assert len(frame) == mc.runs and {"mass", "overshoot_deg", "x3_error_end"} <= set(frame.columns)
        np.testing.assert_array_equal(frame["mass"], mc.draws["mass"])
    summary = result.to_frame()
    assert set(summary["axis"]) == set(AXES) and "inside_envelope" in summary.columns


def _schema_check(name: str):
    """The messages of docs/schemas/<name>.schema.json (JSON Schema 2020-12) on a copy of reports/<name>.json,
    altered in place by ``change`` if one is given."""
    import copy

    import jsonschema

    schema = json.loads((ROOT / "docs" / "schemas" / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    check = jsonschema.Draft202012Validator(schema)
    data = json.loads((ROOT / "reports" / f"{name}.json").read_text())

    def errors(change=None):
        bad = copy.deepcopy(data)
        if change is not None:
            change(bad)
        return [e.message for e in check.iter_errors(bad)]

    return errors


def test_the_committed_montecarlo_json_meets_its_schema_and_a_renamed_metric_does_not():
    """reports/montecarlo.json against docs/schemas/montecarlo.schema.json (JSON Schema 2020-12): the
    committed file passes; a metric the sign-off reads renamed, a run under a name no study writes, a
    figure written as text and a digest cut short each fail it."""
    errors = _schema_check("montecarlo")
    assert errors() == []
    broken = lambda change: errors(lambda d: change(d["axes"]["pitch"]))  # noqa: E731
    lc = "load-change/exact"
    assert any("x3_settle_max_s" in m for m in broken(lambda a: a["summary"][lc].update(
        x3_settle_max=a["summary"][lc].pop("x3_settle_max_s"))))
    assert broken(lambda a: a["per_run"].update({"table2/exact/perfect": a["per_run"]["table2/exact/oracle"]}))
    assert broken(lambda a: a["summary"]["table2/noisy"].update(x3_error_end_p95="1.7 %"))
    assert broken(lambda a: a.update(surfaces_sha256=a["surfaces_sha256"][:16]))


def test_the_committed_coupled_json_meets_its_schema_and_a_renamed_figure_does_not():
    """reports/coupled.json against docs/schemas/coupled.schema.json: the committed file passes; a figure the
    sign-off reads renamed, a Table 2 row of an unknown axis and a Monte Carlo summary under a name no study
    writes each fail it."""
    broken = _schema_check("coupled")
    assert broken() == []
    pitch = "exact/pitch"
    assert any("x3_error_end_p95_coupled" in m for m in broken(lambda d: d["montecarlo"]["summary"][pitch].update(
        x3_error_p95_coupled=d["montecarlo"]["summary"][pitch].pop("x3_error_end_p95_coupled"))))
    assert broken(lambda d: d["table2"][0].update(axis="yaw"))
    assert broken(lambda d: d["montecarlo"]["summary"].update({"exact/yaw": {}}))


def test_montecarlo_plot_draws_every_box():
    mc = _montecarlo().axes["pitch"]
    fig, axes = plt.subplots(3, 2)
    montecarlo_distributions(mc, axes)
    for col in range(2):
        overshoot = axes[0, col].patches[:40]  # the adaptive runs' 40 bins, drawn first
        assert sum(p.get_height() for p in overshoot) == mc.runs  # every box inside the 2 deg axis
    plt.close(fig)


def test_table2_result_selects_and_plots():
    rows = [{"axis": "pitch", "case": c, "controller": k, "sensors": "exact", "overshoot_deg": v, "settling_s": 1.0,
             "ise": 1e-4, "left_band": True, "settled": True}
            for c in ("empty", "5kg") for k, v in (("adaptive", 1.2), ("fixed", 3.0))]
    paper = {"pitch": {"empty": {"overshoot_deg": 1.7, "settling_s": 0.64}, "5kg": {"overshoot_deg": 1.77,
                                                                                   "settling_s": 2.19}}}
    t2 = Table2Result(rows, [], {}, {"overshoot_deg": 2.0, "settling_s": 2.45}, paper)
    assert len(t2.to_frame()) == 4 and [r["case"] for r in t2.select("pitch", "fixed")] == ["empty", "5kg"]
    assert Table2Result.from_dict(t2.to_dict()) == t2
    ax = table2_overshoot(t2, "pitch")
    heights = [p.get_height() for p in ax.patches]
    assert heights == [1.2, 1.2, 3.0, 3.0, 1.7, 1.77]  # adaptive, fixed, the paper's measurements, per case
    plt.close(ax.figure)


def test_validation_result_maps_every_point():
    table = pd.DataFrame({"x1": -10.0, "x2": [0.0, 1.0, -1.0], "x3": [8.0, 9.0, 10.0],
                          "cost_increase_pct": [0.1, 2.0, -1.0], "ms": [1.2, 1.3, 1.4],
                          "phase_margin_deg": [50.0, 45.0, 40.0]})
    v = ValidationResult(table, density=2, resolved=0)
    assert len(v) == 3 and v.worst(1)["x2"].tolist() == [1.0]
    axes = validation_maps(v)
    assert [len(ax.collections[0].get_offsets()) for ax in axes] == [3, 3, 3]
    plt.close(axes[0].figure)


def test_coupled_result_tabulates_table2_on_both_plants():
    data = json.loads((ROOT / "reports" / "coupled.json").read_text())
    r = CoupledResult.from_dict(data)
    frame = r.to_frame()
    assert len(frame) == len(r.table2) and {"one_axis_overshoot_deg", "coupled_overshoot_deg"} <= set(frame.columns)
    # each committed figure carries 9 significant digits (design.atomic.STUDY_DIGITS): the ratio of two, 1e-8
    np.testing.assert_allclose(frame["coupled_ise"] / frame["one_axis_ise"], frame["ise_ratio"], rtol=2e-8)
    axes = coupled_response(r)
    assert len(axes) == len(AXES) and all(len(ax.lines) == 2 for ax in axes)
    plt.close(axes[0].figure)


def test_the_coupled_ise_ratios_do_not_depend_on_the_gains():
    """The claim the sign-off's coupled ISE basis rests on (docs/decisions.md): the ratio is a property of the
    plants, not of the gains. With the true X, the schedule's gains halved or doubled move coupled / one-axis by
    less than half the tolerance: at the joint's tilt and on the same base motion on Table 2 (measured: at most
    0.042, pitch 3 kg offset at the joint's tilt), and on the same base motion for every Monte Carlo box
    (measured: 0.034 pitch, 0.028 roll)."""
    r = CoupledResult.from_dict(json.loads((ROOT / "reports" / "coupled.json").read_text()))
    tol = r.settings["ise_tolerance"]
    for d in r.decomposition:
        for key in ("true_x_ratio_by_gain_factor", "base_motion_ratio_true_x_by_gain_factor"):
            by_gain = d[key]
            assert set(by_gain) == {"0.5", "1", "2"}, by_gain
            assert max(by_gain.values()) - min(by_gain.values()) < 0.5 * tol, (d["case"], d["axis"], key, by_gain)
        assert by_gain["1"] == d["base_motion_ratio_true_x"]  # the gains as designed: the same run
    for a in AXES:
        by_gain = r.montecarlo["split"][a]["base_motion_true_x_by_gain_factor"]
        assert set(by_gain) == {"0.5", "1", "2"}
        assert max(v["largest_change"] for v in by_gain.values()) < 0.5 * tol, (a, by_gain)


def test_the_coupled_ise_exception_is_the_products_of_inertia():
    """What the sign-off names as the cause of the coupled ISE rows outside the band (signoff.KNOWN_CAUSES): the
    bodies' products of inertia. The same boxes with them zeroed (X unchanged: design.model.bodies.locked_x does not
    read them), both runs with the true X on the same base motion, meet the Monte Carlo's share on both axes
    (measured: 100 % on both; with them roll 87.5 %)."""
    r = CoupledResult.from_dict(json.loads((ROOT / "reports" / "coupled.json").read_text()))
    params = np.asarray(r.montecarlo["bodies"]["params"], float).T
    bare = params.copy()
    bare[list(PRODUCT_ROWS)] = 0.0
    assert np.any(params[list(PRODUCT_ROWS)] != 0)
    for with_products, without in zip(locked_x(params), locked_x(bare)):
        np.testing.assert_array_equal(with_products, without)
    for a in AXES:
        split = r.montecarlo["split"][a]
        assert split["base_motion_true_x_without_products"]["within_tolerance"] >= COUPLED_ISE_SHARE, a


def test_the_products_feedforward_brings_the_coupled_loop_to_the_design_models():
    """The coupled study's Monte Carlo on the same base motion (exact sensors, the sign-off's reference): with the
    pair controller's feed-forward of the products of inertia at least the sign-off's share in band on both axes
    (measured: pitch 100 %, roll 95.0 %); on roll well above the same boxes without it (88.0 %, the study's
    coupled-no-feedforward run), and on pitch, whose q is 0, the same."""
    r = CoupledResult.from_dict(json.loads((ROOT / "reports" / "coupled.json").read_text()))
    share = {a: {k: r.montecarlo["split"][a][k]["within_tolerance"] for k in ("base_motion",
                                                                               "base_motion_without_feedforward")}
             for a in AXES}
    for a in AXES:
        assert share[a]["base_motion"] >= COUPLED_ISE_SHARE, (a, share)
    assert share["roll"]["base_motion"] >= share["roll"]["base_motion_without_feedforward"] + 0.03, share
    assert abs(share["pitch"]["base_motion"] - share["pitch"]["base_motion_without_feedforward"]) <= 0.01, share


def test_the_figures_page_quotes_the_committed_outputs():
    """docs/figures.md is what design.pages.figures writes from the committed JSON today, and its
    numbers are the JSON's (a share of the Monte Carlo, the bench's speed-up)."""
    from design.artefacts import Artefacts
    from design.pages.figures import figures_page

    page = figures_page(Artefacts(ROOT / "surfaces", ROOT / "reports"))
    assert (ROOT / "docs" / "figures.md").read_text() == page
    mc = json.loads((ROOT / "reports" / "montecarlo.json").read_text())["axes"]["roll"]["summary"]["table2/noisy"]
    row = next(line for line in page.splitlines() if line.startswith("| roll | table2/noisy |"))
    assert f"| {100 * mc['x3_error_end_p95']:.1f} % |" in row   # 2.8 %
    assert f"| {round(200 * mc['inside_envelope'])}/200 ({100 * mc['inside_envelope']:.1f} %) |" in row
    assert not re.search(r"\d[eE][+-]\d", page)   # 100.0 %, not 1e+02 %; no exponent anywhere
    assert "| roll | outside-table2/noisy |" in page   # every test, the failing ones too
    bench = json.loads((ROOT / "reports" / "bench.json").read_text())
    assert f"({bench['speedup']:.0f}x)" in page
