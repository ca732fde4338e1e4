"""Phase logic: what holds the base in stick, how the base moves in slip, and the events
that end a phase (paper eqs. 5-9).

Stick: the base is held while |F_req| < F_s, F_req = r^T (K_f u + C_f u') - m_b ug'' - k_p ub
(the force the isolator must supply: eq. 6 with the floor equations substituted, and on a
friction pendulum the restoring force k_p ub of its curved surface, k_p = W / R).
Slip: the base acceleration follows from the momentum balance
    m_t ub'' = -(M_f r)^T u'' - F - k_p ub - m_t ug''.
On a flat slider (k_p = 0) the base is integrated from it in closed form; on a pendulum the
base is a coordinate of the slip system (kernels/modal.py). `pend` (a template flag) picks
the pendulum's code at compile time, so the flat slider's kernel is the code it always was.
An event function g is signed so that g < 0 before its event and g >= 0 once it has happened:
in stick g = d F_req - F_s (breakaway in direction d), in slip g = -d ub' (the base halts).
"""
import taichi as ti

from .frontend import unrolled
from .friction import COULOMB, DECAYING, RISING
from .modal import SLIP, STICK
from .propagate import (SHIFT_MAX, accurate_factors, cmul, factors_near, ground_forcing, modal_advance,
                        modal_factors, physical)
from .stribeck import collocation_rows, stribeck_ramp

TIME_TOL = 1e-11  # s: events are bracketed to this width (the paper asks for 1e-10 s)


@ti.func
def holding_force(n: ti.template(), pend: ti.template(), floor: ti.template(), bi: ti.i32, x,
                  m_b: ti.f64, k_p: ti.f64, ub: ti.f64, ag: ti.f64) -> ti.f64:
    F = -m_b * ag
    for i in unrolled(n, n):
        F += floor[bi, 1, i] * x[i] + floor[bi, 2, i] * x[n + i]
    if ti.static(pend):
        F -= k_p * ub
    return F


@ti.func
def floor_momentum(n: ti.template(), floor: ti.template(), bi: ti.i32, v):
    """(M_f r)^T of the rate half of a state-like vector v."""
    p = 0.0
    for i in unrolled(n, n):
        p += floor[bi, 0, i] * v[n + i]
    return p


@ti.func
def floor_moment(n: ti.template(), floor: ti.template(), bi: ti.i32, v):
    """(M_f r)^T of the first n entries of v (the displacement half of a state)."""
    p = 0.0
    for i in unrolled(n, n):
        p += floor[bi, 0, i] * v[i]
    return p


@ti.func
def advance(n: ti.template(), nm: ti.template(), pend: ti.template(), V_c: ti.template(),
            beta_c: ti.template(), betag_c: ti.template(), floor: ti.template(), bi: ti.i32,
            m_t: ti.f64, phase: ti.i32, fac, y0, x0, ub0: ti.f64, vb0: ti.f64, F0: ti.f64,
            s1: ti.f64, s2: ti.f64, a0: ti.f64, sa: ti.f64, tau: ti.f64):
    """State after tau in `phase` with ground acceleration a0 + sa t and, in slip, friction
    F0 + s1 t + s2 t^2. Stick is driven by ug''; a flat slider's slip only by F, a
    pendulum's by F and ug'' (kernels/modal.py)."""
    u0, u1, u2 = F0, s1, s2
    if phase == STICK:
        u0, u1, u2 = a0, sa, 0.0
    y1 = modal_advance(nm, fac, beta_c, y0, u0, u1, u2)
    ub, vb = ub0, 0.0
    x1 = ti.Vector.zero(ti.f64, 2 * n)
    if ti.static(pend):
        if phase == SLIP:
            y1 += ground_forcing(nm, fac, betag_c, a0, sa)
        z1 = physical(nm, V_c, y1)
        for i in unrolled(n, n):
            x1[i], x1[n + i] = z1[i], z1[nm + i]
        if phase == SLIP:
            ub, vb = z1[n], z1[2 * nm - 1]
    else:
        x1 = physical(n, V_c, y1)
        if phase == SLIP:
            # products by reciprocals, not divisions (fast math here does not turn one into
            # the other; a division costs as much as ten products): FM3 +6 % with speed_affine's
            t2, t3, inv_mt = tau * tau, tau ** 3, 1.0 / m_t
            impulse = F0 * tau + 0.5 * s1 * t2 + s2 * t3 * (1.0 / 3.0)
            moment = 0.5 * F0 * t2 + s1 * t3 * (1.0 / 6.0) + s2 * t2 * t2 * (1.0 / 12.0)
            dp = floor_momentum(n, floor, bi, x1) - floor_momentum(n, floor, bi, x0)
            dq = floor_moment(n, floor, bi, x1) - floor_moment(n, floor, bi, x0) - floor_momentum(n, floor, bi, x0) * tau
            vb = vb0 - (dp + impulse) * inv_mt - (a0 * tau + 0.5 * sa * t2)
            ub = ub0 + vb0 * tau - (dq + moment) * inv_mt - (0.5 * a0 * t2 + sa * t3 * (1.0 / 6.0))
    return y1, x1, ub, vb


@ti.func
def rates(n: ti.template(), pend: ti.template(), acc_c: ti.template(), floor: ti.template(),
          bi: ti.i32, m_t: ti.f64, k_p: ti.f64, phase: ti.i32, x, ub: ti.f64, ag: ti.f64,
          F: ti.f64):
    """Floor accelerations u'' (rel. base) and the base acceleration ub''. In slip the
    floors feel the base force F + k_p ub (kernels/modal.py)."""
    u_in = ag
    if phase == SLIP:
        u_in = F
        if ti.static(pend):
            u_in += k_p * ub
    acc = ti.Vector.zero(ti.f64, n)
    for i in range(n):
        acc[i] = acc_c[i, 2 * n] * u_in
        for j in unrolled(n, 2 * n):
            acc[i] += acc_c[i, j] * x[j]
    ab = 0.0
    if phase == SLIP:
        ab = -(floor_moment(n, floor, bi, acc) + u_in) * (1.0 / m_t) - ag
    return acc, ab


@ti.func
def phase_signal_value(n: ti.template(), pend: ti.template(), floor: ti.template(), bi: ti.i32,
                       m_b: ti.f64, k_p: ti.f64, phase: ti.i32, x, ub: ti.f64, vb: ti.f64,
                       ag: ti.f64) -> ti.f64:
    """What ends the phase: in stick the holding force F_req (breakaway at |F_req| = F_s),
    in slip the base speed (halt at 0)."""
    q = vb
    if phase == STICK:
        q = holding_force(n, pend, floor, bi, x, m_b, k_p, ub, ag)
    return q


@ti.func
def phase_signal(n: ti.template(), pend: ti.template(), floor: ti.template(), bi: ti.i32, m_b: ti.f64,
                 k_p: ti.f64, phase: ti.i32, x, acc, ub: ti.f64, vb: ti.f64, ab: ti.f64, ag: ti.f64,
                 sa: ti.f64):
    """The phase signal and its rate (under FM3 a halt's rate leaves out the friction
    ramp's own change: the bracket keeps the root search safe). In stick the base is held,
    so the restoring force k_p ub is constant."""
    q, dq = vb, ab
    if phase == STICK:
        q = holding_force(n, pend, floor, bi, x, m_b, k_p, ub, ag)
        dq = -m_b * sa
        for i in unrolled(n, n):
            dq += floor[bi, 1, i] * x[n + i] + floor[bi, 2, i] * acc[i]
    return q, dq


@ti.func
def event_g(phase: ti.i32, q: ti.f64, d: ti.f64, F_s: ti.f64) -> ti.f64:
    """The event function of the phase signal q, sliding direction d."""
    g = -d * q
    if phase == STICK:
        g = d * q - F_s
    return g


# the quintic guess is sampled at this many points in its segment, so that the guess is its
# first root: Newton from the segment's end found a later one where the holding force rose
# past F_s, fell back and rose again inside a segment (an FM3 bench case, 0.012 s late)
GUESS_SAMPLES = 8
# and its Newton steps stop at a step below this fraction of the segment: the quintic itself
# is ~1e-6 s off the true event over a 0.02 s segment, and the true signal's own Newton step
# from the guess, with its Taylor finish (locate_event), takes a guess that far off as well as
# one exact; without the stop all 8 steps ran, each with a division
GUESS_TOL = 1e-9


@ti.func
def quintic(c: ti.template(), theta: ti.f64):
    """The polynomial c[0] + c[1] theta + ... + c[5] theta^5 and its derivative."""
    p = c[0] + theta * (c[1] + theta * (c[2] + theta * (c[3] + theta * (c[4] + theta * c[5]))))
    dp = c[1] + theta * (2.0 * c[2] + theta * (3.0 * c[3] + theta * (4.0 * c[4] + theta * 5.0 * c[5])))
    return p, dp


@ti.func
def hermite_root(g0: ti.f64, dg0: ti.f64, ddg0: ti.f64, g1: ti.f64, dg1: ti.f64, ddg1: ti.f64,
                 tau: ti.f64) -> ti.f64:
    """A first guess of the event time: the first root in (0, tau] of the quintic Hermite
    interpolant of g (values, rates and curvatures at the ends; g(tau) >= 0), by Newton
    from the first of GUESS_SAMPLES points where it is >= 0, kept after the one before."""
    c1, c2 = tau * dg0, 0.5 * tau * tau * ddg0
    A = g1 - (g0 + c1 + c2)
    B = tau * dg1 - (c1 + 2.0 * c2)
    C = tau * tau * ddg1 - 2.0 * c2
    c = ti.Vector([g0, c1, c2, 10.0 * A - 4.0 * B + 0.5 * C, -15.0 * A + 7.0 * B - C,
                   6.0 * A - 3.0 * B + 0.5 * C])
    below, theta = 1e-3, 1.0
    for j in range(1, GUESS_SAMPLES):
        at = j / GUESS_SAMPLES
        p, dp = quintic(c, at)
        if p >= 0.0:
            theta = at
            break
        below = at
    for _ in range(8):
        p, dp = quintic(c, theta)
        if dp <= 0.0:
            break
        step = p / dp
        theta = ti.min(ti.max(theta - step, below), 1.0)
        if ti.abs(step) < GUESS_TOL:
            break
    return theta * tau


@ti.func
def input_rate(pend: ti.template(), k_p: ti.f64, phase: ti.i32, vb: ti.f64, sa: ti.f64,
               dF: ti.f64) -> ti.f64:
    """The rate of the floors' input in `rates`: sa (the ground's jerk) in stick, the rate
    of F + k_p ub in slip (dF: the friction force's rate)."""
    du = sa
    if phase == SLIP:
        du = dF
        if ti.static(pend):
            du += k_p * vb
    return du


@ti.func
def jerk(n: ti.template(), acc_c: ti.template(), x, acc, du: ti.f64):
    """The floors' jerk, the rate of the accelerations of `rates` (du: input_rate)."""
    jk = ti.Vector.zero(ti.f64, n)
    for i in range(n):
        jk[i] = acc_c[i, 2 * n] * du
        for j in unrolled(n, n):
            jk[i] += acc_c[i, j] * x[n + j] + acc_c[i, n + j] * acc[j]
    return jk


@ti.func
def phase_signal_curvature(n: ti.template(), pend: ti.template(), acc_c: ti.template(),
                           floor: ti.template(), bi: ti.i32, m_t: ti.f64, k_p: ti.f64, phase: ti.i32,
                           x, acc, vb: ti.f64, sa: ti.f64, dF: ti.f64):
    """The phase signal's second rate, and the floors' jerk: in stick the rate of
    phase_signal's dq (ug'' is linear over a segment), in slip the rate of ub'' from the
    momentum balance. dF: the rate of the friction force."""
    du = input_rate(pend, k_p, phase, vb, sa, dF)
    jk = jerk(n, acc_c, x, acc, du)
    dd = 0.0
    if phase == STICK:
        for i in unrolled(n, n):
            dd += floor[bi, 1, i] * acc[i] + floor[bi, 2, i] * jk[i]
    else:
        dd = -(floor_moment(n, floor, bi, jk) + du) / m_t - sa
    return dd, jk


# the largest |lam| eps of taylor_state: the first term it leaves out, (|lam| eps)^3 / 6 of
# the state, is below 2e-16 of it
TAYLOR_MAX = 1e-5


@ti.func
def taylor_state(n: ti.template(), nm: ti.template(), pend: ti.template(), lam_c: ti.template(),
                 beta_c: ti.template(), betag_c: ti.template(), phase: ti.i32, y, x, acc, jk,
                 ub: ti.f64, vb: ti.f64, ab: ti.f64, dab: ti.f64, F: ti.f64, ag: ti.f64, sa: ti.f64,
                 eps: ti.f64):
    """The state eps later by its Taylor series to eps^2 (an event's last Newton step,
    |lam| eps < TAYLOR_MAX): y' = lam y + beta u and y'' = lam y' + beta u' (u the phase's
    input: ug'' in stick, the constant friction F in slip, and on a pendulum the ground's
    beta_g ug'' too), x' = [u', u''], x'' = [u'', jk] (jk: the floors' jerk), and in slip
    the base from vb, ab = ub'' and dab = its rate."""
    u, du = F, 0.0
    if phase == STICK:
        u, du = ag, sa
    h2 = 0.5 * eps * eps
    y1 = ti.Matrix.zero(ti.f64, nm, 2)
    for k in range(nm):
        beta_k = ti.Vector([beta_c[k, 0], beta_c[k, 1]])
        dy = cmul(lam_c[k, 0], lam_c[k, 1], y[k, 0], y[k, 1]) + u * beta_k
        ddu = du * beta_k
        if ti.static(pend):
            if phase == SLIP:
                betag_k = ti.Vector([betag_c[k, 0], betag_c[k, 1]])
                dy += ag * betag_k
                ddu += sa * betag_k
        ddy = cmul(lam_c[k, 0], lam_c[k, 1], dy[0], dy[1]) + ddu
        y1[k, 0] = y[k, 0] + eps * dy[0] + h2 * ddy[0]
        y1[k, 1] = y[k, 1] + eps * dy[1] + h2 * ddy[1]
    x1 = ti.Vector.zero(ti.f64, 2 * n)
    for i in unrolled(n, n):
        x1[i] = x[i] + eps * x[n + i] + h2 * acc[i]
        x1[n + i] = x[n + i] + eps * acc[i] + h2 * jk[i]
    ub1, vb1 = ub, vb
    if phase == SLIP:
        ub1, vb1 = ub + eps * vb + h2 * ab, vb + eps * ab + h2 * dab
    return y1, x1, ub1, vb1


@ti.func
def halt_ramp(n: ti.template(), nm: ti.template(), pend: ti.template(), lam_c: ti.template(),
              beta_c: ti.template(), betag_c: ti.template(), cv_c: ti.template(),
              floor: ti.template(), bi: ti.i32, m_t: ti.f64, phase: ti.i32, family: ti.template(),
              y0, x0, vb0: ti.f64, F0: ti.f64, a0: ti.f64, sa: ti.f64, t: ti.f64, d: ti.f64,
              F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64, F_N: ti.f64):
    """FM3: the factors over t (accurate_factors: the ramps may be steep over the short
    steps near a halt) and the friction ramp (s1, s2) of a slip that halts after t, collocated
    with F(t) = d F_s (kernels/stribeck.py; its factors from collocation_rows); in stick none."""
    s1, s2 = 0.0, 0.0
    fac = ti.Matrix.zero(ti.f64, nm, 8)
    if phase == SLIP:
        fac, rows_mid, rows_end = collocation_rows(nm, pend, lam_c, t, cv_c, beta_c, betag_c)
        s1, s2, slid, v_end = stribeck_ramp(nm, pend, family == RISING, rows_mid, rows_end, y0,
                                            floor_momentum(n, floor, bi, x0), vb0, F0, a0, sa, t, m_t,
                                            d, F_d, F_s, vs, dl, F_N, 1, 0.0)
    else:
        fac = accurate_factors(nm, lam_c, t)
    return fac, s1, s2


@ti.func
def largest_rate(nm: ti.template(), lam_c: ti.template()) -> ti.f64:
    """The largest |lam| of a phase's modes."""
    lam_max = 0.0
    for k in unrolled(nm, nm):
        lam_max = ti.max(lam_max, lam_c[k, 4])
    return lam_max


@ti.func
def locate_event(n: ti.template(), nm: ti.template(), pend: ti.template(), lam_c: ti.template(),
                 V_c: ti.template(), beta_c: ti.template(), betag_c: ti.template(),
                 cv_c: ti.template(), acc_c: ti.template(), floor: ti.template(), bi: ti.i32,
                 m_b: ti.f64, m_t: ti.f64, k_p: ti.f64, phase: ti.i32, family: ti.template(), y0, x0,
                 ub0: ti.f64, vb0: ti.f64, F0: ti.f64, a0: ti.f64, sa: ti.f64, d: ti.f64,
                 F_d: ti.f64, F_s: ti.f64, F_hold: ti.f64, vs: ti.f64, dl: ti.f64, F_N: ti.f64,
                 lam_max: ti.f64, q0: ti.f64, dq0: ti.f64, ddq0: ti.f64, hi: ti.f64, q1: ti.f64,
                 dq1: ti.f64, ddq1: ti.f64):
    """The event time in (0, hi], given the phase signal q, its rate and curvature at the
    start (q0, dq0, ddq0) and at hi (q1, dq1, ddq1), where g(hi) >= 0, and the state there
    (y, x, ub, vb) with the friction ramp (s1, s2) that led to it: Newton steps (secant
    steps at the decaying law's halts) from a quintic Hermite guess, safeguarded by the
    bracket (Numerical Recipes' rtsafe: bisect where Newton would leave it or converges
    slowly), the last one by a Taylor series where it may (taylor_state). lam_max: the phase's
    largest |lam| (how far factors_near may shift the factors). A slip that has just begun
    has g(0) = 0: bisection finds where the base is seen moving."""
    sigma = d  # g = sigma q - offset
    if phase == SLIP:
        sigma = -d
    g0 = event_g(phase, q0, d, F_hold)
    y_t, x_t, ub_t, vb_t = y0, x0, ub0, vb0
    s1, s2 = 0.0, 0.0
    t = hermite_root(g0, sigma * dq0, sigma * ddq0, event_g(phase, q1, d, F_hold), sigma * dq1,
                     sigma * ddq1, hi)
    if phase == SLIP and family == RISING:
        # a rising law's trial ramp flags a halt where the true motion halts, sticks for a
        # moment and breaks away the same way inside the segment, so the base may be moving
        # again at hi: bring hi in until the base is past its halt there
        for _ in range(60):
            fac, s1, s2 = halt_ramp(n, nm, pend, lam_c, beta_c, betag_c, cv_c, floor, bi, m_t, phase,
                                    family, y0, x0, vb0, F0, a0, sa, hi, d, F_d, F_s, vs, dl, F_N)
            y_t, x_t, ub_t, vb_t = advance(n, nm, pend, V_c, beta_c, betag_c, floor, bi, m_t, phase,
                                           fac, y0, x0, ub0, vb0, F0, s1, s2, a0, sa, hi)
            if event_g(phase, vb_t, d, F_s) >= 0.0:
                break
            hi *= 0.5
        t = hi
    lo = 0.0
    have_lo = g0 < 0.0
    step = hi
    step_old = hi
    fac = ti.Matrix.zero(ti.f64, nm, 8)
    t_fac = -1.0  # where fac was taken (none yet)
    t_last, g_last = -1.0, 0.0  # the last iterate (the decaying law's halts: secant steps)
    for it in range(100):
        if ti.static(family != COULOMB):
            fac, s1, s2 = halt_ramp(n, nm, pend, lam_c, beta_c, betag_c, cv_c, floor, bi, m_t, phase,
                                    family, y0, x0, vb0, F0, a0, sa, t, d, F_d, F_s, vs, dl, F_N)
        # the factors shifted from the last step's (not under FM3: the creep after a slow
        # breakaway under a rising law is decided at round-off, and these round differently)
        elif t_fac >= 0.0 and lam_max * ti.abs(t - t_fac) < SHIFT_MAX:
            fac = factors_near(nm, lam_c, fac, t_fac, t)
        else:
            fac = modal_factors(nm, lam_c, t)
        t_fac = t
        y_t, x_t, ub_t, vb_t = advance(n, nm, pend, V_c, beta_c, betag_c, floor, bi, m_t, phase, fac,
                                       y0, x0, ub0, vb0, F0, s1, s2, a0, sa, t)
        acc_t, ab_t = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x_t, ub_t, a0 + sa * t,
                            F0 + (s1 + s2 * t) * t)
        q, dq = phase_signal(n, pend, floor, bi, m_b, k_p, phase, x_t, acc_t, ub_t, vb_t, ab_t,
                             a0 + sa * t, sa)
        g = event_g(phase, q, d, F_hold)
        dg = sigma * dq
        if ti.static(family == DECAYING):
            # a halt's rate leaves out the change of the ramp collocated for it, so Newton
            # converges only linearly there: the slope through the last two iterates instead
            # (the bench's FM3 halts took 4.5 steps, 3.5 with it)
            if phase == SLIP and t_last >= 0.0 and t != t_last:
                dg = (g - g_last) / (t - t_last)
            t_last, g_last = t, g
        if g >= 0.0:
            hi = t
        else:
            lo = t
            have_lo = True
        newton = t - g / dg if dg != 0.0 else hi + 1.0
        newton_ok = have_lo and lo <= newton and newton <= hi
        # Newton converges quadratically: a correction below TIME_TOL bounds the error of t.
        # Stop on the side where the event has happened (g >= 0), so that a new slip starts
        # with the force already past breakaway; from just before it, overshoot the root.
        converged = newton_ok and ti.abs(newton - t) < TIME_TOL
        if hi - lo < TIME_TOL or (converged and g >= 0.0):
            break
        if ti.static(family != RISING) and (family == COULOMB or phase == STICK):
            # near the root, where Newton's own error (g'' step^2 / 2 g', err is twice it) is
            # well below TIME_TOL: the state just past the root by its Taylor series, instead
            # of more steps (the bench's FM1 events took 3.1 steps from a cubic guess, 2.4 from
            # the quintic, 1.2 with this; FM3's breakaways 2.7, then 1.3). Not in FM3's slip,
            # where a halt's rate is not exact, nor under a rising law, whose creeps are
            # decided at round-off
            if newton_ok and lam_max * ti.abs(newton - t) < TAYLOR_MAX:
                ddq, jk = phase_signal_curvature(n, pend, acc_c, floor, bi, m_t, k_p, phase, x_t, acc_t,
                                                 vb_t, sa, 0.0)
                err = ti.abs(ddq * (newton - t) ** 2 / dg)
                if err < 0.1 * TIME_TOL:
                    eps = ti.min(newton - t + err + 1e-3 * TIME_TOL, hi - t)
                    y_e, x_e, ub_e, vb_e = taylor_state(n, nm, pend, lam_c, beta_c, betag_c, phase, y_t, x_t,
                                                        acc_t, jk, ub_t, vb_t, ab_t, ddq, F0, a0 + sa * t,
                                                        sa, eps)
                    if event_g(phase, phase_signal_value(n, pend, floor, bi, m_b, k_p, phase, x_e, ub_e,
                                                         vb_e, a0 + sa * (t + eps)), d, F_hold) >= 0.0:
                        t += eps
                        y_t, x_t, ub_t, vb_t = y_e, x_e, ub_e, vb_e
                        break
        step_old = step
        if converged:
            step = 2.0 * (t - newton) - 1e-3 * TIME_TOL
            t -= step
        elif not newton_ok or ti.abs(2.0 * g) > ti.abs(step_old * dg):
            step = 0.5 * (hi - lo)
            t = lo + step
        else:
            step = t - newton
            t = newton
    return t, y_t, x_t, ub_t, vb_t, s1, s2
