"""The stage map (design/stages.py) serves Make and the point cache: it must list every module
a stage runs, and Make must follow it."""

import subprocess
import sys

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


def _tree(tmp_path):
    """A copy of the project's sources and committed outputs, its files' times in the order git
    may write them (outputs before their inputs), the lock recorded for these outputs."""
    import shutil

    shutil.copytree(ROOT / "design", tmp_path / "design", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    for outputs, _, _ in stages.OUTPUTS.values():
        for rel in outputs:
            (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / rel, tmp_path / rel)
    (tmp_path / ".venv").mkdir()
    for group in stages.OUTPUTS:
        stages.record(group, tmp_path)
    _scramble(tmp_path)
    return tmp_path


def _scramble(tree):
    """Every file's time as a checkout may leave it: outputs first, sources after."""
    import os

    files = sorted((p for p in tree.rglob("*") if p.is_file()), key=lambda p: (p.parts[len(tree.parts)] != "reports",
                                                                            p.parts[len(tree.parts)] != "surfaces"))
    for k, path in enumerate(files):
        os.utime(path, (1_000_000_000 + k, 1_000_000_000 + k))
    (tree / ".venv" / ".installed-stamp").write_text("")  # the environment, made after the checkout


def _make_wants(tree, target) -> bool:
    run = subprocess.run(["make", "-q", *target.split()], cwd=tree, capture_output=True, text=True)
    assert run.returncode in (0, 1), run.stderr
    return run.returncode == 1


def test_make_decides_by_content_not_by_file_times(tmp_path):
    """Outputs older than their inputs but made from today's inputs are up to date; an edited
    comment or docstring rebuilds nothing; a change of code rebuilds what the change shapes."""
    tree = _tree(tmp_path)
    assert not _make_wants(tree, "surfaces montecarlo coupled reports")
    axis_page = tree / "design" / "pages" / "axis.py"
    axis_page.write_text(axis_page.read_text() + "\n# a comment shapes nothing\n")
    bench = tree / "design" / "bench.py"
    bench.write_text(bench.read_text() + "\n_UNUSED = 1\n")           # the benchmarks shape no output
    assert not _make_wants(tree, "surfaces montecarlo coupled reports")
    axis_page.write_text(axis_page.read_text() + "\n_UNUSED = 1\n")    # the report pages shape the reports only
    assert _make_wants(tree, "reports/pitch.pdf")
    assert not _make_wants(tree, "surfaces montecarlo coupled")
    loop = tree / "design" / "model" / "closedloop.py"                  # the NLP shapes the surfaces
    loop.write_text(loop.read_text() + "\n_UNUSED = 1\n")
    _scramble(tree)                                                        # whatever the times
    assert _make_wants(tree, "surfaces/pitch.json") and not _make_wants(tree, "surfaces/paper/pitch.json")


def test_a_fresh_clone_is_up_to_date(tmp_path):
    """What is committed on this branch: outputs made from the committed code and data (its
    lock), so a fresh clone needs no regeneration."""
    clone = tmp_path / "clone"
    run = subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], capture_output=True, text=True)
    if run.returncode:
        pytest.skip(f"no git clone of the project: {run.stderr.strip()}")
    (clone / ".venv").mkdir()
    (clone / ".venv" / ".installed-stamp").write_text("")
    run = subprocess.run(["make", "-q", "surfaces", "reports", "montecarlo", "coupled"], cwd=clone,
                         capture_output=True, text=True)
    stale = subprocess.run([sys.executable, "design/stages.py", "--sync"], cwd=clone, capture_output=True,
                           text=True).stdout.split()
    assert run.returncode == 0 and stale == [], f"out of date after a clone: {stale} {run.stderr}"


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
