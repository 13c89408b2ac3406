"""The loading page of an axis report: the front between the loading sag and the corner Ms over a grid of
PIDs (reports/front.json, design/studies/front.py), with the product's sag and the limit the sign-off
derives from it."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..studies.front import as_array, front_limit  # noqa: E402
from .inputs import AxisInputs  # noqa: E402
from .pdf import A4, Pdf, para, table, table_bottom  # noqa: E402

CURVES = {"loaded": ("the loaded box's gains from the start (Ms on the loaded box)", "tab:blue"),
          "both": ("one PID through the loading (Ms on the loaded and the empty box)", "tab:orange"),
          "design_box": ("the first, within the configuration's gain bounds", "tab:green")}


def front_page(out: Pdf, r: AxisInputs) -> None:
    """Both fronts, every PID tried, the product's worst sag; a table of the fronts."""
    from ..studies.signoff import loading_sag, sag_limit

    cfg, f = r.cfg, r.front
    bound = cfg.objective.service_max_sensitivity
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.965, f"Loading, {cfg.axis} axis: what a PID can do for the sag, against its robustness",
             fontsize=13, weight="bold", va="top")
    gains = np.asarray(f["gains"])
    grid = ", ".join(f"{name} {gains[k].min():.2g}-{gains[k].max():.3g} ({len(np.unique(gains[k]))} values)"
                     for k, name in enumerate(("Kp", "Ki", "Kd")))
    para(fig, 0.06, 0.94, (
        f"Table 2's {f['case']} box ({f['holding_nm']:.2f} N m of holding torque) is placed with the box level and "
        "the integrator empty; every PID of a log grid of gains (" + grid + ") meets it from the start with the "
        "true X and exact sensors, and its Ms is taken at the 16 loop corners of [uncertainty] (torque lag, delay, "
        "damping, torque constant; inf where a corner loop is unstable). Two fronts, the smallest sag within each "
        "Ms: with the loaded box's gains from the start, as an estimator that knew the box at once would give them, "
        "and with one PID on both the loaded and the empty box, as the adaptive controller has before its estimate "
        "moves (the sag comes within the first second, before the estimator has found the box). The sign-off's "
        "loading limit is the envelope's 2 deg where the first front reaches it within the service Ms, its sag "
        "there where not."), size=7.5, width=140)
    ax = fig.add_axes([0.1, 0.42, 0.84, 0.4])
    ms_both = np.maximum(as_array(f["ms_loaded"]), as_array(f["ms_empty"]))
    sag = as_array(f["sag_deg"])
    ax.scatter(np.minimum(ms_both, 10), sag, s=2, color="0.8", label="every PID tried (Ms on both boxes)")
    for name, (label, colour) in CURVES.items():
        pts = [(p["ms"], p["sag_deg"]) for p in f["fronts"].get(name, []) if p["sag_deg"] is not None]
        if pts:
            ax.plot(*zip(*pts), "o-", color=colour, label=label)
    case, sensors, product = max(loading_sag(cfg, r.table2), key=lambda s: s[2]) if r.table2 else (None, None, None)
    if product is not None:
        ax.axhline(product, color="r", ls="--", lw=1, label=f"the product: {product:.2f} deg ({case}, {sensors})")
    limit = sag_limit(cfg, f)
    ax.axhline(limit.bound, color="k", ls=":", lw=1, label=f"the sign-off's limit: {limit.label()}")
    ax.axvline(bound, color="k", ls="-.", lw=0.8, label=f"service Ms bound {bound:g}")
    ax.set(xlim=(1.0, 4.5), ylim=(0, max(10.0, 1.1 * (product or 0))), xlabel="corner Ms, max",
           ylabel=f"sag while the {f['case']} box is loaded (deg)")
    ax.legend(fontsize=7, loc="upper right")
    rows = []
    for k, bound_k in enumerate(p["ms_bound"] for p in f["fronts"]["loaded"]):
        cells = [f"{bound_k:g}"]
        for name in CURVES:
            p = f["fronts"][name][k]
            cells += (["-", "-"] if p["sag_deg"] is None else
                      [f"{p['sag_deg']:.2f}", " / ".join(f"{g:.3g}" for g in p["gains"])])
        rows.append(cells)
    t = table(fig.add_axes([0.04, 0.2, 0.92, 0.16]),
              ["Ms\nbound", "loaded box's\ngains (deg)", "Kp / Ki / Kd", "one PID\n(deg)", "Kp / Ki / Kd",
               "in the gain\nbounds (deg)", "Kp / Ki / Kd"],
              rows, "The fronts: the smallest sag within each corner Ms bound, and the PID that reaches it", size=6.5,
              widths=[0.07, 0.11, 0.2, 0.09, 0.2, 0.11, 0.22])
    best = front_limit(f, bound)
    boxed = front_limit(f, bound, "design_box")
    para(fig, 0.06, table_bottom(fig, t) - 0.015, (
        f"At the service bound Ms {bound:g} the first front reaches {best:.2f} deg, within the configuration's gain "
        f"bounds {boxed:.2f} deg (the limit is the first: what any PID can do, the bounds being the design's choice); "
        + (f"the product's {product:.2f} deg is {product / best:.1f} times it: the schedule's gains at the empty box "
           "meet the sag (the second front), and the design does not yet weigh the loading at them. "
           if product is not None else "")
        + "The PIDs of the front trade the platform test's response for the sag (high Ki); the front bounds what "
        "the loading alone allows, not a design."), size=7.5, width=140)
    out.save(fig)
