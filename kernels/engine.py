"""The batched stick-slip kernel: one Taichi thread per simulation, f64.

Each record interval (ground acceleration linear in time) is split into equal segments,
`substeps[r]` of them on record r (kernels/batch.py picks them: 0.02 s at most by default).
A segment is propagated in closed form in the current phase (kernels/propagate.py);
if the phase ends inside it (breakaway in stick, the base velocity back to zero in slip) the
event is located to 1e-11 s (kernels/phases.py), the state is taken there, the next phase
decided, and the rest of the segment is run from the located state.

Under FM3 the friction force over a slip segment is a collocated quadratic in time
(kernels/stribeck.py), on slip segments of `rec_split[r]` to a segment (0.01 s at most by
default), halved where the Stribeck law is stiff (low speed), each of h_s / 2^m starting on a
multiple of its length (SLIP_LEVELS); under FM1/FM2 it is constant and the whole response is
exact.
Peaks: the running maximum of each response at every segment end; where the cubic Hermite
interpolant of its values and rates at the ends has an extremum that may raise it, the
segment is kept and, after the run, Newton steps on the exact (closed-form) response find
that extremum (refine_kernel). Energies are integrated per
segment with the endpoint-corrected trapezoid rule (fourth order).

One launch runs buildings of one storey count and one isolator (the templates n, nm and
pend: a flat slider, pend = 0, or a friction pendulum, pend = 1, kernels/modal.py) under one
family of friction laws (the template family, kernels/friction.py: COULOMB, DECAYING or
RISING); each simulation names its building (`building[i]`, an index into the systems'
leading axis). FM3's slip segments take most of the loop's code: compiled into the Coulomb
models' kernel (a run-time branch) they cost FM1 and FM2 13-14 % of their speed and the
fixed-base building 17 %; a rising law's collocation and creep take a third of the FM3
kernel's compile time (kernels/batch.py launches each family on its own).
"""
import math

import taichi as ti

from . import frontend
from .frontend import unrolled
from .friction import COULOMB, DECAYING, FM3, RISING, breakaway_force, sliding_force, stribeck_force
from .modal import SLIP, STICK
from .phases import (advance, event_g, floor_moment, floor_momentum, holding_force, input_rate, jerk,
                     largest_rate, locate_event, phase_signal, phase_signal_curvature, rates)
from .propagate import (accurate_factors, hermite_critical_points, hermite_curvature, hermite_extremum,
                        hermite_reach, hermite_value, load_phase, modal, modal_factors)
from .stribeck import collocation_rows, speed_rows, stribeck_ramp

OUTPUTS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max", "base_disp_residual",
           "slip_time", "transitions", "reversals", "energy_error", "energy_input", "anomalies")
HISTORY = ("time", "ground_acc", "base_disp", "base_vel", "friction", "phase")  # + floors
MAX_EVENTS_PER_SEGMENT = 32
TIME_EPS = 1e-14  # s: a rest of a segment shorter than this is round-off, not time
GRAZE = 1e-3  # an interior extremum of the phase signal this close to its threshold is checked
GRAZE_VARIATION = 0.05  # and this close against its variation over the segment (tau |rate|)
GRAZE_STEPS = 8  # secant steps to the true extremum of a graze's phase signal (most take 3 or 4)
GRAZE_TIME = 1e-10  # s: and the step at which it is there
STIFFNESS_TAU = 0.25  # FM3: largest |dF/dv| tau / m_b of a slip segment
MIN_FRACTION = 1.0 / 64.0  # FM3: the shortest slip segment, as a fraction of a full one
# a rising law with delta < 1 starts each slip with friction rising as t^(2 delta): the
# quadratic ramp needs far shorter segments there (El Centro, delta = 0.3: 1.8e-4 off at 1/64)
RISING_MIN_FRACTION = 1.0 / 4096.0
# and as the base speeds up from there (or slows to a halt) friction follows |v|^delta, which a
# quadratic in time follows only while the speed changes little over the segment: a rising
# law's slip segments (delta < 1) are halved until |ub''| tau <= RISING_SPEED_CHANGE |ub'|
# at the start, and then until the speed the ramp gives at the end is within that fraction of
# the start's. Without the first a reversal on a rigid block (El Centro, delta 0.3) left the
# base speed 3e-4 m/s off and its peak 3.0e-3 off the reference solver; with it 8.7e-7 (1.8e-8
# at 0.5). Without the second the one-storey building of 0.5 s (delta 0.01) was 2.1e-4 off
RISING_SPEED_CHANGE = 0.2
# FM3's slip segments are h_s / 2^m, each on a multiple of its length (a dyadic grid), so
# that their factors are computed once per simulation; m goes from 0 to the level of the
# shortest, per friction family (the Coulomb models have no slip grid)
SLIP_LEVELS = {COULOMB: 0, DECAYING: round(-math.log2(MIN_FRACTION)),
               RISING: round(-math.log2(RISING_MIN_FRACTION))}
REST_SPEED = 1e-9  # FM3: speeds below this fraction of v_s count as rest in `stiffness`
CREEP_ROUNDOFF = 1e-13  # a rising law's slip: base speeds below this relative size are round-off
CREEP_DRIFT = 1e-8  # a creep this slow moves the base 1e-8 of (F_s / m_t) h_s^2 a segment (holding_limit)
# an extremum of the cubic Hermite interpolant over a segment of PEAK_SEGMENT = 0.02 s is
# within 1.5e-3 of the true one, and the error goes as the segment's length to the fourth
# power (the interpolant's remainder, tau^4 q'''' / 384): 1.0e-4 at 0.01 s, 6.4e-6 at 0.005 s
# (the rows the engine keeps on 500 of the bench's FM1 cases at 1, 2 and 4 segments a step,
# each searched alone). So a segment's margin is PEAK_MARGIN (tau / PEAK_SEGMENT)^4, about
# three times those errors, and no less than PEAK_MARGIN_FLOOR: on the shortest pieces (a few
# microseconds, after events) the interpolant's extremum is off by its round-off, 1.2e-16,
# more than the fourth power gives there (2e-17 at 5e-6 s); pieces under 2 ms were within
# 8.5e-10, inside the fourth power's margin. With 5e-3 at every length, FM3's slip segments (0.01 s
# and shorter) kept rows until CANDIDATES were full: 4 of 1 000 random rising-law runs at
# delta 0.05 on the paper's building (README, Engine)
PEAK_MARGIN = 5e-3
PEAK_SEGMENT = 0.02
PEAK_MARGIN_FLOOR = 5e-7
PEAK_NEWTON_STEPS = 3  # at most, on a peak inside a segment
PEAK_RTOL = 1e-10  # a peak inside a segment: relative error left by its search
# the segments whose interpolant may raise a peak are kept, their start state in a row each,
# and searched after the run (refine_kernel): inlined in the main loop, the search cost the
# fixed-base building a fifth of its speed though it ran in one segment of 30. Rows: the
# response, the interpolant's extremum (value, time), the segment's length and phase, then
# ub, vb, F, s1, s2, a0, sa, the modal state y (re, im) and the physical state x
CANDIDATES = 32  # rows per simulation; when full, the rows that cannot raise a peak are dropped
CANDIDATE_HEAD = 12


def candidate_width(n: int, nm: int) -> int:
    return CANDIDATE_HEAD + 2 * nm + 2 * n


@ti.func
def powers(n: ti.template(), floor: ti.template(), bi: ti.i32, C: ti.template(), m_t: ti.f64,
           phase: ti.i32, x, acc, ab: ti.f64, ag: ti.f64, sag: ti.f64, vb: ti.f64, F: ti.f64,
           dF: ti.f64):
    """Input, viscous and friction power and their time derivatives (for the corrected
    trapezoid rule). Relative-motion energy: input = -ug'' (m_t ub' + (M_f r)^T u')."""
    P_d, dP_d = 0.0, 0.0
    for i in range(n):
        # through (C u')_i, C symmetric: P_d = u'^T C u', its rate 2 u''^T C u'. Summed
        # term by term (one chain of n^2 products each) the energy balance cost the
        # fixed-base building a tenth of its speed
        Cv = 0.0
        for j in unrolled(n, n):
            Cv += C[i, j] * x[n + j]
        P_d += x[n + i] * Cv
        dP_d += 2.0 * acc[i] * Cv
    mom = m_t * vb + floor_momentum(n, floor, bi, x)
    dmom = m_t * ab + floor_moment(n, floor, bi, acc)
    P_f, dP_f = 0.0, 0.0
    if phase == SLIP:
        P_f, dP_f = F * vb, dF * vb + F * ab
    return ti.Vector([-ag * mom, P_d, P_f]), ti.Vector([-(sag * mom + ag * dmom), dP_d, dP_f]), mom, dmom


@ti.func
def kinetic_strain(n: ti.template(), pend: ti.template(), floor: ti.template(), K: ti.template(),
                   bi: ti.i32, m_b: ti.f64, k_p: ti.f64, x, ub: ti.f64, vb: ti.f64):
    """Kinetic energy (relative to the ground) and strain energy of building bi, the
    pendulum's restoring spring k_p ub^2 / 2 among it."""
    E = 0.5 * m_b * vb * vb
    for i in range(n):
        E += 0.5 * floor[bi, 0, i] * (vb + x[n + i]) ** 2
        for j in range(n):
            E += 0.5 * x[i] * K[bi, i, j] * x[j]
    if ti.static(pend):
        E += 0.5 * k_p * ub * ub
    return E


@ti.func
def responses(n: ti.template(), top_row: ti.template(), x, acc, ub: ti.f64, vb: ti.f64):
    """The tracked responses and their rates: base displacement, top floor displacement
    (rel. base), top floor absolute acceleration (= -(M^-1 (K u + C u'))_N in either phase),
    and the drift of every storey."""
    q = ti.Vector.zero(ti.f64, n + 3)
    dq = ti.Vector.zero(ti.f64, n + 3)
    q[0], dq[0] = ub, vb
    q[1], dq[1] = x[n - 1], x[2 * n - 1]
    for j in unrolled(n, n):
        q[2] += top_row[j] * x[j] + top_row[n + j] * x[n + j]
        dq[2] += top_row[j] * x[n + j] + top_row[n + j] * acc[j]
    q[3], dq[3] = x[0], x[n]
    for i in unrolled(n, 1, n):
        q[3 + i], dq[3 + i] = x[i] - x[i - 1], x[n + i] - x[n + i - 1]
    return q, dq


@ti.func
def may_peak_inside(peak: ti.f64, q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """Whether a response may peak inside a segment above its running max (raised to the
    segment's end values), a cheap test: an extremum of q between ends of opposite rates stays
    within about max(|q0|, |q1|) + (4/27) tau (|dq0| + |dq1|), so most segments cannot raise
    the peak, nor can one whose extremum could raise it by less than the search's own
    PEAK_RTOL (creeps and holds under a rising law: without this rule 5 of 100 runs at delta
    0.05 to 0.1 filled their CANDIDATES rows with such segments)."""
    bound = ti.max(ti.abs(q0), ti.abs(q1)) + hermite_reach(dq0, dq1, tau)
    return dq0 * dq1 < 0.0 and bound > (1.0 + PEAK_RTOL) * peak


@ti.func
def peak_margin(tau: ti.f64) -> ti.f64:
    """How far below the true extremum of a response over a segment of length tau its
    interpolant's may lie, relative to the peak: PEAK_MARGIN (tau / PEAK_SEGMENT)^4, no less
    than PEAK_MARGIN_FLOOR (at most 0.5: an interpolant that far off says nothing)."""
    r2 = (tau * (1.0 / PEAK_SEGMENT)) ** 2
    return ti.min(ti.max(PEAK_MARGIN * r2 * r2, PEAK_MARGIN_FLOOR), 0.5)


@ti.func
def cannot_raise(value: ti.f64, peak: ti.f64, tau: ti.f64) -> bool:
    """Whether the extremum `value` of an interpolant over a segment of length tau is its
    margin below a peak (peak_margin): the true extremum, closer than that, cannot raise it."""
    return ti.abs(value) < (1.0 - peak_margin(tau)) * peak


@ti.func
def interior_peak(peak: ti.f64, q0: ti.f64, dq0: ti.f64, q1: ti.f64, dq1: ti.f64, tau: ti.f64):
    """theta in (0, 1): where the cubic Hermite interpolant of q and its rate at the ends has
    an interior extremum that may raise the running max (-1: none; the exact response is then
    searched near it), and the interpolant's value there. Not where may_peak_inside says no,
    nor where the interpolant's extremum is its margin below the peak (cannot_raise: the
    interpolant is closer than that)."""
    theta, value = -1.0, 0.0
    if may_peak_inside(peak, q0, dq0, q1, dq1, tau):
        theta, value = hermite_extremum(q0, dq0, q1, dq1, tau)
        if cannot_raise(value, peak, tau):
            theta = -1.0
    return theta, value


@ti.func
def keep_candidate(n: ti.template(), nm: ti.template(), cand: ti.template(), i: ti.i32, e: ti.i32,
                   c: ti.i32, value: ti.f64, t_x: ti.f64, tau: ti.f64, phase: ti.i32, ub: ti.f64,
                   vb: ti.f64, F: ti.f64, s1: ti.f64, s2: ti.f64, a0: ti.f64, sa: ti.f64, y, x):
    """Row e of simulation i: a segment whose peak inside refine_kernel searches."""
    head = ti.Vector([ti.cast(c, ti.f64), value, t_x, tau, ti.cast(phase, ti.f64), ub, vb, F, s1, s2,
                      a0, sa])
    for f in ti.static(range(CANDIDATE_HEAD)):
        cand[i, e, f] = head[f]
    for k in unrolled(n, nm):
        cand[i, e, CANDIDATE_HEAD + 2 * k] = y[k, 0]
        cand[i, e, CANDIDATE_HEAD + 2 * k + 1] = y[k, 1]
    for j in unrolled(n, 2 * n):
        cand[i, e, CANDIDATE_HEAD + 2 * nm + j] = x[j]


@ti.func
def drop_candidates(cand: ti.template(), i: ti.i32, peak: ti.template(), count: ti.i32) -> ti.i32:
    """Simulation i's rows left once those whose interpolant's extremum has fallen its margin
    below its response's running peak are dropped (they cannot raise it)."""
    kept = 0
    for e in range(count):
        c = ti.cast(cand[i, e, 0], ti.i32)
        if not cannot_raise(cand[i, e, 1], peak[c], cand[i, e, 3]):
            for f in range(cand.shape[2]):
                cand[i, kept, f] = cand[i, e, f]
            kept += 1
    return kept


@ti.func
def curvature(n: ti.template(), pend: ti.template(), top_row: ti.template(), acc_c: ti.template(),
              k_p: ti.f64, phase: ti.i32, c: ti.i32, x, acc, ab: ti.f64, vb: ti.f64, sa: ti.f64,
              dF: ti.f64) -> ti.f64:
    """The second time derivative of tracked response c (in the order of `responses`); the top
    floor's absolute acceleration needs the floors' jerk (kernels/phases.py)."""
    ddq = ab
    if c == 1:
        ddq = acc[n - 1]
    elif c == 2:
        jk = jerk(n, acc_c, x, acc, input_rate(pend, k_p, phase, vb, sa, dF))
        ddq = 0.0
        for i in range(n):
            ddq += top_row[i] * acc[i] + top_row[n + i] * jk[i]
    elif c == 3:
        ddq = acc[0]
    elif c > 3:
        ddq = acc[c - 3] - acc[c - 4]
    return ddq


@ti.func
def stiffness(d: ti.f64, vb: ti.f64, ab: ti.f64, tau: ti.f64, F_d: ti.f64, F_s: ti.f64,
              vs: ti.f64, dl: ti.f64, v_calm: ti.f64, k0: ti.f64):
    """|dF/dv| tau of the Stribeck law over a slip segment: the larger of its values at the
    start speed and at the speed extrapolated to the segment's end (rest if it would halt).
    At rest the slope is the law's limit v -> 0 in the sliding direction ((F_s - F_d) / v_s
    at delta = 1), read just off zero: stribeck_force's slope at v = 0 exactly is 0, and a
    slip start's speed is 0 exactly, so its segment was halved or not by the sign of the
    round-off in the base acceleration. Above v_calm (calm_speed) at both, 0: the law is not
    stiff there. k0: |dF/dv| at the start speed, taken once a segment (-1: not yet), and
    returned with the stiffness: the halvings change only the end speed."""
    v_rest = d * REST_SPEED * vs
    v_end = vb + ab * tau
    if d * v_end < REST_SPEED * vs:
        v_end = v_rest
    v_start = vb
    if d * v_start < REST_SPEED * vs:
        v_start = v_rest
    stiff = 0.0
    if d * v_start <= v_calm or d * v_end <= v_calm:
        if k0 < 0.0:
            F0, dF0 = stribeck_force(d, v_start, F_d, F_s, vs, dl)
            k0 = ti.abs(dF0)
        F1, k1 = stribeck_force(d, v_end, F_d, F_s, vs, dl)
        stiff = ti.max(k0, ti.abs(k1)) * tau
    return stiff, k0


@ti.func
def calm_speed(F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64, m_b: ti.f64, h_s: ti.f64) -> ti.f64:
    """The speed above which the decaying law at delta = 1 cannot make a slip segment of h_s
    or shorter stiff (`stiffness`): there |dF/dv| tau <= (F_s - F_d) e^(-v / v_s) h_s / v_s,
    at most STIFFNESS_TAU m_b (a margin of 1 % for round-off). Most slip segments slide
    faster, and skip the law's two evaluations (exp and two divisions each). Infinite under
    other laws."""
    v = ti.math.inf
    if dl == 1.0 and F_s >= F_d:
        v = vs * ti.max(ti.log(ti.max(1.01 * (F_s - F_d) * h_s / (STIFFNESS_TAU * m_b * vs), 1e-300)), 0.0)
    return v


@ti.func
def creep_speed(vb: ti.f64, F: ti.f64, k_p: ti.f64, ub: ti.f64, p: ti.f64, a0: ti.f64, tau: ti.f64,
                m_t: ti.f64) -> ti.f64:
    """The round-off in the base speed after a slip segment of tau: its terms' size (start
    speed, the floors' momentum p, and what the base forces and the ground add over tau)
    times CREEP_ROUNDOFF. Under a rising law with delta < 1 the base creeps slower than this
    after a slow breakaway, so a speed this small of the wrong sign is not a halt."""
    size = ti.abs(vb) + ti.abs(p) / m_t + (ti.abs(a0) + (ti.abs(F) + k_p * ti.abs(ub)) / m_t) * tau
    return CREEP_ROUNDOFF * size


@ti.func
def holding_limit(fractional: ti.i32, F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64,
                  m_t: ti.f64, h_s: ti.f64):
    """(v_hold, F_hold): the largest force held in stick, F_hold, and the speed at which a
    slip from rest starts, v_hold. F_s and 0, except under a rising law with delta < 1, whose
    slope is infinite at rest: there v_hold is the creep speed CREEP_DRIFT (F_s / m_t) h_s and
    F_hold the law there. A creep that slow moves the base under 1e-8 of what friction moves
    it in a slip segment, so it is held instead, friction equal to the holding force, as in
    the creep; when the hold gives, the creep is at v_hold, friction at F_hold. Without the
    hold the base halted, slid on and halted again 4e-7 s later, 32 times a segment (a rigid
    block under El Centro, delta 0.2), and at delta 0.1 the light buildings gave anomalies;
    leaving it at rest with friction at F_s instead, a one-storey pendulum (T = 0.5 s, R = 2
    m) was 5.2e-5 off the reference solver at delta 0.1 (1.5e-7 from v_hold). F_hold is 1.3 %
    of F_d - F_s above F_s at delta 0.2 and 11 % at 0.1 (v_s = 0.1 m/s, h_s = 0.01 s)."""
    v_hold, F_hold = 0.0, F_s
    if fractional:
        v_hold = CREEP_DRIFT * F_s / m_t * h_s
        F_hold = F_d - (F_d - F_s) * ti.exp(-ti.pow(v_hold / vs, dl))
    return v_hold, F_hold


@ti.func
def ground_ramp(acc: ti.template(), off: ti.i32, k: ti.i32, sc: ti.f64, dt: ti.f64):
    """The scaled ground acceleration at record sample k and its slope to the next."""
    return sc * acc[off + k], sc * (acc[off + k + 1] - acc[off + k]) / dt


@ti.func
def next_segment(j: ti.i32, k: ti.i32, substeps: ti.i32):
    """(j, k) of the segment after the j-th of record step k."""
    j += 1
    if j == substeps:
        j, k = 0, k + 1
    return j, k


@ti.func
def graze_search(family: ti.template(), phase: ti.i32) -> bool:
    """Whether a segment's grazes are searched on the true signal (interior_approach, the
    segment loop): not in a rising law's slip, which keeps the interpolant's extremum checked
    at the true state there, where the rates at the ends differ in sign and within GRAZE:
    with the search its creeps, the base speed near zero for whole segments, found halts
    that broke away at once (anomalies: 33 events in a segment in four of the pendulum tests,
    in 769 of 1 000 cases on the paper's building at delta 0.3). Its stick is searched: the
    old rule missed a 5 ms slip there (a case at delta 1: 177 transitions to 179)."""
    return ti.static(family != RISING) or phase == STICK


@ti.func
def approach(phase: ti.i32, q: ti.f64, d: ti.f64, F_hold: ti.f64):
    """(g, d_q): the event function at phase signal q and the sliding direction it takes."""
    d_q = d
    if phase == STICK:
        d_q = 1.0 if q > 0.0 else -1.0
    return event_g(phase, q, d_q, F_hold), d_q


@ti.func
def interior_approach(phase: ti.i32, sig0: ti.f64, dsig0: ti.f64, sig1: ti.f64, dsig1: ti.f64, d: ti.f64,
                      F_hold: ti.f64, tau: ti.f64, search: bool):
    """(theta, d_in): where inside a segment (theta in (0, 1), -1: nowhere) the cubic Hermite
    interpolant of the phase signal has an extremum near the phase's end (GRAZE,
    GRAZE_VARIATION), and the sliding direction there. Of two extrema (a dip and a rise
    inside, the rates at the ends of one sign) the nearer: a slip under FM1 that slowed to a
    halt and would have sped up again inside one segment was missed."""
    band = GRAZE * (ti.abs(sig0) + ti.abs(sig1))
    if search:
        band += GRAZE_VARIATION * tau * (ti.abs(dsig0) + ti.abs(dsig1))
    g0, _ = approach(phase, sig0, d, F_hold)
    g1, _ = approach(phase, sig1, d, F_hold)
    theta, d_in = -1.0, d
    # the cheap test first (may_peak_inside's bound): most segments' interpolants stay clear
    if ((search or dsig0 * dsig1 < 0.0)
            and ti.max(g0, g1) + hermite_reach(dsig0, dsig1, tau) > -band):
        ta, tb = hermite_critical_points(sig0, dsig0, sig1, dsig1, tau)
        g_a, d_a = approach(phase, hermite_value(sig0, dsig0, sig1, dsig1, tau, ta), d, F_hold)
        g_b, d_b = approach(phase, hermite_value(sig0, dsig0, sig1, dsig1, tau, tb), d, F_hold)
        g_in = g_a
        theta, d_in = ta, d_a
        if tb > 0.0 and (ta < 0.0 or g_b > g_a):
            theta, g_in, d_in = tb, g_b, d_b
        if not (theta > 0.0 and g_in > -band):
            theta = -1.0
    return theta, d_in


@ti.func
def raise_peaks(n: ti.template(), peak: ti.template(), q0, dq0, q1, dq1, tau: ti.f64) -> bool:
    """Each response's running max raised to the segment's end value, and whether one may
    peak inside the segment (the cheap test, unrolled: most segments cannot). Its start value
    raised it already: it is the last segment's end value (the rates may differ after an
    event, the values never), or the start at rest."""
    inside = False
    for c in unrolled(n, n + 3):
        peak[c] = ti.max(peak[c], ti.abs(q1[c]))
        inside |= may_peak_inside(peak[c], q0[c], dq0[c], q1[c], dq1[c], tau)
    return inside


@ti.func
def energy_over(tau: ti.f64, P0, dP0, P1, dP1):
    """The powers' integrals over a segment: the endpoint-corrected trapezoid rule."""
    return 0.5 * tau * (P0 + P1) + tau * tau * (1.0 / 12.0) * (dP0 - dP1)


@ti.func
def log_row(n: ti.template(), hist: ti.template(), A: ti.template(), slot: ti.i32, row: ti.i32, bi: ti.i32,
            t: ti.f64, ag: ti.f64, ub: ti.f64, vb: ti.f64, F: ti.f64, phase: ti.i32, x):
    """A history row: time, ground acceleration, base, friction, phase, floor displacements
    and absolute accelerations (the stick rows of A, in either phase)."""
    head = ti.Vector([t, ag, ub, vb, F, ti.cast(phase, ti.f64)])
    for c in ti.static(range(6)):
        hist[slot, row, c] = head[c]
    for q in range(n):
        hist[slot, row, 6 + q] = x[q]
        acc_q = 0.0
        for jj in range(2 * n):
            acc_q += A[bi, STICK, n + q, jj] * x[jj]
        hist[slot, row, 6 + n + q] = acc_q


# the phases whose segments the plain loop runs: those with a known force (stick, and slip
# under constant friction, per friction family)
PLAIN_PHASES = {COULOMB: (STICK, SLIP), DECAYING: (STICK,), RISING: (STICK,)}
# and the most storeys it runs for: its copy of the segment's code made both twelve-storey
# kernels compile in 40.8-41.9 s instead of 26.2-29.0 s (eight: 25.7 s against 18.0 s)
PLAIN_MAX_STOREYS = 8


@ti.func
def stored_block(table: ti.template(), which: ti.i32, rows: ti.template(), cols: ti.template()):
    """Block `which` of a table of (rows, cols) blocks stacked by rows."""
    block = ti.Matrix.zero(ti.f64, rows, cols)
    for kk in range(rows):
        for c in range(cols):
            block[kk, c] = table[which * rows + kk, c]
    return block


@ti.func
def store_block(table: ti.template(), which: ti.i32, block: ti.template(), rows: ti.template(),
                cols: ti.template()):
    """block into a table as its block `which` (stored_block)."""
    for kk in range(rows):
        for c in range(cols):
            table[which * rows + kk, c] = block[kk, c]


@ti.func
def to_grid(rest: ti.f64, unit: ti.f64) -> ti.f64:
    """From a point `rest` before the end of a segment (h: a multiple of unit), the time to
    the next multiple of unit: unit itself on one."""
    r = rest - unit * ti.floor((rest + TIME_EPS) / unit)
    if r <= TIME_EPS:
        r = unit
    return r


@ti.func
def grid_level(tick: ti.i32, ticks: ti.i32) -> ti.i32:
    """The coarsest level m whose grid (multiples of h_s / 2^m) holds the point `tick`
    (counted in the shortest segments, `ticks` of them to h_s)."""
    level, step = 0, ticks
    while tick & (step - 1) != 0:
        step >>= 1
        level += 1
    return level


@ti.kernel
def simulate_kernel(
        n: ti.template(), nm: ti.template(), pend: ti.template(), family: ti.template(), g: ti.f64,
        m_b_of: ti.types.ndarray(), m_t_of: ti.types.ndarray(), k_p_of: ti.types.ndarray(),
        A: ti.types.ndarray(), b: ti.types.ndarray(), lam: ti.types.ndarray(),
        V: ti.types.ndarray(), W: ti.types.ndarray(), beta: ti.types.ndarray(),
        beta_g: ti.types.ndarray(), cv: ti.types.ndarray(), floor: ti.types.ndarray(),
        K: ti.types.ndarray(), C: ti.types.ndarray(),
        acc: ti.types.ndarray(), rec_off: ti.types.ndarray(), rec_len: ti.types.ndarray(),
        rec_dt: ti.types.ndarray(), rec_substeps: ti.types.ndarray(), rec_split: ti.types.ndarray(),
        building: ti.types.ndarray(),
        model: ti.types.ndarray(), mu_d: ti.types.ndarray(), mu_s: ti.types.ndarray(),
        v_s: ti.types.ndarray(), delta: ti.types.ndarray(), rec: ti.types.ndarray(),
        scale: ti.types.ndarray(), hist_slot: ti.types.ndarray(),
        out: ti.types.ndarray(), hist: ti.types.ndarray(), hist_len: ti.types.ndarray(),
        cand: ti.types.ndarray(), cand_len: ti.types.ndarray(), queue: ti.types.ndarray(),
        workers: ti.i32):
    # each worker takes the next simulation from the queue until none is left: Taichi's CPU
    # threads take fixed shares of a loop (kernels/batch.py, launch_workers)
    for _w in range(workers):
        while True:
            i = ti.atomic_add(queue[0], 1)
            if i >= model.shape[0]:
                break
            mdl = model[i]
            bi = building[i]
            m_b, m_t, k_p = m_b_of[bi], m_t_of[bi], k_p_of[bi]
            F_N = m_t * g
            F_d = mu_d[i] * F_N
            F_s = breakaway_force(mdl, mu_d[i], mu_s[i], F_N)
            vs, dl = v_s[i], delta[i]
            r = rec[i]
            sc = scale[i]
            dt = rec_dt[r]
            substeps = rec_substeps[r]
            h = dt / substeps
            h_s = h / rec_split[r]  # FM3's slip segments: its collocation needs them shorter
            rising = ti.static(family == RISING)  # Constantinou's law: friction rising with speed
            fractional = rising and dl < 1.0  # friction rises as a fractional power of the speed
            v_hold, F_hold = holding_limit(fractional, F_d, F_s, vs, dl, m_t, h_s)
            shortest = MIN_FRACTION * h_s
            v_calm = calm_speed(F_d, F_s, vs, dl, m_b, h_s)
            if fractional:
                shortest = RISING_MIN_FRACTION * h_s
            off = rec_off[r]
            top_row = ti.Vector.zero(ti.f64, 2 * n)
            C_loc = ti.Matrix.zero(ti.f64, n, n)
            for j in range(2 * n):
                top_row[j] = A[bi, STICK, 2 * n - 1, j]
            for a in range(n):
                for c in range(n):
                    C_loc[a, c] = C[bi, a, c]

            # both phases' factors over a segment, and over FM3's slip segments on its grid
            # (SLIP_LEVELS), h_s / 2^m for m = 0 to top, with the base speed's coefficients at
            # their ends and (one level down) their collocation points
            top = ti.static(SLIP_LEVELS[family])
            ticks = ti.static(2 ** SLIP_LEVELS[family])  # the shortest segments to h_s
            fac_phases = ti.Matrix.zero(ti.f64, 2 * nm, 8)
            fac_grid = ti.Matrix.zero(ti.f64, (top + 1) * nm, 8)
            rows_grid = ti.Matrix.zero(ti.f64, (top + 2) * (nm + 3), 2)
            # each phase's constants, taken from the systems once: a phase change copies its own
            phases_c = (load_phase(n, nm, pend, lam, V, beta, beta_g, cv, A, b, bi, STICK),
                        load_phase(n, nm, pend, lam, V, beta, beta_g, cv, A, b, bi, SLIP))
            for p in ti.static(range(2)):
                lam_p, V_p, beta_p, betag_p, cv_p, acc_p = phases_c[p]
                store_block(fac_phases, p, modal_factors(nm, lam_p, h), nm, 8)
                if ti.static(family != COULOMB and p == SLIP):
                    length = h_s
                    for m in range(top + 2):
                        f_m = accurate_factors(nm, lam_p, length)
                        if m <= top:
                            store_block(fac_grid, m, f_m, nm, 8)
                        store_block(rows_grid, m, speed_rows(nm, pend, f_m, cv_p, beta_p, betag_p), nm + 3, 2)
                        length *= 0.5
            phase = STICK
            lam_c, V_c, beta_c, betag_c, cv_c, acc_c = phases_c[STICK]
            fac_h = stored_block(fac_phases, phase, nm, 8)
            lam_max = largest_rate(nm, lam_c)
            y = ti.Matrix.zero(ti.f64, nm, 2)
            x = ti.Vector.zero(ti.f64, 2 * n)
            ub, vb, d, F = 0.0, 0.0, 0.0, 0.0  # F: friction force (in stick: the holding force)
            dF = 0.0  # dF/dt at the end of the last slip segment: FM3's first guess for the next
            peak = ti.Vector.zero(ti.f64, n + 3)  # |ub|, |u_top|, |a_top|, |drift| of each storey
            energy = ti.Vector.zero(ti.f64, 3)  # input, viscous, friction
            slip_time = 0.0
            transitions, reversals, anomalies = 0, 0, 0
            cached = False  # segment-start rates, responses and powers carried over
            acc0, ab0 = ti.Vector.zero(ti.f64, n), 0.0
            mom0, dmom0 = 0.0, 0.0  # momentum in the input power, and its rate
            q0, dq0 = ti.Vector.zero(ti.f64, n + 3), ti.Vector.zero(ti.f64, n + 3)
            P0, dP0 = ti.Vector.zero(ti.f64, 3), ti.Vector.zero(ti.f64, 3)
            n_cand = 0  # segments kept for refine_kernel (cand[i, :n_cand])
            slot = hist_slot[i]
            row = 0
            if slot >= 0:
                hist[slot, 0, 1] = sc * acc[off]
                row = 1

            k, j = 0, 0  # the segment: the j-th of record step k's substeps
            n_steps = rec_len[r] - 1
            # a plain segment's end as the plain loop computed it before it found more there: the
            # general loop goes on from it
            handed = False
            y1, x1, ub1, vb1 = y, x, 0.0, 0.0
            acc1, ab1 = acc0, 0.0
            sig0, dsig0, sig1, dsig1 = 0.0, 0.0, 0.0, 0.0
            sa_sig = 0.0  # the ground's slope in dsig1
            while k < n_steps:
                # Plain segments: a whole segment in a phase with a known force (PLAIN_PHASES),
                # from a start whose rates are known, with no event, graze or peak inside: most of
                # a run. Their own loop, the phase a compile-time constant, runs them 1.3 to 1.8
                # times as fast as the general loop below (README, Engine: Speed); where a segment
                # is more, its end goes to the general loop (handed).
                for ph in ti.static(PLAIN_PHASES[family] if n <= PLAIN_MAX_STOREYS else ()):
                    while cached and phase == ph and k < n_steps:
                        if ti.static(ph == SLIP):
                            if vb == 0.0:  # a slip from rest (the general loop's graze rule)
                                break
                        a_k, sa = ground_ramp(acc, off, k, sc, dt)
                        a0 = a_k + sa * (j * h)
                        a1 = a0 + sa * h
                        y1, x1, ub1, vb1 = advance(n, nm, pend, V_c, beta_c, betag_c, floor, bi, m_t, ph, fac_h,
                                                   y, x, ub, vb, F, 0.0, 0.0, a0, sa, h)
                        acc1, ab1 = rates(n, pend, acc_c, floor, bi, m_t, k_p, ph, x1, ub1, a1, F)
                        if ti.static(ph == STICK):
                            # the holding force at the start is the last segment's at its end,
                            # its rate the same but for the ground's slope (-m_b sa): the
                            # fixed-base building +11 %, FM2 +2.6 % on one thread
                            sig0, dsig0 = sig1, dsig1 + m_b * (sa_sig - sa)
                        else:
                            sig0, dsig0 = phase_signal(n, pend, floor, bi, m_b, k_p, ph, x, acc0, ub, vb, ab0,
                                                       a0, sa)
                        sig1, dsig1 = phase_signal(n, pend, floor, bi, m_b, k_p, ph, x1, acc1, ub1, vb1, ab1, a1, sa)
                        sa_sig = sa
                        handed = True
                        d1 = d
                        if ti.static(ph == STICK):
                            d1 = 1.0 if sig1 > 0.0 else -1.0
                        if event_g(ph, sig1, d1, F_hold) >= 0.0:
                            break
                        theta, _ = interior_approach(ph, sig0, dsig0, sig1, dsig1, d, F_hold, h,
                                                     graze_search(family, ph))
                        if theta > 0.0:
                            break
                        q1, dq1 = responses(n, top_row, x1, acc1, ub1, vb1)
                        if raise_peaks(n, peak, q0, dq0, q1, dq1, h):
                            break
                        handed = False
                        if j == 0:  # a record sample: the input power's rate has a new slope
                            dP0[0] = -(sa * mom0 + a0 * dmom0)
                        P1, dP1, mom1, dmom1 = powers(n, floor, bi, C_loc, m_t, ph, x1, acc1, ab1, a1, sa, vb1,
                                                      F, 0.0)
                        energy += energy_over(h, P0, dP0, P1, dP1)
                        acc0, ab0, q0, dq0, P0, dP0, mom0, dmom0 = acc1, ab1, q1, dq1, P1, dP1, mom1, dmom1
                        y, x, ub, vb = y1, x1, ub1, vb1
                        if ti.static(ph == STICK):
                            F = sig1  # the holding force
                        else:
                            slip_time += h
                        if slot >= 0 and row < hist.shape[1]:
                            log_row(n, hist, A, slot, row, bi, k * dt + j * h + h, a1, ub, vb, F, phase, x)
                            row += 1
                        j, k = next_segment(j, k, substeps)
                if k < n_steps:
                    a_k, sa = ground_ramp(acc, off, k, sc, dt)
                    done = 0.0
                    events = 0
                    # FM3 slip: where the next segment starts on the grid, in units of its shortest
                    # segment counted from the segment's start (-1: off the grid, after an event)
                    tick = 0
                    while h - done > TIME_EPS and events <= MAX_EVENTS_PER_SEGMENT:
                        tau = h - done
                        a0 = a_k + sa * (j * h + done)
                        fm3_slip = family != COULOMB and phase == SLIP
                        fac = fac_h
                        level, unit = 0, h_s
                        if fm3_slip:
                            # FM3's slip segments keep to the grid (SLIP_LEVELS): one starts as
                            # long as the coarsest level its start lies on, and its factors are
                            # fac_grid's; a slip that starts off the grid (after an event) runs to
                            # the grid's next point first, at the level its stiffness allows. The
                            # old rule, to the next multiple of h_s and then halved, took a fresh
                            # pair of factors at every halving: FM3 ran 13-21 % slower
                            if tick < 0:  # back on the grid, at the end of a segment off it?
                                t_f = ti.round(done * ticks / h_s)
                                if ti.abs(done - t_f * h_s / ticks) <= TIME_EPS:
                                    tick = ti.cast(t_f, ti.i32)
                            if tick >= 0:
                                level = grid_level(tick, ticks)
                                unit = h_s / 2 ** level
                                tau = unit
                            else:
                                tau = to_grid(tau, h_s)
                        elif done > 0.0:
                            fac = modal_factors(nm, lam_c, tau)
                        if not cached:
                            acc0, ab0 = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x, ub, a0, F)
                            q0, dq0 = responses(n, top_row, x, acc0, ub, vb)
                        s1, s2 = 0.0, 0.0  # friction ramp over the segment (FM3 slip)
                        event = False
                        slid = True
                        creep = 0.0  # a wrong-signed base speed below this is round-off, not a halt
                        if fm3_slip:
                            too_fast = False  # the last ramp's speed change (below)
                            k0 = -1.0  # the law's slope at the start speed (stiffness)
                            while True:
                                # at low speed the Stribeck law is stiff: friction falls as the base
                                # speeds up, at a rate |dF/dv| / m_b (the base mass takes a base
                                # force first); segments are halved until that rate times tau is
                                # small, and under a rising law with delta < 1 until the speed
                                # changes little
                                while True:
                                    stiff, k0 = stiffness(d, vb, ab0, tau, F_d, F_s, vs, dl, v_calm, k0)
                                    if not ((stiff > STIFFNESS_TAU * m_b
                                             or (fractional and ti.abs(ab0) * tau > RISING_SPEED_CHANGE * ti.abs(vb))
                                             or too_fast) and tau > shortest):
                                        break
                                    level += 1  # on the grid half as long; off it, to that level's next point
                                    unit *= 0.5
                                    tau = unit
                                    if tick < 0:
                                        tau = to_grid(h - done, unit)
                                    too_fast = False
                                rows_mid = ti.Matrix.zero(ti.f64, nm + 3, 2)
                                rows_end = ti.Matrix.zero(ti.f64, nm + 3, 2)
                                if tick >= 0:
                                    fac = stored_block(fac_grid, level, nm, 8)
                                    rows_mid = stored_block(rows_grid, level + 1, nm + 3, 2)
                                    rows_end = stored_block(rows_grid, level, nm + 3, 2)
                                else:
                                    fac, rows_mid, rows_end = collocation_rows(nm, pend, lam_c, tau, cv_c, beta_c,
                                                                               betag_c)
                                p0 = floor_momentum(n, floor, bi, x)
                                if rising:
                                    creep = creep_speed(vb, F, k_p, ub, p0, a0, tau, m_t)
                                s1, s2, slid, v_end = stribeck_ramp(nm, pend, rising, rows_mid, rows_end, y, p0, vb,
                                                                    F, a0, sa, tau, m_t, d, F_d, F_s, vs, dl,
                                                                    F_N, 0, dF)
                                # and again on the speed the ramp gives at the end: at delta 0.01 a
                                # slip at 1e-4 m/s, barely slowing, got a ramp that halted it there
                                # (a spurious root: the law is nearly flat in the log speed), and
                                # the halt search, finding none inside, put it at the start
                                too_fast = (fractional and slid and tau > shortest
                                            and ti.abs(v_end - vb) > RISING_SPEED_CHANGE * ti.abs(vb))
                                if not too_fast:
                                    break
                        a1 = a0 + sa * tau
                        F_end = F + (s1 + s2 * tau) * tau
                        if not handed:
                            y1, x1, ub1, vb1 = advance(n, nm, pend, V_c, beta_c, betag_c, floor, bi, m_t, phase, fac,
                                                       y, x, ub, vb, F, s1, s2, a0, sa, tau)
                            acc1, ab1 = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x1, ub1, a1, F_end)
                        # does the phase end in this segment? At its end, or inside it: the cubic
                        # Hermite interpolant of the phase signal flags an interior extremum that
                        # comes near the threshold, and the true state there decides
                        if not handed:
                            sig0, dsig0 = phase_signal(n, pend, floor, bi, m_b, k_p, phase, x, acc0, ub, vb, ab0, a0,
                                                       sa)
                            sig1, dsig1 = phase_signal(n, pend, floor, bi, m_b, k_p, phase, x1, acc1, ub1, vb1, ab1,
                                                       a1, sa)
                            sa_sig = sa
                        handed = False
                        if phase == STICK:
                            d = 1.0 if sig1 > 0.0 else -1.0
                        g1 = event_g(phase, sig1, d, F_hold)
                        hi, sig_hi, dsig_hi = tau, sig1, dsig1
                        event = g1 > creep or (phase == SLIP and (g1 >= creep or not slid))
                        # (not in a slip that starts here from rest: under FM3 its initial
                        # acceleration is zero and its sign only round-off)
                        if not event and (phase == STICK or vb != 0.0):
                            searched = graze_search(family, phase)
                            theta, d_in = interior_approach(phase, sig0, dsig0, sig1, dsig1, d, F_hold, tau,
                                                            searched)
                            if theta > 0.0:
                                # the true signal's extremum decides, found by secant steps on its
                                # rate from the interpolant's (the first on the interpolant's
                                # curvature): over a 0.02 s segment the interpolant's extremum is
                                # tenths of a newton off, more than a graze may pass F_s by, and
                                # the true state at its time missed a breakaway (GRAZE_STEPS)
                                t_in = theta * tau
                                curv = hermite_curvature(sig0, dsig0, sig1, dsig1, tau, theta)
                                t_prev, r_prev = -1.0, 0.0
                                for _ in range(GRAZE_STEPS):
                                    fac_in = modal_factors(nm, lam_c, t_in)
                                    y_in, x_in, ub_in, vb_in = advance(n, nm, pend, V_c, beta_c, betag_c, floor,
                                                                       bi, m_t, phase, fac_in, y, x, ub, vb, F,
                                                                       s1, s2, a0, sa, t_in)
                                    a_in = a0 + sa * t_in
                                    acc_in, ab_in = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x_in, ub_in,
                                                          a_in, F + (s1 + s2 * t_in) * t_in)
                                    sig_in, dsig_in = phase_signal(n, pend, floor, bi, m_b, k_p, phase, x_in,
                                                                   acc_in, ub_in, vb_in, ab_in, a_in, sa)
                                    g_in = event_g(phase, sig_in, d_in, F_hold)
                                    if g_in >= creep:
                                        event = True
                                        d = d_in
                                        hi, sig_hi, dsig_hi = t_in, sig_in, dsig_in
                                        break
                                    if not searched:
                                        break
                                    if t_prev >= 0.0:
                                        curv = (dsig_in - r_prev) / (t_in - t_prev)
                                    # out of reach: the signal's gain to its extremum (Newton's
                                    # parabola), four times over, leaves it short of the threshold
                                    if curv == 0.0 or dsig_in == 0.0 or -g_in > 2.0 * dsig_in * dsig_in / ti.abs(curv):
                                        break
                                    t_prev, r_prev = t_in, dsig_in
                                    t_in = ti.min(ti.max(t_in - dsig_in / curv, TIME_EPS), tau - TIME_EPS)
                                    if ti.abs(t_in - t_prev) <= GRAZE_TIME:
                                        break
                        if event:
                            # the signal's curvatures at the segment's ends: the event's first guess
                            # (hermite_root) is a quintic. A graze (hi inside) takes the end's too, as
                            # a guess: a call at its own state made twelve storeys compile in 28-39 s
                            # instead of 24 s
                            ddsig_hi, _ = phase_signal_curvature(n, pend, acc_c, floor, bi, m_t, k_p, phase,
                                                                 x1, acc1, vb1, sa, s1 + 2.0 * s2 * tau)
                            ddsig0, _ = phase_signal_curvature(n, pend, acc_c, floor, bi, m_t, k_p, phase, x,
                                                               acc0, vb, sa, s1)
                            tau, y1, x1, ub1, vb1, s1, s2 = locate_event(
                                n, nm, pend, lam_c, V_c, beta_c, betag_c, cv_c, acc_c, floor, bi, m_b, m_t, k_p,
                                phase, family, y, x, ub, vb, F, a0, sa, d, F_d, F_s, F_hold, vs, dl, F_N,
                                lam_max, sig0, dsig0, ddsig0, hi, sig_hi, dsig_hi, ddsig_hi)
                            a1 = a0 + sa * tau
                            F_end = F + (s1 + s2 * tau) * tau
                            acc1, ab1 = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x1, ub1, a1, F_end)
                        # energy and peaks over the segment, in the phase it ran in
                        # (the start values are the last segment's end values unless an event
                        # changed the rates, a new record interval the ground's slope, or FM3 the ramp)
                        if not cached:
                            P0, dP0, mom0, dmom0 = powers(n, floor, bi, C_loc, m_t, phase, x, acc0, ab0, a0, sa,
                                                          vb, F, s1)
                        else:
                            if done + j == 0:  # a record sample: the input power's rate has a new slope
                                dP0[0] = -(sa * mom0 + a0 * dmom0)
                            if fm3_slip:  # FM3's new ramp: the friction power's rate (all of powers: 1.6 % of FM3)
                                dP0[2] = s1 * vb + F * ab0
                        P1, dP1, mom1, dmom1 = powers(n, floor, bi, C_loc, m_t, phase, x1, acc1, ab1, a1, sa,
                                                      vb1, F_end, s1 + 2.0 * s2 * tau)
                        energy += energy_over(tau, P0, dP0, P1, dP1)
                        q1, dq1 = responses(n, top_row, x1, acc1, ub1, vb1)
                        # the segments where a response may peak inside are searched (unrolled, the
                        # search cost 20 % of the speed)
                        if raise_peaks(n, peak, q0, dq0, q1, dq1, tau):
                            for c in range(n + 3):
                                theta, value = interior_peak(peak[c], q0[c], dq0[c], q1[c], dq1[c], tau)
                                # a peak inside the segment: its start state is kept, and the exact
                                # response searched after the run (refine_kernel)
                                if theta > 0.0:
                                    if n_cand == cand.shape[1]:
                                        n_cand = drop_candidates(cand, i, peak, n_cand)
                                    if n_cand < cand.shape[1]:
                                        keep_candidate(n, nm, cand, i, n_cand, c, value, theta * tau, tau, phase,
                                                       ub, vb, F, s1, s2, a0, sa, y, x)
                                        n_cand += 1
                                    else:
                                        anomalies += 1
                        acc0, ab0, q0, dq0, P0, dP0, mom0, dmom0 = acc1, ab1, q1, dq1, P1, dP1, mom1, dmom1
                        cached = not event
                        if phase == SLIP:
                            slip_time += tau
                        y, x, ub, vb = y1, x1, ub1, vb1
                        F = F_end
                        dF = s1 + 2.0 * s2 * tau
                        if phase == STICK:
                            F = holding_force(n, pend, floor, bi, x, m_b, k_p, ub, a1)
                        if event:
                            new_phase = SLIP
                            if phase == SLIP:
                                # the base has halted: stick if the isolator can hold it (eq. 6),
                                # else slide on in the direction of the unbalanced force (eq. 9)
                                vb = 0.0
                                F_req = holding_force(n, pend, floor, bi, x, m_b, k_p, ub, a1)
                                if ti.abs(F_req) <= F_hold:
                                    new_phase = STICK
                                    F = F_req
                                else:
                                    d_new = 1.0 if F_req > 0.0 else -1.0
                                    if d_new != d:
                                        reversals += 1
                                    d = d_new
                                    if ti.static(pend):  # the halt (vb = 0) into the modal state
                                        y = modal(n, nm, pend, W, bi, phase, x, ub, vb)
                            if new_phase != phase:
                                transitions += 1
                                phase = new_phase
                                y = modal(n, nm, pend, W, bi, phase, x, ub, vb)
                                if phase == STICK:
                                    lam_c, V_c, beta_c, betag_c, cv_c, acc_c = phases_c[STICK]
                                else:
                                    lam_c, V_c, beta_c, betag_c, cv_c, acc_c = phases_c[SLIP]
                                fac_h = stored_block(fac_phases, phase, nm, 8)
                                lam_max = largest_rate(nm, lam_c)
                            if phase == SLIP:
                                F = sliding_force(mdl, d, 0.0, F_d, F_s, vs, dl)
                                dF = 0.0
                                if fractional:  # it leaves the hold (holding_limit)
                                    vb = d * v_hold
                                    F = d * F_hold
                                    if ti.static(pend):  # vb into the modal state
                                        y = modal(n, nm, pend, W, bi, phase, x, ub, vb)
                        done += tau
                        if event:
                            events += 1
                            tick = -1
                        elif fm3_slip and tick >= 0:
                            tick += ticks >> level
                        # a history row at every event and every end of a segment of h_s or h (not
                        # at the ends of the shorter ones that FM3's stiff slips are halved into)
                        if slot >= 0 and row < hist.shape[1]:
                            rest = h - done
                            if event or ti.abs(rest - h_s * ti.round(rest / h_s)) <= TIME_EPS:
                                log_row(n, hist, A, slot, row, bi, k * dt + j * h + done, a1, ub, vb, F, phase, x)
                                row += 1
                    if events > MAX_EVENTS_PER_SEGMENT:
                        anomalies += 1
                    j, k = next_segment(j, k, substeps)
            E_in = energy[0]
            E_out = kinetic_strain(n, pend, floor, K, bi, m_b, k_p, x, ub, vb) + energy[1] + energy[2]
            drift = 0.0
            for c in range(3, n + 3):
                drift = ti.max(drift, peak[c])
            out[i, 0] = peak[0]
            out[i, 1] = peak[1]
            out[i, 2] = peak[2]
            out[i, 3] = drift
            out[i, 4] = ub
            out[i, 5] = slip_time
            out[i, 6] = transitions
            out[i, 7] = reversals
            out[i, 8] = ti.abs(E_in - E_out) / ti.max(ti.abs(E_in), 1e-300)
            out[i, 9] = E_in
            out[i, 10] = anomalies
            if slot >= 0:
                hist_len[slot] = row
            cand_len[i] = n_cand


@ti.kernel
def refine_kernel(
        n: ti.template(), nm: ti.template(), pend: ti.template(),
        m_t_of: ti.types.ndarray(), k_p_of: ti.types.ndarray(), A: ti.types.ndarray(),
        b: ti.types.ndarray(), lam: ti.types.ndarray(), V: ti.types.ndarray(),
        beta: ti.types.ndarray(), beta_g: ti.types.ndarray(), cv: ti.types.ndarray(),
        floor: ti.types.ndarray(), building: ti.types.ndarray(), model: ti.types.ndarray(),
        cand: ti.types.ndarray(), cand_len: ti.types.ndarray(), out: ti.types.ndarray()):
    """The peaks inside the segments simulate_kernel kept (cand, cand_len) raise out's: the
    exact response (in closed form) near the interpolant's extremum, Newton steps on its
    rate; each step's quadratic extrapolation q - q'^2 / (2 q'') is the extremum's value to
    O(step^3). The storeys' drifts share out's drift_max."""
    for i in range(model.shape[0]):
        bi = building[i]
        m_t, k_p = m_t_of[bi], k_p_of[bi]
        top_row = ti.Vector.zero(ti.f64, 2 * n)
        for j in range(2 * n):
            top_row[j] = A[bi, STICK, 2 * n - 1, j]
        for e in range(cand_len[i]):
            c = ti.cast(cand[i, e, 0], ti.i32)
            col = ti.min(c, 3)
            if cannot_raise(cand[i, e, 1], out[i, col], cand[i, e, 3]):  # against the run's final peak
                continue
            t_x, tau = cand[i, e, 2], cand[i, e, 3]
            phase = ti.cast(cand[i, e, 4], ti.i32)
            ub, vb, F, s1, s2 = cand[i, e, 5], cand[i, e, 6], cand[i, e, 7], cand[i, e, 8], cand[i, e, 9]
            a0, sa = cand[i, e, 10], cand[i, e, 11]
            y = ti.Matrix.zero(ti.f64, nm, 2)
            x = ti.Vector.zero(ti.f64, 2 * n)
            for k in range(nm):
                y[k, 0], y[k, 1] = cand[i, e, CANDIDATE_HEAD + 2 * k], cand[i, e, CANDIDATE_HEAD + 2 * k + 1]
            for j in range(2 * n):
                x[j] = cand[i, e, CANDIDATE_HEAD + 2 * nm + j]
            fm3_slip = model[i] == FM3 and phase == SLIP
            lam_c, V_c, beta_c, betag_c, cv_c, acc_c = load_phase(n, nm, pend, lam, V, beta, beta_g,
                                                                  cv, A, b, bi, phase)
            pk = out[i, col]
            for _ in range(PEAK_NEWTON_STEPS):
                fac_x = ti.Matrix.zero(ti.f64, nm, 8)
                if fm3_slip:
                    # a ramp steep over a tiny segment (a halt under a rising law) turns the
                    # plain factors' lost digits into a false peak: 3e-6 m over 4e-7 s, seen
                    # with a trial collocation
                    fac_x = accurate_factors(nm, lam_c, t_x)
                else:
                    fac_x = modal_factors(nm, lam_c, t_x)
                y_x, x_x, ub_x, vb_x = advance(n, nm, pend, V_c, beta_c, betag_c, floor, bi, m_t, phase,
                                               fac_x, y, x, ub, vb, F, s1, s2, a0, sa, t_x)
                dF_x = s1 + 2.0 * s2 * t_x
                acc_x, ab_x = rates(n, pend, acc_c, floor, bi, m_t, k_p, phase, x_x, ub_x, a0 + sa * t_x,
                                    F + (s1 + s2 * t_x) * t_x)
                q_x, dq_x = responses(n, top_row, x_x, acc_x, ub_x, vb_x)
                ddq = curvature(n, pend, top_row, acc_c, k_p, phase, c, x_x, acc_x, ab_x, vb_x, sa, dF_x)
                pk = ti.max(pk, ti.abs(q_x[c]))
                step = -dq_x[c] / ddq
                if not (ddq * q_x[c] < 0.0 and ti.abs(step) < 0.25 * tau):
                    break  # not a maximum of |q| near here
                value = ti.abs(q_x[c] + 0.5 * dq_x[c] * step)
                # its error, the cubic term: value (w step)^3 / 6 for a sinusoid of frequency
                # w = sqrt(|q'' / q|)
                error = ti.abs(ddq * step * step / value) ** 1.5 * value / 6.0
                if error < PEAK_RTOL * value or value + 10.0 * error < pk:
                    pk = ti.max(pk, value)
                    break  # found, or it cannot raise the peak
                t_x = ti.min(ti.max(t_x + step, 0.0), tau)
            out[i, col] = pk


# Taichi's offline cache holds at most this much: past it, a process's exit deletes a quarter
# of its files, the least recently used, and those kernels compile again (5-14 s for a storey
# count's two on 2026-12-25, up to 35 s on other days). Taichi's default, 100 MB, holds about
# 60 of this engine's kernels (0.2-2 MB each), and every change to a kernel's code is a new
# key: on 2026-12-25 the cache had reached it, and the friction pendulum's two kernels
# compiled again in three runs in a row (10-11 s each time, 3.2 s once loaded)
OFFLINE_CACHE_BYTES = 1 << 30


def ensure_taichi(arch=None, threads: int | None = None) -> None:
    """ti.init once per process (f64 by default, offline cache on); threads: Taichi's CPU
    threads (default: one per core)."""
    from taichi.lang import impl
    if impl.get_runtime().prog is not None:
        return
    frontend.install()
    cpu_threads = {"cpu_max_num_threads": threads} if threads else {}
    # Local matrices stay whole (real_matrix_scalarize off: an LLVM array each, not a
    # scalar per entry): the kernels run 5 % faster and compile in half the time (README,
    # Engine). Taichi's CFG and advanced optimisations are off: the advanced one makes four
    # storeys compile in 18.6 s instead of 7.9 s for at most 3 % of speed, and its passes
    # grow fast with the kernel's size (83 s with both, with every loop unrolled).
    ti.init(arch=arch or ti.cpu, default_fp=ti.f64, offline_cache=True, log_level=ti.WARN,
            real_matrix_scalarize=False, cfg_optimization=False, advanced_optimization=False,
            offline_cache_max_size_of_files=OFFLINE_CACHE_BYTES, **cpu_threads)
