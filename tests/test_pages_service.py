"""The service pages of the axis reports: the stairs and luggage-change page prints the Monte Carlo's
figures as the sign-off scores them, and the motion-limit map's colour bands span the limits."""

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from pypdf import PdfReader

from design.artefacts import SURFACES
from design.config import load_axis
from design.pages.envelope import MAX_BANDS, limit_bands
from design.pages.inputs import AxisInputs
from design.pages.pdf import RC, Pdf
from design.pages.stairs import result, service_figures, stairs_page
from design.studies.montecarlo import MonteCarloResult
from design.studies.signoff import criteria

ROOT = Path(__file__).resolve().parents[1]
MONTECARLO = ROOT / "reports" / "montecarlo.json"

needs_study = pytest.mark.skipif(not MONTECARLO.exists(), reason="no reports/montecarlo.json")


@pytest.fixture(scope="module")
def montecarlo():
    return MonteCarloResult.from_dict(json.loads(MONTECARLO.read_text()))


@needs_study
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_service_figures_are_the_summarys(montecarlo, axis):
    """What the page plots and states is what the study's summary (the sign-off's source) holds (the JSON
    keeps 9 significant digits)."""
    mc = montecarlo.axes[axis]
    figs = service_figures(mc)
    for sensors in ("exact", "noisy"):
        st, lc = mc.summary[f"stairs/{sensors}"], mc.summary[f"load-change/{sensors}"]
        f, g = figs["stairs", sensors], figs["load-change", sensors]
        assert f["peak_max_deg"] == pytest.approx(st["overshoot_max_deg"], rel=1e-8)
        assert f["x3_motion_p95_pct"] == pytest.approx(100 * st["x3_error_end_of_motion_p95"], rel=1e-8)
        assert f["at_limit_max_pct"] == pytest.approx(100 * st["torque_limit_share_max"], rel=1e-8)
        assert f["boxes_at_limit_pct"] == pytest.approx(100 * st["boxes_at_torque_limit"], rel=1e-8)
        assert g["peak_max_deg"] == pytest.approx(lc["overshoot_max_deg"], rel=1e-8)
        assert g["settle_p95_s"] == pytest.approx(lc["x3_settle_p95_s"], rel=1e-8)
        assert g["settle_max_s"] == pytest.approx(lc["x3_settle_max_s"], rel=1e-8)
        assert g["at_limit_max_pct"] == pytest.approx(100 * lc["torque_limit_share_max"], rel=1e-8)
        assert len(f["peak_deg"]) == len(g["settle_s"]) == mc.runs


@needs_study
@pytest.mark.slow
def test_the_stairs_page_prints_the_sign_offs_rows_and_the_studys_figures(montecarlo, tmp_path):
    cfg = load_axis("roll")
    r = AxisInputs.load(cfg, SURFACES, montecarlo=montecarlo.axes["roll"])
    path = tmp_path / "stairs.pdf"
    with plt.rc_context(RC):
        out = Pdf(path, "stairs")
        stairs_page(out, r)
        out.close()
    text = " ".join(PdfReader(str(path)).pages[0].extract_text().split())
    rows = [c for c in criteria(cfg, r.doc, r.schedule, r.points, None, None, r.montecarlo)
            if c.name.startswith(("stairs", "luggage change", "load-change"))]
    assert len(rows) >= 10
    for c in rows:  # each of the sign-off's rows of these runs, with its limit, value and verdict
        assert f"{c.name} {c.limit} {c.value} {result(c)}" in text, c.name
    figs = service_figures(r.montecarlo)
    for sensors in ("exact", "noisy"):
        assert f"{sensors}: max {figs['stairs', sensors]['peak_max_deg']:.2f} deg" in text
        assert f"{sensors}: P95 {figs['stairs', sensors]['x3_motion_p95_pct']:.1f} %" in text
        g = figs["load-change", sensors]
        assert f"{sensors}: P95 {g['settle_p95_s']:.2f} s, max {g['settle_max_s']:.2f} s" in text
    st = r.montecarlo.stairs
    assert f"+-{st['amplitude_deg']:g} deg at {st['frequency']:g} Hz for {st['climb']:g} s" in text


def test_the_motion_limit_bands_span_the_safe_limits_in_round_steps():
    table = [[3.0, 1.53, 1.41, 1.53, 3.0], [1.48, 1.43, 1.39, 1.43, 1.48], [1.11, 1.22, 1.03, 1.22, 1.11]]
    edges = limit_bands(table, ((0, 0), (0, 4)))
    assert edges[0] == pytest.approx(1.0) and edges[-1] == pytest.approx(1.6)  # the refused 3 s left out
    steps = np.diff(edges)
    assert np.allclose(steps, steps[0]) and steps[0] == pytest.approx(0.1)
    assert len(edges) - 1 <= MAX_BANDS
    wide = limit_bands([[0.6, 1.0, 2.9], [0.7, 1.5, 2.0]])  # no refused point: all of them, coarser steps
    assert wide[0] <= 0.6 and wide[-1] >= 2.9 and len(wide) - 1 <= MAX_BANDS
