"""The Rezaeian & Der Kiureghian model: targets met in the mean, seeding, high-pass filter."""
import math
import re

import numpy as np
import pytest
from scipy import integrate

from analysis.motions import intensity
from analysis.errors import InputError
from analysis.motions.records import G_STANDARD, Record
from analysis.motions.stochastic import RezaeianDK, generate

COUNT = 200  # records per sample: standard errors of the means about 0.5 %


@pytest.fixture(scope="module")
def filtered():
    return generate(RezaeianDK(), COUNT, seed=11)


@pytest.fixture(scope="module")
def unfiltered():
    """The same pulses without the high-pass filter (f_c = 0)."""
    return generate(RezaeianDK(f_c=0.0), COUNT, seed=11)


def within(values, target, bias):
    """|mean - target| < 4 standard errors of the mean + a known bias (fraction of target)."""
    standard_error = np.std(values, ddof=1) / math.sqrt(len(values))
    return abs(np.mean(values) - target) < 4 * standard_error + bias * target


def test_envelope_carries_the_targets_exactly():
    # The expected Arias intensity is pi / (2 g) integral q^2 dt by construction; the
    # envelope's own 5/45/95 % times are the gamma quantiles, off only by the 0.1 % of Ia
    # left past the window's end (measured 0.002 s on D5-95).
    model = RezaeianDK()
    q = Record("envelope", model.dt, model.envelope(), "m/s^2", "test")
    assert intensity.arias(q) == pytest.approx(model.arias, rel=1e-12)
    assert intensity.arias_time(q, 0.45) == pytest.approx(model.t_mid, abs=0.01)
    d5_95 = intensity.arias_time(q, 0.95) - intensity.arias_time(q, 0.05)
    assert d5_95 == pytest.approx(model.d5_95, abs=0.01)


def test_mean_arias_intensity_is_the_target(unfiltered, filtered):
    # Unfiltered, the model's process has unit variance at every sample, so E[Ia] = Ia
    # exactly and only sampling error is allowed. The high-pass filter takes the long-period
    # part out (4.2 % of Ia at the defaults, measured over 2000 records), never adds to it.
    target = RezaeianDK().arias
    raw = np.array([intensity.arias(r) for r in unfiltered])
    assert within(raw, target, bias=0.0)
    high_passed = np.array([intensity.arias(r) for r in filtered])
    assert 0.9 * raw.mean() < high_passed.mean() < raw.mean()


def test_mean_duration_and_t_mid_are_the_targets(filtered):
    # D5-95 and t_mid of a realisation are nonlinear in it, so their means differ slightly
    # from the envelope's: -0.4 % and +0.2 % over 2000 records; 1 % is allowed for that.
    model = RezaeianDK()
    t5, t45, t95 = (np.array([intensity.arias_time(r, f) for r in filtered])
                    for f in (0.05, 0.45, 0.95))
    assert within(t95 - t5, model.d5_95, bias=0.01)
    assert within(t45, model.t_mid, bias=0.01)
    # the targets move the motions: a later t_mid arrives later
    later = generate(RezaeianDK(t_mid=12.0, duration=45.0), 50, seed=11)
    assert np.mean([intensity.arias_time(r, 0.45) for r in later]) > model.t_mid + 1.5


def test_velocity_and_displacement_return_to_zero_after_the_high_pass(filtered, unfiltered):
    # Median over the records of |final value| / peak value: measured 0.55 % (velocity)
    # and 1 % (displacement) filtered; unfiltered the velocity keeps 64 % of its peak.
    def final_over_peak(records, integrations):
        ratios = []
        for record in records:
            history = record.acc
            for _ in range(integrations):
                history = integrate.cumulative_trapezoid(history, dx=record.dt, initial=0.0)
            ratios.append(abs(history[-1]) / np.max(np.abs(history)))
        return np.median(ratios)
    assert final_over_peak(filtered, 1) < 0.02
    assert final_over_peak(filtered, 2) < 0.05
    assert final_over_peak(unfiltered, 1) > 0.3


def test_records_are_seeded_per_index():
    model = RezaeianDK(duration=35.0, dt=0.02)
    few, many = generate(model, 3, seed=5), generate(model, 8, seed=5)
    for a, b in zip(few, many):
        assert a.name == b.name and np.array_equal(a.acc, b.acc)
    assert [r.name for r in few] == ["rdk-5-0", "rdk-5-1", "rdk-5-2"]
    assert not np.allclose(few[0].acc, few[1].acc)
    assert not np.allclose(few[0].acc, generate(model, 1, seed=6)[0].acc)
    assert few[0].units == "m/s^2" and few[0].dt == 0.02 and few[0].duration == 35.0
    assert generate(model, 1, seed=5, prefix="site-b")[0].name == "site-b-5-0"


@pytest.mark.parametrize("change, message", [
    (dict(arias=-0.1), "arias = -0.1 must be a finite number > 0"),
    (dict(d5_95=float("nan")), "d5_95 = nan must be a finite number"),
    (dict(f_slope="fast"), "f_slope = 'fast' must be a finite number"),
    (dict(zeta_f=1.0), "zeta_f = 1.0 must be in (0, 1)"),
    (dict(f_c=-0.2), "f_c = -0.2 must be >= 0"),
    (dict(dt=50.0), "dt = 50.0 must be less than duration = 40.0"),
    (dict(f_slope=-0.2), "f_slope = -0.2 Hz/s drives the filter frequency"),
    (dict(f_mid=30.0, f_slope=0.0, dt=0.02), "dt = 0.02 s cannot carry the filter frequency"),
    (dict(d5_95=60.0), "d5_95 = 60.0 s with t_mid = 10.0 s (ratio 6): the gamma envelope "
                       "needs"),
    (dict(duration=25.0), "duration = 25.0 s ends before the envelope has delivered 99.9% "
                          "of its Arias intensity; use duration >= 32 s"),
])
def test_bad_parameters_name_the_field_and_value(change, message):
    with pytest.raises(InputError, match=re.escape(message)):
        RezaeianDK(**change)


@pytest.mark.parametrize("n, seed, message", [(-1, 0, "n = -1 must be a whole number >= 0"),
                                              (2, 1.5, "seed = 1.5 must be"),
                                              (2, True, "seed = True must be")])
def test_bad_counts_and_seeds_are_refused(n, seed, message):
    with pytest.raises(InputError, match=re.escape(message)):
        generate(RezaeianDK(), n, seed)
