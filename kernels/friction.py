"""The friction laws of the paper (eqs. 1-3), as Taichi functions.

Models: FIXED (the base never slides: the paper's fixed-base rows), FM1 Coulomb,
FM2 Coulomb with stiction, FM3 stiction and Stribeck decay. d = sgn(v) is the sliding direction.
"""
import taichi as ti

FIXED, FM1, FM2, FM3 = 0, 1, 2, 3
MODELS = {"fixed": FIXED, "FM1": FM1, "FM2": FM2, "FM3": FM3}
# the friction families, each compiled into a kernel of its own (kernels/engine.py): COULOMB
# (FIXED, FM1, FM2: constant friction in slip), DECAYING (FM3 with F_s >= F_d: the paper's
# Stribeck decay) and RISING (FM3 with F_s < F_d: Constantinou's law, rising with speed)
COULOMB, DECAYING, RISING = 0, 1, 2


@ti.func
def breakaway_force(model: ti.i32, mu_d: ti.f64, mu_s: ti.f64, F_N: ti.f64) -> ti.f64:
    """F_s: the largest force the isolator holds in stick (eq. 6). FM1 has mu_s = mu_d."""
    F_s = mu_s * F_N
    if model == FM1:
        F_s = mu_d * F_N
    elif model == FIXED:
        F_s = ti.math.inf
    return F_s


@ti.func
def stribeck_force(d: ti.f64, v: ti.f64, F_d: ti.f64, F_s: ti.f64, v_s: ti.f64, delta: ti.f64):
    """FM3 while sliding in direction d = sgn(v) (eq. 3): the force and its slope dF/dv."""
    inv_vs = 1.0 / v_s
    z = ti.abs(v) * inv_vs
    # z^delta and its rate (0 at rest, as before: `stiffness` reads the slope just off it);
    # delta = 1, the paper's value, needs no pow, and 1 / v_s saves two divisions (FM3 +2.8 %)
    zd, dzd = z, 1.0 if z > 0.0 else 0.0
    if delta != 1.0:
        zd = ti.pow(z, delta)
        dzd = delta * zd / ti.max(z, 1e-300)
    decay = (F_s - F_d) * ti.exp(-zd)
    return d * (F_d + decay), -decay * dzd * inv_vs


@ti.func
def sliding_force(model: ti.i32, d: ti.f64, v: ti.f64, F_d: ti.f64, F_s: ti.f64,
                  v_s: ti.f64, delta: ti.f64) -> ti.f64:
    """F while sliding: d F_d for FM1/FM2 (eqs. 1-2), Stribeck decay from F_s to F_d for FM3."""
    F = d * F_d
    if model == FM3:
        F, slope = stribeck_force(d, v, F_d, F_s, v_s, delta)
    return F
