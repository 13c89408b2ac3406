"""The coupled gimbal's page of the reproduction report (matplotlib; :mod:`design.studies.coupled` computes).

:func:`coupled_page` renders two A4 pages from a :class:`design.studies.coupled.CoupledResult` (or its
JSON, reports/coupled.json) into the report's PDF object, which needs only ``save(fig)``
(:class:`design.pages.pdf.Pdf`). Tables are text, so that pdftotext finds the numbers.
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..model.coupled import AXES
from ..studies.coupled_result import PARTS, CoupledResult
from ..studies.table2 import settling_text
from .pdf import A4
from .pdf import table as report_table
from .plots import coupled_response

__all__ = ["coupled_page"]

def _table(ax, header, rows, title, size=7.0, widths=None):
    """The report's table with this page's taller rows and smaller title."""
    report_table(ax, header, rows, title, size, widths, row_scale=1.3, title_size=8)


def coupled_page(out, result) -> None:
    """Two pages: Table 2 on the coupled and the one-axis plants, the split of the excess ISE
    and the Monte Carlo on both; then what the excess comes from and one case's response
    (``result``: CoupledResult or its dict)."""
    r = result if isinstance(result, CoupledResult) else CoupledResult.from_dict(result)
    _comparison_page(out, r)
    _excess_page(out, r)


def _comparison_page(out, r: CoupledResult) -> None:
    """Table 2 on both plants, the excess ISE split, the Monte Carlo on both."""
    st, env = r.settings, r.settings["envelope"]
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, "Coupled 2-DOF gimbal: the decoupling assumption", fontsize=12, weight="bold", va="top")
    intro = (f"Both axes on one rigid-body model (outer pitch frame on the robot, inner roll frame, box and luggage; "
             f"equations from the Lagrangian), run by the pair controller (each axis its own surfaces and PID, an "
             f"estimator whose model has both of the robot's rotations) from the sensors a robot has; locking "
             f"one joint gives the other axis's one-axis plant. Table 2 with pitch {st['tilt_deg']['pitch']:g} deg and "
             f"roll {st['tilt_deg']['roll']:g} deg at once; through the other joint the joints cancel "
             f"{st['joint_tilt_deg']['pitch']:.2f} and {st['joint_tilt_deg']['roll']:.2f} deg. Envelope: overshoot <= "
             f"{env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s; ISE within "
             f"{100 * st['ise_tolerance']:g} % of the one-axis figure on the same base motion (the ratio below: at "
             "the robot's own tilt). The one-axis rows run the one-axis plant with the X the coupled "
             "bodies give with the other joint locked (the coupled inertias are assumptions, "
             "design/axes/coupled.toml), so they can differ from Table 2 of the axis reports in the last digit.")
    fig.text(0.06, 0.945, textwrap.fill(intro, 115), fontsize=8, va="top")
    gs = fig.add_gridspec(3, 1, height_ratios=[3.0, 1.7, 2.2], left=0.06, right=0.97, top=0.83,
                          bottom=0.17, hspace=0.38)
    rows = [[t["case"], t["axis"], t["sensors"], f"{t['one_axis']['overshoot_deg']:.2f}",
             f"{t['coupled']['overshoot_deg']:.2f}", settling_text(t["one_axis"]), settling_text(t["coupled"]),
             f"{t['one_axis']['ise']:.3e}", f"{t['coupled']['ise']:.3e}", f"{t['ise_ratio']:.3f}",
             "yes" if t["inside"] else "NO", f"{100 * abs(t['one_axis']['x3_error_end']):.1f}",
             f"{100 * abs(t['coupled']['x3_error_end']):.1f}"] for t in r.table2]
    _table(fig.add_subplot(gs[0]), ["case", "axis", "sensors", "overshoot\n1-ax (deg)", "overshoot\ncpl (deg)",
                                 "settling\n1-ax (s)", "settling\ncpl (s)", "ISE 1-ax\n(rad^2 s)", "ISE cpl\n(rad^2 s)",
                                 "ISE ratio\ncpl/1-ax (-)", "cpl inside\nenvelope", "|X3 error|\n1-ax (%)",
                                 "|X3 error|\ncpl (%)"],
           rows, "Table 2 on the one-axis (1-ax) and the coupled (cpl) plant; |X3 error|: the estimate's at the end")
    tilt, base = r.joint_tilt_ratios(), r.base_motion_ratios()
    dec = [[d["case"], d["axis"], f"{100 * (d['ise_ratio'] - 1):+.1f}"] + [f"{100 * d['parts'][k]:+.1f}" for k in PARTS]
           + [f"{tilt[d['case'], d['axis']]:.3f}", f"{base.get((d['case'], d['axis']), float('nan')):.3f}",
              _gain_range(d), f"{d['own_platform_ratio']:.3f}"] for d in r.decomposition]
    factors = list(r.decomposition[0].get("true_x_ratio_by_gain_factor", {})) or ["-"]
    heads = ["ratio at\njoint tilt (-)", "same base\nmotion (-)", f"gains x{factors[0]}\nto x{factors[-1]} (-)",
             "own platform\nonly (-)"]
    _table(fig.add_subplot(gs[1]), ["case", "axis", "excess\n(%)"] + [f"{k}\n(%)" for k in PARTS] + heads, dec,
           "The excess ISE split (exact sensors, % of the one-axis ISE); ratio at joint tilt, same base motion (the "
           "sign-off's):\nagainst those one-axis runs; gains: at joint tilt, both true X, the gains scaled; own "
           "platform only: the other platform axis still")
    ax = fig.add_subplot(gs[2])
    mc = r.montecarlo
    if mc:
        _table(ax, ["sensors", "axis", "boxes", "inside\n1-ax (%)", "inside\ncpl (%)", "P95 overshoot\n1-ax (deg)",
                    "P95 overshoot\ncpl (deg)", "ISE ratio\nmedian (-)", "ISE ratio\nP95 (-)",
                    "P95 |X3 err.|\n1-ax (%)", "P95 |X3 err.|\ncpl (%)", "cpl, 1-ax\nestimators (%)"],
               _mc_rows(mc, env),
               f"Monte Carlo: {mc['runs']} random boxes, the same luggage and noise on both plants; "
               f"{mc['runs'] - mc['non_physical']} of them real rigid bodies",
               widths=[0.06, 0.055, 0.075, 0.075, 0.075, 0.1, 0.1, 0.08, 0.075, 0.1, 0.1, 0.105])
    else:
        ax.axis("off")
        ax.set_title("Monte Carlo: not run", loc="left", fontsize=8)
    fig.text(0.04, 0.125, textwrap.fill(_columns_note(r), 160), fontsize=7, va="top")
    out.save(fig)


def _gain_range(d: dict) -> str:
    """The ratio at the joint's tilt (true X) over the gain factors, lowest to highest."""
    v = list(d.get("true_x_ratio_by_gain_factor", {}).values())
    return f"{min(v):.3f}-{max(v):.3f}" if v else "-"


def _mc_rows(mc: dict, env: dict) -> list[list[str]]:
    """Per sensors and axis two rows: over the boxes that are real rigid bodies (computed from the per-box
    figures, where the result has them) and over every box drawn (the study's summary)."""
    import numpy as np

    # the per-box figures and bodies, where the result carries them (a study's JSON does)
    rigid = np.asarray(mc["bodies"]["physical"], bool) if "bodies" in mc else None
    out = []
    for key, s in mc["summary"].items():
        if key.endswith("/both"):
            continue
        sensors, axis = key.split("/")
        runs = mc.get("per_run", {}).get(key) if rigid is not None else None
        if runs is not None:
            one, cpl = ({k: np.asarray(v, float)[rigid] for k, v in runs[side].items()}
                        for side in ("one_axis", "coupled"))
            inside = lambda d: 100 * np.mean((d["overshoot_deg"] <= env["overshoot_deg"])  # noqa: E731
                                             & (d["settling_s"] <= env["settling_s"]))
            ratio = cpl["ise"] / one["ise"]
            p95 = lambda v: float(np.percentile(v, 95))  # noqa: E731
            out.append([sensors, axis, f"rigid {int(rigid.sum())}", f"{inside(one):.1f}", f"{inside(cpl):.1f}",
                        f"{p95(one['overshoot_deg']):.2f}", f"{p95(cpl['overshoot_deg']):.2f}",
                        f"{np.median(ratio):.3f}", f"{p95(ratio):.3f}", f"{100 * p95(np.abs(one['x3_error_end'])):.1f}",
                        f"{100 * p95(np.abs(cpl['x3_error_end'])):.1f}", "-"])
        out.append([sensors, axis, f"all {mc['runs']}", f"{100 * s['inside_one_axis']:.1f}",
                    f"{100 * s['inside_coupled']:.1f}", f"{s['overshoot_p95_one_axis_deg']:.2f}",
                    f"{s['overshoot_p95_coupled_deg']:.2f}", f"{s['ise_ratio_median']:.3f}",
                    f"{s['ise_ratio_p95']:.3f}",
                    f"{100 * s['x3_error_end_p95_one_axis']:.1f}", f"{100 * s['x3_error_end_p95_coupled']:.1f}",
                    _pct_or_dash(s.get("x3_error_end_p95_coupled_one_axis_estimator"))])
    return out


def _columns_note(r: CoupledResult) -> str:
    """Every column of the page's tables, and which Monte Carlo boxes the rows count."""
    env, mc = r.settings["envelope"], r.montecarlo
    text = ("Columns: overshoot: the box's largest tilt past the platform's motion (deg); settling: to the last exit "
            "from the band ('none': never left it); ISE: the integral of the tilt squared; ISE ratio: coupled / "
            f"one-axis ISE of the same box and case; inside (envelope): overshoot <= {env['overshoot_deg']:g} deg and "
            f"settling <= {env['settling_s']:g} s (cpl inside: on the coupled plant; the Monte Carlo's: share of the "
            "boxes); |X3 error|: |X3 estimate / X3 - 1| at the end of the run, always absolute; P95: the 95th "
            "percentile over the boxes; excess: ISE ratio - 1, split into the parts named (one effect removed at a "
            "time); cpl, one-axis estimators: P95 |X3 error| on the coupled plant with each axis's one-axis "
            "estimator in place of the pair's.")
    if mc:
        text += (f" Boxes: 'rigid': the {mc['runs'] - mc['non_physical']} draws that are a real rigid body on the "
                 "coupled model; 'all': every draw of the one-axis Monte Carlo, run as drawn, the "
                 f"{mc['non_physical']} that are no real rigid body (a central moment of the drawn inertia below 0; "
                 "their mass matrices still positive definite) included: figures over them are no real gimbal's"
                 + (f"; {mc['luggage_not_realizable']} of all are no rigid parcel on the empty box (the luggage is no "
                    "one rigid piece on it), kept in the rigid rows where the loaded body is real"
                    if "luggage_not_realizable" in mc else "")
                 + (f"; {mc['height_cut']} had the luggage's height spread cut to keep the inner body real" if
                    "height_cut" in mc else "")
                 + ". '-': not computed per box (the study keeps that figure over all boxes only). The sign-off's "
                 "ISE reference: 'same base motion'.")
    return text


def _pct_or_dash(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def _base_motion_note(r: CoupledResult) -> str:
    """The ISE on the same base motion, the sign-off's reference: Table 2 and the Monte Carlo, per axis."""
    base, split = r.base_motion_ratios(), (r.montecarlo or {}).get("split", {})
    parts = []
    for a in AXES:
        t2 = [v for (_, axis), v in base.items() if axis == a]
        mc = split.get(a, {}).get("base_motion")
        if t2 and mc:
            true_x = split[a]["base_motion_true_x"]["within_tolerance"]
            bare = split[a].get("base_motion_true_x_without_products")
            off = split[a].get("base_motion_without_feedforward")
            parts.append(f"{a} Table 2 {min(t2):.3f} to {max(t2):.3f}, the Monte Carlo's boxes "
                         f"{100 * mc['within_tolerance']:.1f} % in band (P95 {mc['p95']:.3f}, {mc['min']:.2f}-"
                         f"{mc['max']:.2f}"
                         + (f"; without the products feed-forward {100 * off['within_tolerance']:.1f} %" if off else "")
                         + f"; with the true X and no feed-forward {100 * true_x:.1f} %"
                         + (f", and without the bodies' products of inertia {100 * bare['within_tolerance']:.1f} %"
                            if bare else "") + ")")
    return ("On the same base motion (the sign-off's reference: the one-axis plant whose base moves as the joint's "
            "does, exact sensors): " + "; ".join(parts) + ".") if parts else ""


def _mujoco_note(r: CoupledResult) -> str:
    """Table 2 on the gimbal built in MuJoCo, beside the coupled plant's figures."""
    m = r.mujoco
    if not m or "table2" not in m:
        return "MuJoCo: not run" + (f" ({m['skipped']})" if m and "skipped" in m else "") + "."
    exact = [t for t in m["table2"] if t["sensors"] == "exact"]
    cases = ", ".join(f"{t['case']} {t['axis']} {t['overshoot_deg_mujoco']:.2f}" for t in exact)
    return (f"The same gimbal built in {m['engine']} from the configuration (generated MJCF; its mass matrix and bias "
            "forces equal the project's to 1e-14, tests/test_mujoco.py), Table 2 through the runtime: "
            f"{'inside' if m['inside'] else 'NOT inside'} the envelope in every case; overshoot (deg, exact sensors) "
            f"{cases}; the largest difference from the coupled plant's {m['overshoot_difference_max_deg']:.1g} deg.")


def _excess_page(out, r: CoupledResult) -> None:
    """What the excess ISE comes from, and one case's response on both plants."""
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.975, "Coupled 2-DOF gimbal: where the excess comes from", fontsize=12, weight="bold", va="top")
    notes = [f"{d['case']} {d['axis']}: {d['cause']}: {d['cause_text']}; the design would need: {d['remedy']}."
             for d in r.outside()]
    paragraphs = (["Outside the ISE tolerance at the joint's tilt alone (one effect removed at a time, the table of "
                   "the excess ISE split on the previous page; on the same base motion, the sign-off's, the ratio "
                   "column there):"] + notes if notes else []) \
        + [_base_motion_note(r), r.gain_note(), r.estimator_note(), _mujoco_note(r)]
    text = "\n\n".join(textwrap.fill(p, 110) for p in paragraphs if p)
    fig.text(0.06, 0.945, text, fontsize=8, va="top")
    gs = fig.add_gridspec(2, 1, left=0.1, right=0.95, top=0.5, bottom=0.06, hspace=0.35)
    coupled_response(r, [fig.add_subplot(gs[i]) for i in range(len(AXES))])
    out.save(fig)
