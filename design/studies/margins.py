"""The scheduled gains' margins on the true plant: Ms when the scheduler is given X wrong, the classical
margins per luggage level and over a grid of points (the sign-off's rows and the margin pages)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..config import AxisConfig
from ..model.loop import margins, sensitivity_peak
from ..runtime.schedule import GainSchedule

__all__ = ["robust_ms", "level_margins", "domain_margins", "ROBUST_X2_POSITIONS"]

ROBUST_X2_POSITIONS = 5
"""True plants per luggage level at which the estimate's error is tried: X2 from -a to a."""


def robust_ms(cfg: AxisConfig, schedule: GainSchedule, error: float, x2_share: float | None = None) -> tuple:
    """Largest Ms on the true plant when the scheduler is given X wrong: X3 off by +-``error`` (relative) and
    X2 off by +-``x2_share`` of the level's half-width a (default ``error``), alone and together, at every grid
    level and :data:`ROBUST_X2_POSITIONS` true X2 from -a to a, the estimate clamped as in service. Returns (Ms,
    X2, X3 of that plant, the largest increase of Ms over the right estimate's: what the error costs)."""
    share = error if x2_share is None else x2_share
    worst, increase = (0.0, 0.0, 0.0), 0.0
    for k, (level, a) in enumerate(zip(schedule.domain.x3, schedule.domain.x2_halfwidth)):
        for x2 in np.linspace(-a, a, ROBUST_X2_POSITIONS):
            x1 = cfg.point(cfg.grid.x3.index(level), x2)[0]
            right = sensitivity_peak(*schedule.gains(x2, level), x1, level, cfg.loop_constants)
            for d2, d3 in ((0, -1), (0, 1), (-1, 0), (1, 0), (-1, -1), (-1, 1), (1, -1), (1, 1)):
                gains = schedule.gains(x2 + d2 * share * a, level * (1 + d3 * error))
                ms = sensitivity_peak(*gains, x1, level, cfg.loop_constants)
                worst, increase = max(worst, (ms, float(x2), level)), max(increase, ms - right)
    return (*worst, increase)


def level_margins(cfg: AxisConfig, schedule: GainSchedule) -> pd.DataFrame:
    """Classical margins of the scheduled gains at each luggage level, X2 = 0."""
    rows = []
    for k, level in enumerate(cfg.grid.x3):
        x1 = cfg.point(k, 0.0)[0]
        gains = schedule.gains(0.0, level)
        m = margins(*gains, x1, level, cfg.loop_constants)
        rows.append({"level": k, "mass_kg": cfg.physical.luggage_mass[k], "x1": x1, "x3": level,
                     "kp": gains[0], "ki": gains[1], "kd": gains[2], **m._asdict()})
    return pd.DataFrame(rows)


def domain_margins(cfg: AxisConfig, schedule: GainSchedule, pts: pd.DataFrame) -> pd.DataFrame:
    """Gain margin (dB), smallest |phase margin| over the crossovers (deg) and delay margin (s) of the scheduled
    gains at every point of ``pts`` (x1, x2, x3: the validation or the design grid, as the margin maps)."""
    x1, x2, x3 = (pts[k].to_numpy(dtype=float) for k in ("x1", "x2", "x3"))
    gains = schedule.gains_array(x2, x3)
    m = [margins(*gains[:, k], x1[k], x3[k], cfg.loop_constants) for k in range(len(x2))]
    return pd.DataFrame({"x2": x2, "x3": x3, "gain_margin_db": [q.gain_margin_db for q in m],
                         "phase_margin_deg": [abs(q.phase_margin_deg) for q in m],
                         "delay_margin_s": [q.delay_margin_s for q in m]})
