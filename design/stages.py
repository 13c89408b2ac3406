"""The pipeline's stages, the outputs they make, and whether each output is up to date: one map
for Make and the point cache.

A *stage* is code: the modules that run it, every module of ``design`` they import (followed
through the source, imports inside functions included). The command line is not in it: it
dispatches and shapes no number, so a help text rebuilds nothing. The point cache hashes the
``points`` stage (:func:`digest`), so the cache and Make can never disagree.

A *unit* (:data:`UNITS`) is what one command makes: its outputs, its stage, the data it reads
(configurations, the outputs of other units) and the command's arguments, which carry every
value that shapes the outputs. ``design/stages.lock`` (committed) records per unit the digest of
those inputs (:func:`unit_digest`: code as syntax, so comments and docstrings do not count; data
by its bytes) with the bytes of the outputs made from them. A unit is stale when its record is not
today's inputs and outputs, or a unit it reads is stale.

Make asks once per invocation (``--stale``) and rebuilds the stale units; file times play no part.
Each recipe is ``--run UNIT``: the command, then the unit recorded (under a lock) if it succeeded,
with the bytes before the run kept for outputs equal to them within :data:`TOLERANCE`
(design/tolerance.py), so that another machine, whose floating point differs in the last bits,
leaves the tree as it was.

Standard library only, and importing nothing of ``design`` but design/tolerance.py: Make runs it
with the machine's python3 before any environment exists.
"""

from __future__ import annotations

import ast
import contextlib
import fcntl
import functools
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

try:
    from .tolerance import TOLERANCE, difference
except ImportError:   # the script Make runs (python3 design/stages.py): its folder is on the path
    from tolerance import TOLERANCE, difference

__all__ = ["STAGES", "UNITS", "ROOT", "LOCK", "TOLERANCE", "LockError", "files", "digest", "unit_digest", "stale",
           "record", "run", "difference"]

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "design"
LOCK = Path("design/stages.lock")   # relative to the tree's root
INDEX = Path(".cache/stages-index.json")   # per-file facts of this checkout (not committed)
BUILD_MAP = ("design/stages.py", "design/tolerance.py")   # the sweep asks it for the cache's key: no number

STAGES = {
    "points": "design/tuning/sweep.py",        # one solved grid point: the sweep, the NLP and what they import
    "surfaces": "design/fit/pipeline.py",      # our surfaces: points, fit, export
    "paper": "design/fit/paper.py",            # the paper's published surfaces in the same format
    "headers": "design/firmware/headers.py",   # the C headers of the surfaces
    "logs": "design/firmware/replay.py",       # the example sensor logs: a simulated run through the runtime
    "montecarlo": "design/studies/montecarlo.py",  # the Monte Carlo of the whole chain
    "coupled": "design/studies/coupled.py",    # both axes on the coupled 2-DOF gimbal against the one-axis runs
    "calibration": "design/studies/calibration.py",  # the plant's unknowns fitted to the paper's Table 2
    "front": "design/studies/front.py",  # the loading sag against the corner Ms over a grid of PIDs
    "reports": "design/pages/review.py",       # the review PDFs: validation sweeps, X1 study, Tables 1 and 2
    "figures": "design/pages/figures.py",      # docs/figures.md: the committed outputs' figures, quoted
    "bench": "design/bench.py",                # the benchmarks of `make bench` (no committed output is made by it)
}


class Unit(NamedTuple):
    outputs: tuple[str, ...]
    stage: str
    data: tuple[str, ...]      # files read besides the stage's code: configurations, other units' outputs
    command: tuple[str, ...]   # `python -m design ...`: every argument that shapes the outputs, spelled out


AXES = ("pitch", "roll")
_TOML = {a: f"design/axes/{a}.toml" for a in AXES}
_TOMLS = tuple(_TOML.values())
_COUPLED_TOML = "design/axes/coupled.toml"
_OURS = tuple(f"surfaces/{a}{end}" for a in AXES for end in (".json", "_points.csv"))
_PAPER = tuple(f"surfaces/paper/{a}.json" for a in AXES)
_MC, _COUPLED, _CALIBRATION = "reports/montecarlo.json", "reports/coupled.json", "reports/calibration.json"
_FRONT = "reports/front.json"
_PINS = "constraints.txt"


def _units() -> dict[str, Unit]:
    units = {"surfaces": Unit(_OURS, "surfaces", _TOMLS, ("surfaces", "--axis", *AXES, "--out", "surfaces"))}
    for a in AXES:
        units[f"paper-{a}"] = Unit((f"surfaces/paper/{a}.json",), "paper", (_TOML[a],),
                                   ("paper-surfaces", "--axis", a, "--out", "surfaces"))
    for a in AXES:
        units[f"header-{a}"] = Unit((f"surfaces/{a}.h",), "headers", (f"surfaces/{a}.json",),
                                    ("export-c", f"surfaces/{a}.json"))
    for a in AXES:
        log = f"examples/logs/{a}_stairs_3kg.csv"
        units[f"log-{a}"] = Unit((log,), "logs", (_TOML[a], f"surfaces/{a}.json"),
                                 ("simulate", "--axis", a, "--surfaces", f"surfaces/{a}.json", "--case", "3kg-offset",
                                  "--profile", "stairs", "--sensors", "noisy", "--seed", "0", "--log", log))
    units["montecarlo"] = Unit((_MC,), "montecarlo", _TOMLS + _OURS, ("montecarlo", "--axis", *AXES, "--out", _MC))
    units["coupled"] = Unit((_COUPLED,), "coupled", _TOMLS + (_COUPLED_TOML,) + _OURS, ("coupled", "--out", _COUPLED))
    units["calibration"] = Unit((_CALIBRATION,), "calibration", _TOMLS + _PAPER + _OURS,
                                ("calibrate", "--out", _CALIBRATION))
    units["front"] = Unit((_FRONT,), "front", _TOMLS + _OURS, ("front", "--out", _FRONT))
    units["reports"] = Unit(("reports/pitch.pdf", "reports/roll.pdf", "reports/reproduction.pdf",
                             "reports/overview.png"), "reports",
                            _TOMLS + _OURS + _PAPER + (_MC, _COUPLED, _CALIBRATION, _FRONT),
                            ("report", "--axis", *AXES, "--reproduction", "--surfaces", "surfaces", "--out", "reports",
                             "--density", "2"))
    units["figures"] = Unit(("docs/figures.md",), "figures", tuple(f"surfaces/{a}.json" for a in AXES)
                            + (_MC, _COUPLED, "reports/bench.json"),
                            ("figures", "--surfaces", "surfaces", "--reports", "reports", "--out", "docs/figures.md"))
    # the versions make installs shape every number: a new pin rebuilds everything (kept where equal)
    return {name: u._replace(data=u.data + (_PINS,)) for name, u in units.items()}


UNITS = _units()
"""Every committed output's unit, in build order (a unit after the units whose outputs it reads)."""


class LockError(Exception):
    """The lock or a source cannot be read, or a unit is unknown: one line, naming the file and what to do."""


# --------------------------------------------------------------------------------------
# The code of a stage

def _root(root: Path | None) -> Path:
    return ROOT if root is None else root


def _module_file(name: str, root: Path | None = None) -> Path | None:
    """The file of a module ``design.x.y`` (a module or a package's __init__)."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = _root(root).joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _import_names(tree: ast.Module, package: tuple[str, ...]) -> list[str]:
    """Module names that a module of ``package`` imports: ``from .x import y`` names x and x.y."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            anchor = list(package[: len(package) - node.level + 1]) if node.level else []
            base = ".".join(anchor + ([node.module] if node.module else []))
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)
    return sorted(names)


def _code(tree: ast.Module) -> str:
    """What a module computes: its syntax tree without docstrings (comments are not in it)."""
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


class _Index:
    """Per-file facts (the digest of its code or bytes, the modules it imports), kept in
    ``.cache/stages-index.json`` under the file's size, times and inode, so that Make's question
    parses no file that has not changed since it last asked."""

    def __init__(self, root: Path):
        self.root, self.changed = root, False
        try:
            known = json.loads((root / INDEX).read_text())
        except (OSError, ValueError):
            known = {}
        self.known = known if isinstance(known, dict) else {}

    def facts(self, rel: str) -> tuple[str, list[str]]:
        path = self.root / rel
        st = path.stat()
        stamp = [st.st_mtime_ns, st.st_ctime_ns, st.st_size, st.st_ino]   # ctime: an edit with its mtime put back
        entry = self.known.get(rel)
        if isinstance(entry, list) and len(entry) == 3 and entry[0] == stamp:
            return entry[1], entry[2]
        data = path.read_bytes()
        if path.suffix == ".py":
            try:
                tree = ast.parse(data, rel)
            except (SyntaxError, ValueError) as exc:   # ValueError: a null byte
                raise LockError(f"{rel}: not readable Python ({exc}); mend it, then ask again") from None
            names = _import_names(tree, Path(rel).with_suffix("").parts[:-1])
            body = _code(tree).encode()
        else:
            names, body = [], data
        sha = hashlib.sha256(body).hexdigest()
        self.known[rel], self.changed = [stamp, sha, names], True
        return sha, names

    def save(self) -> None:
        if self.changed:
            try:
                _atomic_write(self.root / INDEX, json.dumps(self.known, sort_keys=True))
            except OSError:
                pass  # a read-only tree: the next question parses again
            self.changed = False


@functools.cache
def _index_of(root: Path) -> _Index:
    return _Index(root)


def _index(root: Path | None) -> _Index:
    return _index_of(_root(root))


def _imports(path: Path, root: Path | None = None) -> frozenset[Path]:
    """Files of the ``design`` modules that ``path`` imports, with every package above them."""
    root = _root(root)
    found = set()
    for name in _index(root).facts(str(path.relative_to(root)))[1]:
        parts = name.split(".")
        found.update(f for f in (_module_file(".".join(parts[:k]), root) for k in range(1, len(parts) + 1)) if f)
    found.discard(path)
    found.difference_update(root / f for f in BUILD_MAP)
    return frozenset(found)


def _modules(stage: str, root: Path | None = None) -> list[Path]:
    if stage not in STAGES:
        raise KeyError(f"unknown stage {stage!r}, expected one of {sorted(STAGES)}")
    root = _root(root)
    todo, seen = [root / STAGES[stage]], set()
    while todo:
        path = todo.pop()
        if path not in seen:
            seen.add(path)
            todo.extend(_imports(path, root) - seen)
    return sorted(seen)


def files(stage: str, root: Path | None = None) -> list[str]:
    """Every file the stage depends on, relative to the tree's root, sorted."""
    root = _root(root)
    return sorted(str(p.relative_to(root)) for p in _modules(stage, root))


def digest(stage: str, root: Path | None = None) -> str:
    """SHA-256 over the code of the stage's modules (their docstrings and comments aside:
    editing those changes no result)."""
    index, h = _index(root), hashlib.sha256()
    for rel in files(stage, root):
        h.update(rel.encode() + b"\0" + index.facts(rel)[0].encode() + b"\0")
    return h.hexdigest()


def unit_digest(unit: str, root: Path | None = None) -> str:
    """SHA-256 over what the outputs of ``unit`` are made from: its command, its stage's code and
    the bytes of its data files (a missing file counts as missing)."""
    u, root = _unit(unit), _root(root)
    h = hashlib.sha256(json.dumps(u.command).encode() + b"\0" + digest(u.stage, root).encode())
    for rel in u.data:
        sha = _index(root).facts(rel)[0] if (root / rel).is_file() else "<missing>"
        h.update(rel.encode() + b"\0" + sha.encode() + b"\0")
    return h.hexdigest()


def _entry(unit: str, root: Path, made_from: str) -> str:
    """The lock's record of ``unit``: the digest of its inputs and the bytes of its outputs as they are
    now, so that an output changed by hand (or a missing one, or a link) is not taken as made."""
    h = hashlib.sha256(made_from.encode())
    for rel in UNITS[unit].outputs:
        path = root / rel
        sha = "<link>" if path.is_symlink() else _index(root).facts(rel)[0] if path.is_file() else "<missing>"
        h.update(b"\0" + rel.encode() + b"\0" + sha.encode())
    return h.hexdigest()


def _unit(name: str) -> Unit:
    if name not in UNITS:
        raise LockError(f"unknown unit {name!r}; the units are: {' '.join(UNITS)}")
    return UNITS[name]


# --------------------------------------------------------------------------------------
# The lock

_RESTORE = "restore it (git checkout design/stages.lock) or start anew (python3 design/stages.py --new-lock; " \
           "every output is then rebuilt)"


def _read_lock(root: Path) -> dict[str, str]:
    path = root / LOCK
    if path.is_symlink() or not path.is_file():
        what = "a link" if path.is_symlink() else "not a file" if path.exists() else "missing"
        raise LockError(f"{LOCK}: {what}; {_RESTORE}")
    try:
        lock = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise LockError(f"{LOCK}: not readable JSON ({exc}); {_RESTORE}") from None
    if not isinstance(lock, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in lock.items()):
        raise LockError(f"{LOCK}: expected an object of unit names and digests; {_RESTORE}")
    return lock


def _atomic_write(path: Path, data: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)   # replaces a link itself, never the file it points to
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _write_lock(root: Path, lock: dict[str, str]) -> None:
    known = {u: lock[u] for u in UNITS if u in lock}   # build order; units no longer made are dropped
    _atomic_write(root / LOCK, json.dumps(known, indent=1) + "\n")


@contextlib.contextmanager
def _exclusive(root: Path):
    """The lock's folder held exclusively (flock) while the lock is read, changed and written."""
    fd = os.open(root / LOCK.parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)   # releases the flock


def record(unit: str, root: Path | None = None, made_from: str | None = None) -> None:
    """Record that the outputs of ``unit``, as they are now, are made from ``made_from`` (the digest of
    its inputs, :func:`unit_digest`; default: today's)."""
    root = _root(root)
    _unit(unit)
    entry = _entry(unit, root, made_from or unit_digest(unit, root))
    with _exclusive(root):
        lock = _read_lock(root)
        lock[unit] = entry
        _write_lock(root, lock)


def stale(root: Path | None = None) -> list[str]:
    """The units whose outputs are not made from today's inputs, in build order: a record that is not
    today's inputs and outputs (an input changed, an output changed, missing or a link), or a unit
    read that is stale itself."""
    root = _root(root)
    lock, made_by = _read_lock(root), {o: name for name, u in UNITS.items() for o in u.outputs}
    out: list[str] = []
    for name, u in UNITS.items():
        upstream = {made_by[d] for d in u.data if d in made_by}
        if upstream & set(out) or not _made(name, root, lock, unit_digest(name, root)):
            out.append(name)
    _index(root).save()
    return out


def _made(unit: str, root: Path, lock: dict[str, str], made_from: str) -> bool:
    """Whether the lock records the outputs of ``unit`` as they are, made from ``made_from``."""
    return all((root / o).is_file() for o in UNITS[unit].outputs) and lock.get(unit) == _entry(unit, root, made_from)


# --------------------------------------------------------------------------------------
# Make's two calls

def _forced() -> bool:
    """Whether Make was asked to rebuild everything (``make -B``: 'B' among MAKEFLAGS' letters)."""
    first = os.environ.get("MAKEFLAGS", "").split(" ", 1)[0]
    return not first.startswith("-") and "B" in first


def run(unit: str, python: str = sys.executable, root: Path | None = None, force: bool = False) -> int:
    """Make ``unit``: its command, then the bytes before the run kept where the outputs came out equal
    to them within the tolerance, then the unit recorded with the digest taken before the command ran.
    A unit that is up to date when its turn comes (a unit it reads came out unchanged) is not run."""
    root, u = _root(root), _unit(unit)
    made_from = unit_digest(unit, root)
    if not force and _made(unit, root, _read_lock(root), made_from):
        print(f"{unit}: up to date (what it reads came out unchanged)", file=sys.stderr)
        return 0
    before = {o: (root / o).read_bytes() for o in u.outputs if (root / o).is_file() and not (root / o).is_symlink()}
    written = {o: _written(root / o) for o in u.outputs}
    code = _call([python, "-m", "design", *u.command], root)
    if code:
        return code
    missing = [o for o in u.outputs if not (root / o).is_file() or _written(root / o) == written[o]]
    if missing:
        print(f"{unit}: the command did not write {' '.join(missing)}; not recorded", file=sys.stderr)
        return 1
    for o, old in before.items():
        new = (root / o).read_bytes()
        if new == old:
            continue
        where = difference(o, old, new)
        if where is None:
            _atomic_write(root / o, old)
            print(f"{o}: equal within {TOLERANCE:g} to the file before the run; its bytes kept", file=sys.stderr)
        else:
            print(f"{o}: changed, first at {where}", file=sys.stderr)
    record(unit, root, made_from)
    return 0


def _written(path: Path):
    """What changes when a file is written (each output is renamed over: a new inode), None if absent."""
    try:
        st = path.lstat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


def _call(command: list[str], cwd: Path) -> int:
    """The command's exit code; a SIGINT or SIGTERM the runner gets is passed on to it, so that it
    stops cleanly (its own account, exit 128 + N) instead of being killed under its writes."""
    proc = subprocess.Popen(command, cwd=cwd)
    passed = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s, was in passed.items():
        if was is not signal.SIG_IGN:   # a signal the runner was started deaf to stays so
            signal.signal(s, lambda signum, frame: proc.send_signal(signum))
    try:
        code = proc.wait()
        return 128 - code if code < 0 else code   # killed by signal N: 128 + N, as a shell says
    finally:
        for s, was in passed.items():
            signal.signal(s, was)


def _main(argv: list[str]) -> int:
    try:
        if argv[:1] == ["--stale"] and len(argv) == 1:
            print(" ".join(stale()))
        elif argv[:1] == ["--run"] and len(argv) == 2:
            return run(argv[1], force=_forced())
        elif argv[:1] == ["--record"] and len(argv) > 1:
            for name in argv[1:]:
                record(name)
        elif argv == ["--new-lock"]:
            with _exclusive(ROOT):
                _write_lock(ROOT, {})
        elif argv and all(a in STAGES for a in argv):
            print(" ".join(f for stage in argv for f in files(stage)))
        else:
            print("usage: stages.py --stale | --run UNIT | --record UNIT... | --new-lock | STAGE...\n"
                  f"  units: {' '.join(UNITS)}\n  stages: {' '.join(STAGES)}", file=sys.stderr)
            return 2
    except (LockError, OSError) as exc:
        print(f"design/stages.py: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("design/stages.py: stopped by SIGINT", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
