"""The aggregates of `stickslip study report` read results.parquet a few columns at a time
(analysis/study/run.Results) and compute each from the columns it uses, so that the client's
memory grows with a few columns of the study, not with all of them.

The reference is the full-frame formulation they replaced, written here on the whole
DataFrame (melt, unstack, one exceedance table over every limit state): on results with NaN
demands, stuck bases (zeros) and FM1 peaks of zero (undefined ratios), the tables must be the
same to the last bit.
"""
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.study import aggregate, report
from analysis.study import fragility as fr
from analysis.study.aggregate import PAIR, _ratio_stats, distribution
from analysis.study.config import BASELINE, parse_study
from analysis.study.run import Results

STUDY = """
name = "columns"
[building]
preset = "paper-4story"
storey_height = 3.0
[records]
suites = ["fema-p695-far-field"]
[intensity]
measure = "pga"
levels = [0.1, 0.3, 0.6]
[friction]
samples = 5
seed = 4
mu_d = { dist = "lognormal", median = 0.05, cov = 0.25 }
mu_ratio = { dist = "uniform", low = 1.5, high = 2.5 }
v_s = { dist = "uniform", low = 0.04, high = 0.08 }
delta = 1.0
[[limit_state]]
name = "base 5 cm"
quantity = "base_disp_max"
capacity = 0.05
[[limit_state]]
name = "drift"
quantity = "drift_ratio_max"
capacity = { median = 0.001, beta = 0.3 }
[[limit_state]]
name = "residual"
quantity = "base_disp_residual"
capacity = 0.01
"""
MODELS = ("FM1", "FM2", "FM3")
NOT_AN_AGGREGATE = ("record_name", "scale", "mu_s", "delta", "pga_g", "transitions",
                    "reversals", "energy_error")  # in every row, used by no aggregate


@pytest.fixture(scope="module")
def study():
    return parse_study(textwrap.dedent(STUDY), Path("columns.toml"))


@pytest.fixture(scope="module")
def results(study) -> pd.DataFrame:
    """Rows in a run's order (record, level, sample, model) with every column of a run: 4
    records x 3 levels x 5 samples x 3 models."""
    rng = np.random.default_rng(8)
    levels = np.asarray(study.intensity.levels)
    r, l, s, m = (a.ravel() for a in np.indices((4, 3, 5, 3)))
    n = len(r)
    base = 0.06 * levels[l] / 0.3 * rng.lognormal(0, 0.5, n)
    base[rng.random(n) < 0.15] = 0.0           # stuck bases: zeros, and FM1 zeros undefined
    drift = 0.003 * levels[l] * rng.lognormal(0, 0.4, n)
    drift[(m == 2) & (l == 0)] = np.nan        # a model and level with no known drift
    drift[rng.random(n) < 0.05] = np.nan
    mu_d = rng.lognormal(np.log(0.05), 0.25, n // 3)[(r * 3 + l) * 5 + s]
    frame = pd.DataFrame({
        "sim": np.arange(n), "record": r, "record_name": [f"r{x}" for x in r],
        "level": levels[l], "scale": levels[l] / 0.3, "sample": s,
        "model": np.asarray(MODELS)[m], "mu_d": mu_d, "mu_ratio": rng.uniform(1.5, 2.5, n),
        "mu_s": 2 * mu_d, "v_s": rng.uniform(0.04, 0.08, n), "delta": 1.0, "pga_g": levels[l],
        "base_disp_max": base, "top_disp_max": 2 * drift, "top_acc_max": rng.uniform(1, 5, n),
        "drift_max": drift, "base_disp_residual": base * rng.uniform(-1, 1, n),
        "slip_time": np.where(base > 0, rng.uniform(0, 10, n), 0.0),
        "transitions": 3, "reversals": 1, "energy_error": 1e-9, "anomalies": 0,
        "drift_ratio_max": drift / 3.0})
    assert (frame["base_disp_max"][frame["model"] == BASELINE] == 0).sum() >= 3
    return frame


class Reading(Results):
    """Results that note the columns of each read."""

    def __init__(self, *args):
        super().__init__(*args)
        self.reads = []

    def __getitem__(self, columns):
        self.reads.append(list(columns))
        return super().__getitem__(columns)


@pytest.fixture(scope="module")
def on_disk(results, tmp_path_factory) -> Reading:
    path = tmp_path_factory.mktemp("columns") / "results.parquet"
    results.to_parquet(path, index=False)
    return Reading(path, "rebuild")


@pytest.fixture(scope="module")
def agg(study, on_disk) -> report.Aggregates:
    return report.aggregates(study, on_disk)


def _long(frame, keys, quantities):
    return frame.melt(id_vars=keys, value_vars=list(quantities), var_name="quantity")


def test_summary_and_ratios_equal_the_full_frame_ones(study, results, agg):
    q = study.quantities
    summary = (_long(results, ["model", "level"], q).groupby(["model", "level", "quantity"])
               ["value"].apply(distribution).unstack().reset_index())
    pd.testing.assert_frame_equal(agg.summary, summary, check_exact=True)
    assert summary["count"].min() == 0 and summary["zeros"].max() > 0  # NaN and zeros met
    wide = results.set_index(PAIR + ["model"])[list(q)].unstack("model")
    base = wide.xs(BASELINE, axis=1, level="model").replace(0.0, np.nan)
    pairs = pd.concat([(wide.xs(m, axis=1, level="model") / base).assign(model=m).reset_index()
                       for m in MODELS[1:]], ignore_index=True)
    ratios = (_long(pairs, ["level", "model"], q).groupby(["level", "model", "quantity"])
              ["value"].apply(_ratio_stats).unstack().reset_index())
    pd.testing.assert_frame_equal(agg.ratios, ratios, check_exact=True)
    assert ratios["undefined"].max() > 0  # FM1's zeros
    shown = report._shown(study)
    pd.testing.assert_frame_equal(agg.pairs, pairs[[*PAIR, *shown, "model"]], check_exact=True)


def test_fragility_from_counts_per_limit_state_equals_the_fit_of_every_exceedance(study,
                                                                                  results, agg):
    # one per-simulation table over every limit state, fitted and counted whole
    table = pd.concat([results[["model", "record", "level"]].assign(
        limit_state=ls.name,
        exceed=fr.exceedance(np.abs(results[ls.quantity].to_numpy()), ls.median, ls.beta))
        for ls in study.limit_states], ignore_index=True)
    table["limit_state"] = pd.Categorical(table["limit_state"],
                                          [ls.name for ls in study.limit_states])
    group = ["limit_state", "model"]
    fits = fr.fit_table(table, "level", "exceed", group, n_boot=report.N_BOOT,
                        seed=study.friction.seed)
    pd.testing.assert_frame_equal(agg.fragility.drop(columns="measure"), fits, check_exact=True)
    assert fits["theta"].notna().sum() >= 3
    stripes = fr.stripe_counts(table, "level", "exceed", group)
    pd.testing.assert_frame_equal(agg.stripes, stripes, check_exact=True)  # risk's input


def test_sensitivity_equals_the_ranks_of_each_group_whole(study, results, agg):
    sampled = ["mu_d", "mu_ratio", "v_s"]  # delta is fixed
    rows = []
    for (model, level), group in results.groupby(["model", "level"]):
        ranks = group[sampled + list(study.quantities)].rank()
        rows += [{"model": model, "level": level, "quantity": q, "parameter": p,
                  "rho": ranks[q].corr(ranks[p]), "count": len(group)}
                 for q in study.quantities for p in sampled]
    pd.testing.assert_frame_equal(agg.sensitivity, pd.DataFrame(rows), check_exact=True)


def test_the_report_reads_a_few_columns_at_a_time(study, on_disk, agg, tmp_path):
    """Each read asks for the columns of one aggregate (at most the pair's keys and the model),
    never for a column no aggregate uses; the PDF too."""
    report.write(study, {}, on_disk, agg, tmp_path)
    read = {c for columns in on_disk.reads for c in columns}
    assert max(map(len, on_disk.reads)) <= len(PAIR) + 1
    assert not read & set(NOT_AN_AGGREGATE)
    assert set(study.quantities) <= read
