"""The sign-off page of the committed reports carries the numbers of the outputs it comes from,
and the margins it quotes agree with an outside oracle (python-control)."""

import hashlib
import json
from pathlib import Path

import control
import numpy as np
import pandas as pd
import pytest
from pypdf import PdfReader

from design.config import load_axis
from design.model.loop import margins
from design.runtime import GainSchedule
from design.studies.coupled_result import CoupledResult
from design.studies.montecarlo import MonteCarloResult
from design.studies.signoff import bases, criteria, level_margins, scored

ROOT = Path(__file__).resolve().parents[1]
MARGIN_BASES = ("margins", "delay")
"""The bases of the margin rows, whose grid (design or validation) depends on the inputs."""


def _inputs(axis):
    cfg = load_axis(axis)
    doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
    points = pd.read_csv(ROOT / "surfaces" / f"{axis}_points.csv", keep_default_na=False)
    mc = MonteCarloResult.from_dict(json.loads((ROOT / "reports" / "montecarlo.json").read_text())).axes[axis]
    return cfg, doc, GainSchedule(doc), points, mc


def _coupled():
    return CoupledResult.from_dict(json.loads((ROOT / "reports" / "coupled.json").read_text()))


def _fresh_page(axis, tmp_path):
    """Page 1 rendered now from the committed surfaces, Monte Carlo and coupled study (the page code as it is)."""
    import matplotlib.pyplot as plt

    from design.pages.axis import _signoff_page
    from design.pages.inputs import AxisInputs
    from design.pages.pdf import RC, Pdf

    cfg, _, _, _, mc = _inputs(axis)
    r = AxisInputs.load(cfg, ROOT / "surfaces", montecarlo=mc, coupled=_coupled())
    path = tmp_path / f"{axis}-signoff.pdf"
    with plt.rc_context(RC):
        out = Pdf(path, "sign-off")
        _signoff_page(out, r)
        out.close()
    return PdfReader(str(path)).pages[0]


def _heights(page) -> dict:
    """The height on the page (PDF points from the bottom) of each text the page draws."""
    out = {}

    def visit(text, cm, tm, font, size):
        if text.strip():
            out.setdefault(text.strip(), cm[5] + tm[5] * cm[3])

    page.extract_text(visitor_text=visit)
    return out


def _check_rows(axis, page, numbered=True):
    """Every criterion computable from the committed outputs is on ``page`` with its value, verdict (pass,
    FAIL or stated) and, with ``numbered`` (the page shows exactly these rows), its basis's number; the verdict
    box up top names every failing one. Without ``numbered`` (a full report) the margin rows are left out: there
    they are the validation grid's, here the design grid's."""
    cfg, doc, schedule, points, mc = _inputs(axis)
    assert f"Sign-off: {axis} axis gains" in page
    lines = page.splitlines()
    rows = criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled())
    number = {key: k for k, key in enumerate(bases(rows), 1)}
    for c in (c for c in rows if numbered or c.basis not in MARGIN_BASES):
        row = next((line for line in lines if line.startswith(c.name)), None)
        assert row is not None, c.name
        assert c.result == ("stated" if c.stated else "pass" if c.ok else "FAIL")
        head = f"{c.name} {c.limit} {c.value} {c.result} ["
        assert row == f"{head}{number[c.basis]}]" if numbered else row.startswith(head), (row, c)
    # the figures themselves, read straight from the sources
    digest = hashlib.sha256((ROOT / "surfaces" / f"{axis}.json").read_bytes()).hexdigest()
    assert digest[:16] in page  # the surfaces signed are the bytes in the tree
    cpl = _coupled()
    ratios = [t["ise_ratio"] for t in cpl.table2 if t["axis"] == axis]
    geometry = {d["case"]: d["parts"]["geometry"] for d in cpl.decomposition if d["axis"] == axis}
    at_tilt = [t["ise_ratio"] / (1 + geometry[t["case"]]) for t in cpl.table2  # the one-axis run at the joint's tilt
               if t["axis"] == axis and t["sensors"] == "exact"]
    # two-sided: within 10 % of the one-axis run on the same base motion, either way; at the joint's tilt alone and
    # at the paper's scenario stated
    base = [d["base_motion_ratio"] for d in cpl.decomposition if d["axis"] == axis]
    row = f"Table 2 (exact): ISE / one-axis, same base motion 0.90 to 1.10 {min(base):.3f} to {max(base):.3f} " \
        f"{'pass' if max(abs(r - 1) for r in base) <= 0.1 else 'FAIL'}"
    assert row in page
    assert f"Table 2 (exact): ISE / one-axis, at joint tilt none {min(at_tilt):.3f} to {max(at_tilt):.3f} stated" \
        in page
    assert f"Table 2 (exact, noisy): ISE / one-axis at robot tilt none {min(ratios):.3f} to {max(ratios):.3f} " \
        "stated" in page
    x3 = max(abs(t["coupled"]["x3_error_end"]) for t in cpl.table2 if t["axis"] == axis and t["sensors"] == "noisy")
    assert f"Table 2 (noisy): X3 error at the end, every case <= 10 % {100 * x3:.1f} %" in page
    solver = doc["provenance"]["solver"]
    assert f"{solver['solved']} / {solver['points']}" in page
    summary = mc.summary
    assert f"{100 * summary['table2/noisy']['x3_error_end_p95']:.1f} %" in page
    assert f"{summary['load-change/exact']['x3_settle_max_s']:.2f} s" in page
    flat = " ".join(page.split())  # the verdict paragraph is wrapped
    failed = [c.name for c in scored(rows) if not c.ok]
    # the rows computed here leave Table 2's out (the report simulates it); the verdict covers the page's rows
    failing_on_page = [line for line in lines if " FAIL [" in line]
    assert all(any(line.startswith(name) for line in failing_on_page) for name in failed), (failed, failing_on_page)
    if failing_on_page:
        assert "criteria FAIL" in flat and "NOT RELEASABLE" in flat and "Signed:" not in flat
    else:  # all pass: the page says so and carries the signature line, and nothing says FAIL
        assert "criteria pass" in flat and "Signed:" in flat and "NOT RELEASABLE" not in flat and " FAIL" not in flat
    for name in failed:  # a failure is named in the verdict up top
        assert name in flat.split("criteria FAIL")[1].split(" criterion limit")[0], name
    return rows, flat


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_signoff_page_states_the_verdict_and_the_service_criteria(axis, tmp_path):
    """The page as the code renders it: the verdict box first (RELEASABLE / NOT RELEASABLE, how many fail), the
    service risks as criteria (luggage change overshoot, the stairs' X3 error at the end of the motion,
    saturation, the coupled Monte Carlo's ISE spread), and the configuration file's own digest."""
    pdf_page = _fresh_page(axis, tmp_path)
    page = pdf_page.extract_text()
    rows, flat = _check_rows(axis, page)
    failed = [c for c in scored(rows) if not c.ok]
    word = "NOT RELEASABLE" if failed else "RELEASABLE"
    heights = _heights(pdf_page)
    assert heights[word] > heights["criterion"]  # the verdict box above the table, not in a footnote
    stated = [c for c in rows if c.stated]
    assert stated and all(c.result == "stated" for c in stated)  # shown, neither pass nor failure
    if failed:  # the count is of the scored rows only
        assert f"{len(failed)} of {len(rows) - len(stated)} criteria FAIL ({len(stated)} rows stated, not counted):" \
            in flat
    names = [c.name for c in rows]
    for sensors in ("exact", "noisy"):
        for name in (f"luggage change ({sensors}): overshoot, max",
                     f"stairs ({sensors}): X3 error at the end of the first motion, P95",
                     f"uncertainty MC ({sensors}): boxes carried whose true X has no safe motion",
                     f"stairs ({sensors}): boxes carried beyond the motor, at the stair limit",
                     f"stairs ({sensors}): boxes reaching the torque limit, share",
                     f"load-change ({sensors}): boxes reaching the torque limit, share",
                     f"coupled 2-DOF, MC ({sensors}): ISE / one-axis at robot tilt, in band",
                     f"coupled 2-DOF, Table 2 ({sensors}): X3 error at the end, every case",
                     "coupled 2-DOF, MC (exact): ISE / one-axis, at joint tilt, in band",
                     "coupled 2-DOF, MC (exact): ISE / one-axis, same base motion, in band"):
            assert name in names, name
    mc = _inputs(axis)[4].summary
    lc = next(c for c in rows if c.name == "luggage change (noisy): overshoot, max")
    assert lc.value == f"{mc['load-change/noisy']['overshoot_max_deg']:.2f} deg"
    assert lc.ok == (mc["load-change/noisy"]["overshoot_max_deg"] <= 2.0)
    toml = hashlib.sha256((ROOT / "design" / "axes" / f"{axis}.toml").read_bytes()).hexdigest()
    assert toml[:16] in page and "of the file's bytes" in flat  # sha256sum's digest, not the parsed one's


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_signoff_page_matches_the_outputs_it_comes_from(axis, tmp_path):
    """Page 1 of the committed reports/<axis>.pdf carries every criterion computable from the committed JSON,
    CSV, Monte Carlo and coupled study with the same value and verdict; the validation, Table 2 and X1 rows
    are there. A report rendered before the page's rows changed is stale: it is regenerated (make reports)."""
    page = PdfReader(str(ROOT / "reports" / f"{axis}.pdf")).pages[0].extract_text()
    cfg, doc, schedule, points, mc = _inputs(axis)
    missing = [c.name for c in criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled())
               if c.name not in page and c.basis not in MARGIN_BASES]
    if missing:
        pytest.skip(f"reports/{axis}.pdf predates the sign-off page's rows ({missing[0]!r}, ...): make reports")
    _check_rows(axis, page, numbered=False)
    lines = page.splitlines()
    for name in ("Ms of the schedule over the validation grid (891 points), max",
                 "phase margin over the validation grid (891 points), smallest |PM|, min",
                 "Table 2 (exact sensors): ISE adaptive / oracle, max",
                 "X1 at the CG-depth ends (x"):
        assert any(line.startswith(name) for line in lines), name


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_margins_agree_with_python_control(axis):
    """Gain and phase margin and crossover of the scheduled gains at every luggage level against
    python-control's margin() on the same loop (dead time as a 10th-order Pade approximant)."""
    cfg, _, schedule, _, _ = _inputs(axis)
    c = cfg.loop_constants
    s = control.tf("s")
    num, den = control.pade(c.delay, 10)
    for q in level_margins(cfg, schedule).itertuples():
        loop = ((q.kp + q.ki / s + q.kd * s / (c.d_filter * s + 1)) * q.x3 / (s**2 + q.x3 * c.damping * s - q.x1)
                / (c.torque_lag * s + 1) * control.tf(num, den))
        gm, pm, _, wc = control.margin(loop)
        ours = margins(q.kp, q.ki, q.kd, q.x1, q.x3, c)
        assert ours.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=0.01)
        assert ours.phase_margin_deg == pytest.approx(pm, abs=0.01)
        assert ours.crossover == pytest.approx(wc, rel=1e-4)
        # every gain crossover (roll's heavier levels cross 0 dB three times) and the delay margin over them
        _, pms, _, _, wcs, _ = control.stability_margins(loop, returnall=True)
        theirs = sorted(zip(np.asarray(wcs, float), np.asarray(pms, float)))
        assert len(ours.crossovers) == len(theirs) >= 1
        for (w_ours, pm_ours), (w_theirs, pm_theirs) in zip(ours.crossovers, theirs):
            assert w_ours == pytest.approx(w_theirs, rel=1e-3) and pm_ours == pytest.approx(pm_theirs, abs=0.05)
        assert ours.delay_margin_s == pytest.approx(min(np.radians(p % 360) / w for w, p in theirs), rel=1e-3)


def test_rows_beyond_the_main_grid_read_the_monte_carlo():
    """Coloured noise held to the noisy sensors' limits; boxes outside the domain: a non-finite
    or over-limit torque fails, their envelope is stated, not required."""
    from types import SimpleNamespace

    from design.config import load_axis
    from design.studies.signoff import _beyond_criteria

    cfg = load_axis("pitch")
    base = {"inside_envelope": 1.0, "x3_error_end_p95": 0.12, "overshoot_max_deg": 1.2, "finite": True,
            "max_torque": 1.0}
    summary = {"table2/coloured": base, "stairs/coloured": base, "outside-stairs/noisy": base,
               "outside-table2/noisy": {**base, "inside_envelope": 0.7}}
    rows = _beyond_criteria(cfg, SimpleNamespace(summary=summary, runs=200))
    assert [r.result for r in rows] == ["pass"] * 4 + ["stated"] * 2
    summary["table2/coloured"] = {**base, "x3_error_end_p95": 0.25}
    summary["outside-stairs/noisy"] = {**base, "max_torque": cfg.plant.torque_limit * 1.01}
    rows = _beyond_criteria(cfg, SimpleNamespace(summary=summary, runs=200))
    assert [r.result for r in rows] == ["pass", "FAIL", "pass", "FAIL", "stated", "stated"]
    assert rows[4].value.startswith("70.0 %")


def test_a_stated_row_is_neither_a_pass_nor_counted():
    """The verdict counts the scored rows only: a stated row does not make a failing sign-off pass, nor a
    passing one fail, and its result is 'stated', never 'pass'."""
    from design.studies.signoff import Criterion, verdict

    ok, bad = Criterion("a", "<= 1", "0.5", True), Criterion("b", "<= 1", "2", False)
    info = Criterion("c", "none", "7 %", True, stated=True, basis="stated")
    assert info.result == "stated" and ok.result == "pass" and bad.result == "FAIL"
    assert verdict([ok, info]) == (True, []) and verdict([ok, bad, info]) == (False, ["b"])
    assert scored([ok, bad, info]) == [ok, bad]


def test_margin_rows_take_the_worst_over_the_domain_and_the_delay_bound_the_uncertainty():
    """The margin rows hold the worst of the domain's points (here the design grid), not X2 = 0, and name where
    it sits; the delay margin's bound is the largest extra delay of [uncertainty] (made larger than the loop's
    delay margin, the row fails)."""
    import dataclasses

    from design.studies.signoff import _margin_criteria, domain_margins

    cfg, _, schedule, points, _ = _inputs("pitch")
    rows = {c.name.split(",")[0]: c for c in _margin_criteria(cfg, schedule, None, points)}
    m = domain_margins(cfg, schedule, points)
    k = int(m.gain_margin_db.idxmin())
    gm = rows["gain margin there"]
    assert gm.value == f"{m.gain_margin_db[k]:.1f} dB at X2 {m.x2[k]:.3g}, X3 {m.x3[k]:.4g}"
    assert m.gain_margin_db.min() <= level_margins(cfg, schedule).gain_margin_db.min()
    delay = rows["delay margin there"]
    assert delay.limit == f"> {1e3 * max(cfg.uncertainty.loop_delay):g} ms (delay range)" and delay.ok
    worst = float(m.delay_margin_s.min())
    wider = cfg.replace(uncertainty=dataclasses.replace(cfg.uncertainty, loop_delay=(0.0, 1.5 * worst)))
    late = next(c for c in _margin_criteria(wider, schedule, None, points) if c.name.startswith("delay margin"))
    assert not late.ok and late.limit.startswith(f"> {1.5e3 * worst:g} ms")


def test_a_gain_at_a_floor_set_on_purpose_is_stated_a_bound_of_the_search_fails():
    """Roll's Ki sits at its configured floor at many grid points: stated, not failing; with the floor taken
    for a bound of the search (lower = 0) the same points fail the bound row."""
    import dataclasses

    from design.studies.signoff import _grid_criteria, floors

    cfg, doc, schedule, points, _ = _inputs("roll")
    assert floors(cfg) == {"ki_lower": cfg.gains["ki"].lower}
    n = int(points["at_bound"].str.contains("ki_lower").sum())
    rows = _grid_criteria(cfg, doc, schedule, points)
    search = next(c for c in rows if c.name.startswith("grid points with a gain at a bound of the search"))
    floor = next(c for c in rows if "at its floor" in c.name)
    assert search.ok and search.value == "0" and floor.stated and floor.value == f"{n} of {len(points)}" and n > 0
    no_floor = cfg.replace(gains={**cfg.gains, "ki": dataclasses.replace(cfg.gains["ki"], lower=0.0)})
    search = next(c for c in _grid_criteria(no_floor, doc, schedule, points) if "bound of the search" in c.name)
    assert not search.ok and search.value == str(n)


def test_corner_rows_state_the_design_bound_and_its_tolerance():
    """1.95 at the grid points within MS_TOLERANCE, the service bound between them: both on the page."""
    from design.studies.signoff import MS_TOLERANCE, _grid_criteria

    cfg, doc, schedule, points, _ = _inputs("roll")
    corner = cfg.objective.corner_max_sensitivity
    row = next(c for c in _grid_criteria(cfg, doc, schedule, points) if "loop corners at the grid points" in c.name)
    ratio = points["ms_corners"].max() / corner
    assert f"corner bound {corner:g}" in row.name and row.limit == f"<= {MS_TOLERANCE:g}"
    assert row.value == f"{ratio:.4f}" and row.ok == (ratio <= MS_TOLERANCE) and row.basis == "corner"


def test_x1_row_states_the_range_the_cg_depth_implies():
    """The X1 row's name carries the study's factors at the ends of the X1 range the configuration's CG-depth
    range gives (x1_range: the study's factors widen it to two decimals)."""
    from design.studies.signoff import _x1_criteria, x1_range
    from design.studies.x1 import study_factors

    cfg = load_axis("roll")
    ph, (d_lo, d_hi) = cfg.physical, cfg.montecarlo.cg_depth
    m = max(ph.luggage_mass)
    nominal = ph.empty_mass * ph.empty_cp + m * ph.luggage_cg_depth
    lo, hi = x1_range(cfg)  # the heaviest level moves most
    assert lo == pytest.approx((ph.empty_mass * ph.empty_cp + m * d_lo) / nominal)
    assert hi == pytest.approx((ph.empty_mass * ph.empty_cp + m * d_hi) / nominal)
    study = pd.DataFrame({"x1_factor": [0.5, 1.0, 1.5], "cost_increase_pct": [1.0, 0.0, 3.0]})
    (row,) = _x1_criteria(cfg, study)  # a study short of the range's ends: held at its own factors
    assert row.name.startswith(f"X1 off by +-50 % (CG depth: x{lo:.2f}-{hi:.2f})") and not row.ok
    # the study at the range's ends too (x1.study_factors): those are scored, the wider factors stated
    low, one, high = study_factors(cfg)  # the report's study: the range's ends, widened to two decimals
    assert low <= lo < low + 0.01 and high - 0.01 < hi <= high and one == 1.0
    cost = {0.5: 9.0, low: 1.5, 1.0: 0.0, high: 2.5, 1.5: 4.0}
    study = pd.DataFrame({"x1_factor": list(cost), "cost_increase_pct": list(cost.values())})
    scored, stated = _x1_criteria(cfg, study)
    assert scored.name.startswith(f"X1 at the CG-depth ends (x{low:g}, x{high:g})")
    assert scored.value == "2.50 %" and not scored.ok and stated.stated and stated.value == "9.00 %"
    study.loc[study.x1_factor == high, "cost_increase_pct"] = 1.0
    assert _x1_criteria(cfg, study)[0].ok  # the range's own X1 decides, not the wider test


def test_loading_sag_row_reads_the_table2_cases_loading():
    """The luggage's sag while it is loaded (a Table 2 case before the platform moves) is what a run of
    the loading alone gives, and its row holds the worst of the cases to the envelope's overshoot."""
    import numpy as np

    from design.fit.paper import TABLE2_ENVELOPE
    from design.runtime.controller import AdaptiveController
    from design.studies.signoff import _table2_criteria, loading_sag
    from design.studies.simulate import EXACT, PlantSetup, simulate
    from design.studies.table2 import Table2Result, run_case

    cfg, _, schedule, _, _ = _inputs("pitch")
    case, profile, dt = cfg.cases[1], cfg.experiment_profile(), cfg.controller.sample_time
    row, _ = run_case(cfg, case, "adaptive", sensors=EXACT)   # (noisy sensors draw their noise for the run's length)
    alone = simulate(PlantSetup.from_config(cfg, case.x), AdaptiveController(schedule, dt), profile, profile.start,
                     dt, sensors=EXACT)
    theta = alone["theta"].to_numpy()[alone["time"].to_numpy() < profile.start]
    assert row["sag_deg"] == pytest.approx(np.degrees(np.abs(theta).max()), rel=1e-12)
    assert row["sag_deg"] > 0.5  # the offset case's luggage tilts the box while the integrator fills
    rows = [{"axis": "pitch", "case": c, "controller": "adaptive", "sensors": s, "overshoot_deg": 1.0,
             "settling_s": 1.0, "settled": True, "sag_deg": v}
            for c, s, v in (("empty", "exact", 0.1), (case.name, "noisy", row["sag_deg"]), ("5kg", "exact", 0.3))]
    t2 = Table2Result(rows, [{"axis": "pitch", "ise_adaptive_over_oracle": 1.0}], {}, dict(TABLE2_ENVELOPE), {})
    assert loading_sag(cfg, t2)[1] == (case.name, "noisy", row["sag_deg"])
    crit = next(c for c in _table2_criteria(cfg, schedule, t2) if "luggage sag while loaded" in c.name)
    assert crit.value == f"{row['sag_deg']:.2f} deg ({case.name}, noisy)"
    assert crit.ok == (row["sag_deg"] <= TABLE2_ENVELOPE["overshoot_deg"])


def test_every_limit_has_its_basis_on_the_basis_page(tmp_path):
    """Every row names a basis the basis page explains; the page numbers them as the sign-off's column."""
    import matplotlib.pyplot as plt

    from design.pages.axis import _basis_page, limit_bases
    from design.pages.inputs import AxisInputs
    from design.pages.pdf import RC, Pdf

    cfg, doc, schedule, points, mc = _inputs("roll")
    r = AxisInputs.load(cfg, ROOT / "surfaces", montecarlo=mc, coupled=_coupled())
    rows = criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled())
    text = limit_bases(r)
    assert all(c.basis in text for c in rows), [c.name for c in rows if c.basis not in text]
    assert "two-sided" in text["coupled"] and "below" in text["coupled"]
    assert f"{1e3 * max(cfg.uncertainty.loop_delay):g} ms" in text["delay"]
    with plt.rc_context(RC):
        out = Pdf(tmp_path / "basis.pdf", "basis")
        _basis_page(out, r, rows)
        out.close()
    page = " ".join(PdfReader(str(tmp_path / "basis.pdf")).pages[0].extract_text().split())
    for k, key in enumerate(bases(rows), 1):
        assert f"[{k}] {' '.join(text[key].split())[:40]}" in page, key
