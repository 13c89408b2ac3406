"""The stage map (design/stages.py) serves Make and the point cache: it must list every module a
stage runs and nothing that shapes no number, Make must follow it, and its lock must be safe."""

import json
import os
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

from design import stages

ENTRIES = {"points": "design.tuning.sweep", "surfaces": "design.fit.pipeline", "paper": "design.fit.paper",
           "montecarlo": "design.studies.montecarlo", "reports": "design.pages.review"}
STAGES_PY = str(ROOT / "design" / "stages.py")


@pytest.mark.slow
def test_a_stage_lists_every_module_it_runs():
    """Importing each stage's entry (a fresh interpreter each, side by side) loads only modules whose
    files the stage lists."""
    code = "import sys, {}; print(' '.join(sorted(m for m in sys.modules if m.startswith('design'))))"
    procs = {stage: subprocess.Popen([sys.executable, "-c", code.format(m)], stdout=subprocess.PIPE, text=True,
                                     cwd=ROOT) for stage, m in ENTRIES.items()}
    for stage, proc in procs.items():
        loaded = proc.communicate(timeout=120)[0].split()
        files = set(stages.files(stage))
        assert loaded and proc.returncode == 0, stage
        for name in loaded:
            if name in ("design.stages", "design.tolerance"):
                continue  # the sweep asks the map for its cache key: the map shapes no number
            path = name.replace(".", "/") + ".py"
            path = path if (ROOT / path).exists() else name.replace(".", "/") + "/__init__.py"
            assert path in files, (stage, path)


def test_no_module_imports_what_the_map_cannot_follow():
    """design/runtime/__init__.py loads its exports lazily (importlib), which the map does not follow:
    `from ..runtime import GainSchedule` would reach the package and not runtime/schedule.py. Every
    module of design therefore imports from the module itself."""
    import ast

    lazy = ("design", "runtime")
    for path in sorted((ROOT / "design").rglob("*.py")):
        package = path.relative_to(ROOT).with_suffix("").parts[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                anchor = list(package[: len(package) - node.level + 1]) if node.level else []
                if tuple(anchor + (node.module.split(".") if node.module else [])) == lazy:
                    for alias in node.names:
                        sub = ROOT.joinpath(*lazy, alias.name)
                        assert sub.with_suffix(".py").is_file() or sub.is_dir(), (str(path), alias.name)


def test_stages_keep_apart_what_does_not_shape_them():
    every = {s: stages.files(s) for s in stages.STAGES}
    for stage, files in every.items():   # the command line dispatches; the map and the benchmarks shape nothing
        assert not {"design/cli.py", "design/arguments.py", "design/__main__.py", *stages.BUILD_MAP} & set(files), stage
        assert stage == "bench" or "design/bench.py" not in files
    for stage in ("points", "surfaces", "headers", "logs", "montecarlo", "coupled"):   # pages shape the PDFs only
        assert not [f for f in every[stage] if f.startswith("design/pages/")], stage
    assert "design/tuning/sweep.py" not in every["paper"]
    assert "design/runtime/controller.py" not in every["points"] and "design/fit/pipeline.py" not in every["points"]


def test_every_unit_spells_out_its_command():
    """A unit's command names every value that shapes its outputs (they are in its digest), and
    each committed output is made by exactly one unit."""
    outputs = [o for u in stages.UNITS.values() for o in u.outputs]
    assert len(outputs) == len(set(outputs))
    assert "--seed" in stages.UNITS["log-pitch"].command and "--density" in stages.UNITS["reports"].command
    for name, u in stages.UNITS.items():
        for o in u.outputs:
            assert (ROOT / o).is_file(), (name, o)
    # build order: a unit comes after the units whose outputs it reads
    made_by = {o: k for k, u in enumerate(stages.UNITS.values()) for o in u.outputs}
    for k, u in enumerate(stages.UNITS.values()):
        assert all(made_by[d] < k for d in u.data if d in made_by)


# --------------------------------------------------------------------------------------
# Make, by content

def _tree(tmp_path):
    """A copy of the project's sources and committed outputs, its files' times in the order a checkout
    may leave them (outputs before their inputs), the lock recorded for these outputs."""
    tree = tmp_path / "tree"
    shutil.copytree(ROOT / "design", tree / "design", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("Makefile", "pyproject.toml", "constraints.txt"):
        shutil.copy(ROOT / name, tree / name)
    for u in stages.UNITS.values():
        for rel in u.outputs:
            (tree / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / rel, tree / rel)
    files = sorted((p for p in tree.rglob("*") if p.is_file()), key=lambda p: p.parts[len(tree.parts)] == "design")
    for k, path in enumerate(files):
        os.utime(path, (1_000_000_000 + k, 1_000_000_000 + k))
    for name in stages.UNITS:
        stages.record(name, tree)
    assert stages.stale(tree) == []   # and the per-file digests kept for Make's questions
    (tree / ".venv").mkdir()
    (tree / ".venv" / ".installed-stamp").write_text("")  # the environment, made after the checkout
    return tree


def _planned(tree, *goals) -> list[str]:
    """The units `make -n GOALS` would run."""
    run = subprocess.run(["make", "-n", *goals], cwd=tree, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return [line.split("--run ")[1] for line in run.stdout.splitlines() if "stages.py --run " in line]


def _append(path, text):
    path.write_text(path.read_text() + text)


ALL = ("surfaces", "montecarlo", "coupled", "reports")


def test_make_rebuilds_what_a_change_shapes_and_nothing_else(tmp_path):
    tree = _tree(tmp_path)
    assert _planned(tree, *ALL) == []
    cli = tree / "design" / "cli.py"
    cli.write_text(cli.read_text().replace('help="sweep, fit and export the gain surfaces"',
                                           'help="sweep the grid, fit and export the gain surfaces"'))
    _append(tree / "design" / "pages" / "axis.py", "\n# a comment shapes nothing\n")
    _append(tree / "design" / "bench.py", "\n_UNUSED = 1\n")         # the benchmarks shape no output
    assert _planned(tree, *ALL) == []
    _append(tree / "design" / "pages" / "axis.py", "\n_UNUSED = 1\n")   # a page's code: the PDFs only
    assert _planned(tree, *ALL) == ["reports"]
    _append(tree / "design" / "studies" / "coupled.py", "\n_UNUSED = 1\n")   # a study: it and the PDFs
    assert _planned(tree, *ALL) == ["coupled", "reports", "figures"]
    _append(tree / "design" / "model" / "closedloop.py", "\n_UNUSED = 1\n")  # the NLP: everything
    assert _planned(tree, *ALL) == [u for u in stages.UNITS if not u.startswith("paper-")]
    assert _planned(tree, "surfaces/paper/pitch.json") == []
    assert _planned(tree, "surfaces/pitch.h") == ["surfaces", "header-pitch"]


def test_asking_make_starts_one_process_and_touches_nothing(tmp_path):
    """`make -q` asks design/stages.py once and rewrites no file's time; `make help` asks nothing."""
    tree = _tree(tmp_path)
    count = tmp_path / "calls"
    python = tmp_path / "python3"
    python.write_text(f"#!/bin/sh\necho x >> {count}\nexec {sys.executable} \"$@\"\n")
    python.chmod(0o755)
    times = {p: p.stat().st_mtime_ns for p in tree.rglob("*") if p.is_file() and ".cache" not in p.parts}
    run = subprocess.run(["make", "-q", *ALL, f"PYTHON={python}"], cwd=tree, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert count.read_text().count("x") == 1
    assert {p: p.stat().st_mtime_ns for p in times} == times
    count.unlink()
    run = subprocess.run(["make", "help", f"PYTHON={python}"], cwd=tree, capture_output=True, text=True, check=True)
    assert "surfaces" in run.stdout and not count.exists()


def test_a_fresh_clone_is_up_to_date(tmp_path):
    """What is committed on this branch: outputs made from the committed code and data (its lock),
    so a fresh clone needs no regeneration."""
    clone = tmp_path / "clone"
    run = subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], capture_output=True, text=True)
    if run.returncode:
        pytest.skip(f"no git clone of the project: {run.stderr.strip()}")
    (clone / ".venv").mkdir()
    (clone / ".venv" / ".installed-stamp").write_text("")
    run = subprocess.run(["make", "-q", *ALL], cwd=clone, capture_output=True, text=True)
    stale = subprocess.run([sys.executable, "design/stages.py", "--stale"], cwd=clone, capture_output=True,
                           text=True).stdout.split()
    assert run.returncode == 0 and stale == [], f"out of date after a clone: {stale} {run.stderr}"


# --------------------------------------------------------------------------------------
# The lock

def _stages(tree, *args):
    return subprocess.run([sys.executable, str(tree / "design" / "stages.py"), *args], cwd=tree,
                          capture_output=True, text=True)


def test_parallel_records_lose_nothing(tmp_path):
    """The recipes of `make -j` recording at once (all released at the same instant, their digests
    taken before): every one is in the lock."""
    import time

    tree = _tree(tmp_path)
    names = list(stages.UNITS)
    code = ("import sys, time; sys.path.insert(0, sys.argv[1]); import stages; "
            "time.sleep(max(0.0, float(sys.argv[2]) - time.time())); "
            "stages.record(sys.argv[3], stages.Path(sys.argv[4]), made_from=sys.argv[3] * 3)")
    for _ in range(2):
        stages._write_lock(tree, {})
        at = time.time() + 1.5   # after every interpreter has started
        procs = [subprocess.Popen([sys.executable, "-c", code, str(tree / "design"), str(at), n, str(tree)])
                 for n in names]
        assert [p.wait(timeout=120) for p in procs] == [0] * len(names)
        assert json.loads((tree / stages.LOCK).read_text()) == {n: stages._entry(n, tree, n * 3) for n in names}


def test_a_unit_is_recorded_per_output_not_per_group(tmp_path):
    """Making surfaces/pitch.h records pitch's header only: a changed roll.json still leaves
    roll's header to make."""
    tree = _tree(tmp_path)
    _append(tree / "surfaces" / "roll.json", " ")
    stages.record("surfaces", tree)   # as if the surfaces had been remade, with a new roll.json
    stages.record("header-pitch", tree)
    assert stages.stale(tree) == ["header-roll", "log-roll", "montecarlo", "coupled", "calibration", "front",
                                  "reports", "figures"]


@pytest.fixture(scope="module")
def one_tree(tmp_path_factory):
    """One copy of the tree for the tests that change its lock only (and put it back)."""
    return _tree(tmp_path_factory.mktemp("one"))


@pytest.mark.parametrize("lock", ["[]", "null", '"x"', '{"surfaces": 1}', '{"surfaces": "ab', None])
def test_a_bad_lock_is_one_line_naming_it_and_what_to_run(one_tree, lock):
    path = one_tree / stages.LOCK
    recorded = path.read_text()
    if lock is None:
        path.unlink()
    else:
        path.write_text(lock)
    try:
        for args in (["--stale"], ["--record", "surfaces"]):
            run = _stages(one_tree, *args)
            assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
            lines = run.stderr.strip().splitlines()
            assert len(lines) == 1 and "design/stages.lock" in lines[0], run.stderr
            assert "git checkout design/stages.lock" in lines[0], run.stderr
        run = subprocess.run(["make", "-q", "surfaces"], cwd=one_tree, capture_output=True, text=True)
        assert run.returncode == 2 and "design/stages.lock" in run.stderr
    finally:
        path.write_text(recorded)


def test_an_unknown_unit_is_one_line(tmp_path):
    tree = _tree(tmp_path)
    for args in (["--record", "nosuch"], ["--run", "nosuch"]):
        run = _stages(tree, *args)
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and "unknown unit 'nosuch'" in run.stderr


def test_asking_follows_no_link(tmp_path):
    """An output that is a link to a file outside: asking changes neither the link nor the file."""
    tree = _tree(tmp_path)
    outside = tmp_path / "outside.json"
    shutil.copy(tree / "reports" / "coupled.json", outside)
    os.utime(outside, (1_000, 1_000))
    (tree / "reports" / "coupled.json").unlink()
    (tree / "reports" / "coupled.json").symlink_to(outside)
    assert _stages(tree, "--stale").returncode == 0
    assert outside.stat().st_mtime == 1_000


# --------------------------------------------------------------------------------------
# A regeneration that differs in the last bits keeps the committed bytes

def _perturbed(value, rel):
    if isinstance(value, float):
        return value * (1 + rel)
    if isinstance(value, dict):
        return {k: _perturbed(v, rel) for k, v in value.items()}
    if isinstance(value, list):
        return [_perturbed(v, rel) for v in value]
    return value


@pytest.mark.parametrize("path", ["surfaces/pitch.json", "surfaces/roll.json", "reports/coupled.json"])
def test_numbers_within_the_tolerance_are_the_committed_ones(path):
    old = (ROOT / path).read_bytes()
    doc = json.loads(old)
    near = json.dumps(_perturbed(doc, 3e-10)).encode()   # what another machine's IPOPT gives (2.7e-10 seen)
    assert near != old and stages.difference(path, old, near) is None
    far = json.dumps(_perturbed(doc, 1e-5)).encode()
    assert stages.difference(path, old, far) is not None
    doc["added"] = 1
    assert stages.difference(path, old, json.dumps(doc).encode()) is not None


def test_a_log_within_the_tolerance_is_the_committed_one():
    path = "examples/logs/pitch_stairs_3kg.csv"
    old = (ROOT / path).read_text()
    lines = old.splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line[0].isdigit() or line[0] == "-")  # the first row of numbers
    cells = lines[k].rstrip("\n").split(",")
    bumped = [repr(float(c) * (1 + 1e-15) + 1e-17) if c else c for c in cells]
    near = "".join(lines[:k]) + ",".join(bumped) + "\n" + "".join(lines[k + 1:])
    assert near != old and stages.difference(path, old.encode(), near.encode()) is None
    far = "".join(lines[:k]) + ",".join(repr(float(c) + 1.0) if c else c for c in cells) + "\n" + "".join(lines[k + 1:])
    assert stages.difference(path, old.encode(), far.encode()) is not None


def _fake_python(tmp_path, body):
    """A stand-in for the environment's python that the runner starts as `python -m design ...`."""
    script = tmp_path / "fake-python"
    script.write_text(f"#!{sys.executable}\nimport sys, json, pathlib\n{body}\n")
    script.chmod(0o755)
    return str(script)


def test_an_output_changed_by_hand_is_not_taken_as_made(one_tree):
    """The lock holds the outputs' bytes as well as the inputs': an edited header is stale itself, an
    edited surfaces/pitch.json stale the surfaces (which make it) and everything that reads them."""
    for rel, expected in (("surfaces/pitch.h", ["header-pitch"]),
                          ("surfaces/pitch.json", ["surfaces", "header-pitch", "header-roll", "log-pitch", "log-roll",
                                                   "montecarlo", "coupled", "calibration", "front", "reports",
                                                   "figures"])):
        path = one_tree / rel
        kept = path.read_bytes()
        try:
            path.write_bytes(kept.replace(b"pitch", b"Pitch", 1))
            assert stages.stale(one_tree) == expected, rel
        finally:
            path.write_bytes(kept)
    assert stages.stale(one_tree) == []


def test_an_edit_that_puts_its_time_back_is_seen(one_tree):
    """Same size, the modification time put back (touch -r, rsync -t, tar): the file's change time
    still tells the cached facts from the new."""
    path = one_tree / "design" / "axes" / "pitch.toml"
    kept, st = path.read_bytes(), path.stat()
    try:
        path.write_bytes(kept.replace(b"damping = 0.02 ", b"damping = 0.03 ", 1))
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
        assert path.stat().st_size == st.st_size and "surfaces" in stages.stale(one_tree)
    finally:
        path.write_bytes(kept)
    assert stages.stale(one_tree) == []


def test_a_command_that_writes_nothing_is_not_recorded(tmp_path):
    """Exit 0 without writing its outputs: exit 1 naming them, the lock as it was; killed by a signal:
    128 + N, as a shell says."""
    tree = _tree(tmp_path)
    stages.record("figures", tree, made_from="before")
    lock = (tree / stages.LOCK).read_text()
    assert stages.run("figures", python=_fake_python(tmp_path, "pass"), root=tree) == 1
    assert (tree / stages.LOCK).read_text() == lock
    killed = _fake_python(tmp_path, "import os, signal; os.kill(os.getpid(), signal.SIGKILL)")
    assert stages.run("figures", python=killed, root=tree) == 128 + 9


def test_a_score_rounded_the_other_way_is_the_committed_one():
    """Scores are written to 4 significant digits (design.fit.selection._rounded_row): on another
    machine one may round the other way, a unit of its last digit; nothing else is let through, and no
    number outside the scores (a fixed gain, a motion limit written to 4 digits)."""
    def differ(old, new, key="scores"):
        return stages.difference("s.json", json.dumps({key: {"rows": [old]}}).encode(),
                                 json.dumps({key: {"rows": [new]}}).encode())

    assert differ([0.1088, 5.0], [0.1089, 5.0]) is None
    assert differ([9.999, 20.0], [10.0, 20.0]) is None
    assert differ([0.1088, 5.0], [0.109, 5.0]) == "/scores/rows/0/0 (0.1088 against 0.109)"
    assert differ([0.1088, 5.0], [0.10881234, 5.0]) is not None   # not a rounding
    assert differ([0.0, 0.01875], [3e-08, 0.01875]) is not None   # noise is written 0
    assert differ([3, 5.0], [4, 5.0]) == "/scores/rows/0/0 (3 against 4)"   # a count
    assert differ([1.2, 20.0], [1.201, 20.0], key="gains") is not None   # a fixed gain
    assert differ([1.503, 3.0], [1.504, 3.0], key="motion_limits") is not None   # a ramp time


def test_the_runner_keeps_committed_bytes_and_records_only_a_success(tmp_path, capfd):
    tree = _tree(tmp_path)
    stages._write_lock(tree, {})
    target = tree / "reports" / "coupled.json"
    old = target.read_bytes()
    near = _fake_python(tmp_path, "p = pathlib.Path('reports/coupled.json'); d = json.loads(p.read_text())\n"
                        "p.write_text(json.dumps(d, indent=3))")   # other bytes, the same numbers
    assert stages.run("coupled", python=near, root=tree) == 0
    assert target.read_bytes() == old and json.loads((tree / stages.LOCK).read_text()) == {
        "coupled": stages._entry("coupled", tree, stages.unit_digest("coupled", tree))}
    failing = _fake_python(tmp_path, "sys.exit(3)")
    assert stages.run("coupled", python=failing, root=tree) == 0   # made from today's inputs: not run again
    assert "coupled: up to date" in capfd.readouterr().err
    changed = _fake_python(tmp_path, "p = pathlib.Path('reports/coupled.json'); d = json.loads(p.read_text())\n"
                           "d['changed'] = 1\np.write_text(json.dumps(d))")
    assert stages.run("coupled", python=changed, root=tree, force=True) == 0
    assert json.loads(target.read_text())["changed"] == 1
    assert "reports/coupled.json: changed, first at / (keys ['changed'])" in capfd.readouterr().err
    stages._write_lock(tree, {})
    failing = _fake_python(tmp_path, "sys.exit(3)")   # the one fake's script again (`changed` replaced it)
    assert stages.run("coupled", python=failing, root=tree) == 3
    assert json.loads((tree / stages.LOCK).read_text()) == {}
    assert json.loads(target.read_text())["changed"] == 1   # what the last success wrote
