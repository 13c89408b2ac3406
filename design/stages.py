"""The pipeline's stages and the files each depends on: one map for Make and the point cache.

A stage is named by the modules that run it; it depends on those modules, every module of
``design`` they import (followed through the source, imports inside functions included),
and the files listed with it that are not followed (the command line, which dispatches to
every stage). ``make`` asks for the list (``python3 design/stages.py STAGE``); the point
cache hashes the ``points`` stage's modules (:func:`digest`), so the two can never disagree.

Up to date by content, not by file times: :data:`OUTPUTS` names each group of committed
outputs with what it is made from (its stage's code, the configurations, the outputs it
reads); ``design/stages.lock`` records the digest of those inputs (:func:`inputs_digest`) the
outputs were made from (``stages.py --record GROUP``, the last step of its Make recipe).
Before Make decides anything, ``stages.py --sync`` gives the outputs whose recorded digest is
today's a time just after their inputs' (in group order: surfaces before the studies that
read them), and the others the epoch, so Make rebuilds exactly what changed in content: a
fresh clone, whose files all carry the checkout's time in the order git wrote them, is up to
date; an edited comment rebuilds nothing.

Standard library only, and importing nothing of ``design``: Make runs it with the
machine's python3 before any environment exists.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["STAGES", "OUTPUTS", "ROOT", "LOCK", "files", "digest", "inputs_digest", "record", "sync"]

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
    # the example sensor logs (examples/logs/<axis>_stairs_3kg.csv): a simulated run through the runtime
    "logs": (("design/firmware/replay.py",), COMMAND),
    # the Monte Carlo of the whole chain (reports/montecarlo.json)
    "montecarlo": (("design/studies/montecarlo.py",), COMMAND),
    # both axes on the coupled 2-DOF gimbal against the one-axis runs (reports/coupled.json)
    "coupled": (("design/studies/coupled.py",), COMMAND),
    # the review reports: validation sweeps, X1 study, Table 1 and 2, their pages
    "reports": (("design/pages/review.py",), COMMAND),
    # the benchmarks of `make bench`
    "bench": (("design/bench.py",), COMMAND),
}


AXES = ("pitch", "roll")
_TOMLS = tuple(f"design/axes/{a}.toml" for a in AXES)
_OURS = tuple(f"surfaces/{a}{end}" for a in AXES for end in (".json", "_points.csv"))
_PAPER = tuple(f"surfaces/paper/{a}.json" for a in AXES)

OUTPUTS = {
    # group: (outputs, stage of its code, the files it is made from besides that code), in build order
    "surfaces": (_OURS, "surfaces", _TOMLS),
    "paper": (_PAPER, "paper", _TOMLS),
    "headers": (tuple(f"surfaces/{a}.h" for a in AXES), "headers", tuple(f"surfaces/{a}.json" for a in AXES)),
    "logs": (tuple(f"examples/logs/{a}_stairs_3kg.csv" for a in AXES), "logs", _TOMLS + _OURS),
    "montecarlo": (("reports/montecarlo.json",), "montecarlo", _TOMLS + _OURS),
    "coupled": (("reports/coupled.json",), "coupled", _TOMLS + ("design/axes/coupled.toml",) + _OURS),
    "reports": (("reports/pitch.pdf", "reports/roll.pdf", "reports/reproduction.pdf", "reports/overview.png"),
                "reports", _TOMLS + _OURS + _PAPER + ("reports/montecarlo.json", "reports/coupled.json")),
}
LOCK = ROOT / "design" / "stages.lock"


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


@functools.lru_cache(maxsize=None)
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


@functools.lru_cache(maxsize=None)
def _imports(path: Path) -> frozenset[Path]:
    """Files of the ``design`` modules that ``path`` imports: ``from .x import y`` imports x
    (and the packages above it), and x.y where that is a module."""
    package = path.relative_to(ROOT).with_suffix("").parts[:-1]
    found = set()
    for node in ast.walk(_tree(path)):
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
    return frozenset(found)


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


@functools.lru_cache(maxsize=None)
def _code(path: Path) -> str:
    """What a module computes: its syntax tree without docstrings (comments are not in it)."""
    tree = ast.parse(path.read_text(), str(path))  # its own copy: the docstrings are cut from it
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


def inputs_digest(group: str, root: Path = ROOT) -> str:
    """SHA-256 over what the outputs of ``group`` are made from: its stage's code (as
    :func:`digest`: docstrings and comments aside; other files by their bytes) and the bytes of
    its data files; a missing file counts as missing."""
    _, stage, data = OUTPUTS[group]
    h = hashlib.sha256()
    for rel in files(stage):
        path = root / rel
        body = _code(path).encode() if path.suffix == ".py" else path.read_bytes()
        h.update(rel.encode() + b"\0" + body + b"\0")
    for rel in data:
        path = root / rel
        h.update(rel.encode() + b"\0" + (path.read_bytes() if path.is_file() else b"<missing>") + b"\0")
    return h.hexdigest()


def _lock(root: Path) -> dict:
    try:
        return json.loads((root / LOCK.relative_to(ROOT)).read_text())
    except (OSError, ValueError):
        return {}


def record(group: str, root: Path = ROOT) -> None:
    """Record that the outputs of ``group`` are made from today's inputs (atomically)."""
    lock = _lock(root)
    lock[group] = inputs_digest(group, root)
    path = root / LOCK.relative_to(ROOT)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".stages.lock.")
    with os.fdopen(fd, "w") as f:
        json.dump(dict(sorted(lock.items())), f, indent=1)
        f.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def sync(root: Path = ROOT) -> list[str]:
    """Give every output the time Make should see (module docstring); the groups out of date."""
    lock, stale = _lock(root), []
    inputs = [root / f for g in OUTPUTS.values() for f in files(g[1])] + [root / f for f in _TOMLS] \
        + [root / "design/axes/coupled.toml"]
    newest = max(p.stat().st_mtime_ns for p in inputs if p.exists())
    for k, (group, (outputs, _, _)) in enumerate(OUTPUTS.items()):
        paths = [root / o for o in outputs]
        fresh = all(p.is_file() for p in paths) and lock.get(group) == inputs_digest(group, root)
        when = newest + (k + 1) * 1_000_000 if fresh else 0  # 1 ms apart, in build order
        for p in paths:
            if p.is_file():
                os.utime(p, ns=(when, when))
        if not fresh:
            stale.append(group)
    return stale


if __name__ == "__main__":
    if sys.argv[1:2] == ["--record"]:
        for g in sys.argv[2:]:
            record(g)
    elif sys.argv[1:] == ["--sync"]:
        print(" ".join(sync()))
    else:
        print(" ".join(f for stage in sys.argv[1:] for f in files(stage)))
