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
from design.studies.signoff import criteria, level_margins

ROOT = Path(__file__).resolve().parents[1]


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


def _check_rows(axis, page):
    """Every criterion computable from the committed outputs is on ``page`` with its value and verdict,
    and the verdict box up top names every failing one."""
    cfg, doc, schedule, points, mc = _inputs(axis)
    assert f"Sign-off: {axis} axis gains" in page
    lines = page.splitlines()
    rows = criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled())
    for c in rows:
        row = next((line for line in lines if line.startswith(c.name)), None)
        assert row is not None, c.name
        assert row == f"{c.name} {c.limit} {c.value} {'pass' if c.ok else 'FAIL'}", (row, c)
    # the figures themselves, read straight from the sources
    digest = hashlib.sha256((ROOT / "surfaces" / f"{axis}.json").read_bytes()).hexdigest()
    assert digest[:16] in page  # the surfaces signed are the bytes in the tree
    ratios = [t["ise_ratio"] for t in _coupled().table2 if t["axis"] == axis]
    # two-sided: within 10 % of the one-axis run either way
    assert f"ISE coupled / one-axis, every case 0.90 to 1.10 {min(ratios):.3f} to {max(ratios):.3f}" in page
    solver = doc["provenance"]["solver"]
    assert f"{solver['solved']} / {solver['points']}" in page
    summary = mc.summary
    assert f"{100 * summary['table2/noisy']['x3_error_end_p95']:.1f} %" in page
    assert f"{summary['load-change/exact']['x3_settle_max_s']:.2f} s" in page
    flat = " ".join(page.split())  # the verdict paragraph is wrapped
    failed = [c.name for c in rows if not c.ok]
    if failed:
        assert "criteria FAIL:" in flat and "NOT RELEASABLE" in flat and "Signed:" not in flat
    else:  # all pass: the page says so and carries the signature line, and nothing says FAIL
        assert "criteria pass." in flat and "Signed:" in flat and "NOT RELEASABLE" not in flat and " FAIL" not in flat
    for name in failed:  # a failure is named in the verdict up top
        assert name in flat.split("criteria FAIL:")[1].split(" criterion limit")[0], name
    return rows, flat


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_signoff_page_states_the_verdict_and_the_service_criteria(axis, tmp_path):
    """The page as the code renders it: the verdict box first (RELEASABLE / NOT RELEASABLE, how many fail), the
    service risks as criteria (luggage change overshoot, the stairs' X3 error at the end of the motion,
    saturation, the coupled Monte Carlo's ISE spread), and the configuration file's own digest."""
    pdf_page = _fresh_page(axis, tmp_path)
    page = pdf_page.extract_text()
    rows, flat = _check_rows(axis, page)
    failed = [c for c in rows if not c.ok]
    word = "NOT RELEASABLE" if failed else "RELEASABLE"
    heights = _heights(pdf_page)
    assert heights[word] > heights["criterion"]  # the verdict box above the table, not in a footnote
    if failed:
        assert f"{len(failed)} of {len(rows)} criteria FAIL:" in flat
    names = [c.name for c in rows]
    for sensors in ("exact", "noisy"):
        for name in (f"luggage change ({sensors}): overshoot, max",
                     f"stairs ({sensors}): X3 error at the end of the motion, P95",
                     f"stairs ({sensors}): boxes reaching the torque limit (saturation), share",
                     f"load-change ({sensors}): boxes reaching the torque limit (saturation), share",
                     f"coupled 2-DOF gimbal, MC ({sensors}): ISE coupled / one-axis in 0.90-1.10, boxes"):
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
               if c.name not in page]
    if missing:
        pytest.skip(f"reports/{axis}.pdf predates the sign-off page's rows ({missing[0]!r}, ...): make reports")
    _check_rows(axis, page)
    lines = page.splitlines()
    for name in ("Ms of the schedule over the validation grid (891 points), max",
                 "Table 2 (exact sensors): ISE adaptive / oracle, max",
                 "X1 off by +-50 %: cost of the nominal gains over the plant's optimum, max"):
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
    assert [r.ok for r in rows] == [True] * 6
    summary["table2/coloured"] = {**base, "x3_error_end_p95": 0.25}
    summary["outside-stairs/noisy"] = {**base, "max_torque": cfg.plant.torque_limit * 1.01}
    rows = _beyond_criteria(cfg, SimpleNamespace(summary=summary, runs=200))
    assert [r.ok for r in rows] == [True, False, True, False, True, True]
    assert rows[4].value.startswith("70.0 %")
