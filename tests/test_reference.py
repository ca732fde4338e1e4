"""The reference solver (analysis/reference.py) checked against closed forms.

Each test states the closed form it compares with. Rigid-block and SDOF tests use records that
the solver's piecewise-linear interpolation represents exactly (constant, or the sampled sine
itself as a piecewise-linear function), so the comparisons can be made at 1e-8 .. 1e-9.
"""
import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq

from analysis.reference import _friction, _graze, _system, reference_response

G = 9.81
NO_STOREYS = (np.zeros((0, 0)),) * 3       # M_f, K_f, C_f of a rigid block (N = 0)


def shear_building(masses, stiffnesses, zeta=0.05):
    """M_f, K_f and classical modal damping C_f = M Phi diag(2 zeta w) Phi^T M (Phi^T M Phi = I)."""
    n = len(masses)
    M = np.diag(np.asarray(masses, float))
    K = np.zeros((n, n))
    for i, k in enumerate(stiffnesses):   # storey i joins floor i-1 (the base for i = 0) to floor i
        K[i, i] += k
        if i > 0:
            K[i - 1, i - 1] += k
            K[i - 1, i] = K[i, i - 1] = -k
    w2, phi = eigh(K, M)
    C = M @ phi @ np.diag(2.0 * zeta * np.sqrt(w2)) @ phi.T @ M
    return M, K, C


def paper_building():
    """The paper's 4-storey building (Yang et al.): 4 x 350.2 kg, 573.6 kN/m, base 470 kg, 5 %."""
    return (*shear_building([350.2] * 4, [573.6e3] * 4), 470.0)


# --- (1) rigid block, constant ground acceleration ----------------------------------------

@pytest.mark.parametrize("model, mu_s", [("FM1", None), ("FM2", 0.15)])
def test_rigid_block_constant_acceleration_slides_from_start(model, mu_s):
    # m (u_b'' + a0) = -F. |F_req| = m a0 > F_s at t = 0+, so the block slides at once in the
    # direction sgn(F_req) = -1; friction F = -mu_d m g, hence u_b'' = -(a0 - mu_d g):
    #   v_b(t) = -(a0 - mu_d g) t,   u_b(t) = -(a0 - mu_d g) t^2 / 2,
    # and v_b never returns to zero, so there is exactly one event.
    m, mu, a0, dt, n = 1000.0, 0.1, 2.0, 0.01, 201
    T = (n - 1) * dt
    res = reference_response(*NO_STOREYS, m, np.full(n, a0), dt, model, mu, mu_s=mu_s)
    u_end = -(a0 - mu * G) * T**2 / 2
    assert res.events == [(0.0, "slip")]
    assert res.base_disp_residual == pytest.approx(u_end, rel=1e-8)
    assert res.base_disp_max == pytest.approx(abs(u_end), rel=1e-8)
    assert res.state(T)[1] == pytest.approx(-(a0 - mu * G) * T, rel=1e-8)
    assert res.slip_time == pytest.approx(T, rel=1e-12)
    assert (res.transitions, res.reversals) == (1, 0)
    assert all(math.isnan(res.peaks()[q]) for q in ("top_disp_max", "top_acc_max", "drift_max"))


def test_rigid_block_below_friction_never_slides():
    # |F_req| = m a0 < mu m g for all t: the block stays stuck, u_b = 0 throughout.
    res = reference_response(*NO_STOREYS, 1000.0, np.full(101, 0.5), 0.01, "FM1", 0.1)
    assert res.events == [] and res.base_disp_max == 0.0 and res.slip_time == 0.0


# --- (2) rigid block, sinusoidal ground acceleration ---------------------------------------

class PiecewiseLinear:
    """The record as the solver sees it: a(t) linear between samples; G(t) = int_0^t a exactly."""

    def __init__(self, acc, dt):
        self.acc, self.dt = acc, dt
        self.G = np.concatenate(([0.0], np.cumsum((acc[1:] + acc[:-1]) * dt / 2)))

    def _piece(self, t):
        k = min(int(t // self.dt), len(self.acc) - 2)
        return k, t - k * self.dt, (self.acc[k + 1] - self.acc[k]) / self.dt

    def a(self, t):
        k, tau, slope = self._piece(t)
        return self.acc[k] + slope * tau

    def integral(self, t):
        k, tau, slope = self._piece(t)
        return self.G[k] + self.acc[k] * tau + slope * tau**2 / 2


def rigid_block_events(ground, mu, T):
    """Exact events of a rigid block (FM1) under a piecewise-linear record.

    Stick while |a(t)| < mu g; slip starts at |a(t1)| = mu g in direction s = -sgn(a).
    While sliding in direction s, m (u_b'' + a) = -s mu m g, so
        v_b(t) = -(G(t) - G(t_e)) - s mu g (t - t_e)      (v_b(t_e) = 0 at the slip start t_e).
    At v_b = 0: stick if |a| <= mu g, else slide in direction -sgn(a) (a reversal here).
    """
    grid = np.arange(0.0, T + ground.dt / 2, ground.dt)
    k = int(np.argmax(np.abs(ground.acc) >= mu * G))          # first sample past breakaway
    t_e = brentq(lambda t: abs(ground.a(t)) - mu * G, grid[k - 1], grid[k], xtol=1e-15, rtol=1e-15)
    s = -int(np.sign(ground.a(t_e)))
    events = [(t_e, "slip")]
    while True:
        def v_b(t, t_e=t_e, s=s):
            return -(ground.integral(t) - ground.integral(t_e)) - s * mu * G * (t - t_e)
        later = grid[grid > t_e + 1e-9]
        flips = np.nonzero(s * np.array([v_b(t) for t in later]) < 0)[0]
        if len(flips) == 0:
            return events
        i = flips[0]
        t_e = brentq(v_b, later[i - 1] if i else t_e + 1e-9, later[i], xtol=1e-15, rtol=1e-15)
        assert abs(ground.a(t_e)) > mu * G, "this test design expects reversals only"
        s = -int(np.sign(ground.a(t_e)))
        events.append((t_e, "reverse"))


def test_rigid_block_sine_event_times():
    m, mu, A, w, dt, T = 1000.0, 0.1, 2.0, 2 * np.pi, 1e-3, 1.5
    acc = A * np.sin(w * np.arange(0.0, T + dt / 2, dt))
    res = reference_response(*NO_STOREYS, m, acc, dt, "FM1", mu)

    # exact for the piecewise-linear record the solver integrates: agreement to 1e-9 s
    expected = rigid_block_events(PiecewiseLinear(acc, dt), mu, T)
    assert [k for _, k in res.events] == [k for _, k in expected] == ["slip", "reverse", "reverse"]
    np.testing.assert_allclose([t for t, _ in res.events], [t for t, _ in expected],
                               rtol=0, atol=1e-9)

    # the smooth sine, ug'' = A sin(w t): t1 = arcsin(mu g / A) / w, and while sliding (s = -1)
    #   v_b(t) = (A / w) (cos(w t) - cos(w t1)) + mu g (t - t1).
    # The record differs from the sine by <= A w^2 dt^2 / 8 = 1e-5 m/s^2; over a slip of ~0.5 s
    # that moves v_b by ~5e-6 m/s, i.e. the stop by ~5e-6 / |u_b''| (~1 m/s^2): 1e-5 s covers it.
    t1 = math.asin(mu * G / A) / w
    t2 = brentq(lambda t: (A / w) * (math.cos(w * t) - math.cos(w * t1)) + mu * G * (t - t1),
                t1 + 0.1, 0.9, xtol=1e-15)
    np.testing.assert_allclose([t for t, _ in res.events[:2]], [t1, t2], rtol=0, atol=1e-5)


# --- (2b) grazes between the dense output's samples -----------------------------------------
# A phase that ends and comes back within 2e-4 s (the spacing at which the solver samples its
# own dense output for grazes) is seen only where its gap's sampled maximum is searched.
# Closed forms on a rigid block (flat, N = 0): a gap eps - c (t - t_c)^2 first reaches zero
# at t_c - sqrt(eps / c), 32 us before its peak at t_c = 10.13 ms, itself 70 us past a
# sample. Samples alone gave None in both. Measured 5.0e-16 s and 1.4e-17 s off; 2e-15 allowed.

class DenseOutput:
    """A stand-in for solve_ivp's dense output: y(t) = [u_b, v_b] of a rigid block."""

    def __init__(self, v_b):
        self.v_b = v_b

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.array([np.zeros_like(t), self.v_b(t)])


def rigid_block_structure(m, mu):
    return _system(*NO_STOREYS, m, _friction("FM1", mu, None, None, 1.0, m * G), 0.0)


@pytest.mark.parametrize("eps, expected", [(1e-3, 0.01013 - math.sqrt(1e-3 / 1e6)), (-1e-3, None)])
def test_a_holding_force_above_f_s_between_samples_is_a_breakaway(eps, expected):
    # F_req = -m ug'' = F_s + eps - c (t - t_c)^2 in stick, c = 1e6 N/s^2: above F_s for
    # 63 us (eps 1e-3 N), or never (eps -1e-3 N: no graze)
    m, mu, c, t_c = 1000.0, 0.1, 1e6, 0.01013
    F_s = mu * m * G
    ground = lambda t: -(F_s + eps - c * (t - t_c) ** 2) / m  # noqa: E731
    t = _graze(rigid_block_structure(m, mu), ground, DenseOutput(np.zeros_like), 0.0, 0.02, 0)
    if expected is None:
        assert t is None
    else:
        assert abs(t - expected) < 2e-15


def test_a_slip_whose_speed_touches_zero_between_samples_halts():
    # v_b = a (t - t_c)^2 - eps, sliding forwards (s = 1): below zero for 63 us
    # (a = 10 m/s^3, eps = 1e-8 m/s)
    a, eps, t_c = 10.0, 1e-8, 0.01013
    sol = DenseOutput(lambda t: a * (t - t_c) ** 2 - eps)
    t = _graze(rigid_block_structure(1000.0, 0.1), lambda t: 0.0, sol, 0.0, 0.02, 1)
    assert abs(t - (t_c - math.sqrt(eps / a))) < 2e-15


# --- (3) fixed-base SDOF under a step --------------------------------------------------------

def test_undamped_sdof_step():
    # m u'' + k u = -m a0 from rest: u(t) = -(a0 / w^2)(1 - cos w t), so max|u| = 2 a0 / w^2,
    # and the absolute acceleration -w^2 u = a0 (1 - cos w t) peaks at 2 a0 (at t = pi / w).
    m, w, a0, dt = 1000.0, 2 * np.pi, 1.5, 0.01
    M, K, C = np.array([[m]]), np.array([[m * w**2]]), np.zeros((1, 1))
    res = reference_response(M, K, C, 500.0, np.full(151, a0), dt, "fixed", 0.05)
    assert res.top_disp_max == pytest.approx(2 * a0 / w**2, rel=1e-8)
    assert res.drift_max == pytest.approx(2 * a0 / w**2, rel=1e-8)
    assert res.top_acc_max == pytest.approx(2 * a0, rel=1e-8)
    assert res.events == [] and res.base_disp_max == 0.0


def test_damped_sdof_step():
    # u(t) = -(a0 / w^2)[1 - e^(-z w t)(cos wd t + z / sqrt(1 - z^2) sin wd t)],
    # wd = w sqrt(1 - z^2); its first (largest) extremum is at t = pi / wd:
    #   max|u| = (a0 / w^2)(1 + exp(-z pi / sqrt(1 - z^2))).
    m, w, z, a0, dt = 1000.0, 2 * np.pi, 0.05, 1.5, 0.01
    M, K, C = np.array([[m]]), np.array([[m * w**2]]), np.array([[2 * z * w * m]])
    res = reference_response(M, K, C, 500.0, np.full(151, a0), dt, "fixed", 0.05)
    peak = (a0 / w**2) * (1 + math.exp(-z * math.pi / math.sqrt(1 - z**2)))
    assert res.top_disp_max == pytest.approx(peak, rel=1e-8)


# --- (4) energy balance on the paper's building ----------------------------------------------

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(10)


def step_integral(sol, t0, t1, integrand):
    """int_{t0}^{t1} integrand(t, y(t)) dt (rows: quantities), Gauss-Legendre on every step.

    DOP853's dense output is a degree-7 polynomial per step, so the energy rates (products of
    two such polynomials times a linear ug'') have degree <= 15: 10 points are exact.
    """
    knots = np.unique(np.clip(np.concatenate(([t0], sol.ts, [t1])), t0, t1))
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        t = (a + b) / 2 + (b - a) / 2 * GAUSS_X
        total = total + (b - a) / 2 * integrand(t, sol(t)) @ GAUSS_W
    return total


def test_energy_balance_paper_building_fm2():
    # Multiply eq. 7 by w'^T (w = [u; u_b]); it holds in stick too (v_b = 0):
    #   d/dt (1/2 w'^T M_s w' + 1/2 u^T K u) + u'^T C u' + F v_b = -(r^T M u' + m_t v_b) ug''.
    # So input = kinetic (relative to the ground) + strain + viscous + friction at all times.
    M, K, C, m_b = paper_building()
    n, mu_d, mu_s, dt = 4, 0.05, 0.10, 0.01
    t = np.arange(0.0, 4.0 + dt / 2, dt)
    envelope = np.sin(np.pi * t / 4) ** 2
    acc = 3.0 * envelope * (np.sin(2 * np.pi * 1.3 * t) + 0.4 * np.sin(2 * np.pi * 4.1 * t))
    res = reference_response(M, K, C, m_b, acc, dt, "FM2", mu_d, mu_s=mu_s)
    assert res.transitions >= 4, "the record should give several stick and slip phases"

    m_t = m_b + M.sum()
    F_d = mu_d * m_t * G
    mr = M.sum(axis=0)
    M_s = np.block([[M, mr[:, None]], [mr[None, :], np.array([[m_t]])]])

    def rates(t, y):
        v, v_b = y[n + 1:2 * n + 1], y[2 * n + 1]
        ug = np.interp(t, np.arange(len(acc)) * dt, acc)
        return np.array([-(mr @ v + m_t * v_b) * ug,                  # input power
                         np.einsum("it,ij,jt->t", v, C, v),           # viscous
                         F_d * np.abs(v_b)])                          # friction, F = F_d sgn(v_b)

    work, worst, scale = np.zeros(3), 0.0, 0.0
    for seg in res.segments:
        work += step_integral(seg.sol, seg.t0, seg.t1, rates)
        y = seg.sol(seg.t1)
        u, wd = y[:n], y[n + 1:]
        stored = 0.5 * wd @ M_s @ wd + 0.5 * u @ K @ u
        worst = max(worst, abs(work[0] - stored - work[1] - work[2]))
        scale = max(scale, work[0])
    assert work[2] > 0.1 * work[0], "friction should take a good share of the input"
    print(f"energy imbalance {worst / scale:.2e} of the input")
    assert worst < 1e-6 * scale


# --- the paper's El Centro run (only where the shared records are at hand) -------------------

def load_elcentro(path, seconds=30.0, dt=0.02):
    """Caltech-style file: '#' header lines, then 6 values a line in cm/s^2 at 0.02 s."""
    values = [float(x) for line in Path(path).read_text().splitlines()
              if not line.startswith("#") for x in line.split()]
    return np.array(values[:round(seconds / dt) + 1]) / 100.0


@pytest.mark.skipif(not os.environ.get("STICKSLIP_RECORDS"), reason="STICKSLIP_RECORDS not set")
@pytest.mark.parametrize("mu_d, base, top, top_acc", [
    (0.02, 0.1445, 0.0043, 1.3354),
    (0.05, 0.0586, 0.0080, 2.7630),
    (0.10, 0.0416, 0.0134, 4.2785),
])
def test_paper_table1_elcentro_fm1(mu_d, base, top, top_acc):
    # Table 1, IF = 1.0: base displacement, top floor displacement relative to the base and
    # absolute top-floor acceleration of the 4-storey building on a Coulomb (FM1) isolator
    acc = load_elcentro(Path(os.environ["STICKSLIP_RECORDS"]) / "elcentro_1940_s00e.dat")
    res = reference_response(*paper_building(), acc, 0.02, "FM1", mu_d)
    print(f"El Centro FM1 mu_d = {mu_d}:", res.peaks())
    assert res.base_disp_max == pytest.approx(base, rel=0.02)
    assert res.top_disp_max == pytest.approx(top, rel=0.02)
    assert res.top_acc_max == pytest.approx(top_acc, rel=0.02)


def burst(dt, duration, waves):
    """sin^2-tapered sum of sines, waves = [(amplitude m/s^2, frequency Hz, phase rad), ...]."""
    t = np.arange(0.0, duration + dt / 2, dt)
    return np.sin(np.pi * t / duration) ** 2 * sum(a * np.sin(2 * np.pi * f * t + p)
                                                   for a, f, p in waves)


# The second record came from a random search: it has a reversal whose slip ends inside the
# solver's first step, where taking the v_b = 0 at the slip's start for its stop once made the
# phase logic spin in place.
@pytest.mark.parametrize("model, mu_d, params, dt, waves", [
    ("FM3", 0.05, dict(mu_s=0.10, v_s=0.0423), 0.01, [(2.5, 1.7, 0.0)]),
    ("FM1", 0.02, {}, 0.02, [(3.34289675, 2.39170458, 0.37710523),
                             (2.61609951, 4.66641205, 1.95021292),
                             (1.93499625, 1.73241495, 4.51020342)]),
])
def test_event_times_converge_with_tolerance(model, mu_d, params, dt, waves):
    # No closed form for the MDOF stick-slip: tighten rtol 100-fold instead. Event times must
    # agree to within the paper's 1e-10 s, and every event must be the same kind.
    acc = burst(dt, 3.0, waves)
    runs = [reference_response(*paper_building(), acc, dt, model, mu_d, rtol=rtol, **params)
            for rtol in (1e-10, 1e-12)]
    assert runs[0].transitions >= 4
    assert [k for _, k in runs[0].events] == [k for _, k in runs[1].events]
    np.testing.assert_allclose([t for t, _ in runs[0].events], [t for t, _ in runs[1].events],
                               rtol=0, atol=1e-10)
