"""The plots of the studies' results (matplotlib), for a user's notebook and the review pages alike.

Each takes a result object and matplotlib axes (made on a new figure where None) and returns the
axes; the review pages draw with the same functions, so what a user plots is what a reviewer reads.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fit.paper import TABLE2_ENVELOPE  # noqa: E402
from ..runtime.contract import AXES  # noqa: E402
from .pdf import MIN_FONT_PT, pad, plain_log_ticks, xy_labels  # noqa: E402

__all__ = ["table2_overshoot", "montecarlo_distributions", "validation_maps", "coupled_response"]


def table2_overshoot(result, axis: str, ax=None):
    """Overshoot per Table 2 case and controller (:class:`design.studies.table2.Table2Result`) of
    one axis, against the paper's envelope and its measured values."""
    if ax is None:
        _, ax = plt.subplots()
    rows = result.select(axis)
    cases = list(dict.fromkeys(r["case"] for r in rows))
    runs = list(dict.fromkeys((r["controller"], r.get("sensors", "exact")) for r in rows))
    width = 0.8 / (len(runs) + 1)
    for j, (controller, sensors) in enumerate(runs):
        values = [next(r["overshoot_deg"] for r in rows if r["case"] == c and r["controller"] == controller
                       and r.get("sensors", "exact") == sensors) for c in cases]
        ax.bar(np.arange(len(cases)) + j * width, values, width,
               label=controller + (", noisy" if sensors == "noisy" else ""))
    ax.bar(np.arange(len(cases)) + len(runs) * width, [result.paper[axis][c]["overshoot_deg"] for c in cases], width,
           color="k", label="paper, measured")
    ax.axhline(result.envelope["overshoot_deg"], color="r", ls=":", label="envelope")
    ax.set_xticks(np.arange(len(cases)) + 0.4 - width / 2, cases)
    ax.set(ylabel="overshoot (deg)", title=f"Table 2, {axis}")
    ax.legend(fontsize=MIN_FONT_PT)
    return ax


def montecarlo_distributions(mc, axes=None):
    """Overshoot, settling and the X3 estimate's error over the boxes of one axis's Monte Carlo
    (:class:`design.studies.montecarlo.AxisMonteCarlo`), Table 2 test, exact and noisy sensors
    (3 x 2 axes); red dotted: the envelope's limit."""
    if axes is None:
        _, axes = plt.subplots(3, 2)
    env = TABLE2_ENVELOPE
    worst = max(100 * np.max(np.abs(mc.figures("table2", sensors)[f"x3_error_{n}"]))
                for sensors in ("exact", "noisy") for n in ("end_of_loading", "end_of_motion", "end"))
    x3_bins = np.linspace(0, max(10.0, 10 * np.ceil(worst / 10)), 41)  # every box on the axis, the worst too
    for col, sensors in enumerate(("exact", "noisy")):
        run = mc.figures("table2", sensors, "adaptive")
        true = mc.figures("table2", sensors, "true-x")
        ax = axes[0, col]
        bins = np.linspace(0, env["overshoot_deg"], 41)
        ax.hist(run["overshoot_deg"], bins, alpha=0.7, label="adaptive")
        ax.hist(true["overshoot_deg"], bins, histtype="step", color="k", label="true X given")
        ax.axvline(env["overshoot_deg"], color="r", ls=":")
        ax.set(xlabel="overshoot (deg)", ylabel="boxes", title=f"Table 2 test, {sensors} sensors")
        ax.legend(loc="upper left", fontsize=MIN_FONT_PT)
        ax = axes[1, col]
        ax.hist(run["settling_s"], np.linspace(0, env["settling_s"], 41), alpha=0.7)
        ax.axvline(env["settling_s"], color="r", ls=":")
        ax.set(xlabel="settling (s)", ylabel="boxes", title=f"settling, {sensors} sensors (0: never left the band)")
        ax = axes[2, col]
        for name, label in (("end_of_loading", "end of loading"), ("end_of_motion", "end of the first motion"),
                            ("end", "end of the run")):
            ax.hist(100 * np.abs(run[f"x3_error_{name}"]), x3_bins, histtype="step", label=label)
        ax.set_yscale("log")  # the few boxes of the tail stay visible
        plain_log_ticks(ax)  # 1, 10, 100 at the tick size (a superscript would be 70 % of it)
        ax.set(xlabel="|X3 estimate / X3 - 1| (%)", ylabel="boxes (log scale)",
               title=f"X3 estimate error, {sensors} sensors")
        ax.legend(loc="upper right", fontsize=MIN_FONT_PT)
    return axes


def validation_maps(result, axes=None):
    """The cost increase of the scheduled gains against the point optimum, their Ms and phase margin
    over the validation grid (:class:`design.studies.validation.ValidationResult`), 3 axes; circles:
    the 8 worst points."""
    if axes is None:
        _, axes = plt.subplots(3, 1)
    v = result.to_frame()
    fig = axes[0].figure
    cost = v["cost_increase_pct"]
    # negative costs (gains past one of the point's Ms bounds, nominal or corner) and positive ones apart: white at 0
    # (a few 1e-8 % below 0 are the solver's tolerance, not a bound: they stay on the one-sided scale)
    norm = (matplotlib.colors.TwoSlopeNorm(0.0, float(cost.min()), float(cost.max()))
            if cost.min() < -1e-3 and cost.max() > 0 else None)
    for ax, col, label, cmap in ((axes[0], "cost_increase_pct", "cost increase against the point optimum (%)",
                                  "RdBu_r" if norm is not None else "magma_r"),
                                 (axes[1], "ms", "Ms of the scheduled gains (-)", "viridis"),
                                 (axes[2], "phase_margin_deg", "phase margin of the scheduled gains (deg)", "viridis")):
        sc = ax.scatter(v["x2"], v["x3"], c=v[col], cmap=cmap, s=6, norm=norm if col == "cost_increase_pct" else None)
        bar = fig.colorbar(sc, ax=ax, label=label)
        if col == "cost_increase_pct" and norm is not None:  # both sides labelled, however small the positive one
            lo, hi = float(cost.min()), float(cost.max())
            bar.set_ticks([lo, lo / 2, 0.0, hi / 2, hi])
            bar.set_ticklabels([f"{t:.2g}" for t in (lo, lo / 2, 0.0, hi / 2, hi)])
        xy_labels(ax)
        pad(ax, v["x2"], v["x3"])
        ax.set_title(label)
    worst = result.worst(8)
    axes[0].plot(worst["x2"], worst["x3"], "o", mfc="none", mec="k" if norm is not None else "r", ms=9)
    tighter = ("\nblue: below 0, where the gains break one of the point's Ms bounds (nominal or corner)"
               if norm is not None else "")
    axes[0].set_title("cost increase against the point optimum (%); circles: the 8 worst points" + tighter)
    return axes


def coupled_response(result, axes=None):
    """One Table 2 case's box tilt on the coupled and the one-axis plant during the platform's
    motion (:class:`design.studies.coupled_result.CoupledResult`), one axis per joint."""
    if axes is None:
        _, axes = plt.subplots(len(AXES), 1)
    st = result.settings
    t = np.asarray(result.series["time"])
    t0, t1 = st.get("motion_s", (t[0], t[-1]))
    window = (t >= t0 - 0.5) & (t <= t1 + 2.0)
    for ax, a in zip(axes, AXES):
        ax.plot(t[window], np.degrees(result.series["one_axis"][a])[window], lw=0.8, label="one-axis")
        ax.plot(t[window], np.degrees(result.series["coupled"][a])[window], lw=0.8, ls="--", label="coupled")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{a} tilt of the box (deg)")
        ax.set_title(f"{result.series['case']}, {a}, during the platform's motion (exact sensors)", loc="left",
                     fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=MIN_FONT_PT)
    return axes
