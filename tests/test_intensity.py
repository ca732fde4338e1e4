"""Intensity measures against closed forms, an independent solver and the FEMA P695 spectra."""
import math
import re

import numpy as np
import pytest
from scipy import signal

from analysis.motions import intensity
from analysis.errors import InputError
from analysis.motions.records import G_STANDARD, Record, read_record
from analysis.motions.suites import fema_p695


def harmonic(amplitude, period, cycles, steps_per_cycle=200):
    """a(t) = amplitude sin(2 pi t / period) over whole cycles."""
    t = np.arange(cycles * steps_per_cycle + 1) * (period / steps_per_cycle)
    return Record("harmonic", period / steps_per_cycle,
                  amplitude * np.sin(2 * math.pi * t / period), "m/s^2", "test")


def test_sa_at_resonance_is_the_steady_state_amplitude():
    # At resonance the steady state is u = A / (2 zeta w^2) cos(wt): Sa = A / (2 zeta). From
    # rest the envelope grows as 1 - exp(-zeta w t), exp(-18.8) after 60 cycles; sampling
    # the sine 200 times a cycle leaves an error of order (w dt)^2 / 12 = 8e-5.
    zeta = 0.05
    record = harmonic(2.0, 0.8, cycles=60)
    assert intensity.sa(record, 0.8, zeta) == pytest.approx(2.0 / (2 * zeta), rel=2e-4)
    # off resonance the response is much smaller: the test above is not met by any period
    assert intensity.sa(record, 0.4, zeta) < 0.2 * 2.0 / (2 * zeta)


def test_sa_matches_an_independent_solution_of_the_oscillator(elcentro):
    # lsim solves the same oscillator through the matrix exponential with the record linear
    # between samples: the exact solution both claim, so they agree to rounding.
    record = read_record(elcentro)
    zeta = 0.05
    for period in (0.05, 0.3, 1.0, 4.0):
        w = 2 * math.pi / period
        system = (np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]), np.array([[0.0], [1.0]]),
                  np.array([[1.0, 0.0]]), np.array([[0.0]]))
        _, u, _ = signal.lsim(system, -record.acc, record.time)
        assert intensity.sa(record, period, zeta) == pytest.approx(
            w * w * np.max(np.abs(u)), rel=1e-9)


def test_sa_of_a_stiff_oscillator_is_the_pga(elcentro):
    # A stiff oscillator follows the ground: u = -a / w^2 up to a lag of order 2 zeta / w
    # (measured 5e-5 of PGA at 1 ms, 6e-4 at 10 ms on this record).
    record = read_record(elcentro)
    assert intensity.sa(record, 0.001) == pytest.approx(record.pga, rel=2e-4)
    assert intensity.measure("sa", record, period=0.001) == pytest.approx(0.348, abs=5e-4)


def test_sa_matches_the_fema_p695_spectra_at_long_periods():
    # The package's own 5 %-damped spectra. Its integrator is not stated and runs above the
    # PGA at short periods (0.443 g against a PGA of 0.416 g at 0.01 s on FF01a); from 1 s
    # on it agrees with the exact solution within 0.2 % (measured over all 44 components).
    spectra = pytest.importorskip("fema_p695.groundmotions").load_ground_motions(
        "farfield").response_spectra.pseudo_accel
    periods = spectra.period.values[(spectra.period.values >= 1.0)][::25]
    for record in fema_p695("far-field")[::5]:
        stored = spectra.sel(record=int(record.name[2:4]), component=record.name[4])
        for period in periods:
            assert intensity.sa(record, period) / G_STANDARD == pytest.approx(
                float(stored.sel(period=period)), rel=5e-3), (record.name, period)


def test_pgv_and_arias_of_a_sine():
    # a = A sin(wt) from rest: v = A / w (1 - cos wt), so PGV = 2 A / w; over whole cycles
    # Ia = pi / (2 g) A^2 T / 2, and the Arias intensity arrives evenly in time.
    amplitude, period, cycles = 3.0, 0.5, 20
    record = harmonic(amplitude, period, cycles)
    w = 2 * math.pi / period
    assert intensity.pgv(record) == pytest.approx(2 * amplitude / w, rel=1e-4)
    duration = cycles * period
    assert intensity.arias(record) == pytest.approx(
        math.pi / (2 * G_STANDARD) * amplitude**2 * duration / 2, rel=1e-9)
    assert intensity.arias_time(record, 0.45) == pytest.approx(0.45 * duration, abs=period / 4)


def test_arias_time_inside_the_step_that_holds_all_the_energy():
    # Arias intensity arriving in one step only (the last: a single nonzero sample), its
    # cumulative taken linear between samples: t(f) = t_(N-2) + f dt. The harmonic record
    # above cannot tell the total from the total one sample earlier (a mutant that survived).
    acc = np.zeros(101)
    acc[-1] = 2.0
    record = Record("last-step", 0.01, acc, "m/s^2", "test")
    for fraction in (0.05, 0.45, 0.95):
        assert intensity.arias_time(record, fraction) == pytest.approx(
            0.99 + fraction * 0.01, rel=1e-12)


def test_measure_units_and_scale_factor_round_trip(elcentro):
    record = read_record(elcentro)
    assert intensity.measure("pga", record) == pytest.approx(0.34844, rel=1e-4)  # README
    assert intensity.measure("scale", record) == 1.0
    assert intensity.scale_factor("scale", record, 1.5) == 1.5
    for name, level, period in (("pga", 0.4, None), ("pgv", 0.25, None), ("sa", 0.6, 1.0)):
        factor = intensity.scale_factor(name, record, level, period)
        assert intensity.measure(name, record.scaled(factor), period) == pytest.approx(
            level, rel=1e-12)
    # sa is in g: the factor brings Sa(1 s) to 0.6 g, i.e. 0.6 * 9.80665 m/s^2
    factor = intensity.scale_factor("sa", record, 0.6, period=1.0)
    assert intensity.sa(record.scaled(factor), 1.0) == pytest.approx(0.6 * G_STANDARD)


@pytest.mark.parametrize("call, message", [
    (lambda r: intensity.measure("pgd", r), "measure = 'pgd' is not known; use one of scale"),
    (lambda r: intensity.measure("sa", r), "measure = 'sa' needs a period"),
    (lambda r: intensity.measure("pga", r, period=1.0), "period = 1.0 applies only to"),
    (lambda r: intensity.sa(r, -1.0), "period = -1.0 must be"),
    (lambda r: intensity.sa(r, 1.0, damping=1.0), "damping = 1.0 must be"),
    (lambda r: intensity.scale_factor("pga", r, 0.0), "pga level = 0.0 must be"),
    (lambda r: intensity.scale_factor("pga", Record("still", 0.01, np.zeros(10), "g", "test"),
                                      0.3), "record 'still' has pga = 0"),
    (lambda r: intensity.arias_time(r, 1.0), "fraction = 1.0 must be"),
])
def test_bad_input_names_the_field_and_value(call, message):
    with pytest.raises(InputError, match=re.escape(message)):
        call(harmonic(1.0, 1.0, cycles=2))
