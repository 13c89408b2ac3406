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

import codecs
import copy
import json
import math
from pathlib import Path

import numpy as np

from .contract import AXES, GAIN_NAMES, MAX_DEGREE, SCHEMA_ID, SCHEMA_IDS, UNITS
from .domain import Domain
from .estimator import weight_factors
from .fields import MAX_DEPTH, MAX_LEVELS, MAX_POINTS, _finite, _integral, _number, _parse_table, _section
from .identifier import IdentifierSettings
from .models import COORDINATES, Fixed, Poly, Table
from .motion import MotionLimits, NoMotionLimits, parse_motion_limits
from .terms import poly_terms

__all__ = ["SCHEMA_ID", "GAIN_NAMES", "AXES", "SurfaceFileError", "GainSchedule", "MotionLimits", "check_document",
           "check_file", "read_document", "read_bytes", "loads_document", "shown", "NoMotionLimits"]

SOURCES = ("design", "paper")


def shown(text) -> str:
    """``text`` (a path, a key) as one printable line: every character that is not printable
    (a newline, a control character, an undecodable byte of a file name) written as its escape."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class SurfaceFileError(ValueError):
    """A surface file is not valid; the message (one printable line) names the file and the field."""

    def __init__(self, message: str):
        super().__init__(shown(message))


def _parse_domain(doc, problems, version):
    dom = _section(doc, "domain", problems)
    if dom is None:
        return None
    x3, x2h, n = dom.get("x3"), dom.get("x2_halfwidth"), dom.get("x2_points")
    if isinstance(x3, list) and len(x3) > MAX_LEVELS:
        problems.append(f"domain.x3: {len(x3)} levels, more than the {MAX_LEVELS} a surface file may have")
        return None
    if not (isinstance(x3, list) and len(x3) >= 2 and all(_finite(v) and v > 0 for v in x3)):
        problems.append("domain.x3: expected at least two finite positive levels")
        return None
    if any(b <= a for a, b in zip(x3, x3[1:])):
        problems.append("domain.x3: levels must be strictly ascending")
        return None
    if isinstance(x2h, list) and len(x2h) != len(x3):
        problems.append(f"domain.x2_halfwidth: {len(x2h)} values for {len(x3)} levels of domain.x3")
        return None
    if not (isinstance(x2h, list) and all(_finite(v) and v > 0 for v in x2h)):
        problems.append("domain.x2_halfwidth: expected finite positive half-widths")
        return None
    if not (_integral(n) and 2 <= n <= MAX_POINTS):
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
        mean = _number(part, "mean", f"{where}.{axis}", problems)
        std = _number(part, "std", f"{where}.{axis}", problems, positive=True)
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
        if not (isinstance(t, list) and len(t) == 3 and all(_integral(p) and p >= 0 for p in t[:2])):
            problems.append(f"{where}.terms[{k}]: expected [i, j, c] with integer powers >= 0")
            return None
        if not _finite(t[2]):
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
        value = _number(entry, "fixed", where, problems, minimum=0)
        return None if value is None else Fixed(value)
    if "model" not in entry:
        problems.append(f"{where}.model: missing (and no 'fixed' value)")
        return None
    coord = _parse_coordinate(where, entry, problems, version)
    if coord is None:
        return None
    if table:
        return _parse_table(where, entry, problems, coord, domain)
    return _parse_poly(where, entry, problems, coord)


def _parse_gains(doc, problems, version, domain):
    gains = _section(doc, "gains", problems)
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


def _triple(section, key, where, problems, check=_finite, what="finite numbers"):
    v = section.get(key)
    if not (isinstance(v, list) and len(v) == 3 and all(check(x) for x in v)):
        problems.append(f"{where}.{key}: expected three {what}, got {v!r}")
        return None
    return tuple(float(x) for x in v)


def _parse_plant(doc, problems, version):
    plant = _section(doc, "plant", problems)
    if plant is None:
        return None
    xe = _triple(plant, "x_empty", "plant", problems)
    damping = _number(plant, "damping", "plant", problems, minimum=0)
    limit = _number(plant, "torque_limit", "plant", problems, positive=True)
    if version >= 2:  # the pivot above the robot's axis: the identifying estimator's regressor
        pivot = _number(plant, "pivot_height", "plant", problems)
        gravity = _number(plant, "gravity", "plant", problems, positive=True)
    else:
        pivot = gravity = math.nan
    # the current loop's first-order lag: the torque that acted when it is not measured (0: the command)
    lag = _number(plant, "torque_lag", "plant", problems, minimum=0) if version >= 5 else 0.0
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
    values = (_number(ident, "memory", where, problems, positive=True),
              _number(ident, "filter", where, problems, positive=True),
              _triple(ident, "prior_std", where, problems, lambda v: _finite(v) and v > 0, "positive numbers"),
              _number(ident, "noise", where, problems, positive=True),
              _number(ident, "x1_max", where, problems),
              _number(ident, "x3_min", where, problems, positive=True),
              _number(ident, "change_window", where, problems, positive=True),
              _number(ident, "change_threshold", where, problems, positive=True))
    return None if None in values else IdentifierSettings(*values)


def _parse_estimator(doc, problems, version):
    est = _section(doc, "estimator", problems)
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
        if not (isinstance(pair, list) and len(pair) == 2 and all(_finite(v) for v in pair) and pair[1] > 0):
            problems.append(f"estimator.weights.{key}: expected [c, T_scale] with T_scale > 0, got {pair!r}")
            ok = False
    ok &= _number(w, "w2_cos_factor", "estimator.weights", problems) is not None
    tau = _number(est, "smoothing_time_constant", "estimator", problems, positive=True)
    return (weight_factors(est), tau, ident or None) if ok and tau is not None and ident is not None else None


def _parse_controller(doc, problems, version):
    ctrl = _section(doc, "controller", problems)
    if ctrl is None:
        return None
    sample_time = _number(ctrl, "sample_time", "controller", problems, positive=True)
    delay = _number(ctrl, "loop_delay", "controller", problems, minimum=0)
    d_filter = _number(ctrl, "d_filter", "controller", problems, minimum=0)
    limit = _number(ctrl, "integrator_limit", "controller", problems, positive=True)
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
        if not (isinstance(b, list) and len(b) == 2 and all(_finite(v) for v in b) and 0 <= b[0] <= b[1]):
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
    limits = parse_motion_limits(doc, problems, version, domain)
    return None if problems or None in parts else (*parts, limits)


_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"), (codecs.BOM_UTF8, "UTF-8"),
         (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))
_ENCODING = "a surface file is UTF-8 without a byte-order mark"


class _Refused(ValueError):
    """What the JSON reader's hooks refuse (a number, a constant)."""


class _Repeated(dict):
    """An object of the document that had a key twice (``repeated``); refused after parsing."""

    repeated = ""


def _literal(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:12]}...{text[-4:]} ({len(text)} characters)"


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Refused(f"the number {_literal(text)} is beyond the range of a double")
    return value


def _int(text: str) -> int:
    if not math.isfinite(float(text)):  # float() reads any number of digits; int() stops at 4300
        raise _Refused(f"the integer {_literal(text)} is beyond the range of a double")
    return int(text)                   # at most 309 digits here


def _constant(name: str):
    raise _Refused(f"{name} is not a number JSON allows (a surface file holds finite numbers only)")


def _object(pairs):
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                break
            seen.add(key)
        obj = _Repeated(obj)
        obj.repeated = key
    return obj


def _repeated_key(doc) -> str | None:
    """What the first object (in document order) that had a key twice had twice, and where; None if none."""
    stack = [(doc, "the top level")]
    while stack:
        value, where = stack.pop()
        if isinstance(value, _Repeated):
            return f"key {value.repeated!r} twice in {where} (a key may appear once in an object)"
        if isinstance(value, dict):
            prefix = "" if where == "the top level" else f"{where}."
            stack += [(v, f"{prefix}{k}") for k, v in reversed(value.items()) if isinstance(v, (dict, list))]
        elif isinstance(value, list):
            stack += [(v, f"{where}[{k}]") for k, v in reversed(list(enumerate(value))) if isinstance(v, (dict, list))]
    return None


def read_bytes(path) -> bytes:
    """The bytes of a surface file; :class:`SurfaceFileError` (one line) if it cannot be read."""
    path = Path(path)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise SurfaceFileError(f"{path}: cannot read: {exc.strerror or exc}") from None


def loads_document(data: bytes | str, source: str = "<document>") -> object:
    """The JSON value of a surface file's bytes (a str: its UTF-8), read as every consumer reads
    it: UTF-8 without a byte-order mark, strict JSON, every number a finite double, no key twice in
    one object. :class:`SurfaceFileError` naming ``source`` and the problem otherwise."""
    data = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else bytes(data)
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise SurfaceFileError(f"{source}: starts with a {name} byte-order mark; {_ENCODING}")
    if b"\0" in data:
        raise SurfaceFileError(f"{source}: a NUL byte at offset {data.index(0)} (UTF-16 or UTF-32?); {_ENCODING}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SurfaceFileError(f"{source}: not UTF-8: byte 0x{data[exc.start]:02x} at offset {exc.start} "
                               f"({exc.reason}); {_ENCODING}") from None
    try:
        doc = json.loads(text, object_pairs_hook=_object, parse_float=_float, parse_int=_int,
                         parse_constant=_constant)
    except json.JSONDecodeError as exc:
        raise SurfaceFileError(f"{source}: not JSON: {exc}") from None
    except _Refused as exc:
        raise SurfaceFileError(f"{source}: not a surface file's JSON: {exc}") from None
    except RecursionError:
        raise SurfaceFileError(f"{source}: objects and arrays nested deeper than the JSON reader goes; a surface "
                               f"file nests them at most {MAX_DEPTH} deep") from None
    repeated = _repeated_key(doc)
    if repeated:
        raise SurfaceFileError(f"{source}: {repeated}")
    return doc


def read_document(path) -> dict:
    """The JSON value of a surface file (:func:`loads_document` of its bytes); :class:`SurfaceFileError`
    if it cannot be read or is not a surface file's JSON."""
    return loads_document(read_bytes(path), str(path))


_ATOMS = (str, int, float, bool, type(None))


def _copied(doc, source: str):
    """A copy of a document (its objects and arrays new, without recursion), refused by
    :class:`SurfaceFileError` if they nest deeper than :data:`MAX_DEPTH`."""
    holder = [None]
    stack = [(doc, holder, 0, 1, None)]  # (value, its container, its key there, its depth, top-level key)
    while stack:
        value, parent, key, depth, top = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > MAX_DEPTH:
                where = "the document" if top is None else shown(top)
                raise SurfaceFileError(f"{source}: objects and arrays nested more than {MAX_DEPTH} deep in {where}; "
                                       f"a surface file nests them at most {MAX_DEPTH} deep")
            if isinstance(value, dict):
                new = dict.fromkeys(value)
                items = value.items()
            else:
                new = [None] * len(value)
                items = enumerate(value)
            for k, v in items:
                if type(v) in _ATOMS:
                    new[k] = v
                else:
                    stack.append((v, new, k, depth + 1, k if top is None else top))
            parent[key] = new
        else:
            parent[key] = copy.deepcopy(value)
    return holder[0]


def check_document(doc, source: str = "<document>") -> list[str]:
    """Every problem of a surface document, one line each (``"<source>: <field>: <problem>"``):
    the parser's, or else the domain check's; [] for a document the runtime accepts."""
    source = shown(source)
    try:
        doc = _copied(doc, source)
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
# The gain bounds over the whole domain, proven
#
# A fixed gain is its value. A lookup table is bilinear in (u, t) on each cell between two
# levels and two of its columns, so its extremes over the domain are its nodes: exact. A polyIJ
# is bounded by branch and bound on the cells between levels: a box of a cell, u = X2 / a(X3) in
# [u0, u1] and t in [t0, t1] of the way between the levels (:func:`_cell_points`: these
# squares cover the domain exactly), lies inside the box of normalised (x, y) that interval
# arithmetic gives for it (a(X3) between its values at t0 and t1, s(X3) monotone in X3), and the
# polynomial's Bernstein coefficients on that (x, y) box enclose its values there (the range of a
# polynomial lies between its least and greatest Bernstein coefficient). A box whose enclosure
# lies inside the bounds is proven; of the others, the values at their corners and centres (points
# of the domain) are evaluated as the runtime evaluates them, and one outside the bounds or not
# finite refuses the document; the rest are halved in u and in t and tried again, the enclosure
# closing in quadratically on the values as the boxes shrink. What is not proven within
# PROOF_ROUNDS halvings or PROOF_BOXES boxes at once is refused as not proven.

PROOF_ROUNDING = 2.0 ** -40
"""The rounding allowance of a computed Bernstein coefficient, relative to the same computation on
the absolute values of every factor (the coefficients, the powers of the intervals' ends and
widths): each coefficient is three sums of at most 10 products of factors rounded a few times,
some 40 units of rounding (2^-53) at most by the usual a-priori bound (4 measured against exact
rational arithmetic); this is 8192 units."""
PROOF_WIDEN = 2.0 ** -48
"""Each interval of normalised x and y is widened by this much of its size (16 units of rounding),
so it holds every x and y the runtime computes with rounding for a point of the box."""
PROOF_ROUNDS = 30
"""Halvings of a cell's box at most: 2^-30 of a cell is below what the coordinates resolve."""
PROOF_BOXES = 4096
"""Boxes tried at once at most (memory: some 10 KB each)."""

_BINOMIALS = np.array([[math.comb(n, k) for k in range(MAX_DEGREE + 1)] for n in range(MAX_DEGREE + 1)],
                      dtype=float)


def _bernstein(lo, hi, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, n + 1, n + 1) matrices T: T @ a are the Bernstein coefficients of degree n on [lo, hi]
    (arrays of N intervals) of the polynomial sum a_i z^i; and the same product on the factors'
    absolute values (what T's rounding is relative to)."""
    k = np.arange(n + 1)
    rows, cols = np.meshgrid(k, k, indexing="ij")
    upper = cols >= rows
    # z = lo + (hi - lo) w: z^i = sum_r C(i, r) lo^(i - r) (hi - lo)^r w^r
    shift = np.where(upper, cols - rows, 0)
    lo_pow, h_pow = lo[:, None] ** k, (hi - lo)[:, None] ** k
    monomial = np.where(upper, _BINOMIALS[cols, rows] * lo_pow[:, shift] * h_pow[:, rows], 0.0)
    # w^r in Bernstein form of degree n: coefficient C(q, r) / C(n, r) at q >= r
    to_bernstein = np.where(cols <= rows, _BINOMIALS[rows, cols] / _BINOMIALS[n, cols], 0.0)
    return to_bernstein @ monomial, to_bernstein @ np.abs(monomial)


def _cell_points(domain: Domain, k, u, t) -> tuple[np.ndarray, np.ndarray]:
    """(X2, X3) of the cell between levels ``k`` and ``k + 1`` at u = X2 / a(X3) in [-1, 1] and t in
    [0, 1] of the way from level k to k + 1 (arrays, broadcast together): the cells' (u, t) squares
    cover the domain exactly."""
    levels, widths = np.array(domain.x3), np.array(domain.x2_halfwidth)
    k, u, t = np.broadcast_arrays(np.asarray(k, dtype=int), np.asarray(u, dtype=float), np.asarray(t, dtype=float))
    x3 = np.where(t == 1.0, levels[k + 1], levels[k] + t * (levels[k + 1] - levels[k]))
    return u * ((1.0 - t) * widths[k] + t * widths[k + 1]), x3


def _widened(lo, hi):
    pad = PROOF_WIDEN * (np.abs(lo) + np.abs(hi)) + 1e-300
    return lo - pad, hi + pad


def _bounds_text(name: str, bounds) -> str:
    return f"the design's gain bounds controller.gain_bounds.{name} = [{bounds[0]:g}, {bounds[1]:g}]"


def _value_problem(name: str, v: float, x2: float, x3: float, bounds, where: str = "") -> str:
    if not math.isfinite(v):
        return (f"gains.{name}{where}: {v!r} at X2 = {x2:.4g}, X3 = {x3:.4g} is not a finite number, so not inside "
                f"{_bounds_text(name, bounds)}")
    return f"gains.{name}{where}: {v:.4g} at X2 = {x2:.4g}, X3 = {x3:.4g} is outside {_bounds_text(name, bounds)}"


def _table_problem(name: str, table: Table, bounds) -> str | None:
    """The node of a lookup table outside the bounds (exact: a bilinear cell's extremes are its corners)."""
    values = table._grid
    lo, hi = bounds
    excess = np.maximum(lo - values, values - hi)
    if not np.any(excess > 0):
        return None
    k, i = np.unravel_index(int(np.argmax(excess)), values.shape)
    u = np.linspace(-1.0, 1.0, table.n)[i]
    return _value_problem(name, float(values[k, i]), float(u * table.x2_halfwidth[k]), table.x3[k], bounds,
                          f".values[{k}][{i}]")


def _poly_problem(name: str, poly: Poly, domain: Domain, bounds) -> str | None:
    """Branch and bound (above) of a polyIJ over the domain: None if proven inside the bounds."""
    lo, hi = bounds
    xm, xs, ym, ys = poly.norm
    dx, dy = poly._degrees
    c = np.zeros((dx + 1, dy + 1))
    for i, j, v in poly.terms:
        c[i, j] = v
    levels, widths = np.array(domain.x3), np.array(domain.x2_halfwidth)
    k = np.arange(len(levels) - 1)
    u0, u1, t0, t1 = -np.ones(len(k)), np.ones(len(k)), np.zeros(len(k)), np.ones(len(k))
    with np.errstate(all="ignore"):
        for _ in range(PROOF_ROUNDS):
            step = levels[k + 1] - levels[k]
            x3a, x3b = levels[k] + t0 * step, np.where(t1 == 1.0, levels[k + 1], levels[k] + t1 * step)
            a0, a1 = (1.0 - t0) * widths[k] + t0 * widths[k + 1], (1.0 - t1) * widths[k] + t1 * widths[k + 1]
            amin, amax = np.minimum(a0, a1), np.maximum(a0, a1)
            x2a, x2b = np.minimum(u0 * amin, u0 * amax), np.maximum(u1 * amin, u1 * amax)  # a > 0
            xa, xb = _widened((x2a - xm) / xs, (x2b - xm) / xs)
            sa, sb = (x3a, x3b) if poly.coordinate == "x3" else (1.0 / x3b, 1.0 / x3a)
            ya, yb = _widened((sa - ym) / ys, (sb - ym) / ys)
            (tx, tx_abs), (ty, ty_abs) = _bernstein(xa, xb, dx), _bernstein(ya, yb, dy)
            coef = tx @ c @ ty.transpose(0, 2, 1)
            slack = PROOF_ROUNDING * (tx_abs @ np.abs(c) @ ty_abs.transpose(0, 2, 1))
            proven = ((coef - slack).min(axis=(1, 2)) >= lo) & ((coef + slack).max(axis=(1, 2)) <= hi)
            if proven.all():
                return None
            k, u0, u1, t0, t1 = (v[~proven] for v in (k, u0, u1, t0, t1))
            um, tm = 0.5 * (u0 + u1), 0.5 * (t0 + t1)
            x2, x3 = _cell_points(domain, k[:, None, None], np.stack([u0, um, u1], axis=1)[:, :, None],
                                        np.stack([t0, tm, t1], axis=1)[:, None, :])
            v = np.asarray(poly(x2, x3), dtype=float)
            excess = np.where(np.isfinite(v), np.maximum(lo - v, v - hi), np.inf)
            if np.any(excess > 0):
                j = int(np.argmax(excess))
                return _value_problem(name, float(v.flat[j]), float(x2.flat[j]), float(x3.flat[j]), bounds)
            if 4 * len(k) > PROOF_BOXES:
                break
            k = np.tile(k, 4)
            u0, u1 = np.concatenate([u0, um, u0, um]), np.concatenate([um, u1, um, u1])
            t0, t1 = np.concatenate([t0, t0, tm, tm]), np.concatenate([tm, tm, t1, t1])
    margin = np.minimum(v - lo, hi - v)[:, 1, 1]
    j = int(np.argmin(margin))
    return (f"gains.{name}: not proven inside {_bounds_text(name, bounds)}: at X2 = {x2[j, 1, 1]:.4g}, "
            f"X3 = {x3[j, 1, 1]:.4g} it is {v[j, 1, 1]:.6g}, within {margin[j]:.3g} of a bound, closer than the "
            f"proof resolves ({PROOF_BOXES} boxes, {PROOF_ROUNDS} halvings)")


def _check_gain(name: str, model, domain: Domain, bounds) -> str | None:
    """Why a gain model leaves (or is not proven inside) its bounds somewhere in the domain, or None."""
    if isinstance(model, Fixed):
        if bounds[0] <= model.value <= bounds[1]:
            return None
        return f"gains.{name}.fixed: {model.value:.4g} is outside {_bounds_text(name, bounds)}"
    if isinstance(model, Table):
        return _table_problem(name, model, bounds)
    return _poly_problem(name, model, domain, bounds)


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
    motion_limits (:class:`MotionLimits`; None where the document has none)
    """

    def __init__(self, doc: dict, source: str = "<document>"):
        source = shown(source)
        doc = _copied(doc, source)  # later changes to the caller's dict cannot bypass these checks
        problems: list[str] = []
        parsed = _parse_document(doc, problems)
        if problems:
            raise SurfaceFileError(f"{source}: {problems[0]}" + (f" (and {len(problems) - 1} more)"
                                                                 if len(problems) > 1 else ""))
        self.document, self.source, self.axis = doc, source, doc["axis"]
        self.domain, self._gains, plant, estimator, controller, self.motion_limits = parsed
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
            problem = _check_gain(name, model, self.domain, bounds)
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
        (never extrapolated). Raises :class:`NoMotionLimits` for a document without limits and
        ValueError for a non-finite input."""
        ml = self._limits()
        x2c, x3c, _, k, a = self.domain.place(x2, x3)
        return ml.at(x2c, x3c, k, a)

    def _limits(self) -> MotionLimits:
        if self.motion_limits is None:
            raise NoMotionLimits(f"{self.source}: no motion_limits (schema version {self.version}, source "
                                 f"{self.document['source']!r}); design surfaces of version 4 carry them")
        return self.motion_limits

    def motion_limit_array(self, x2, x3) -> np.ndarray:
        """Vectorised :meth:`motion_limit` (clamped)."""
        ml = self._limits()
        x2c, x3c, _ = self.domain.clamp_array(np.ravel(x2), np.ravel(x3))
        return np.clip(np.broadcast_to(ml.table(x2c, x3c), x2c.shape), ml.fastest, ml.slowest)
