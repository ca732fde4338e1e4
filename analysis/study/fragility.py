"""Lognormal fragility functions fitted by maximum likelihood to stripe data.

Baker, J. W. (2015). Efficient analytical fragility function fitting using dynamic structural
analysis. Earthquake Spectra 31(1), 579-599. At each intensity level x_j of a multiple-stripe
analysis, n_j simulations run and z_j of them exceed the limit state. The fragility

    P(exceed | IM = x) = Phi(ln(x / theta) / beta)

is fitted by maximising the binomial likelihood of the observed z_j:

    ln L(theta, beta) = sum_j  z_j ln p_j + (n_j - z_j) ln(1 - p_j),   p_j = Phi(ln(x_j / theta) / beta)

less the binomial coefficients ln C(n_j, z_j), which do not depend on theta and beta. Without
them z_j may be fractional: the expected number of exceedances when the capacity is itself
lognormal, each simulation adding its probability of exceeding it.

Confidence intervals come from a bootstrap over records (the simulations of one record at all
levels are not independent, the records are): resample the records with replacement, sum
their stripe counts and refit. The interval is the bias-corrected and accelerated (BCa) one
(Efron 1987; Efron & Tibshirani 1993, ch. 14): with a few dozen records the MLE of beta is
biased low and skewed, and the plain percentile interval covers the truth too rarely
(0.84 against 0.90 measured on synthetic studies of 44 records; BCa 0.87). The bias
correction z0 comes from the share of resamples below the estimate, the acceleration a from
a jackknife that leaves out one record at a time (a group of records, with more than 50).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import optimize, special

from ..errors import InputError

CONFIDENCE = 0.90  # of the bootstrap intervals: 5 % to 95 %
_LN_SQRT_2PI = 0.5 * math.log(2 * math.pi)


def curve(theta: float, beta: float, im_grid) -> np.ndarray:
    """The fitted fragility Phi(ln(x / theta) / beta) at the intensities im_grid."""
    with np.errstate(divide="ignore"):  # a grid from x = 0: ln 0 = -inf, P = 0
        return special.ndtr(np.log(np.asarray(im_grid, dtype=float) / theta) / beta)


def exceedance(demand, capacity_median: float, capacity_beta: float = 0.0) -> np.ndarray:
    """The probability that each simulation's demand D exceeds the limit state's capacity C.

    A deterministic capacity (capacity_beta = 0): 1.0 where D >= C, else 0.0. A lognormal
    capacity with median C and dispersion beta_C: P(C <= D) = Phi(ln(D / C) / beta_C).
    NaN demands stay NaN.
    """
    if not capacity_median > 0:
        raise InputError(f"capacity median = {capacity_median!r} must be positive")
    if not capacity_beta >= 0:
        raise InputError(f"capacity beta = {capacity_beta!r} must be zero or positive")
    demand = np.asarray(demand, dtype=float)
    if capacity_beta == 0:
        return np.where(np.isnan(demand), np.nan, (demand >= capacity_median).astype(float))
    with np.errstate(divide="ignore"):  # D = 0 (a base that never slid): ln 0 = -inf, P = 0
        return special.ndtr(np.log(demand / capacity_median) / capacity_beta)


def fit_lognormal(im, n, exceed) -> tuple[float, float]:
    """The maximum-likelihood (theta, beta) of a lognormal fragility from stripe counts.

    im: the intensity level x_j of each stripe (> 0); n: simulations per stripe; exceed: the
    number of them exceeding the limit state, z_j, possibly fractional (0 <= z_j <= n_j).
    Stripes with n_j = 0 are ignored.

    A finite MLE with beta > 0 exists only if some stripe with an exceedance lies at a lower
    intensity than some stripe with a non-exceedance, and the exceedances grow with intensity
    on average. Otherwise the data do not determine the curve and (nan, nan) is returned:
    with no simulation at all (every n_j = 0) or fewer than two levels; no exceedance
    anywhere (theta -> inf); every simulation exceeded (theta -> 0); no overlap (all stripes
    below some level none exceeded, all above it every one: beta -> 0, theta anywhere in
    between); exceedances flat or falling with intensity (beta -> inf).
    (nan, nan) also when the optimiser fails. fit_table gives the reason.
    """
    theta, beta, _ = _fit(*_stripes(im, n, exceed))
    return theta, beta


def _stripes(im, n, exceed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ln x_j, n_j, z_j) as float arrays."""
    x, n, z = (np.asarray(a, dtype=float) for a in (im, n, exceed))
    if not x.shape == n.shape == z.shape or x.ndim != 1:
        raise ValueError(f"im, n and exceed must be 1-D of one length, not {x.shape}, {n.shape}, {z.shape}")
    if np.any(x <= 0) or np.any(z < 0) or np.any(z > n):
        raise ValueError("stripes need im > 0 and 0 <= exceed <= n")
    return np.log(x), n, z


def _no_mle(ln_x, n, z) -> str:
    """Why the likelihood has no finite maximum, or '' when it has one."""
    exceeded, survived = ln_x[z > 0], ln_x[z < n]
    if ln_x.size == 0:
        return "no simulation has a value (the demand is NaN throughout)"
    if np.unique(ln_x).size < 2:
        return "fewer than two intensity levels"
    if exceeded.size == 0:
        return "no exceedance at any level"
    if survived.size == 0:
        return "every simulation exceeded"
    if exceeded.min() >= survived.max():
        return (f"no overlap: none exceeded up to IM {math.exp(survived.max()):.4g}, "
                f"all from IM {math.exp(exceeded.min()):.4g} (beta -> 0)")
    # ln L is concave in (-ln theta / beta, 1 / beta) (a probit regression), so its maximum lies
    # at 1 / beta > 0 exactly when ln L rises with 1 / beta at the best flat curve (1 / beta = 0,
    # every p_j = sum z / sum n): when ln x_j and the exceedances covary positively.
    if (z - n * z.sum() / n.sum()) @ ln_x <= 0:
        return "exceedances do not grow with intensity (beta -> inf)"
    return ""


EXTRAPOLATION = math.log(10.0)  # largest ln(theta / highest level) reported as a fit


def _fit(ln_x, n, z, start=None) -> tuple[float, float, str]:
    """(theta, beta, '') at the maximum likelihood, or (nan, nan, reason). Empty stripes
    (n_j = 0: a level that a resample of the records happens to miss) carry no information."""
    kept = n > 0
    ln_x, n, z = ln_x[kept], n[kept], z[kept]
    reason = _no_mle(ln_x, n, z)
    if reason:
        return math.nan, math.nan, reason
    result = optimize.minimize(_negative_log_likelihood, _start(ln_x, n, z) if start is None else start,
                               args=(ln_x, n, z), jac=True, method="BFGS")
    if not result.success:
        return math.nan, math.nan, f"optimiser: {result.message}"
    ln_theta, ln_beta = result.x
    if ln_theta > ln_x.max() + EXTRAPOLATION:  # a few exceedances at the top of a flat curve
        return math.nan, math.nan, (f"median beyond {math.exp(EXTRAPOLATION):g}x the highest "
                                    "level: too few exceedances to fit")
    return math.exp(ln_theta), math.exp(ln_beta), ""


def _start(ln_x, n, z) -> np.ndarray:
    """A starting (ln theta, ln beta): the probit line Phi^-1(z_j / n_j) = (ln x_j - ln theta) / beta
    fitted to the stripe fractions by weighted least squares."""
    fraction = np.clip(z / n, 0.5 / n, 1 - 0.5 / n)  # half a count keeps Phi^-1 finite at 0 and 1
    slope, intercept = np.polyfit(ln_x, special.ndtri(fraction), 1, w=np.sqrt(n))
    if slope <= 0:  # rare once the counts grow on average (_no_mle), but Phi^-1 can tilt the line
        return np.array([np.average(ln_x, weights=n), math.log(0.5)])
    return np.array([-intercept / slope, -math.log(slope)])


def _negative_log_likelihood(params, ln_x, n, z) -> tuple[float, np.ndarray]:
    """-ln L per simulation (so that the optimiser's tolerance does not depend on the count)
    and its gradient in (ln theta, ln beta)."""
    ln_theta, ln_beta = params
    beta = math.exp(ln_beta)
    s = (ln_x - ln_theta) / beta
    ln_p, ln_q = special.log_ndtr(s), special.log_ndtr(-s)  # ln p_j, ln(1 - p_j), exact in the tails
    ln_phi = -0.5 * s * s - _LN_SQRT_2PI
    dlnL_ds = z * np.exp(ln_phi - ln_p) - (n - z) * np.exp(ln_phi - ln_q)
    total = n.sum()
    # ds/d(ln theta) = -1/beta, ds/d(ln beta) = -s.
    gradient = np.array([dlnL_ds.sum() / beta, dlnL_ds @ s]) / total
    return -(z @ ln_p + (n - z) @ ln_q) / total, gradient


def _wilson(z, n, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """The Wilson score interval of a binomial proportion z / n (it stays inside [0, 1] and
    does not collapse at z = 0 or z = n, unlike the normal approximation)."""
    k = special.ndtri(0.5 + confidence / 2)
    p = z / n
    centre = (p + k * k / (2 * n)) / (1 + k * k / n)
    half = k / (1 + k * k / n) * np.sqrt(p * (1 - p) / n + k * k / (4 * n * n))
    return centre - half, centre + half


def cell_counts(table: pd.DataFrame, im: str, exceed: str, group: list[str],
                record: str = "record") -> pd.DataFrame:
    """Per group, record and intensity level of a per-simulation table (table[exceed]: each
    simulation's probability of exceeding the limit state, exceedance()): n, the simulations
    with a known exceedance, and z, their sum. All that a fit and its bootstrap over records
    need (fit_replicates). A group at a time: pandas' groupby over every key at
    once sums a few cells differently in the last bit (measured on the demo), and the fits
    were made from these sums."""
    return pd.concat([sims.groupby([record, im], observed=True, sort=True)[exceed]
                      .agg(n="count", z="sum").reset_index()
                      .assign(**dict(zip(group, key)))[[*group, record, im, "n", "z"]]
                      for key, sims in table.groupby(group, observed=True, sort=True)],
                     ignore_index=True)


def stripe_counts(table: pd.DataFrame, im: str, exceed: str, group: list[str],
                  confidence: float = 0.90) -> pd.DataFrame:
    """Per group and intensity level: the stripe counts and empirical exceedance fractions.

    table has one row per simulation; table[exceed] is its probability of exceeding the limit
    state (exceedance()). Returns the columns *group, im, then n (simulations with a known
    exceedance), exceedances (their sum, z_j), fraction (z_j / n_j) and fraction_lo,
    fraction_hi: the Wilson interval at `confidence` (with fractional z_j, from an uncertain
    capacity, an approximate band: the simulations are then not Bernoulli trials).
    """
    stripes = (table.groupby([*group, im], observed=True, sort=True)[exceed]
               .agg(n="count", exceedances="sum").reset_index())
    stripes["fraction"] = stripes["exceedances"] / stripes["n"]
    stripes["fraction_lo"], stripes["fraction_hi"] = _wilson(stripes["exceedances"], stripes["n"], confidence)
    return stripes


def fit_table(table: pd.DataFrame, im: str, exceed: str, group: list[str], record: str = "record",
              n_boot: int = 200, seed: int = 0) -> pd.DataFrame:
    """One fitted fragility per group (e.g. model and limit state) of a per-simulation table.

    table[im] is the intensity level, table[exceed] the probability of exceedance, table[record]
    the ground-motion record. Returns one row per group: *group, theta, beta (the MLE, nan where
    it does not exist: see fit_lognormal), theta_p05, theta_p95, beta_p05, beta_p95 (the 90 % BCa
    bootstrap interval over n_boot resamples of the records, from the resamples that could be fitted),
    boot_fits (how many could), n (simulations behind the curve), records, levels, note (why
    there is no fit, '' when there is).

    Every group is refitted on the same resampled record sets (one seeded generator, drawn
    once over all records), so the curves of different models are compared record for record.
    """
    return fits_table(fit_replicates(cell_counts(table, im, exceed, group, record), im, group,
                                     record, n_boot, seed))


def fits_table(fits: list[dict]) -> pd.DataFrame:
    """fit_replicates' rows as fit_table's: the key's columns, then the fit's, no replicates."""
    return pd.DataFrame([{**f["key"], **{k: v for k, v in f.items()
                                         if k not in ("key", "boot", "jackknife")}}
                         for f in fits])


def fit_replicates(cells: pd.DataFrame, im: str, group: list[str], record: str = "record",
                   n_boot: int = 200, seed: int = 0) -> list[dict]:
    """fit_table's rows from the counts per group, record and level (cell_counts), as dicts,
    key (the group's values) apart, with the replicates behind the intervals: boot (n_boot x 2:
    theta, beta of each resample, nan where it has no fit) and jackknife (one row per group of
    records left out), each row of every group on the same records, so that a statistic of two
    groups (a ratio) can be paired row by row."""
    records = np.sort(cells[record].unique())
    levels = np.sort(cells[im].unique())
    # How many times each record appears in each resample (rows: resamples).
    times_drawn = np.random.default_rng(seed).multinomial(
        len(records), np.full(len(records), 1 / len(records)), size=n_boot)
    every_cell = pd.MultiIndex.from_product([records, levels], names=[record, im])
    fits = []
    for key, counts in cells.groupby(group, observed=True, sort=True):
        counts = counts.set_index([record, im])[["n", "z"]].reindex(every_cell, fill_value=0)
        n_rj = counts["n"].to_numpy(float).reshape(len(records), len(levels))
        z_rj = counts["z"].to_numpy(float).reshape(len(records), len(levels))
        fits.append({"key": dict(zip(group, key)),
                     **_fit_with_bootstrap(levels, n_rj, z_rj, times_drawn)})
    return fits


def _fit_with_bootstrap(levels, n_rj, z_rj, times_drawn) -> dict:
    """The fit to the per-record, per-level counts n_rj and z_rj, its BCa intervals and the
    replicates behind them."""
    ln_x = np.log(levels.astype(float))
    n_j, z_j = n_rj.sum(axis=0), z_rj.sum(axis=0)
    theta, beta, note = _fit(ln_x, n_j, z_j)
    start = None if note else np.array([math.log(theta), math.log(beta)])  # refits start nearby
    replicates = _fits(ln_x, times_drawn @ n_rj, times_drawn @ z_rj, start)
    boot = replicates[~np.isnan(replicates[:, 0])]
    jackknife = np.full((0, 2), math.nan)
    if note or not len(boot):
        intervals = np.full((2, 2), math.nan)
    else:
        groups = _jackknife_groups(np.flatnonzero(n_rj.any(axis=1)))
        jackknife = _fits(ln_x, [n_j - n_rj[g].sum(axis=0) for g in groups],
                          [z_j - z_rj[g].sum(axis=0) for g in groups], start)
        fitted = jackknife[~np.isnan(jackknife[:, 0])]
        intervals = [bca_interval(boot[:, k], (theta, beta)[k], fitted[:, k]) for k in range(2)]
    (theta_p05, theta_p95), (beta_p05, beta_p95) = intervals
    return {"theta": theta, "beta": beta, "theta_p05": theta_p05, "theta_p95": theta_p95,
            "beta_p05": beta_p05, "beta_p95": beta_p95, "boot_fits": len(boot),
            "n": int(n_j.sum()), "records": int(np.count_nonzero(n_rj.sum(axis=1))),
            "levels": int(np.count_nonzero(n_j)), "note": note, "boot": replicates,
            "jackknife": jackknife}


JACKKNIFE_GROUPS = 50  # more records are left out in this many groups (the fits cost time)


def _jackknife_groups(records: np.ndarray) -> list[np.ndarray]:
    """The records each jackknife refit leaves out: one at a time, or, with more than
    JACKKNIFE_GROUPS of them, as many groups of neighbours (a delete-d jackknife)."""
    return np.array_split(records, min(len(records), JACKKNIFE_GROUPS))


def _fits(ln_x, n_sets, z_sets, start) -> np.ndarray:
    """(theta, beta) fitted to each row of stripe counts, nan where a row has no fit."""
    return np.array([_fit(ln_x, n, z, start)[:2] for n, z in zip(n_sets, z_sets)]).reshape(-1, 2)


def bca_interval(boot, estimate: float, jackknife, confidence: float = CONFIDENCE) -> np.ndarray:
    """The BCa interval (lower, upper) of a statistic from its bootstrap replicates `boot`,
    its estimate on the data, and its jackknife (leave-one-unit-out) values.

    The percentile interval taken at the levels Phi(z0 + (z0 + z_alpha) / (1 - a (z0 + z_alpha)))
    instead of alpha: z0 = Phi^-1(share of replicates below the estimate) corrects the median
    bias, a = sum d^3 / (6 (sum d^2)^1.5), d = mean(jackknife) - jackknife, the skewness.
    With z0 = a = 0 it is the percentile interval; a = 0 too where no jackknife value
    could be fitted (a few records, each needed for the fit).
    """
    boot = np.asarray(boot, dtype=float)
    below = (np.count_nonzero(boot < estimate) + 0.5 * np.count_nonzero(boot == estimate)) / len(boot)
    z0 = special.ndtri(np.clip(below, 0.5 / len(boot), 1 - 0.5 / len(boot)))  # finite if all on one side
    jackknife = np.asarray(jackknife, dtype=float)
    d = jackknife.mean() - jackknife if len(jackknife) else jackknife
    spread = np.sum(d * d)
    a = np.sum(d ** 3) / (6 * spread ** 1.5) if spread > 0 else 0.0  # no skewness seen: none
    z_alpha = special.ndtri(np.array([1 - confidence, 1 + confidence]) / 2)
    levels = special.ndtr(z0 + (z0 + z_alpha) / (1 - a * (z0 + z_alpha)))
    return np.percentile(boot, 100 * levels)
