"""The command line's argument checks (:mod:`design.cli`): counts, workers, seeds, tolerances, and the
files a command writes and reads, each checked before any work, a refusal one line (UsageError, exit 2)."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from .runtime.contract import AXES

__all__ = ["UsageError", "INPUT_LIMITS", "count", "jobs", "tolerance", "seed", "writable", "unreadable", "readable",
           "axis"]


class UsageError(Exception):
    """The command line asks for something that cannot be done (exit 2)."""


def _number(text: str, convert, ok, expected: str):
    """``text`` converted (int or float), if that succeeds and ``ok`` holds of the value; else argparse's
    refusal "expected <expected>, got <text>"."""
    try:
        value = convert(text)
    except ValueError:
        value = None
    if value is None or not ok(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def count(text: str) -> int:
    """An argument that counts something: an integer >= 1."""
    return _number(text, int, lambda v: v >= 1, "an integer >= 1")


def jobs(text: str) -> int:
    """--jobs: a number of workers >= 1, or -1 for every core (joblib's convention)."""
    return _number(text, int, lambda v: v >= 1 or v == -1, "a number of workers >= 1 or -1 (every core)")


def tolerance(text: str) -> float:
    """--tolerance: a finite number >= 0."""
    return _number(text, float, lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0")


SEED_MAX = 2**32 - 1


def seed(text: str) -> int:
    """--seed: an integer in [0, 2**32 - 1] (numpy's seed range)."""
    return _number(text, int, lambda v: 0 <= v <= SEED_MAX, f"an integer in [0, {SEED_MAX}]")


def writable(path: str, folder: bool, option: str = "--out") -> Path:
    """``path`` as an output the command can write, checked before any work (a study that finds
    out at its end loses its results): a folder that exists or can be made, or a file whose
    folder exists and is writable and that is not a folder or a dangling link."""
    p = Path(path)
    if folder:
        if p.exists() and not p.is_dir():
            raise UsageError(f"{option} {path}: not a folder")
        probe = next((q for q in (p, *p.parents) if q.exists()), Path("."))
    else:
        if p.is_dir():
            raise UsageError(f"{option} {path}: is a folder, expected a file")
        if p.is_symlink() and not p.exists():
            raise UsageError(f"{option} {path}: a link to nothing")
        if p.exists() and not p.is_file():   # a device, a FIFO, a socket: the atomic rename would replace it
            raise UsageError(f"{option} {path}: not a regular file")
        if not p.parent.is_dir():
            raise UsageError(f"{option} {path}: no folder {p.parent}")
        probe = p.parent
    try:  # the one sure test: write a file there (permissions, read-only mounts, /proc)
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".write-test.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise UsageError(f"{option} {path}: {probe} cannot be written ({exc.strerror})") from None
    return p


INPUT_LIMITS = {"configuration": 1 << 20, "surface file": 16 << 20, "sensor log": 256 << 20}
"""The largest file (bytes) each kind of input may be: a configuration is a few kB, a surface file about
100 kB, a sensor log about 1 MB per 5000 samples (an hour at 1 kHz is about 700 MB; the limit is some
20 minutes, and reading a log takes about 18 times its size in memory)."""


def unreadable(path: str, kind: str, option: str = "") -> str | None:
    """Why ``path`` may not be read as an input of ``kind`` (a key of :data:`INPUT_LIMITS`), or None: not
    a regular file (a device or a FIFO would never end or fill the memory), or beyond the kind's size
    limit. A path that does not exist, or a folder, is left to the reader, which names it."""
    p, named = Path(path), f"{option} {path}" if option else str(path)
    if not p.exists() or p.is_dir():
        return None
    if not p.is_file():
        return f"{named}: not a regular file"
    size, limit = p.stat().st_size, INPUT_LIMITS[kind]
    if size > limit:
        return f"{named}: {size / 2**20:.1f} MB, more than the {limit >> 20} MB a {kind} may be"
    return None


def readable(path: str, kind: str, option: str = "") -> str:
    """``path``, checked by :func:`unreadable` (UsageError if it may not be read)."""
    problem = unreadable(path, kind, option)
    if problem:
        raise UsageError(problem)
    return path


def axis(text: str) -> str:
    """An axis name, or the path of its configuration (checked as :func:`readable`)."""
    if text in AXES:
        return text
    if not Path(text).exists() and not text.endswith(".toml") and "/" not in text:
        raise UsageError(f"--axis {text}: not an axis ({', '.join(AXES)}) nor a configuration file")
    return readable(text, "configuration", "--axis")
