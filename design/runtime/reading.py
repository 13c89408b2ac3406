"""Reading a surface file, one way for every consumer (``check``, :meth:`GainSchedule.load`,
``AdaptiveController.from_json``, the C headers): UTF-8 without a byte-order mark, strict JSON (no
NaN or Infinity, every number a finite double, no key twice in one object), nested at most
:data:`design.runtime.fields.MAX_DEPTH` deep; any fault is one printable line naming the file
(:class:`SurfaceFileError`).
"""

from __future__ import annotations

import codecs
import copy
import json
import math
from pathlib import Path

from .fields import MAX_DEPTH

__all__ = ["SurfaceFileError", "shown", "read_bytes", "loads_document", "read_document", "copied"]


def shown(text) -> str:
    """``text`` (a path, a key) as one printable line: every character that is not printable
    (a newline, a control character, an undecodable byte of a file name) written as its escape."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class SurfaceFileError(ValueError):
    """A surface file is not valid; the message (one printable line) names the file and the field."""

    def __init__(self, message: str):
        super().__init__(shown(message))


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


def copied(doc, source: str):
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
