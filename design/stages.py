"""The pipeline's stages and the files each depends on: one map for Make and the point cache.

A stage is named by the modules that run it; it depends on those modules, every module of
``design`` they import (followed through the source, imports inside functions included),
and the files listed with it that are not followed (the command line, which dispatches to
every stage). ``make`` asks for the list (``python3 design/stages.py STAGE``); the point
cache hashes the ``points`` stage's modules (:func:`digest`), so the two can never disagree.

Standard library only, and importing nothing of ``design``: Make runs it with the
machine's python3 before any environment exists.
"""

from __future__ import annotations

import ast
import hashlib
import sys
from pathlib import Path

__all__ = ["STAGES", "ROOT", "files", "digest"]

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "design"
COMMAND = ("design/cli.py", "design/__main__.py")  # `python -m design STAGE`: shapes how a stage runs

STAGES = {
    # one solved grid point: the sweep, the NLP and everything they import
    "points": (("design/tuning/sweep.py",), ()),
    # our surfaces: points, fit, export (design/axes/<axis>.toml are the data)
    "surfaces": (("design/fit/pipeline.py",), COMMAND),
    # the paper's published surfaces in the same format
    "paper": (("design/fit/paper.py",), COMMAND),
    # the C headers of the surfaces (surfaces/<axis>.h, from surfaces/<axis>.json)
    "headers": (("design/firmware/headers.py",), COMMAND),
    # the Monte Carlo of the whole chain (reports/montecarlo.json)
    "montecarlo": (("design/studies/montecarlo.py",), COMMAND),
    # both axes on the coupled 2-DOF gimbal against the one-axis runs (reports/coupled.json)
    "coupled": (("design/studies/coupled.py",), COMMAND),
    # the review reports: validation sweeps, X1 study, Table 1 and 2, their pages
    "reports": (("design/pages/review.py",), COMMAND),
    # the benchmarks of `make bench`
    "bench": (("design/bench.py",), COMMAND),
}


def _module_file(name: str) -> Path | None:
    """The file of a module ``design.x.y`` (a module or a package's __init__)."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = ROOT.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(path: Path) -> set[Path]:
    """Files of the ``design`` modules that ``path`` imports: ``from .x import y`` imports x
    (and the packages above it), and x.y where that is a module."""
    package = path.relative_to(ROOT).with_suffix("").parts[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            anchor = list(package[: len(package) - node.level + 1]) if node.level else []
            base = ".".join(anchor + ([node.module] if node.module else []))
            candidates = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in candidates:  # a module and every package above it run on import
            parts = name.split(".")
            found.update(f for f in (_module_file(".".join(parts[:k])) for k in range(1, len(parts) + 1)) if f)
    found.discard(path)
    return found


def _modules(stage: str) -> list[Path]:
    if stage not in STAGES:
        raise KeyError(f"unknown stage {stage!r}, expected one of {sorted(STAGES)}")
    todo = [ROOT / f for f in STAGES[stage][0]]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path not in seen:
            seen.add(path)
            todo.extend(_imports(path) - seen)
    return sorted(seen)


def files(stage: str) -> list[str]:
    """Every file the stage depends on, relative to the project root, sorted."""
    return sorted({str(p.relative_to(ROOT)) for p in _modules(stage)} | set(STAGES[stage][1]))


def _code(path: Path) -> str:
    """What a module computes: its syntax tree without docstrings (comments are not in it)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def digest(stage: str) -> str:
    """SHA-256 over the code of the stage's modules (their docstrings and comments aside:
    editing those changes no result)."""
    h = hashlib.sha256()
    for path in _modules(stage):
        h.update(str(path.relative_to(ROOT)).encode() + b"\0" + _code(path).encode() + b"\0")
    return h.hexdigest()


if __name__ == "__main__":
    print(" ".join(f for stage in sys.argv[1:] for f in files(stage)))
