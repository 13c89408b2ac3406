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


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_signoff_page_matches_the_outputs_it_comes_from(axis):
    """Every criterion computable from the committed JSON, CSV, Monte Carlo and coupled study is on
    page 1 of reports/<axis>.pdf with the same value and verdict; the validation, Table 2 and X1 rows
    are there."""
    cfg, doc, schedule, points, mc = _inputs(axis)
    page = PdfReader(str(ROOT / "reports" / f"{axis}.pdf")).pages[0].extract_text()
    assert f"Sign-off: {axis} axis gains" in page
    lines = page.splitlines()
    for c in criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled()):
        row = next((line for line in lines if line.startswith(c.name)), None)
        assert row is not None, c.name
        assert row == f"{c.name} {c.limit} {c.value} {'pass' if c.ok else 'FAIL'}", (row, c)
    for name in ("Ms of the schedule over the validation grid (891 points), max",
                 "Table 2 (exact sensors): ISE adaptive / oracle, max",
                 "X1 off by +-50 %: cost of the nominal gains over the plant's optimum, max"):
        assert any(line.startswith(name) for line in lines), name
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
    failed = [c.name for c in criteria(cfg, doc, schedule, points, None, None, mc, coupled=_coupled()) if not c.ok]
    if failed:
        assert "criteria FAIL:" in flat and "NOT RELEASABLE" in flat and "Signed:" not in flat
    else:  # all pass: the page says so and carries the signature line, and nothing says FAIL
        assert "criteria pass." in flat and "Signed:" in flat and "NOT RELEASABLE" not in flat and " FAIL" not in flat
    for name in failed:  # a failure is named in the verdict up top
        assert name in flat.split("criteria FAIL:")[1].split(" criterion limit")[0], name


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
