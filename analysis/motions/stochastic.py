"""Seeded stochastic ground motions: the site-based model of Rezaeian & Der Kiureghian.

Rezaeian S, Der Kiureghian A (2008). A stochastic ground motion model with separable
temporal and spectral nonstationarities. Earthquake Engng Struct Dyn 37:1565-1584.
Rezaeian S, Der Kiureghian A (2010). Simulation of synthetic ground motions for specified
earthquake and site characteristics. Earthquake Engng Struct Dyn 39:1155-1180.

The acceleration is a modulated, filtered white noise,

    x(t) = q(t) * sum_i h(t - t_i; w_f(t_i)) w_i / sqrt(sum_i h(t - t_i; w_f(t_i))^2),

with w_i independent standard normal pulses at the samples t_i <= t, the impulse response
of a damped oscillator

    h(s; w_f) = w_f / sqrt(1 - zeta_f^2) exp(-zeta_f w_f s) sin(w_f sqrt(1 - zeta_f^2) s),

whose frequency varies linearly in time, w_f(t) = w_mid + w' (t - t_mid), and the gamma
envelope q(t) = alpha_1 t^(alpha_2 - 1) exp(-alpha_3 t). The normalised sum has unit variance
at every t, so the expected Arias intensity is pi / (2 g) integral q^2 dt, and the envelope's
alphas follow from the physical parameters Ia, D5-95 and t_mid. Last, the critically damped
high-pass filter u'' + 2 w_c u' + w_c^2 u = x gives the motion u'', whose velocity and
displacement return to zero once x has died out.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import optimize, signal, special

from ..errors import InputError
from .records import G_STANDARD, Record, _require_positive

_SOURCE = "stochastic model (Rezaeian & Der Kiureghian)"
# The window must hold the envelope's motion: by its end, 99.9 % of the Arias intensity.
_DELIVERED = 0.999
# The filter's impulse response is cut where the energy left in it is below this fraction
# of its total: far below the rounding of sums of this length.
_MEMORY_TAIL = 1e-12
# The envelope's shape k = 2 alpha_2 - 1 is sought in this range; k >= 1 keeps q(0) finite.
_SHAPE_RANGE = (1.0, 1e4)


@dataclass(frozen=True)
class RezaeianDK:
    """The model's parameters. Defaults: far-field motion on firm ground.

    Rezaeian & Der Kiureghian (2010) fitted the model to 103 NGA far-field records on firm
    soil (Vs30 > 360 m/s, distance > 10 km); these defaults are typical values of that
    fitted sample (its D5-95 mostly 5-45 s, t_mid of the same order, w_mid/2pi a few Hz,
    w'/2pi slightly negative, zeta_f 0.1-0.5), and f_c is the corner of their high-pass
    filter. Ia is a moderate motion; a study scales the records to its levels anyway.
    """
    arias: float = 0.1      # Ia, m/s: expected Arias intensity pi / (2 g) integral a^2 dt
    d5_95: float = 15.0     # s: significant duration, from 5 % to 95 % of Ia
    t_mid: float = 10.0     # s: time at which 45 % of Ia has arrived
    f_mid: float = 5.0      # Hz: filter frequency w_mid / 2pi at t_mid
    f_slope: float = -0.1   # Hz/s: rate of change w' / 2pi of the filter frequency
    zeta_f: float = 0.3     # filter damping ratio
    f_c: float = 0.2        # Hz: corner w_c / 2pi of the high-pass filter; 0: none
    duration: float = 40.0  # s
    dt: float = 0.01        # s

    def __post_init__(self):
        for field in ("arias", "d5_95", "t_mid", "f_mid", "duration", "dt"):
            _require_positive(field, _real(self, field), _SOURCE)
        _real(self, "f_slope")
        if _real(self, "f_c") < 0.0:
            raise InputError(f"f_c = {self.f_c!r} must be >= 0 (0: no high-pass filter)",
                             source=_SOURCE)
        if not 0.0 < _real(self, "zeta_f") < 1.0:
            raise InputError(f"zeta_f = {self.zeta_f!r} must be in (0, 1)", source=_SOURCE)
        if self.dt >= self.duration:
            raise InputError(f"dt = {self.dt!r} must be less than duration = "
                             f"{self.duration!r}", source=_SOURCE)
        self._check_filter_frequency()
        self._check_window()

    @property
    def time(self) -> np.ndarray:
        """The sample times t_i = i dt, s, from 0 to duration."""
        return np.arange(math.floor(self.duration / self.dt + 1e-9) + 1) * self.dt

    @cached_property
    def alpha(self) -> tuple[float, float, float]:
        """(alpha_1, alpha_2, alpha_3) of the envelope q(t) = alpha_1 t^(alpha_2-1) e^(-alpha_3 t).

        q^2 is proportional to a gamma density of shape k = 2 alpha_2 - 1 and rate
        b = 2 alpha_3, so the arrived fraction of Arias intensity is the regularised
        incomplete gamma function P(k, b t): D5-95 / t_mid fixes k, t_mid then fixes b, and
        alpha_1 makes the expected Arias intensity over the window (trapezoid rule, as
        intensity.arias) equal to Ia.
        """
        k = optimize.brentq(lambda k: _spread(k) - self.d5_95 / self.t_mid, *_SHAPE_RANGE,
                            rtol=1e-12)
        alpha_2, alpha_3 = (k + 1.0) / 2.0, special.gammaincinv(k, 0.45) / self.t_mid / 2.0
        t = self.time
        shape_arias = math.pi / (2.0 * G_STANDARD) * np.trapezoid(
            (t ** (alpha_2 - 1.0) * np.exp(-alpha_3 * t)) ** 2, dx=self.dt)
        return math.sqrt(self.arias / shape_arias), alpha_2, alpha_3

    def envelope(self) -> np.ndarray:
        """q(t) at the sample times: the standard deviation of the acceleration, m/s^2."""
        alpha_1, alpha_2, alpha_3 = self.alpha
        t = self.time
        return alpha_1 * t ** (alpha_2 - 1.0) * np.exp(-alpha_3 * t)

    def filter_frequency(self) -> np.ndarray:
        """w_f(t) = w_mid + w' (t - t_mid) at the sample times, rad/s."""
        return 2.0 * math.pi * (self.f_mid + self.f_slope * (self.time - self.t_mid))

    def _check_filter_frequency(self) -> None:
        f = self.filter_frequency() / (2.0 * math.pi)
        if f.min() <= 0.0:
            raise InputError(f"f_slope = {self.f_slope!r} Hz/s drives the filter frequency "
                             f"f_mid + f_slope (t - t_mid) to {f.min():.4g} Hz within the "
                             f"{self.duration!r} s window; it must stay > 0", source=_SOURCE)
        if f.max() >= 0.5 / self.dt:
            raise InputError(f"dt = {self.dt!r} s cannot carry the filter frequency "
                             f"{f.max():.4g} Hz (above its Nyquist frequency "
                             f"{0.5 / self.dt:.4g} Hz); use a smaller dt", source=_SOURCE)

    def _check_window(self) -> None:
        ratio = self.d5_95 / self.t_mid
        lowest, highest = (_spread(k) * self.t_mid for k in reversed(_SHAPE_RANGE))
        if not lowest < self.d5_95 < highest:
            raise InputError(f"d5_95 = {self.d5_95!r} s with t_mid = {self.t_mid!r} s "
                             f"(ratio {ratio:.4g}): the gamma envelope needs {lowest:.4g} s < "
                             f"d5_95 < {highest:.4g} s", source=_SOURCE)
        _, alpha_2, alpha_3 = self.alpha
        needed = special.gammaincinv(2.0 * alpha_2 - 1.0, _DELIVERED) / (2.0 * alpha_3)
        if self.duration < needed:
            raise InputError(f"duration = {self.duration!r} s ends before the envelope has "
                             f"delivered {_DELIVERED:.1%} of its Arias intensity; use "
                             f"duration >= {math.ceil(needed)} s", source=_SOURCE)

    @cached_property
    def _memory(self) -> int:
        """Samples of the filter's impulse response kept: its energy decays as
        exp(-2 zeta_f w_f s), slowest at the lowest filter frequency."""
        slowest = 2.0 * self.zeta_f * self.filter_frequency().min()
        return min(math.ceil(-math.log(_MEMORY_TAIL) / slowest / self.dt), self.time.size - 1)


def generate(model: RezaeianDK, n: int, seed: int, *, prefix: str = "rdk") -> list[Record]:
    """n ground motions of the model, named '<prefix>-<seed>-<i>', accelerations in m/s^2.

    Record i draws its pulses from SeedSequence(seed, spawn_key=(i,)): it is the same
    whatever n, and independent of the others.
    """
    for field, value in (("n", n), ("seed", seed)):
        if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < 0:
            raise InputError(f"{field} = {value!r} must be a whole number >= 0", source=_SOURCE)
    steps = model.time.size
    pulses = np.array([np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
                       .standard_normal(steps) for i in range(n)]).reshape(n, steps)
    acc = _high_pass(model.envelope() * _unit_variance_noise(model, pulses), model)
    source = f"{_SOURCE}, seed {seed}"
    return [Record(name=f"{prefix}-{seed}-{i}", dt=model.dt, acc=a, units="m/s^2", source=source)
            for i, a in enumerate(acc)]


def _unit_variance_noise(model: RezaeianDK, pulses: np.ndarray) -> np.ndarray:
    """sum_i h(t - t_i; w_f(t_i)) w_i / sqrt(sum_i h^2) for each row of pulses.

    A discrete convolution, one lag at a time over all records and times at once; each
    pulse rings at the filter frequency of its own time t_i. h(0) = 0, so the pulse at t
    acts from the next sample on, and at t = 0 nothing has arrived yet (x = 0).
    """
    omega_f = model.filter_frequency()
    steps = omega_f.size
    x = np.zeros_like(pulses)
    variance = np.zeros(steps)
    for lag in range(1, model._memory + 1):
        h = _impulse_response(lag * model.dt, omega_f[:steps - lag], model.zeta_f)
        x[:, lag:] += h * pulses[:, :steps - lag]
        variance[lag:] += h * h
    return np.divide(x, np.sqrt(variance), out=np.zeros_like(x), where=variance > 0.0)


def _impulse_response(s: float, omega_f: np.ndarray, zeta_f: float) -> np.ndarray:
    """h(s; w_f): the oscillator's response a time s after a unit pulse (RDK 2008)."""
    root = math.sqrt(1.0 - zeta_f**2)
    return omega_f / root * np.exp(-zeta_f * omega_f * s) * np.sin(omega_f * root * s)


def _high_pass(x: np.ndarray, model: RezaeianDK) -> np.ndarray:
    """u'' of u'' + 2 w_c u' + w_c^2 u = x from rest, along the last axis.

    The transfer function s^2 / (s + w_c)^2, discretised by first-order hold: exact for x
    linear between samples. f_c = 0 leaves x as it is (the 2008 model without filter).
    """
    if model.f_c == 0.0:
        return x
    omega_c = 2.0 * math.pi * model.f_c
    num, den, _ = signal.cont2discrete(([1.0, 0.0, 0.0], [1.0, 2.0 * omega_c, omega_c**2]),
                                       model.dt, method="foh")
    return signal.lfilter(num.ravel(), den, x, axis=-1)


def _spread(k: float) -> float:
    """D5-95 / t_mid of a gamma envelope of shape k: (t95 - t5) / t45."""
    t5, t45, t95 = special.gammaincinv(k, [0.05, 0.45, 0.95])
    return (t95 - t5) / t45


def _real(model: RezaeianDK, field: str) -> float:
    value = getattr(model, field)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InputError(f"{field} = {value!r} must be a finite number", source=_SOURCE)
    return float(value)
