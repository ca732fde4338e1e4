"""Risk: the mean annual frequency (MAF) of exceeding a limit state, from its fragility and
the site's hazard curve.

The hazard curve H(x) is the mean annual rate of ground motions whose intensity measure
exceeds x, given at points and interpolated linearly in log(x)-log(H) (a power law between
neighbours). Beyond its last point the last segment goes on (the rate keeps falling as a
power law); below its first point the rate stays at the first point's: motions weaker than
the curve's lowest intensity are not counted (extended there, a power law would make the rate
of ever weaker motions grow without bound, and a fragility whose lower tail reaches them a
risk above any rate the curve states). A fragility F(x) = P(exceed | IM = x) gives

    MAF = int_0^inf F(x) |dH(x)| = int_0^inf H(x) dF(x) = E[ H(theta e^(beta Z)) ]

by parts (F H vanishes at both ends) for the lognormal fragility, Z standard normal: a
quadrature over z. On a power law H = k0 x^-k it is k0 exp(k^2 beta^2 / 2) theta^-k
(Cornell et al. 2002), which the tests check. The stripes' empirical fractions p_j give the
same without the fitted curve (a check): MAF = sum_j p_j [H(e_j-) - H(e_j+)], each stripe
standing for the intensities between the geometric midpoints to its neighbours, the highest
one for every intensity above. P in t years = 1 - exp(-MAF t) (Poisson arrivals).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import integrate, special

from ..errors import InputError
from .fragility import bca_interval

YEARS = 50
# Quadrature nodes over z = ln(x / theta) / beta: accurate while k beta, the hazard's log
# slope times the dispersion, stays below about 8 (the integrand peaks at z = -k beta).
_Z = np.linspace(-12.0, 12.0, 4801)
_W = np.exp(-0.5 * _Z * _Z) / math.sqrt(2 * math.pi) * (_Z[1] - _Z[0])
_W[[0, -1]] *= 0.5  # the trapezoid rule
EXTRAPOLATED = 0.10  # a MAF with more than this share from outside the stripes is flagged


@dataclass(frozen=True)
class Hazard:
    im: tuple[float, ...]     # intensity measure, in the study's IM units, increasing
    rate: tuple[float, ...]   # mean annual rate of exceeding it (1/yr), decreasing
    source: str = "points"    # or the file it was read from

    def __post_init__(self):
        if len(self.im) != len(self.rate):
            raise InputError(f"im has {len(self.im)} values but rate has {len(self.rate)}")
        if len(self.im) < 2:
            raise InputError(f"im = {list(self.im)!r}: a hazard curve needs two points at least")
        for name, values in (("im", self.im), ("rate", self.rate)):
            for i, v in enumerate(values):
                if not (math.isfinite(v) and v > 0):
                    raise InputError(f"{name}[{i}] = {v!r} must be a positive number")
        for i in range(1, len(self.im)):
            if not self.im[i] > self.im[i - 1]:
                raise InputError(f"im[{i}] = {self.im[i]!r} must be above im[{i - 1}] = "
                                 f"{self.im[i - 1]!r} (increasing)")
            if not self.rate[i] < self.rate[i - 1]:
                raise InputError(f"rate[{i}] = {self.rate[i]!r} must be below rate[{i - 1}] = "
                                 f"{self.rate[i - 1]!r}: a rate of exceedance falls as the "
                                 "intensity grows")

    def __call__(self, x) -> np.ndarray:
        """H(x), log-log interpolated, the last segment extended, the first rate held below
        the first point."""
        ln_im, ln_h = np.log(self.im), np.log(self.rate)
        with np.errstate(divide="ignore"):
            ln_x = np.log(np.asarray(x, dtype=float))
        segment = np.clip(np.searchsorted(ln_im, ln_x) - 1, 0, len(ln_im) - 2)
        slope = np.diff(ln_h)[segment] / np.diff(ln_im)[segment]
        with np.errstate(over="ignore", invalid="ignore"):
            h = np.exp(ln_h[segment] + slope * (ln_x - ln_im[segment]))
        return np.where(np.isposinf(ln_x), 0.0, np.where(ln_x < ln_im[0], self.rate[0], h))


def maf(hazard: Hazard, theta, beta) -> np.ndarray:
    """The MAF of a lognormal fragility (median theta, dispersion beta; arrays broadcast)."""
    theta, beta = np.broadcast_arrays(np.asarray(theta, float), np.asarray(beta, float))
    x = theta[..., None] * np.exp(beta[..., None] * _Z)
    return hazard(x) @ _W


def share_above(hazard: Hazard, theta: float, beta: float, x_top: float) -> float:
    """The share of the MAF from intensities above x_top (the highest stripe), where the
    fitted curve rests on no stripe: int_{x_top}^inf F |dH| = F(x_top) H(x_top) +
    int_{z_top}^inf H dF, over the MAF."""
    z_top = math.log(x_top / theta) / beta
    z = np.linspace(min(z_top, _Z[-1]), _Z[-1], 2401)  # nodes from z_top on
    integrand = hazard(theta * np.exp(beta * z)) * np.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)
    above = float(special.ndtr(z_top) * hazard(x_top) + integrate.trapezoid(integrand, z))
    return above / float(maf(hazard, theta, beta))


def maf_from_stripes(hazard: Hazard, levels, fractions) -> float:
    """sum_j p_j [H(e_j-) - H(e_j+)], the edges at the geometric midpoints between stripes,
    the lowest one as far below the first stripe, the highest at infinity."""
    x = np.asarray(levels, dtype=float)
    mid = np.sqrt(x[1:] * x[:-1])
    low = x[0] * math.sqrt(x[0] / x[1]) if len(x) > 1 else x[0]
    edges = np.concatenate([[low], mid, [np.inf]])
    return float(np.asarray(fractions, dtype=float) @ -np.diff(hazard(edges)))


def in_years(rate, years: float = YEARS) -> np.ndarray:
    """The probability of at least one exceedance in `years`: 1 - exp(-rate years)."""
    return -np.expm1(-np.asarray(rate, dtype=float) * years)


def table(hazard: Hazard, fits: list[dict], stripes: pd.DataFrame, keys: list[str],
          baseline: str) -> pd.DataFrame:
    """risk.csv: per limit state, model and sweep point (keys: the swept parameters), the
    MAF from the fitted fragility with its 90 % BCa interval over the fragility's record
    resamples, P in 50 years, the MAF from the stripes, the ratio to the baseline model's
    MAF (the same resamples: paired replicate by replicate), and the shares of the MAF from
    above the highest stripe and from below the lowest, where the fitted curve rests on no
    stripe (flagged 'extrapolated' past EXTRAPOLATED together). fits:
    fragility.fit_replicates rows."""
    rows = []
    for fit in fits:
        rows.append({**fit["key"], **_risk(hazard, fit, stripes)})
    frame = pd.DataFrame(rows)
    by = ["limit_state", *keys]
    base = {tuple(f["key"][k] for k in by): f for f in fits if f["key"]["model"] == baseline}
    ratios = [_ratio(hazard, fit, base[tuple(fit["key"][k] for k in by)]) for fit in fits]
    frame["maf_ratio"], frame["maf_ratio_p05"], frame["maf_ratio_p95"] = np.array(ratios).T
    front = ["limit_state", "model", *keys, "maf", "p50"]
    rest = ["maf_p05", "maf_p95", "maf_stripes", "maf_ratio", "maf_ratio_p05",
            "maf_ratio_p95", "share_above_stripes", "share_below_stripes", "extrapolated",
            "theta", "beta", "note"]
    return frame[front + rest]


def _risk(hazard: Hazard, fit: dict, stripes: pd.DataFrame) -> dict:
    theta, beta = fit["theta"], fit["beta"]
    mine = stripes
    for k, v in fit["key"].items():
        mine = mine[mine[k] == v]
    mine = mine.sort_values("level")
    row = {"maf_stripes": maf_from_stripes(hazard, mine["level"], mine["fraction"]),
           "theta": theta, "beta": beta}
    if not np.isfinite(theta):
        return {**row, "maf": np.nan, "p50": np.nan, "maf_p05": np.nan, "maf_p95": np.nan,
                "share_above_stripes": np.nan, "share_below_stripes": np.nan,
                "extrapolated": False, "note": f"no fragility fit ({fit['note']})"}
    estimate = float(maf(hazard, theta, beta))
    low, high = _interval(maf(hazard, *fit["boot"].T), estimate, maf(hazard, *fit["jackknife"].T))
    top, bottom = float(mine["level"].max()), float(mine["level"].min())
    above = share_above(hazard, theta, beta, top)
    below = max(0.0, 1.0 - share_above(hazard, theta, beta, bottom))  # no round-off below 0
    outside = [f"{share:.0%} of the MAF from {where} stripe ({x:g})" for share, where, x in
               ((above, "above the highest", top), (below, "below the lowest", bottom))
               if share > EXTRAPOLATED / 2]
    extrapolated = above + below > EXTRAPOLATED
    return {**row, "maf": estimate, "p50": float(in_years(estimate)), "maf_p05": low,
            "maf_p95": high, "share_above_stripes": above, "share_below_stripes": below,
            "extrapolated": extrapolated,
            "note": "extrapolated: " + ", ".join(outside) if extrapolated else ""}


def _ratio(hazard: Hazard, fit: dict, base: dict) -> tuple[float, float, float]:
    """MAF / the baseline's MAF, and its BCa interval from the paired replicates."""
    if not (np.isfinite(fit["theta"]) and np.isfinite(base["theta"])):
        return np.nan, np.nan, np.nan
    estimate = float(maf(hazard, fit["theta"], fit["beta"])
                     / maf(hazard, base["theta"], base["beta"]))
    boot = maf(hazard, *fit["boot"].T) / maf(hazard, *base["boot"].T)
    jack = maf(hazard, *fit["jackknife"].T) / maf(hazard, *base["jackknife"].T)
    return (estimate, *_interval(boot, estimate, jack))


def _interval(boot, estimate: float, jackknife) -> tuple[float, float]:
    boot, jackknife = np.asarray(boot), np.asarray(jackknife)
    boot, jackknife = boot[np.isfinite(boot)], jackknife[np.isfinite(jackknife)]
    if not len(boot):
        return np.nan, np.nan
    low, high = bca_interval(boot, estimate, jackknife)
    return float(low), float(high)
