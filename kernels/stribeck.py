"""FM3 sliding: the friction force depends on the base speed (eq. 3), so a slip segment is not
linear. Over a segment the force is taken as a quadratic in time, F0 + s1 t + s2 t^2, fixed by
collocation: at the segment's middle and end it equals the Stribeck law of the base speed
there (a Lobatto IIIA-type rule, fourth order). Everything else stays in closed form: the base
speed at any t is affine in (s1, s2), so the collocation is a 2 x 2 Newton solve on scalars.
A slip that halts at the segment's end has F = d F_s there (the law at v -> 0) and only the
middle value is solved for. Under a rising law (Constantinou's, F_s < F_d) the unknowns are
the log speed at the two points instead of the forces (`rising_collocation`).
"""
import taichi as ti

from .friction import stribeck_force
from .propagate import accurate_factors, cmul, doubled_factors

NEWTON_ITERATIONS = 12
# the decaying law's collocation stops once the residual is below COLLOCATION_TOL F_N, after
# taking the step it gives: Newton converges quadratically, so that step leaves a residual
# of order (1e-8)^2 F_N (the bench's peaks moved by 5e-14 at most against a stop at 1e-13 F_N,
# and the ramps took 2.29 Newton iterates each instead of 2.83)
COLLOCATION_TOL = 1e-8
# and, at delta = 1, once the residual its last step leaves (step_residual, by the law's
# curvature) is below SETTLED_TOL F_N, taking that out by one more step on the same Jacobian:
# the ramps come within 3e-13 F_N of the law instead of round-off, and the bench's ramps took
# 1.62 evaluations of the law at both points each instead of 2.37 (FM3 +7.5 % [4.8, 10.4];
# the bench's peaks 1.7e-11 apart, the same transitions). At 1e-8 F_N the same speed and
# 5e-12 F_N; at 1e-10 F_N (without the correction) +1 %
SETTLED_TOL = 1e-9
RISING_ITERATIONS = 24  # a rising law's collocation (rising_collocation)


@ti.func
def ramp(F0: ti.f64, F_mid: ti.f64, F_end: ti.f64, inv_tau: ti.f64):
    """(s1, s2) of the quadratic through F0, F_mid at tau / 2 and F_end at tau (inv_tau =
    1 / tau: the collocation's Newton iterates call it with one tau, and a division costs
    them as much as the rest of the ramp)."""
    return ((4.0 * F_mid - 3.0 * F0 - F_end) * inv_tau,
            2.0 * (F0 - 2.0 * F_mid + F_end) * (inv_tau * inv_tau))


@ti.func
def speed_rows(nm: ti.template(), pend: ti.template(), fac, cv_c: ti.template(), beta_c: ti.template(),
               betag_c: ti.template()):
    """The base speed's coefficients after a slip of the factors' length t (kernels/modal.py:
    cv, the base speed's row of V), as an (nm + 3, 2) matrix: the rows r_k = cv_k e^(lam_k t)
    of the modal start (2 Re(r . y0)), then (c_F, c_a), (c_s, 0) and (p1, p2): the start's
    force F0 through E1, a pendulum's ground a0 and its slope sa through beta_g E1 and E2, and
    the ramp's s1 and s2 through E2 and 2 E3. They depend on t alone: FM3's slip grid keeps
    them per level (kernels/engine.py)."""
    rows = ti.Matrix.zero(ti.f64, nm + 3, 2)
    for k in range(nm):
        r = cmul(cv_c[k, 0], cv_c[k, 1], fac[k, 0], fac[k, 1])
        rows[k, 0], rows[k, 1] = r[0], r[1]
        cb = cmul(cv_c[k, 0], cv_c[k, 1], beta_c[k, 0], beta_c[k, 1])
        rows[nm, 0] += 2.0 * (cb[0] * fac[k, 2] - cb[1] * fac[k, 3])
        rows[nm + 2, 0] += 2.0 * (cb[0] * fac[k, 4] - cb[1] * fac[k, 5])
        rows[nm + 2, 1] += 4.0 * (cb[0] * fac[k, 6] - cb[1] * fac[k, 7])
        if ti.static(pend):
            cg = cmul(cv_c[k, 0], cv_c[k, 1], betag_c[k, 0], betag_c[k, 1])
            rows[nm, 1] += 2.0 * (cg[0] * fac[k, 2] - cg[1] * fac[k, 3])
            rows[nm + 1, 0] += 2.0 * (cg[0] * fac[k, 4] - cg[1] * fac[k, 5])
    return rows


@ti.func
def collocation_rows(nm: ti.template(), pend: ti.template(), lam_c: ti.template(), tau: ti.f64,
                     cv_c: ti.template(), beta_c: ti.template(), betag_c: ti.template()):
    """(fac, rows_mid, rows_end) of a slip segment tau long, computed fresh (off FM3's slip
    grid): the factors over it (accurate_factors), and speed_rows at its middle and end. The
    factors over tau come from those over tau / 2 (doubled_factors), not from an exp, cos and
    sin of their own per mode (FM3 +3.2 %: a halt's every Newton step takes them)."""
    half = accurate_factors(nm, lam_c, 0.5 * tau)
    fac = doubled_factors(nm, half, 0.5 * tau)
    return (fac, speed_rows(nm, pend, half, cv_c, beta_c, betag_c),
            speed_rows(nm, pend, fac, cv_c, beta_c, betag_c))


@ti.func
def speed_affine(nm: ti.template(), pend: ti.template(), rows, y0, p0: ti.f64, vb0: ti.f64,
                 F0: ti.f64, a0: ti.f64, sa: ti.f64, t: ti.f64, m_t: ti.f64):
    """The base speed after t of slip as A + B1 s1 + B2 s2 (rows: speed_rows at t): on a
    flat slider from the momentum balance (kernels/phases.py), p0 = (M_f r)^T u' at the
    start, p the floors' momentum at t; on a pendulum read off the modal state."""
    p = rows[nm, 0] * F0
    if ti.static(pend):
        p += rows[nm, 1] * a0 + rows[nm + 1, 0] * sa
    for k in range(nm):
        p += 2.0 * (rows[k, 0] * y0[k, 0] - rows[k, 1] * y0[k, 1])
    A, B1, B2 = p, rows[nm + 2, 0], rows[nm + 2, 1]
    if ti.static(not pend):
        inv_mt = 1.0 / m_t
        A = vb0 - (p - p0 + F0 * t) * inv_mt - (a0 * t + 0.5 * sa * t * t)
        B1, B2 = -(B1 + 0.5 * t * t) * inv_mt, -(B2 + t ** 3 * (1.0 / 3.0)) * inv_mt
    return A, B1, B2


# the rising law's collocation variable, the log speed w = ln(|v| / v_s), goes no lower than
# where the law is F_s to 1e-17 of F_d - F_s and the speed 1e-17 of v_s (rising_floor)
RISING_FLOOR = -40.0
# past its root a point's Newton step is taken in the log speed only while its affine speed is
# at least this fraction of the law's (speed_row): far below, the log's slope near the affine
# speed's zero makes its steps vanish, and they read as converged (FM3 at delta 0.1 on the
# paper's building, random friction: 71 of 1 000 runs gave up on a segment, now none)
LOG_FORM_RATIO = 0.5


@ti.func
def rising_law(d: ti.f64, w: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64):
    """Constantinou's law (F_s < F_d) in the log speed w = ln(|v| / v_s): the force F, its
    slope dF/dw (times d) and the speed |v|. In w the law is a smooth step of width ~1 / delta
    and the speed an exponential: no kink at rest, and no slope that is infinite there."""
    ud = ti.exp(dl * w)  # (|v| / v_s)^delta
    rise = (F_d - F_s) * ti.exp(-ud)
    return d * (F_d - rise), rise * ud * dl, vs * ti.exp(w)


@ti.func
def rising_floor(dl: ti.f64) -> ti.f64:
    """The lowest log speed the collocation takes: the law is F_s there (RISING_FLOOR)."""
    return RISING_FLOOR / ti.min(dl, 1.0)


@ti.func
def rising_collocation(Am: ti.f64, B1m: ti.f64, B2m: ti.f64, Ae: ti.f64, B1e: ti.f64, B2e: ti.f64,
                       jm_m: ti.f64, jm_e: ti.f64, je_m: ti.f64, je_e: ti.f64, F0: ti.f64,
                       F_mid: ti.f64, F_end: ti.f64, tau: ti.f64, d: ti.f64, F_d: ti.f64, F_s: ti.f64,
                       vs: ti.f64, dl: ti.f64, F_N: ti.f64, halting: ti.i32):
    """(F_mid, F_end, slid) under Constantinou's law from first guesses of the forces: Newton
    in the log speeds w of the two collocation points (rising_law), each point's residual
    its affine speed against the law's (speed_row). In the law's own variable
    (|v| / v_s)^delta the speed is its 1 / delta-th power, and a step from below overshot by
    orders of magnitude and crept back by a factor 1 - delta an iterate: at delta 0.02 it
    had not converged after 12 iterates (a rigid block under El Centro was 5.5e-3 off the
    reference solver). Converged when the speeds' misfit is what a force error of 1e-13 F_N
    would make, or when the steps in w fall below 1e-9 (round-off: a creep of 1e-18 m/s is
    below what the affine speed resolves, and the misfit there stays near 1e-13). A point at
    the floor (rising_floor, friction F_s) whose speed stays wrong-signed is a halt: even the
    least sliding friction would turn the base round (slid = False)."""
    floor = rising_floor(dl)
    inv_tau = 1.0 / tau
    s1, s2 = ramp(F0, F_mid, F_end, inv_tau)
    w_mid = first_guess(d, F_mid, Am + B1m * s1 + B2m * s2, F_d, F_s, vs, dl)
    w_end = first_guess(d, F_end, Ae + B1e * s1 + B2e * s2, F_d, F_s, vs, dl)
    if halting == 1:
        F_end = d * F_s
    past = False
    for _ in range(RISING_ITERATIONS):
        F_mid, G_mid, V_mid = rising_law(d, w_mid, F_d, F_s, vs, dl)
        G_end, V_end = 0.0, 0.0
        if halting == 0:
            F_end, G_end, V_end = rising_law(d, w_end, F_d, F_s, vs, dl)
        s1, s2 = ramp(F0, F_mid, F_end, inv_tau)
        # the speeds in the sliding direction: affine (A) and the law's (V)
        A_mid = d * (Am + B1m * s1 + B2m * s2)
        A_end = d * (Ae + B1e * s1 + B2e * s2)
        misfit = ti.abs((A_mid - V_mid) / jm_m)
        if halting == 0:
            misfit += ti.abs((A_end - V_end) / je_e)
        if misfit < 1e-13 * F_N:
            break
        J11, J12, R_mid = speed_row(A_mid, V_mid, w_mid, vs, jm_m * G_mid, jm_e * G_end)
        dw_mid, dw_end = R_mid / J11, 0.0
        if halting == 0:
            J22, J21, R_end = speed_row(A_end, V_end, w_end, vs, je_e * G_end, je_m * G_mid)
            det = J11 * J22 - J12 * J21
            dw_mid, dw_end = (R_mid * J22 - R_end * J12) / det, (J11 * R_end - J21 * R_mid) / det
        new_mid, new_end = ti.max(w_mid - dw_mid, floor), ti.max(w_end - dw_end, floor)
        # a point held at the floor (friction F_s) while its speed stays wrong-signed: a halt
        past = ((w_mid == floor and new_mid == floor and A_mid < V_mid)
                or (halting == 0 and w_end == floor and new_end == floor and A_end < V_end))
        # converged too where Newton's steps fall below 1e-9 of the speeds (round-off), but
        # not on the way to where a wrong-signed speed turns (speed_row)
        still = (ti.abs(dw_mid) + ti.abs(dw_end) < 1e-9 and A_mid > 0.0
                 and (halting == 1 or A_end > 0.0))
        w_mid, w_end = new_mid, new_end
        if past or still:
            break
    return F_mid, F_end, not past


@ti.func
def speed_row(A: ti.f64, V: ti.f64, w: ti.f64, vs: ti.f64, A_own: ti.f64, A_other: ti.f64):
    """One collocation point's Newton row in the log speeds (diagonal, off-diagonal,
    residual): A its affine speed in the sliding direction, V the law's speed at its log
    speed w, A_own and A_other dA/dw of its own and of the other point's log speed. Three
    forms of one root, each where Newton is safe:
    - ln(A / V), where the law is flat against the speed (|dA/dw| <= A) or the point lies
      past its root, not far (LOG_FORM_RATIO V <= A <= V): a step of at most ln(A / V), and
      from past the root none beyond it; from far past it (a creep's end point an iterate
      took near A = 0) the log's steps, ln(A / V) A / |dA/dw|, vanish while A stays near 0;
    - A - V before the root where the law is steep, and far past it: the log has its pole
      at A = 0 just past the root when the creep is slow, and Newton in the log overshot
      into it (20 to 400 iterates at delta 0.05 to 0.01); in the speed itself a step is
      shorter than 1;
    - A, where the speed is wrong-signed (friction too high): to where it turns; in A - V
      a point high on the law crept down by 1 an iterate (150 iterates at delta 0.02)."""
    J_own, J_other, R = A_own - V, A_other, A - V
    if A <= 0.0:
        J_own, J_other, R = ti.min(A_own, -1e-300), A_other, A
    elif (A <= V and A >= LOG_FORM_RATIO * V) or -A_own <= A:
        J_own, J_other, R = A_own / A - 1.0, A_other / A, ti.log(A / vs) - w
    return J_own, J_other, R


@ti.func
def first_guess(d: ti.f64, F: ti.f64, v: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64,
                dl: ti.f64) -> ti.f64:
    """The log speed w of a collocation point (rising_law) from the guessed force F there and
    the speed v it would give: read off the force where the law still rises (the speed is
    then small, and its guess poor), off the speed where the law is nearly flat at F_d (the
    force then says little about the speed); never below the floor."""
    rise = (F_d - d * F) / (F_d - F_s)  # exp(-(|v| / v_s)^delta)
    w = ti.log(ti.max(d * v, 1e-300) / vs)
    if rise > 0.1:
        w = ti.log(ti.max(-ti.log(ti.min(rise, 1.0)), 1e-300)) / dl
    return ti.max(w, rising_floor(dl))


@ti.func
def step_residual(d: ti.f64, v: ti.f64, dv: ti.f64, k: ti.f64, vs: ti.f64, dl: ti.f64):
    """(known, R): the decaying law's collocation residual F - L(v) at a point after a Newton
    step that lowered its speed by dv, from the law's curvature: the residual is affine in the
    forces but for L, so the step leaves L''(v) dv^2 / 2 of it to second order, and at
    delta = 1 L'' = -d (dF/dv) / v_s (the third order adds a fraction |dv| / (3 v_s)).
    Known only at delta = 1 and where the speed keeps the sliding direction's sign across the
    step (the law has its kink at rest)."""
    known = dl == 1.0 and d * v > 0.0 and d * (v - dv) > 0.0
    return known, 0.5 * d * k * dv * dv / vs


@ti.func
def stribeck_ramp(nm: ti.template(), pend: ti.template(), rising: ti.template(), rows_mid, rows_end,
                  y0, p0: ti.f64, vb0: ti.f64, F0: ti.f64, a0: ti.f64, sa: ti.f64, tau: ti.f64, m_t: ti.f64,
                  d: ti.f64, F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64, F_N: ti.f64,
                  halting: ti.i32, dF_guess: ti.f64):
    """(s1, s2, slid, v_end): the collocated friction ramp over a slip segment of length tau,
    from a first guess of slope dF_guess, and the base speed it gives at the end. slid is
    False when the base would halt inside the segment (an event for the caller): when the
    converged ramp's speed at the middle or the end is wrong-signed, never on an iterate's:
    a first guess that overshoots F_s (the slope of a fast deceleration carried into a slow
    one) turns the speed of a slip that slides on past the segment's end. With
    halting = 1 the segment ends at the halt: F(tau) = d F_s. Under a rising law (F_s < F_d:
    the template rising, the kernel's friction family) Newton runs in the law's variable
    instead (rising_collocation). rows_mid, rows_end: speed_rows at tau / 2 and tau."""
    Am, B1m, B2m = speed_affine(nm, pend, rows_mid, y0, p0, vb0, F0, a0, sa, 0.5 * tau, m_t)
    Ae, B1e, B2e = speed_affine(nm, pend, rows_end, y0, p0, vb0, F0, a0, sa, tau, m_t)
    # d(speed)/d(F_mid), d(speed)/d(F_end) through (s1, s2)
    inv_tau = 1.0 / tau
    jm_m, jm_e = (4.0 * B1m - 4.0 * B2m * inv_tau) * inv_tau, (-B1m + 2.0 * B2m * inv_tau) * inv_tau
    je_m, je_e = (4.0 * B1e - 4.0 * B2e * inv_tau) * inv_tau, (-B1e + 2.0 * B2e * inv_tau) * inv_tau
    F_mid, F_end = F0 + 0.5 * dF_guess * tau, F0 + dF_guess * tau
    slid = True
    if ti.static(rising):  # Constantinou's law (F_s < F_d): friction rises with speed from F_s at rest
        F_mid, F_end, slid = rising_collocation(Am, B1m, B2m, Ae, B1e, B2e, jm_m, jm_e, je_m, je_e,
                                                F0, F_mid, F_end, tau, d, F_d, F_s, vs, dl, F_N,
                                                halting)
    else:
        if halting == 1:
            F_end = d * F_s
        for _ in range(NEWTON_ITERATIONS):
            s1, s2 = ramp(F0, F_mid, F_end, inv_tau)
            v_mid = Am + B1m * s1 + B2m * s2
            v_end = Ae + B1e * s1 + B2e * s2
            # a wrong-signed speed takes the law at rest (d F_s): an iterate's speed says
            # nothing of the halt, only the converged ramp's does (below)
            law_mid, k_mid = stribeck_force(d, ti.max(d * v_mid, 0.0), F_d, F_s, vs, dl)
            R_mid = F_mid - law_mid
            J11 = 1.0 - k_mid * jm_m
            if halting == 1:
                inv_J11 = 1.0 / J11
                dF_mid = R_mid * inv_J11
                F_mid -= dF_mid
                if ti.abs(R_mid) < COLLOCATION_TOL * F_N:
                    break
                known, left = step_residual(d, v_mid, jm_m * dF_mid, k_mid, vs, dl)
                if known and ti.abs(left) < SETTLED_TOL * F_N:
                    F_mid -= left * inv_J11  # that residual taken out on this step's slope
                    break
            else:
                law_end, k_end = stribeck_force(d, ti.max(d * v_end, 0.0), F_d, F_s, vs, dl)
                R_end = F_end - law_end
                J12, J21, J22 = -k_mid * jm_e, -k_end * je_m, 1.0 - k_end * je_e
                inv_det = 1.0 / (J11 * J22 - J12 * J21)
                dF_mid = (R_mid * J22 - R_end * J12) * inv_det
                dF_end = (J11 * R_end - J21 * R_mid) * inv_det
                F_mid -= dF_mid
                F_end -= dF_end
                if ti.abs(R_mid) + ti.abs(R_end) < COLLOCATION_TOL * F_N:
                    break
                known_m, left_m = step_residual(d, v_mid, jm_m * dF_mid + jm_e * dF_end, k_mid, vs, dl)
                known_e, left_e = step_residual(d, v_end, je_m * dF_mid + je_e * dF_end, k_end, vs, dl)
                if known_m and known_e and ti.abs(left_m) + ti.abs(left_e) < SETTLED_TOL * F_N:
                    # that residual taken out by one more step on this step's Jacobian
                    F_mid -= (left_m * J22 - left_e * J12) * inv_det
                    F_end -= (J11 * left_e - J21 * left_m) * inv_det
                    break
    s1, s2 = ramp(F0, F_mid, F_end, inv_tau)
    v_end = Ae + B1e * s1 + B2e * s2
    if ti.static(not rising):
        if halting == 0:
            slid = d * (Am + B1m * s1 + B2m * s2) > 0.0 and d * v_end > 0.0
    return s1, s2, slid, v_end
