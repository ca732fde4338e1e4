"""FM3 sliding: the friction force depends on the base speed (eq. 3), so a slip segment is not
linear. Over a segment the force is taken as a quadratic in time, F0 + s1 t + s2 t^2, fixed by
collocation: at the segment's middle and end it equals the Stribeck law of the base speed
there (a Lobatto IIIA-type rule, fourth order). Everything else stays in closed form: the base
speed at any t is affine in (s1, s2), so the collocation is a 2 x 2 Newton solve on scalars.
A slip that halts at the segment's end has F = d F_s there (the law at v -> 0) and only the
middle value is solved for. Under a rising law (Constantinou's, F_s < F_d) the unknowns are
the law's variable at the two points instead of the forces (`rising_collocation`).
"""
import taichi as ti

from .friction import stribeck_force
from .loops import indices, passes
from .propagate import cmul, ground_forcing, modal_advance, real_dot

NEWTON_ITERATIONS = 12


@ti.func
def ramp(F0: ti.f64, F_mid: ti.f64, F_end: ti.f64, tau: ti.f64):
    """(s1, s2) of the quadratic through F0, F_mid at tau / 2 and F_end at tau."""
    return (4.0 * F_mid - 3.0 * F0 - F_end) / tau, 2.0 * (F0 - 2.0 * F_mid + F_end) / (tau * tau)


@ti.func
def speed_affine(nm: ti.template(), pend: ti.template(), fac, cv_c: ti.template(),
                 beta_c: ti.template(), betag_c: ti.template(), y0, p0: ti.f64, vb0: ti.f64,
                 F0: ti.f64, a0: ti.f64, sa: ti.f64, t: ti.f64, m_t: ti.f64):
    """The base speed after t of slip as A + B1 s1 + B2 s2: on a flat slider from the
    momentum balance (kernels/phases.py), p0 = (M_f r)^T u' at the start; on a pendulum
    read off the modal state (cv: the base speed's row of V)."""
    y_const = modal_advance(nm, fac, beta_c, y0, F0, 0.0, 0.0)
    if ti.static(pend):
        y_const += ground_forcing(nm, fac, betag_c, a0, sa)
    p = real_dot(nm, cv_c, y_const)
    p1, p2 = 0.0, 0.0  # d(2 Re(cv . y)) / ds1, / ds2
    for kb in range(ti.static(passes(nm, nm))):
        for k in ti.static(indices(kb, nm, nm)):
            b2 = cmul(beta_c[k, 0], beta_c[k, 1], fac[k, 4], fac[k, 5])
            b3 = cmul(beta_c[k, 0], beta_c[k, 1], fac[k, 6], fac[k, 7])
            p1 += 2.0 * (cv_c[k, 0] * b2[0] - cv_c[k, 1] * b2[1])
            p2 += 4.0 * (cv_c[k, 0] * b3[0] - cv_c[k, 1] * b3[1])
    A, B1, B2 = p, p1, p2
    if ti.static(not pend):
        A = vb0 - (p - p0 + F0 * t) / m_t - (a0 * t + 0.5 * sa * t * t)
        B1, B2 = -(p1 + 0.5 * t * t) / m_t, -(p2 + t ** 3 / 3.0) / m_t
    return A, B1, B2


@ti.func
def rising_powers(dl: ti.f64):
    """(e, p) of Constantinou's law in its variable u: F = F_d - (F_d - F_s) exp(-u^e),
    v = v_s u^p, both >= 1 (u = (|v| / v_s)^delta for delta < 1, |v| / v_s otherwise)."""
    return ti.max(dl, 1.0), ti.max(1.0, 1.0 / dl)


@ti.func
def rising_law(d: ti.f64, u: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64):
    """Constantinou's law (F_s < F_d) in its collocation variable u >= 0: u = (|v| / v_s)^delta
    for delta < 1, |v| / v_s otherwise, so that both the force and the speed have finite
    slopes at rest (in v itself the force's slope is infinite there for delta < 1, and
    Newton on it overshoots past v = 0). Returns F, dF/du, v, dv/du."""
    e, p = rising_powers(dl)
    ue1, up1 = 1.0, 1.0  # u^(e - 1), u^(p - 1)
    if e != 1.0:
        ue1 = ti.pow(u, e - 1.0)
    if p != 1.0:
        up1 = ti.pow(u, p - 1.0)
    rise = (F_d - F_s) * ti.exp(-ue1 * u)
    return d * (F_d - rise), d * rise * e * ue1, d * vs * up1 * u, d * vs * p * up1


@ti.func
def rising_collocation(Am: ti.f64, B1m: ti.f64, B2m: ti.f64, Ae: ti.f64, B1e: ti.f64, B2e: ti.f64,
                       jm_m: ti.f64, jm_e: ti.f64, je_m: ti.f64, je_e: ti.f64, F0: ti.f64,
                       F_mid: ti.f64, F_end: ti.f64, tau: ti.f64, d: ti.f64, F_d: ti.f64, F_s: ti.f64,
                       vs: ti.f64, dl: ti.f64, F_N: ti.f64, halting: ti.i32):
    """(F_mid, F_end, slid) under Constantinou's law from first guesses of the forces: Newton
    on the speeds' residuals (the affine speed minus the law's speed) in the law's variable u
    of each collocation point, kept at u >= 0. The residual falls monotonically with u (more
    friction, less speed), so a point whose residual stays negative at u = 0 is a halt: even
    the least sliding friction, F_s, would turn the base round (slid = False)."""
    s1, s2 = ramp(F0, F_mid, F_end, tau)
    u_mid = first_guess(d, F_mid, Am + B1m * s1 + B2m * s2, F_d, F_s, vs, dl)
    u_end = first_guess(d, F_end, Ae + B1e * s1 + B2e * s2, F_d, F_s, vs, dl)
    if halting == 1:
        F_end, u_end = d * F_s, 0.0
    H_mid, H_end = 0.0, 0.0
    for _ in range(NEWTON_ITERATIONS):
        F_mid, kF_mid, v_mid, kv_mid = rising_law(d, u_mid, F_d, F_s, vs, dl)
        kF_end, v_end, kv_end = 0.0, 0.0, 0.0
        if halting == 0:
            F_end, kF_end, v_end, kv_end = rising_law(d, u_end, F_d, F_s, vs, dl)
        s1, s2 = ramp(F0, F_mid, F_end, tau)
        H_mid = Am + B1m * s1 + B2m * s2 - v_mid
        H_end = Ae + B1e * s1 + B2e * s2 - v_end
        # converged when the speeds' misfit is what a force error of 1e-13 F_N would make
        misfit = ti.abs(H_mid / jm_m)
        if halting == 0:
            misfit += ti.abs(H_end / je_e)
        if misfit < 1e-13 * F_N:
            break
        J11, J12 = jm_m * kF_mid - kv_mid, jm_e * kF_end
        du_mid, du_end = H_mid / J11, 0.0
        if halting == 0:
            J21, J22 = je_m * kF_mid, je_e * kF_end - kv_end
            det = J11 * J22 - J12 * J21
            du_mid, du_end = (H_mid * J22 - H_end * J12) / det, (J11 * H_end - J21 * H_mid) / det
        new_mid, new_end = ti.max(u_mid - du_mid, 0.0), ti.max(u_end - du_end, 0.0)
        # a point held at rest by its bound while its speed stays negative: a halt
        halted = ((u_mid == 0.0 and new_mid == 0.0 and d * H_mid < 0.0)
                  or (halting == 0 and u_end == 0.0 and new_end == 0.0 and d * H_end < 0.0))
        u_mid, u_end = new_mid, new_end
        if halted:
            break
    past = (u_mid == 0.0 and d * H_mid < 0.0) or (halting == 0 and u_end == 0.0 and d * H_end < 0.0)
    return F_mid, F_end, not past


@ti.func
def first_guess(d: ti.f64, F: ti.f64, v: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64,
                dl: ti.f64) -> ti.f64:
    """The law's variable u of a collocation point from the guessed force F there and the
    speed v it would give: read off the force where the law still rises (the speed is then
    small, and its guess poor), off the speed where the law is nearly flat at F_d (the force
    then says little about the speed)."""
    e, p = rising_powers(dl)
    rise = (F_d - d * F) / (F_d - F_s)  # exp(-u^e)
    u = ti.pow(ti.max(d * v, 0.0) / vs, 1.0 / p)
    if rise > 0.1:
        u = ti.pow(-ti.log(ti.min(rise, 1.0)), 1.0 / e)
    return u


@ti.func
def stribeck_ramp(nm: ti.template(), pend: ti.template(), cv_c: ti.template(),
                  beta_c: ti.template(), betag_c: ti.template(), fac_mid, fac_end, y0, p0: ti.f64,
                  vb0: ti.f64, F0: ti.f64, a0: ti.f64, sa: ti.f64, tau: ti.f64, m_t: ti.f64,
                  d: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64, F_N: ti.f64,
                  halting: ti.i32, dF_guess: ti.f64):
    """(s1, s2, slid): the collocated friction ramp over a slip segment of length tau, from
    a first guess of slope dF_guess. slid is False when the base would halt inside the
    segment (an event for the caller). With halting = 1 the segment ends at the halt:
    F(tau) = d F_s. Under a rising law (F_s < F_d) Newton runs in the law's variable instead
    (rising_collocation)."""
    Am, B1m, B2m = speed_affine(nm, pend, fac_mid, cv_c, beta_c, betag_c, y0, p0, vb0, F0, a0, sa,
                                0.5 * tau, m_t)
    Ae, B1e, B2e = speed_affine(nm, pend, fac_end, cv_c, beta_c, betag_c, y0, p0, vb0, F0, a0, sa,
                                tau, m_t)
    # d(speed)/d(F_mid), d(speed)/d(F_end) through (s1, s2)
    jm_m, jm_e = (4.0 * B1m - 4.0 * B2m / tau) / tau, (-B1m + 2.0 * B2m / tau) / tau
    je_m, je_e = (4.0 * B1e - 4.0 * B2e / tau) / tau, (-B1e + 2.0 * B2e / tau) / tau
    F_mid, F_end = F0 + 0.5 * dF_guess * tau, F0 + dF_guess * tau
    slid = True
    if F_s < F_d:  # Constantinou's law: friction rises with speed from F_s at rest
        F_mid, F_end, slid = rising_collocation(Am, B1m, B2m, Ae, B1e, B2e, jm_m, jm_e, je_m, je_e,
                                                F0, F_mid, F_end, tau, d, F_d, F_s, vs, dl, F_N,
                                                halting)
    else:
        if halting == 1:
            F_end = d * F_s
        for _ in range(NEWTON_ITERATIONS):
            s1, s2 = ramp(F0, F_mid, F_end, tau)
            v_mid = Am + B1m * s1 + B2m * s2
            v_end = Ae + B1e * s1 + B2e * s2
            if d * v_mid <= 0.0 or (halting == 0 and d * v_end <= 0.0):
                slid = False
                if halting == 1:
                    F_mid = d * F_s  # past the halt: the law's limit at v -> 0
                break
            law_mid, k_mid = stribeck_force(d, v_mid, F_d, F_s, vs, dl)
            R_mid = F_mid - law_mid
            J11 = 1.0 - k_mid * jm_m
            if halting == 1:
                F_mid -= R_mid / J11
                if ti.abs(R_mid) < 1e-13 * F_N:
                    break
            else:
                law_end, k_end = stribeck_force(d, v_end, F_d, F_s, vs, dl)
                R_end = F_end - law_end
                J12, J21, J22 = -k_mid * jm_e, -k_end * je_m, 1.0 - k_end * je_e
                det = J11 * J22 - J12 * J21
                F_mid -= (R_mid * J22 - R_end * J12) / det
                F_end -= (J11 * R_end - J21 * R_mid) / det
                if ti.abs(R_mid) + ti.abs(R_end) < 1e-13 * F_N:
                    break
    s1, s2 = ramp(F0, F_mid, F_end, tau)
    return s1, s2, slid
