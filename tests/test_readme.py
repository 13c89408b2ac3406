"""The README as a newcomer runs it: in a fresh clone, `make surfaces`, then every command and Python
block it shows, verbatim, each exit 0 with no traceback, and the clone left as it was (git status
clean). The clone's `.venv` is this suite's environment (linked, its stamp newer than the clone's
pyproject.toml so that Make installs nothing); `.venv/bin/python` is that environment's Python."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SKIPPED = {"make test": "the suite itself", "make surfaces": "run first, below",
           ".venv/bin/python examples/mujoco_gimbal.py": "tests/test_mujoco.py runs it (a minute)"}

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("clone")]


def _commands() -> list[str]:
    """The README's command lines: the indented blocks' lines, comments after '#' cut."""
    lines = []
    for block in re.findall(r"(?:^    \S.*\n)+", README, re.M):
        for line in block.splitlines():
            command = line.strip().split("  #")[0].strip()
            if command.startswith(("make ", ".venv/bin/python ")):
                lines.append(command)
    return lines


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README, re.S)


def test_the_readme_shows_commands_and_python_to_run():
    commands = _commands()
    assert "make surfaces" in commands and "make example-c" in commands and len(_python_blocks()) >= 2
    assert any(c.startswith(".venv/bin/python -m design replay") for c in commands)


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    if subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True).returncode:
        pytest.skip("not a git checkout")
    path = tmp_path_factory.mktemp("readme") / "clone"
    subprocess.run(["git", "clone", "--quiet", ROOT, path], check=True)
    (path / ".venv").symlink_to(Path(sys.prefix))
    for name in ("pyproject.toml", "constraints.txt"):   # the environment is this suite's: nothing to install
        os.utime(path / name, (0, 0))
    return path


def _run(argv, clone: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run(argv, cwd=clone, capture_output=True, text=True, env=env, timeout=600)


def test_every_readme_command_runs_in_a_fresh_clone(clone):
    run = _run(["make", "surfaces"], clone)
    assert run.returncode == 0 and "Traceback" not in run.stdout + run.stderr, run.stdout + run.stderr
    for command in _commands():
        if command in SKIPPED:
            continue
        argv = shlex.split(command)
        if argv[0] == ".venv/bin/python":
            argv[0] = str(clone / ".venv" / "bin" / "python")
        run = _run(argv, clone)
        out = run.stdout + run.stderr
        assert run.returncode == 0 and "Traceback" not in out, f"{command}:\n{out}"
    for block in _python_blocks():
        run = _run([str(clone / ".venv" / "bin" / "python"), "-c", block], clone)
        assert run.returncode == 0 and "Traceback" not in run.stderr, f"{block}\n{run.stderr}"
    status = _run(["git", "status", "--porcelain"], clone).stdout
    assert status.strip() in ("", "?? .venv"), status
