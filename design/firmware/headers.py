"""C headers of the surface documents: ``surfaces/<axis>.h`` for the C runtime (``design/runtime/c/``).

``python -m design export-c`` (run by ``make surfaces``) writes, beside each surface file,
a header holding one ``static const gimbal_schedule gimbal_schedule_<name>`` with every
number of the document that the runtime reads: the domain, each gain's model (a fixed
value; a polyIJ's normalisation, coordinate and terms in the document's order, MATLAB's;
a lookup table's coordinate and rows), the gain bounds, the plant, the estimators'
settings and the controller's constants, with the schema version and the SHA-256 of the
JSON it came from. ``<name>`` is the axis (``pitch``, ``roll``) for the design's surfaces
and ``<source>_<axis>`` otherwise (``paper_pitch``), so every header of the project can be
included in one translation unit; each is meant for one translation unit only (its tables are
``static const``: every file that includes it gets its own copy).

A document is parsed and checked by :class:`design.runtime.schedule.GainSchedule` first,
so a header only ever holds what the Python runtime accepts. Numbers are written with
Python's shortest round-trip repr, which a C compiler reads back to the same double.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..atomic import atomic_write_text
from ..runtime.contract import GAIN_NAMES
from ..runtime.schedule import GainSchedule, SurfaceFileError

__all__ = ["c_name", "header_text", "write_header"]

ROOT = Path(__file__).resolve().parents[2]
GAIN_TITLES = {"kp": "Kp (N m/rad)", "ki": "Ki (N m/(rad s))", "kd": "Kd (N m s/rad)"}
COORDINATES = {"x3": "GIMBAL_X3", "inverse_x3": "GIMBAL_INVERSE_X3"}
PER_LINE = 6


def c_name(doc: dict) -> str:
    """The C name of a document's schedule: its axis, prefixed by its source unless that is the design."""
    return doc["axis"] if doc["source"] == "design" else f"{doc['source']}_{doc['axis']}"


def _num(v) -> str:
    return f"GIMBAL_REAL({float(v)!r})"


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
    return f"{entry['model']} in (X2, {coord})"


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


def header_text(text: str | bytes, label: str, name: str | None = None) -> str:
    """The C header of one surface document.

    Parameters
    ----------
    text : the document's JSON, as its file holds it (its SHA-256 goes into the header).
    label : where it came from, for the header's comment (``surfaces/pitch.json``).
    name : the schedule's C name (default :func:`c_name`): ``gimbal_schedule_<name>``.

    Raises :class:`SurfaceFileError` for a document the runtime refuses, or one without the
    identifying estimator's settings (schema version 1).
    """
    data = text.encode() if isinstance(text, str) else bytes(text)
    doc = json.loads(data)
    schedule = GainSchedule(doc, source=label)
    if schedule.identifying is None:
        raise SurfaceFileError(f"{label}: a version-{schedule.version} document has no settings of the identifying "
                               "estimator, which the C runtime needs; export it again")
    doc = schedule.document
    name = name or c_name(doc)
    prefix = f"gimbal_{name}"
    dom, plant, est, ctrl = doc["domain"], doc["plant"], doc["estimator"], doc["controller"]
    ident, weights = est["identifying"], est["weights"]
    guard = f"GIMBAL_SCHEDULE_{name.upper()}_H"
    digest = hashlib.sha256(data).hexdigest()
    lines = [
        f"/* gimbal_schedule_{name}: the gain schedule of the {doc['axis']} axis ({doc['source']}) for the C "
        "runtime (design/runtime/c/gimbal.h).",
        " *",
        f" * Generated by `python -m design export-c` (make surfaces) from {label}: do not edit.",
        f" *   schema {doc['schema']}",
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
    lines += _array(f"{prefix}_x3", dom["x3"], "domain: the X3 levels (1/(kg m^2)), ascending")
    lines += _array(f"{prefix}_x2_halfwidth", dom["x2_halfwidth"],
                    "domain: the half-width a of X2 (1/s^2) at each level")
    models = [_model(prefix, g, doc["gains"][g], dom["x3"], lines) for g in GAIN_NAMES]
    bounds = ctrl["gain_bounds"]
    lines += [
        f"static const gimbal_schedule gimbal_schedule_{name} = {{",
        f'    .schema = "{doc["schema"]}",',
        f'    .json_sha256 = "{digest}",',
        f'    .axis = "{doc["axis"]}",',
        f'    .source = "{doc["source"]}",',
        f"    .domain = {{.levels = {len(dom['x3'])}, .x3 = {prefix}_x3, .x2_halfwidth = {prefix}_x2_halfwidth}},",
        "    .gains = {",
        *[f"        {m}, /* {g} */" for g, m in zip(GAIN_NAMES, models)],
        "    },",
        "    .gain_bounds = {" + ", ".join(f"{{{_nums(bounds[g])}}}" for g in GAIN_NAMES) + "},",
        "    .plant = {",
        f"        .x_empty = {{{_nums(plant['x_empty'])}}},",
        f"        .damping = {_num(plant['damping'])},",
        f"        .torque_limit = {_num(plant['torque_limit'])},",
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
        "};",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


def _label(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return path.name


def write_header(path, out: Path | None = None) -> Path:
    """Write the header of the surface file ``path`` as ``<stem>.h`` into ``out`` (default:
    beside it); returns its path. Raises :class:`SurfaceFileError` as :func:`header_text`."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SurfaceFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        text = header_text(data, _label(path))
    except json.JSONDecodeError as exc:
        raise SurfaceFileError(f"{path}: not JSON: {exc}") from None
    target = (path.parent if out is None else Path(out)) / f"{path.stem}.h"
    atomic_write_text(target, text)
    return target
