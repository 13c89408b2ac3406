"""The coupled study's result: its JSON, its printed table, and the causes of the excess ISE in words."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import pandas as pd

from ..fit.paper import TABLE2_ENVELOPE
from ..model.coupled import AXES
from ..runtime.pair import PAIR_FILTER

PARTS = ("geometry", "estimation", "pivot", "rest")
"""The coupled ISE's excess over the one-axis one, split by runs that remove one cause after the other."""
_CAUSE = {
    "geometry": "the joint cancels another tilt than the platform's: through the other joint it is {tilt:.2f} deg, "
                "not {own:g}",
    "estimation": "the pair estimator identifies another X than the box's (the inertia its X do not carry: the "
                  "products of inertia it leaves out, the frames' other moments) and the schedule gives other gains",
    "pivot": "the gimbal centre's acceleration under both of the robot's rotations, which the design scenario (one "
             "rotation, one joint) does not have: a larger disturbance than the one the gains were optimised for",
    "rest": "gravity about a joint axis tilted by the other motion, the IMU's Euler-angle kinematics, the inertial "
            "coupling of the frames",
}
_REMEDY = {
    ("geometry", -1): "nothing: the one-axis design is conservative here (a smaller tilt to cancel)",
    ("geometry", 1): "nothing for the gains: the joint has more tilt to cancel ({tilt:.2f} deg); the comparison at "
                     "that tilt (stated in the sign-off) is the one-axis run of this case",
    ("estimation", -1): "nothing for the envelope (the error goes to the safe side)",
    ("estimation", 1): "the products of inertia in this axis's estimator (design.runtime.pair.PRODUCT_SPREAD), or a "
                       "schedule that tolerates the error",
    ("pivot", -1): "nothing for the envelope",
    ("pivot", 1): "a smaller disturbance (a slower motion, a lower gimbal centre), not other gains: the excess is the "
                  "same with the gains halved or doubled (the study's by-gain runs); on the same base motion (the "
                  "sign-off's reference) it is gone",
    ("rest", -1): "nothing for the envelope",
    ("rest", 1): "the frames' inertial coupling in the design scenario's plant",
}


def explain(part: str, sign: int, fmt: dict) -> dict:
    """The cause of an excess (``sign`` +1) or a shortfall (-1) of the coupled ISE that ``part`` of
    :data:`PARTS` explains most, and what the design would need, in words (``fmt``: the held tilt the
    joint cancels and the axis's own tilt, deg)."""
    return {"cause_text": _CAUSE[part].format(**fmt), "remedy": _REMEDY[part, sign].format(**fmt)}


@dataclass
class CoupledResult:
    """The comparison of coupled and one-axis plants (:func:`run`); :meth:`table` prints it,
    :meth:`to_dict` / :meth:`from_dict` are its JSON (reports/coupled.json)."""

    table2: list            # one row per (sensors, case, axis): one-axis and coupled figures
    decomposition: list     # per (case, axis), exact sensors: the excess ISE split into PARTS, cause, remedy
    montecarlo: dict        # per sensors and axis: share inside the envelope, P95 overshoot, ISE ratios
    boxes: dict             # the bodies of the cases (and of the Monte Carlo's draws)
    settings: dict
    series: dict            # one case's time series, coupled and one-axis (the report's figure)
    seconds: float
    mujoco: dict | None = None  # Table 2 on the same gimbal built in MuJoCo, beside the coupled plant's figures

    def to_dict(self) -> dict:
        """The JSON, without the wall time (printed, not kept: a regeneration writes the same bytes)."""
        d = dataclasses.asdict(self)
        del d["seconds"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "CoupledResult":
        return cls(**{f.name: d.get(f.name, 0.0 if f.name == "seconds" else None) for f in dataclasses.fields(cls)})

    def to_frame(self) -> pd.DataFrame:
        """Table 2 on both plants: one row per (sensors, case, axis), the one-axis and the coupled
        figures side by side (``one_axis_*``, ``coupled_*``), the ISE ratio and the verdicts."""
        rows = []
        for t in self.table2:
            row = {k: t[k] for k in ("case", "axis", "sensors", "ise_ratio", "inside", "ise_ok")}
            for side in ("one_axis", "coupled"):
                row.update({f"{side}_{k}": v for k, v in t[side].items()})
            rows.append(row)
        return pd.DataFrame(rows)

    def joint_tilt_ratios(self) -> dict:
        """(case, axis) -> ISE coupled / one-axis at the tilt the joint really cancels through the other joint
        (exact sensors): the excess less its geometric part, stated in the sign-off beside its scored ratio
        (:meth:`base_motion_ratios`)."""
        return {(d["case"], d["axis"]): d["ise_ratio"] / (1 + d["parts"]["geometry"]) for d in self.decomposition}

    def base_motion_ratios(self) -> dict:
        """(case, axis) -> ISE coupled / one-axis on the joint's base as the coupled gimbal moves it (exact
        sensors; the one-axis run with the schedule at the true X, :class:`design.studies.coupled_sim.JointBase`):
        the same disturbance on both, what is left is the frames' coupling and the pair estimator."""
        return {(d["case"], d["axis"]): d["base_motion_ratio"] for d in self.decomposition if "base_motion_ratio" in d}

    def gain_note(self) -> str:
        """Whether another gain changes the Monte Carlo's ISE ratio on the same base motion (true X, exact)."""
        split = (self.montecarlo or {}).get("split", {})
        if not all("base_motion_true_x_by_gain_factor" in split.get(a, {}) for a in AXES):
            return ""
        parts = []
        for a in AXES:
            g = split[a]["base_motion_true_x_by_gain_factor"]
            share = " / ".join(f"{100 * v['within_tolerance']:.1f}" for v in g.values())
            moved = max(v["largest_change"] for v in g.values())
            parts.append(f"{a} {share} % in band, each box's ratio moved by at most {moved:.3f}")
        factors = " / ".join(split[AXES[0]]["base_motion_true_x_by_gain_factor"])  # the same factors on both axes
        return (f"Monte Carlo, both with the true X on the same base motion, the gains x {factors}: "
                + "; ".join(parts) + ".")

    def outside(self) -> list:
        """The decompositions of the (case, axis) pairs whose ISE at the joint's tilt is outside the tolerance."""
        tol, ratio = self.settings["ise_tolerance"], self.joint_tilt_ratios()
        return [d for d in self.decomposition if abs(ratio[d["case"], d["axis"]] - 1) > tol]

    def estimator_note(self) -> str:
        """What the pair estimator makes of the coupled gimbal (Table 2), beside the one-axis estimators."""
        parts = []
        for a in AXES:
            for sensors in ("exact", "noisy"):
                rows = [t for t in self.table2 if t["axis"] == a and t["sensors"] == sensors]
                if not rows or "x3_error_end_one_axis_estimator" not in rows[0]:
                    return ""
                w = max(rows, key=lambda t: abs(t["coupled"]["x3_error_end"]))
                o = max(rows, key=lambda t: abs(t["x3_error_end_one_axis_estimator"]))
                parts.append(f"{a} ({sensors}) {100 * w['coupled']['x3_error_end']:+.1f} % ({w['case']}; the one-axis "
                             f"estimators {100 * o['x3_error_end_one_axis_estimator']:+.1f} %, {o['case']})")
        return ("Pair estimator: X3 at the end of the coupled Table 2 runs off by at most " + ", ".join(parts)
                + ". Its regressor has the gimbal centre's acceleration under both of the robot's rotations, gravity "
                "about the joint axis the other joint tilts and roll's products of inertia; its filtered form filters "
                "the products of the robot's rates with the encoders' sines and cosines, so that nothing turning with "
                f"the joints multiplies a filtered derivative, through stages of {PAIR_FILTER:g} s; the controller "
                "cancels the products of inertia it finds by a feed-forward (design/runtime/pair.py).")

    def table(self) -> str:
        """The printed comparison."""
        env, tol, st = TABLE2_ENVELOPE, self.settings["ise_tolerance"], self.settings
        took = f" ({self.seconds:.0f} s)" if self.seconds else ""
        lines = [f"Coupled 2-DOF gimbal against the one-axis plants{took}. Table 2 with pitch "
                 f"{st['tilt_deg']['pitch']:g} deg and roll {st['tilt_deg']['roll']:g} deg at once; envelope "
                 f"overshoot <= {env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s; ISE tolerance "
                 f"{100 * tol:g} %",
                 f"{'case':11s} {'axis':5s} {'sensors':7s} {'overshoot deg':>15s} {'settling s':>13s} "
                 f"{'ISE rad^2 s':>21s} {'ratio':>6s}  inside  ISE ok  {'X3 error end %':>15s}",
                 f"{'':25s} {'1-axis coupled':>15s} {'1-axis coupled':>13s} {'1-axis   coupled':>21s} {'':22s} "
                 f"{'1-axis coupled':>15s}"]
        for r in self.table2:
            o, c = r["one_axis"], r["coupled"]
            lines.append(f"{r['case']:11s} {r['axis']:5s} {r['sensors']:7s} {o['overshoot_deg']:7.2f} "
                         f"{c['overshoot_deg']:7.2f} {o['settling_s']:6.2f} {c['settling_s']:6.2f} {o['ise']:10.3e} "
                         f"{c['ise']:10.3e} {r['ise_ratio']:6.3f}  {'yes' if r['inside'] else 'NO':6s}  "
                         f"{'yes' if r['ise_ok'] else 'NO':6s}  {100 * o['x3_error_end']:7.1f} "
                         f"{100 * c['x3_error_end']:7.1f}")
        lines.append(f"\nThe excess ISE (coupled - one-axis, / one-axis, exact sensors), split: {', '.join(PARTS)}; "
                     "other platform axis still: coupled / one-axis with only this axis's platform motion")
        for d in self.decomposition:
            parts = "  ".join(f"{k} {100 * d['parts'][k]:+6.1f}%" for k in PARTS)
            lines.append(f"  {d['case']:11s} {d['axis']:5s} {100 * (d['ise_ratio'] - 1):+6.1f}% =  {parts}   "
                         f"other platform axis still {d['own_platform_ratio']:.3f}")
        if self.base_motion_ratios():
            lines.append("The same cases against the one-axis plant on the joint's base as the gimbal moves it "
                         "(tilt, the centre's acceleration, the base's turning; the schedule at the true X): coupled / "
                         "that; and, both with the true X, coupled / one-axis at the joint's tilt with the gains times "
                         + ", ".join(self.decomposition[0]["true_x_ratio_by_gain_factor"]))
            for d in self.decomposition:
                by_gain = "  ".join(f"{v:.3f}" for v in d["true_x_ratio_by_gain_factor"].values())
                lines.append(f"  {d['case']:11s} {d['axis']:5s} same base motion {d['base_motion_ratio']:.3f} "
                             f"(true X {d['base_motion_ratio_true_x']:.3f});  by gain: {by_gain}")
        for d in self.outside():
            lines.append(f"  {d['case']} {d['axis']} (outside the tolerance at the joint's tilt): cause {d['cause']}: "
                         f"{d['cause_text']}; the design would need: {d['remedy']}")
        lines.append("\n" + self.estimator_note())
        if self.montecarlo:
            lines += self._mc_lines()
        return "\n".join(lines)

    def _mc_lines(self) -> list:
        """The printed Monte Carlo part of :meth:`table`."""
        mc, lines = self.montecarlo, []
        lines.append(f"\nMonte Carlo, Table 2 on {mc['runs']} random boxes (seed {mc['seed']}, the same luggage "
                     f"and noise as the one-axis runs); {mc['non_physical']} of them not a real rigid body (the "
                     f"draws' J against their CG), {mc['luggage_not_realizable']} not a rigid parcel on the "
                     "empty box")
        lines.append(f"  {'sensors':7s} {'axis':5s} {'inside 1-axis':>14s} {'coupled':>8s} {'P95 ovs 1-axis':>15s}"
                     f" {'coupled':>8s} {'ISE ratio med':>14s} {'P95':>6s} {'max':>6s} {'within tol':>11s}"
                     f" {'P95 |X3 err| 1-axis':>20s} {'coupled':>8s}")
        for key, s in mc["summary"].items():
            sensors, axis = key.split("/")
            if axis == "both":
                lines.append(f"  {sensors:7s} both  {100 * s['inside_both_one_axis']:13.1f}% "
                             f"{100 * s['inside_both_coupled']:7.1f}%   (both axes of a box inside)")
                continue
            lines.append(f"  {sensors:7s} {axis:5s} {100 * s['inside_one_axis']:13.1f}% "
                         f"{100 * s['inside_coupled']:7.1f}%"
                         f" {s['overshoot_p95_one_axis_deg']:15.2f} {s['overshoot_p95_coupled_deg']:8.2f}"
                         f" {s['ise_ratio_median']:14.3f} {s['ise_ratio_p95']:6.3f} {s['ise_ratio_max']:6.3f}"
                         f" {100 * s['ise_ratio_within_tolerance']:10.1f}%"
                         f" {100 * s['x3_error_end_p95_one_axis']:19.1f}%"
                         f" {100 * s['x3_error_end_p95_coupled']:7.1f}%")
        for key, s in mc["summary"].items():
            if key.endswith("/both"):
                continue
            side = s["ise_ratio_median_by_offset_side"]
            fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
            lines.append(f"  {key:13s} overshoot coupled - one-axis: P95 "
                         f"{s['overshoot_increase_p95_deg']:+.2f}, max {s['overshoot_increase_max_deg']:+.2f} deg; "
                         f"ISE ratio median by the luggage's side: X2 > 0 "
                         f"{fmt(side['positive_x2'])}, X2 < 0 {fmt(side['negative_x2'])}")
        for a in AXES:
            g, e = mc["split"][a]["after_geometry"], mc["split"][a]["after_geometry_and_estimation"]
            lines.append(f"  exact {a:5s} coupled / one-axis ISE at the tilt the joint cancels: median "
                         f"{g['median']:.3f}, P95 {g['p95']:.3f}; and both with the true X: median "
                         f"{e['median']:.3f}, P95 {e['p95']:.3f}, "
                         f"max {e['max']:.3f}")
            if (b := mc["split"][a].get("base_motion")) is not None:
                split = mc["split"][a]
                bt, bp = split["base_motion_true_x"], split.get("base_motion_true_x_without_products")
                bf = split.get("base_motion_without_feedforward")
                lines.append(f"  exact {a:5s} coupled / one-axis on the same base motion: "
                             f"{100 * b['within_tolerance']:.1f} % in band, P95 {b['p95']:.3f} "
                             f"({b['min']:.3f}-{b['max']:.3f})"
                             + (f", without the products feed-forward {100 * bf['within_tolerance']:.1f} %" if bf
                                else "") + "; both with the true X (no feed-forward) "
                             f"{100 * bt['within_tolerance']:.1f} % in band"
                             + (f", and without the bodies' products of inertia {100 * bp['within_tolerance']:.1f} %"
                                f" ({bp['min']:.3f}-{bp['max']:.3f})" if bp else ""))
        if note := self.gain_note():
            lines.append("  " + note)
        return lines


def table2_row(case, axis, sensors, one, coupled, j, tol) -> dict:
    pick = lambda d: {k: d[k][j] for k in ("overshoot_deg", "settling_s", "ise", "left_band", "settled",  # noqa: E731
                                           "x3_error_end", "x3_error_max")}
    o, c = pick(one), pick(coupled)
    env = TABLE2_ENVELOPE
    ratio = c["ise"] / o["ise"]
    return {"case": case, "axis": axis, "sensors": sensors, "one_axis": o, "coupled": c, "ise_ratio": ratio,
            "inside": bool(c["overshoot_deg"] <= env["overshoot_deg"] and c["settling_s"] <= env["settling_s"]),
            "ise_ok": bool(abs(ratio - 1) <= tol)}
