"""The pages of an axis report that show the closed loop: validation between grid points, Table 2 and the
Monte Carlo, robustness in service, margins, and the X1 study."""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullFormatter  # noqa: E402

from ..config import GAIN_NAMES  # noqa: E402
from ..fit.paper import TABLE2_ENVELOPE  # noqa: E402
from .inputs import AxisInputs
from .pdf import A4, Pdf, para, pid_text, table, table_bottom
from .plots import montecarlo_distributions, validation_maps


def table2_montecarlo_page(out: Pdf, r: AxisInputs) -> None:
    """Table 2 of this axis beside the paper's, and the Monte Carlo's summary, on one page."""
    fig = plt.figure(figsize=A4)
    if r.table2 is not None:
        _axis_table2(fig, r)
    if r.montecarlo is not None:
        _montecarlo_table(fig, r, top=0.565 if r.table2 is not None else 0.92)
    out.save(fig)


def _axis_table2(fig, r: AxisInputs) -> None:
    """Table 2 of this axis: ours (exact and noisy sensors, the oracle) beside the paper's measured values."""
    from ..studies.table2 import settling_text

    t2, axis = r.table2, r.cfg.axis
    rows = []
    for case in r.cfg.cases:
        got = {(q["controller"], q["sensors"]): q for q in t2.rows if q["axis"] == axis and q["case"] == case.name}
        for label, key in (("adaptive", ("adaptive", "exact")), ("adaptive, noisy sensors", ("adaptive", "noisy")),
                           ("oracle (gains for the true X)", ("oracle", "exact")), ("fixed PID", ("fixed", "exact"))):
            q = got[key]
            rows.append([case.name, label, f"{q['sag_deg']:.2f}", f"{q['overshoot_deg']:.2f}", settling_text(q),
                         f"{q['ise']:.3e}"])
        paper = t2.paper[axis][case.name]
        rows.append([case.name, "paper, measured (Sim & Jin Table 2)", "-", f"{paper['overshoot_deg']:.2f}",
                     f"{paper['settling_s']:.2f}", "-"])
    env = t2.envelope
    table(fig.add_axes([0.05, 0.6, 0.9, 0.35]), ["case", "controller", "sag while\nloaded (deg)", "overshoot (deg)",
                                                  "settling (s)", "ISE (rad^2 s)"], rows,
           f"Table 2, {axis}: the platform test (paper envelope: overshoot <= {env['overshoot_deg']:g} deg, settling "
           f"<= {env['settling_s']:g} s)", size=7, widths=[0.12, 0.34, 0.13, 0.14, 0.13, 0.14])
    para(fig, 0.05, 0.64, "Settling: from the start of each platform motion to the last exit from the band (5 % of "
          "the platform tilt), the longer of tilt and return; sag while loaded: the largest |theta| before the "
          "platform moves; 'none': the box never left the band; 'not settled': "
          f"it had not come back when the run ended. Fixed PID: the paper's {pid_text()}. Simulation on this "
          "toolchain's plant; the paper's values are its measurements on the hardware.", size=7.5, width=130)


def _montecarlo_table(fig, r: AxisInputs, top: float) -> None:
    """The Monte Carlo's summary below ``top`` (a share of the page height)."""
    mc, env = r.montecarlo, TABLE2_ENVELOPE
    rows = []
    for key, s in mc.summary.items():
        if key.startswith(("load-change", "uncertain")):  # the load change below, the uncertainty on its own page
            continue
        rows.append([key, f"{100 * s['inside_envelope']:.1f}" if "inside_envelope" in s else "-",
                     s["overshoot_p95_deg"], s.get("overshoot_p95_true_x_deg", "-"), s["overshoot_max_deg"],
                     s.get("settling_p95_s", "-"), 100 * s["x3_error_end_median"], 100 * s["x3_error_end_p95"],
                     s.get("ise_over_oracle_p95", "-")])
    height = 0.16 + 0.022 * max(0, len(rows) - 4)  # the rows beyond the main grid's four
    table(fig.add_axes([0.04, top - height, 0.92, height]),
           ["test / sensors", "inside\n(%)", "P95 overshoot\n(deg)", "P95 overshoot,\ntrue X (deg)",
            "max overshoot\n(deg)", "P95 settling\n(s)", "X3 error, end\nof run, med. (%)",
            "X3 error, end\nof run, P95 (%)", "ISE / oracle\nP95 (-)"], rows,
           f"Monte Carlo of the whole chain: {mc.runs} random boxes (seed {mc.seed})", size=7,
           widths=[0.14, 0.08, 0.11, 0.12, 0.11, 0.1, 0.11, 0.11, 0.12])
    st = mc.settings
    lines = [f"Luggage drawn uniformly: mass {st['mass'][0]:g}-{st['mass'][1]:g} kg, centre of gravity "
             f"{st['cg_depth'][0]:g}-{st['cg_depth'][1]:g} m below the axis, holding torque "
             f"{st['offset'][0]:g} to {st['offset'][1]:g} of the domain's at that load.",
             f"table2: loading, {r.cfg.experiment.settle:g} s settling, the platform test of Table 2; inside: "
             f"overshoot <= {env['overshoot_deg']:g} deg and settling <= {env['settling_s']:g} s. stairs: the stair "
             "profile of the configuration. exact: every sensor exact; noisy: IMU angle 0.05 deg, gyro 0.25 deg/s, no "
             "measured angular acceleration. true X: the same runs with the box's true X given to the scheduler. "
             "X3 error: |X3 estimate / X3 - 1| at the end of the run (the stairs' sign-off row and the stairs page "
             "take it at the end of the first motion: the tilt onto the flight, or where the stairs only sway "
             "the axis (roll) the sway's end). ISE / oracle: against the "
             "design NLP's gains for the box's true X. coloured: the noisy set with the IMU's noise correlated over "
             "20 ms and biased 0.1 deg, 0.2 deg/s. outside-: as many boxes outside the design domain (0-2 kg more "
             "luggage than the heaviest level, offset up to 1.2 of the domain's holding torque, each held within "
             "90 % of the torque limit): the scheduler clamps their estimate into the domain; not designed for, "
             "stated."]
    for sensors in ("exact", "noisy"):
        s = mc.summary[f"load-change/{sensors}"]
        lines.append(f"Load change mid-climb ({st['change_mass']:g} kg), {sensors} sensors: X3 estimate within 5 % "
                     f"after P95 {s['x3_settle_p95_s']:.2f} s, at most {s['x3_settle_max_s']:.2f} s; "
                     f"{100 * s['settled_share']:.1f} % of the runs within 5 % at the end.")
    y = top - height + 0.02
    for line in lines:
        para(fig, 0.06, y, line, size=7.5, width=130)
        y -= 0.0125 * (1 + len(textwrap.wrap(line, 130)))


def robustness_page(out: Pdf, r: AxisInputs) -> None:
    """Robustness in service: the Monte Carlo's distributions, and Ms when the estimate is wrong."""
    from ..studies.signoff import robust_ms

    mc = r.montecarlo
    fig, axes = plt.subplots(3, 2, figsize=A4)
    montecarlo_distributions(mc, axes)
    error = mc.summary["table2/noisy"]["x3_error_end_p95"]
    ms, x2, x3, more = robust_ms(r.cfg, r.schedule, error)
    ms3, _, _, more3 = robust_ms(r.cfg, r.schedule, 3 * error)
    load = mc.summary["table2/noisy"]["x3_error_end_of_loading_p95"]
    ms_load, _, _, more_load = robust_ms(r.cfg, r.schedule, load)
    title = (f"Robustness in service: {mc.runs} random boxes (reports/montecarlo.json); red dotted: the envelope's "
             f"limit. Ms on the true plant (every level, 5 X2 from edge to edge) with the scheduler's X3 off by "
             f"+-{100 * error:.1f} % and X2 by as much of the half-width, alone and together (the noisy sensors' P95 "
             f"error at the end of the run): <= {ms:.3f} (at X2 {x2:.3g} 1/s^2, X3 {x3:.4g} 1/(kg m^2)), at most "
             f"+{more:.3f} over the right X; off by 3 x that: <= {ms3:.3f} (+{more3:.3f}); off by +-{100 * load:.1f} % "
             f"(the P95 error at the end of the loading, as the platform starts): <= {ms_load:.3f} (+{more_load:.3f}).")
    fig.suptitle(textwrap.fill(title, 125), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.945))
    out.save(fig)


def margins_page(out: Pdf, r: AxisInputs) -> None:
    """Bode plot of L(jw) with the scheduled gains at each luggage level (X2 = 0), and the margins."""
    from ..model.loop import dense_grid, is_stable, loop_response
    from ..studies.signoff import level_margins

    lm = level_margins(r.cfg, r.schedule)
    w = dense_grid(1e-1, 1e3, 2000)
    fig = plt.figure(figsize=A4)
    mag_ax, ph_ax = fig.add_axes([0.1, 0.77, 0.62, 0.18]), fig.add_axes([0.1, 0.55, 0.62, 0.18])
    for q, color in zip(lm.itertuples(), plt.cm.plasma(np.linspace(0, 0.85, len(lm)))):
        re, im = loop_response(q.kp, q.ki, q.kd, q.x1, q.x3, w, r.cfg.loop_constants)
        mag_ax.semilogx(w, 20 * np.log10(np.hypot(re, im)), color=color, label=f"{q.mass_kg:g} kg, {q.x3:g}")
        ph_ax.semilogx(w, np.degrees(np.unwrap(np.arctan2(im, re))), color=color)
    mag_ax.axhline(0, color="k", lw=0.5)
    ph_ax.axhline(-180, color="k", lw=0.5)
    c = r.cfg.loop_constants
    mag_ax.set(xlabel="frequency (rad/s)", ylabel="|L(jw)| (dB)",
               title=f"{r.cfg.axis}: open loop L = C P lag e^(-s Td), scheduled gains, X2 = 0")
    ph_ax.set(xlabel="frequency (rad/s)", ylabel="phase of L (deg)")
    for ax in (mag_ax, ph_ax):  # 0.1, 1, 10 at the tick size (10 with a superscript exponent is drawn at 70 % of it)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    mag_ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, title="luggage, X3 (1/(kg m^2))",
                  title_fontsize=7)
    table(fig.add_axes([0.05, 0.24, 0.9, 0.19]),
           ["luggage\n(kg)", "X3\n(1/(kg m^2))", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))", "Kd\n(N m s/rad)",
            "gain margin\n(dB)", "phase margin\n(deg)", "at crossover\n(rad/s)", "delay margin\n(ms)", "Ms\n(-)"],
           [[f"{q.mass_kg:g}", q.x3, q.kp, q.ki, q.kd, q.gain_margin_db, q.phase_margin_deg, q.crossover,
             1e3 * q.delay_margin_s, q.ms] for q in lm.itertuples()],
           "Margins at each luggage level: the phase margin at the crossover where it is smallest in magnitude,\n"
           "the delay margin the smallest over all crossovers (python-control's margin() and stability_margins()\n"
           "agree, tests/test_signoff.py)",
           size=7)
    join = lambda values, fmt: " / ".join(fmt.format(v) for v in values)  # noqa: E731
    rows = [[f"{q.mass_kg:g}", str(len(q.crossovers)), join([w_ for w_, _ in q.crossovers], "{:.4g}"),
             join([pm for _, pm in q.crossovers], "{:.4g}"),
             join([1e3 * np.radians(pm % 360) / w_ for w_, pm in q.crossovers], "{:.4g}"),
             "yes" if is_stable(q.kp, q.ki, q.kd, q.x1, q.x3, c) else "NO"] for q in lm.itertuples()]
    table(fig.add_axes([0.05, 0.08, 0.9, 0.16]), ["luggage (kg)", "crossovers", "frequencies (rad/s)",
                                                   "phase margins (deg)", "delay margins (ms)", "closed loop stable"],
           rows, "Every gain crossover (|L| = 1) at each level, in the order of frequency", size=7,
           widths=[0.1, 0.09, 0.22, 0.22, 0.22, 0.15])
    para(fig, 0.05, 0.07, "A crossover's phase margin is 180 deg + arg L wrapped to (-180, 180] (MATLAB's allmargin, "
          "python-control): a negative one where |L| rises through 1 over the pendulum's resonance is no instability "
          "(the closed loop's poles decide, last column); a delay turns L clockwise only, so there it must add "
          f"360 deg + PM. C: PID with a derivative filter of {1e3 * c.d_filter:g} ms; P: the pendulum of the "
          f"level's X; lag: the motor's torque lag, {1e3 * c.torque_lag:g} ms; Td: the loop delay, "
          f"{1e3 * c.delay:g} ms.", size=7)
    out.save(fig)


def margin_maps_page(out: Pdf, r: AxisInputs) -> None:
    """The margin maps on a page of their own (a report without the validation: its table's page has them)."""
    fig, axes = plt.subplots(3, 1, figsize=A4)
    _margin_maps(fig, axes, r)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    out.save(fig)


def _margin_maps(fig, axes, r: AxisInputs, top: float = 0.985) -> None:
    """Gain, phase and delay margins of the scheduled gains over the whole domain (the validation's denser
    grid where it was run, else the design grid), each map with its worst point named."""
    from ..studies.signoff import GAIN_MARGIN_DB, PHASE_MARGIN_DEG, domain_margins
    from .pdf import pad, xy_labels

    if r.validation is not None and "x1" in r.validation.to_frame():
        pts, where = r.validation.to_frame(), f"the validation grid ({len(r.validation.to_frame())} points)"
    else:
        pts, where = r.points, f"the design grid ({len(r.points)} points)"
    m = domain_margins(r.cfg, r.schedule, pts)   # what the sign-off's margin rows hold to their limits
    x2, x3 = m["x2"].to_numpy(), m["x3"].to_numpy()
    gm, pm, dm = m["gain_margin_db"].to_numpy(), m["phase_margin_deg"].to_numpy(), 1e3 * m["delay_margin_s"].to_numpy()
    delay_ms = 1e3 * max(r.cfg.uncertainty.loop_delay)
    lines = []
    for ax, v, label, limit in ((axes[0], gm, "gain margin (dB)", f">= {GAIN_MARGIN_DB:g} dB"),
                                (axes[1], pm, "phase margin (deg)", f">= {PHASE_MARGIN_DEG:g} deg"),
                                (axes[2], dm, "delay margin (ms)", f"> {delay_ms:g} ms, the delay range")):
        finite = np.isfinite(v)
        shown = np.where(finite, v, np.nan)
        sc = ax.scatter(x2[finite], x3[finite], c=shown[finite], cmap="viridis", s=6)
        if (~finite).any():
            ax.plot(x2[~finite], x3[~finite], "x", color="0.5", ms=3, label="infinite (phase never crosses -180 deg)")
            ax.legend(loc="upper right", fontsize=6)
        fig.colorbar(sc, ax=ax, label=label)
        k = int(np.nanargmin(shown)) if finite.any() else 0
        ax.plot(x2[k], x3[k], "o", mfc="none", mec="r", ms=10)
        ax.set_title(f"{label}; red circle: the smallest, {shown[k]:.3g} at X2 = {x2[k]:.3g}, X3 = {x3[k]:.4g} "
                     f"(limit {limit})", fontsize=7)
        xy_labels(ax)
        pad(ax, x2, x3)
        lines.append(f"{label.split(' (')[0]} {shown[k]:.3g} at X2 = {x2[k]:.3g}, X3 = {x3[k]:.4g}")
    title = (f"{r.cfg.axis}: margins of the scheduled gains over the domain, {where}, the points the sign-off's "
             "margin rows hold to their limits. Smallest: " + "; ".join(lines))
    fig.text(0.06, top, textwrap.fill(title, 115),
             fontsize=7.5, va="top", weight="bold")


def validation_map_page(out: Pdf, r: AxisInputs) -> None:
    fig, axes = plt.subplots(3, 1, figsize=A4)
    validation_maps(r.validation, axes)
    fig.tight_layout()
    out.save(fig)


def validation_table_page(out: Pdf, r: AxisInputs) -> None:
    v = r.validation.to_frame()
    worst = r.validation.worst(8)
    fig = plt.figure(figsize=A4)
    cols = ["x2", "x3", "kp", "ki", "kd", "kp_opt", "ki_opt", "kd_opt", "cost_increase_pct", "ms", "phase_margin_deg"]
    table(fig.add_axes([0.04, 0.5, 0.92, 0.45]),
           ["X2\n(1/s^2)", "X3\n(1/(kg m^2))", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))", "Kd\n(N m s/rad)",
            "Kp opt\n(N m/rad)", "Ki opt\n(N m/(rad s))", "Kd opt\n(N m s/rad)", "cost\n(+%)", "Ms\n(-)", "PM\n(deg)"],
           worst[cols].to_numpy().tolist(), f"Worst points of the validation grid ({len(v)} points)", size=7,
           widths=[0.07, 0.09] + [0.092] * 6 + [0.09, 0.05, 0.05])
    para(fig, 0.05, 0.735, "Gains in N m/rad (Kp), N m/(rad s) (Ki), N m s/rad (Kd); scheduled and optimised at "
          "the point ('opt'). cost: the closed-loop cost of the scheduled gains over the point optimum's, in %. "
          "PM: phase margin.", size=7.5)
    axes = [fig.add_axes([0.1, 0.50 - 0.205 * k, 0.72, 0.13]) for k in range(3)]
    _margin_maps(fig, axes, r, top=0.705)
    out.save(fig)


def _x1_title(s, r: AxisInputs) -> str:
    """What the X1 study shows, from its numbers: small changes and cost, or not."""
    from ..studies.signoff import COST_LIMIT_PCT
    from ..studies.x1 import in_range

    pert = s[s.x1_factor != 1.0]
    change = float(pert[["dkp_pct", "dki_pct", "dkd_pct"]].abs().max().max())
    inside = in_range(r.cfg, s)
    scored = pert if inside is None else inside   # the sign-off's row: the CG-depth range where the study has it
    cost = float(scored.cost_increase_pct.max())
    where = "" if inside is None else " over the CG-depth range"
    if cost <= COST_LIMIT_PCT:
        verdict = (f"keeping the nominal gains costs{where} at most {cost:.2f} % (<= {COST_LIMIT_PCT:g} %):\nleaving "
                   "X1 unscheduled is acceptable")
    else:
        verdict = (f"keeping the nominal gains costs{where} up to {cost:.2f} % (> {COST_LIMIT_PCT:g} %):\nleaving "
                   "X1 unscheduled costs more than the sign-off accepts")
    wide = pert[~pert.index.isin(inside.index)] if inside is not None else pert.iloc[:0]
    if len(wide):
        verdict += f" (beyond the range, at x{wide.x1_factor.min():g}-{wide.x1_factor.max():g}: " \
                   f"{wide.cost_increase_pct.max():.2f} %)"
    return (f"Sensitivity of the optimised gains to X1, {r.cfg.axis}: gains change by up to {change:.0f} %,\n"
            + verdict)


def x1_page(out: Pdf, r: AxisInputs) -> None:
    s = r.sensitivity
    fig = plt.figure(figsize=A4)
    masses = dict(zip(range(len(r.cfg.grid.x3)), r.cfg.physical.luggage_mass))
    t = table(fig.add_axes([0.04, 0.35, 0.92, 0.6]),
           ["luggage\n(kg)", "X2\n(1/s^2)", "X1\nfactor (-)", "X1\n(1/s^2)", "Kp\n(N m/rad)", "Ki\n(N m/(rad s))",
            "Kd\n(N m s/rad)", "dKp\n(%)", "dKi\n(%)", "dKd\n(%)", "cost\n(+%)"],
           [[f"{masses[int(q.level)]:g}", q.x2, q.x1_factor, q.x1, q.kp, q.ki, q.kd, q.dkp_pct, q.dki_pct, q.dkd_pct,
             q.cost_increase_pct] for q in s.itertuples()],
           _x1_title(s, r), size=7, row_scale=1.0 if len(s) > 30 else 1.25)
    pert = s[s.x1_factor != 1.0]
    bounds = {g: r.cfg.gains[g].bounds for g in GAIN_NAMES if r.cfg.gains[g].fixed is None}
    at_bound = sorted({g for g, (lo, hi) in bounds.items() for v in pert[g] if v <= lo + 1e-6 * max(1, hi - lo)
                       or v >= hi - 1e-6 * max(1, hi - lo)})
    negative = float(pert.cost_increase_pct.min())
    para(fig, 0.06, table_bottom(fig, t) - 0.015, f"X1 = -M g CP / J (1/s^2; negative: the box hangs below its axis). "
          f"dKp, dKi, dKd: change of the "
          f"optimised gains against X1 factor 1; cost +%: the closed-loop cost of keeping the nominal gains on the "
          f"perturbed plant, against its own optimum. With X1 scaled by {sorted(set(pert.x1_factor))}, the optimised "
          f"gains change by at most {pert[['dkp_pct', 'dki_pct', 'dkd_pct']].abs().max().max():.1f} %, and keeping the "
          f"nominal gains costs at most {pert.cost_increase_pct.max():.2f} %."
          + (f" Some perturbed optima sit at a gain bound ({', '.join(at_bound)}): there the change is limited by the "
             "bound, not a measure of the sensitivity." if at_bound else "")
          + (" A negative cost: the nominal gains break the perturbed plant's Ms bound, which its own optimum must "
             "meet, and so cost less." if negative < -0.01 else ""), width=125)
    out.save(fig)
