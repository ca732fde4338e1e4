"""The batched stick-slip kernel: one Taichi thread per simulation, f64.

Each record interval (ground acceleration linear in time) is split into `substeps` equal
segments. A segment is propagated in closed form in the current phase (kernels/propagate.py);
if the phase ends inside it (breakaway in stick, the base velocity back to zero in slip) the
event is located to 1e-11 s (kernels/phases.py), the state is taken there, the next phase
decided, and the rest of the segment is run from the located state.

Under FM3 the friction force is a function of the sliding speed: over a slip segment it is
taken linear in time, F0 + sF t, with sF solved (Newton) so that F at the segment's end is
the Stribeck law at the end speed, a second-order accurate exponential integrator.
Peaks are read at every segment end and every event; energies are integrated per segment
with the endpoint-corrected trapezoid rule (fourth order).
"""
import taichi as ti

from .friction import FM3, breakaway_force, sliding_force, sliding_force_slope
from .modal import SLIP, STICK
from .phases import (advance, event_g, floor_momentum, halt_ramp, holding_force, locate_event,
                     slip_sensitivity)
from .propagate import modal, modal_advance, modal_factors, physical

OUTPUTS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max", "base_disp_residual",
           "slip_time", "transitions", "reversals", "energy_error", "energy_input", "anomalies")
HISTORY = ("time", "ground_acc", "base_disp", "base_vel", "friction", "phase")  # + floors
MAX_EVENTS_PER_SEGMENT = 32
NEWTON_ITERATIONS = 12
TIME_EPS = 1e-14  # s: a rest of a segment shorter than this is round-off, not time


@ti.func
def powers(n: ti.template(), A: ti.template(), b: ti.template(), floor: ti.template(),
           C: ti.template(), m_t: ti.f64, phase: ti.i32, x, ag: ti.f64, sag: ti.f64,
           vb: ti.f64, F: ti.f64, sF: ti.f64):
    """Input, viscous and friction power and their time derivatives (for the corrected
    trapezoid rule). Relative-motion energy: input = -ug'' (m_t ub' + (M_f r)^T u')."""
    u_in = ag
    if phase == SLIP:
        u_in = F
    acc = ti.Vector.zero(ti.f64, n)  # u''
    for i in ti.static(range(n)):
        acc[i] = b[phase, n + i] * u_in
        for j in ti.static(range(2 * n)):
            acc[i] += A[phase, n + i, j] * x[j]
    P_d, dP_d = 0.0, 0.0
    for i in ti.static(range(n)):
        for j in ti.static(range(n)):
            P_d += x[n + i] * C[i, j] * x[n + j]
            dP_d += 2.0 * x[n + i] * C[i, j] * acc[j]
    macc = 0.0
    for i in ti.static(range(n)):
        macc += floor[0, i] * acc[i]
    ab = 0.0  # ub''
    if phase == SLIP:
        ab = -(macc + F) / m_t - ag
    mom = m_t * vb + floor_momentum(n, floor, x)
    dmom = m_t * ab + macc
    P_in = -ag * mom
    dP_in = -(sag * mom + ag * dmom)
    P_f = F * vb
    dP_f = sF * vb + F * ab
    if phase == STICK:
        P_f, dP_f = 0.0, 0.0
    return ti.Vector([P_in, P_d, P_f]), ti.Vector([dP_in, dP_d, dP_f])


@ti.func
def kinetic_strain(n: ti.template(), floor: ti.template(), K: ti.template(), m_b: ti.f64, x, vb: ti.f64):
    E = 0.5 * m_b * vb * vb
    for i in ti.static(range(n)):
        E += 0.5 * floor[0, i] * (vb + x[n + i]) ** 2
        for j in ti.static(range(n)):
            E += 0.5 * x[i] * K[i, j] * x[j]
    return E


@ti.func
def response(n: ti.template(), A: ti.template(), x):
    """Top floor displacement (rel. base), top floor absolute acceleration, peak storey drift."""
    acc_top = 0.0
    for j in ti.static(range(2 * n)):
        acc_top += A[STICK, 2 * n - 1, j] * x[j]  # = -(M^-1 (K u + C u'))_N in either phase
    drift = ti.abs(x[0])
    for i in ti.static(range(1, n)):
        drift = ti.max(drift, ti.abs(x[i] - x[i - 1]))
    return ti.Vector([x[n - 1], acc_top, drift])


@ti.func
def stribeck_ramp(n: ti.template(), V: ti.template(), beta: ti.template(), floor: ti.template(),
                  m_t: ti.f64, fac, tau: ti.f64, model: ti.i32, d: ti.f64, F0: ti.f64, vb1: ti.f64,
                  F_d: ti.f64, F_s: ti.f64, vs: ti.f64, dl: ti.f64, F_N: ti.f64):
    """FM3 over a slip segment: the ramp sF with F0 + sF tau = F(ub'(tau)) (Newton; ub'(tau)
    is affine in sF), and the state's sensitivity to sF to apply it."""
    dy, dx, dub, dvb = slip_sensitivity(n, V, beta, floor, m_t, tau, fac)
    sF = 0.0
    for _ in range(NEWTON_ITERATIONS):
        v_end = vb1 + dvb * sF
        if d * v_end <= 0.0:
            break  # the base halts inside the segment: an event, handled by the caller
        resid = F0 + sF * tau - sliding_force(model, d, v_end, F_d, F_s, vs, dl)
        sF -= resid / (tau - sliding_force_slope(model, d, v_end, F_d, F_s, vs, dl) * dvb)
        if ti.abs(resid) < 1e-13 * F_N:
            break
    return sF, dy, dx, dub, dvb


@ti.kernel
def simulate_kernel(
        n: ti.template(), substeps: ti.i32, g: ti.f64, m_b: ti.f64, m_t: ti.f64,
        A: ti.types.ndarray(), b: ti.types.ndarray(), lam: ti.types.ndarray(),
        V: ti.types.ndarray(), W: ti.types.ndarray(), beta: ti.types.ndarray(),
        floor: ti.types.ndarray(), K: ti.types.ndarray(), C: ti.types.ndarray(),
        acc: ti.types.ndarray(), rec_off: ti.types.ndarray(), rec_len: ti.types.ndarray(),
        rec_dt: ti.types.ndarray(),
        model: ti.types.ndarray(), mu_d: ti.types.ndarray(), mu_s: ti.types.ndarray(),
        v_s: ti.types.ndarray(), delta: ti.types.ndarray(), rec: ti.types.ndarray(),
        scale: ti.types.ndarray(), hist_slot: ti.types.ndarray(),
        out: ti.types.ndarray(), hist: ti.types.ndarray(), hist_len: ti.types.ndarray()):
    for i in range(model.shape[0]):
        mdl = model[i]
        stribeck = 1 if mdl == FM3 else 0
        F_N = m_t * g
        F_d = mu_d[i] * F_N
        F_s = breakaway_force(mdl, mu_d[i], mu_s[i], F_N)
        vs, dl = v_s[i], delta[i]
        r = rec[i]
        sc = scale[i]
        dt = rec_dt[r]
        h = dt / substeps
        off = rec_off[r]
        fac_h = ti.Matrix.zero(ti.f64, 2 * n, 6)  # full-segment factors, stick rows then slip
        for p in ti.static(range(2)):
            f = modal_factors(n, lam, p, h)
            for k in ti.static(range(n)):
                for c in ti.static(range(6)):
                    fac_h[p * n + k, c] = f[k, c]

        phase = STICK
        y = ti.Matrix.zero(ti.f64, n, 2)
        x = ti.Vector.zero(ti.f64, 2 * n)
        ub, vb, d, F = 0.0, 0.0, 0.0, 0.0  # F: friction force (in stick: the holding force)
        peak = ti.Vector.zero(ti.f64, 4)  # |ub|, |u_top|, |a_top|, drift
        energy = ti.Vector.zero(ti.f64, 3)  # input, viscous, friction
        slip_time = 0.0
        transitions, reversals, anomalies = 0, 0, 0
        slot = hist_slot[i]
        row = 0
        if slot >= 0:
            hist[slot, 0, 1] = sc * acc[off]
            row = 1

        for k in range(rec_len[r] - 1):
            a_k = sc * acc[off + k]
            sa = sc * (acc[off + k + 1] - acc[off + k]) / dt
            for j in range(substeps):
                done = 0.0
                events = 0
                while h - done > TIME_EPS and events <= MAX_EVENTS_PER_SEGMENT:
                    tau = h - done
                    a0 = a_k + sa * (j * h + done)
                    fac = ti.Matrix.zero(ti.f64, n, 6)
                    for kk in ti.static(range(n)):
                        for c in ti.static(range(6)):
                            fac[kk, c] = fac_h[phase * n + kk, c]
                    sF = 0.0
                    event = False
                    y1, x1, ub1, vb1 = y, x, ub, vb
                    for attempt in range(2):  # a second pass runs to a located event
                        if done > 0.0 or attempt == 1:
                            fac = modal_factors(n, lam, phase, tau)
                        if attempt == 1:
                            sF = halt_ramp(phase, stribeck, d, F, F_s, tau)
                        y1, x1, ub1, vb1 = advance(n, V, beta, floor, m_t, phase, fac, y, x, ub, vb,
                                                   F, sF, a0, sa, tau)
                        if attempt == 1:
                            break
                        if phase == SLIP and stribeck == 1 and d * vb1 > 0.0:
                            sF, dy, dx, dub, dvb = stribeck_ramp(n, V, beta, floor, m_t, fac, tau, mdl,
                                                                 d, F, vb1, F_d, F_s, vs, dl, F_N)
                            y1 += sF * dy
                            x1 += sF * dx
                            ub1 += sF * dub
                            vb1 += sF * dvb
                        if phase == STICK:
                            F1 = holding_force(n, floor, x1, m_b, a0 + sa * tau)
                            d = 1.0 if F1 > 0.0 else -1.0
                        g1 = event_g(n, floor, m_b, phase, x1, vb1, a0 + sa * tau, d, F_s)
                        if g1 < 0.0 or (phase == STICK and g1 == 0.0):
                            break
                        event = True
                        tau = locate_event(n, lam, V, beta, floor, m_b, m_t, phase, stribeck, y, x,
                                           ub, vb, F, a0, sa, d, F_s, tau, g1)
                    # energy over the segment, in the phase it ran in (fourth-order trapezoid)
                    F_end = F + sF * tau
                    P0, dP0 = powers(n, A, b, floor, C, m_t, phase, x, a0, sa, vb, F, sF)
                    P1, dP1 = powers(n, A, b, floor, C, m_t, phase, x1, a0 + sa * tau, sa, vb1, F_end, sF)
                    energy += 0.5 * tau * (P0 + P1) + tau * tau / 12.0 * (dP0 - dP1)
                    if phase == SLIP:
                        slip_time += tau
                    y, x, ub, vb = y1, x1, ub1, vb1
                    F = F_end
                    a1 = a0 + sa * tau
                    if phase == STICK:
                        F = holding_force(n, floor, x, m_b, a1)
                    if event:
                        new_phase = SLIP
                        if phase == SLIP:
                            # the base has halted: stick if the isolator can hold it (eq. 6),
                            # else slide on in the direction of the unbalanced force (eq. 9)
                            vb = 0.0
                            F_req = holding_force(n, floor, x, m_b, a1)
                            if ti.abs(F_req) <= F_s:
                                new_phase = STICK
                                F = F_req
                            else:
                                d_new = 1.0 if F_req > 0.0 else -1.0
                                if d_new != d:
                                    reversals += 1
                                d = d_new
                        if new_phase != phase:
                            transitions += 1
                            phase = new_phase
                            y = modal(n, W, phase, x)
                        if phase == SLIP:
                            F = sliding_force(mdl, d, 0.0, F_d, F_s, vs, dl)
                    done += tau
                    events += 1
                    resp = response(n, A, x)
                    peak = ti.max(peak, ti.abs(ti.Vector([ub, resp[0], resp[1], resp[2]])))
                    if slot >= 0 and row < hist.shape[1]:
                        t = k * dt + j * h + done
                        hist[slot, row, 0] = t
                        hist[slot, row, 1] = a1
                        hist[slot, row, 2] = ub
                        hist[slot, row, 3] = vb
                        hist[slot, row, 4] = F
                        hist[slot, row, 5] = phase
                        for q in ti.static(range(n)):
                            hist[slot, row, 6 + q] = x[q]
                            acc_q = 0.0
                            for jj in ti.static(range(2 * n)):
                                acc_q += A[STICK, n + q, jj] * x[jj]
                            hist[slot, row, 6 + n + q] = acc_q
                        row += 1
                if events > MAX_EVENTS_PER_SEGMENT:
                    anomalies += 1
        E_in = energy[0]
        E_out = kinetic_strain(n, floor, K, m_b, x, vb) + energy[1] + energy[2]
        out[i, 0] = peak[0]
        out[i, 1] = peak[1]
        out[i, 2] = peak[2]
        out[i, 3] = peak[3]
        out[i, 4] = ub
        out[i, 5] = slip_time
        out[i, 6] = transitions
        out[i, 7] = reversals
        out[i, 8] = ti.abs(E_in - E_out) / ti.max(ti.abs(E_in), 1e-300)
        out[i, 9] = E_in
        out[i, 10] = anomalies
        if slot >= 0:
            hist_len[slot] = row


def ensure_taichi(arch=None) -> None:
    """ti.init once per process (f64 by default, offline cache on)."""
    from taichi.lang import impl
    if impl.get_runtime().prog is not None:
        return
    ti.init(arch=arch or ti.cpu, default_fp=ti.f64, offline_cache=True, log_level=ti.WARN)
