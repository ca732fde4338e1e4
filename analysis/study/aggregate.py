"""A study's results (one row per simulation) -> its answers, as tidy tables.

summary      per model and level: the distribution of each peak
ratios       per level and model: the paired ratios to FM1 (same record, level, friction sample)
fragility    per model and limit state: lognormal fragility by maximum likelihood (Baker 2015)
sensitivity  per model and level: Spearman rank correlation of each peak with each parameter

Each is computed per sweep point: `keys`, the swept building parameters (study.sweep, [] for
a study of one building), lead every grouping.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import fragility as fr
from .config import BASELINE, Study

PAIR = ["record", "level", "sample"]  # what one friction sample of one record at one level is
PERCENTILES = (16, 50, 84)


def distribution(values: pd.Series) -> pd.Series:
    """count, mean, median, dispersion (std of ln over the positive values), percentiles."""
    x = values.to_numpy(dtype=float)
    x = x[np.isfinite(x)]
    positive = x[x > 0]
    stats = {"count": len(x), "mean": x.mean() if len(x) else np.nan,
             "median": np.median(x) if len(x) else np.nan,
             "dispersion": np.log(positive).std(ddof=1) if len(positive) > 1 else np.nan,
             "zeros": int(np.sum(x == 0))}
    stats.update({f"p{p}": np.percentile(x, p) if len(x) else np.nan for p in PERCENTILES})
    return pd.Series(stats)


def _long(results: pd.DataFrame, keys: list[str], quantities) -> pd.DataFrame:
    return results.melt(id_vars=keys, value_vars=list(quantities), var_name="quantity")


def summary(results: pd.DataFrame, quantities, keys: list[str]) -> pd.DataFrame:
    by = [*keys, "model", "level"]
    long = _long(results, by, quantities)
    out = long.groupby([*by, "quantity"], sort=True)["value"].apply(distribution)
    return out.unstack().reset_index()


def paired_ratios(results: pd.DataFrame, quantities, keys: list[str]) -> pd.DataFrame:
    """One row per (sweep point, record, level, sample) and model other than FM1: peak /
    FM1's peak. Where FM1's peak is 0 (the base never slid) the ratio is undefined (NaN)."""
    wide = results.set_index([*keys, *PAIR, "model"])[list(quantities)].unstack("model")
    base = wide.xs(BASELINE, axis=1, level="model").replace(0.0, np.nan)
    frames = []
    for model in results["model"].unique():
        if model == BASELINE:
            continue
        ratio = wide.xs(model, axis=1, level="model") / base
        frames.append(ratio.assign(model=model).reset_index())
    return pd.concat(frames, ignore_index=True)


def ratios(pairs: pd.DataFrame, quantities, keys: list[str]) -> pd.DataFrame:
    """Statistics of the paired ratios (paired_ratios) per level and model: the study's
    Tables 2-4."""
    by = [*keys, "level", "model"]
    long = _long(pairs, by, quantities)
    out = long.groupby([*by, "quantity"])["value"].apply(_ratio_stats)
    return out.unstack().reset_index()


def _ratio_stats(values: pd.Series) -> pd.Series:
    stats = distribution(values)
    x = values.to_numpy(dtype=float)
    stats["undefined"] = int(np.sum(~np.isfinite(x)))
    stats["above_1"] = float(np.mean(x[np.isfinite(x)] > 1.0)) if np.isfinite(x).any() else np.nan
    return stats.drop("zeros")


def exceedances(results: pd.DataFrame, study: Study) -> pd.DataFrame:
    """Per simulation and limit state: the probability that the demand exceeds the capacity
    (0/1 for a fixed capacity). The demand is a magnitude: the peaks are, the residual base
    displacement is signed (the side the base came to rest on) and is compared by its size."""
    frames = []
    for ls in study.limit_states:
        p = fr.exceedance(np.abs(results[ls.quantity].to_numpy()), ls.median, ls.beta)
        frames.append(results[[*study.sweep, "model", "record", "level"]].assign(
            limit_state=ls.name, exceed=p))
    table = pd.concat(frames, ignore_index=True)
    # in the study's order, not alphabetical
    table["limit_state"] = pd.Categorical(table["limit_state"],
                                          [ls.name for ls in study.limit_states])
    return table


def sensitivity(results: pd.DataFrame, study: Study) -> pd.DataFrame:
    """Spearman's rho of each peak with each sampled (not fixed) friction and building
    parameter."""
    sampled = [k for k, d in study.friction.distributions.items() if d.kind != "fixed"]
    sampled += list(study.family.sampled)
    by = [*study.sweep, "model", "level"]
    rows = []
    for key, group in results.groupby(by):
        ranks = group[sampled + list(study.quantities)].rank()
        for q in study.quantities:
            for p in sampled:
                rows.append({**dict(zip(by, key)), "quantity": q, "parameter": p,
                             "rho": ranks[q].corr(ranks[p]), "count": len(group)})
    return pd.DataFrame(rows, columns=[*by, "quantity", "parameter", "rho", "count"])


