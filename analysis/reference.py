"""Independent high-accuracy reference solver for a shear building on a sliding isolator.

Written with scipy's ``solve_ivp`` and event functions, separately from the Taichi engine in
``kernels/``, so that the two can check each other. Physics as in the paper (eqs. 1-9):

* stick (eqs. 4-6): ``M_f u'' + C_f u' + K_f u = -M_f r ug''``, the base held (``v_b = 0``);
  the friction force needed to hold it is ``F_req = r^T (K_f u + C_f u') - m_b ug'' - k_p u_b``;
* slip (eqs. 7-8): ``M_s w'' + C_s w' + K_s w = -M_s r_s ug'' - r_s F`` with ``w = [u; u_b]``,
  ``F`` from the friction model with the sliding direction as ``sgn(v_b)``;
* a friction pendulum of radius R adds the restoring force ``k_p u_b``, ``k_p = W / R``
  (``W = m_t g``, the weight the friction carries), to the base: ``K_s[N, N] = k_p``
  (a flat slider: R = inf, k_p = 0);
* stick -> slip when ``|F_req|`` reaches the breakaway force ``F_s``, in the direction
  ``sgn(F_req)`` (eq. 9); at every zero of ``v_b`` decide again: stick, reverse or carry on.

The state is always ``y = [u_1..u_N, u_b, v_1..v_N, v_b]`` (relative to base / ground), so
stick and slip segments share one layout and N = 0 (a rigid block) needs no special case.
Each record interval (where the piecewise-linear ground acceleration is smooth) and each phase
is integrated separately with DOP853 (8th order, the most accurate explicit method in scipy at
rtol ~ 1e-10; the systems are not stiff), except the slip of a rising law with delta < 1, which
is stiff near rest: Radau there (see _Friction.creeps). Events are located by ``solve_ivp``
with ``brentq`` on the step's dense output to ``4 eps`` (relative), far inside the 1e-10 s the
paper asks for; what remains is the global error of the computed state, which moves event times
by ~1e-11 s at rtol = 1e-10 (checked against rtol = 1e-12 in tests/test_reference.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh
from scipy.optimize import brentq, minimize_scalar

MODELS = ("FM1", "FM2", "FM3", "fixed")
PEAKS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max",
         "base_disp_residual", "slip_time")

# sampled maxima within 2 % of the best sampled one are refined; the sampling itself is
# within 0.03 % of the true peak (see _sample_spacing)
_PEAK_MARGIN = 0.02
_MAX_EVENTS_PER_INTERVAL = 1000   # beyond this the phase logic is chattering: stop loudly
_GRAZE_SPACING = 2e-4   # s: dense-output samples that look for crossings between solver steps
_GRAZE_EDGE = 1e-10    # s: a gap's maximum this near a segment's end is the end's own
_GRAZE_SPEED = 1e-12    # m/s: a base speed this far past zero is a touch, not round-off
_CREEP_SPEED = 1e-10    # m/s: under a creeping law (below) a slower base is held


@dataclass(frozen=True)
class Segment:
    """One smooth piece of the response: a single phase inside a single record interval."""
    t0: float
    t1: float
    phase: str          # 'stick' or 'slip'
    direction: int      # sliding direction (+1/-1) in slip, 0 in stick
    sol: object         # solve_ivp's OdeSolution of y = [u, u_b, v, v_b] on [t0, t1]


@dataclass
class ReferenceResult:
    base_disp_max: float
    top_disp_max: float
    top_acc_max: float
    drift_max: float
    base_disp_residual: float
    slip_time: float
    transitions: int
    reversals: int
    events: list[tuple[float, str]]
    segments: list[Segment] = field(default_factory=list, repr=False)

    def peaks(self) -> dict:
        """The six float peaks and the stick/slip transition count."""
        out = {name: getattr(self, name) for name in PEAKS}
        out["transitions"] = self.transitions
        return out

    def state(self, t) -> np.ndarray:
        """``[u_1..u_N, u_b, v_1..v_N, v_b]`` at time(s) t, shape (2N+2,) or (2N+2, len(t))."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([seg.t0 for seg in self.segments])
        index = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(starts) - 1)
        out = np.column_stack([self.segments[i].sol(ti) for i, ti in zip(index, ts)])
        return out[:, 0] if np.ndim(t) == 0 else out


@dataclass(frozen=True)
class _Friction:
    """Breakaway force and the sliding friction law of one model (F_N = m_t g)."""
    model: str
    F_s: float          # breakaway (static) friction; inf for a fixed base
    F_d: float          # sliding friction at high speed
    v_s: float
    delta: float

    def sliding(self, v_b: float, s: int) -> float:
        """Friction force F of eq. 7 while sliding in direction s (sgn(v_b) = s)."""
        if self.model == "FM3":
            # eq. 3: from F_s at v = 0 to F_d, falling (Stribeck, F_s > F_d) or rising with
            # speed (Constantinou's law, F_s < F_d). A round-off speed on the wrong side of 0
            # just after a slip starts takes the law's value at rest, F_s: the rising law
            # read at |v_b| there would push the base on the wrong way, and with delta < 1
            # (an infinite slope at rest) it halts, sticks and breaks away again at once
            if s * v_b < 0.0:
                return s * self.F_s
            decay = math.exp(-abs(v_b / self.v_s) ** self.delta)
            return s * (self.F_d + (self.F_s - self.F_d) * decay)
        return s * self.F_d

    @property
    def creeps(self) -> bool:
        """Constantinou's law with delta < 1: its slope is infinite at rest. After a slow
        breakaway the base creeps at the speed where the law meets the holding force, far
        below round-off speed at first (1e-70 m/s and less at delta 0.1), where no integrator
        can follow it: the explicit steps chattered there (more than 1000 events in a record
        interval). Such a creep is held instead: stick holds up to the law at _CREEP_SPEED,
        and a slip starts there and ends when the base slows to half of it. Over 30 s of
        record this neglects under 30 s x 1e-10 m/s = 3e-9 m of base displacement, and the
        law's slope at _CREEP_SPEED stays finite, so the slip is a smooth stiff ODE (Radau)."""
        return self.model == "FM3" and self.F_s < self.F_d and self.delta < 1.0

    @property
    def holding(self) -> float:
        """The largest friction force that holds the base at rest (stick)."""
        return abs(self.sliding(_CREEP_SPEED, 1)) if self.creeps else self.F_s

    @property
    def start_speed(self) -> float:
        """s v_b where a slip from rest starts (s: its direction)."""
        return _CREEP_SPEED if self.creeps else 0.0

    @property
    def stop_speed(self) -> float:
        """s v_b where a slip ends. A creep starts at _CREEP_SPEED and ends at half of it:
        where the base slows so far, friction exceeds the holding force, so it sticks. (Ended
        at _CREEP_SPEED itself, a creep that stays there dips below it by round-off, halts
        and slides on at once, forever.)"""
        if self.creeps:
            return 0.5 * _CREEP_SPEED
        return -_GRAZE_SPEED if self.F_s < self.F_d else 0.0


@dataclass(frozen=True)
class _System:
    """Constant matrices of both phases; the state layout is [u (n), u_b, v (n), v_b]."""
    n: int
    M_f: np.ndarray
    Minv_f: np.ndarray
    K_f: np.ndarray
    C_f: np.ndarray
    m_b: float
    M_s: np.ndarray
    Minv_s: np.ndarray
    K_s: np.ndarray
    C_s: np.ndarray
    r_s: np.ndarray
    friction: _Friction
    k_p: float          # restoring stiffness W / R of a friction pendulum; 0 on a flat slider


def _friction(model, mu_d, mu_s, v_s, delta, F_N) -> _Friction:
    if model not in MODELS:
        raise ValueError(f"model = {model!r} must be one of {', '.join(MODELS)}")
    if model == "fixed":
        return _Friction(model, math.inf, math.inf, math.nan, delta)
    if not mu_d > 0:
        raise ValueError(f"mu_d = {mu_d!r} must be positive")
    if model == "FM1":
        return _Friction(model, mu_d * F_N, mu_d * F_N, math.nan, delta)
    if mu_s is None or not mu_s > 0:
        raise ValueError(f"mu_s = {mu_s!r} must be given and positive for {model}")
    if model == "FM2" and not mu_s >= mu_d:
        raise ValueError(f"mu_s = {mu_s!r} must be >= mu_d = {mu_d!r} for FM2")
    if model == "FM3" and (v_s is None or not v_s > 0 or not delta > 0):
        raise ValueError(f"v_s = {v_s!r} and delta = {delta!r} must be positive for FM3")
    return _Friction(model, mu_s * F_N, mu_d * F_N, math.nan if v_s is None else v_s, delta)


def _system(M_f, K_f, C_f, m_b, friction: _Friction, k_p: float) -> _System:
    M_f, K_f, C_f = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_f, K_f, C_f))
    n = 0 if M_f.size == 0 else M_f.shape[0]
    M_f, K_f, C_f = (a.reshape(n, n) for a in (M_f, K_f, C_f))
    r = np.ones(n)
    # eq. 8: the slip matrices written out as in the paper
    M_s = np.block([[M_f, (M_f @ r)[:, None]], [(M_f @ r)[None, :], np.array([[m_b + M_f.sum()]])]])
    K_s = np.zeros((n + 1, n + 1))
    C_s = np.zeros((n + 1, n + 1))
    K_s[:n, :n], C_s[:n, :n] = K_f, C_f
    K_s[n, n] = k_p   # the pendulum's curved surface pulls the base back to its centre
    r_s = np.zeros(n + 1)
    r_s[n] = 1.0
    return _System(n, M_f, np.linalg.inv(M_f) if n else M_f, K_f, C_f, float(m_b),
                   M_s, np.linalg.inv(M_s), K_s, C_s, r_s, friction, float(k_p))


def _holding_force(structure: _System, y: np.ndarray, ug: float) -> float:
    """F_req: friction needed to hold the base, r^T (K u + C u') - m_b ug'' - k_p u_b (eq. 6
    with the pendulum's restoring force)."""
    n = structure.n
    u, v = y[:n], y[n + 1:2 * n + 1]
    return (float(np.sum(structure.K_f @ u + structure.C_f @ v)) - structure.m_b * ug
            - structure.k_p * y[n])


def _stick_rhs(structure: _System, ground):
    n, Minv, K, C = structure.n, structure.Minv_f, structure.K_f, structure.C_f

    def rhs(t, y):
        u, v = y[:n], y[n + 1:2 * n + 1]
        a = -Minv @ (K @ u + C @ v) - ground(t)   # eq. 4; the base is held (eq. 5)
        return np.concatenate((v, [0.0], a, [0.0]))
    return rhs


def _slip_rhs(structure: _System, ground, s: int):
    n, Minv, K, C, r_s = (structure.n, structure.Minv_s, structure.K_s, structure.C_s,
                          structure.r_s)
    sliding = structure.friction.sliding

    def rhs(t, y):
        w, wd = y[:n + 1], y[n + 1:]
        # eq. 7 with M_s^-1 (M_s r_s ug'') = r_s ug''
        a = Minv @ (-(C @ wd + K @ w) - r_s * sliding(wd[n], s)) - r_s * ground(t)
        return np.concatenate((wd, a))
    return rhs


def _slip_jac(structure: _System, s: int):
    """The Jacobian of _slip_rhs: Radau's Newton iteration needs it exact where the law
    is steep."""
    n, fr = structure.n, structure.friction
    J = np.zeros((2 * n + 2, 2 * n + 2))
    J[:n + 1, n + 1:] = np.eye(n + 1)
    J[n + 1:, :n + 1] = -structure.Minv_s @ structure.K_s
    J[n + 1:, n + 1:] = -structure.Minv_s @ structure.C_s
    friction_column = structure.Minv_s @ structure.r_s

    def jac(t, y):
        z = max(s * y[-1], _CREEP_SPEED) / fr.v_s
        slope = (fr.F_d - fr.F_s) * fr.delta * z ** (fr.delta - 1) * math.exp(-z ** fr.delta) / fr.v_s
        out = J.copy()
        out[n + 1:, -1] -= friction_column * slope
        return out
    return jac


def _breakaway_event(structure: _System, ground):
    def event(t, y):
        return abs(_holding_force(structure, y, ground(t))) - structure.friction.holding
    event.terminal, event.direction = True, 1.0
    return event


def _stop_event(s: int, t_start: float, stop: float):
    # s v_b falls to the stop speed (zero, or as _Friction.stop_speed says). A slip from rest
    # may start there: that is where the base leaves rest, not a stop, and brentq would return
    # it at once (the bracket's left end), so it reads as positive and the crossing inside the
    # step is found.
    def event(t, y):
        return 1.0 if t == t_start else s * y[-1] - stop
    event.terminal, event.direction = True, -1.0
    return event


def _ground_piece(acc: np.ndarray, dt: float, k: int):
    """ug''(t) on [t_k, t_k+1]: the record interpolated linearly (smooth inside)."""
    t_k, a_k, slope = k * dt, float(acc[k]), float(acc[k + 1] - acc[k]) / dt
    return lambda t: a_k + slope * (t - t_k)


def _decide_at_rest(structure: _System, y: np.ndarray, ug: float) -> int:
    """Direction after v_b = 0: 0 to stick (|F_req| <= F_s), else sgn(F_req) (eq. 9)."""
    F = _holding_force(structure, y, ug)
    return 0 if abs(F) <= structure.friction.holding else (1 if F > 0 else -1)


def _leave_rest(structure: _System, y: np.ndarray, s: int) -> None:
    """A slip in direction s starts from rest: at its start speed (in place)."""
    y[-1] = s * structure.friction.start_speed


def _integrate(structure: _System, acc: np.ndarray, dt: float, rtol: float):
    """March through every record interval, splitting at phase events."""
    n = structure.n
    # atol = rtol x (1e-4 m, 1e-3 m/s): small against the cm-sized displacements and the
    # dm/s-sized velocities, so rtol governs wherever a quantity is not passing through zero
    atol = np.concatenate((np.full(n + 1, 1e-4), np.full(n + 1, 1e-3))) * rtol
    y = np.zeros(2 * n + 2)
    s, t = 0, 0.0                      # start at rest, in stick
    segments, events = [], []
    friction = structure.friction
    slides = math.isfinite(friction.F_s)
    for k in range(len(acc) - 1):
        ground, t_end = _ground_piece(acc, dt, k), (k + 1) * dt
        count = 0
        while t < t_end:
            count += 1
            if count > _MAX_EVENTS_PER_INTERVAL:
                raise RuntimeError(f"more than {_MAX_EVENTS_PER_INTERVAL} phase events in the "
                                   f"record interval starting at t = {k * dt:.12g} s")
            if s == 0 and slides and abs(_holding_force(structure, y, ground(t))) > friction.holding:
                s = _decide_at_rest(structure, y, ground(t))   # already beyond breakaway: slide now
                _leave_rest(structure, y, s)
                events.append((t, "slip"))
                continue
            if s == 0:
                rhs = _stick_rhs(structure, ground)
                events_fn = [_breakaway_event(structure, ground)] if slides else None
            else:
                # Under a rising law (Constantinou's, F_s < F_d) a slip from rest creeps, its
                # speed held where the law meets the holding force; with delta = 1 the
                # explicit steps dip the speed below zero by round-off: each dip read as a
                # halt would stop the base, which breaks away again at once, forever. A dip
                # of under _GRAZE_SPEED is not a halt. (delta < 1: _Friction.creeps.)
                rhs = _slip_rhs(structure, ground, s)
                events_fn = [_stop_event(s, t, friction.stop_speed)]
            if s and friction.creeps:   # stiff: the law's slope at _CREEP_SPEED, per unit
                # mass, is ~1e7 1/s at delta 0.1
                res = solve_ivp(rhs, (t, t_end), y, method="Radau", jac=_slip_jac(structure, s),
                                rtol=rtol, atol=atol, dense_output=True, events=events_fn)
            else:
                res = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                                dense_output=True, events=events_fn)
            if res.status < 0:
                raise RuntimeError(f"solve_ivp failed at t = {t:.12g} s: {res.message}")
            t1, y1, status = float(res.t[-1]), res.y[:, -1].copy(), res.status
            graze = _graze(structure, ground, res.sol, t, t1, s) if (s or slides) else None
            if graze is not None:
                t1, y1, status = graze, res.sol(graze), 1
            if t1 > t:
                segments.append(Segment(t, t1, "slip" if s else "stick", s, res.sol))
            t, y = t1, y1
            if status == 1:
                s, kind = _switch(structure, y, ground(t), s)
                if kind:
                    events.append((t, kind))
    return segments, events, y


def _graze(structure: _System, ground, sol, t0: float, t1: float, s: int) -> float | None:
    """The first time inside (t0, t1) where the phase has ended although solve_ivp saw no sign
    change at its step ends: |F_req| rising above F_s and back within a step (stick), or the
    base speed touching zero and leaving it on the same side (slip). The gap g (positive: the
    phase has ended) is sampled every _GRAZE_SPACING on the dense output; a sample above zero
    brackets a crossing, and each sampled local maximum that the parabola through it and its
    neighbours lifts near zero is searched for the true one, which decides. Samples alone
    missed a holding force 4e-4 N above F_s for 76 us (an FM1 bench case, the engine's
    event). Crossings are located with brentq."""
    m = max(int(math.ceil((t1 - t0) / _GRAZE_SPACING)), 2)
    ts = np.linspace(t0, t1, m + 1)
    Y = sol(ts)
    n = structure.n
    if s == 0:
        F = (np.sum(structure.K_f @ Y[:n], axis=0) + np.sum(structure.C_f @ Y[n + 1:2 * n + 1], axis=0)
             - structure.m_b * np.array([ground(t) for t in ts]) - structure.k_p * Y[n])
        g = np.abs(F) - structure.friction.holding
        gap = lambda t: abs(_holding_force(structure, sol(t), ground(t))) - structure.friction.holding  # noqa: E731
    else:
        stop = structure.friction.stop_speed
        g = stop - s * Y[-1]
        gap = lambda t: stop - s * sol(t)[-1]  # noqa: E731
    if g[0] > 0.0:
        return None   # the phase starts beyond its own threshold: not a graze
    for i in range(m + 1):
        if 0 < i < m and g[i] > 0.0:
            return brentq(gap, ts[i - 1], ts[i], xtol=1e-14, rtol=4 * np.finfo(float).eps)
        lo, hi = max(i - 1, 0), min(i + 1, m)
        first = min(lo, m - 2)  # three samples around it: the bracket [lo, hi] and one more at an end
        if g[i] >= g[lo] and g[i] >= g[hi] and _may_reach_zero(g[first:first + 3], lo - first - 1,
                                                               hi - first - 1):
            peak = minimize_scalar(lambda t: -gap(t), bounds=(ts[lo], ts[hi]), method="bounded",
                                   options={"xatol": 1e-13})
            if -peak.fun > 0.0 and t0 + _GRAZE_EDGE < peak.x < t1 - _GRAZE_EDGE:
                return brentq(gap, ts[lo], peak.x, xtol=1e-14, rtol=4 * np.finfo(float).eps)
    return None


def _may_reach_zero(g: np.ndarray, a: int, b: int) -> bool:
    """Whether a gap's maximum between samples may reach zero: g at three equally spaced
    times (x = -1, 0, 1), the bracket x in [a, b]. Where the parabola through them peaks
    inside it, its vertex lifted twice as far above the bracket's larger end (the cubic's
    share of the lift is about 8 w h of it: 0.2 at 20 Hz and h = 2e-4 s); a maximum at a
    sample is the sample's own, seen above zero or not."""
    slope, curvature = 0.5 * (g[2] - g[0]), g[0] - 2.0 * g[1] + g[2]
    if not curvature < 0.0:
        return False
    x = -slope / curvature
    if not a < x < b:
        return False
    end = max(g[a + 1], g[b + 1])
    vertex = g[1] + slope * x + 0.5 * curvature * x * x
    return vertex + (vertex - end) >= 0.0


def _switch(structure: _System, y: np.ndarray, ug: float, s: int) -> tuple[int, str | None]:
    """Phase after a located event; y is updated in place (v_b = 0 exactly at a stop, the
    start speed when a slip starts from rest)."""
    if s == 0:   # |F_req| has just reached F_s: slide its way (eq. 9)
        new = 1 if _holding_force(structure, y, ug) > 0 else -1
        _leave_rest(structure, y, new)
        return new, "slip"
    y[-1] = 0.0
    new = _decide_at_rest(structure, y, ug)
    if new == 0:
        return 0, "stick"
    _leave_rest(structure, y, new)
    return new, ("reverse" if new != s else None)   # same direction: a momentary halt


def _sample_spacing(structure: _System) -> float:
    """<= 1e-3 s and <= 0.05 / omega_max, so a sampled peak is within 0.03 % of the true one."""
    omega2 = []
    if structure.n:
        omega2.extend(eigh(structure.K_f, structure.M_f, eigvals_only=True))
        omega2.extend(eigh(structure.K_s, structure.M_s, eigvals_only=True))
    omega_max = math.sqrt(max(omega2, default=0.0))
    return 1e-3 if omega_max == 0 else min(1e-3, 0.05 / omega_max)


def _abs_peak(segments: list[Segment], L: np.ndarray, h: float) -> float:
    """max over time and rows of |L y(t)|: sample on a fine grid, refine the best maxima."""
    samples = []
    for seg in segments:
        ts = np.linspace(seg.t0, seg.t1, max(2, math.ceil((seg.t1 - seg.t0) / h) + 1))
        samples.append((seg, ts, np.abs(L @ seg.sol(ts))))
    best = max(q.max() for _, _, q in samples)
    peak = best
    for seg, ts, q in samples:
        for row, i in _local_maxima(q, (1.0 - _PEAK_MARGIN) * best):
            lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
            opt = minimize_scalar(lambda t: -abs(L[row] @ seg.sol(t)), bounds=(lo, hi),
                                  method="bounded", options={"xatol": 1e-12})
            peak = max(peak, -opt.fun)
    return float(peak)


def _local_maxima(q: np.ndarray, floor: float):
    """(row, index) of sampled local maxima above floor; a plateau counts once (its start)."""
    left = np.concatenate((np.full((q.shape[0], 1), -np.inf), q[:, :-1]), axis=1)
    right = np.concatenate((q[:, 1:], np.full((q.shape[0], 1), -np.inf)), axis=1)
    rows, idx = np.nonzero((q >= floor) & (q > left) & (q >= right))
    return zip(rows, idx)


def _peak_maps(structure: _System) -> dict:
    """Each reported peak is |L y| for a constant matrix L on y = [u, u_b, v, v_b]."""
    n = structure.n
    base = np.zeros((1, 2 * n + 2))
    base[0, n] = 1.0
    if n == 0:
        return {"base_disp_max": base}
    top = np.zeros((1, 2 * n + 2))
    top[0, n - 1] = 1.0
    # absolute floor acceleration -M_f^-1 (K_f u + C_f u'), the same in stick and slip
    acc = np.zeros((1, 2 * n + 2))
    acc[0, :n] = -(structure.Minv_f @ structure.K_f)[n - 1]
    acc[0, n + 1:2 * n + 1] = -(structure.Minv_f @ structure.C_f)[n - 1]
    drift = np.zeros((n, 2 * n + 2))
    drift[:, :n] = np.eye(n) - np.eye(n, k=-1)   # u_i - u_{i-1}, u_0 = 0
    return {"base_disp_max": base, "top_disp_max": top, "top_acc_max": acc, "drift_max": drift}


def reference_response(M_f, K_f, C_f, m_b, acc, dt, model, mu_d, mu_s=None, v_s=None,
                       delta=1.0, g=9.81, rtol=1e-10, radius=math.inf) -> ReferenceResult:
    """Event-accurate response of a shear building on a sliding base to a ground record.

    M_f, K_f, C_f: fixed-base N x N matrices (N may be 0); m_b: base mass (kg);
    radius: of a friction pendulum's surface (m); inf for a flat slider;
    acc: ground acceleration (m/s^2) sampled at dt (s), linearly interpolated; the run covers
    [0, (len(acc) - 1) dt]. model: 'FM1', 'FM2', 'FM3' or 'fixed'.
    """
    acc = np.asarray(acc, dtype=float)
    if acc.ndim != 1 or len(acc) < 2 or not np.all(np.isfinite(acc)):
        raise ValueError("acc must be a 1-D array of at least 2 finite samples")
    if not dt > 0:
        raise ValueError(f"dt = {dt!r} must be positive")
    if not radius > 0:
        raise ValueError(f"radius = {radius!r} must be positive (inf: a flat slider)")
    F_N = (m_b + float(np.sum(M_f))) * g   # total weight m_t g; sum(M_f) = r^T M_f r
    structure = _system(M_f, K_f, C_f, m_b, _friction(model, mu_d, mu_s, v_s, delta, F_N),
                        F_N / radius)
    segments, events, y_end = _integrate(structure, acc, dt, rtol)
    h = _sample_spacing(structure)
    peaks = {name: _abs_peak(segments, L, h) for name, L in _peak_maps(structure).items()}
    kinds = [kind for _, kind in events]
    return ReferenceResult(
        base_disp_max=peaks["base_disp_max"],
        top_disp_max=peaks.get("top_disp_max", math.nan),
        top_acc_max=peaks.get("top_acc_max", math.nan),
        drift_max=peaks.get("drift_max", math.nan),
        base_disp_residual=float(y_end[structure.n]),
        slip_time=float(sum(seg.t1 - seg.t0 for seg in segments if seg.phase == "slip")),
        transitions=kinds.count("slip") + kinds.count("stick"),
        reversals=kinds.count("reverse"),
        events=events,
        segments=segments,
    )
