"""Fragility fitting: the MLE recovers known fragilities within their sampling error, fractional
counts, degenerate data, the record bootstrap's coverage, stripe counts and exceedance."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.errors import InputError
from analysis.study.fragility import bca_interval, curve, exceedance, fit_lognormal, fit_table, stripe_counts

THETA, BETA = 0.6, 0.4  # g
LEVELS = THETA * np.exp(BETA * np.linspace(-2, 2, 10))  # stripes from p = 0.02 to 0.98
N = np.full(10, 500)
P = stats.norm.cdf(np.log(LEVELS / THETA) / BETA)


def standard_errors(levels, n, theta, beta) -> tuple[float, float]:
    """Standard errors of ln theta and ln beta from the binomial Fisher information:
    I = sum_j n_j phi(s_j)^2 / (p_j (1 - p_j)) g_j g_j^T, g_j = ds_j/d(ln theta, ln beta)."""
    s = np.log(levels / theta) / beta
    p = stats.norm.cdf(s)
    g = np.stack([np.full_like(s, -1 / beta), -s])
    information = (g * n * stats.norm.pdf(s) ** 2 / (p * (1 - p))) @ g.T
    return tuple(np.sqrt(np.diag(np.linalg.inv(information))))


SE_LN_THETA, SE_LN_BETA = standard_errors(LEVELS, N, THETA, BETA)


def test_the_mle_recovers_a_known_fragility_within_its_standard_error():
    z = np.random.default_rng(0).binomial(N, P)
    theta, beta = fit_lognormal(LEVELS, N, z)
    # 4 standard errors: a correct fit fails this once in about 16 000 seeds.
    assert abs(math.log(theta / THETA)) < 4 * SE_LN_THETA
    assert abs(math.log(beta / BETA)) < 4 * SE_LN_BETA


def test_over_many_seeds_the_mle_is_unbiased_with_the_predicted_spread():
    seeds = 200
    fits = np.log([fit_lognormal(LEVELS, N, np.random.default_rng(seed).binomial(N, P))
                   for seed in range(seeds)])
    assert np.isfinite(fits).all()
    # The mean within 4 standard errors of a mean of 200 (the MLE's O(1/n) bias is far less),
    mean_error = fits.mean(axis=0) - np.log([THETA, BETA])
    assert np.all(np.abs(mean_error) < 4 * np.array([SE_LN_THETA, SE_LN_BETA]) / math.sqrt(seeds))
    # and the spread that the Fisher information predicts, within 20 % (a standard deviation of
    # 200 draws has a relative error of 1/sqrt(400) = 5 %: 20 % is 4 of them).
    assert fits.std(axis=0) == pytest.approx([SE_LN_THETA, SE_LN_BETA], rel=0.2)


def test_expected_counts_give_back_the_curve_they_came_from():
    """Fractional counts z_j = n_j p_j maximise the likelihood at the true curve exactly; the
    optimiser's gradient tolerance (1e-5 per simulation) leaves about 1e-5 in ln theta."""
    theta, beta = fit_lognormal(LEVELS, N, N * P)
    assert theta == pytest.approx(THETA, rel=1e-4) and beta == pytest.approx(BETA, rel=1e-4)


def test_an_uncertain_capacity_adds_its_dispersion():
    """Demand D = a x e^(beta_D eps) against a lognormal capacity (median C, beta_C): the
    fragility is lognormal with theta = C / a and beta = sqrt(beta_D^2 + beta_C^2)."""
    a, beta_D, C, beta_C = 0.1, 0.3, 0.06, 0.25
    rng = np.random.default_rng(5)
    demand = a * LEVELS[:, None] * np.exp(beta_D * rng.standard_normal((len(LEVELS), 500)))
    z = exceedance(demand, C, beta_C).sum(axis=1)
    assert not np.allclose(z, np.round(z))  # really fractional
    theta, beta = fit_lognormal(LEVELS, N, z)
    beta_true = math.hypot(beta_D, beta_C)
    # Expected counts vary less than binomial ones, so the binomial standard errors bound theirs.
    se_theta, se_beta = standard_errors(LEVELS, N, C / a, beta_true)
    assert abs(math.log(theta / (C / a))) < 4 * se_theta
    assert abs(math.log(beta / beta_true)) < 4 * se_beta


X3 = [0.2, 0.4, 0.8]
DEGENERATE = {
    "no exceedance": ([0, 0, 0], "no exceedance"),
    "all exceeded": ([10, 10, 10], "every simulation exceeded"),
    "a clean step": ([0, 10, 10], "no overlap"),
    "a step through one mixed stripe": ([0, 5, 10], "no overlap"),
    "flat": ([3, 3, 3], "do not grow"),
    "falling": ([9, 5, 1], "do not grow"),
}


@pytest.mark.parametrize("case", DEGENERATE)
def test_data_without_a_finite_mle_give_nan_and_say_why(case):
    z, why = DEGENERATE[case]
    assert np.isnan(fit_lognormal(X3, [10, 10, 10], z)).all()
    table = pd.DataFrame({"model": "FM1", "record": np.repeat(["r1", "r2"], 15),
                          "pga": np.tile(np.repeat(X3, 5), 2),
                          "p": np.tile(np.concatenate([[1.0] * (k // 2) + [0.0] * (5 - k // 2) for k in z]), 2)})
    row = fit_table(table, "pga", "p", ["model"], n_boot=20).iloc[0]
    assert why in row["note"] and np.isnan(row["theta"]) and row["n"] == 30


def test_one_level_only_gives_nan():
    assert np.isnan(fit_lognormal([0.5], [10], [5])).all()
    assert np.isnan(fit_lognormal([0.5, 0.5], [10, 10], [2, 7])).all()  # one level, twice


def test_barely_overlapping_data_are_fitted():
    """The edge of the existence conditions: one exceedance below one non-exceedance."""
    theta, beta = fit_lognormal(X3, [10, 10, 10], [0, 5, 9])
    assert 0.2 < theta < 0.8 and 0 < beta < 5
    theta, beta = fit_lognormal(X3 + [1.6], [10, 10, 10, 0], [0, 5, 9, 0])  # an empty stripe is ignored
    assert (theta, beta) == fit_lognormal(X3, [10, 10, 10], [0, 5, 9])


def record_table(rng, records=44, samples=10, beta_record=0.3, beta_sample=0.25) -> pd.DataFrame:
    """Per-simulation exceedances of a stripe study whose records differ: simulation s of
    record r exceeds at IM x when x >= its IM capacity theta e^(beta_record eps_r + beta_sample eta_rs).
    The marginal fragility is lognormal, theta and beta = hypot(beta_record, beta_sample) = 0.39."""
    levels = THETA * np.exp(0.39 * np.linspace(-1.8, 1.8, 8))
    ln_capacity = (math.log(THETA) + beta_record * rng.standard_normal((records, 1))
                   + beta_sample * rng.standard_normal((records, samples)))
    exceeded = np.log(levels)[None, None, :] >= ln_capacity[:, :, None]  # record, sample, level
    r, _, j = np.indices(exceeded.shape).reshape(3, -1)
    return pd.DataFrame({"model": "FM1", "record": [f"rsn{k}" for k in r], "pga": levels[j],
                         "p": exceeded.ravel().astype(float)})


def coverage(resampled: str, experiments: int) -> np.ndarray:
    """How often the 5-95 % bootstrap intervals of theta and beta hold the truth, over
    fixed-seed synthetic studies, resampling the column `resampled`."""
    beta_true = math.hypot(0.3, 0.25)
    hits = []
    for seed in range(experiments):
        table = record_table(np.random.default_rng(seed))
        table["simulation"] = np.arange(len(table))
        fit = fit_table(table, "pga", "p", ["model"], record=resampled, n_boot=100, seed=seed).iloc[0]
        assert fit["boot_fits"] == 100 and fit["n"] == 44 * 10 * 8
        hits.append((fit["theta_p05"] <= THETA <= fit["theta_p95"],
                     fit["beta_p05"] <= beta_true <= fit["beta_p95"]))
    return np.mean(hits, axis=0)


def test_record_bootstrap_intervals_cover_the_truth_and_a_simulation_bootstrap_would_not():
    """Nominal coverage is 0.90; over 30 experiments a coverage near 0.85 has a standard error
    of 0.065. Resampling records: theta at least 0.70 (nominal less 3 of those). beta's
    interval falls short with 44 records whose variation dominates (BCa with 100 resamples:
    0.82 over 150 experiments, where the plain percentile interval had 0.79; with 200
    resamples 0.87 against 0.84 over 300), so at least 0.65. Resampling simulations as if
    independent misses the records' correlation (measured 0.35 and 0.35 over 40): below 0.60
    in 20 experiments."""
    theta_coverage, beta_coverage = coverage("record", experiments=30)
    assert theta_coverage >= 0.70 and beta_coverage >= 0.65, (theta_coverage, beta_coverage)
    assert np.all(coverage("simulation", experiments=20) < 0.60)


def test_bca_interval_agrees_with_scipy_where_the_percentile_interval_does_not():
    """The standard deviation of 100 exponential draws: biased and skewed, so BCa moves the
    interval up by about a tenth. scipy.stats.bootstrap(method='BCa') on its own 20 000
    resamples is the reference; Monte Carlo noise between the two is about 1 %."""
    x = np.random.default_rng(1).exponential(1.0, 100)
    def std(a, axis=-1):
        return np.std(a, axis=axis, ddof=1)
    reference = stats.bootstrap((x,), std, confidence_level=0.9, n_resamples=20000,
                                method="BCa", rng=np.random.default_rng(2)).confidence_interval
    boot = std(x[np.random.default_rng(3).integers(0, len(x), (20000, len(x)))])
    jackknife = [std(np.delete(x, i)) for i in range(len(x))]
    ours = bca_interval(boot, std(x), jackknife)
    np.testing.assert_allclose(ours, [reference.low, reference.high], rtol=0.025)
    assert np.all(np.abs(np.percentile(boot, [5, 95]) / ours - 1) > 0.05)


def test_bca_interval_without_bias_or_skew_is_the_percentile_interval():
    boot = np.concatenate([-np.arange(1.0, 501), np.arange(1.0, 501)])  # symmetric about 0
    jackknife = [-1.0, 1.0, -2.0, 2.0]
    np.testing.assert_allclose(bca_interval(boot, 0.0, jackknife), np.percentile(boot, [5, 95]))
    # no jackknife value (no refit without one of the records succeeded): no acceleration
    np.testing.assert_allclose(bca_interval(boot, 0.0, []), np.percentile(boot, [5, 95]))


def test_every_curve_is_bootstrapped_on_the_same_record_resamples():
    one = record_table(np.random.default_rng(1))
    table = pd.concat([one, one.assign(model="FM2")], ignore_index=True)
    fits = fit_table(table, "pga", "p", ["model"], n_boot=50, seed=3)
    assert list(fits["model"]) == ["FM1", "FM2"]
    columns = ["theta", "beta", "theta_p05", "theta_p95", "beta_p05", "beta_p95"]
    assert fits.loc[0, columns].tolist() == fits.loc[1, columns].tolist()
    again = fit_table(table, "pga", "p", ["model"], n_boot=50, seed=3)
    pd.testing.assert_frame_equal(fits, again)
    other_seed = fit_table(table, "pga", "p", ["model"], n_boot=50, seed=4)
    assert other_seed.loc[0, "theta_p05"] != fits.loc[0, "theta_p05"]
    assert other_seed.loc[0, "theta"] == fits.loc[0, "theta"]  # the point estimate has no randomness


def test_stripe_counts_and_their_wilson_band():
    table = pd.DataFrame({"model": ["FM1"] * 13, "ls": "drift",
                          "pga": [0.2] * 10 + [0.4] * 3,
                          "p": [0.0] * 10 + [1.0, 0.5, np.nan]})
    stripes = stripe_counts(table, "pga", "p", ["model", "ls"])
    assert list(stripes.columns) == ["model", "ls", "pga", "n", "exceedances", "fraction",
                                     "fraction_lo", "fraction_hi"]
    assert stripes["n"].tolist() == [10, 2]  # the unknown exceedance is not counted
    assert stripes["exceedances"].tolist() == [0.0, 1.5]
    assert stripes["fraction"].tolist() == [0.0, 0.75]
    # Wilson at z = 0: [0, k^2 / (n + k^2)], k the 95th normal percentile for a 90 % band.
    k2 = stats.norm.ppf(0.95) ** 2
    assert stripes.loc[0, "fraction_lo"] == pytest.approx(0, abs=1e-15)
    assert stripes.loc[0, "fraction_hi"] == pytest.approx(k2 / (10 + k2), rel=1e-12)
    assert stripes.loc[1, "fraction_lo"] < 0.75 < stripes.loc[1, "fraction_hi"] < 1


def test_exceedance_of_deterministic_and_lognormal_capacities():
    demand = np.array([0.0, 0.05, 0.1, 0.2, np.nan])
    assert np.array_equal(exceedance(demand, 0.1), [0, 0, 1, 1, np.nan], equal_nan=True)
    p = exceedance(demand, 0.1, 0.3)
    assert p[0] == 0 and p[2] == 0.5 and np.isnan(p[4])
    assert p[3] == pytest.approx(stats.norm.cdf(math.log(2) / 0.3), rel=1e-12)
    assert p[1] == pytest.approx(1 - p[3], rel=1e-12)


@pytest.mark.parametrize("median, beta, words", [(0.0, 0.0, "capacity median = 0.0"),
                                                 (-1.0, 0.2, "capacity median = -1.0"),
                                                 (0.1, -0.2, "capacity beta = -0.2"),
                                                 (0.1, math.nan, "capacity beta = nan")])
def test_exceedance_refuses_impossible_capacities(median, beta, words):
    with pytest.raises(InputError, match=words):
        exceedance([0.1], median, beta)


def test_curve():
    p = curve(THETA, BETA, [THETA, THETA * math.exp(BETA), 0.0])
    assert p.tolist() == pytest.approx([0.5, stats.norm.cdf(1.0), 0.0])
