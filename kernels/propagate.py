"""Closed-form propagation of a phase in complex modal coordinates (see kernels/modal.py).

Modal state y is an (n, 2) matrix of (re, im). Over a step of length tau with input
u(t) = u0 + s1 t + s2 t^2:   y(tau) = e^{lam tau} y0 + beta (u0 E1 + s1 E2 + 2 s2 E3),
E1 = (e^{lam tau} - 1) / lam,  E2 = (E1 - tau) / lam,  E3 = (E2 - tau^2 / 2) / lam
(the integrals of e^{lam (tau - t)} times 1, t and t^2 / 2 over the step).

A pendulum's slip adds the ground's ramp a0 + sa t through beta_g (`ground_forcing`).
Buildings have a leading axis in every array (bi); the modal arrays have nm slots.

The hot loop works on a local copy of the current phase's constants (`load_phase`: both
phases' are read once per simulation, and a phase change copies its own, FM1 +2.6 % against
reading them again, the twelve-storey kernels compiling in 16.7 s instead of 14.4 s): local
values need no reloads from memory the kernel also writes.
The functions take them by reference (ti.template()): passed by value, every inlined call
copied them, and a twelve-storey kernel compiled for five minutes. The loops over modes and
floors run at run time; the short inner loops of a product are unrolled up to eight storeys
(`unrolled`, kernels/frontend.py: beyond, unrolled, they cost most of the compile). Every
loop unrolled, LLVM's time grew faster than the kernel (eight storeys took 75 s, twelve 314
s); with the local matrices whole (engine.ensure_taichi) the paper's four-storey kernel runs
as fast with run-time outer loops as unrolled (README, Engine).
"""
import math

import taichi as ti

from .frontend import unrolled
from .elementary import cos_sin


@ti.func
def cmul(ar, ai, br, bi):
    return ti.Vector([ar * br - ai * bi, ar * bi + ai * br])


@ti.func
def load_phase(n: ti.template(), nm: ti.template(), pend: ti.template(), lam: ti.template(),
               V: ti.template(), beta: ti.template(), beta_g: ti.template(), cv: ti.template(),
               A: ti.template(), b: ti.template(), bi: ti.i32, p: ti.i32):
    """Building bi's phase p: the nm modes' eigenvalues, their inverses and moduli (nm, 5:
    kernels/batch.py, rate_table), V as
    (2nm, 2nm) with (re, im) in columns 2k, 2k+1, beta, beta_g (a pendulum's slip: per unit
    ug'') and cv (nm, 2), and the floor-acceleration rows [A_(n+i, :) | b_(n+i)] as (n, 2n + 1)."""
    lam_c = ti.Matrix.zero(ti.f64, nm, 5)  # lam and 1 / lam (re, im), |lam|
    V_c = ti.Matrix.zero(ti.f64, 2 * nm, 2 * nm)
    beta_c = ti.Matrix.zero(ti.f64, nm, 2)
    betag_c = ti.Matrix.zero(ti.f64, nm, 2)
    cv_c = ti.Matrix.zero(ti.f64, nm, 2)
    acc_c = ti.Matrix.zero(ti.f64, n, 2 * n + 1)
    for k in range(nm):
        for c in range(5):
            lam_c[k, c] = lam[bi, p, k, c]
        for c in range(2):
            beta_c[k, c] = beta[bi, p, k, c]
            if ti.static(pend):
                betag_c[k, c] = beta_g[bi, p, k, c]
            cv_c[k, c] = cv[bi, p, k, c]
            for j in range(2 * nm):
                V_c[j, 2 * k + c] = V[bi, p, j, k, c]
    for k in range(n):
        for j in range(2 * n):
            acc_c[k, j] = A[bi, p, n + k, j]
        acc_c[k, 2 * n] = b[bi, p, n + k]
    return lam_c, V_c, beta_c, betag_c, cv_c, acc_c


@ti.func
def modal_factors(n: ti.template(), lam_c: ti.template(), tau: ti.f64):
    """Per mode: e^{lam tau}, E1, E2, E3 as columns (re, im) 0-1, 2-3, 4-5, 6-7."""
    fac = ti.Matrix.zero(ti.f64, n, 8)
    for k in range(n):
        e = exponential(lam_c, k, tau)
        fac[k, 0], fac[k, 1] = e[0], e[1]
    return integral_factors(n, lam_c, fac, tau)


@ti.func
def exponential(lam_c: ti.template(), k: ti.i32, tau: ti.f64):
    """e^{lam tau} of mode k, (re, im)."""
    mag = ti.exp(lam_c[k, 0] * tau)
    c, s = cos_sin(lam_c[k, 1] * tau)
    return ti.Vector([mag * c, mag * s])


SERIES_MAX = 0.1  # |lam tau| below which accurate_factors sums E3's series
SERIES_TERMS = 10  # its first term left out is below 1e-19 of E3
INVERSE_FACTORIALS = tuple(1.0 / math.factorial(m + 3) for m in range(SERIES_TERMS))  # 1 / (m + 3)!


@ti.func
def accurate_factors(n: ti.template(), lam_c: ti.template(), tau: ti.f64):
    """modal_factors, but to full precision however short the step: E2 and E3 come from
    differences that cancel as |lam tau| -> 0 (E3 keeps only eps / |lam tau|^3 of its
    digits), which FM3's steep ramps over tiny steps (a slip that halts at once under a
    rising law) turn into wrong states. Where |lam tau| < SERIES_MAX:
    E3 = tau^3 sum_m (lam tau)^m / (m + 3)!, then E2 = tau^2 / 2 + lam E3,
    E1 = tau + lam E2, e^{lam tau} = 1 + lam E1 (each a small correction, no cancellation),
    and no exp, cos and sin are taken for that mode (on FM3's halved slip segments, most)."""
    fac = ti.Matrix.zero(ti.f64, n, 8)
    for k in range(n):
        lr, li = lam_c[k, 0], lam_c[k, 1]
        row = ti.Vector.zero(ti.f64, 8)
        if lam_c[k, 4] * tau < SERIES_MAX:
            zr, zi = lr * tau, li * tau
            sr, si = INVERSE_FACTORIALS[SERIES_TERMS - 1], 0.0  # Horner, last term first
            for m in ti.static(range(SERIES_TERMS - 2, -1, -1)):
                p = cmul(sr, si, zr, zi)
                sr, si = INVERSE_FACTORIALS[m] + p[0], p[1]
            e3 = ti.Vector([sr * tau ** 3, si * tau ** 3])
            e2 = cmul(lr, li, e3[0], e3[1]) + ti.Vector([0.5 * tau * tau, 0.0])
            e1 = cmul(lr, li, e2[0], e2[1]) + ti.Vector([tau, 0.0])
            e0 = cmul(lr, li, e1[0], e1[1]) + ti.Vector([1.0, 0.0])
            row = ti.Vector([e0[0], e0[1], e1[0], e1[1], e2[0], e2[1], e3[0], e3[1]])
        else:
            e = exponential(lam_c, k, tau)
            row = mode_integrals(lam_c, k, e[0], e[1], tau)
        for c in unrolled(n, 8):
            fac[k, c] = row[c]
    return fac


@ti.func
def doubled_factors(n: ti.template(), half, h: ti.f64):
    """The factors over 2 h from those over h (each integral over the first half, carried
    over the second by e^{lam h}, plus the second half's with t = h + r):
    e^{2 lam h} = e_h^2, E1 = (e_h + 1) E1_h, E2 = (e_h + 1) E2_h + h E1_h,
    E3 = (e_h + 1) E3_h + h E2_h + (h^2 / 2) E1_h. Sums of like terms: as accurate as the
    half's (accurate_factors), without another exp, cos and sin per mode."""
    fac = ti.Matrix.zero(ti.f64, n, 8)
    for k in range(n):
        er, ei = half[k, 0], half[k, 1]
        e2 = cmul(er, ei, er, ei)
        e1 = cmul(er + 1.0, ei, half[k, 2], half[k, 3])
        i2 = cmul(er + 1.0, ei, half[k, 4], half[k, 5])
        i3 = cmul(er + 1.0, ei, half[k, 6], half[k, 7])
        row = ti.Vector([e2[0], e2[1], e1[0], e1[1],
                         i2[0] + h * half[k, 2], i2[1] + h * half[k, 3],
                         i3[0] + h * half[k, 4] + 0.5 * h * h * half[k, 2],
                         i3[1] + h * half[k, 5] + 0.5 * h * h * half[k, 3]])
        for c in unrolled(n, 8):
            fac[k, c] = row[c]
    return fac


@ti.func
def mode_integrals(lam_c: ti.template(), k: ti.i32, er: ti.f64, ei: ti.f64, tau: ti.f64):
    """Mode k's row of the factors (e^{lam tau}, E1, E2, E3) from its e^{lam tau} = er + i ei."""
    ir, ii = lam_c[k, 2], lam_c[k, 3]
    e1 = cmul(er - 1.0, ei, ir, ii)
    e2 = cmul(e1[0] - tau, e1[1], ir, ii)
    e3 = cmul(e2[0] - 0.5 * tau * tau, e2[1], ir, ii)
    return ti.Vector([er, ei, e1[0], e1[1], e2[0], e2[1], e3[0], e3[1]])


@ti.func
def integral_factors(n: ti.template(), lam_c: ti.template(), fac, tau: ti.f64):
    """E1, E2, E3 into fac from its e^{lam tau} (columns 0-1)."""
    for k in range(n):
        row = mode_integrals(lam_c, k, fac[k, 0], fac[k, 1], tau)
        for c in unrolled(n, 2, 8):
            fac[k, c] = row[c]
    return fac


SHIFT_MAX = 1e-3  # largest |lam (t - t0)| of factors_near: its series' error is below 1e-17


@ti.func
def factors_near(n: ti.template(), lam_c: ti.template(), fac0, t0: ti.f64, t: ti.f64):
    """modal_factors at t from those at a nearby t0 without exp, cos and sin (an event's
    Newton steps): e^{lam t} = e^{lam t0} e^{lam (t - t0)}, the last by 5 terms of its series,
    for |lam (t - t0)| < SHIFT_MAX in every mode."""
    fac = ti.Matrix.zero(ti.f64, n, 8)
    for k in range(n):
        zr, zi = lam_c[k, 0] * (t - t0), lam_c[k, 1] * (t - t0)
        sr, si = 1.0, 0.0  # Horner: 1 + z (1 + z/2 (1 + z/3 (1 + z/4)))
        for m in ti.static(range(4, 0, -1)):
            p = cmul(sr, si, zr / m, zi / m)
            sr, si = 1.0 + p[0], p[1]
        e = cmul(fac0[k, 0], fac0[k, 1], sr, si)
        fac[k, 0], fac[k, 1] = e[0], e[1]
    return integral_factors(n, lam_c, fac, t)


@ti.func
def modal_advance(n: ti.template(), fac, beta_c: ti.template(), y, u0: ti.f64, s1: ti.f64, s2: ti.f64):
    y1 = ti.Matrix.zero(ti.f64, n, 2)
    for k in range(n):
        free = cmul(fac[k, 0], fac[k, 1], y[k, 0], y[k, 1])
        forced = cmul(beta_c[k, 0], beta_c[k, 1],
                      u0 * fac[k, 2] + s1 * fac[k, 4] + 2.0 * s2 * fac[k, 6],
                      u0 * fac[k, 3] + s1 * fac[k, 5] + 2.0 * s2 * fac[k, 7])
        y1[k, 0] = free[0] + forced[0]
        y1[k, 1] = free[1] + forced[1]
    return y1


@ti.func
def ground_forcing(nm: ti.template(), fac, betag_c: ti.template(), a0: ti.f64, sa: ti.f64):
    """A pendulum's slip: what the ground acceleration a0 + sa t adds to y over the step."""
    y = ti.Matrix.zero(ti.f64, nm, 2)
    for k in range(nm):
        forced = cmul(betag_c[k, 0], betag_c[k, 1], a0 * fac[k, 2] + sa * fac[k, 4],
                      a0 * fac[k, 3] + sa * fac[k, 5])
        y[k, 0], y[k, 1] = forced[0], forced[1]
    return y


@ti.func
def physical(n: ti.template(), V_c: ti.template(), y):
    """x = 2 Re(V y)."""
    x = ti.Vector.zero(ti.f64, 2 * n)
    for j in range(2 * n):
        for k in unrolled(n, n):
            x[j] += 2.0 * (V_c[j, 2 * k] * y[k, 0] - V_c[j, 2 * k + 1] * y[k, 1])
    return x


@ti.func
def modal(n: ti.template(), nm: ti.template(), pend: ti.template(), W: ti.template(), bi: ti.i32,
          p: ti.i32, x, ub: ti.f64, vb: ti.f64):
    """y = W x (at a phase change); on a pendulum y = W z, z = [u_f, ub, u_f', vb]."""
    y = ti.Matrix.zero(ti.f64, nm, 2)
    if ti.static(pend):
        z = ti.Vector.zero(ti.f64, 2 * nm)
        for i in unrolled(n, n):
            z[i], z[nm + i] = x[i], x[n + i]
        z[n], z[2 * nm - 1] = ub, vb
        for k in range(nm):
            for j in range(2 * nm):
                y[k, 0] += W[bi, p, k, j, 0] * z[j]
                y[k, 1] += W[bi, p, k, j, 1] * z[j]
    else:
        for k in range(n):
            for j in range(2 * n):
                y[k, 0] += W[bi, p, k, j, 0] * x[j]
                y[k, 1] += W[bi, p, k, j, 1] * x[j]
    return y


@ti.func
def hermite_coefficients(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """(c1, c2, c3): the cubic Hermite interpolant of q over a segment of length tau (values
    and rates at its ends) is q0 + theta (c1 + theta (c2 + theta c3)), theta in [0, 1]."""
    c1 = tau * dq0
    c2 = 3.0 * (q1 - q0) - tau * (2.0 * dq0 + dq1)
    c3 = 2.0 * (q0 - q1) + tau * (dq0 + dq1)
    return c1, c2, c3


@ti.func
def hermite_reach(dq0: ti.f64, dq1: ti.f64, tau: ti.f64) -> ti.f64:
    """The cheap bound on how far the cubic Hermite interpolant of q over a segment of length
    tau rises above its larger end value: between ends of opposite rates an extremum inside
    stays within (4/27) tau (|dq0| + |dq1|) of it (0.15 rounds 4/27 up)."""
    return 0.15 * tau * (ti.abs(dq0) + ti.abs(dq1))


@ti.func
def hermite_curvature(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64,
                      theta: ti.f64) -> ti.f64:
    """q'' at theta of the cubic Hermite interpolant of q over a segment of length tau."""
    _, c2, c3 = hermite_coefficients(q0, dq0, q1, dq1, tau)
    return (2.0 * c2 + 6.0 * c3 * theta) / (tau * tau)


@ti.func
def hermite_critical_points(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """(theta_a, theta_b): the roots in (0, 1) of the rate of the cubic Hermite interpolant of
    q over a segment of length tau, -1 for each that is not there: one where the rates at the
    ends differ in sign, none or two where they do not (a dip and a rise inside)."""
    c1, c2, c3 = hermite_coefficients(q0, dq0, q1, dq1, tau)
    qa, qb = 3.0 * c3, 2.0 * c2  # p'(theta) = qa theta^2 + qb theta + c1
    ta, tb = -1.0, -1.0
    disc = qb * qb - 4.0 * qa * c1
    if ti.abs(qa) <= 1e-12 * ti.abs(qb):
        ta = -c1 / qb
    elif disc >= 0.0:
        root = -0.5 * (qb + ti.math.sign(qb) * ti.sqrt(disc))
        if root != 0.0:
            ta, tb = root / qa, c1 / root
    if not (ta > 0.0 and ta < 1.0):
        ta = -1.0
    if not (tb > 0.0 and tb < 1.0):
        tb = -1.0
    return ta, tb


@ti.func
def hermite_value(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64,
                  theta: ti.f64) -> ti.f64:
    """The cubic Hermite interpolant of q over a segment of length tau, at theta."""
    c1, c2, c3 = hermite_coefficients(q0, dq0, q1, dq1, tau)
    return q0 + theta * (c1 + theta * (c2 + theta * c3))


@ti.func
def hermite_extremum(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """(theta, value) of the interior extremum of the cubic Hermite interpolant of q over a
    segment of length tau (values and rates at its ends), where the rate changes sign;
    theta = -1 where it does not."""
    theta, value = -1.0, q0
    if dq0 * dq1 < 0.0:
        ta, tb = hermite_critical_points(q0, dq0, q1, dq1, tau)
        theta = ti.max(ta, tb)  # the one in (0, 1)
        if theta > 0.0:
            value = hermite_value(q0, dq0, q1, dq1, tau, theta)
    return theta, value
