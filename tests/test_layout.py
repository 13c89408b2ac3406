"""The tree a maintainer reads: no import circle, modules and functions short enough to read in one
sitting, the constants the C runtime shares with the Python written once, and no reference to
documents outside the repository."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from design import stages

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "design"
MODULES = sorted(DESIGN.rglob("*.py"))
MODULE_LINES, FUNCTION_LINES = 500, 80
"""No module over 500 lines, no function over 80 (the project's limits; no exception is needed today)."""


def _ancestors(path: Path) -> set[Path]:
    """The package __init__ files above a module: importing a sibling runs them, but a module does not
    depend on the package it is part of (its __init__ re-exporting it is a facade, not a circle)."""
    out, folder = set(), path.parent
    while folder != ROOT:
        out.add(folder / "__init__.py")
        folder = folder.parent
    return out


def _cycles() -> list[list[str]]:
    graph = {p: stages._imports(p) - _ancestors(p) for p in MODULES}
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(str(w.relative_to(ROOT)))
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_has_no_circle():
    assert _cycles() == []


def test_the_cycle_check_finds_a_circle(tmp_path, monkeypatch):
    """The check above can fail: two modules that import each other are found."""
    pkg = tmp_path / "design"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("from .a import x\n")
    monkeypatch.setattr(stages, "ROOT", tmp_path)
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    monkeypatch.setattr(sys.modules[__name__], "MODULES", sorted(pkg.glob("*.py")))
    assert _cycles() == [["design/a.py", "design/b.py"]]


def _private_imports(modules, root=ROOT) -> list[str]:
    """Each ``from <a design module> import _name`` (a name private to the module it comes from), as
    "path:line name"."""
    found = []
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("design")):
                found += [f"{path.relative_to(root)}:{node.lineno} {a.name}" for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_no_module_imports_another_modules_private_name(tmp_path):
    """A name with a leading underscore is its module's own: no other module of design/ imports it (a
    helper two modules share is public, in its module's __all__). The check finds one planted."""
    assert _private_imports(MODULES) == []
    planted = tmp_path / "design" / "x.py"
    planted.parent.mkdir()
    planted.write_text("from .identifier import _lowpass2, __version__\nfrom design.model import _rx\n")
    assert _private_imports([planted], tmp_path) == ["design/x.py:1 _lowpass2", "design/x.py:2 _rx"]


def test_no_module_or_function_too_long_to_read_in_one_sitting():
    long_modules = [(str(p.relative_to(ROOT)), n) for p in MODULES
                    if (n := len(p.read_text().splitlines())) > MODULE_LINES]
    long_functions = []
    for p in MODULES:
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > FUNCTION_LINES:
                    long_functions.append((f"{p.relative_to(ROOT)}:{node.lineno} {node.name}", n))
    assert long_modules == [] and long_functions == []


def test_the_pages_are_the_only_code_that_imports_matplotlib():
    importers = [str(p.relative_to(ROOT)) for p in MODULES
                 if re.search(r"^\s*(import matplotlib|from matplotlib)", p.read_text(), re.M)]
    assert importers and all(p.startswith("design/pages/") for p in importers), importers


def test_nothing_points_outside_the_repository():
    """Docs live in docs/: no code, test, configuration or page cites the documents a clone does not have."""
    files = [*DESIGN.rglob("*.py"), *DESIGN.rglob("*.toml"), *(ROOT / "tests").glob("*.py"), ROOT / "README.md",
             *(ROOT / "docs").glob("*.md"), ROOT / "Makefile", ROOT / "pyproject.toml"]
    pattern = re.compile(r"PAPER\.md|DESIGN\.md|STYLE\.md|\.\./shared")
    hits = [f"{f.relative_to(ROOT)}:{k}" for f in files if f != Path(__file__) for k, line in
            enumerate(f.read_text().splitlines(), 1) if pattern.search(line)]
    assert hits == []


def test_every_page_of_the_docs_cited_exists():
    """A reference to docs/<page>.md, from the code or between the pages, names a page that is there."""
    text = "\n".join(p.read_text() for p in [*MODULES, *(ROOT / "docs").glob("*.md"), ROOT / "README.md"])
    cited = set(re.findall(r"docs/([a-z_-]+\.md)", text)) | set(re.findall(r"\]\(([a-z_-]+\.md)\)", text))
    assert cited, "no page is cited"
    missing = sorted(c for c in cited if not (ROOT / "docs" / c).exists())
    assert missing == []


C_DIR = DESIGN / "runtime" / "c"


def _c_defines() -> dict[str, str]:
    text = (C_DIR / "gimbal.h").read_text() + (C_DIR / "gimbal.c").read_text()
    return {m[0]: m[1] for m in re.findall(r"^#define (\w+) +(\S+)", text, re.M)}


def _c_number(text: str) -> float:
    m = re.fullmatch(r"(?:GIMBAL_REAL\()?([-+0-9.eE]+)u?\)?", text)
    assert m, text
    return float(m.group(1))


def test_the_constants_the_c_runtime_shares_with_the_python_are_the_same():
    """Every number typed on both sides of the C boundary, read from gimbal.h and gimbal.c."""
    from design.runtime import contract, controller, estimator, identifier, pair, smoothing

    defines = _c_defines()
    shared = {"GIMBAL_ESTIMATE_BOX": smoothing.ESTIMATE_BOX,
              "GIMBAL_SAMPLE_TIME_TOLERANCE": controller.SAMPLE_TIME_TOLERANCE,
              "GIMBAL_PERIOD_DIVISOR": controller.PERIOD_DIVISOR, "GIMBAL_WARMUP_TAUS": identifier.WARMUP_TAUS,
              "TINY": identifier.TINY, "REFINE_THRESHOLD": estimator.REFINE_THRESHOLD,
              "GIMBAL_MAX_DEGREE": contract.MAX_DEGREE, "GIMBAL_PAIR_FILTER": pair.PAIR_FILTER,
              "GIMBAL_PAIR_RATES": pair.PAIR_RATES, "GIMBAL_PAIR_FEEDFORWARD_SHARE": pair.FEEDFORWARD_SHARE}
    for name, value in shared.items():
        assert name in defines, f"{name} is not #defined in design/runtime/c"
        assert _c_number(defines[name]) == value, (name, defines[name], value)
    spread = re.search(r"product_spread\[2\] = \{(.*?)\};", (C_DIR / "gimbal.c").read_text(), re.S)
    assert spread, "gimbal.c: product_spread[2] not found"
    numbers = [float(v) for v in re.findall(r"GIMBAL_REAL\(([-+0-9.eE]+)\)", spread.group(1))]
    assert numbers == [pair.PRODUCT_SPREAD[a] for a in contract.AXES], numbers
    assert controller.COUNT_MAX == 2**32 - 1  # the C counts in uint32_t
    assert "uint32_t held_samples" in (C_DIR / "gimbal.h").read_text()
    # and the C uses the names where the Python uses its constants: no literal left outside the #defines
    code = re.sub(r"/\*.*?\*/", "", (C_DIR / "gimbal.c").read_text(), flags=re.S)
    code = "\n".join(line for line in code.splitlines() if not line.startswith("#define"))
    for literal in ("1e-6", "1000", "5.0 *", "1e-12", "1e-300", " 10)"):
        assert literal not in code, literal


@pytest.mark.parametrize("name", ["ruff"])
def test_the_linter_passes(name):
    """`make check`'s linter on the tree (ruff, configured in pyproject.toml)."""
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "design", "tests"], cwd=ROOT, capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_every_package_is_installed():
    """A package missing from pyproject's list installs without its modules: an installed (not
    editable) copy then fails to import. Every folder of design/ holding Python or the axis
    configurations must be listed."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {p.parent for p in DESIGN.rglob("*.py")} | {p.parent for p in DESIGN.rglob("*.toml")}
    wanted = {".".join(f.relative_to(ROOT).parts) for f in folders if "__pycache__" not in f.parts}
    assert wanted - listed == set(), f"pyproject.toml [tool.setuptools] packages misses {sorted(wanted - listed)}"
