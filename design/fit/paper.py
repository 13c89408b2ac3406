"""The paper's published gain surfaces (paper eq. 17-20 and 22-24, signs restored in docs/method.md §6).

Coefficients are in MATLAB's polyIJ order (:func:`design.fit.surface.poly_terms`), with the
normalisation constants the paper prints. The roll I surface is printed without its x^3 and
x y^2 terms; they are taken as 0. The paper does not state the angle unit of these gains.
"""

from __future__ import annotations

from pathlib import Path

from ..artefacts import Artefacts
from ..config import AxisConfig
from .export import surface_document, write_document
from .surface import Normalisation, Surface, poly_terms

__all__ = ["PAPER_NORMALISATION", "PAPER_COEFFICIENTS", "PAPER_FIXED", "PAPER_FIXED_PID", "TABLE2_ENVELOPE",
           "PAPER_TABLE2", "PAPER_NOTE", "PAPER_MODELS", "paper_surfaces", "write_paper_surfaces"]

PAPER_FIXED_PID = (1.2, 0.2, 0.5)
"""The fixed PID of the paper's simulation (§2.4, Table 1) and its comparison (Kp, Ki, Kd)."""

TABLE2_ENVELOPE = {"overshoot_deg": 2.0, "settling_s": 2.45}
"""The paper's summary of Table 2 (§4): every overshoot <= 2 deg, every settling time <= 2.45 s."""

PAPER_TABLE2 = {  # the paper's measured Table 2 (§4): overshoot (deg), settling (s) per axis and case
    "pitch": {"empty": (1.7, 0.64), "3kg-offset": (1.21, 2.11), "5kg": (1.77, 2.19)},
    "roll": {"empty": (1.18, 1.67), "3kg-offset": (1.45, 2.45), "5kg": (2.0, 2.1)},
}

PAPER_NOTE = ("The paper's published surfaces (Sim & Jin 2022, eq. 17-20 and 22-24, signs restored), "
              "with its printed normalisation constants. The paper does not state the angle unit of its "
              "gains: the coefficients are exported as printed and read here as rad. X1 of x_empty, the "
              "torque limit and the filter constants are this toolchain's assumptions, not the paper's.")

# Printed normalisation (paper eq. 17 and 22): x = (X2 - mean)/std, y = (X3 - mean)/std.
PAPER_NORMALISATION = {
    "pitch": Normalisation(x_mean=0.0, x_std=4.610, y_mean=8.446, y_std=1.412),
    "roll": Normalisation(x_mean=0.0, x_std=12.46, y_mean=49.06, y_std=26.88),
}

PAPER_COEFFICIENTS = {
    "pitch": {
        # eq. 18-20, poly51: p00 p10 p01 p20 p11 p30 p21 p40 p31 p50 p41
        "kp": ("poly51", (2.376, -0.0426, -0.257, 2.315, 0.02246, 0.05377, -0.6863, -0.6768, 0.01042,
                          -0.01188, 0.3795)),
        "ki": ("poly51", (0.06586, -0.001902, -0.01197, 0.03357, 0.0006987, 0.0003353, -0.01913, -0.01175,
                          -0.0006846, 0.0002325, 0.007949)),
        "kd": ("poly51", (0.8144, -0.008396, -0.1647, -0.002875, 0.002468, 0.007287, -0.003321, 0.02428,
                          -0.001404, -0.0006309, -0.003238)),
    },
    "roll": {
        # eq. 23, poly45: p00 p10 p01 p20 p11 p02 p30 p21 p12 p03 p40 p31 p22 p13 p04 p41 p32 p23 p14 p05
        "ki": ("poly45", (0.02152, -0.0001089, -0.01084, 0.003878, 0.0001591, 0.004848, 0.0, -0.000337, 0.0,
                          -0.001033, -0.0005136, -0.0002505, -0.001298, 0.0001455, 0.002524, 0.000275,
                          0.0001112, 0.0003705, -0.0001177, -0.001327)),
        # eq. 24, poly43: p00 p10 p01 p20 p11 p02 p30 p21 p12 p03 p40 p31 p22 p13
        "kd": ("poly43", (0.1975, 0.0001443, -0.09851, 0.002835, -0.002265, 0.07358, 0.0004731, 0.01318,
                          -0.002979, -0.02471, -0.0005513, -0.0001227, -0.005469, 0.002157)),
    },
}

PAPER_MODELS = {axis: {g: m for g, (m, _) in gains.items()} for axis, gains in PAPER_COEFFICIENTS.items()}
"""The paper's model of each fitted gain (pitch poly51 x3; roll Ki poly45, Kd poly43), in X3."""

PAPER_FIXED = {"roll": {"kp": 1.2}}  # paper §3.1: the roll P gain is fixed at 1.2


def paper_surfaces(axis: str) -> dict[str, Surface | float]:
    """The paper's surfaces of one axis: gain name -> :class:`Surface`, or a float if fixed."""
    out: dict[str, Surface | float] = dict(PAPER_FIXED.get(axis, {}))
    for gain, (model, coefs) in PAPER_COEFFICIENTS[axis].items():
        powers = poly_terms(model)
        assert len(powers) == len(coefs), (axis, gain)
        out[gain] = Surface(model, PAPER_NORMALISATION[axis],
                            tuple((i, j, float(c)) for (i, j), c in zip(powers, coefs)))
    return out


def write_paper_surfaces(cfg: AxisConfig, out_dir: Path) -> Path:
    """The `paper` stage: ``<out_dir>/paper/<axis>.json``, the paper's surfaces with this
    axis's settings (domain, plant, estimator, controller)."""
    path = Artefacts(out_dir).surface(cfg.axis, "paper")
    write_document(path, surface_document(cfg, paper_surfaces(cfg.axis), source="paper", note=PAPER_NOTE))
    return path
