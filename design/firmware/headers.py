"""C headers of the surface documents: ``surfaces/<axis>.h`` for the C runtime (``design/runtime/c/``).

``python -m design export-c`` (run by ``make surfaces``) writes, beside each surface file,
a header holding one ``static const gimbal_schedule gimbal_schedule_<name>`` with every
number of the document that the runtime reads: the domain, each gain's model (a fixed
value; a polyIJ's normalisation, coordinate and terms in the document's order, MATLAB's;
a lookup table's coordinate and rows), the gain bounds, the plant, the estimators'
settings, the controller's constants and the motion limits (where the document has them),
with the schema version and the SHA-256 of the JSON it came from. ``<name>`` is the axis
(``pitch``, ``roll``) for the design's surfaces and ``<source>_<axis>`` otherwise
(``paper_pitch``), so every header of the project can be included in one translation unit;
each is meant for one translation unit only (its tables are ``static const``: every file that
includes it gets its own copy).

A document is read and checked as every consumer reads it (:func:`design.runtime.schedule.read_document`,
:class:`design.runtime.schedule.GainSchedule`), so a header only ever holds what the Python runtime
and ``python -m design check`` accept. Numbers are written with Python's shortest round-trip repr,
which a C compiler reads back to the same double. Nothing else from outside reaches the C
unescaped: the label (the file's path) is written into the header's comment with every character
outside :data:`LABEL_CHARACTERS` as ``%XX`` of its UTF-8 bytes (so no ``*/``, ``/*``, ``\\``,
``?``, newline or non-ASCII character can end the comment, splice a line or form a trigraph), and
the strings of the document that the header holds (schema, axis, source, model names) are the
contract's own names, checked again as they are written.
"""

from __future__ import annotations

import hashlib
import math
import re
import string
from pathlib import Path

from ..atomic import atomic_write_text
from ..runtime.contract import GAIN_LABELS, GAIN_NAMES
from ..runtime.reading import SurfaceFileError, loads_document, read_bytes, shown
from ..runtime.schedule import GainSchedule

__all__ = ["c_name", "header_text", "write_header", "plan_headers", "comment_text", "LABEL_CHARACTERS"]

ROOT = Path(__file__).resolve().parents[2]
GAIN_TITLES = GAIN_LABELS
COORDINATES = {"x3": "GIMBAL_X3", "inverse_x3": "GIMBAL_INVERSE_X3"}
PER_LINE = 6
LABEL_CHARACTERS = frozenset(string.ascii_letters + string.digits + " ._-+/=,:;()[]<>@~#")
"""What a header's comment holds as it is; every other character of a label is written as ``%XX``.
None of these can end a C comment or start one (no ``*``), splice a line (no ``\\``) or form a
trigraph (no ``?``); ``%`` itself is escaped, so the label reads back unambiguously."""
_IDENTIFIER = re.compile(r"[a-z_][a-z0-9_]*")
_C_STRING = re.compile(r"[A-Za-z0-9_./-]+")


def comment_text(text: str) -> str:
    """``text`` as a C comment may hold it: the characters of :data:`LABEL_CHARACTERS` as they are,
    every other as ``%XX`` of its UTF-8 bytes (an undecodable byte of a file name: that byte)."""
    out = []
    for ch in str(text):
        if ch in LABEL_CHARACTERS:
            out.append(ch)
            continue
        try:
            raw = ch.encode("utf-8", "surrogateescape")
        except UnicodeEncodeError:
            raw = ch.encode("utf-8", "surrogatepass")
        out.extend(f"%{b:02X}" for b in raw)
    return "".join(out)


def _c_string(text: str) -> str:
    """A string of the document as a C string literal: only the contract's names get here."""
    if not (isinstance(text, str) and _C_STRING.fullmatch(text)):
        raise ValueError(f"{text!r} is not a name a header may hold")
    return f'"{text}"'


def c_name(doc: dict) -> str:
    """The C name of a document's schedule: its axis, prefixed by its source unless that is the design."""
    return doc["axis"] if doc["source"] == "design" else f"{doc['source']}_{doc['axis']}"


def _num(v) -> str:
    v = float(v)
    if not math.isfinite(v):  # the parser refuses these; a header never spells inf or nan
        raise ValueError(f"{v!r} is not a finite number")
    return f"GIMBAL_REAL({v!r})"


def _nums(values) -> str:
    return ", ".join(_num(v) for v in values)


def _array(name: str, values, comment: str) -> list[str]:
    return [f"/* {comment} */", f"static const gimbal_real {name}[{len(values)}] = {{{_nums(values)}}};", ""]


def _table(name: str, rows, levels) -> list[str]:
    n = len(rows[0])
    out = [f"static const gimbal_real {name}[{len(rows)} * {n}] = {{"]
    for level, row in zip(levels, rows):
        out.append(f"    /* X3 = {float(level)!r} */")
        out += ["    " + _nums(row[k:k + PER_LINE]) + "," for k in range(0, n, PER_LINE)]
    return out + ["};", ""]


def _describe(entry: dict) -> str:
    if "fixed" in entry:
        return f"fixed at {float(entry['fixed'])!r}"
    coord = {"x3": "X3", "inverse_x3": "1/X3"}[entry.get("coordinate", "x3")]
    if entry["model"] == "lut":
        return f"lookup table in (X2 / a(X3), {coord}), {len(entry['values'])} x {len(entry['values'][0])}"
    return f"{comment_text(entry['model'])} in (X2, {coord})"


def _model(prefix: str, gain: str, entry: dict, levels, lines: list[str]) -> str:
    """The initializer of one gain's model; its arrays are appended to ``lines``."""
    if "fixed" in entry:
        return f"{{.kind = GIMBAL_FIXED, .value = {_num(entry['fixed'])}}}"
    coord = COORDINATES[entry.get("coordinate", "x3")]
    title = f"{GAIN_TITLES[gain]}: {_describe(entry)}"
    if entry["model"] == "lut":
        name = f"{prefix}_{gain}_values"
        lines += [f"/* {title}; one row per level, at u = X2 / a(X3) from -1 to 1 */"]
        lines += _table(name, entry["values"], levels)
        return f"{{.kind = GIMBAL_TABLE, .coordinate = {coord}, .n_u = {len(entry['values'][0])}, .values = {name}}}"
    terms = [(int(i), int(j), c) for i, j, c in entry["terms"]]
    name = f"{prefix}_{gain}_terms"
    lines += [f"/* {title}: c x^i y^j, summed in this order (MATLAB's) */",
              f"static const gimbal_term {name}[{len(terms)}] = {{"]
    lines += [f"    {{{i}, {j}, {_num(c)}}}," for i, j, c in terms]
    lines += ["};", ""]
    x, y = entry["x"], entry["y"]
    return (f"{{.kind = GIMBAL_POLY, .coordinate = {coord},\n"
            f"         .x_mean = {_num(x['mean'])}, .x_std = {_num(x['std'])}, "
            f".y_mean = {_num(y['mean'])}, .y_std = {_num(y['std'])},\n"
            f"         .deg_x = {max(i for i, _, _ in terms)}, .deg_y = {max(j for _, j, _ in terms)}, "
            f".n_terms = {len(terms)}, .terms = {name}}}")


def _preamble(doc: dict, name: str, label: str, digest: str) -> list[str]:
    """The header's comment, include guard and include."""
    guard = f"GIMBAL_SCHEDULE_{name.upper()}_H"
    return [
        f"/* gimbal_schedule_{name}: the gain schedule of the {comment_text(doc['axis'])} axis "
        f"({comment_text(doc['source'])}) for the C runtime (design/runtime/c/gimbal.h).",
        " *",
        f" * Generated by `python -m design export-c` (make surfaces) from {comment_text(label)}: do not edit.",
        f" *   schema {comment_text(doc['schema'])}",
        f" *   sha256 {digest}",
        *[f" *   {GAIN_TITLES[g]}: {_describe(doc['gains'][g])}" for g in GAIN_NAMES],
        " * Units SI, angles in rad (the JSON's). Every number is the JSON's in Python's shortest",
        " * round-trip repr, which reads back to the same double.",
        " * Include it in one .c file only: its tables are static const, and every file that",
        " * includes it gets its own copy.",
        " */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        '#include "gimbal.h"',
        "",
    ]


def _limits_tables(doc: dict, prefix: str) -> list[str]:
    """The motion limits' and the stair limits' tables (none for a document without them)."""
    out, ml, sl = [], doc.get("motion_limits"), doc.get("stair_limits")
    if ml is not None:
        out += [f"/* motion limits: the shortest ramp time (s) to {float(ml['tilt_deg'])!r} deg that keeps the "
                "envelope (overshoot <= " f"{float(ml['envelope']['overshoot_deg'])!r} deg, settling <= "
                f"{float(ml['envelope']['settling_s'])!r} s); one row per level, at u = X2 / a(X3) from -1 to 1 */",
                *_table(f"{prefix}_motion_limit_values", ml["values"], doc["domain"]["x3"]),
                *_nodes(f"{prefix}_infeasible", ml.get("infeasible", []), "even the slowest ramp leaves the envelope")]
    if sl is not None:
        out += [f"/* stair limits: the highest step frequency (Hz) of the stairs' +-{float(sl['amplitude_deg'])!r} deg "
                f"rocking at which the motor holds the box level ({float(sl['torque_share'])!r} of its torque); one "
                "row per level, at u = X2 / a(X3) from -1 to 1 */",
                *_table(f"{prefix}_stair_limit_values", sl["values"], doc["domain"]["x3"]),
                *_nodes(f"{prefix}_stair_infeasible", sl.get("infeasible", []), "no climb lets the motor hold the box")]
    return out


def _nodes(name: str, nodes, why: str) -> list[str]:
    """A limits table's infeasible points as a gimbal_node array (none: no array)."""
    if not nodes:
        return []
    return [f"/* no safe motion: the table's points where {why}, {{level, column}} */",
            f"static const gimbal_node {name}[{len(nodes)}] = {{"
            + ", ".join(f"{{{int(k)}u, {int(c)}u}}" for k, c in nodes) + "};"]


def _limits_initializer(doc: dict, prefix: str) -> list[str]:
    ml, sl = doc.get("motion_limits"), doc.get("stair_limits")
    out = ["    .motion_limits = {.present = 0},"] if ml is None else [
        "    .motion_limits = {",
        "        .present = 1,",
        *[f"        .{k} = {_num(ml[k])}," for k in ("tilt_deg", "fastest", "slowest")],
        f"        .ramp = {{.kind = GIMBAL_TABLE, .coordinate = GIMBAL_X3, .n_u = {len(ml['values'][0])}, "
        f".values = {prefix}_motion_limit_values}},",
        *_node_fields(ml, f"{prefix}_infeasible"),
        "    },"]
    return out + (["    .stair_limits = {.present = 0},"] if sl is None else [
        "    .stair_limits = {",
        "        .present = 1,",
        *[f"        .{k} = {_num(sl[k])}," for k in ("amplitude_deg", "tilt_deg", "frequency", "torque_share")],
        f"        .steps = {{.kind = GIMBAL_TABLE, .coordinate = GIMBAL_X3, .n_u = {len(sl['values'][0])}, "
        f".values = {prefix}_stair_limit_values}},",
        *_node_fields(sl, f"{prefix}_stair_infeasible"),
        "    },"])


def _node_fields(section: dict, name: str) -> list[str]:
    nodes = section.get("infeasible", [])
    return [f"        .n_infeasible = {len(nodes)}u, .infeasible = " + (f"{name}," if nodes else "NULL,")]


def _initializer(doc: dict, name: str, prefix: str, digest: str, models: list[str]) -> list[str]:
    """The ``gimbal_schedule`` itself (its tables written before it) and the guard's end."""
    dom, plant, est, ctrl = doc["domain"], doc["plant"], doc["estimator"], doc["controller"]
    ident, weights, bounds = est["identifying"], est["weights"], ctrl["gain_bounds"]
    return [
        f"static const gimbal_schedule gimbal_schedule_{name} = {{",
        f'    .schema = {_c_string(doc["schema"])},',
        f'    .json_sha256 = {_c_string(digest)},',
        f'    .axis = {_c_string(doc["axis"])},',
        f'    .source = {_c_string(doc["source"])},',
        f"    .domain = {{.levels = {len(dom['x3'])}, .x3 = {prefix}_x3, .x2_halfwidth = {prefix}_x2_halfwidth}},",
        "    .gains = {",
        *[f"        {m}, /* {g} */" for g, m in zip(GAIN_NAMES, models)],
        "    },",
        "    .gain_bounds = {" + ", ".join(f"{{{_nums(bounds[g])}}}" for g in GAIN_NAMES) + "},",
        "    .plant = {",
        f"        .x_empty = {{{_nums(plant['x_empty'])}}},",
        f"        .damping = {_num(plant['damping'])},",
        f"        .torque_limit = {_num(plant['torque_limit'])},",
        f"        .torque_lag = {_num(plant.get('torque_lag', 0.0))},",
        f"        .pivot_height = {_num(plant['pivot_height'])},",
        f"        .gravity = {_num(plant['gravity'])},",
        "    },",
        "    .estimator = {",
        f"        .w1 = {{{_nums(weights['w1'])}}},",
        f"        .w2_cos_factor = {_num(weights['w2_cos_factor'])},",
        f"        .w3 = {{{_nums(weights['w3'])}}},",
        f"        .smoothing_time_constant = {_num(est['smoothing_time_constant'])},",
        "        .identifying = {",
        *[f"            .{k} = {_num(ident[k])}," for k in ("memory", "filter")],
        f"            .prior_std = {{{_nums(ident['prior_std'])}}},",
        *[f"            .{k} = {_num(ident[k])}," for k in ("noise", "x1_max", "x3_min", "change_window",
                                                          "change_threshold")],
        "        },",
        "    },",
        "    .controller = {",
        *[f"        .{k} = {_num(ctrl[k])}," for k in ("sample_time", "loop_delay", "d_filter", "integrator_limit")],
        "    },",
        *_limits_initializer(doc, prefix),
        "};",
        "",
        f"#endif /* GIMBAL_SCHEDULE_{name.upper()}_H */",
        "",
    ]


def header_text(text: str | bytes, label: str, name: str | None = None, source: str | None = None) -> str:
    """The C header of one surface document.

    Parameters
    ----------
    text : the document's JSON, as its file holds it (its SHA-256 goes into the header; a str: its
        UTF-8). Read as every consumer reads a surface file (:func:`loads_document`).
    label : where it came from, for the header's comment (``surfaces/pitch.json``; escaped by
        :func:`comment_text`).
    name : the schedule's C name (default :func:`c_name`): ``gimbal_schedule_<name>``, a C identifier.
    source : the name errors give the document (default: the label).

    Raises :class:`SurfaceFileError` for a document the runtime refuses, or one without the
    identifying estimator's settings (schema version 1).
    """
    source = shown(label if source is None else source)
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else bytes(text)
    schedule = GainSchedule(loads_document(data, source), source=source)
    if schedule.identifying is None:
        raise SurfaceFileError(f"{source}: a version-{schedule.version} document has no settings of the identifying "
                               "estimator, which the C runtime needs; export it again")
    doc = schedule.document
    name = name or c_name(doc)
    if not _IDENTIFIER.fullmatch(name):
        raise ValueError(f"name: {name!r} is not a C identifier of lower-case letters, digits and _")
    prefix = f"gimbal_{name}"
    digest = hashlib.sha256(data).hexdigest()
    dom = doc["domain"]
    lines = _preamble(doc, name, label, digest)
    lines += _array(f"{prefix}_x3", dom["x3"], "domain: the X3 levels (1/(kg m^2)), ascending")
    lines += _array(f"{prefix}_x2_halfwidth", dom["x2_halfwidth"],
                    "domain: the half-width a of X2 (1/s^2) at each level")
    models = [_model(prefix, g, doc["gains"][g], dom["x3"], lines) for g in GAIN_NAMES]
    lines += _limits_tables(doc, prefix)
    lines += _initializer(doc, name, prefix, digest, models)
    return "\n".join(lines)


def _label(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return path.name


def _target(path: Path, out: Path | None) -> Path:
    return (path.parent if out is None else Path(out)) / f"{path.stem}.h"


def plan_headers(paths, out: Path | None = None) -> tuple[list[tuple[Path, str]], list[str]]:
    """([(target, header text)], problems): the header of every surface file ``paths`` as
    :func:`write_header` would write it, nothing written; ``problems`` (one line each) names every
    file that cannot be exported and every two files that would write the same header."""
    paths = [Path(p) for p in paths]
    problems, planned, seen = [], [], {}
    for path in paths:
        target = _target(path, out)
        key = target.resolve()
        if key in seen:
            problems.append(shown(f"{seen[key]} and {path} would both be written to {target}; export them into "
                                  "different folders (--out)"))
            continue
        seen[key] = path
    for path in paths:
        try:
            planned.append((_target(path, out), header_text(read_bytes(path), _label(path), source=str(path))))
        except SurfaceFileError as exc:
            problems.append(str(exc))
    return planned, problems


def write_header(path, out: Path | None = None) -> Path:
    """Write the header of the surface file ``path`` as ``<stem>.h`` into ``out`` (default:
    beside it), atomically (a reader never sees half a header); returns its path. Raises
    :class:`SurfaceFileError` as :func:`header_text`."""
    path = Path(path)
    text = header_text(read_bytes(path), _label(path), source=str(path))
    target = _target(path, out)
    atomic_write_text(target, text)
    return target
