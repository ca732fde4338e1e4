"""Distributions of the uncertain friction parameters, and the sampler that draws them.

A Distribution is one parameter's marginal: fixed, uniform, normal, or lognormal given by its
median and coefficient of variation, optionally truncated to [lower, upper]. Samples come by
inverse transform, x = F^-1(u), from uniforms u that one seeded generator draws up front, so a
study's samples depend on its seed alone (not on chunking, resuming or the order of runs).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..errors import InputError

# The parameters of each kind, in the order Distribution.params holds them.
PARAMETERS = {
    "fixed": ("value",),
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("median", "cov"),
}
METHODS = ("monte-carlo", "latin-hypercube")

# A truncation keeping less probability than this is surely a slip in the file, and there the
# inverse cdf F^-1(F(lower) + u (F(upper) - F(lower))) has lost most of its digits.
MIN_MASS = 1e-6


@dataclass(frozen=True)
class Distribution:
    kind: str                    # 'fixed', 'uniform', 'normal' or 'lognormal'
    params: tuple[float, ...]    # PARAMETERS[kind], in that order
    lower: float = -math.inf     # truncation
    upper: float = math.inf

    def __post_init__(self):
        if self.kind not in PARAMETERS:
            raise InputError(f"dist = {self.kind!r} is not one of {', '.join(PARAMETERS)}")
        names = PARAMETERS[self.kind]
        if len(self.params) != len(names):
            raise InputError(f"{self.kind} takes {', '.join(names)}, not {self.params!r}")
        for name, value in zip(names, self.params):
            if not math.isfinite(value):
                raise InputError(f"{name} = {value!r} is not a finite number")
        self._check_parameters()
        self._check_truncation()
        self._check_computable()

    def _check_computable(self) -> None:
        """Parameters at the edges of floating point (low = -1e308 and high = 1e308, a cov of
        1e200 or 1e-200) give nan in the cdf or its inverse: refused, not sampled as nan."""
        if self.kind != "fixed" and np.isnan([self._mass(), *self.ppf([0.0, 0.5, 1.0])]).any():
            raise InputError(f"{self.untruncated()} cannot be computed in floating point: "
                             "its parameters are too far apart in scale")

    def _check_parameters(self) -> None:
        p = dict(zip(PARAMETERS[self.kind], self.params))
        if self.kind == "uniform" and p["high"] <= p["low"]:
            raise InputError(f"high = {p['high']!r} must be greater than low = {p['low']!r}")
        for name in ("std", "median", "cov"):
            if name in p and p[name] <= 0:
                raise InputError(f"{name} = {p[name]!r} must be positive")

    def _check_truncation(self) -> None:
        if math.isnan(self.lower) or math.isnan(self.upper):
            raise InputError(f"lower = {self.lower!r}, upper = {self.upper!r}: a bound is not a number")
        if self.kind == "fixed":
            if math.isfinite(self.lower) or math.isfinite(self.upper):
                raise InputError(f"lower = {self.lower!r}, upper = {self.upper!r}: "
                                 "a fixed value takes no truncation")
            return
        if self.lower >= self.upper:
            raise InputError(f"lower = {self.lower!r} must be less than upper = {self.upper!r}")
        if self.kind == "lognormal" and -math.inf < self.lower < 0:
            raise InputError(f"lower = {self.lower!r} is below zero, where a lognormal has no "
                             "probability (its bounds are values, not logarithms)")
        mass = self._mass()
        if mass < MIN_MASS:
            raise InputError(f"lower = {self.lower!r}, upper = {self.upper!r} leave "
                             f"{'no' if mass <= 0 else f'only {mass:.2g} of the'} probability of "
                             f"{self.untruncated()} (at least {MIN_MASS:g} needed)")

    def _scipy(self):
        """The untruncated distribution, frozen in scipy.stats."""
        if self.kind == "uniform":
            low, high = self.params
            return stats.uniform(loc=low, scale=high - low)
        if self.kind == "normal":
            mean, std = self.params
            return stats.norm(loc=mean, scale=std)
        median, cov = self.params
        beta = math.sqrt(math.log1p(cov * cov))  # std of ln X for this coefficient of variation
        return stats.lognorm(s=beta, scale=median)

    @np.errstate(all="ignore")  # overflow to +-inf is right (cdf 0 or 1); nan is refused
    def _mass(self) -> float:
        F = self._scipy()
        return float(F.cdf(self.upper) - F.cdf(self.lower))

    @np.errstate(all="ignore")  # as in _mass
    def ppf(self, u) -> np.ndarray:
        """The inverse cdf of the truncated distribution at u in [0, 1]."""
        u = np.asarray(u, dtype=float)
        if self.kind == "fixed":
            return np.full(u.shape, self.params[0])
        F = self._scipy()
        F_lower, F_upper = F.cdf(self.lower), F.cdf(self.upper)
        # Round-off in F^-1(F(x)) must not put a sample outside the bounds.
        return np.clip(F.ppf(F_lower + u * (F_upper - F_lower)), self.lower, self.upper)

    def support(self) -> tuple[float, float]:
        """The smallest and largest value a sample can take (a study checks e.g. mu_d > 0)."""
        low, high = self.ppf([0.0, 1.0])
        return float(low), float(high)

    def median(self) -> float:
        return float(self.ppf(0.5))

    def untruncated(self) -> str:
        """'lognormal(median=0.05, cov=0.2)'."""
        args = ", ".join(f"{name}={value:g}" for name, value in zip(PARAMETERS[self.kind], self.params))
        return f"{self.kind}({args})"

    def __str__(self) -> str:
        """'lognormal(median=0.05, cov=0.2) truncated to [0.01, inf]', for reports."""
        if math.isinf(self.lower) and math.isinf(self.upper):
            return self.untruncated()
        return f"{self.untruncated()} truncated to [{self.lower:g}, {self.upper:g}]"

    @classmethod
    def from_table(cls, table, source: str) -> Distribution:
        """A Distribution from its TOML form: a bare number (fixed) or a table such as
        {dist = "lognormal", median = 0.05, cov = 0.2, lower = 0.01}. Every key is checked;
        any fault raises InputError naming the key and its value, with `source` in front."""
        try:
            if _is_number(table):
                return cls("fixed", (float(table),))
            if not isinstance(table, dict):
                raise InputError(f"{table!r} is neither a number nor a table such as "
                                 '{dist = "lognormal", median = 0.05, cov = 0.2}')
            return cls._from_dict(table)
        except InputError as exc:
            raise InputError(str(exc), source=source) from None

    @classmethod
    def _from_dict(cls, table: dict) -> Distribution:
        if "dist" not in table:
            raise InputError(f"missing key 'dist' (one of {', '.join(PARAMETERS)})")
        kind = table["dist"]
        if not isinstance(kind, str) or kind not in PARAMETERS:
            raise InputError(f"dist = {kind!r} is not one of {', '.join(PARAMETERS)}")
        names = PARAMETERS[kind]
        known = ("dist", *names) if kind == "fixed" else ("dist", *names, "lower", "upper")
        for key, value in table.items():
            if key not in known:
                raise InputError(f"unknown key {key!r} = {value!r} for dist = {kind!r} "
                                 f"(known: {', '.join(known)})")
            if key != "dist" and not _is_number(value):
                raise InputError(f"{key} = {value!r} is not a number")
        for name in names:
            if name not in table:
                raise InputError(f"missing key {name!r} for dist = {kind!r} "
                                 f"(it takes {', '.join(names)})")
        return cls(kind, tuple(float(table[name]) for name in names),
                   lower=float(table.get("lower", -math.inf)),
                   upper=float(table.get("upper", math.inf)))


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def sample(distributions: dict[str, Distribution], n: int, method: str, seed: int,
           then: dict[str, Distribution] | None = None) -> pd.DataFrame:
    """n samples of every parameter, one column each in the order given, as a DataFrame.

    The uniforms behind all columns are drawn at once from numpy.random.default_rng(seed), so
    the frame depends on (distributions, n, method, seed) only; a fixed parameter still takes
    its column of uniforms, so that fixing one parameter leaves the others' samples unchanged.
    'latin-hypercube' puts exactly one sample in each of the n equal-probability strata of
    every column, the strata of different columns paired by independent random permutations.
    `then`: more columns of the same design (a study's building distributions), drawn from the
    same generator after the first ones, so that adding them leaves those unchanged.
    """
    if method not in METHODS:
        raise InputError(f"method = {method!r} is not one of {', '.join(METHODS)}")
    if not isinstance(n, numbers.Integral) or isinstance(n, bool) or n < 1:
        raise InputError(f"n = {n!r} must be a positive whole number")
    rng = np.random.default_rng(seed)
    blocks = [_block(d, n, method, rng) for d in (distributions, then or {})]
    return pd.concat(blocks, axis=1)


def _block(distributions: dict[str, Distribution], n: int, method: str, rng) -> pd.DataFrame:
    u = rng.random((n, len(distributions)))
    if method == "latin-hypercube":
        strata = np.argsort(rng.random((n, len(distributions))), axis=0)  # a permutation per column
        u = (strata + u) / n
    return pd.DataFrame({name: dist.ppf(u[:, j]) for j, (name, dist) in enumerate(distributions.items())},
                        index=pd.RangeIndex(n), columns=list(distributions))
