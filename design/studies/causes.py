"""Why a sign-off criterion that fails today fails, by a part of its name: printed under the failing rows
(:func:`design.studies.signoff.causes`). Prose kept apart from the criteria it explains."""

__all__ = ["KNOWN_CAUSES"]

KNOWN_CAUSES = {
    "samples at the torque limit": "boxes near the motor's capacity (the capacity page) reach its limit briefly "
    "where the loop's lag asks more than a perfect levelling would",
    "beyond the motor": "the stair limit is read once, as the climb starts: a box the luggage change makes heavier "
    "mid-climb needs a slower climb than the one planned for the box it was",
    "luggage sag while loaded": "the sag comes before the estimator has found the box, so the empty box's gains "
    "meet it (the loading front's 'one PID' curve), and the design's objective counts its loading channel (c) far "
    "below the platform test: the loading needs its own channel in the design at the empty box's gains",
    "carried whose true X has no safe motion": "the estimate of a box near a cell with no safe motion lies in a "
    "neighbouring cell: the planner needs a margin of the estimate's error around those cells",
    "X3 within 5 % after, P95": "with noisy sensors the filtered estimate of a heavy roll box needs more than 2 s "
    "to find a luggage change, longer where the stair limit slows the climb (less rocking to identify it by)",
    "X1 off by": "the robust gains are farther from each X1's nominal optimum than the nominal design's were",
    "same base motion": "a gate on the design model, not on the gains (halved or doubled they move it little): the "
    "luggage's products of inertia, which the one-axis model leaves out and the pair controller's feed-forward cancels "
    "as far as its estimator finds them (reports/coupled.json, split); every box keeps the envelope",
    "coloured and biased IMU noise": "the identifying estimator takes the IMU's noise for white: noise correlated over "
    "20 ms and a constant bias enter its regression as a signal, and X3 is found less well than with white noise",
}
"""Why a criterion that fails today fails, by a part of its name: printed under the failing rows."""
