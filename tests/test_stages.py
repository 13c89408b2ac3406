"""The stage map (design/stages.py) serves Make and the point cache: it must list every module
a stage runs, and Make must follow it."""

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from design import stages

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not

ENTRIES = {"points": "design.tuning.sweep", "surfaces": "design.fit.pipeline", "paper": "design.fit.paper",
           "reports": "design.pages.review"}


@pytest.fixture(scope="module")
def loaded():
    """The design modules that importing each stage's entry loads (one fresh interpreter each,
    run side by side)."""
    code = "import sys, {}; print(' '.join(sorted(m for m in sys.modules if m.startswith('design'))))"
    procs = {stage: subprocess.Popen([sys.executable, "-c", code.format(m)], stdout=subprocess.PIPE, text=True,
                                     cwd=ROOT)
             for stage, m in ENTRIES.items()}
    return {stage: p.communicate(timeout=120)[0].split() for stage, p in procs.items()}


@pytest.mark.parametrize("stage", sorted(ENTRIES))
def test_a_stage_lists_every_module_it_runs(stage, loaded):
    """Importing the stage's entry loads only modules whose files the stage lists."""
    files = set(stages.files(stage))
    assert loaded[stage]
    for name in loaded[stage]:
        path = name.replace(".", "/") + ".py"
        path = path if (ROOT / path).exists() else name.replace(".", "/") + "/__init__.py"
        assert path in files, (stage, path)


def test_stages_keep_apart_what_does_not_shape_them():
    assert "design/bench.py" not in stages.files("reports") + stages.files("surfaces")
    assert "design/pages/axis.py" not in stages.files("surfaces")
    assert "design/tuning/sweep.py" not in stages.files("paper")
    points = stages.files("points")
    assert "design/runtime/controller.py" not in points and "design/fit/pipeline.py" not in points


def _tree_with_outputs_up_to_date(tmp_path):
    """A copy of the project's sources with every output (empty here) newer than every input."""
    import os
    import shutil

    shutil.copytree(ROOT / "design", tmp_path / "design", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    outputs = [p.relative_to(ROOT) for p in (ROOT / "surfaces").rglob("*.*")] + \
        [Path("reports/montecarlo.json"), Path("reports/coupled.json")] + \
        [p.relative_to(ROOT) for p in (ROOT / "reports").glob("*.pdf")] + [Path("reports/overview.png")] + \
        [Path(".venv/.installed-stamp")]
    for path in tmp_path.rglob("*"):
        os.utime(path, (1_000_000_000, 1_000_000_000))
    order = {".venv": 0, "surfaces": 1, "montecarlo.json": 2, "coupled.json": 2}  # environment, surfaces, studies, PDFs
    for k, rel in enumerate(sorted(outputs, key=lambda p: order.get(p.parts[0], order.get(p.name, 3)))):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
        os.utime(tmp_path / rel, (2_000_000_000 + k, 2_000_000_000 + k))
    return tmp_path


def _make_wants(tree, target) -> bool:
    run = subprocess.run(["make", "-q", *target.split()], cwd=tree, capture_output=True, text=True)
    assert run.returncode in (0, 1), run.stderr
    return run.returncode == 1


def test_make_rebuilds_only_what_a_change_shapes(tmp_path):
    import os

    tree = _tree_with_outputs_up_to_date(tmp_path)
    assert not _make_wants(tree, "surfaces reports")
    later = (3_000_000_000, 3_000_000_000)
    os.utime(tree / "design" / "bench.py", later)           # the benchmarks shape no output
    assert not _make_wants(tree, "surfaces reports")
    os.utime(tree / "design" / "pages" / "axis.py", later)          # the report pages shape the reports only
    assert _make_wants(tree, "reports/pitch.pdf") and not _make_wants(tree, "surfaces")
    os.utime(tree / "design" / "model" / "closedloop.py", later)      # the NLP shapes the surfaces
    assert _make_wants(tree, "surfaces/pitch.json") and not _make_wants(tree, "surfaces/paper/pitch.json")


def test_stage_command_prints_the_map():
    out = subprocess.run([sys.executable, str(ROOT / "design" / "stages.py"), "surfaces"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.split() == stages.files("surfaces")


def test_design_imports_runtime_modules_by_name():
    """The runtime package resolves its names lazily (importlib), which the stage map cannot
    follow: the rest of design names the runtime module it uses, never the package."""
    import ast

    for path in (ROOT / "design").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module == "runtime":
                pytest.fail(f"{path.name}: 'from .runtime import ...'; import from design.runtime.<module>")
