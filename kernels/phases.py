"""Phase logic: what holds the base in stick, how the base moves in slip, and the events
that end a phase (paper eqs. 5-9).

Stick: the base is held while |F_req| < F_s, F_req = r^T (K_f u + C_f u') - m_b ug''
(the force the isolator must supply: eq. 6 with the floor equations substituted).
Slip: the base velocity follows from the momentum balance
    m_t ub'' = -(M_f r)^T u'' - F - m_t ug''.
An event function g is signed so that g < 0 before its event and g >= 0 once it has happened:
in stick g = d F_req - F_s (breakaway in direction d), in slip g = -d ub' (the base halts).
"""
import taichi as ti

from .modal import SLIP, STICK
from .propagate import modal_advance, modal_factors, physical

TIME_TOL = 1e-11  # s: events are bracketed to this width (the paper asks for 1e-10 s)


@ti.func
def holding_force(n: ti.template(), floor: ti.template(), x, m_b: ti.f64, ag: ti.f64) -> ti.f64:
    F = -m_b * ag
    for i in ti.static(range(n)):
        F += floor[1, i] * x[i] + floor[2, i] * x[n + i]
    return F


@ti.func
def floor_momentum(n: ti.template(), floor: ti.template(), v):
    """(M_f r)^T of the rate half of a state-like vector v."""
    p = 0.0
    for i in ti.static(range(n)):
        p += floor[0, i] * v[n + i]
    return p


@ti.func
def floor_moment(n: ti.template(), floor: ti.template(), v):
    """(M_f r)^T of the displacement half of v."""
    p = 0.0
    for i in ti.static(range(n)):
        p += floor[0, i] * v[i]
    return p


@ti.func
def advance(n: ti.template(), V: ti.template(), beta: ti.template(), floor: ti.template(),
            m_t: ti.f64, phase: ti.i32, fac, y0, x0, ub0: ti.f64, vb0: ti.f64,
            F0: ti.f64, sF: ti.f64, a0: ti.f64, sa: ti.f64, tau: ti.f64):
    """State after tau in `phase` with ground acceleration a0 + sa t and, in slip, friction
    F0 + sF t. Stick is driven by ug'', slip only by F (kernels/modal.py)."""
    u0, s = F0, sF
    if phase == STICK:
        u0, s = a0, sa
    y1 = modal_advance(n, fac, beta, phase, y0, u0, s)
    x1 = physical(n, V, phase, y1)
    ub, vb = ub0, 0.0
    if phase == SLIP:
        dp = floor_momentum(n, floor, x1) - floor_momentum(n, floor, x0)
        dq = floor_moment(n, floor, x1) - floor_moment(n, floor, x0) - floor_momentum(n, floor, x0) * tau
        vb = vb0 - (dp + F0 * tau + 0.5 * sF * tau * tau) / m_t - (a0 * tau + 0.5 * sa * tau * tau)
        ub = (ub0 + vb0 * tau - (dq + 0.5 * F0 * tau * tau + sF * tau ** 3 / 6.0) / m_t
              - (0.5 * a0 * tau * tau + sa * tau ** 3 / 6.0))
    return y1, x1, ub, vb


@ti.func
def slip_sensitivity(n: ti.template(), V: ti.template(), beta: ti.template(), floor: ti.template(),
                     m_t: ti.f64, tau: ti.f64, fac):
    """d(state after tau)/d(sF) in slip: the state is affine in the friction ramp sF."""
    dy = modal_advance(n, fac, beta, SLIP, ti.Matrix.zero(ti.f64, n, 2), 0.0, 1.0)
    dx = physical(n, V, SLIP, dy)
    dvb = -(floor_momentum(n, floor, dx) + 0.5 * tau * tau) / m_t
    dub = -(floor_moment(n, floor, dx) + tau ** 3 / 6.0) / m_t
    return dy, dx, dub, dvb


@ti.func
def halt_ramp(phase: ti.i32, stribeck: ti.i32, d: ti.f64, F0: ti.f64, F_s: ti.f64, tau: ti.f64) -> ti.f64:
    """Friction ramp of a slip that halts after tau: under FM3 F reaches d F_s as v -> 0."""
    sF = 0.0
    if phase == SLIP and stribeck == 1:
        sF = (d * F_s - F0) / tau
    return sF


@ti.func
def event_g(n: ti.template(), floor: ti.template(), m_b: ti.f64, phase: ti.i32, x, vb: ti.f64,
            ag: ti.f64, d: ti.f64, F_s: ti.f64) -> ti.f64:
    g = -d * vb
    if phase == STICK:
        g = d * holding_force(n, floor, x, m_b, ag) - F_s
    return g


@ti.func
def locate_event(n: ti.template(), lam: ti.template(), V: ti.template(), beta: ti.template(),
                 floor: ti.template(), m_b: ti.f64, m_t: ti.f64, phase: ti.i32, stribeck: ti.i32,
                 y0, x0, ub0: ti.f64, vb0: ti.f64, F0: ti.f64, a0: ti.f64, sa: ti.f64,
                 d: ti.f64, F_s: ti.f64, hi: ti.f64, ghi: ti.f64) -> ti.f64:
    """The event time in (0, hi] given g(hi) >= 0: Illinois false position on a bracket,
    bisecting every fourth step (and while no g < 0 is known) so the bracket at least halves."""
    lo = 0.0
    glo = event_g(n, floor, m_b, phase, x0, vb0, a0, d, F_s)
    side = 0
    it = 0
    while hi - lo > TIME_TOL and it < 200:
        m = 0.5 * (lo + hi)
        if glo < 0.0 and it % 4 != 3:
            m_fp = hi - ghi * (hi - lo) / (ghi - glo)
            if lo < m_fp and m_fp < hi:
                m = m_fp
        fac = modal_factors(n, lam, phase, m)
        sF = halt_ramp(phase, stribeck, d, F0, F_s, m)
        y_m, x_m, ub_m, vb_m = advance(n, V, beta, floor, m_t, phase, fac, y0, x0, ub0, vb0,
                                       F0, sF, a0, sa, m)
        gm = event_g(n, floor, m_b, phase, x_m, vb_m, a0 + sa * m, d, F_s)
        if gm >= 0.0:
            hi, ghi = m, gm
            if side == 1:
                glo *= 0.5
            side = 1
        else:
            lo, glo = m, gm
            if side == -1:
                ghi *= 0.5
            side = -1
        it += 1
    return hi
