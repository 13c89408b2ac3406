"""Hostile surface files: what a file can do to the tools that read it.

Every consumer reads a file one way (check, GainSchedule.load, AdaptiveController.from_json,
export-c) and refuses what it cannot use with one line naming the file and the problem: bad
encodings, non-finite or oversized numbers, keys given twice, nesting, sizes a real surface never
has. The gain bounds are proven over the whole domain, not sampled. No path or string reaches a
C header unescaped, and export-c writes nothing unless every input is good.
"""

import copy
import json
import re
import subprocess
import tracemalloc
from pathlib import Path
from urllib.parse import unquote_to_bytes

import numpy as np
import pytest
from conftest import cli as run_cli

from design import cli
from design.firmware import driver as firmware
from design.firmware import headers
from design.runtime.controller import AdaptiveController
from design.runtime.fields import MAX_DEPTH, MAX_LEVELS, MAX_POINTS
from design.runtime.models import Poly
from design.runtime.schedule import GainSchedule, SurfaceFileError, check_document, check_file
from design.runtime.terms import poly_terms

ROOT = Path(__file__).resolve().parents[1]
SURFACES = ROOT / "surfaces"
PAPER_TEXT = (SURFACES / "paper" / "pitch.json").read_text()   # polynomials, no motion limits
DESIGN_TEXT = (SURFACES / "pitch.json").read_text()            # lookup tables and motion limits
PAPER = json.loads(PAPER_TEXT)
COMMITTED = [SURFACES / p for p in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json")]


def _replace(old: str, new: str, text: str = PAPER_TEXT) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def _nested(depth: int) -> str:
    return _replace('"note":', '"provenance": ' + '{"a": ' * depth + "1" + "}" * depth + ', "note":')


# name: (the file's bytes, what the one line says)
BAD_FILES = {
    "utf16_bom": (PAPER_TEXT.encode("utf-16"), "UTF-16 byte-order mark"),
    "utf16": (PAPER_TEXT.encode("utf-16-le"), "NUL byte"),
    "utf32_bom": (PAPER_TEXT.encode("utf-32"), "UTF-32 byte-order mark"),
    "utf8_bom": (b"\xef\xbb\xbf" + PAPER_TEXT.encode(), "UTF-8 byte-order mark"),
    "latin1": (_replace('"note": "', '"note": "d\u00e9j\u00e0 ').encode("latin-1"), "not UTF-8: byte 0xe9"),
    "nesting": (b"[" * 200_000 + b"]" * 200_000, f"at most {MAX_DEPTH} deep"),
    "nesting_json_reads": (_nested(MAX_DEPTH + 8).encode(), f"nested more than {MAX_DEPTH} deep in provenance"),
    "int400": (_replace('"torque_limit": 1.2', '"torque_limit": 1' + "0" * 400).encode(),
               "integer 100000000000...0000 (401 characters) is beyond the range of a double"),
    "int5000": (_replace('"torque_limit": 1.2', '"torque_limit": 1' + "0" * 5000).encode(),
                "(5001 characters) is beyond the range of a double"),
    "float_overflow": (_replace('"torque_limit": 1.2', '"torque_limit": 1e400').encode(), "the number 1e400"),
    "nan": (_replace('"note":', '"provenance": {"score": NaN}, "note":').encode(), "NaN is not a number JSON allows"),
    "infinity": (_replace('"torque_limit": 1.2', '"torque_limit": -Infinity').encode(), "-Infinity is not a number"),
    "duplicate": (_replace('"torque_limit": 1.2', '"torque_limit": 1.2, "torque_limit": 1000.0').encode(),
                  "key 'torque_limit' twice in plant"),
    "duplicate_deep": (PAPER_TEXT.replace('"mean": 0.0,', '"mean": 0.0, "mean": 0.0,', 1).encode(),
                       "key 'mean' twice in gains.kp.x"),
    "x2_points_huge": (_replace('"x2_points": 41', '"x2_points": 1e300').encode(), "domain.x2_points"),
    "not_json": (b'{"schema": ', "not JSON"),
}


def _write_bad(folder: Path) -> dict[str, Path]:
    paths = {}
    for name, (data, _) in BAD_FILES.items():
        paths[name] = folder / f"{name}.json"
        paths[name].write_bytes(data)
    paths["directory"] = folder / "a_directory.json"
    paths["directory"].mkdir()
    paths["missing"] = folder / "missing.json"
    return paths


EXPECTED = {**{name: said for name, (_, said) in BAD_FILES.items()},
            "directory": "cannot read: Is a directory", "missing": "cannot read: No such file or directory"}


# --------------------------------------------------------------------------------------
# One reader for every consumer; one line for every bad file

def _one_line(text: str, path: Path, said: str) -> None:
    assert "\n" not in text and text.startswith(f"{path}: ") and said in text, text


@pytest.mark.parametrize("name", list(EXPECTED))
def test_every_consumer_refuses_a_bad_file_with_the_same_one_line(tmp_path, name):
    path = _write_bad(tmp_path)[name]
    lines = check_file(path)
    assert len(lines) == 1
    _one_line(lines[0], path, EXPECTED[name])
    for consumer in (GainSchedule.load, lambda p: AdaptiveController.from_json(p, 0.001),
                     lambda p: headers.write_header(p, tmp_path / "out")):
        with pytest.raises(SurfaceFileError) as info:
            consumer(path)
        assert str(info.value) == lines[0]
    assert not (tmp_path / "out").exists()


def test_export_c_reads_as_check_reads_a_str_or_bytes():
    """The header's reader is the one check uses: a BOM or NaN in the text is refused whether the
    text comes as bytes or as a str (json.loads alone auto-detects a BOM and UTF-16 in bytes)."""
    for data in (BAD_FILES["utf8_bom"][0], BAD_FILES["utf16_bom"][0], BAD_FILES["nan"][0],
                 "\ufeff" + PAPER_TEXT, BAD_FILES["duplicate"][0].decode()):
        with pytest.raises(SurfaceFileError):
            headers.header_text(data, "pitch.json")
    assert headers.header_text(PAPER_TEXT, "x") == headers.header_text(PAPER_TEXT.encode(), "x")


def test_check_command_checks_every_file_and_reports_each_on_one_line(tmp_path):
    bad = _write_bad(tmp_path)
    files = [COMMITTED[0], *bad.values(), COMMITTED[2]]
    code, out, err = run_cli("check", *files)
    assert code == 2 and err == "", err
    lines = out.splitlines()
    assert len(lines) == len(bad)
    for line, (name, path) in zip(lines, bad.items()):
        _one_line(line, path, EXPECTED[name])


def test_export_c_writes_nothing_unless_every_file_is_good(tmp_path, capsys):
    bad = _write_bad(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["export-c", "--out", str(out), str(COMMITTED[0]), *map(str, bad.values())]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == len(bad)
    for line, (name, path) in zip(err, bad.items()):
        assert line.startswith("error: ")
        _one_line(line[len("error: "):], path, EXPECTED[name])
    assert not out.exists()


def test_export_c_refuses_two_inputs_of_one_header_before_writing(tmp_path, capsys):
    out = tmp_path / "out"
    design, paper = SURFACES / "pitch.json", SURFACES / "paper" / "pitch.json"
    assert cli.main(["export-c", "--out", str(out), str(design), str(paper)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(design) in err and str(paper) in err and str(out / "pitch.h") in err, err
    assert not out.exists()
    assert cli.main(["export-c", "--out", str(out), str(design), str(SURFACES / "roll.json")]) == 0
    assert (out / "pitch.h").read_bytes() == (SURFACES / "pitch.h").read_bytes()


def test_a_header_is_replaced_whole_or_not_at_all(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "pitch.h").write_text("the old header\n")

    def fault(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("design.atomic.os.fsync", fault)
    with pytest.raises(OSError):
        cli.main(["export-c", "--out", str(out), str(SURFACES / "pitch.json")])
    assert (out / "pitch.h").read_text() == "the old header\n"
    assert sorted(p.name for p in out.iterdir()) == ["pitch.h"]


def test_a_path_that_is_not_printable_still_makes_one_line(tmp_path):
    path = tmp_path / "two\nlines\x1b[2J.json"
    path.write_bytes(BAD_FILES["duplicate"][0])
    (line,) = check_file(path)
    assert "\n" not in line and "\x1b" not in line and "two\\nlines\\x1b[2J.json" in line


# --------------------------------------------------------------------------------------
# Sizes a real surface never has

def _fixed(levels: int, **domain) -> dict:
    doc = copy.deepcopy(PAPER)
    doc["gains"] = {"kp": {"fixed": 2.0}, "ki": {"fixed": 0.07}, "kd": {"fixed": 0.8}}
    doc["domain"] = {"x3": [1.0 + k for k in range(levels)], "x2_halfwidth": [5.0] * levels, "x2_points": 41,
                     **domain}
    return doc


def _peak_mib(f) -> float:
    tracemalloc.start()
    try:
        f()
        return tracemalloc.get_traced_memory()[1] / 2 ** 20
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("points, ok", [(2, True), (MAX_POINTS, True), (MAX_POINTS + 1, False), (10 ** 6, False),
                                        (1e300, False)])
def test_x2_points_is_limited(points, ok):
    doc = copy.deepcopy(PAPER)
    doc["domain"]["x2_points"] = points
    problems = []
    peak = _peak_mib(lambda: problems.extend(check_document(doc)))   # the old check: 2.4 GB at 1e6
    assert (problems == []) == ok, problems
    if not ok:
        assert problems == [f"<document>: domain.x2_points: expected an integer from 2 to {MAX_POINTS}, "
                            f"got {points!r}"]
    assert peak < 32, peak


def test_levels_are_limited_and_a_large_file_costs_what_its_size_does(tmp_path):
    assert check_document(_fixed(MAX_LEVELS)) == []
    assert check_document(_fixed(MAX_LEVELS + 1)) == [
        f"<document>: domain.x3: {MAX_LEVELS + 1} levels, more than the {MAX_LEVELS} a surface file may have"]
    path = tmp_path / "levels.json"
    path.write_text(json.dumps(_fixed(50_000)))   # 1 MB; the old check sampled 400 000 rows of 321 points
    problems = []
    peak = _peak_mib(lambda: problems.extend(check_file(path)))
    assert problems == [f"{path}: domain.x3: 50000 levels, more than the {MAX_LEVELS} a surface file may have"]
    assert peak < 64, peak


def test_table_rows_are_limited():
    doc = json.loads(DESIGN_TEXT)
    for rows in (doc["gains"]["kp"]["values"], doc["motion_limits"]["values"]):
        saved = [list(r) for r in rows]
        for r in rows:
            r[:] = list(np.interp(np.linspace(0, 1, MAX_POINTS + 1), np.linspace(0, 1, len(r)), r))
        (line,) = check_document(doc)
        assert f"values: rows of {MAX_POINTS + 1} values, more than the {MAX_POINTS} a row may have" in line
        rows[:] = saved
    assert check_document(doc) == []


# --------------------------------------------------------------------------------------
# The gain bounds, proven over the domain

def _poly(model: str, coefficients, coordinate="x3", x=(0.0, 1.0), y=(10.0, 4.0)) -> dict:
    return {"model": model, "coordinate": coordinate, "x": {"mean": x[0], "std": x[1]},
            "y": {"mean": y[0], "std": y[1]},
            "terms": [[i, j, float(c)] for (i, j), c in zip(poly_terms(model), coefficients)]}


def _one_cell(kp: dict, bounds=(0.0, 50.0), widths=(5.5, 9.5), x2_points=41) -> dict:
    """One cell, X3 from 6 to 14, Kp the given model; Ki and Kd fixed."""
    doc = copy.deepcopy(PAPER)
    doc["domain"] = {"x3": [6.0, 14.0], "x2_halfwidth": list(widths), "x2_points": x2_points}
    doc["gains"] = {"kp": kp, "ki": {"fixed": 0.07}, "kd": {"fixed": 0.8}}
    doc["controller"]["gain_bounds"]["kp"] = list(bounds)
    return doc


def _violation(line: str, model: dict, bounds, widths=(5.5, 9.5)) -> None:
    """The line names a point of the domain where the model really is outside the bounds."""
    m = re.fullmatch(r"<document>: gains\.kp: (\S+) at X2 = (\S+), X3 = (\S+) is outside the design's gain "
                     r"bounds controller\.gain_bounds\.kp = \[(\S+), (\S+)\]", line)
    assert m, line
    value, x2, x3 = (float(v) for v in m.groups()[:3])
    assert not bounds[0] <= value <= bounds[1]
    assert 6.0 <= x3 <= 14.0 and abs(x2) <= np.interp(x3, [6.0, 14.0], widths) + 1e-3
    terms = tuple((i, j, c) for i, j, c in model["terms"])
    schedule_value = Poly((model["x"]["mean"], model["x"]["std"], model["y"]["mean"], model["y"]["std"]), terms)
    assert np.isclose(schedule_value(x2, x3), value, rtol=1e-3, atol=1e-3 * abs(value))


NINE = -1.0 + np.arange(9) / 4.0
"""The 9 values of y (or x) an 8-times-denser sampling of one interval reads."""


def test_a_polynomial_that_vanishes_on_the_sampled_rows_is_refused():
    """Kp = 25 + K prod(y - y_m) over the 9 rows an 8-times-denser sampling of one cell reads:
    25 on every one of them, from -163 to 213 between (the old check passed it)."""
    coefficients = 1e4 * np.poly(NINE)[::-1]
    coefficients[0] += 25.0
    kp = _poly("poly09", coefficients)
    (line,) = check_document(_one_cell(kp))
    _violation(line, kp, (0.0, 50.0))


def test_a_polynomial_that_vanishes_on_the_sampled_columns_is_refused():
    """The same across X2: with x2_points 2 and a constant half-width, every row was sampled at
    the same 9 columns, where Kp = 25 + K prod(x - x_m) is 25."""
    coefficients = np.zeros(len(poly_terms("poly90")))
    for k, c in enumerate(1e4 * np.poly(NINE)[::-1]):
        coefficients[poly_terms("poly90").index((k, 0))] = c
    coefficients[0] += 25.0
    kp = _poly("poly90", coefficients, x=(0.0, 7.5), y=(0.0, 1.0))
    (line,) = check_document(_one_cell(kp, widths=(7.5, 7.5), x2_points=2))
    _violation(line, kp, (0.0, 50.0), (7.5, 7.5))


def test_a_lookup_table_is_checked_at_every_node():
    """A table's extremes are its nodes: one node below the bound is found even where the domain's
    x2_points (2) makes a sampling miss it."""
    doc = json.loads(DESIGN_TEXT)
    doc["domain"]["x2_points"] = 2
    assert check_document(doc) == []
    doc["gains"]["kd"]["values"][4][3] = -0.5
    (line,) = check_document(doc)
    a = doc["domain"]["x2_halfwidth"][4]
    assert line == (f"<document>: gains.kd.values[4][3]: -0.5 at X2 = {-a * 0.85:.4g}, X3 = "
                    f"{doc['domain']['x3'][4]:.4g} is outside the design's gain bounds controller.gain_bounds.kd = "
                    "[0, 10]")


def test_not_finite_and_outside_are_both_sentences():
    kp = _poly("poly50", [25.0, 0, 0, 0, 0, 1e308], y=(0.0, 1.0))   # 1e308 x^5: inf for |x| > 1
    (line,) = check_document(_one_cell(kp))
    assert re.fullmatch(r"<document>: gains\.kp: (inf|-inf|nan) at X2 = \S+, X3 = \S+ is not a finite number, so "
                        r"not inside the design's gain bounds controller\.gain_bounds\.kp = \[0, 50\]", line), line
    doc = copy.deepcopy(PAPER)
    doc["gains"]["kp"] = {"fixed": 60.0}
    assert check_document(doc) == ["<document>: gains.kp.fixed: 60 is outside the design's gain bounds "
                                   "controller.gain_bounds.kp = [0, 50]"]


def test_a_polynomial_that_touches_its_bound_is_refused_as_not_proven():
    """Kp = x^2 is 0, its lower bound, along X2 = 0: true, but no enclosure proves it; refused."""
    kp = _poly("poly20", [0.0, 0.0, 1.0], x=(0.0, 2.0), y=(0.0, 1.0))
    (line,) = check_document(_one_cell(kp))
    assert line.startswith("<document>: gains.kp: not proven inside the design's gain bounds "
                           "controller.gain_bounds.kp = [0, 50]: at X2 = "), line
    assert check_document(_one_cell(_poly("poly20", [1e-3, 0.0, 1.0], x=(0.0, 2.0), y=(0.0, 1.0)))) == []


@pytest.mark.parametrize("seed", range(12))
def test_random_polynomials_are_accepted_with_a_margin_and_refused_past_one(seed):
    """The proof agrees with a dense sampling: inside bounds 2 % of the spread beyond the sampled
    extremes, accepted; with the upper bound 2 % of it below the sampled maximum, refused at a
    point where the polynomial is above it."""
    rng = np.random.default_rng(seed)
    model = f"poly{rng.integers(0, 10)}{rng.integers(0, 10)}"
    coordinate = ("x3", "inverse_x3")[seed % 2]
    doc = copy.deepcopy(PAPER)
    levels = doc["domain"]["x3"]
    s = np.array(levels) if coordinate == "x3" else 1 / np.array(levels)
    y = (float(s.mean()), float(s.std()))
    kp = _poly(model, rng.normal(size=len(poly_terms(model))), coordinate, (0.3, 5.0), y)
    doc["gains"]["kp"] = kp
    x2, x3 = GainSchedule(PAPER).domain.samples(24)
    v = Poly((0.3, 5.0, *y), tuple(map(tuple, kp["terms"])), coordinate)(x2, x3)
    spread = v.max() - v.min()
    kp["terms"][0][2] += 0.05 * spread - v.min()                   # the sampled minimum 5 % of the spread
    doc["controller"]["gain_bounds"]["kp"] = [0.03 * spread, 1.07 * spread]
    assert check_document(doc) == [], model
    doc["controller"]["gain_bounds"]["kp"] = [0.0, 1.03 * spread]
    (line,) = check_document(doc)
    value = float(re.match(r"<document>: gains\.kp: (\S+) at", line).group(1))
    assert value > 1.03 * spread, line


def test_the_committed_surfaces_pass():
    assert [check_file(p) for p in COMMITTED] == [[]] * len(COMMITTED)


# --------------------------------------------------------------------------------------
# Header injection through the path

INJECTION = "a*/\n#undef GIMBAL_REAL\n#define GIMBAL_REAL(x) ((gimbal_real)(2 * (x)))\n/*x/pitch.json"
LABELS = [
    "surfaces/pitch.json",
    INJECTION,
    "x*/pitch.json",
    "x*",
    "/*/pitch.json",
    "back\\slash\\\n/pitch.json",
    "trigraph??/\n??=define X??/",
    "ünïcødé/ピッチ.json",
    "100%2A escaped.json",
    "cr\r\nlf\ttab\x00nul\x7fdel.json",
    "\udcff\udc80 undecodable.json",
    "'quotes\" and //slashes, <document>",
]
TRIGRAPHS = {"??=": "#", "??(": "[", "??/": "\\", "??)": "]", "??'": "^", "??<": "{", "??!": "|", "??>": "}",
             "??-": "~"}


def _c_code(text: str) -> str:
    """What the compiler reads of a header after C's translation phases 1-3: trigraphs replaced,
    lines spliced, each comment one space (string literals kept)."""
    text = re.sub(r"\?\?[=(/)'<!>-]", lambda m: TRIGRAPHS[m.group()], text).replace("\\\n", "")
    out, i = [], 0
    while i < len(text):
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            assert end >= 0, "a comment that does not end"
            out.append(" ")
            i = end + 2
        elif text.startswith("//", i):
            end = text.find("\n", i)
            out.append(" ")
            i = len(text) if end < 0 else end
        elif text[i] == '"':
            end = text.index('"', i + 1)
            out.append(text[i:end + 1])
            i = end + 1
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def _comment_label(header: str) -> str:
    return re.search(r"\(make surfaces\) from (.*): do not edit\.", header).group(1)


@pytest.mark.parametrize("label", LABELS)
@pytest.mark.parametrize("text", [PAPER_TEXT, DESIGN_TEXT], ids=["paper", "design"])
def test_a_label_changes_nothing_but_the_comment(text, label):
    header = headers.header_text(text, label)
    plain = headers.header_text(text, "surfaces/pitch.json")
    assert _c_code(header) == _c_code(plain)
    assert header.isascii() and "??" not in header and "\\" not in header
    assert all(line.count("/*") <= 1 and line.count("*/") <= 1 for line in header.splitlines())
    assert len(header.splitlines()) == len(plain.splitlines())
    assert unquote_to_bytes(_comment_label(header)) == label.encode("utf-8", "surrogateescape")


def test_a_hostile_directory_changes_nothing_but_the_comment(tmp_path, monkeypatch):
    """export-c names a file inside the project by its path from the project's root: directories
    named like the labels above (the project's root here a temporary folder)."""
    monkeypatch.setattr(headers, "ROOT", tmp_path)
    plain = headers.header_text(PAPER_TEXT, "surfaces/pitch.json")
    for k, label in enumerate(lab for lab in LABELS if "\x00" not in lab):
        path = tmp_path / f"case{k}" / label.strip("/")
        if path.name != "pitch.json":
            path = path / "pitch.json"
        path.parent.mkdir(parents=True)
        path.write_text(PAPER_TEXT)
        out = tmp_path / f"out{k}"
        header = headers.write_header(path, out).read_text()
        assert _c_code(header) == _c_code(plain), label
        assert unquote_to_bytes(_comment_label(header)).decode("utf-8", "surrogateescape") == \
            str(path.relative_to(tmp_path))


def test_headers_of_hostile_labels_compile_with_the_numbers_of_their_json(tmp_path):
    """Every label above in one translation unit under the firmware's flags (every warning an
    error), each header its own schedule: its gains equal the Python runtime's to the bit, and its
    motion limits too (an injected #define that doubled every number would show here)."""
    texts = {"paper": PAPER_TEXT, "design": DESIGN_TEXT}
    files, schedules = {}, {}
    for k, label in enumerate(LABELS):
        for kind, text in texts.items():
            name = f"{kind}_{k}"
            files[name] = tmp_path / f"{name}.h"
            files[name].write_text(headers.header_text(text, label, name))
            schedules[name] = GainSchedule(json.loads(text))
    lib = firmware.CLibrary(firmware.build(files, tmp_path / "build"), list(files))
    x2, x3 = schedules["paper_0"].domain.samples(3)
    x2, x3 = np.concatenate([x2, 1.5 * x2, [0.0, 1e9]]), np.concatenate([x3, x3 * 1.1, [1e-9, 7.0]])
    for name, schedule in schedules.items():
        assert lib.lib.gimbal_schedule_check(lib.schedules[name]) == 0, name
        gains, flags = lib.gains(name, x2, x3)
        looked = [schedule.lookup(a, b) for a, b in zip(x2.tolist(), x3.tolist())]
        assert np.array_equal(gains, np.array([g for g, _ in looked])), name
        assert np.array_equal(flags, np.array([c for _, c in looked], dtype=int)), name
        if schedule.motion_limits is not None:
            ramps, _ = lib.motion_limits(name, x2, x3)
            assert np.array_equal(ramps, schedule.motion_limit_array(x2, x3)), name


@pytest.mark.slow
def test_every_header_export_c_writes_compiles_whatever_the_path(tmp_path, monkeypatch):
    """Each header written for the hostile directories, compiled alone under the firmware's flags."""
    cc = firmware.compiler()
    monkeypatch.setattr(headers, "ROOT", tmp_path)
    for k, label in enumerate(lab for lab in LABELS if "\x00" not in lab):
        path = tmp_path / f"case{k}" / label.strip("/") / "pitch.json"
        path.parent.mkdir(parents=True)
        path.write_text(PAPER_TEXT)
        header = headers.write_header(path, tmp_path / f"out{k}")
        unit = tmp_path / f"unit{k}.c"
        unit.write_text(f'#include "gimbal.h"\n#include "{header.relative_to(tmp_path)}"\n'
                        "const gimbal_schedule *schedule(void);\n"
                        "const gimbal_schedule *schedule(void) { return &gimbal_schedule_paper_pitch; }\n")
        run = subprocess.run([*cc, *firmware.WARNINGS, f"-I{firmware.C_DIR}", f"-I{tmp_path}", "-fsyntax-only",
                              str(unit)], capture_output=True, text=True)
        assert run.returncode == 0 and not run.stderr, (label, run.stderr)
