"""Why each sign-off limit is what it is (the axis report's basis page): a requirement it is derived from,
or an assumption with its reason, by the key its :class:`design.studies.signoff.Limit` names."""

from __future__ import annotations

import math

from ..config import AxisConfig
from ..studies.front import front_limit
from .inputs import AxisInputs

__all__ = ["limit_bases"]


def _design_bases(cfg: AxisConfig) -> dict[str, str]:
    """The bases of the design's limits (grid, validation, margins): :func:`limit_bases`."""
    from ..studies import signoff as so

    ms, corner, un = cfg.objective.service_max_sensitivity, cfg.objective.corner_max_sensitivity, cfg.uncertainty
    n_w, tol = cfg.objective.frequency_points, so.MS_TOLERANCE
    disk = so.DiskMargin.of(so.DISK_MARGIN_LIMIT)
    return {
        "solved": "requirement: every grid point an optimum; a surface through a failed point is not the design's.",
        "bound": "requirement: an optimum at 0 or at an upper bound sits where the search's box stopped the optimiser,"
                 " not where the cost is least. A lower bound above 0 is a floor the configuration sets on purpose "
                 "([gains], its reason there, e.g. a heavy box settling against the joint's friction after loading): "
                 "a gain at it is no optimiser failure, and its count is stated, not scored.",
        "tolerance": f"derived from the frequency grids, its size an assumption: the constraint holds on {n_w} "
                     f"frequencies, Ms is measured on 4000, where the peak can sit between two constrained ones: up to "
                     f"{100 * (tol - 1):.1f} % above the bound is the constraint met.",
        "corner": f"at the grid points the design's objective.corner_max_sensitivity = {corner:g} on its {n_w} "
                  f"frequencies, measured on 4000 within the tolerance above (x{tol:g}: {corner * tol:.4g}); between "
                  f"the grid points the service bound {ms:g} (the configuration's assumption, its reason there).",
        "fit": "the model selection's gates (design/fit/selection.py); assumption: within them the fitted gains cost "
               "little over the optima, which the validation rows check.",
        "service": f"the configuration's assumption (objective.service_max_sensitivity = {ms:g}, its reason there): "
                   "everywhere in the domain, between the grid points too.",
        "cost": f"assumption (no requirement gives it): J's tilt part is an ISE, so {so.COST_LIMIT_PCT:g} % of J is "
                f"about {100 * (math.sqrt(1 + so.COST_LIMIT_PCT / 100) - 1):.0f} % of RMS tilt.",
        "disk": f"assumption: gain and phase wrong at once by +-{disk.gain_db:.1f} dB and +-{disk.phase_deg:.0f} deg "
                f"at every corner (Ms <= 2 alone guarantees alpha >= 0.4); the torque constant's range alone is "
                f"{20 * math.log10(max(un.torque_constant)):.1f} dB: room for what the corners do not hold.",
        "margins": f"derived: what Ms <= {ms:g} guarantees, GM >= 20 log10(Ms/(Ms-1)) = "
                   f"{20 * math.log10(ms / (ms - 1)):.2f} dB and PM >= 2 asin(1/(2 Ms)) = "
                   f"{math.degrees(2 * math.asin(1 / (2 * ms))):.2f} deg; the worst over the domain, where it sits.",
        "delay": f"derived from [uncertainty] loop_delay: the largest extra delay the design admits, "
                 f"{1e3 * max(un.loop_delay):g} ms beyond the {1e3 * cfg.loop_constants.delay:g} ms already in L (the"
                 " torque lag's range: the corner rows).",
    }


def _run_bases(cfg: AxisConfig) -> dict[str, str]:
    """The bases of the simulated runs' limits (Table 2, Monte Carlo, service): :func:`limit_bases`."""
    from ..studies import signoff as so

    env, p95 = so.TABLE2_ENVELOPE, 1 - so.COUPLED_ISE_SHARE
    return {
        "envelope": f"requirement: the paper's measured Table 2 (sec. 4), overshoot <= {env['overshoot_deg']:g} deg "
                    f"and settling <= {env['settling_s']:g} s, held for every run the product meets: Table 2, the "
                    "stairs, a luggage change and the loading (the box sags alike whether the luggage comes at rest "
                    "or on the stairs).",
        "oracle": f"assumption (no requirement gives it): ISE is the tilt squared, so {so.ISE_OVER_ORACLE_LIMIT:g} is "
                  f"{100 * (math.sqrt(so.ISE_OVER_ORACLE_LIMIT) - 1):.0f} % more RMS tilt than gains made for the true"
                  " box: the most the estimate's learning may cost.",
        "inside": "requirement: every box inside the envelope.",
        "refuse": "requirement: a box with no safe motion is refused, never moved (the motion-limit API says so in "
                  "the table's cells touching a point where even the slowest ramp leaves the envelope): none of the "
                  "boxes whose true X lies there may be carried on the strength of its estimate.",
        "gap": f"assumption: a tenth of the envelope's overshoot ({so.OVERSHOOT_GAP_DEG:g} of "
               f"{env['overshoot_deg']:g} deg), what the estimate may cost over the true X at P95.",
        "x3": "assumption: noisy twice exact, for the IMU's noise; that such an error is safe is measured, not "
              "assumed: the rows 'Ms on the true plant, X2 and X3 off'. The coupled Table 2 rows: half of it "
              f"({100 * so.COUPLED_TABLE2_X3_LIMITS['exact']:g} / {100 * so.COUPLED_TABLE2_X3_LIMITS['noisy']:g} %), "
              "three named boxes each held at its own error (no tail allowed, as a P95 allows).",
        "settle": f"assumption: the identifying estimator's target (estimator.memory's reason), "
                  f"{so.SETTLE_LIMIT_S:g} s, inside the envelope's {env['settling_s']:g} s settling: the gains are "
                  "there before the box must have settled.",
        "torque": f"assumption (no requirement gives it): a moment at the limit is ordinary (the integrator's clamp "
                  f"bounds its windup); beyond {100 * so.TORQUE_LIMIT_SHARE:g} % of a run the linear design, which "
                  "knows no limit, no longer describes the loop.",
        "p95": f"the Monte Carlo's P95 convention: {100 * p95:g} % of the boxes (1 in {1 / p95:.0f}) may lie outside "
               "a P95 figure; more boxes at the torque limit and the scenario, not chance, needs a stronger motor.",
        "faster": f"assumption: tight when 10 % faster leaves the envelope for most "
                  f"(> {100 * so.FASTER_OUTSIDE_SHARE:g} %) of the boxes checked: a looser limit slows the robot "
                  "for nothing.",
        "capacity": "derived: the torque that holds each box level through the run at the step frequency it "
                    "climbed (the plant's equation with theta = 0, design/studies/capacity.py: holding torque, pivot "
                    "acceleration, joint damping) against plant.torque_limit. Where it exceeds the motor no gain "
                    "holds the box level (a 2 deg tilt is helped by the pendulum's restoring torque, up to 0.15 N m: "
                    "the peak is the safe side): the torque rows score "
                    "the gains on the other boxes, and the product must slow the climb for these (the stair "
                    "limits) or refuse them: none may be carried beyond the motor.",
        "safe": "requirement: outside the domain the scheduler's clamp keeps the torque finite and within "
                "plant.torque_limit.",
        "stated": "stated, not scored: what the product does where no requirement holds it (the planner's slower "
                  "ramps and refusals, boxes outside the domain).",
    }


def limit_bases(r: AxisInputs) -> dict[str, str]:
    """Why each sign-off limit is what it is, by the key its :class:`design.studies.signoff.Limit` names: a
    requirement it is derived from, or an assumption with its reason (the basis page)."""
    from ..studies import signoff as so

    cfg = r.cfg
    out = {**_design_bases(cfg), **_run_bases(cfg)}
    if r.front is not None:
        limit = so.sag_limit(cfg, r.front)
        out["front"] = (f"derived: the loading front (the loading page, design/studies/front.py): over "
                        f"{len(r.front['sag_deg'])} PIDs, each from the start with the loaded box known, the smallest "
                        f"sag of Table 2's {r.front['case']} case within corner Ms "
                        f"{cfg.objective.service_max_sensitivity:g} is "
                        f"{front_limit(r.front, cfg.objective.service_max_sensitivity):.2f} deg; the limit is the "
                        f"envelope's {so.TABLE2_ENVELOPE['overshoot_deg']:g} deg where the front reaches it, the "
                        f"front's sag where it does not: {limit.label()}.")
    if r.sensitivity is not None:
        factors = sorted(set(float(f) for f in r.sensitivity.x1_factor) - {1.0})
        (lo, hi), d = so.x1_range(cfg), cfg.montecarlo.cg_depth
        out["x1"] = (f"X1 is not scheduled, so the nominal gains meet every X1 the luggage gives. The luggage's CG "
                     f"depth {d[0]:g}-{d[1]:g} m (montecarlo.cg_depth, nominal physical.luggage_cg_depth) gives X1 "
                     f"x{lo:.2f}-{hi:.2f} of its nominal at the grid's levels; the X1 study tries the factors "
                     f"{', '.join(f'{f:g}' for f in factors)} (design/studies/x1.py): the scored row is the cost at "
                     "the range's ends (the X1 the product meets); factors beyond it, where a study has them, are "
                     "stated (a wider test, not a requirement). The cost limit: "
                     f"{so.COST_LIMIT_PCT:g} %, the schedule's between the grid's points (about half of it in RMS "
                     "tilt).")
    if r.coupled is not None:
        tol = r.coupled.settings["ise_tolerance"]
        out["coupled"] = (f"the coupled study's tolerance (comparison.ise_tolerance = {tol:g}: within it, the same "
                          "run), two-sided: the schedule was designed on the one-axis run, so a coupled ISE below the "
                          "band fails as one above it does (luck, not design). Scored on the same base motion (the "
                          "glossary; exact sensors, true X there): one disturbance on both, so it gates the design "
                          "model, not the gains (halved or doubled they move it little; it includes the pair "
                          "estimator and its feed-forward of the products of inertia, which the model lacks).")
        out["coupled-boxes"] = (f"the tolerance {tol:g} and two-sided, as the Table 2 row; over the boxes, the Monte "
                                f"Carlo's P95 convention: 1 box in {1 / (1 - so.COUPLED_ISE_SHARE):.0f} may lie "
                                "outside a P95 figure.")
    return out
