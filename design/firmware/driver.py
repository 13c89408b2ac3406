"""The C runtime (``design/runtime/c/``) from Python: compiled by the machine's C compiler, called through ctypes.

:func:`build` compiles ``gimbal.c`` with the schedules of surface headers (``surfaces/<axis>.h``
or any header of :mod:`design.firmware.headers`) into a shared library, with the firmware's warning
flags as errors; :class:`CLibrary` loads it. :class:`CController` and :class:`CBatchController`
have the interfaces of :class:`design.runtime.controller.AdaptiveController` and
:class:`~design.runtime.controller.BatchController`, so the project's simulator
(:mod:`design.studies.simulate`) drives the C port as it drives the Python runtime: the equivalence
tests (``tests/test_c_runtime.py``) and the bench do. A C controller here is the struct the
firmware owns, held in a numpy buffer; its readable fields are read in place.
"""

from __future__ import annotations

import ctypes
import functools
import inspect
import json
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..runtime.controller import ESTIMATORS, AdaptiveController, ControllerState, reading
from ..runtime.pair import quantity
from .headers import c_name, header_text

__all__ = ["C_DIR", "WARNINGS", "CompilerError", "compiler", "build", "CLibrary", "library_for", "CController",
           "CBatchController", "CPairController", "PAIR_INPUTS"]

PAIR_INPUTS = (("theta", 2), ("theta_dot", 2), ("alpha", 2), ("alpha_dot", 2), ("robot_rate", 3), ("torque", 2))
"""The arrays of ``gimbal_pair_inputs``, in order (design.runtime.pair.GimbalController.step's arguments)."""

C_DIR = Path(__file__).resolve().parent.parent / "runtime" / "c"
WARNINGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wconversion", "-Wdouble-promotion", "-Wshadow")
"""The firmware's flags: every warning is an error."""
OPTIONS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
"""No fused multiply-add: the same rounding as Python's."""
INPUTS = tuple(inspect.signature(AdaptiveController.step).parameters)[1:]
"""The fields of ``gimbal_inputs``, in order: AdaptiveController.step's arguments (the compiler's
offsets of the struct are checked against this order when a library is loaded)."""
_LAYOUT = ("x_estimate", "x_filtered", "gains", "clamped", "saturated", "torque", "held_samples", "nonfinite_resets")
"""The readable fields of ``gimbal_controller``; their offsets are read from the compiler."""
_INTERNAL = {"id.t": (None, 3), "id.info": (np.float64, 6), "id.filt": (None, 10), "id.last": (None, 3),
             "id.count": (np.uint32, 1), "id.alpha": (None, 1), "id.alarm": (None, 1), "pid.integral": (None, 1),
             "pid.rate_f": (None, 1), "torque_model": (None, 1), "x_filtered": (None, 3)}
"""Fields of ``gimbal_controller`` that :meth:`CController.internal` exposes (dtype, None: gimbal_real; count)."""
_PAIR_INTERNAL = {"t": (None, 5), "info": (np.float64, 15), "filt": (None, 22), "last": (None, 5),
                  "count": (np.uint32, 1), "alarm": (None, 1), "products": (None, 1)}
"""Fields of ``gimbal_pair_estimator`` that :meth:`CPairController.internal` exposes."""
_SIZES = ("gimbal_controller", "gimbal_inputs", "gimbal_real")
_DTYPES = {"clamped": np.bool_, "saturated": np.bool_, "held_samples": np.uint32, "nonfinite_resets": np.uint32}
"""The readable fields that are not gimbal_real."""

_SHIM = """/* Glue for Python's ctypes (design/firmware/driver.py): the schedules, the layouts, loops. */
#include <stddef.h>
#include "gimbal.h"
{includes}

const gimbal_schedule *gimbal_py_schedule(size_t k);
size_t gimbal_py_size(size_t k);
size_t gimbal_py_offset(size_t k);
size_t gimbal_py_input_offset(size_t k);
int gimbal_py_estimator(size_t k);
void gimbal_py_gains_many(const gimbal_schedule *s, size_t n, const gimbal_real *x2, const gimbal_real *x3,
                          gimbal_real *gains, int *flags);
void gimbal_py_run(gimbal_controller *c, size_t n, const gimbal_inputs *in, gimbal_real *out);

static const gimbal_schedule *const schedules[] = {{{schedules}}};

const gimbal_schedule *gimbal_py_schedule(size_t k) {{ return schedules[k]; }}

size_t gimbal_py_size(size_t k)
{{
    static const size_t v[] = {{{sizes}}};
    return v[k];
}}

size_t gimbal_py_offset(size_t k)
{{
    static const size_t v[] = {{{offsets}}};
    return v[k];
}}

size_t gimbal_py_input_offset(size_t k)
{{
    static const size_t v[] = {{{inputs}}};
    return v[k];
}}

int gimbal_py_estimator(size_t k)
{{
    static const int v[] = {{{estimators}}};
    return v[k];
}}

/* gimbal_gains at n points: gains n x 3, flags n */
void gimbal_py_gains_many(const gimbal_schedule *s, size_t n, const gimbal_real *x2, const gimbal_real *x3,
                          gimbal_real *gains, int *flags)
{{
    size_t k;
    for (k = 0; k < n; k++)
        flags[k] = gimbal_gains(s, x2[k], x3[k], gains + 3 * k);
}}

/* gimbal_motion_limit at n points: ramps n, flags n */
void gimbal_py_motion_limit_many(const gimbal_schedule *s, size_t n, const gimbal_real *x2, const gimbal_real *x3,
                                 gimbal_real *ramps, int *flags)
{{
    size_t k;
    for (k = 0; k < n; k++)
        flags[k] = gimbal_motion_limit(s, x2[k], x3[k], ramps + k);
}}

/* gimbal_stair_limit at n points: frequencies n, flags n */
void gimbal_py_stair_limit_many(const gimbal_schedule *s, size_t n, const gimbal_real *x2, const gimbal_real *x3,
                                gimbal_real *frequencies, int *flags)
{{
    size_t k;
    for (k = 0; k < n; k++)
        flags[k] = gimbal_stair_limit(s, x2[k], x3[k], frequencies + k);
}}

/* one controller through n samples */
void gimbal_py_run(gimbal_controller *c, size_t n, const gimbal_inputs *in, gimbal_real *out)
{{
    size_t k;
    for (k = 0; k < n; k++)
        out[k] = gimbal_controller_step(c, &in[k]);
}}

/* the pair's layout: its size, its inputs' size, the offsets of its two axes and of its two estimators */
size_t gimbal_py_pair_layout(size_t k)
{{
    static const size_t v[] = {{sizeof(gimbal_pair), sizeof(gimbal_pair_inputs), offsetof(gimbal_pair, axis[0]),
                                offsetof(gimbal_pair, axis[1]), offsetof(gimbal_pair, est[0]),
                                offsetof(gimbal_pair, est[1])}};
    return v[k];
}}

/* the offsets of the pair estimator's fields */
size_t gimbal_py_pair_offset(size_t k)
{{
    static const size_t v[] = {{{pair_offsets}}};
    return v[k];
}}

/* n pairs, one sample each: out n x 2 */
void gimbal_py_pair_step_many(gimbal_pair *p, size_t n, const gimbal_pair_inputs *in, gimbal_real *out)
{{
    size_t k;
    for (k = 0; k < n; k++)
        gimbal_pair_step(&p[k], &in[k], out + 2 * k);
}}
"""


def _shim(headers: dict[str, Path]) -> str:
    """The glue's source: every list in it generated from the Python names (a name the C does not
    have fails to compile)."""
    quoted = (json.dumps(str(Path(p).resolve())) for p in headers.values())  # a C string literal for a plain path
    return _SHIM.format(includes="\n".join(f"#include {q}" for q in quoted),
                        schedules=", ".join(f"&gimbal_schedule_{name}" for name in headers),
                        sizes=", ".join(f"sizeof({t})" for t in _SIZES),
                        offsets=", ".join(f"offsetof(gimbal_controller, {f})" for f in (*_LAYOUT, *_INTERNAL)),
                        pair_offsets=", ".join(f"offsetof(gimbal_pair_estimator, {f})" for f in _PAIR_INTERNAL),
                        inputs=", ".join(f"offsetof(gimbal_inputs, {f})" for f in INPUTS),
                        estimators=", ".join(f"GIMBAL_ESTIMATOR_{e.upper()}" for e in ESTIMATORS))


class CompilerError(RuntimeError):
    """No C compiler, or the C runtime does not compile warning-free (the message says which)."""


def compiler() -> list[str]:
    """The C compiler command: ``$CC``, else ``cc``; :class:`CompilerError` if it is not there."""
    cc = shlex.split(os.environ.get("CC", "cc"))
    if not cc or shutil.which(cc[0]) is None:
        raise CompilerError(f"no C compiler: {cc[0] if cc else '$CC'!r} is not on PATH. The C runtime "
                            "(design/runtime/c) is built with the machine's compiler (the CasADi JIT needs one too): "
                            "install cc (gcc or clang) or set CC")
    return cc


def build(headers: dict[str, Path], folder: Path, float32: bool = False) -> Path:
    """Compile the C runtime with the schedules ``headers`` ({C name: header file}) into
    ``folder``/libgimbal.so, with :data:`WARNINGS` (any compiler output is an error) and
    ``GIMBAL_FLOAT32`` if ``float32``. Returns the library's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shim = folder / "gimbal_py.c"
    shim.write_text(_shim(headers))
    target = folder / "libgimbal.so"
    command = [*compiler(), *WARNINGS, *OPTIONS, *(["-DGIMBAL_FLOAT32"] if float32 else []), f"-I{C_DIR}",
               str(C_DIR / "gimbal.c"), str(shim), "-o", str(target), "-lm"]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0 or run.stdout.strip() or run.stderr.strip():
        raise CompilerError(f"the C runtime did not compile warning-free ({' '.join(command)}):\n"
                            f"{run.stdout}{run.stderr}")
    return target


class CLibrary:
    """A built C runtime, loaded. ``names``: the schedules' C names, in the order given to :func:`build`."""

    def __init__(self, path: Path, names, float32: bool = False):
        self.float32 = float32
        self.real = ctypes.c_float if float32 else ctypes.c_double
        self.dtype = np.dtype(np.float32 if float32 else np.float64)
        lib = ctypes.CDLL(str(path))
        vp, size, real = ctypes.c_void_p, ctypes.c_size_t, self.real
        for fn, args, res in (("gimbal_py_schedule", [size], vp), ("gimbal_py_size", [size], size),
                              ("gimbal_py_offset", [size], size), ("gimbal_py_input_offset", [size], size),
                              ("gimbal_py_estimator", [size], ctypes.c_int),
                              ("gimbal_py_gains_many", [vp, size, vp, vp, vp, vp], None),
                              ("gimbal_py_motion_limit_many", [vp, size, vp, vp, vp, vp], None),
                              ("gimbal_py_stair_limit_many", [vp, size, vp, vp, vp, vp], None),
                              ("gimbal_py_run", [vp, size, vp, vp], None),
                              ("gimbal_gains", [vp, real, real, vp], ctypes.c_int),
                              ("gimbal_motion_limit", [vp, real, real, vp], ctypes.c_int),
                              ("gimbal_stair_limit", [vp, real, real, vp], ctypes.c_int),
                              ("gimbal_schedule_check", [vp], ctypes.c_int),
                              ("gimbal_controller_init", [vp, vp, real], ctypes.c_int),
                              ("gimbal_controller_init_estimator", [vp, vp, real, ctypes.c_int], ctypes.c_int),
                              ("gimbal_controller_reset", [vp], None),
                              ("gimbal_controller_step", [vp, vp], real),
                              ("gimbal_controller_step_many", [vp, size, vp, vp], None),
                              ("gimbal_py_pair_layout", [size], size), ("gimbal_py_pair_offset", [size], size),
                              ("gimbal_py_pair_step_many", [vp, size, vp, vp], None),
                              ("gimbal_pair_init", [vp, vp, vp, real], ctypes.c_int),
                              ("gimbal_pair_reset", [vp], None)):
            getattr(lib, fn).argtypes, getattr(lib, fn).restype = args, res
        self.lib = lib
        sizes = dict(zip(("controller", "inputs", "real"), (lib.gimbal_py_size(k) for k in range(len(_SIZES)))))
        self.layout = {**sizes, **{f: lib.gimbal_py_offset(k) for k, f in enumerate((*_LAYOUT, *_INTERNAL))}}
        self.pair_layout = {f: lib.gimbal_py_pair_offset(k) for k, f in enumerate(_PAIR_INTERNAL)}
        offsets = [lib.gimbal_py_input_offset(k) for k in range(len(INPUTS))]
        if sizes["real"] != self.dtype.itemsize or offsets != [k * self.dtype.itemsize for k in range(len(INPUTS))] \
                or sizes["inputs"] != len(INPUTS) * self.dtype.itemsize or sizes["controller"] % 8:
            raise CompilerError(f"{path}: gimbal_inputs is not {INPUTS} in this order, as AdaptiveController.step "
                                f"takes them (offsets {offsets}, sizes {sizes})")
        self.estimators = {e: lib.gimbal_py_estimator(k) for k, e in enumerate(ESTIMATORS)}
        self.schedules = {name: lib.gimbal_py_schedule(k) for k, name in enumerate(names)}
        self.inputs = type("gimbal_inputs", (ctypes.Structure,), {"_fields_": [(f, real) for f in INPUTS]})

    def gains(self, name: str, x2, x3) -> tuple[np.ndarray, np.ndarray]:
        """``gimbal_gains`` of schedule ``name`` at every point: gains (n, 3) and flags (n,).
        Gains of a point it refuses (flag -1) are left NaN."""
        x2, x3 = (np.ascontiguousarray(v, dtype=self.dtype) for v in (x2, x3))
        gains = np.full((len(x2), 3), np.nan, dtype=self.dtype)
        flags = np.empty(len(x2), dtype=np.intc)
        self.lib.gimbal_py_gains_many(self.schedules[name], len(x2), x2.ctypes.data, x3.ctypes.data,
                                      gains.ctypes.data, flags.ctypes.data)
        return gains, flags

    def motion_limits(self, name: str, x2, x3) -> tuple[np.ndarray, np.ndarray]:
        """``gimbal_motion_limit`` of schedule ``name`` at every point: ramps (n,) and flags (n,);
        NaN where it refuses (flag -1)."""
        return self._many(self.lib.gimbal_py_motion_limit_many, name, x2, x3)

    def stair_limits(self, name: str, x2, x3) -> tuple[np.ndarray, np.ndarray]:
        """``gimbal_stair_limit`` of schedule ``name`` at every point: frequencies (n,) and flags (n,);
        NaN where it refuses (flag -1)."""
        return self._many(self.lib.gimbal_py_stair_limit_many, name, x2, x3)

    def _many(self, fn, name: str, x2, x3) -> tuple[np.ndarray, np.ndarray]:
        x2, x3 = (np.ascontiguousarray(v, dtype=self.dtype) for v in (x2, x3))
        values = np.full(len(x2), np.nan, dtype=self.dtype)
        flags = np.empty(len(x2), dtype=np.intc)
        fn(self.schedules[name], len(x2), x2.ctypes.data, x3.ctypes.data, values.ctypes.data, flags.ctypes.data)
        return values, flags


@functools.lru_cache(maxsize=None)
def _library(documents: tuple, float32: bool) -> CLibrary:
    """The C runtime built with the schedules ``documents`` ((C name, JSON text), ...), once per
    documents, precision and process."""
    with tempfile.TemporaryDirectory(prefix="gimbal-c-") as folder:
        headers = {}
        for name, text in documents:
            headers[name] = Path(folder) / f"{name}.h"
            headers[name].write_text(header_text(text, "<document>", name=name))
        return CLibrary(build(headers, Path(folder), float32), list(headers), float32)


def library_for(schedule, float32: bool = False) -> tuple[CLibrary, str]:
    """(library, schedule name) of the C runtime built for a :class:`GainSchedule`'s document
    (built once per document, precision and process)."""
    return _library((("document", json.dumps(schedule.document, sort_keys=True)),), float32), "document"


def _opened(schedule, float32, library, name):
    if library is None:
        return library_for(schedule, float32)
    return library, name or c_name(schedule.document)


def _init(lib: CLibrary, address: int, schedule_ptr, sample_time: float, estimator: str) -> None:
    if estimator not in lib.estimators:
        raise ValueError(f"estimator: expected one of {tuple(lib.estimators)}, got {estimator!r}")
    if lib.lib.gimbal_controller_init_estimator(address, schedule_ptr, sample_time, lib.estimators[estimator]):
        raise ValueError(f"sample_time {sample_time!r} s: the C runtime refuses it (not in [the design's period / "
                         "1000, the design's period])")


class CController:
    """One C controller with :class:`AdaptiveController`'s ``step`` and ``state``.

    Parameters
    ----------
    schedule : GainSchedule
    sample_time : float (s)
    estimator : "identifying" or "paper"
    float32 : the runtime built with ``GIMBAL_FLOAT32`` (when no ``library`` is given)
    library, name : a loaded :class:`CLibrary` and the C name of the schedule in it (default:
        :func:`design.firmware.headers.c_name` of the document); without a library, one is built
        from the document.
    """

    def __init__(self, schedule, sample_time: float, estimator: str = "identifying", *, float32: bool = False,
                 library: CLibrary | None = None, name: str | None = None):
        self.schedule, self.estimator, self.dt = schedule, estimator, float(sample_time)
        self.library, name = _opened(schedule, float32, library, name)
        lib = self.library
        self._struct = np.zeros(lib.layout["controller"] // 8)  # 8-byte aligned
        self._address = self._struct.ctypes.data
        _init(lib, self._address, lib.schedules[name], self.dt, estimator)
        self._in = lib.inputs()
        self._in_ref = ctypes.byref(self._in)
        self._step = lib.lib.gimbal_controller_step
        self._fields = {f: np.frombuffer(self._struct, dtype=_DTYPES.get(f, lib.dtype),
                                         count=3 if f in ("x_estimate", "x_filtered", "gains") else 1,
                                         offset=lib.layout[f])
                        for f in _LAYOUT}

    def reset(self) -> None:
        self.library.lib.gimbal_controller_reset(self._address)

    def internal(self, field: str) -> np.ndarray:
        """A writable view of a field of the struct (:data:`_INTERNAL`: the identifying estimator's
        ``id.t``, ``id.filt``, ``id.alpha``, ..., the PID's ``pid.rate_f``, ...): to read the runtime's
        own state, or to corrupt it in a test."""
        dtype, count = _INTERNAL[field]
        return np.frombuffer(self._struct, dtype=dtype or self.library.dtype, count=count,
                             offset=self.library.layout[field])

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None) -> float:
        """One period (:meth:`AdaptiveController.step`): every input read by
        :func:`design.runtime.controller.reading` (None, or anything else that is not a finite
        number: NaN, not given), so that the C is given what the Python reads; never raises."""
        i = self._in
        i.theta, i.theta_dot, i.theta_ddot, i.alpha_dot = reading(theta), reading(theta_dot), reading(theta_ddot), \
            reading(alpha_dot)
        i.torque, i.alpha, i.platform_accel = reading(torque), reading(alpha), reading(platform_accel)
        return self._step(self._address, self._in_ref)

    def run(self, samples) -> np.ndarray:
        """Step through ``samples`` (k, 7), the columns :data:`INPUTS` (NaN: not given), in one
        call; the k commands."""
        samples = np.ascontiguousarray(samples, dtype=self.library.dtype)
        out = np.empty(len(samples), dtype=self.library.dtype)
        self.library.lib.gimbal_py_run(self._address, len(samples), samples.ctypes.data, out.ctypes.data)
        return out

    @property
    def state(self) -> ControllerState:
        """What the controller did at its last step, as :attr:`AdaptiveController.state`."""
        f = self._fields
        return ControllerState(f["x_estimate"].astype(float), f["x_filtered"].astype(float),
                               tuple(f["gains"].tolist()), bool(f["clamped"][0]), bool(f["saturated"][0]),
                               float(f["torque"][0]), int(f["held_samples"][0]), int(f["nonfinite_resets"][0]))


class CBatchController:
    """``n`` C controllers of one axis with :class:`BatchController`'s interface, stepped by
    one ``gimbal_controller_step_many`` per period (the estimators only: no given gains or X).

    Parameters as :class:`CController`, and ``n``.
    """

    def __init__(self, schedule, n: int, sample_time: float, estimator: str = "identifying", *, float32: bool = False,
                 library: CLibrary | None = None, name: str | None = None):
        self.schedule, self.n, self.dt, self.mode = schedule, int(n), float(sample_time), estimator
        self.library, name = _opened(schedule, float32, library, name)
        lib = self.library
        size = lib.layout["controller"]
        self._structs = np.zeros(self.n * size // 8)  # 8-byte aligned
        self._address = self._structs.ctypes.data
        for j in range(self.n):
            _init(lib, self._address + j * size, lib.schedules[name], self.dt, estimator)
        self._in = np.empty((self.n, len(INPUTS)), dtype=lib.dtype)
        self._step_many = lib.lib.gimbal_controller_step_many

        def view(field: str) -> np.ndarray:  # (3, n), in place
            return np.ndarray((3, self.n), dtype=lib.dtype, buffer=self._structs, offset=lib.layout[field],
                              strides=(lib.dtype.itemsize, size))

        self.x_estimate, self.x_filtered, self.gains = view("x_estimate"), view("x_filtered"), view("gains")
        self.output = np.zeros(self.n)

    def reset(self) -> None:
        size = self.library.layout["controller"]
        for j in range(self.n):
            self.library.lib.gimbal_controller_reset(self._address + j * size)
        self.output = np.zeros(self.n)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        """One period of every controller: arrays (n,) in (None: not given), torques (n,) out."""
        i = self._in
        for k, v in enumerate((theta, theta_dot, theta_ddot, alpha_dot, torque, alpha, platform_accel)):
            i[:, k] = np.nan if v is None else v
        out = np.empty(self.n, dtype=self.library.dtype)
        self._step_many(self._address, self.n, i.ctypes.data, out.ctypes.data)
        self.output = out.astype(float, copy=False)
        return self.output


def _column(value, name: str, n: int) -> np.ndarray | float:
    """One value of a pair quantity as the driver's input column: a number read by :func:`reading`, or a real
    array of one or ``n`` values (masked, or beyond the doubles: not given); any other array is one ValueError."""
    if not isinstance(value, np.ndarray):
        return reading(value)
    if value.dtype.kind not in "fiu":
        raise ValueError(f"GimbalController.step: {name}: expected real numbers, got an array of {value.dtype}")
    with np.errstate(over="ignore"):   # a long double beyond the doubles: inf, which reads as not given
        column = np.asarray(value, dtype=float)
    if np.ma.isMaskedArray(value):
        column = np.where(np.ma.getmaskarray(value), np.nan, column)
    if column.size == 1:
        return float(column.reshape(()))
    if column.shape != (n,):
        raise ValueError(f"GimbalController.step: {name}: expected an array of one value per gimbal ({n}) or of one "
                         f"for all, got one of shape {value.shape}")
    return column


class CPairController:
    """``n`` C pair controllers (``gimbal_pair``) with :class:`design.runtime.pair.GimbalController`'s
    batch interface: ``step`` on arrays (2, n) per axis quantity; per axis, read in place,
    ``x_estimate`` and ``x_filtered`` (3, n), ``held_samples``, ``nonfinite_resets`` and ``torque``
    (the last command) (n,). The
    library is built from the two schedules' documents (once per process)."""

    def __init__(self, schedules, sample_time: float, n: int, *, float32: bool = False):
        if isinstance(schedules, dict):
            schedules = [schedules["pitch"], schedules["roll"]]
        self.schedules, self.n, self.dt = list(schedules), int(n), float(sample_time)
        self.library = lib = _library(tuple((name, json.dumps(s.document, sort_keys=True))
                                            for name, s in zip(("pitch", "roll"), self.schedules)), float32)
        size, in_size, *axis = (lib.lib.gimbal_py_pair_layout(k) for k in range(4))
        self._size, self._estimators = size, [lib.lib.gimbal_py_pair_layout(k) for k in (4, 5)]
        if in_size != sum(k for _, k in PAIR_INPUTS) * lib.dtype.itemsize:
            raise CompilerError(f"gimbal_pair_inputs is not {PAIR_INPUTS} ({in_size} bytes)")
        self._structs = np.zeros(self.n * size // 8 + 1)
        self._address = self._structs.ctypes.data
        for j in range(self.n):
            if lib.lib.gimbal_pair_init(self._address + j * size, lib.schedules["pitch"], lib.schedules["roll"],
                                        self.dt):
                raise ValueError(f"sample_time {sample_time!r} s: the C runtime refuses the pair")
        self._in = np.empty((self.n, sum(k for _, k in PAIR_INPUTS)), dtype=lib.dtype)
        self._out = np.empty((self.n, 2), dtype=lib.dtype)

        def view(a: int, field: str) -> np.ndarray:
            dtype = np.dtype(_DTYPES.get(field, lib.dtype))
            if field in ("x_estimate", "x_filtered"):
                return np.ndarray((3, self.n), dtype=dtype, buffer=self._structs, offset=axis[a] + lib.layout[field],
                                  strides=(dtype.itemsize, size))
            return np.ndarray((self.n,), dtype=dtype, buffer=self._structs, offset=axis[a] + lib.layout[field],
                              strides=(size,))

        for field in ("x_estimate", "x_filtered", "held_samples", "nonfinite_resets", "torque"):
            setattr(self, field, {"pitch": view(0, field), "roll": view(1, field)})

    def internal(self, axis: str, field: str, j: int = 0) -> np.ndarray:
        """A writable view of a field of pair ``j``'s estimator of ``axis`` (:data:`_PAIR_INTERNAL`:
        ``filt``, ``last``, ``t``, ``count``): to read it, or to corrupt it in a test."""
        dtype, count = _PAIR_INTERNAL[field]
        offset = j * self._size + self._estimators[("pitch", "roll").index(axis)] + self.library.pair_layout[field]
        return np.frombuffer(self._structs, dtype=dtype or self.library.dtype, count=count, offset=offset)

    def step(self, theta, theta_dot, alpha, alpha_dot, robot_rate, torque=(None, None)):
        """One period of every pair (GimbalController.step on arrays); the torques (pitch, roll),
        arrays (n,). A value that is not an array, and a whole quantity None, is read as
        GimbalController.step reads it on floats (:func:`design.runtime.controller.reading`: NaN,
        not given, for anything that is not a finite number), the same for every pair; an array
        value is a real array of one value per pair (or one for all; :func:`_column`)."""
        cols, k = self._in, 0
        for (name, width), values in zip(PAIR_INPUTS, (theta, theta_dot, alpha, alpha_dot, robot_rate, torque)):
            values = quantity(values, width, name)   # what GimbalController.step takes, no other
            for i in range(width):
                cols[:, k] = _column(None if values is None else values[i], f"{name}[{i}]", self.n)
                k += 1
        self.library.lib.gimbal_py_pair_step_many(self._address, self.n, cols.ctypes.data, self._out.ctypes.data)
        out = self._out.astype(float)
        return out[:, 0], out[:, 1]
