"""Review reports built from small fixtures: page counts, numbers in the PDF text, determinism."""

import hashlib
import json
import shutil

import numpy as np
import pandas as pd
import pytest
from pypdf import PdfReader

from design.config import CONFIG_DIR
from design.fit.paper import TABLE2_ENVELOPE
from design.pages.axis import axis_report
from design.pages.reproduction import reproduction_report
from design.runtime import GainSchedule
from design.studies.table2 import Table2Result
from design.studies.validation import ValidationResult

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


def _text(path) -> str:
    return "\n".join(page.extract_text() for page in PdfReader(str(path)).pages)


@pytest.fixture(scope="module")
def small(reduced_run, reduced_configs, tmp_path_factory):
    """The session's reduced pitch surfaces with one failed point listed (as --allow-failures
    writes it), and the axis report built from them: (cfg, surfaces folder, pdf path, pages)."""
    cfg, surfaces = reduced_configs[0], tmp_path_factory.mktemp("report-surfaces")
    shutil.copytree(reduced_run[0], surfaces, dirs_exist_ok=True)
    doc = json.loads((surfaces / "pitch.json").read_text())
    doc["failed_points"] = [[1, 3.6, 8.19]]
    (surfaces / "pitch.json").write_text(json.dumps(doc))
    path = tmp_path_factory.mktemp("report") / "pitch.pdf"
    pages = axis_report(cfg, path, surfaces, _validation(cfg, surfaces), _sensitivity())
    return cfg, surfaces, path, pages


def _validation(cfg, out):
    """A small stand-in validation table (the real one solves a dense grid)."""
    sched = GainSchedule.load(out / "pitch.json")
    x2 = np.array([0.0, 1.0, -2.0])
    x3 = np.array([10.0, 8.0, 7.0])
    g = sched.gains_array(x2, x3)
    v = pd.DataFrame({"x1": -10.0, "x2": x2, "x3": x3, "kp": g[0], "ki": g[1], "kd": g[2], "kp_opt": g[0] * 1.01,
                      "ki_opt": g[1], "kd_opt": g[2], "objective_opt": 1.0, "objective": [1.0123, 1.0456, 1.0789],
                      "cost_increase_pct": [1.23, 4.56, 7.89], "ms": [1.2, 1.3, 2.05],
                      "phase_margin_deg": [50.0, 45.0, 40.0], "resolved": [False, True, False],
                      "meets_ms": [True, True, False]})
    return ValidationResult(v, density=2, resolved=1)


def _sensitivity():
    return pd.DataFrame({"level": [0, 0], "x1": [-5.0, -15.0], "x2": [0.0, 0.0], "x3": [10.32, 10.32],
                         "x1_factor": [0.5, 1.5], "kp": [3.9, 3.8], "ki": [5.3, 4.8], "kd": [1.24, 1.25],
                         "dkp_pct": [2.627, -2.016], "dki_pct": [5.358, -4.871], "dkd_pct": [-0.257, 0.314],
                         "cost_increase_pct": [0.032, 0.022]})


def test_axis_report_pages_and_numbers(small):
    cfg, out, path, pages = small
    # sign-off, cover, configuration (2 pages), 3 surfaces, slices, fit, model selection, validation map +
    # table, margins, paper comparison, X1, the coefficients of the 3 gains
    reader = PdfReader(str(path))
    assert pages == len(reader.pages)
    texts = [page.extract_text() for page in reader.pages]
    # every page the review needs, in review order (a page may run over, so its count is not fixed)
    expected = ["Sign-off: pitch axis gains", "Gain-surface design review: pitch axis",
                "Glossary: the terms of the pitch report", "Configuration design/axes/pitch.toml",
                "pitch: kp surface", "pitch: ki surface", "pitch: kd surface", "Kp (N m/rad) along X3",
                "surface check at and between the grid points", "Model selection",
                "cost increase against the point optimum", "Worst points of the validation grid",
                "margins of the scheduled gains over the domain",
                "Margins at each luggage level", "gains along X2 for each luggage level",
                "Sensitivity of the optimised gains to X1", "Coefficients firmware gets: pitch Kp",
                "Coefficients firmware gets: pitch Ki", "Coefficients firmware gets: pitch Kd"]
    page = 0
    for title in expected:  # each on its page or a later one
        page = next((k for k in range(page, len(texts)) if title in texts[k]), None)
        assert page is not None, f"{title!r} is on no page after the one before it"
    text = _text(path)
    doc = json.loads((out / "pitch.json").read_text())
    for g in ("kp", "ki", "kd"):
        assert f"{doc['fit'][g]['r2']:.4g}" in text
    assert "7.89" in text and "5.358" in text  # worst validation point, X1 sensitivity table
    # the cover's validation summary: statistics over every point (max 7.89, the point past the
    # design's Ms counted too, and its Ms 2.05 against the service bound 2: one violation)
    cover = PdfReader(str(path)).pages[1].extract_text()
    assert "7.89" in cover and "past design Ms" in cover and "Ms > 2" in cover
    assert "FAILED POINTS" in cover and "X2 = 3.6 X3 = 8.19" in cover
    assert doc["provenance"]["config_sha256"] in text
    assert "assumption" in text  # the configuration's stated assumptions are printed
    # the configuration file's own digest (sha256sum's), beside the parsed configuration's
    assert hashlib.sha256((CONFIG_DIR / "pitch.toml").read_bytes()).hexdigest() in " ".join(text.split())
    signoff = " ".join(texts[0].split())
    assert signoff.split(" criterion limit")[0].count("RELEASABLE") >= 1  # the verdict box above the table
    # the glossary: X with meaning and unit, and every abbreviation the pages use
    glossary = " ".join(next(t for t in texts if "Glossary: the terms" in t).split())
    for term in ("X1 (1/s^2)", "-M g CP / J", "X2 (1/s^2)", "-M g CH / J", "X3 (1/(kg m^2))", "= 1 / J", "Ms",
                 "ISE (rad^2 s)", "P95", "past design Ms", "|cost| betw. %", "no rigid parcel", "NSS", "LUT",
                 "polyIJ", "oracle", "LOLO", "true X", "envelope", "saturation", "disk margin"):
        assert term in glossary, term
    selection = next(p.extract_text() for p in reader.pages if "Model selection" in p.extract_text())
    for gain, entry in doc["provenance"]["selection"].items():
        assert f"chosen {entry['model']} in {entry['coordinate']}" in selection


def test_axis_report_is_byte_identical_when_rebuilt(small, tmp_path):
    cfg, out, path, _ = small
    again = tmp_path / "again.pdf"
    axis_report(cfg, again, out, _validation(cfg, out), _sensitivity())
    assert again.read_bytes() == path.read_bytes()
    assert b"CreationDate" not in again.read_bytes()


def _reproduction_inputs(adaptive_deg: float = 1.893, nss_x3: float = 17.164):
    """Table 1 with its series, a one-case Table 2 and the case's log: small stand-ins for the studies."""
    t = np.linspace(0, 10, 50)
    series = pd.DataFrame({"time": t, "theta": 0.01 * np.sin(t), "platform": 0.2 + 0 * t, "torque": 0.39 + 0 * t,
                           **{f"{f}_x{k}": t * 0 + k for f in ("plain", "nss") for k in (1, 2, 3)}})
    t1 = {"time_s": 220.0, "x_empty": [-44.333, 0.0, 98.039], "x_loaded": [-65.156, -6.678, 17.007],
          "plain": {"x": [-44.333, -33.351, 84.945], "error_pct": [31.959, 399.428, 399.479], "rmse": 6e-15},
          "nss": {"x": [-64.552, -6.74, nss_x3], "error_pct": [0.928, 0.925, 0.925], "rmse": 9e-14}}
    log = pd.DataFrame({"time": t, "theta": 0.01 * np.sin(t), "theta_dot": 0.01 * np.cos(t), "platform": 0.3 + 0 * t,
                        "theta_ddot": np.cos(t), "theta_ddot_model": np.cos(t), "kp": 4 + 0 * t, "ki": 5 + 0 * t,
                        "kd": 1 + 0 * t, "torque": 0.1 + 0 * t, "x1_est": -20 + 0 * t, "x2_est": 0 * t,
                            "x3_est": 7 + 0 * t})
    rows = [{"axis": "pitch", "case": "5kg", "controller": c, "overshoot_deg": v, "settling_s": s, "ise": 8.7e-4,
             "left_band": True, "settled": ok, "x3_error_end_of_loading": 0.034, "x3_error_end": 0.002}
            for c, v, s, ok in (("adaptive", adaptive_deg, 1.14, True), ("fixed", 4.671, 4.999, False))]
    t2 = Table2Result(rows, [{"axis": "pitch", "case": "5kg", "ise_adaptive_over_oracle": 1.04}],
                      {"pitch": {"ramp_s": 1.0, "hold_s": 1.0, "settle_before_s": 5.0, "band": "5 % of the tilt",
                                 "settling": "from the start of each motion"}}, dict(TABLE2_ENVELOPE),
                      {"pitch": {"5kg": {"overshoot_deg": 1.77, "settling_s": 2.19}}})
    return t1, series, t2, log


def test_reproduction_report(tmp_path):
    t1, series, t2, log = _reproduction_inputs()
    path = tmp_path / "reproduction.pdf"
    pages = reproduction_report(path, t1, series, t2, {"pitch": {"5kg": log}})
    assert pages == len(PdfReader(str(path)).pages) == 5  # summary, Figure 3, Table 1, one case, Table 2
    text = _text(path)
    for number in ("-33.351", "399.427", "31.959", "-6.740", "0.928", "1.89", "4.67", "1.14"):
        assert number in text, number
    assert "not settled" in text and "4.999" not in text  # the end of the window is no measurement
    flat = " ".join(text.split())  # the case page's caption: its Table 2 row and the models' fit, stated
    assert "Table 2: overshoot 1.89 deg, settling 1.14 s" in flat and "off by 3.4 % at the end of the loading" in flat
    assert "rad/s^2 RMS" in flat


def test_reproduction_summary_page(tmp_path):
    """Page 1: the title, every reproduced figure beside the paper's with its verdict, the plant's
    anchoring stated with the measured figures and Table 1's box against the roll grid."""
    from design.config import load_axis

    t1, series, t2, log = _reproduction_inputs()
    path = tmp_path / "reproduction.pdf"
    reproduction_report(path, t1, series, t2, {"pitch": {"5kg": log}})
    first = " ".join(PdfReader(str(path)).pages[0].extract_text().split())
    assert "Reproduction of Sim & Jin (2022)" in first and "Summary: reproduced against the paper's figures" in first
    assert "-64.552 / -6.740 / 17.164" in first  # ours and the paper's NSS estimate, reproduced
    assert "1.89 / 1.14" in first and "1.77 / 2.19" in first  # pitch 5kg: ours beside the paper's measurement
    assert "inside the envelope, as the paper's" in first
    assert "4.67 deg (5kg)" in first and "OUTSIDE in 1 of 1 cases" in first  # the fixed PID on this plant
    assert "Not anchored to hardware" in first
    low = min(load_axis("roll").grid.x3)
    assert f"X3 = 17.0 1/(kg m^2): OUTSIDE roll's design grid (X3 {low:.2f}" in first
    assert "NOT reproduced" not in first


def test_reproduction_summary_verdicts_follow_the_data():
    """The verdicts are computed: an estimate 1 % off the paper's is not reproduced, an overshoot past the
    envelope is outside it."""
    from design.pages.reproduction import anchoring, summary_rows

    t1, _, t2, _ = _reproduction_inputs()
    verdicts = {r[0]: r[3] for r in summary_rows(t1, t2, anchoring(t1, t2))}
    assert verdicts["Table 1: X_est NSS, X1 / X2 / X3"] == "reproduced"
    assert verdicts["Table 2 pitch 5kg (deg / s)"] == "inside the envelope, as the paper's"
    t1, _, t2, _ = _reproduction_inputs(adaptive_deg=2.5, nss_x3=17.164 * 1.01)
    verdicts = {r[0]: r[3] for r in summary_rows(t1, t2, anchoring(t1, t2))}
    assert verdicts["Table 1: X_est NSS, X1 / X2 / X3"].startswith("NOT reproduced (1 % off")
    assert verdicts["Table 2 pitch 5kg (deg / s)"] == "OUTSIDE the envelope"


def test_configuration_pages_keep_a_key_with_its_comment_block():
    """Every line on exactly one page, in order, no page over its length, and a page break never
    between a key and the indented comment lines under it (unless the block is over half a page)."""
    from design.pages.pdf import _paginate

    lines = [("    # more" if k % 7 else "key = 1  # why") for k in range(200)]
    for per_page in (20, 33, 87):
        pages = _paginate(lines, per_page)
        assert [i for s, e in pages for i in range(s, e)] == list(range(len(lines)))
        assert all(0 < e - s <= per_page for s, e in pages)
        assert all(not lines[s].startswith(" ") for s, _ in pages[1:])  # each page starts at a key
    assert _paginate([], 10) == [(0, 0)]
    long_block = ["key = 1"] + ["    # more"] * 50
    assert _paginate(long_block, 20)[0] == (0, 20)  # a block longer than half a page is split
