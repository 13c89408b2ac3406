"""Sensor logs: a recorded run stepped through the Python and the C runtime side by side.

A log is a CSV file, one row per controller sample, with a header row naming each column with
its unit in brackets (lines starting with ``#`` before it are comments). The columns are the
runtime's inputs (:meth:`design.runtime.AdaptiveController.step`, same signs):

=================== ============== =========================================================
column              unit           meaning
=================== ============== =========================================================
time                s              sample time, uniform (the controller's period)
theta               rad            box tilt from the IMU
theta_dot           rad/s          the IMU's rate (gyro)
alpha_dot           rad/s          encoder rate, box against robot
theta_ddot          rad/s^2        optional: the IMU's angular acceleration
torque              N m            optional: the motor torque measured
alpha               rad            optional: encoder angle
platform_accel      rad/s^2        optional: the robot's angular acceleration
command             N m            optional, recorded: the torque the device commanded
kp, ki, kd          N m/rad, ...   optional, recorded: the gains the device applied
=================== ============== =========================================================

The first four are required. An optional input's column left out is "not given" at every
sample; an empty cell or ``nan`` is "not given" at that sample (a NaN theta or theta_dot is a
lost sample: the runtimes hold the command). Every other fault (a column the format does not
have, a unit that is not the one above, a number that is not one, time that does not advance
by one period) is refused with one line naming the line and column.

:func:`replay` steps both runtimes (:class:`design.runtime.AdaptiveController`, and the C
runtime through :class:`design.firmware.driver.CController`, built in double) through the log
and returns one row per sample: each runtime's torque, gains, X estimate and filtered X, clamp,
saturation and hold counts, whether the two differ and, where the log has its commands, the
difference to them (plotted by :func:`design.pages.replay.replay_figure`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..runtime.controller import AdaptiveController, ControllerState
from ..runtime.schedule import GainSchedule

__all__ = ["COMMAND_TOLERANCE", "LOG_UNITS", "REQUIRED", "INPUTS", "RECORDED", "LogError", "SensorLog", "read_log",
           "write_log", "replay", "summary", "Recorder"]

LOG_UNITS = {"time": "s", "theta": "rad", "theta_dot": "rad/s", "alpha_dot": "rad/s", "theta_ddot": "rad/s^2",
             "torque": "N m", "alpha": "rad", "platform_accel": "rad/s^2", "command": "N m", "kp": "N m/rad",
             "ki": "N m/(rad s)", "kd": "N m s/rad"}
"""Every column of a log with its unit."""
REQUIRED = ("time", "theta", "theta_dot", "alpha_dot")
INPUTS = ("theta", "theta_dot", "theta_ddot", "alpha_dot", "torque", "alpha", "platform_accel")
"""The runtime's inputs in the order of ``step``."""
RECORDED = ("command", "kp", "ki", "kd")
PERIOD_JITTER = 1e-6
"""Time steps may differ from the log's period by this much (relative): a clock's rounding; and by a
few units of the last place of the times themselves (a clock in Unix epoch seconds resolves 0.24 us)."""
GAIN_TOLERANCE = 1e-9
"""Relative difference within which the runtime's gains are the recorded ones (as COMMAND_TOLERANCE)."""
NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?inf(?:inity)?", re.IGNORECASE | re.ASCII)
"""A number as a log writes it: decimal ASCII digits, a point, an exponent; inf. Not Python's other
spellings (1_0, non-ASCII digits), which no logger writes and which would be read as some other number."""
COMMAND_TOLERANCE = 1e-9
"""N m within which the runtime's torque is the recorded command: the same double runtime on
another machine, or through surfaces regenerated within design.tolerance.TOLERANCE, gives the command
again to about 1e-12 N m (4e-12 measured); 1e-9 N m is far below any motor driver's resolution
(a 16-bit current command over the 1.2 N m limit: 4e-5 N m) and far above the last bits."""


class LogError(ValueError):
    """A sensor log that cannot be replayed; the message names the file, row and column."""


@dataclasses.dataclass(frozen=True)
class SensorLog:
    """A log's columns as float arrays (NaN: not given at that sample); absent optional
    columns are not in ``columns``; ``comments`` its ``#`` lines, the mark taken off."""

    columns: dict
    sample_time: float
    comments: tuple = ()

    @property
    def surfaces(self) -> str | None:
        """The surface file the log's comments name (``# surfaces: ...``, as ``simulate --log`` writes it)."""
        return next((c.removeprefix("surfaces:").strip() or None for c in self.comments if c.startswith("surfaces:")),
                    None)

    def __len__(self) -> int:
        return len(self.columns["time"])

    def column(self, name: str) -> np.ndarray:
        """A column, all NaN (not given) where the log has none."""
        return self.columns.get(name, np.full(len(self), math.nan))


def _header(path, cells: list[str]) -> list[str]:
    names = []
    for j, cell in enumerate(cells):
        text = cell.strip()
        name, _, unit = text.partition("[")
        name, unit = name.strip(), unit.rstrip().removesuffix("]").strip()
        if name not in LOG_UNITS:
            raise LogError(f"{path}: column {j + 1} {text!r}: not a column of the log format (expected one of "
                           f"{', '.join(LOG_UNITS)})")
        if not text.endswith("]") or unit != LOG_UNITS[name]:
            raise LogError(f"{path}: column {text!r}: its unit must be given as '{name} [{LOG_UNITS[name]}]'")
        if name in names:
            raise LogError(f"{path}: column {name!r} twice")
        names.append(name)
    missing = [n for n in REQUIRED if n not in names]
    if missing:
        raise LogError(f"{path}: no column {missing[0]!r} (required: {', '.join(REQUIRED)})")
    return names


def _number(path, row: int, name: str, cell: str) -> float:
    text = cell.strip()
    if text == "" or text.lower() == "nan":
        return math.nan
    if not NUMBER.fullmatch(text):
        raise LogError(f"{path}: line {row}, column {name!r}: {text[:40]!r} is not a number")
    return float(text)  # an inf too: a sensor's garbage, which the runtimes read as not given


def read_log(path) -> SensorLog:
    """The log at ``path`` (module docstring), checked; :class:`LogError` on any fault."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise LogError(f"{path}: cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise LogError(f"{path}: not UTF-8 text") from None
    lines = text.splitlines()
    comments = tuple(line[1:].strip() for line in lines if line.startswith("#"))
    numbered = [(k, line) for k, line in enumerate(lines, start=1) if not line.startswith("#")]
    rows = [line.split(",") if line.strip() else [] for _, line in numbered]  # a log quotes nothing
    if not rows:
        raise LogError(f"{path}: no header row")
    names = _header(path, rows[0])
    data = {n: [] for n in names}
    line_of = []  # the file's line number of each sample
    for (r, _), cells in zip(numbered[1:], rows[1:]):
        if not cells:
            continue
        line_of.append(r)
        if len(cells) != len(names):
            raise LogError(f"{path}: line {r}: {len(cells)} cells for {len(names)} columns")
        for name, cell in zip(names, cells):
            data[name].append(_number(path, r, name, cell))
    columns = {n: np.array(v, dtype=float) for n, v in data.items()}
    t = columns["time"]
    if len(t) < 2:
        raise LogError(f"{path}: fewer than 2 samples")
    if not np.all(np.isfinite(t)):
        raise LogError(f"{path}: line {line_of[int(np.argmin(np.isfinite(t)))]}, column 'time': not a time")
    dt = (t[-1] - t[0]) / (len(t) - 1)
    steps = np.diff(t)
    jitter = PERIOD_JITTER * dt + 4 * float(np.spacing(np.max(np.abs(t))))
    bad = np.flatnonzero(~(np.abs(steps - dt) <= jitter))
    if not dt > 0 or len(bad):
        k = int(bad[0]) if len(bad) else 0
        raise LogError(f"{path}: line {line_of[k + 1]}, column 'time': {float(t[k + 1])!r} s after {float(t[k])!r} s, "
                       f"not one period ({dt:.6g} s) later: the runtime runs at a fixed period")
    # a controller's period is a whole number of microseconds: the one the log's times round to, if they do
    whole = round(dt * 1e6) / 1e6
    return SensorLog(columns, whole if abs(whole - dt) <= jitter else float(dt), comments)


def _cell(v: float) -> str:
    return "" if math.isnan(v) else repr(float(v))


def write_log(path, columns: dict, comment: str = "") -> None:
    """Write ``columns`` (name -> values, names of :data:`LOG_UNITS`) as a log (atomically)."""
    from ..atomic import atomic_write_text

    names = [n for n in LOG_UNITS if n in columns]
    unknown = sorted(set(columns) - set(LOG_UNITS))
    if unknown:
        raise ValueError(f"not a column of the log format: {unknown[0]!r}")
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    rows = [",".join(f"{n} [{LOG_UNITS[n]}]" for n in names)]
    values = [np.asarray(columns[n], dtype=float).tolist() for n in names]
    rows += [",".join(_cell(v) for v in row) for row in zip(*values)]
    atomic_write_text(path, head + "\n".join(rows) + "\n")


_STATE = [f.name for f in dataclasses.fields(ControllerState)]


def _state_row(state: ControllerState, tag: str) -> dict:
    row = {}
    for name in _STATE:
        v = getattr(state, name)
        if name in ("x_estimate", "x_filtered"):
            row.update({f"x{i + 1}_{'est' if name == 'x_estimate' else 'f'}_{tag}": float(x) for i, x in enumerate(v)})
        elif name == "gains":
            row.update({f"{g}_{tag}": float(x) for g, x in zip(("kp", "ki", "kd"), v)})
        else:
            row[f"{name}_{tag}"] = v
    return row


def replay(log: SensorLog, schedule: GainSchedule, estimator: str = "identifying") -> pd.DataFrame:
    """Step the Python and the C runtime through ``log``; one row per sample (module
    docstring): ``time``, per runtime (``_python``, ``_c``) every field of
    :class:`ControllerState`, ``differ`` (any field not equal to the bit), and with a recorded
    ``command`` column ``command`` and ``torque_minus_command`` (Python's)."""
    from .driver import CController

    py = AdaptiveController(schedule, log.sample_time, estimator=estimator)
    c = CController(schedule, log.sample_time, estimator)
    inputs = np.column_stack([log.column(n) for n in INPUTS]).tolist()
    rows = []
    for k, (theta, theta_dot, theta_ddot, alpha_dot, torque, alpha, platform_accel) in enumerate(inputs):
        for runtime in (py, c):
            runtime.step(theta, theta_dot, theta_ddot, alpha_dot, torque, alpha=alpha, platform_accel=platform_accel)
        row = {"time": float(log.columns["time"][k]), **_state_row(py.state, "python"), **_state_row(c.state, "c")}
        rows.append(row)
    out = pd.DataFrame(rows)
    fields = [col.removesuffix("_python") for col in out.columns if col.endswith("_python")]
    out["differ"] = np.any([out[f"{f}_python"].to_numpy() != out[f"{f}_c"].to_numpy() for f in fields], axis=0)
    if "command" in log.columns:
        out["command"] = log.columns["command"]
        out["torque_minus_command"] = out["torque_python"] - out["command"]
    for g in ("kp", "ki", "kd"):
        if g in log.columns:
            out[f"{g}_recorded"] = log.columns[g]
    return out


def summary(result: pd.DataFrame, tolerance: float = COMMAND_TOLERANCE) -> tuple[list[str], bool]:
    """The lines to print and whether everything agreed: Python against C (to the bit), the
    runtime's torque against a recorded command (within ``tolerance`` N m) and its gains against
    recorded gains (within :data:`GAIN_TOLERANCE`, relative: a log run through other surfaces)."""
    n = len(result)
    lines, ok = [], True
    differ = np.flatnonzero(result["differ"].to_numpy())
    if len(differ):
        ok = False
        k = int(differ[0])
        row = result.iloc[k]
        fields = [c.removesuffix("_python") for c in result.columns if c.endswith("_python")
                  and row[c] != row[c.removesuffix("_python") + "_c"]]
        lines.append(f"Python and C differ at {len(differ)} of {n} samples, first at sample {k} (t = {row['time']:.6g} "
                     "s): " + ", ".join(f"{f} {_shown(row[f + '_python'])} (Python) against "
                                        f"{_shown(row[f + '_c'])} (C)" for f in fields[:3]))
    else:
        lines.append(f"Python and C equal at every one of the {n} samples (torque, gains, X, clamp, saturation, "
                     "hold counts: difference 0)")
    if "command" in result:
        diff = result["torque_minus_command"].to_numpy()
        given = np.isfinite(result["command"].to_numpy())
        off = np.flatnonzero(given & ~(np.abs(diff) <= tolerance))
        largest = float(np.max(np.abs(diff[given]))) if given.any() else 0.0
        if len(off):
            ok = False
            k = int(off[0])
            lines.append(f"the runtime's torque differs from the recorded command at {len(off)} samples (by more than "
                         f"{tolerance:g} N m), first at sample {k} (t = {result['time'].iloc[k]:.6g} s): "
                         f"{_shown(result['torque_python'].iloc[k])} against {_shown(result['command'].iloc[k])} N m; "
                         f"largest difference {largest:.3g} N m")
        else:
            lines.append(f"the runtime's torque equals the recorded command at every sample given (largest difference "
                         f"{largest:.3g} N m)")
    for g in ("kp", "ki", "kd"):
        if f"{g}_recorded" not in result:
            continue
        recorded, applied = result[f"{g}_recorded"].to_numpy(), result[f"{g}_python"].to_numpy()
        given = np.isfinite(recorded)
        off = np.flatnonzero(given & ~(np.abs(applied - recorded) <= GAIN_TOLERANCE * np.abs(recorded)))
        if len(off):
            ok = False
            k = int(off[0])
            lines.append(f"the runtime's {g} differs from the recorded one at {len(off)} samples, first at sample {k} "
                         f"(t = {result['time'].iloc[k]:.6g} s): {_shown(applied[k])} against {_shown(recorded[k])}: "
                         "was the log run through other surfaces?")
    return lines, ok


def _shown(v) -> str:
    """A value as printed: a float's repr (every digit), not numpy's ``np.float64(...)``."""
    return repr(float(v)) if isinstance(v, (float, np.floating)) else repr(v)


class Recorder:
    """A controller that logs what it is given and what it commands: ``step`` passes
    everything to ``controller`` and keeps each sample's inputs (NaN: not given), its command
    and its gains, as the columns of a log (:meth:`columns`)."""

    def __init__(self, controller, sample_time: float):
        self.controller, self.dt = controller, float(sample_time)
        self.rows: list[tuple] = []

    @property
    def state(self):
        return self.controller.state

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        u = self.controller.step(theta, theta_dot, theta_ddot, alpha_dot, torque, alpha=alpha,
                                 platform_accel=platform_accel)
        given = [math.nan if v is None else float(v) for v in (theta, theta_dot, theta_ddot, alpha_dot, torque, alpha,
                                                               platform_accel)]
        self.rows.append((len(self.rows) * self.dt, *given, u, *self.controller.state.gains))
        return u

    def columns(self) -> dict:
        """The log's columns; an optional input given at no sample is left out."""
        names = ("time", *INPUTS, *RECORDED)
        data = dict(zip(names, (np.array(c) for c in zip(*self.rows))))
        return {n: v for n, v in data.items() if n in REQUIRED or n in RECORDED or np.isfinite(v).any()}


PROFILES = ("stairs", "table2")


def simulated_log(cfg, surfaces, case_name: str, profile: str = "stairs", sensors: str = "noisy",
                  seed: int = 0) -> tuple[dict, str, pd.DataFrame]:
    """One box of Table 2's ``case_name`` on ``profile`` ("stairs": the flight of stairs of the
    configuration's [stairs]; "table2": Table 2's tilt) under the Python runtime with
    ``sensors`` ("noisy": what a robot has; "exact"): the log's columns, a comment for its head
    and the simulation's own time series."""
    from ..studies.simulate import EXACT, NOISY, PlantSetup, simulate

    cases = {c.name: c for c in cfg.cases}
    if case_name not in cases:
        raise LogError(f"--case {case_name!r}: not a case of {cfg.axis} (one of {', '.join(cases)})")
    if profile not in PROFILES:
        raise LogError(f"--profile {profile!r}: expected one of {', '.join(PROFILES)}")
    prof = cfg.stairs_profile() if profile == "stairs" else cfg.experiment_profile()
    duration = prof.end + (cfg.stairs.after if profile == "stairs" else cfg.experiment.after)
    dt = cfg.controller.sample_time
    recorder = Recorder(AdaptiveController(GainSchedule.load(surfaces), dt), dt)
    run = simulate(PlantSetup.from_config(cfg, cases[case_name].x), recorder, prof, duration, dt,
                   sensors={"noisy": NOISY, "exact": EXACT}[sensors], seed=seed)
    comment = (f"simulated: {cfg.axis}, case {case_name} (X = {', '.join(f'{v:.6g}' for v in cases[case_name].x)}), "
               f"profile {profile}, {sensors} sensors, seed {seed}\nsurfaces: {surfaces}\n"
               "command and kp, ki, kd: what the Python runtime commanded and applied")
    return recorder.columns(), comment, run
