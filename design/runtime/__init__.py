"""Runtime of the adaptive gimbal controller: estimator, smoothing filter, gain scheduler and
anti-windup PID for one axis, reading ``surfaces/<axis>.json``.

This package imports numpy and the standard library only, and nothing else of ``design``:
a simulation or a firmware project copies the folder ``design/runtime/`` (with an empty
``design/__init__.py`` beside it) and uses it as it is. Its modules import each other
relatively, so the folder may also be copied under another name (``gimbal_runtime/``) where
a package called ``design`` would clash.

    from design.runtime import AdaptiveController, GainSchedule

    schedule = GainSchedule.load("surfaces/pitch.json")
    kp, ki, kd = schedule.gains(x2=-4.9, x3=8.19)
    ctrl = AdaptiveController.from_json("surfaces/pitch.json", sample_time=0.001)
    torque = ctrl.step(theta, theta_dot, theta_ddot, alpha_dot)

Modules: ``contract`` (schema ids, gain and axis names, units), ``terms`` (polyIJ term order and
evaluation), ``domain`` (the trapezoid), ``models`` (the fixed, polyIJ and lookup-table gain
models), ``schedule`` (document parsing, GainSchedule), ``estimator`` (the paper's),
``identifier`` (the identifying estimator), ``smoothing`` (the smoothing filter on the
estimate), ``pid``, ``ops`` (floats or arrays for the kernels), ``controller`` (one controller,
or many at once), ``pair`` (both axes of one gimbal as one controller: ``GimbalController``).
The names below are loaded from them on first use, so importing one module does not import the
others.
"""

import importlib

_EXPORTS = {
    "AXES": "contract", "GAIN_NAMES": "contract", "SCHEMA_ID": "contract",
    "evaluate_terms": "terms", "poly_terms": "terms",
    "Domain": "domain",
    "GainSchedule": "schedule", "SurfaceFileError": "schedule", "check_document": "schedule",
    "check_file": "schedule", "read_document": "schedule",
    "MotionLimits": "motion", "NoMotionLimits": "motion", "NoSafeMotion": "motion", "StairLimits": "motion",
    "MATH_OPS": "estimator", "estimate": "estimator", "estimate_batch": "estimator",
    "SmoothingFilter": "smoothing", "ESTIMATE_BOX": "smoothing",
    "regressor": "estimator", "weight_factors": "estimator", "weights": "estimator",
    "PID": "pid", "pid_update": "pid",
    "IdentifyingEstimator": "identifier", "IdentifierSettings": "identifier",
    "AdaptiveController": "controller", "BatchController": "controller", "ControllerState": "controller",
    "ESTIMATORS": "controller", "SCHEMA_IDS": "contract", "UNITS": "contract",
    "GimbalController": "pair",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return __all__
