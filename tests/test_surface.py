"""Surface fit against MATLAB's documented polyIJ behaviour and the paper's printed numbers."""

import numpy as np
import pytest

from design.config import load_axis
from design.fit.paper import PAPER_COEFFICIENTS, PAPER_NORMALISATION, paper_surfaces
from design.fit.surface import Normalisation, fit_surface, poly_terms


def test_term_order_matches_matlab():
    # MATLAB Curve Fitting Toolbox coefficient names of poly51 / poly45 / poly43, as the
    # paper prints them (docs/method.md §6): ascending total degree, descending power of x.
    names = lambda model: [f"p{i}{j}" for i, j in poly_terms(model)]  # noqa: E731
    assert names("poly51") == "p00 p10 p01 p20 p11 p30 p21 p40 p31 p50 p41".split()
    assert names("poly45") == ("p00 p10 p01 p20 p11 p02 p30 p21 p12 p03 p40 p31 p22 p13 p04 "
                               "p41 p32 p23 p14 p05").split()
    assert names("poly43") == "p00 p10 p01 p20 p11 p02 p30 p21 p12 p03 p40 p31 p22 p13".split()
    assert len(poly_terms("poly22")) == 6  # p00 p10 p01 p20 p11 p02
    with pytest.raises(ValueError, match="unknown surface model"):
        poly_terms("lowess")


@pytest.mark.parametrize("axis, x_std, y_mean, y_std", [
    # paper eq. 17: x = X2 / 4.610, y = (X3 - 8.446) / 1.412; eq. 22: 12.46, 49.06, 26.88
    ("pitch", 4.610, 8.446, 1.412),
    ("roll", 12.46, 49.06, 26.88),
])
def test_normalisation_reproduces_paper_constants(axis, x_std, y_mean, y_std):
    cfg = load_axis(axis)
    _, x2, x3 = cfg.grid.points()
    assert x2.size == 246
    norm = Normalisation.from_points(x2, x3)
    assert abs(norm.x_mean) < 1e-12
    # printed to 4 significant digits: round half to the printed digit
    assert norm.x_std == pytest.approx(x_std, abs=0.5 * 10 ** (np.floor(np.log10(x_std)) - 3))
    assert norm.y_mean == pytest.approx(y_mean, abs=0.5 * 10 ** (np.floor(np.log10(y_mean)) - 3))
    assert norm.y_std == pytest.approx(y_std, abs=0.5 * 10 ** (np.floor(np.log10(y_std)) - 3))
    # MATLAB's std is the N-1 form; the N form would print 4.601 / 1.409 (docs/method.md §6)
    assert np.std(x2) != pytest.approx(x_std, abs=5e-4)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_fit_round_trip_returns_paper_coefficients(axis):
    """Sample the paper's surfaces on the grid, fit them again: the same coefficients."""
    cfg = load_axis(axis)
    _, x2, x3 = cfg.grid.points()
    norm = Normalisation.from_points(x2, x3)
    for gain, (model, coefs) in PAPER_COEFFICIENTS[axis].items():
        powers = poly_terms(model)
        x, y = norm(x2, x3)
        values = sum(c * x**i * y**j for (i, j), c in zip(powers, coefs))
        s = fit_surface(x2, x3, values, model)
        np.testing.assert_allclose(s.coefficients, coefs, atol=1e-10, err_msg=f"{axis} {gain}")
        assert s.r2 == pytest.approx(1.0, abs=1e-12)
        assert s.max_error < 1e-10


def test_goodness_of_fit_definitions(rng):
    # MATLAB gof: rsquare = 1 - SSE/SST, rmse = sqrt(SSE/dfe), dfe = n - number of coefficients
    x2 = rng.uniform(-5, 5, 60)
    x3 = rng.uniform(6, 10, 60)
    values = 1 + 0.3 * x2**2 + rng.normal(0, 0.1, 60)
    s = fit_surface(x2, x3, values, "poly22")
    residual = values - s(x2, x3)
    sse = np.sum(residual**2)
    assert s.r2 == pytest.approx(1 - sse / np.sum((values - values.mean()) ** 2), rel=1e-12)
    assert s.rmse == pytest.approx(np.sqrt(sse / (60 - 6)), rel=1e-12)
    assert s.max_error == pytest.approx(np.max(np.abs(residual)), rel=1e-12)


def test_fit_refuses_nan_and_too_few_points():
    with pytest.raises(ValueError, match="NaN"):
        fit_surface([0, 1, 2], [1, 2, 3], [1, np.nan, 2], "poly11")
    with pytest.raises(ValueError, match="cannot determine"):
        fit_surface([0, 1, 2], [1, 2, 3], [1, 2, 3], "poly51")


def test_paper_normalisation_is_the_grid_s_to_the_printed_digits():
    """The printed constants (eq. 17, 22) round the grid's own normalisation."""
    for axis, norm in PAPER_NORMALISATION.items():
        _, x2, x3 = load_axis(axis).grid.points()
        ours = Normalisation.from_points(x2, x3)
        for printed, exact in ((norm.x_std, ours.x_std), (norm.y_mean, ours.y_mean), (norm.y_std, ours.y_std)):
            digits = 3 - int(np.floor(np.log10(printed)))
            assert round(exact, digits) == printed, (axis, printed, exact)


@pytest.mark.parametrize("axis, ranges", [
    # docs/method.md §6 sanity check of the restored signs over the grid
    ("pitch", {"kp": ("2.03", "5.10"), "ki": ("0.048", "0.128"), "kd": ("0.59", "1.14")}),
    ("roll", {"ki": ("0.013", "0.046"), "kd": ("0.11", "0.42")}),
])
def test_paper_surfaces_positive_with_printed_ranges(axis, ranges):
    cfg = load_axis(axis)
    _, x2, x3 = cfg.grid.points()
    surfaces = paper_surfaces(axis)
    half_digit = lambda text: 0.5 * 10.0 ** -len(text.split(".")[1])  # noqa: E731
    for gain, (lo, hi) in ranges.items():
        v = surfaces[gain](x2, x3)
        assert v.min() > 0
        assert v.min() == pytest.approx(float(lo), abs=half_digit(lo)), gain
        assert v.max() == pytest.approx(float(hi), abs=half_digit(hi)), gain
