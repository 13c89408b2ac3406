"""The plot of a sensor log's replay (:func:`design.firmware.replay.replay`)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

__all__ = ["replay_figure"]


def replay_figure(result: pd.DataFrame, path, title: str) -> None:
    """Torque, gains and the filtered X3 of both runtimes over time, samples where they
    differ marked; written atomically (PNG or PDF by the suffix)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import atomic_write_bytes

    t = result["time"].to_numpy()
    fig, axes = plt.subplots(3, 1, figsize=(8.3, 8.0), sharex=True, constrained_layout=True)
    ax = axes[0]
    if "command" in result:
        ax.plot(t, result["command"], color="0.6", lw=3, label="recorded command")
    ax.plot(t, result["torque_python"], lw=1.2, label="Python")
    ax.plot(t, result["torque_c"], "--", lw=1.0, label="C")
    bad = result["differ"].to_numpy()
    if bad.any():
        ax.plot(t[bad], result["torque_c"].to_numpy()[bad], "rx", label="Python and C differ")
    ax.set_ylabel("torque [N m]")
    ax.legend(loc="best", fontsize=8)
    for g in ("kp", "ki", "kd"):
        axes[1].plot(t, result[f"{g}_python"], lw=1.2, label=f"{g} Python")
        axes[1].plot(t, result[f"{g}_c"], "--", lw=1.0, label=f"{g} C")
    axes[1].set_ylabel("gains (kp N m/rad, ki N m/(rad s), kd N m s/rad)", fontsize=8)
    axes[1].legend(loc="best", fontsize=7, ncol=3)
    axes[2].plot(t, result["x3_f_python"], lw=1.2, label="X3 filtered, Python")
    axes[2].plot(t, result["x3_f_c"], "--", lw=1.0, label="X3 filtered, C")
    axes[2].set_ylabel("X3 [1/(kg m^2)]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
