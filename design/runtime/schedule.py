"""Surface documents (``surfaces/<axis>.json``, schema ``surfaces/schema.json``) and the gain
scheduler that reads them.

:class:`GainSchedule` parses and checks a document completely before it is used: every
field the runtime reads is required, and a document whose gains leave the design's gain
bounds (or are not finite) anywhere in the domain is refused; the bounds are proven over the
whole domain, not sampled (:func:`_check_gain`). After loading, evaluating gains never raises
for a finite input: (X2, X3) is clamped into the domain and never extrapolated.

A surface file is read one way for every consumer (:func:`read_document`: ``check``,
:meth:`GainSchedule.load`, ``AdaptiveController.from_json`` and the C headers): UTF-8 without a
byte-order mark, strict JSON (no NaN or Infinity, every number a finite double, no key twice in
one object), nested at most :data:`MAX_DEPTH` deep.
"""

from __future__ import annotations

import math

import numpy as np

from .bounds import check_gain
from .contract import AXES, GAIN_NAMES, SCHEMA_ID, SCHEMA_IDS, UNITS
from .domain import Domain
from .estimator import weight_factors
from .fields import MAX_LEVELS, MAX_POINTS, finite_number, integral_number, read_number, read_section, read_table
from .identifier import IdentifierSettings
from .models import COORDINATES, Fixed, Poly
from .motion import MotionLimits, NoMotionLimits, NoSafeMotion, StairLimits, parse_motion_limits, parse_stair_limits
from .reading import SurfaceFileError, copied, loads_document, read_bytes, read_document, shown
from .terms import poly_terms

__all__ = ["SCHEMA_ID", "GAIN_NAMES", "AXES", "SurfaceFileError", "GainSchedule", "MotionLimits", "check_document",
           "check_file", "read_document", "read_bytes", "loads_document", "shown", "NoMotionLimits",
           "NoSafeMotion", "StairLimits"]

SOURCES = ("design", "paper")


def _parse_domain(doc, problems, version):
    dom = read_section(doc, "domain", problems)
    if dom is None:
        return None
    x3, x2h, n = dom.get("x3"), dom.get("x2_halfwidth"), dom.get("x2_points")
    if isinstance(x3, list) and len(x3) > MAX_LEVELS:
        problems.append(f"domain.x3: {len(x3)} levels, more than the {MAX_LEVELS} a surface file may have")
        return None
    if not (isinstance(x3, list) and len(x3) >= 2 and all(finite_number(v) and v > 0 for v in x3)):
        problems.append("domain.x3: expected at least two finite positive levels")
        return None
    if any(b <= a for a, b in zip(x3, x3[1:])):
        problems.append("domain.x3: levels must be strictly ascending")
        return None
    if isinstance(x2h, list) and len(x2h) != len(x3):
        problems.append(f"domain.x2_halfwidth: {len(x2h)} values for {len(x3)} levels of domain.x3")
        return None
    if not (isinstance(x2h, list) and all(finite_number(v) and v > 0 for v in x2h)):
        problems.append("domain.x2_halfwidth: expected finite positive half-widths")
        return None
    if not (integral_number(n) and 2 <= n <= MAX_POINTS):
        problems.append(f"domain.x2_points: expected an integer from 2 to {MAX_POINTS}, got {n!r}")
        return None
    return Domain(x3, x2h, int(n))


def _parse_coordinate(where, entry, problems, version):
    """The scheduling coordinate: required from version 3 on; X3 before (the paper's)."""
    if version < 3:
        return "x3"
    coord = entry.get("coordinate")
    if coord not in COORDINATES:
        problems.append(f"{where}.coordinate: expected one of {COORDINATES}, got {coord!r}")
        return None
    return coord


def _parse_poly(where, entry, problems, coord):
    model = entry.get("model")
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
        mean = read_number(part, "mean", f"{where}.{axis}", problems)
        std = read_number(part, "std", f"{where}.{axis}", problems, positive=True)
        if mean is None or std is None:
            return None
        norm += [mean, std]
    terms = entry.get("terms")
    if not isinstance(terms, list):
        problems.append(f"{where}.terms: expected a list of [i, j, c]")
        return None
    if len(terms) != len(powers):
        problems.append(f"{where}.terms: {len(terms)} terms, model {model} has {len(powers)} {powers}")
        return None
    parsed = []
    for k, t in enumerate(terms):
        if not (isinstance(t, list) and len(t) == 3 and all(integral_number(p) and p >= 0 for p in t[:2])):
            problems.append(f"{where}.terms[{k}]: expected [i, j, c] with integer powers >= 0")
            return None
        if not finite_number(t[2]):
            problems.append(f"{where}.terms[{k}]: coefficient must be a finite number, got {t[2]!r}")
            return None
        parsed.append((int(t[0]), int(t[1]), float(t[2])))
    if sorted((i, j) for i, j, _ in parsed) != sorted(powers) or len(parsed) != len(powers):
        problems.append(f"{where}.terms: powers do not match model {model} "
                        f"(expected {len(powers)} terms {powers})")
        return None
    return Poly(tuple(norm), tuple(parsed), coord)


_FIXED_KEYS, _POLY_KEYS, _TABLE_KEYS = {"fixed"}, {"model", "x", "y", "terms"}, {"model", "values"}


def _parse_gain(gain: str, entry, problems, version, domain):
    where = f"gains.{gain}"
    if not isinstance(entry, dict):
        problems.append(f"{where}: expected an object")
        return None
    keys = set(entry)
    if "fixed" in keys and keys & _POLY_KEYS:
        problems.append(f"{where}.fixed: given together with a model; a gain is one or the other")
        return None
    table = entry.get("model") == "lut" and version >= 3
    coord = {"coordinate"} if version >= 3 else set()
    allowed = _FIXED_KEYS if "fixed" in keys else (_TABLE_KEYS if table else _POLY_KEYS) | coord
    extra = sorted(keys - allowed)
    if extra:
        forms = "{fixed}, {model, coordinate, x, y, terms} or {model: 'lut', coordinate, values}" if version >= 3 \
            else "{fixed} or {model, x, y, terms}"
        problems.append(f"{where}.{extra[0]}: unknown key (a gain is {forms})")
        return None
    if "fixed" in entry:
        value = read_number(entry, "fixed", where, problems, minimum=0)
        return None if value is None else Fixed(value)
    if "model" not in entry:
        problems.append(f"{where}.model: missing (and no 'fixed' value)")
        return None
    coord = _parse_coordinate(where, entry, problems, version)
    if coord is None:
        return None
    if table:
        return read_table(where, entry, problems, coord, domain)
    return _parse_poly(where, entry, problems, coord)


def _parse_gains(doc, problems, version, domain):
    gains = read_section(doc, "gains", problems)
    if gains is None:
        return None
    for extra in sorted(set(gains) - set(GAIN_NAMES)):
        problems.append(f"gains.{extra}: unknown gain")
    parsed = []
    for g in GAIN_NAMES:
        if g not in gains:
            problems.append(f"gains.{g}: missing")
            parsed.append(None)
        else:
            parsed.append(_parse_gain(g, gains[g], problems, version, domain))
    return None if None in parsed else tuple(parsed)


def _triple(section, key, where, problems, check=finite_number, what="finite numbers"):
    v = section.get(key)
    if not (isinstance(v, list) and len(v) == 3 and all(check(x) for x in v)):
        problems.append(f"{where}.{key}: expected three {what}, got {v!r}")
        return None
    return tuple(float(x) for x in v)


def _parse_plant(doc, problems, version):
    plant = read_section(doc, "plant", problems)
    if plant is None:
        return None
    xe = _triple(plant, "x_empty", "plant", problems)
    damping = read_number(plant, "damping", "plant", problems, minimum=0)
    limit = read_number(plant, "torque_limit", "plant", problems, positive=True)
    if version >= 2:  # the pivot above the robot's axis: the identifying estimator's regressor
        pivot = read_number(plant, "pivot_height", "plant", problems)
        gravity = read_number(plant, "gravity", "plant", problems, positive=True)
    else:
        pivot = gravity = math.nan
    # the current loop's first-order lag: the torque that acted when it is not measured (0: the command)
    lag = read_number(plant, "torque_lag", "plant", problems, minimum=0) if version >= 5 else 0.0
    if None in (xe, damping, limit, pivot, gravity, lag):
        return None
    return xe, damping, limit, pivot, gravity, lag


def _parse_identifying(est, problems):
    ident = est.get("identifying")
    where = "estimator.identifying"
    if not isinstance(ident, dict):
        problems.append(f"{where}: missing (expected {{memory, filter, prior_std, noise, x1_max, x3_min, "
                        "change_window, change_threshold}})")
        return None
    values = (read_number(ident, "memory", where, problems, positive=True),
              read_number(ident, "filter", where, problems, positive=True),
              _triple(ident, "prior_std", where, problems, lambda v: finite_number(v) and v > 0, "positive numbers"),
              read_number(ident, "noise", where, problems, positive=True),
              read_number(ident, "x1_max", where, problems),
              read_number(ident, "x3_min", where, problems, positive=True),
              read_number(ident, "change_window", where, problems, positive=True),
              read_number(ident, "change_threshold", where, problems, positive=True))
    return None if None in values else IdentifierSettings(*values)


def _parse_estimator(doc, problems, version):
    est = read_section(doc, "estimator", problems)
    if est is None:
        return None
    ident = _parse_identifying(est, problems) if version >= 2 else ()  # () : the document has no settings
    w = est.get("weights")
    if not isinstance(w, dict):
        problems.append("estimator.weights: missing (expected {w1, w2_cos_factor, w3})")
        return None
    ok = True
    for key in ("w1", "w3"):
        pair = w.get(key)
        if not (isinstance(pair, list) and len(pair) == 2 and all(finite_number(v) for v in pair) and pair[1] > 0):
            problems.append(f"estimator.weights.{key}: expected [c, T_scale] with T_scale > 0, got {pair!r}")
            ok = False
    ok &= read_number(w, "w2_cos_factor", "estimator.weights", problems) is not None
    tau = read_number(est, "smoothing_time_constant", "estimator", problems, positive=True)
    return (weight_factors(est), tau, ident or None) if ok and tau is not None and ident is not None else None


def _parse_controller(doc, problems, version):
    ctrl = read_section(doc, "controller", problems)
    if ctrl is None:
        return None
    sample_time = read_number(ctrl, "sample_time", "controller", problems, positive=True)
    delay = read_number(ctrl, "loop_delay", "controller", problems, minimum=0)
    d_filter = read_number(ctrl, "d_filter", "controller", problems, minimum=0)
    limit = read_number(ctrl, "integrator_limit", "controller", problems, positive=True)
    bounds = ctrl.get("gain_bounds")
    if not isinstance(bounds, dict):
        problems.append("controller.gain_bounds: missing (expected {kp, ki, kd: [lower, upper]})")
        return None
    for extra in sorted(set(bounds) - set(GAIN_NAMES)):
        problems.append(f"controller.gain_bounds.{extra}: unknown gain")
        return None
    parsed = []
    for g in GAIN_NAMES:
        b = bounds.get(g)
        if not (isinstance(b, list) and len(b) == 2 and all(finite_number(v) for v in b) and 0 <= b[0] <= b[1]):
            problems.append(f"controller.gain_bounds.{g}: expected [lower, upper] with 0 <= lower <= upper, got {b!r}")
            return None
        parsed.append((float(b[0]), float(b[1])))
    if None in (sample_time, delay, d_filter, limit):
        return None
    return sample_time, delay, d_filter, limit, tuple(parsed)


def _parse_document(doc, problems: list):
    """(domain, gains, plant, estimator, controller, motion limits or None) of a document, or None
    with ``problems``."""
    if not isinstance(doc, dict):
        problems.append("top level: expected a JSON object")
        return None
    if doc.get("schema") not in SCHEMA_IDS:
        problems.append(f"schema: unknown schema version {doc.get('schema')!r}, expected one of {SCHEMA_IDS}")
        return None
    version = SCHEMA_IDS.index(doc["schema"]) + 1
    if doc.get("axis") not in AXES:
        problems.append(f"axis: must be one of {AXES}, got {doc.get('axis')!r}")
    if doc.get("source") not in SOURCES:
        problems.append(f"source: must be one of {SOURCES}, got {doc.get('source')!r}")
    units = doc.get("units")
    if not isinstance(units, dict) or any(units.get(k) != v for k, v in UNITS.items()):
        problems.append(f"units: expected {UNITS}, got {units!r}")
    domain = _parse_domain(doc, problems, version)
    parts = (domain, _parse_gains(doc, problems, version, domain)) + tuple(
        parse(doc, problems, version) for parse in (_parse_plant, _parse_estimator, _parse_controller))
    limits = parse_motion_limits(doc, problems, version, domain), parse_stair_limits(doc, problems, version, domain)
    return None if problems or None in parts else (*parts, *limits)


def check_document(doc, source: str = "<document>") -> list[str]:
    """Every problem of a surface document, one line each (``"<source>: <field>: <problem>"``):
    the parser's, or else the domain check's; [] for a document the runtime accepts."""
    source = shown(source)
    try:
        doc = copied(doc, source)
    except SurfaceFileError as exc:
        return [str(exc)]
    problems: list[str] = []
    _parse_document(doc, problems)
    if problems:
        return [shown(f"{source}: {p}") for p in problems]
    try:
        GainSchedule(doc, source=source)
    except SurfaceFileError as exc:
        return [str(exc)]
    return []


def check_file(path) -> list[str]:
    """:func:`check_document` of a file (a file that cannot be read or parsed: one line)."""
    try:
        return check_document(read_document(path), str(path))
    except SurfaceFileError as exc:
        return [str(exc)]


# --------------------------------------------------------------------------------------

class GainSchedule:
    """Gains of one axis read off the surfaces of a surface document (any version of :data:`SCHEMA_IDS`).

    The consumer's contract (``surfaces/schema.json``): clamp (X2, X3) into the grid's trapezoid domain,
    then evaluate; a surface is never extrapolated. Every gain is kept inside the design's
    gain bounds (``controller.gain_bounds``); a document that leaves them anywhere in the
    domain is refused at construction.

    Attributes
    ----------
    axis, domain, version (of the schema), x_empty, damping, torque_limit, pivot_height and
    gravity (NaN in a version-1 document), torque_lag (0 before version 5), sample_time and
    loop_delay (the controller period and dead time the surfaces were designed for), d_filter,
    integrator_limit, gain_bounds,
    weight_factors (the paper estimator's), smoothing_time_constant, identifying (the
    identifying estimator's :class:`IdentifierSettings`; None in a version-1 document),
    motion_limits (:class:`MotionLimits`; None where the document has none), stair_limits
    (:class:`StairLimits`; None where it has none)
    """

    def __init__(self, doc: dict, source: str = "<document>"):
        source = shown(source)
        doc = copied(doc, source)  # later changes to the caller's dict cannot bypass these checks
        problems: list[str] = []
        parsed = _parse_document(doc, problems)
        if problems:
            raise SurfaceFileError(f"{source}: {problems[0]}" + (f" (and {len(problems) - 1} more)"
                                                                 if len(problems) > 1 else ""))
        self.document, self.source, self.axis = doc, source, doc["axis"]
        self.domain, self._gains, plant, estimator, controller, self.motion_limits, self.stair_limits = parsed
        self.version = SCHEMA_IDS.index(doc["schema"]) + 1
        self.x_empty = np.array(plant[0])
        self.damping, self.torque_limit, self.pivot_height, self.gravity, self.torque_lag = plant[1:]
        self.weight_factors, self.smoothing_time_constant, self.identifying = estimator
        self.sample_time, self.loop_delay, self.d_filter, self.integrator_limit, self.gain_bounds = controller
        self._check_domain()

    @classmethod
    def load(cls, path) -> "GainSchedule":
        """Read and check a surface file; raises :class:`SurfaceFileError` naming the field."""
        return cls(read_document(path), source=str(path))

    def _check_domain(self) -> None:
        """Refuse gains that are not finite or leave the design's bounds anywhere in the domain,
        proven (:func:`_check_gain`), not sampled."""
        for name, model, bounds in zip(GAIN_NAMES, self._gains, self.gain_bounds):
            problem = check_gain(name, model, self.domain, bounds)
            if problem:
                raise SurfaceFileError(f"{self.source}: {problem}")

    @property
    def x3_levels(self) -> np.ndarray:
        return np.array(self.domain.x3)

    @property
    def x2_halfwidth(self) -> np.ndarray:
        return np.array(self.domain.x2_halfwidth)

    def clamp(self, x2, x3) -> tuple[float, float, bool]:
        """(X2, X3) clamped into the domain, and whether clamping changed them."""
        return self.domain.clamp(x2, x3)

    def lookup(self, x2, x3) -> tuple[tuple[float, float, float], bool]:
        """((kp, ki, kd), clamped): the gains at (X2, X3) after clamping into the domain,
        and whether it clamped. Raises ValueError for a non-finite input."""
        x2c, x3c, clamped, k, a = self.domain.place(x2, x3)
        gains = tuple(min(max(float(f.at(x2c, x3c, k, a)), lo), hi)
                      for f, (lo, hi) in zip(self._gains, self.gain_bounds))
        return gains, clamped

    def gains(self, x2, x3) -> tuple[float, float, float]:
        """(kp, ki, kd) at (X2, X3) after clamping into the domain."""
        return self.lookup(x2, x3)[0]

    def gains_array(self, x2, x3) -> np.ndarray:
        """Vectorised :meth:`gains`: array (3, n) for arrays of X2 and X3 (clamped)."""
        x2c, x3c, _ = self.domain.clamp_array(np.ravel(x2), np.ravel(x3))
        return np.vstack([np.clip(np.broadcast_to(f(x2c, x3c), x2c.shape), lo, hi)
                          for f, (lo, hi) in zip(self._gains, self.gain_bounds)])

    def motion_limit(self, x2, x3) -> float:
        """The shortest platform ramp time (s) to ``motion_limits.tilt_deg`` that keeps the envelope
        for the box at (X2, X3), read off the table after clamping into the domain as the gains are
        (never extrapolated). Raises :class:`NoSafeMotion` where no ramp keeps it inside (the table's
        cell there touches a point in ``motion_limits.infeasible``), :class:`NoMotionLimits` for a
        document without limits and ValueError for a non-finite input."""
        ml = self._limits()
        x2c, x3c, _, k, a = self.domain.place(x2, x3)
        return ml.at(x2c, x3c, k, a)

    def _limits(self) -> MotionLimits:
        if self.motion_limits is None:
            raise NoMotionLimits(f"{self.source}: no motion_limits (schema version {self.version}, source "
                                 f"{self.document['source']!r}); design surfaces of version 4 carry them")
        return self.motion_limits

    def stair_limit(self, x2, x3) -> float:
        """The highest step frequency (Hz) of the stairs (``stair_limits.amplitude_deg``, onto a flight of
        ``stair_limits.tilt_deg``) at which the motor holds the box at (X2, X3) level, read off the table
        after clamping into the domain as the gains are. Raises :class:`NoSafeMotion` where no climb does
        (the table's cell there touches a point in ``stair_limits.infeasible``), :class:`NoMotionLimits`
        for a document without stair limits and ValueError for a non-finite input."""
        sl = self._stairs()
        x2c, x3c, _, k, a = self.domain.place(x2, x3)
        return sl.at(x2c, x3c, k, a)

    def stair_limit_array(self, x2, x3) -> np.ndarray:
        """Vectorised :meth:`stair_limit` (clamped): 0 Hz where there is no safe climb."""
        sl = self._stairs()
        x2c, x3c, _ = self.domain.clamp_array(np.ravel(x2), np.ravel(x3))
        return sl.array(x2c, x3c)

    def _stairs(self) -> StairLimits:
        if self.stair_limits is None:
            raise NoMotionLimits(f"{self.source}: no stair_limits (schema version {self.version}, source "
                                 f"{self.document['source']!r}); design surfaces of version 6 carry them")
        return self.stair_limits

    def motion_limit_array(self, x2, x3) -> np.ndarray:
        """Vectorised :meth:`motion_limit` (clamped): ``inf`` where there is no safe motion (a planner
        that takes the slowest of its limits refuses the motion)."""
        ml = self._limits()
        x2c, x3c, _ = self.domain.clamp_array(np.ravel(x2), np.ravel(x3))
        return ml.array(x2c, x3c)
