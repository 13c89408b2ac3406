"""Runtime: estimator, smoothing filter, gain scheduler and anti-windup PID for one axis.

The small evaluator that a simulation or a firmware port uses with ``surfaces/<axis>.json``
(paper §3.2, Figure 6: estimator -> smoothing filter -> gain scheduler -> PID -> motor).
It imports numpy and the standard library only (no CasADi, SciPy, pandas, matplotlib or
joblib), so a simulation can load it alone.

Sign convention: theta is the box tilt (rad, positive as the IMU reports it), the set point
is 0 (level), the error is ``e = 0 - theta``, and a positive torque drives theta positive.
"""

from __future__ import annotations

import bisect
import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .plant import regressor
from .surface import evaluate_terms, poly_terms

__all__ = [
    "SCHEMA_ID",
    "SurfaceFileError",
    "estimate",
    "weights",
    "GainSchedule",
    "PID",
    "SmoothingFilter",
    "AdaptiveController",
    "check_file",
    "estimate_batch",
]

SCHEMA_ID = "gimbal-gain-surface/1"

MATH_OPS = SimpleNamespace(sin=math.sin, cos=math.cos, fmin=min, fmax=max)
"""Elementary operations for plain floats: the per-sample path of the plant's formulas
without numpy's per-call overhead (the counterpart of ``plant.NUMPY_OPS``)."""


# --------------------------------------------------------------------------------------
# Estimator (paper eq. 5-15, PAPER.md §2)

def estimate(x_empty, n, theta_ddot, w=None) -> np.ndarray:
    """One estimator step: X estimated from one sample.

    Parameters
    ----------
    x_empty : array_like (3,)
        X of the empty box, the prior.
    n : array_like (3,)
        N = [sin theta, cos theta, Tm - Dm alpha'] (paper eq. 4).
    theta_ddot : float
        Measured angular acceleration of the box (IMU).
    w : array_like (3,), optional
        None: the paper's least squares (eq. 8) in its memoryless form. Otherwise the
        null-space refinement (eq. 9-15) with weights w.

    Returns
    -------
    numpy.ndarray (3,)
        X estimate; ``x_empty`` itself when the sample carries no information (N = 0) or
        any input is not finite.

    Notes
    -----
    With e = theta'' - N^T X_empty, both forms return the X that fits the sample exactly
    (N^T X = theta''), differing in the direction of the correction:

    * least squares (eq. 8): dX = N e / (N^T N), the minimum-norm solution of N^T dX = e;
    * null-space refinement (eq. 9-15): dX = w e / (w^T N). With N* = [w + N, -w] (eq. 9),
      R = I - N* N*^T / |N*|^2 and A = R[0:3, 0:3] - R[3:6, 0:3] = I - (2w + N)(w + N)^T / |N*|^2
      (eq. 14), Sherman-Morrison solves eq. 15 in closed form and eq. 11 reduces to this
      correction along w. A is singular exactly when w^T N = 0 (PAPER.md §2); there the
      refinement is undefined and the least-squares answer is returned. The literal 6 x 6
      construction is kept in the tests as the oracle of this form.
    """
    x0, x1, x2 = (float(v) for v in x_empty)
    n0, n1, n2 = (float(v) for v in n)
    if not all(math.isfinite(v) for v in (x0, x1, x2, n0, n1, n2, theta_ddot)):
        return np.array([x0, x1, x2])
    e = float(theta_ddot) - (n0 * x0 + n1 * x1 + n2 * x2)
    if w is not None:
        w0, w1, w2 = (float(v) for v in w)
        if not all(math.isfinite(v) for v in (w0, w1, w2)):
            return np.array([x0, x1, x2])
        wn = w0 * n0 + w1 * n1 + w2 * n2
        norm2 = (w0 + n0) ** 2 + (w1 + n1) ** 2 + (w2 + n2) ** 2 + w0 * w0 + w1 * w1 + w2 * w2  # |N*|^2
        if abs(wn) > 1e-12 * norm2:
            k = e / wn
            return np.array([x0 + w0 * k, x1 + w1 * k, x2 + w2 * k])
    nn = n0 * n0 + n1 * n1 + n2 * n2
    k = e / nn if nn > 0 else 0.0
    return np.array([x0 + n0 * k, x1 + n1 * k, x2 + n2 * k])


def _estimator_section(source) -> dict:
    """The estimator settings of an axis configuration or of a surface document."""
    if isinstance(source, dict):
        es = source["estimator"]
        return {"w1": es["weights"]["w1"], "w2": es["weights"]["w2_cos_factor"], "w3": es["weights"]["w3"]}
    es = source.estimator
    return {"w1": es.w1, "w2": es.w2_cos_factor, "w3": es.w3}


def _weight_factors(source) -> tuple[float, float, float]:
    """(c1 / s1, w2 factor, c3 / s3) of w = [c1 Tm / s1, w2 cos(theta), c3 Tm / s3]."""
    es = _estimator_section(source)
    (c1, s1), (c3, s3) = es["w1"], es["w3"]
    return c1 / s1, float(es["w2"]), c3 / s3


def _weights(factors, theta, torque) -> tuple[float, float, float]:
    k1, k2, k3 = factors
    return k1 * torque, k2 * math.cos(theta), k3 * torque


def weights(source, theta, torque) -> np.ndarray:
    """Null-space weights w = [w1, w2, w3] (paper eq. 25-26) with the signed motor torque.

    pitch: w1 = 1.2 Tm / 0.9, w2 = cos(theta) / 2, w3 = 0.3 Tm / 0.9 (roll: 1.2/0.4, 5.3/0.4).
    ``source`` is an axis configuration or a loaded surface document (dict).
    """
    return np.array(_weights(_weight_factors(source), theta, torque))


# --------------------------------------------------------------------------------------
# Surface files and the gain scheduler

class SurfaceFileError(ValueError):
    """A surface file is not valid; the message names the file and the field."""


def _finite_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _parse_gain(gain: str, entry, problems: list) -> tuple | None:
    where = f"gains.{gain}"
    if not isinstance(entry, dict):
        problems.append(f"{where}: expected an object")
        return None
    if "fixed" in entry:
        if not _finite_number(entry["fixed"]) or entry["fixed"] < 0:
            problems.append(f"{where}.fixed: must be a finite number >= 0, got {entry['fixed']!r}")
            return None
        return ("fixed", float(entry["fixed"]))
    model = entry.get("model")
    if model is None:
        problems.append(f"{where}.model: missing (and no 'fixed' value)")
        return None
    try:
        powers = poly_terms(model) if isinstance(model, str) else None
    except ValueError:
        powers = None
    if powers is None:
        problems.append(f"{where}.model: unknown gain model {model!r}")
        return None
    norm = []
    for axis in ("x", "y"):
        part = entry.get(axis)
        if not isinstance(part, dict):
            problems.append(f"{where}.{axis}: missing normalisation {{mean, std}}")
            return None
        mean, std = part.get("mean"), part.get("std")
        if not _finite_number(mean):
            problems.append(f"{where}.{axis}.mean: must be a finite number, got {mean!r}")
            return None
        if not _finite_number(std) or std <= 0:
            problems.append(f"{where}.{axis}.std: must be a finite number > 0, got {std!r}")
            return None
        norm += [float(mean), float(std)]
    terms = entry.get("terms")
    if not isinstance(terms, list):
        problems.append(f"{where}.terms: expected a list of [i, j, c]")
        return None
    parsed = []
    for k, t in enumerate(terms):
        if not (isinstance(t, list) and len(t) == 3 and all(isinstance(p, int) and not isinstance(p, bool)
                                                            for p in t[:2])):
            problems.append(f"{where}.terms[{k}]: expected [i, j, c] with integer powers")
            return None
        if not _finite_number(t[2]):
            problems.append(f"{where}.terms[{k}]: coefficient must be a finite number, got {t[2]!r}")
            return None
        parsed.append((t[0], t[1], float(t[2])))
    if sorted((i, j) for i, j, _ in parsed) != sorted(powers) or len(parsed) != len(powers):
        problems.append(f"{where}.terms: powers do not match model {model} "
                        f"(expected {len(powers)} terms {powers})")
        return None
    return ("poly", tuple(norm), tuple(parsed))


def _parse_document(doc, problems: list):
    if not isinstance(doc, dict):
        problems.append("top level: expected a JSON object")
        return None
    if doc.get("schema") != SCHEMA_ID:
        problems.append(f"schema: unknown schema version {doc.get('schema')!r}, expected {SCHEMA_ID!r}")
        return None
    if doc.get("axis") not in ("pitch", "roll"):
        problems.append(f"axis: must be 'pitch' or 'roll', got {doc.get('axis')!r}")
    units = doc.get("units")
    if not isinstance(units, dict) or units.get("angle") != "rad" or units.get("torque") != "N m":
        problems.append(f"units: expected angle 'rad' and torque 'N m', got {units!r}")
    dom = doc.get("domain")
    x3 = x2h = None
    if not isinstance(dom, dict):
        problems.append("domain: missing")
    else:
        x3, x2h = dom.get("x3"), dom.get("x2_halfwidth")
        if not (isinstance(x3, list) and len(x3) >= 2 and all(_finite_number(v) and v > 0 for v in x3)):
            problems.append("domain.x3: expected at least two finite positive levels")
            x3 = None
        elif any(b <= a for a, b in zip(x3, x3[1:])):
            problems.append("domain.x3: levels must be strictly ascending")
            x3 = None
        if not (isinstance(x2h, list) and all(_finite_number(v) and v > 0 for v in x2h)):
            problems.append("domain.x2_halfwidth: expected finite positive half-widths")
            x2h = None
        elif x3 is not None and len(x2h) != len(x3):
            problems.append(f"domain.x2_halfwidth: {len(x2h)} values for {len(x3)} levels of domain.x3")
            x2h = None
    gains = doc.get("gains")
    parsed = {}
    if not isinstance(gains, dict):
        problems.append("gains: missing")
    else:
        for g in ("kp", "ki", "kd"):
            if g not in gains:
                problems.append(f"gains.{g}: missing")
                continue
            parsed[g] = _parse_gain(g, gains[g], problems)
        for extra in sorted(set(gains) - {"kp", "ki", "kd"}):
            problems.append(f"gains.{extra}: unknown gain")
    plant = doc.get("plant")
    if not isinstance(plant, dict):
        problems.append("plant: missing")
    else:
        xe = plant.get("x_empty")
        if not (isinstance(xe, list) and len(xe) == 3 and all(_finite_number(v) for v in xe)):
            problems.append("plant.x_empty: expected [X1, X2, X3] finite numbers")
        for key in ("damping", "torque_limit"):
            if not (_finite_number(plant.get(key)) and plant.get(key) >= 0):
                problems.append(f"plant.{key}: expected a finite number >= 0")
        if _finite_number(plant.get("torque_limit")) and plant["torque_limit"] <= 0:
            problems.append("plant.torque_limit: must be > 0")
    est = doc.get("estimator")
    try:
        w = est["weights"]
        ok = (all(_finite_number(v) for v in w["w1"]) and all(_finite_number(v) for v in w["w3"])
              and len(w["w1"]) == 2 and len(w["w3"]) == 2 and w["w1"][1] > 0 and w["w3"][1] > 0
              and _finite_number(w["w2_cos_factor"]))
        if not ok:
            problems.append("estimator.weights: expected w1, w3 = [c, T_scale > 0] and a finite w2_cos_factor")
        if not (_finite_number(est["smoothing_time_constant"]) and est["smoothing_time_constant"] > 0):
            problems.append("estimator.smoothing_time_constant: expected a finite number > 0")
    except (KeyError, TypeError):
        problems.append("estimator: expected weights {w1, w2_cos_factor, w3} and smoothing_time_constant")
    if problems or x3 is None or x2h is None:
        return None
    return np.array(x3, float), np.array(x2h, float), parsed


def _read(path) -> tuple[dict | None, list[str]]:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        return None, [f"cannot read: {exc.strerror or exc}"]
    try:
        return json.loads(text), []
    except json.JSONDecodeError as exc:
        return None, [f"not JSON: {exc}"]


def check_file(path) -> list[str]:
    """Every problem of a surface file, one line each (``"<file>: <field>: <problem>"``)."""
    doc, problems = _read(path)
    if doc is not None:
        _parse_document(doc, problems)
        if not problems:
            try:
                GainSchedule(doc, source=str(path)).check_domain()
            except SurfaceFileError as exc:
                return [str(exc)]
    return [f"{path}: {p}" for p in problems]


class GainSchedule:
    """Gains of one axis read off the surfaces of a ``gimbal-gain-surface/1`` document.

    The consumer's contract (DESIGN.md): clamp (X2, X3) into the grid's trapezoid domain,
    then evaluate; a polynomial is never extrapolated.
    """

    def __init__(self, doc: dict, source: str = "<document>"):
        problems: list[str] = []
        parsed = _parse_document(doc, problems)
        if problems:
            raise SurfaceFileError(f"{source}: {problems[0]}" + (f" (and {len(problems) - 1} more)"
                                                                 if len(problems) > 1 else ""))
        self.document = doc
        self.source = source
        self.x3_levels, self.x2_halfwidth, self._gains = parsed
        self._levels = [float(v) for v in self.x3_levels]       # the per-sample path in floats
        self._halfwidths = [float(v) for v in self.x2_halfwidth]
        self.axis = doc["axis"]
        self.x_empty = np.array(doc["plant"]["x_empty"], dtype=float)
        self.damping = float(doc["plant"]["damping"])
        self.torque_limit = float(doc["plant"]["torque_limit"])

    @classmethod
    def load(cls, path) -> "GainSchedule":
        """Read and validate a surface file; raises :class:`SurfaceFileError` naming the field."""
        doc, problems = _read(path)
        if problems:
            raise SurfaceFileError(f"{path}: {problems[0]}")
        return cls(doc, source=str(path))

    def check_domain(self, samples: int = 81) -> None:
        """Raise :class:`SurfaceFileError` if any gain is not finite and >= 0 over the domain."""
        x3 = np.linspace(self.x3_levels[0], self.x3_levels[-1], samples)
        a = np.interp(x3, self.x3_levels, self.x2_halfwidth)
        x2 = np.linspace(-1, 1, samples)[None, :] * a[:, None]
        gains = self.gains_array(x2.ravel(), np.repeat(x3, samples))
        for name, g in zip(("kp", "ki", "kd"), gains):
            if not np.all(np.isfinite(g)) or np.any(g < 0):
                raise SurfaceFileError(f"{self.source}: gains.{name}: negative or non-finite over the domain "
                                       f"(min {np.nanmin(g):.4g})")

    def clamp(self, x2, x3) -> tuple[float, float, bool]:
        """(X2, X3) clamped into the domain, and whether clamping changed them."""
        x2, x3 = float(x2), float(x3)
        if not (math.isfinite(x2) and math.isfinite(x3)):
            raise ValueError(f"GainSchedule.clamp: non-finite input X2 = {x2!r}, X3 = {x3!r}")
        levels, widths = self._levels, self._halfwidths
        x3c = min(max(x3, levels[0]), levels[-1])
        k = min(bisect.bisect_right(levels, x3c), len(levels) - 1) - 1   # levels[k] <= x3c <= levels[k + 1]
        t = (x3c - levels[k]) / (levels[k + 1] - levels[k])
        a = (1.0 - t) * widths[k] + t * widths[k + 1]                       # half-width, linear in X3
        x2c = min(max(x2, -a), a)
        return x2c, x3c, (x2c != x2 or x3c != x3)

    def _evaluate(self, name, x2, x3):
        kind, *rest = self._gains[name]
        if kind == "fixed":
            return np.full(np.shape(x2), rest[0]) if isinstance(x2, np.ndarray) else rest[0]
        (xm, xs, ym, ys), terms = rest
        return evaluate_terms(terms, (x2 - xm) / xs, (x3 - ym) / ys)

    def gains(self, x2, x3) -> tuple[float, float, float]:
        """(kp, ki, kd) at (X2, X3) after clamping into the domain."""
        x2c, x3c, _ = self.clamp(x2, x3)
        return self._gains_at(x2c, x3c)

    def _gains_at(self, x2c: float, x3c: float) -> tuple[float, float, float]:
        return tuple(float(self._evaluate(g, x2c, x3c)) for g in ("kp", "ki", "kd"))

    def gains_array(self, x2, x3) -> np.ndarray:
        """Vectorised :meth:`gains`: array (3, n) for arrays of X2 and X3 (clamped)."""
        x2 = np.asarray(x2, dtype=float).ravel()
        x3 = np.asarray(x3, dtype=float).ravel()
        if not (np.all(np.isfinite(x2)) and np.all(np.isfinite(x3))):
            raise ValueError("GainSchedule.gains_array: non-finite input")
        x3c = np.clip(x3, self.x3_levels[0], self.x3_levels[-1])
        a = np.interp(x3c, self.x3_levels, self.x2_halfwidth)
        x2c = np.clip(x2, -a, a)
        return np.vstack([self._evaluate(g, x2c, x3c) for g in ("kp", "ki", "kd")])


# --------------------------------------------------------------------------------------
# PID with anti-windup (PX4 / ArduPilot style)

class PID:
    """PID on the box tilt with derivative on measurement and anti-windup.

    u = Kp e + I - Kd rate_f,  e = setpoint - theta,  rate_f = low-passed theta' (gyro)

    * The integrator I holds sum(Ki e dt) in torque units, so a change of Ki is bumpless.
    * Conditional integration: while the output is saturated the integrator may shrink but
      not grow; it is also limited to +-``integrator_limit``.
    * The derivative acts on the measured rate (no set-point kick); without a gyro it is
      the filtered difference of theta, zero on the first sample (no derivative kick).
    * A non-finite measurement leaves the state untouched and returns the last safe output.

    Parameters
    ----------
    kp, ki, kd : float
        Gains (N m/rad, N m/(rad s), N m s/rad).
    sample_time : float
        Controller period dt (s).
    d_filter : float
        Time constant of the first-order low-pass on the rate (s); 0 disables it.
    output_limit : float
        Torque limit (N m).
    integrator_limit : float, optional
        Bound of |I| (N m); defaults to ``output_limit``.
    """

    def __init__(self, kp, ki, kd, sample_time, d_filter, output_limit, integrator_limit=None):
        if not (math.isfinite(sample_time) and sample_time > 0):
            raise ValueError(f"PID: sample_time must be > 0, got {sample_time!r}")
        if not (math.isfinite(output_limit) and output_limit > 0):
            raise ValueError(f"PID: output_limit must be > 0, got {output_limit!r}")
        if not (math.isfinite(d_filter) and d_filter >= 0):
            raise ValueError(f"PID: d_filter must be >= 0, got {d_filter!r}")
        self.dt = float(sample_time)
        self.alpha = self.dt / (d_filter + self.dt)
        self.output_limit = float(output_limit)
        self.integrator_limit = float(output_limit if integrator_limit is None else integrator_limit)
        self.kp = self.ki = self.kd = 0.0
        self.set_gains(kp, ki, kd)
        self.reset()

    def set_gains(self, kp, ki, kd) -> None:
        """Change the gains; non-finite or negative gains are refused (ValueError)."""
        for name, v in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PID: {name} must be finite and >= 0, got {v!r}")
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)

    def reset(self, integral: float = 0.0) -> None:
        """Forget the past: integrator (optionally preset, N m), rate filter, last output."""
        self.integral = float(np.clip(integral, -self.integrator_limit, self.integrator_limit))
        self._rate_f = None
        self._last_theta = None
        self.output = 0.0
        self.saturated = False
        self._components = (0.0, self.integral, 0.0)

    @property
    def components(self) -> tuple[float, float, float]:
        """(P, I, D) terms of the last output (N m), for logging and plots."""
        return self._components

    def step(self, theta, theta_dot=None, setpoint: float = 0.0) -> float:
        """One control period: measurement in, torque out."""
        if not math.isfinite(theta) or (theta_dot is not None and not math.isfinite(theta_dot)):
            return self.output
        if theta_dot is None:
            rate = 0.0 if self._last_theta is None else (theta - self._last_theta) / self.dt
            self._last_theta = theta
        else:
            rate = theta_dot
        self._rate_f = rate if self._rate_f is None else self._rate_f + self.alpha * (rate - self._rate_f)
        e = setpoint - theta
        p = self.kp * e
        d = -self.kd * self._rate_f
        limit = self.integrator_limit
        grown = min(max(self.integral + self.ki * e * self.dt, -limit), limit)
        unclamped = p + grown + d
        saturated = abs(unclamped) > self.output_limit
        if saturated and abs(grown) > abs(self.integral):
            grown = self.integral  # conditional integration: may shrink, not grow, while saturated
        self.integral = grown
        u = p + self.integral + d
        self.saturated = abs(u) > self.output_limit
        self.output = min(max(u, -self.output_limit), self.output_limit)
        self._components = (p, self.integral, d)
        return self.output


class SmoothingFilter:
    """First-order low-pass on the estimated X (the paper's smoothing filter, §3.2)."""

    def __init__(self, initial, time_constant, sample_time):
        if not (time_constant > 0 and sample_time > 0):
            raise ValueError("SmoothingFilter: time_constant and sample_time must be > 0")
        self.alpha = sample_time / (time_constant + sample_time)
        self.value = np.array(initial, dtype=float)

    def update(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if np.all(np.isfinite(x)):
            self.value = self.value + self.alpha * (x - self.value)
        return self.value


@dataclass
class ControllerState:
    """What the adaptive controller did at its last step."""

    x_estimate: np.ndarray
    x_filtered: np.ndarray
    gains: tuple[float, float, float]
    clamped: bool
    saturated: bool
    torque: float


class AdaptiveController:
    """The paper's adaptive controller for one axis (Figure 6).

    estimator (null-space form, signed-torque weights) -> smoothing filter -> scheduler
    (clamped into the domain) -> anti-windup PID. The estimator's regressor uses the torque
    applied during the last period (the previous output unless a measured torque is given).
    """

    def __init__(self, schedule: GainSchedule, sample_time: float, d_filter: float | None = None,
                 integrator_limit: float | None = None, refine: bool = True):
        doc = schedule.document
        ctrl = doc.get("controller", {})
        self.schedule = schedule
        self.refine = refine
        self._weight_factors = _weight_factors(doc)
        self._x_empty = tuple(float(v) for v in schedule.x_empty)
        self.dt = float(sample_time)
        self.filter = SmoothingFilter(schedule.x_empty, doc["estimator"]["smoothing_time_constant"], self.dt)
        gains = schedule.gains(schedule.x_empty[1], schedule.x_empty[2])
        self.pid = PID(*gains, sample_time=self.dt,
                       d_filter=float(ctrl.get("d_filter", 0.01) if d_filter is None else d_filter),
                       output_limit=schedule.torque_limit,
                       integrator_limit=ctrl.get("integrator_limit") if integrator_limit is None else integrator_limit)
        self.state = ControllerState(schedule.x_empty.copy(), self.filter.value.copy(), gains, False, False, 0.0)

    @classmethod
    def from_json(cls, path, sample_time: float, **kwargs) -> "AdaptiveController":
        return cls(GainSchedule.load(path), sample_time, **kwargs)

    def reset(self) -> None:
        self.filter.value = self.schedule.x_empty.copy()
        self.pid.reset()
        self.state = ControllerState(self.schedule.x_empty.copy(), self.filter.value.copy(),
                                     self.schedule.gains(*self.schedule.x_empty[1:]), False, False, 0.0)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None) -> float:
        """One period: IMU angle, rate and acceleration and encoder rate in, torque out (N m)."""
        applied = self.pid.output if torque is None or not math.isfinite(torque) else float(torque)
        sensors_ok = all(math.isfinite(v) for v in (theta, theta_dot, theta_ddot, alpha_dot))
        if sensors_ok:
            n = regressor(theta, applied, alpha_dot, self.schedule.damping, ops=MATH_OPS)
            w = _weights(self._weight_factors, theta, applied) if self.refine else None
            x_est = estimate(self._x_empty, n, theta_ddot, w)
            x_f = self.filter.update(x_est)
            x2c, x3c, clamped = self.schedule.clamp(x_f[1], x_f[2])
            gains = self.schedule._gains_at(x2c, x3c)
            self.pid.set_gains(*gains)
        else:
            x_est, x_f, gains, clamped = self.state.x_estimate, self.filter.value, self.state.gains, self.state.clamped
        u = self.pid.step(theta, theta_dot)
        self.state = ControllerState(np.array(x_est), np.array(x_f), gains, clamped, self.pid.saturated, u)
        return u


def estimate_batch(x_empty, n, theta_ddot, w=None) -> np.ndarray:
    """:func:`estimate` over many samples at once: ``n`` (k, 3), ``theta_ddot`` (k,), ``w``
    (k, 3) or None; returns (k, 3). Same formulas, vectorised (the estimator is memoryless)."""
    x_empty = np.asarray(x_empty, dtype=float)
    n = np.atleast_2d(np.asarray(n, dtype=float))
    acc = np.asarray(theta_ddot, dtype=float).ravel()
    ok = np.all(np.isfinite(n), axis=1) & np.isfinite(acc)
    n = np.where(ok[:, None], n, 0.0)
    e = np.where(ok, acc - n @ x_empty, 0.0)
    nn = np.sum(n * n, axis=1)
    direction, denominator = n, nn  # least squares: dX = N e / (N^T N)
    if w is not None:
        w = np.asarray(w, dtype=float)
        wn = np.sum(w * n, axis=1)
        norm2 = np.sum((w + n) ** 2, axis=1) + np.sum(w * w, axis=1)
        refine = np.abs(wn) > 1e-12 * norm2  # else least squares
        direction = np.where(refine[:, None], w, n)
        denominator = np.where(refine, wn, nn)
        ok &= np.all(np.isfinite(w), axis=1)
    scale = np.divide(e, denominator, out=np.zeros_like(e), where=ok & (denominator != 0))
    return x_empty + direction * scale[:, None]
