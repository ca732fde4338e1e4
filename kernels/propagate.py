"""Closed-form propagation of a phase in complex modal coordinates (see kernels/modal.py).

Modal state y is an (n, 2) matrix of (re, im). Over a step of length tau with input
u(t) = u0 + s t:   y(tau) = e^{lam tau} y0 + beta (u0 E1 + s E2),
E1 = (e^{lam tau} - 1) / lam,  E2 = (e^{lam tau} - 1 - lam tau) / lam^2.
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
def modal_factors(n: ti.template(), lam: ti.template(), p: ti.i32, tau: ti.f64):
    """Per mode: e^{lam tau}, E1, E2 as columns (re, im) 0-1, 2-3, 4-5."""
    fac = ti.Matrix.zero(ti.f64, n, 6)
    for k in ti.static(range(n)):
        lr, li = lam[p, k, 0], lam[p, k, 1]
        mag = ti.exp(lr * tau)
        er, ei = mag * ti.cos(li * tau), mag * ti.sin(li * tau)
        e1 = cdiv(er - 1.0, ei, lr, li)
        e2 = cdiv(e1[0] - tau, e1[1], lr, li)
        fac[k, 0], fac[k, 1] = er, ei
        fac[k, 2], fac[k, 3] = e1[0], e1[1]
        fac[k, 4], fac[k, 5] = e2[0], e2[1]
    return fac


@ti.func
def modal_advance(n: ti.template(), fac, beta: ti.template(), p: ti.i32, y, u0: ti.f64, s: ti.f64):
    y1 = ti.Matrix.zero(ti.f64, n, 2)
    for k in ti.static(range(n)):
        free = cmul(fac[k, 0], fac[k, 1], y[k, 0], y[k, 1])
        gain_r = u0 * fac[k, 2] + s * fac[k, 4]
        gain_i = u0 * fac[k, 3] + s * fac[k, 5]
        forced = cmul(beta[p, k, 0], beta[p, k, 1], gain_r, gain_i)
        y1[k, 0] = free[0] + forced[0]
        y1[k, 1] = free[1] + forced[1]
    return y1


@ti.func
def physical(n: ti.template(), V: ti.template(), p: ti.i32, y):
    """x = 2 Re(V y)."""
    x = ti.Vector.zero(ti.f64, 2 * n)
    for j in ti.static(range(2 * n)):
        for k in ti.static(range(n)):
            x[j] += 2.0 * (V[p, j, k, 0] * y[k, 0] - V[p, j, k, 1] * y[k, 1])
    return x


@ti.func
def modal(n: ti.template(), W: ti.template(), p: ti.i32, x):
    """y = W x."""
    y = ti.Matrix.zero(ti.f64, n, 2)
    for k in ti.static(range(n)):
        for j in ti.static(range(2 * n)):
            y[k, 0] += W[p, k, j, 0] * x[j]
            y[k, 1] += W[p, k, j, 1] * x[j]
    return y
