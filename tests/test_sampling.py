"""The sampler: marginals against independently written cdfs, strata, seeding, and every
error of a distribution table."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.errors import InputError
from analysis.study.sampling import Distribution, sample

SOURCE = "study.toml: [friction.mu_d]"
N = 2000
BETA = math.sqrt(math.log(1 + 0.3 ** 2))  # lognormal with cov 0.3

# Each table with its cdf, written from scipy directly rather than through Distribution.
# The truncated lognormal is a truncated normal of ln X.
CASES = {
    "uniform": ({"dist": "uniform", "low": 1.5, "high": 2.5}, stats.uniform(1.5, 1.0).cdf),
    "normal": ({"dist": "normal", "mean": 0.05, "std": 0.01}, stats.norm(0.05, 0.01).cdf),
    "normal truncated": (
        {"dist": "normal", "mean": 0.05, "std": 0.02, "lower": 0.03, "upper": 0.1},
        stats.truncnorm(-1.0, 2.5, loc=0.05, scale=0.02).cdf),
    "lognormal": ({"dist": "lognormal", "median": 0.0423, "cov": 0.3},
                  stats.lognorm(s=BETA, scale=0.0423).cdf),
    "lognormal truncated": (
        {"dist": "lognormal", "median": 0.05, "cov": 0.3, "lower": 0.04, "upper": 0.09},
        lambda x: stats.truncnorm((math.log(0.04 / 0.05)) / BETA, (math.log(0.09 / 0.05)) / BETA,
                                  loc=math.log(0.05), scale=BETA).cdf(np.log(x))),
}


@pytest.mark.parametrize("method", ["monte-carlo", "latin-hypercube"])
@pytest.mark.parametrize("case", CASES)
def test_marginals_match_the_requested_distribution(case, method):
    table, cdf = CASES[case]
    x = sample({"x": Distribution.from_table(table, SOURCE)}, N, method, seed=1)["x"]
    # At n = 2000 a 1e-3 KS level has a critical distance of 0.044: a wrong parameter
    # (median off by 10 %, say) is far beyond it.
    assert stats.kstest(x, cdf).pvalue > 1e-3
    assert x.min() >= table.get("lower", -np.inf) and x.max() <= table.get("upper", np.inf)


def test_a_wrong_distribution_fails_the_same_check():
    """The KS check above can fail: a median 10 % off is rejected."""
    table, _ = CASES["lognormal"]
    x = sample({"x": Distribution.from_table(table, SOURCE)}, N, "monte-carlo", seed=1)["x"]
    assert stats.kstest(x, stats.lognorm(s=BETA, scale=1.1 * 0.0423).cdf).pvalue < 1e-3


def test_latin_hypercube_puts_one_sample_in_each_stratum_of_each_column():
    tables = {name: CASES[name][0] for name in ("uniform", "lognormal truncated", "normal")}
    frame = sample({name: Distribution.from_table(t, SOURCE) for name, t in tables.items()},
                   N, "latin-hypercube", seed=7)
    for name in tables:
        strata = np.floor(CASES[name][1](frame[name].to_numpy()) * N).astype(int)
        assert np.array_equal(np.sort(strata), np.arange(N)), name
    # The columns are paired at random, not stratum k with stratum k.
    assert abs(stats.spearmanr(frame["uniform"], frame["normal"]).statistic) < 0.1


def test_fixed_parameters_give_constant_columns_in_the_order_given():
    dists = {"mu_d": Distribution.from_table(CASES["lognormal"][0], SOURCE),
             "delta": Distribution.from_table(1, SOURCE),
             "v_s": Distribution.from_table({"dist": "fixed", "value": 0.0423}, SOURCE)}
    frame = sample(dists, 50, "monte-carlo", seed=0)
    assert list(frame.columns) == ["mu_d", "delta", "v_s"] and len(frame) == 50
    assert (frame["delta"] == 1.0).all() and (frame["v_s"] == 0.0423).all()
    assert frame["mu_d"].nunique() == 50


def test_fixing_a_parameter_leaves_the_other_columns_unchanged():
    random_v_s = {"mu_d": Distribution("uniform", (0.02, 0.1)),
                  "v_s": Distribution("uniform", (0.02, 0.08))}
    fixed_v_s = {**random_v_s, "v_s": Distribution("fixed", (0.0423,))}
    for method in ("monte-carlo", "latin-hypercube"):
        pd.testing.assert_series_equal(sample(random_v_s, 100, method, 3)["mu_d"],
                                       sample(fixed_v_s, 100, method, 3)["mu_d"])


@pytest.mark.parametrize("method", ["monte-carlo", "latin-hypercube"])
def test_the_seed_alone_fixes_the_samples(method):
    dists = {"mu_d": Distribution("lognormal", (0.05, 0.2)), "ratio": Distribution("uniform", (1.5, 2.5))}
    pd.testing.assert_frame_equal(sample(dists, 300, method, 42), sample(dists, 300, method, 42))
    assert not np.any(sample(dists, 300, method, 42).to_numpy() == sample(dists, 300, method, 43).to_numpy())


def test_distribution_description_and_support():
    d = Distribution.from_table({"dist": "lognormal", "median": 0.05, "cov": 0.2, "lower": 0.01}, SOURCE)
    assert str(d) == "lognormal(median=0.05, cov=0.2) truncated to [0.01, inf]"
    assert d.support() == (0.01, math.inf)
    assert Distribution("normal", (0.05, 0.01)).support() == (-math.inf, math.inf)
    # A truncation below moves the median up (0.01 is 8 standard deviations out: not visibly).
    assert Distribution("lognormal", (0.05, 0.2), lower=0.04).median() > 0.051
    assert Distribution("lognormal", (0.05, 0.2)).median() == pytest.approx(0.05, rel=1e-12)


# (table, words the message must contain: the key and the offending value)
ERRORS = [
    ("0.05", ["'0.05'", "neither a number nor a table"]),
    ([0.05], ["[0.05]"]),
    (math.nan, ["value = nan"]),
    ({"median": 0.05}, ["missing key 'dist'"]),
    ({"dist": "gamma", "shape": 2}, ["dist = 'gamma'"]),
    ({"dist": 3}, ["dist = 3"]),
    ({"dist": ["normal"]}, ["dist = ['normal']"]),
    ({"dist": "normal", "mean": 0.05, "sdt": 0.01}, ["unknown key 'sdt'", "0.01"]),
    ({"dist": "fixed", "value": 0.05, "lower": 0.0}, ["unknown key 'lower'", "fixed"]),
    ({"dist": "normal", "mean": 0.05}, ["missing key 'std'", "normal"]),
    ({"dist": "uniform", "high": 0.1}, ["missing key 'low'", "uniform"]),
    ({"dist": "lognormal", "median": "0.05", "cov": 0.2}, ["median = '0.05'", "not a number"]),
    ({"dist": "lognormal", "median": 0.05, "cov": True}, ["cov = True", "not a number"]),
    ({"dist": "normal", "mean": 0.05, "std": 0.01, "upper": "0.1"}, ["upper = '0.1'"]),
    ({"dist": "normal", "mean": math.inf, "std": 0.01}, ["mean = inf", "finite"]),
    ({"dist": "normal", "mean": 0.05, "std": 0}, ["std = 0", "positive"]),
    ({"dist": "normal", "mean": 0.05, "std": -0.01}, ["std = -0.01", "positive"]),
    ({"dist": "uniform", "low": 0.1, "high": 0.1}, ["high = 0.1", "low = 0.1"]),
    ({"dist": "uniform", "low": 0.1, "high": 0.02}, ["high = 0.02", "low = 0.1"]),
    ({"dist": "lognormal", "median": 0.05, "cov": 0}, ["cov = 0", "positive"]),
    ({"dist": "lognormal", "median": -0.05, "cov": 0.2}, ["median = -0.05", "positive"]),
    ({"dist": "normal", "mean": 0.05, "std": 0.01, "lower": 0.1, "upper": 0.02},
     ["lower = 0.1", "upper = 0.02"]),
    ({"dist": "normal", "mean": 0.05, "std": 0.01, "lower": 0.05, "upper": 0.05}, ["lower = 0.05"]),
    ({"dist": "normal", "mean": 0.05, "std": 0.01, "lower": math.nan}, ["lower = nan"]),
    ({"dist": "lognormal", "median": 0.05, "cov": 0.2, "lower": -0.1}, ["lower = -0.1", "below zero"]),
    ({"dist": "uniform", "low": 0.02, "high": 0.1, "lower": 0.2}, ["lower = 0.2", "no probability"]),
    ({"dist": "uniform", "low": 0.02, "high": 0.1, "upper": 0.01}, ["upper = 0.01", "no probability"]),
    ({"dist": "normal", "mean": 0.05, "std": 0.01, "lower": 0.11}, ["lower = 0.11", "only"]),
]


@pytest.mark.parametrize("table, words", ERRORS, ids=[str(t) for t, _ in ERRORS])
def test_every_fault_in_a_table_is_named(table, words):
    with pytest.raises(InputError) as caught:
        Distribution.from_table(table, SOURCE)
    assert caught.value.source == SOURCE
    message = str(caught.value)
    assert message.startswith(SOURCE + ": ")
    for word in words:
        assert word in message, (word, message)


def test_valid_tables_pass():
    """The limits of the checks above are where they should be."""
    Distribution.from_table({"dist": "lognormal", "median": 0.05, "cov": 0.2, "lower": 0}, SOURCE)
    Distribution.from_table({"dist": "uniform", "low": 1, "high": 2, "lower": 1.5}, SOURCE)
    Distribution.from_table({"dist": "normal", "mean": 0.05, "std": 0.01, "lower": 0.09}, SOURCE)
    assert Distribution.from_table(2, SOURCE) == Distribution("fixed", (2.0,))


@pytest.mark.parametrize("method, n, words", [("lhs", 10, ["method = 'lhs'"]),
                                              ("monte-carlo", 0, ["n = 0"]),
                                              ("monte-carlo", 2.5, ["n = 2.5"])])
def test_sampler_arguments_are_checked(method, n, words):
    with pytest.raises(InputError) as caught:
        sample({"x": Distribution("uniform", (0, 1))}, n, method, seed=0)
    assert all(word in str(caught.value) for word in words)
