"""Closed-form propagation of a phase in complex modal coordinates (see kernels/modal.py).

Modal state y is an (n, 2) matrix of (re, im). Over a step of length tau with input
u(t) = u0 + s1 t + s2 t^2:   y(tau) = e^{lam tau} y0 + beta (u0 E1 + s1 E2 + 2 s2 E3),
E1 = (e^{lam tau} - 1) / lam,  E2 = (E1 - tau) / lam,  E3 = (E2 - tau^2 / 2) / lam
(the integrals of e^{lam (tau - t)} times 1, t and t^2 / 2 over the step).

The hot loop works on a local copy of the current phase's constants (`load_phase`), taken
again at each phase change: local values need no reloads from memory the kernel also writes.
"""
import taichi as ti


@ti.func
def cmul(ar, ai, br, bi):
    return ti.Vector([ar * br - ai * bi, ar * bi + ai * br])


@ti.func
def cdiv(ar, ai, br, bi):
    den = br * br + bi * bi
    return ti.Vector([(ar * br + ai * bi) / den, (ai * br - ar * bi) / den])


@ti.func
def load_phase(n: ti.template(), lam: ti.template(), V: ti.template(), beta: ti.template(),
               cv: ti.template(), A: ti.template(), b: ti.template(), p: ti.i32):
    """Phase p's eigenvalues and their inverses (n, 4), V as (2n, 2n) with (re, im) in
    columns 2k, 2k+1, beta and cv (n, 2), and the floor-acceleration rows [A_(n+i, :) | b_(n+i)]
    as (n, 2n + 1)."""
    lam_c = ti.Matrix.zero(ti.f64, n, 4)  # lam and 1 / lam (re, im)
    V_c = ti.Matrix.zero(ti.f64, 2 * n, 2 * n)
    beta_c = ti.Matrix.zero(ti.f64, n, 2)
    cv_c = ti.Matrix.zero(ti.f64, n, 2)
    acc_c = ti.Matrix.zero(ti.f64, n, 2 * n + 1)
    for k in range(n):
        for c in range(2):
            lam_c[k, c] = lam[p, k, c]
            beta_c[k, c] = beta[p, k, c]
            cv_c[k, c] = cv[p, k, c]
            for j in range(2 * n):
                V_c[j, 2 * k + c] = V[p, j, k, c]
        inv = cdiv(1.0, 0.0, lam[p, k, 0], lam[p, k, 1])
        lam_c[k, 2], lam_c[k, 3] = inv[0], inv[1]
        for j in range(2 * n):
            acc_c[k, j] = A[p, n + k, j]
        acc_c[k, 2 * n] = b[p, n + k]
    return lam_c, V_c, beta_c, cv_c, acc_c


@ti.func
def modal_factors(n: ti.template(), lam_c, tau: ti.f64):
    """Per mode: e^{lam tau}, E1, E2, E3 as columns (re, im) 0-1, 2-3, 4-5, 6-7."""
    fac = ti.Matrix.zero(ti.f64, n, 8)
    for k in ti.static(range(n)):
        lr, li, ir, ii = lam_c[k, 0], lam_c[k, 1], lam_c[k, 2], lam_c[k, 3]
        mag = ti.exp(lr * tau)
        er, ei = mag * ti.cos(li * tau), mag * ti.sin(li * tau)
        e1 = cmul(er - 1.0, ei, ir, ii)
        e2 = cmul(e1[0] - tau, e1[1], ir, ii)
        e3 = cmul(e2[0] - 0.5 * tau * tau, e2[1], ir, ii)
        fac[k, 0], fac[k, 1] = er, ei
        fac[k, 2], fac[k, 3] = e1[0], e1[1]
        fac[k, 4], fac[k, 5] = e2[0], e2[1]
        fac[k, 6], fac[k, 7] = e3[0], e3[1]
    return fac


@ti.func
def modal_advance(n: ti.template(), fac, beta_c, y, u0: ti.f64, s1: ti.f64, s2: ti.f64):
    y1 = ti.Matrix.zero(ti.f64, n, 2)
    for k in ti.static(range(n)):
        free = cmul(fac[k, 0], fac[k, 1], y[k, 0], y[k, 1])
        forced = cmul(beta_c[k, 0], beta_c[k, 1],
                      u0 * fac[k, 2] + s1 * fac[k, 4] + 2.0 * s2 * fac[k, 6],
                      u0 * fac[k, 3] + s1 * fac[k, 5] + 2.0 * s2 * fac[k, 7])
        y1[k, 0] = free[0] + forced[0]
        y1[k, 1] = free[1] + forced[1]
    return y1


@ti.func
def real_dot(n: ti.template(), c, y) -> ti.f64:
    """2 Re(c . y): a physical functional of the modal state."""
    s = 0.0
    for k in ti.static(range(n)):
        s += 2.0 * (c[k, 0] * y[k, 0] - c[k, 1] * y[k, 1])
    return s


@ti.func
def physical(n: ti.template(), V_c, y):
    """x = 2 Re(V y)."""
    x = ti.Vector.zero(ti.f64, 2 * n)
    for j in ti.static(range(2 * n)):
        for k in ti.static(range(n)):
            x[j] += 2.0 * (V_c[j, 2 * k] * y[k, 0] - V_c[j, 2 * k + 1] * y[k, 1])
    return x


@ti.func
def modal(n: ti.template(), W: ti.template(), p: ti.i32, x):
    """y = W x (at a phase change)."""
    y = ti.Matrix.zero(ti.f64, n, 2)
    for k in range(n):
        for j in range(2 * n):
            y[k, 0] += W[p, k, j, 0] * x[j]
            y[k, 1] += W[p, k, j, 1] * x[j]
    return y


@ti.func
def hermite_extremum(q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """(theta, value) of the interior extremum of the cubic Hermite interpolant of q over a
    segment of length tau (values and rates at its ends), where the rate changes sign;
    theta = -1 where it does not."""
    c1 = tau * dq0
    c2 = 3.0 * (q1 - q0) - tau * (2.0 * dq0 + dq1)
    c3 = 2.0 * (q0 - q1) + tau * (dq0 + dq1)
    theta, value = -1.0, q0
    if dq0 * dq1 < 0.0:
        qa, qb = 3.0 * c3, 2.0 * c2  # p'(theta) = qa theta^2 + qb theta + c1: one root in (0, 1)
        theta = -c1 / qb
        disc = qb * qb - 4.0 * qa * c1
        if ti.abs(qa) > 1e-12 * ti.abs(qb) and disc >= 0.0:
            root = -0.5 * (qb + ti.math.sign(qb) * ti.sqrt(disc))
            theta = root / qa
            if not (theta > 0.0 and theta < 1.0):
                theta = c1 / root
        if theta > 0.0 and theta < 1.0:
            value = q0 + theta * (c1 + theta * (c2 + theta * c3))
        else:
            theta = -1.0
    return theta, value
