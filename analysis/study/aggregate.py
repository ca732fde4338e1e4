"""A study's results (one row per simulation) -> its answers, as tidy tables.

summary      per model and level: the distribution of each peak
ratios       per level and model: the paired ratios to FM1 (same record, level, friction sample)
fragility    per model and limit state: lognormal fragility by maximum likelihood (Baker 2015)
sensitivity  per model and level: Spearman rank correlation of each peak with each parameter

Each is computed per sweep point: `keys`, the swept building parameters (study.sweep, [] for
a study of one building), lead every grouping.

`results` is a DataFrame or a finished run's run.Results: each aggregate takes the columns it
uses (results[[...]]), a quantity at a time where it can, so that the memory it needs grows
with a few columns of the study, not with every column of it.
"""
from __future__ import annotations

from dataclasses import dataclass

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


def _table(per_quantity: dict[str, pd.Series], keys: list[str]) -> pd.DataFrame:
    """Statistics of each quantity (a Series indexed by keys and the statistic's name) as one
    table: the keys, the quantity, one column per statistic; rows sorted by keys, quantity."""
    stats = pd.concat(per_quantity, names=["quantity"])
    columns = list(pd.unique(stats.index.get_level_values(-1)))  # as the statistics come
    stats = stats.reorder_levels([*range(1, len(keys) + 1), 0, len(keys) + 1])
    return stats.sort_index(level=list(range(len(keys) + 1)), sort_remaining=False) \
        .unstack()[columns].reset_index()


def summary(results, quantities, keys: list[str]) -> pd.DataFrame:
    by = [*keys, "model", "level"]
    return _table({q: results[[*by, q]].groupby(by)[q].apply(distribution)
                   for q in quantities}, by)


def paired_ratios(results, quantities, keys: list[str]) -> pd.DataFrame:
    """One row per (sweep point, record, level, sample) and model other than FM1: peak /
    FM1's peak. Where FM1's peak is 0 (the base never slid) the ratio is undefined (NaN)."""
    pairs = _Pairs.of(results, keys)
    ratios = {q: pairs.ratios(results[[q]][q].to_numpy()) for q in quantities}
    return pd.concat([pairs.keys.assign(**{q: ratios[q][m] for q in quantities}, model=m)
                      for m in pairs.models], ignore_index=True)


def ratios(results, quantities, keys: list[str]) -> pd.DataFrame:
    """Statistics of the paired ratios per level and model: the study's Tables 2-4; one
    quantity at a time."""
    pairs = _Pairs.of(results, keys)
    by = [*keys, "level", "model"]
    per_quantity = {}
    for q in quantities:
        ratio = pairs.ratios(results[[q]][q].to_numpy())
        long = pd.concat([pairs.keys[[*keys, "level"]].assign(model=m, value=ratio[m])
                          for m in pairs.models], ignore_index=True)
        per_quantity[q] = long.groupby(by)["value"].apply(_ratio_stats)
    return _table(per_quantity, by)


@dataclass(frozen=True)
class _Pairs:
    """Which pair each simulation belongs to, so that a peak of every simulation becomes a
    float per pair and model."""
    keys: pd.DataFrame   # one row per pair (its sweep point and PAIR), sorted
    pair: np.ndarray     # each simulation's row in keys
    model: np.ndarray    # each simulation's model
    models: list[str]    # the models other than FM1, in the order of the results

    @classmethod
    def of(cls, results, keys: list[str]) -> "_Pairs":
        sims = results[[*keys, *PAIR, "model"]]
        keys, pair = _coded(sims, [*keys, *PAIR])
        model = sims["model"].to_numpy()
        return cls(keys, pair, model, [m for m in pd.unique(model) if m != BASELINE])

    def peaks(self, x: np.ndarray, model: str) -> np.ndarray:
        """The model's peak x in each pair; NaN where the pair lacks the model."""
        per_pair = np.full(len(self.keys), np.nan)
        mine = self.model == model
        per_pair[self.pair[mine]] = x[mine]
        return per_pair

    def ratios(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Per model other than FM1: its peak x over FM1's in each pair."""
        base = self.peaks(x, BASELINE)
        base[base == 0.0] = np.nan
        return {m: self.peaks(x, m) / base for m in self.models}


def _coded(frame: pd.DataFrame, by: list[str]) -> tuple[pd.DataFrame, np.ndarray]:
    """The distinct values of the columns `by` (a row each, sorted) and each row's number
    among them."""
    code = frame.groupby(by, sort=True).ngroup().to_numpy()
    _, first = np.unique(code, return_index=True)
    return frame[by].iloc[first].reset_index(drop=True), code


def _ratio_stats(values: pd.Series) -> pd.Series:
    stats = distribution(values)
    x = values.to_numpy(dtype=float)
    stats["undefined"] = int(np.sum(~np.isfinite(x)))
    stats["above_1"] = float(np.mean(x[np.isfinite(x)] > 1.0)) if np.isfinite(x).any() else np.nan
    return stats.drop("zeros")


def exceedance_counts(results, study: Study) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The exceedances of the limit states, one demand at a time: (cells, stripes). cells: per
    limit state, model, sweep point, record and level, n, the simulations whose demand is
    known, and z, the sum of their probabilities of exceeding the capacity (0/1 for a fixed
    capacity): all that the fragility fit and its bootstrap over records need. stripes: the
    same summed over the records (fragility.stripe_counts), from the simulations themselves,
    in the order the risk's stripe estimate was made from. The demand is a magnitude: the
    peaks are, the residual base displacement is signed (the side the base came to rest on)
    and is compared by its size."""
    group = ["model", *study.sweep]
    names = [ls.name for ls in study.limit_states]  # in the study's order, not alphabetical
    cells, stripes = [], []
    for i, ls in enumerate(study.limit_states):
        sims = results[[*group, "record", "level", ls.quantity]]
        p = fr.exceedance(np.abs(sims.pop(ls.quantity).to_numpy()), ls.median, ls.beta)
        named = pd.Categorical.from_codes(np.full(len(sims), i), names)
        sims = sims.assign(exceed=p, limit_state=named)
        cells.append(fr.cell_counts(sims, "level", "exceed", ["limit_state", *group]))
        stripes.append(fr.stripe_counts(sims, "level", "exceed", ["limit_state", *group]))
    return pd.concat(cells, ignore_index=True), pd.concat(stripes, ignore_index=True)


def sensitivity(results, study: Study) -> pd.DataFrame:
    """Spearman's rho of each peak with each sampled (not fixed) friction and building
    parameter, per sweep point, model and level: the ranks of the parameters are kept, those
    of the peaks made one at a time."""
    sampled = [k for k, d in study.friction.distributions.items() if d.kind != "fixed"]
    sampled += list(study.family.sampled)
    keys = [*study.sweep, "model", "level"]
    cells, cell = _coded(results[keys], keys)
    order = np.argsort(cell, kind="stable")
    members = np.split(order, np.flatnonzero(np.diff(cell[order])) + 1)  # in the results' order

    def ranks(column: str) -> list[pd.Series]:
        x = results[[column]][column].to_numpy()
        return [pd.Series(x[rows]).rank() for rows in members]
    parameters = {p: ranks(p) for p in sampled}
    rho = {q: [[r.corr(parameters[p][c]) for p in sampled] for c, r in enumerate(ranks(q))]
           for q in study.quantities}
    rows = [{**cells.iloc[c].to_dict(), "quantity": q, "parameter": p, "rho": rho[q][c][k],
             "count": len(members[c])}
            for c in range(len(cells)) for q in study.quantities for k, p in enumerate(sampled)]
    return pd.DataFrame(rows, columns=[*keys, "quantity", "parameter", "rho", "count"])
