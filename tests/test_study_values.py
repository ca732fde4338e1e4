"""A study's numbers recomputed by hand from its results.parquet: the paired ratios of
ratios.csv, the fragility medians of fragility.csv (by a plain maximisation of the binomial
likelihood, tests/test_physics_references.py) and the PGV scaling of its records.

The study is tiny and covers what the other study tests do not: stochastic records, the
`pgv` intensity measure and Monte Carlo sampling, on the one-storey building.
"""
import textwrap

import numpy as np
import pandas as pd
import pytest

from scipy import stats

from analysis.cli import main
from analysis.study.config import load_records, load_study
from test_physics_references import binomial_mle

STUDY = """
name = "values"
[building]
preset = "paper-sdof"
T = 0.5
[records.stochastic]
count = 4
seed = 5
arias = 0.5
d5_95 = 6.0
t_mid = 4.0
duration = 16.0
[intensity]
measure = "pgv"
levels = [0.1, 0.2, 0.35, 0.6]
[friction]
sampling = "monte-carlo"
samples = 6
seed = 3
mu_d = { dist = "uniform", low = 0.03, high = 0.08 }
mu_ratio = { dist = "uniform", low = 1.5, high = 2.5 }
[[limit_state]]
name = "base 4 cm"
quantity = "base_disp_max"
capacity = 0.04
"""
QUANTITIES = ["base_disp_max", "top_disp_max", "top_acc_max", "drift_max"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("values")
    (folder / "values.toml").write_text(textwrap.dedent(STUDY))
    out = folder / "out"
    assert main(["study", str(folder / "values.toml"), "--out", str(out)]) == 0
    return folder / "values.toml", out, pd.read_parquet(out / "results.parquet")


def test_records_are_scaled_to_each_pgv_level(study):
    # PGV by hand: max |v|, v the running trapezoid sum of the accelerations from rest.
    path, _, results = study
    records = load_records(load_study(path))
    pgv = [np.abs(np.concatenate(([0.0], np.cumsum((r.acc[1:] + r.acc[:-1]) / 2 * r.dt)))).max()
           for r in records]
    np.testing.assert_allclose(results["scale"] * np.take(pgv, results["record"]),
                               results["level"], rtol=1e-12)
    assert results["record_name"].nunique() == 4 and (results["mu_d"].between(0.03, 0.08)).all()


def test_paired_ratios_are_each_model_over_fm1_in_the_same_pair(study):
    # ratios.csv from results.parquet by hand: divide each FM2/FM3 row by the FM1 row of the
    # same record, level and friction sample, then take the statistics per level.
    _, out, results = study
    table = pd.read_csv(out / "ratios.csv")
    assert set(table["model"]) == {"FM2", "FM3"}  # FM1 is the baseline, not a ratio
    pairs = results.set_index(["record", "level", "sample", "model"])[QUANTITIES]
    checked = 0
    for (level, model), rows in table.groupby(["level", "model"]):
        mine = pairs.xs(model, level="model").xs(level, level="level")
        fm1 = pairs.xs("FM1", level="model").xs(level, level="level")
        for q in QUANTITIES:
            ratio = (mine[q] / fm1[q].replace(0.0, np.nan)).to_numpy()
            row = rows[rows["quantity"] == q].iloc[0]
            finite = ratio[np.isfinite(ratio)]
            assert row["undefined"] == np.count_nonzero(~np.isfinite(ratio))
            assert row["count"] == finite.size
            if not finite.size:
                continue
            assert row["median"] == pytest.approx(np.median(finite), rel=1e-12)
            assert row["mean"] == pytest.approx(finite.mean(), rel=1e-12)
            assert row["p84"] == pytest.approx(np.percentile(finite, 84), rel=1e-12)
            assert row["above_1"] == pytest.approx(np.mean(finite > 1.0), abs=1e-12)
            # over the positive ratios: a base that slid under FM1 may stick under FM2 (ratio 0)
            positive = finite[finite > 0]
            assert row["dispersion"] == pytest.approx(np.std(np.log(positive), ddof=1), rel=1e-12)
            checked += 1
    assert checked >= 4 * 2 * 3  # the base of a light shaking may not slide under FM1


def test_fragility_median_is_the_binomial_maximum_of_the_stripe_counts(study):
    # fragility.csv from results.parquet by hand: at each level, how many simulations' base
    # displacement reached the 4 cm capacity, then the binomial likelihood maximised by
    # Nelder-Mead. Measured agreement 3e-5 (the optimisers' tolerances); 1e-4 allowed.
    _, out, results = study
    fits = pd.read_csv(out / "fragility.csv").set_index("model")
    for model, rows in results.groupby("model"):
        stripes = rows.groupby("level")["base_disp_max"].agg(
            n="count", z=lambda d: int(np.sum(d >= 0.04)))
        theta, beta = binomial_mle(stripes.index.to_numpy(), stripes["n"].to_numpy(),
                                   stripes["z"].to_numpy())
        assert fits.loc[model, "theta"] == pytest.approx(theta, rel=1e-4), model
        assert fits.loc[model, "beta"] == pytest.approx(beta, rel=1e-4), model
        assert fits.loc[model, "n"] == len(rows) == 4 * 4 * 6


def test_summary_is_each_peaks_distribution_per_model_and_level(study):
    # summary.csv by hand: count, mean, median, percentiles, zeros (a base that never slid),
    # and the dispersion: the standard deviation (n - 1) of ln over the positive values.
    _, out, results = study
    table = pd.read_csv(out / "summary.csv").set_index(["model", "level", "quantity"])
    zeros = 0
    for (model, level), rows in results.groupby(["model", "level"]):
        for q in QUANTITIES + ["base_disp_residual", "slip_time"]:  # the residual is signed
            x = rows[q].to_numpy()
            row = table.loc[(model, level, q)]
            positive = x[x > 0]
            assert (row["count"], row["zeros"]) == (x.size, np.count_nonzero(x == 0))
            assert row["mean"] == pytest.approx(x.mean(), rel=1e-12)
            assert row["median"] == pytest.approx(np.median(x), rel=1e-12)
            assert row["p16"] == pytest.approx(np.percentile(x, 16), rel=1e-12, abs=1e-300)
            assert row["dispersion"] == pytest.approx(np.std(np.log(positive), ddof=1), rel=1e-12)
            zeros += row["zeros"]
    assert len(table) == 3 * 4 * (len(QUANTITIES) + 2)
    assert zeros > 0, "the lightest level should leave some bases stuck"


def test_distribution_of_a_few_values_by_hand():
    # Two positive values and two zeros: dispersion std(ln [1, e], n - 1) = sqrt(1/2); one
    # positive value has no dispersion.
    from analysis.study.aggregate import distribution
    stats = distribution(pd.Series([0.0, 1.0, 0.0, np.e]))
    assert (stats["count"], stats["zeros"]) == (4, 2)
    assert stats["dispersion"] == pytest.approx(np.sqrt(0.5), rel=1e-15)
    assert stats["mean"] == pytest.approx((1 + np.e) / 4, rel=1e-15)
    assert np.isnan(distribution(pd.Series([0.0, 2.0]))["dispersion"])


def test_ratio_statistics_of_a_few_ratios_by_hand():
    # above_1 is the share of defined ratios strictly above 1 (a ratio of exactly 1, a storey
    # that moved the same under both models, is not above); NaN ratios are undefined.
    from analysis.study.aggregate import _ratio_stats
    stats = _ratio_stats(pd.Series([0.5, 1.0, 2.0, np.nan]))
    assert (stats["count"], stats["undefined"]) == (3, 1)
    assert stats["above_1"] == pytest.approx(1 / 3, rel=1e-15)
    assert stats["median"] == 1.0


def test_sensitivity_is_spearmans_rho_with_each_sampled_parameter(study):
    # sensitivity.csv against scipy's Spearman correlation, per model and level, for the
    # sampled parameters only (mu_d and mu_ratio; v_s and delta are fixed in this study).
    _, out, results = study
    table = pd.read_csv(out / "sensitivity.csv")
    assert set(table["parameter"]) == {"mu_d", "mu_ratio"}
    for row in table.itertuples():
        group = results[(results["model"] == row.model) & (results["level"] == row.level)]
        rho = stats.spearmanr(group[row.quantity], group[row.parameter]).statistic
        assert row.rho == pytest.approx(rho, rel=1e-12, nan_ok=True), row
        assert row.count == len(group) == 4 * 6
