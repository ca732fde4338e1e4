"""The risk integral (analysis/study/risk.py) against closed forms.

A lognormal fragility Phi(ln(x / theta) / beta) on a power-law hazard curve H(x) = k0 x^-k has
the mean annual frequency of exceedance k0 exp(k^2 beta^2 / 2) theta^-k (Cornell et al. 2002:
E[H(X)] for X lognormal); the share of it from above x_top, int_{x_top}^inf F |dH|, is
integrated here by scipy's adaptive quadrature, independently of risk.py's fixed nodes.
"""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, special

from analysis.errors import InputError
from analysis.study import risk

K0, K = 1e-4, 2.5  # H(x) = K0 x^-K: 1e-4 /yr at 1 g, a typical log slope


def power_law(points=np.geomspace(1e-6, 3.0, 9)) -> risk.Hazard:
    """Down to 1e-6 g, so that the rate held below the first point leaves out about 1e-11 of
    the closed form at most (of the fragilities below)."""
    return risk.Hazard(tuple(points), tuple(K0 * points ** -K))


def closed_form(theta, beta, k0=K0, k=K):
    return k0 * math.exp(k * k * beta * beta / 2) * theta ** -k


@pytest.mark.parametrize("theta, beta", [(0.3, 0.2), (0.6, 0.5), (1.5, 0.8), (0.1, 1.2)])
def test_maf_of_a_lognormal_fragility_on_a_power_law(theta, beta):
    # 9 points from 1e-6 to 3 g; the curve is a power law, so its interpolation and the
    # extension beyond the last point are exact; the quadrature and the rate held below
    # 1e-6 g err: measured 6.4e-12 relative at most (theta 0.1, beta 1.2); 5e-11 allowed.
    got = float(risk.maf(power_law(), theta, beta))
    assert got == pytest.approx(closed_form(theta, beta), rel=5e-11)


def test_maf_broadcasts_over_replicates():
    thetas, betas = np.array([0.3, 0.6, 1.5]), np.array([0.2, 0.5, 0.8])
    got = risk.maf(power_law(), thetas, betas)
    assert got == pytest.approx([closed_form(t, b) for t, b in zip(thetas, betas)], rel=5e-11)


def test_hazard_interpolates_log_log_and_holds_or_extends_its_ends():
    h = risk.Hazard((0.1, 1.0), (1e-2, 1e-4))  # a slope of -2 in log-log
    assert h([0.1, math.sqrt(0.1), 1.0]) == pytest.approx([1e-2, 1e-3, 1e-4], rel=1e-12)
    assert h([10.0])[0] == pytest.approx(1e-6, rel=1e-12)  # the power law goes on
    assert h([0.01, 0.0])[0] == h([0.0])[0] == 1e-2       # the first rate is held below
    assert h([np.inf])[0] == 0.0


def test_motions_below_the_curve_are_not_counted():
    # held below its first point x_1, the curve has dH = 0 there: MAF = int_{x_1}^inf F |dH|,
    # at most H(x_1) however much of the fragility lies below x_1
    theta, beta, x1 = 0.05, 1.0, 0.1
    F = lambda x: special.ndtr(math.log(x / theta) / beta)  # noqa: E731
    dH = lambda x: K * K0 * x ** (-K - 1)  # noqa: E731
    exact = integrate.quad(lambda x: F(x) * dH(x), x1, np.inf, epsrel=1e-12)[0]
    # measured 7.7e-7 relative (the kink at x_1 between the quadrature's nodes); 5e-6 allowed
    got = float(risk.maf(power_law(np.geomspace(x1, 3.0, 5)), theta, beta))
    assert got == pytest.approx(exact, rel=5e-6) and got < K0 * x1 ** -K


def test_share_above_the_highest_stripe():
    theta, beta, top = 0.6, 0.5, 0.8
    F = lambda x: special.ndtr(math.log(x / theta) / beta)  # noqa: E731
    dH = lambda x: K * K0 * x ** (-K - 1)  # noqa: E731  |dH/dx|
    above = integrate.quad(lambda x: F(x) * dH(x), top, np.inf, epsabs=0, epsrel=1e-12)[0]
    # measured 1.3e-6 relative (the trapezoid rule from z_top on); 5e-6 allowed
    got = risk.share_above(power_law(), theta, beta, top)
    assert got == pytest.approx(above / closed_form(theta, beta), rel=5e-6)


def test_maf_from_stripes_approaches_the_integral():
    # Stripes of the exact fractions, finer and finer: the midpoint sum converges to the
    # integral (measured 2.3 % off with 8 stripes per decade over 0.05-10 g, 0.032 % with
    # 64: second order in the spacing, 71 times closer for 8 times finer)
    theta, beta = 0.6, 0.5
    exact = closed_form(theta, beta)
    errors = []
    for per_decade in (8, 64):
        levels = np.geomspace(0.05, 10.0, int(per_decade * math.log10(200)) + 1)
        fractions = special.ndtr(np.log(levels / theta) / beta)
        errors.append(abs(risk.maf_from_stripes(power_law(), levels, fractions) / exact - 1))
    assert errors[1] < errors[0] / 30 and errors[1] < 1e-3


def test_maf_from_stripes_counts_each_stripes_bin():
    # a limit state exceeded by every motion from the third stripe on: the stripes' MAF is
    # the rate of motions above that stripe's lower edge, the geometric midpoint to the
    # second, everything above the top stripe included
    levels, fractions = [0.1, 0.2, 0.4, 0.8], [0.0, 0.0, 1.0, 1.0]
    got = risk.maf_from_stripes(power_law(), levels, fractions)
    assert got == pytest.approx(K0 * math.sqrt(0.2 * 0.4) ** -K, rel=1e-12)
    # and one exceeded at the lowest stripe only: its bin reaches as far below as above
    got = risk.maf_from_stripes(power_law(), levels, [1.0, 0.0, 0.0, 0.0])
    low, high = 0.1 * math.sqrt(0.1 / 0.2), math.sqrt(0.1 * 0.2)
    assert got == pytest.approx(K0 * (low ** -K - high ** -K), rel=1e-12)


def test_probability_in_fifty_years():
    assert risk.in_years(1 / 475) == pytest.approx(0.1, abs=1e-3)   # the 10 %-in-50-years rate
    assert risk.in_years(1 / 2475) == pytest.approx(0.02, abs=1e-4)


@pytest.mark.parametrize("im, rate, fragment", [
    ((0.1,), (1e-2,), "needs two points"),
    ((0.1, 0.1), (1e-2, 1e-3), "im[1] = 0.1 must be above im[0] = 0.1"),
    ((0.1, 0.2), (1e-2, 1e-2), "rate[1] = 0.01 must be below rate[0] = 0.01"),
    ((0.0, 0.2), (1e-2, 1e-3), "im[0] = 0.0 must be a positive number"),
    ((0.1, 0.2), (1e-2, -1.0), "rate[1] = -1.0 must be a positive number"),
    ((0.1, 0.2, 0.3), (1e-2, 1e-3), "im has 3 values but rate has 2"),
])
def test_bad_hazard_curves_are_refused(im, rate, fragment):
    with pytest.raises(InputError, match=__import__("re").escape(fragment)):
        risk.Hazard(im, rate)


def test_risk_table_pairs_the_resamples():
    """risk.csv's rows: the closed form of each model's fit, FM2/FM1 as the ratio of those,
    and its interval from the resamples taken in pairs: FM2's resampled medians are FM1's
    times 0.8 here, so every paired ratio is (0.8)^-k and the interval has no width (taken
    unpaired, the resamples' spread would widen it)."""
    rng = np.random.default_rng(1)
    boot1 = np.column_stack([0.5 * np.exp(0.1 * rng.standard_normal(200)), np.full(200, 0.4)])
    jack1 = np.column_stack([0.5 * np.exp(0.02 * rng.standard_normal(20)), np.full(20, 0.4)])
    fit = lambda model, f: {"key": {"limit_state": "ls", "model": model}, "theta": 0.5 * f,  # noqa: E731
                            "beta": 0.4, "note": "", "boot": boot1 * [f, 1], "jackknife": jack1 * [f, 1]}
    stripes = pd.DataFrame({"limit_state": "ls", "model": ["FM1"] * 3 + ["FM2"] * 3,
                            "level": [0.2, 0.5, 1.0] * 2, "fraction": [0.1, 0.5, 0.9] * 2})
    table = risk.table(power_law(), [fit("FM1", 1.0), fit("FM2", 0.8)], stripes, [], "FM1")
    assert list(table.columns[:4]) == ["limit_state", "model", "maf", "p50"]
    one, two = table.set_index("model").loc["FM1"], table.set_index("model").loc["FM2"]
    assert one["maf"] == pytest.approx(closed_form(0.5, 0.4), rel=5e-11)
    assert one["p50"] == pytest.approx(1 - math.exp(-50 * one["maf"]), rel=1e-12)
    assert (one["maf_ratio"], one["maf_ratio_p05"], one["maf_ratio_p95"]) == (1.0, 1.0, 1.0)
    assert two["maf_ratio"] == pytest.approx(0.8 ** -K, rel=1e-12)
    assert two["maf_ratio_p05"] == pytest.approx(0.8 ** -K, rel=1e-12)
    assert two["maf_ratio_p95"] == pytest.approx(0.8 ** -K, rel=1e-12)
    assert one["maf_p05"] < one["maf"] < one["maf_p95"]
    assert one["maf_stripes"] == pytest.approx(risk.maf_from_stripes(power_law(), [0.2, 0.5, 1.0],
                                                                     [0.1, 0.5, 0.9]))
