"""reports/overview.png: the README's picture, the pitch axis's Kp surface and the adaptive
controller in the paper's three experiments (Table 2, simulated)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..atomic import atomic_write_bytes  # noqa: E402
from ..runtime.contract import GAIN_LABELS  # noqa: E402
from .pdf import RC, pad, xy_labels  # noqa: E402

__all__ = ["overview_figure"]


def overview_figure(path: Path, schedule, points, case_logs: dict, axis: str = "pitch") -> None:
    """Write the picture: Kp over the (X2, X3) domain with the grid's optima, and the box's tilt
    against the platform's in each Table 2 case of ``axis`` (``case_logs``: case -> time series)."""
    with plt.rc_context(RC):
        fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw={"width_ratios": [1.0, 1.2]})
        domain = schedule.domain
        x3 = np.linspace(domain.x3[0], domain.x3[-1], 60)
        x2 = np.linspace(-1, 1, 81)[None, :] * np.array([domain.halfwidth(c) for c in x3])[:, None]
        x3 = np.repeat(x3[:, None], 81, axis=1)
        kp = schedule.gains_array(x2.ravel(), x3.ravel())[0].reshape(x2.shape)
        shade = left.contourf(x2, x3, kp, levels=15, cmap="viridis")
        left.plot(points["x2"], points["x3"], "k.", ms=1.5)
        pad(left, points["x2"], points["x3"])
        fig.colorbar(shade, ax=left, label=GAIN_LABELS["kp"])
        xy_labels(left)
        left.set_title(f"{axis}: Kp scheduled over the luggage's (X2, X3); dots: the optimised grid", fontsize=8)
        platform = None
        for case, log in case_logs.items():
            right.plot(log["time"], np.degrees(log["theta"]), lw=1.0, label=f"box, {case}")
            platform = log
        if platform is not None:
            right.plot(platform["time"], np.degrees(platform["platform"]), "k--", lw=0.8, label="robot (platform)")
        if platform is not None:
            t = np.asarray(platform["time"])
            moving = t >= t[np.argmax(np.abs(np.asarray(platform["platform"])) > 0)]
            right.fill_between(t[moving], -2.0, 2.0, color="0.9", zorder=0, label="envelope: |tilt| <= 2 deg")
        right.set(xlabel="time (s)", ylabel="tilt (deg)")
        right.set_title(f"{axis}: the adaptive controller in the paper's three experiments (simulated)", fontsize=8)
        right.legend(loc="upper right", fontsize=6.5)
        fig.tight_layout()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
        plt.close(fig)
    atomic_write_bytes(Path(path), buffer.getvalue())
