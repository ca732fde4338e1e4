"""Intensity measures of a ground-motion record, and the factor that scales a record to a level.

Functions take a Record (accelerations in m/s^2) and return SI values: pga m/s^2, pgv m/s,
sa m/s^2, arias m/s. `measure` and `scale_factor` speak in the units a study states its
levels in (MEASURE_UNITS): pga and sa in g, pgv in m/s, and 'scale' where the level is the
factor itself. Every measure here is proportional to the record's amplitude, so the factor
that brings a record to a level is level / measure.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import integrate, signal

from ..errors import InputError
from .records import G_STANDARD, Record, _require_positive

MEASURE_UNITS = {"scale": "factor", "pga": "g", "pgv": "m/s", "sa": "g"}
SA_DAMPING = 0.05  # the 5 %-damped spectrum of design codes and ground-motion models

_SOURCE = "intensity"


def pga(record: Record) -> float:
    """Peak ground acceleration max|a|, m/s^2."""
    return record.pga


def pgv(record: Record) -> float:
    """Peak ground velocity max|v|, m/s; v integrated from rest by the trapezoid rule.

    No baseline correction is applied: records from processed databases (PEER, FEMA P695)
    are already corrected, and the stochastic records are high-pass filtered.
    """
    return float(np.max(np.abs(_velocity(record))))


def sa(record: Record, period: float, damping: float = SA_DAMPING) -> float:
    """Pseudo-spectral acceleration w^2 max|u|, m/s^2, of a linear oscillator of this period.

    The oscillator u'' + 2 zeta w u' + w^2 u = -a(t) starts from rest; the maximum is over
    the record's samples, during the record (no free vibration after it).
    """
    omega = 2.0 * math.pi / _require_positive("period", period, _SOURCE)
    if not (isinstance(damping, (int, float)) and 0.0 <= damping < 1.0):
        raise InputError(f"damping = {damping!r} must be a number in [0, 1)", source=_SOURCE)
    u = _oscillator_displacement(-record.acc, omega, damping, record.dt)
    return omega**2 * float(np.max(np.abs(u)))


def arias(record: Record) -> float:
    """Arias intensity Ia = pi / (2 g) integral a^2 dt, m/s (trapezoid rule)."""
    return float(_cumulative_arias(record)[-1])


def arias_time(record: Record, fraction: float) -> float:
    """The time (s) at which the cumulative Arias intensity reaches `fraction` of its total.

    t(0.45) is the t_mid and t(0.95) - t(0.05) the significant duration D5-95 of
    Rezaeian & Der Kiureghian; linear between samples.
    """
    if not (isinstance(fraction, (int, float)) and 0.0 < fraction < 1.0):
        raise InputError(f"fraction = {fraction!r} must be a number in (0, 1)", source=_SOURCE)
    husid = _cumulative_arias(record)  # nondecreasing, so np.interp can invert it
    return float(np.interp(fraction * husid[-1], husid, record.time))


def measure(name: str, record: Record, period: float | None = None) -> float:
    """The record's intensity in a study's units (MEASURE_UNITS); 'scale' is 1 for any record."""
    name = _measure_name(name, period)
    if name == "scale":
        return 1.0
    if name == "pga":
        return pga(record) / G_STANDARD
    if name == "pgv":
        return pgv(record)
    return sa(record, period) / G_STANDARD


def scale_factor(name: str, record: Record, level: float, period: float | None = None) -> float:
    """The factor on the record's accelerations that brings its measure `name` to `level`."""
    level = _require_positive(f"{name} level", level, _SOURCE)
    value = measure(name, record, period)
    if value == 0.0:
        raise InputError(f"record {record.name!r} has {name} = 0: no factor scales it to "
                         f"{level!r} {MEASURE_UNITS[name]}", source=record.source)
    return level / value


def _measure_name(name: str, period: float | None) -> str:
    if name not in MEASURE_UNITS:
        raise InputError(f"measure = {name!r} is not known; use one of "
                         f"{', '.join(MEASURE_UNITS)}", source=_SOURCE)
    if name == "sa" and period is None:
        raise InputError("measure = 'sa' needs a period (s)", source=_SOURCE)
    if name != "sa" and period is not None:
        raise InputError(f"period = {period!r} applies only to measure 'sa', not {name!r}",
                         source=_SOURCE)
    return name


def _velocity(record: Record) -> np.ndarray:
    return integrate.cumulative_trapezoid(record.acc, dx=record.dt, initial=0.0)


def _cumulative_arias(record: Record) -> np.ndarray:
    return math.pi / (2.0 * G_STANDARD) * integrate.cumulative_trapezoid(
        record.acc**2, dx=record.dt, initial=0.0)


def _oscillator_displacement(p: np.ndarray, omega: float, zeta: float, dt: float) -> np.ndarray:
    """u of u'' + 2 zeta w u' + w^2 u = p from rest, p linear between samples.

    Nigam & Jennings (1969): the exact response, x_{i+1} = A x_i + B0 p_i + B1 p_{i+1} with
    x = (u, u') per unit mass; coefficients as in Chopra, Dynamics of Structures, Table
    5.2.1. The two input terms are run as two strictly causal filters in C (lfilter), each
    from rest: folding B1 into a feedthrough would start the state at B1 p_0 instead of 0.
    """
    root = math.sqrt(1.0 - zeta**2)
    omega_d = omega * root
    e, sin, cos = math.exp(-zeta * omega * dt), math.sin(omega_d * dt), math.cos(omega_d * dt)
    r = zeta / root
    s = 2.0 * zeta / (omega * dt)
    k = omega**2  # stiffness per unit mass
    A = np.array([[e * (r * sin + cos), e * sin / omega_d],
                  [-e * omega / root * sin, e * (cos - r * sin)]])
    B0 = [(s + e * (((1.0 - 2.0 * zeta**2) / (omega_d * dt) - r) * sin - (1.0 + s) * cos)) / k,
          (-1.0 / dt + e * ((omega / root + r / dt) * sin + cos / dt)) / k]
    B1 = [(1.0 - s + e * ((2.0 * zeta**2 - 1.0) / (omega_d * dt) * sin + s * cos)) / k,
          (1.0 - e * (r * sin + cos)) / (k * dt)]
    p_next = np.append(p[1:], 0.0)  # p_{i+1}; the last one would only move u past the end
    return sum(_filtered(A, B, q) for B, q in ((B0, p), (B1, p_next)))


def _filtered(A: np.ndarray, B, q: np.ndarray) -> np.ndarray:
    """u_i of x_{i+1} = A x_i + B q_i, x_0 = 0, as a digital filter."""
    b, a = signal.ss2tf(A, np.array(B)[:, None], np.array([[1.0, 0.0]]), np.array([[0.0]]))
    return signal.lfilter(b.ravel(), a, q)
