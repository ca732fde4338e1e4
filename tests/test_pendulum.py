"""The friction pendulum and velocity-strengthening FM3 against physics: closed forms,
quadrature, the energy balance, the flat slider as R grows, and the independent reference
solver (analysis/reference.py). Each test says where its reference comes from and how close
the engine came.
"""
import math

import numpy as np
import pytest
from scipy import integrate, optimize

from analysis.buildings import G, family_member, paper_4story, paper_sdof, rigid_block
from analysis.motions.records import load_record
from analysis import reference
from analysis.reference import reference_response
from kernels.batch import Batch, PackedRecords, run_batch
from kernels.friction import FM1, FM2, FM3
from kernels.modal import phase_systems

NAMES = {FM1: "FM1", FM2: "FM2", FM3: "FM3"}
PEAKS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max")


def simulate(building, acc, dt, model, radius=math.inf, mu_d=0.05, mu_s=None, v_s=0.0423,
             delta=1.0, **kw):
    """Simulations of one building on one record (parameters broadcast); radius inf: flat."""
    p = np.broadcast_arrays(np.atleast_1d(model), mu_d, mu_s if mu_s is not None else mu_d,
                            v_s, delta)
    batch = Batch(p[0].astype(int), p[1], p[2], p[3], p[4], np.zeros(len(p[0]), int),
                  np.ones(len(p[0])))
    k_p = building.total_mass * G / radius  # W / R: 0 on a flat slider
    systems = phase_systems(building.M_f, building.K_f, building.C_f, building.base_mass, k_p)
    return run_batch(systems, PackedRecords.pack([(acc, dt)]), batch, g=G, **kw)


def halts(history):
    """Times where the base speed is set to exactly zero in slip (located halts)."""
    return history["time"][(history["phase"] == 1) & (history["base_vel"] == 0.0)]


# --- free vibration ----------------------------------------------------------------------------

def test_frictionless_pendulum_swings_at_its_period():
    # mu = 0: the block is a pendulum, ub'' = -(g / R) ub after the ground pulse, period
    # 2 pi sqrt(R / g) whatever the amplitude (the engine's slip is exact in closed form).
    # Its halts (vb = 0, located events) come every half period. Measured 5e-13 (the issue
    # asks 1e-9); 2e-12 allowed.
    R, dt = 2.0, 0.01
    acc = np.zeros(2001)
    acc[1:20] = 1.0  # a push, then free swinging
    res = simulate(rigid_block(1000.0), acc, dt, FM1, radius=R, mu_d=0.0, history=[0])
    t = halts(res.histories[0])
    t = t[t > 0.5]
    assert len(t) >= 10
    assert np.diff(t) * 2 == pytest.approx(np.full(len(t) - 1, 2 * math.pi * math.sqrt(R / G)),
                                           rel=2e-12)
    assert res.peaks["anomalies"][0] == 0


# --- breakaway from an off-centre rest under a ramp, in closed form ----------------------------

def ramp_events(m, R, mu_d, mu_s, j):
    """Rigid block on a pendulum under ug'' = j t, in closed form: it holds until
    m j t1 = mu_s W, slides (ub'' + w^2 ub = -j t + mu_d g, w^2 = g / R: harmonic about a
    moving centre) until its speed returns to zero at t2, sticks there off-centre at ub*,
    and breaks away again when the ground force plus the restoring force, m j t3 - k_p ub*,
    reaches mu_s W."""
    w2 = G / R
    w = math.sqrt(w2)
    t1 = mu_s * G / j
    # ub(t) = A cos w s + B sin w s - (j t - mu_d g) / w^2, s = t - t1, ub(t1) = ub'(t1) = 0
    A, B = (j * t1 - mu_d * G) / w2, j / w ** 3

    def ub(t):
        s = t - t1
        return A * math.cos(w * s) + B * math.sin(w * s) - (j * t - mu_d * G) / w2

    def vb(t):
        s = t - t1
        return -A * w * math.sin(w * s) + B * w * math.cos(w * s) - j / w2

    # the first return of the speed to zero after t1 (it leaves rest in the direction -1)
    grid = t1 + np.linspace(1e-6, 2 * math.pi / w, 2001)
    k = np.nonzero(np.array([vb(t) for t in grid]) >= 0.0)[0][0]
    t2 = optimize.brentq(vb, grid[k - 1], grid[k], xtol=1e-15, rtol=1e-15)
    u_star = ub(t2)
    W = m * G
    F_req = -m * j * t2 - m * w2 * u_star  # at the halt: holds if |F_req| <= mu_s W
    assert abs(F_req) <= mu_s * W
    t3 = (mu_s * W - m * w2 * u_star) / (m * j)  # -m j t3 - k_p ub* = -mu_s W
    return t1, t2, t3, u_star


@pytest.mark.parametrize("mu_s", [0.08, 0.10])
def test_block_on_a_pendulum_breaks_away_where_ground_and_restoring_force_reach_mu_s_w(mu_s):
    # FM2. The second breakaway is later than the flat slider's by k_p |ub*| / (m j): the
    # curved surface pulls the stuck block back. (Under FM1 the speed only touches zero at
    # t2, a graze: mu_s > mu_d makes the halt a crossing.) Measured 8e-15 s;
    # 1e-13 s allowed. The reference solver: 2e-15 s, 1e-13 allowed.
    m, R, mu_d, j, dt = 1000.0, 1.0, 0.05, 0.5, 0.01
    model = FM2
    t1, t2, t3, u_star = ramp_events(m, R, mu_d, mu_s, j)
    assert u_star < -1e-3 and t3 - t1 > 0.5  # a real excursion, a real delay
    acc = j * dt * np.arange(round((t3 + 0.2) / dt) + 1)
    res = simulate(rigid_block(m), acc, dt, model, radius=R, mu_d=mu_d, mu_s=mu_s, history=[0])
    h = res.histories[0]
    changed = h["time"][1:][np.diff(h["phase"]) != 0]
    assert changed == pytest.approx([t1, t2, t3], abs=1e-13)
    ref = reference_response(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), m, acc, dt,
                             NAMES[model], mu_d, mu_s=mu_s, radius=R, g=G)
    assert [t for t, kind in ref.events] == pytest.approx([t1, t2, t3], abs=1e-13)


# --- energy ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def elcentro10(elcentro):
    return load_record(str(elcentro), duration=10.0)


def test_energy_balance_closes_with_the_restoring_springs_strain_energy(elcentro10):
    # input = kinetic + strain (storeys and the pendulum's k_p ub^2 / 2) + viscous + friction.
    # On 8 segments per step the quadrature of the energy integrals leaves at most 4.7e-8
    # (measured); the spring's energy at the end is 9e-4 to 1.3e-2 of the input.
    rec = elcentro10
    res = simulate(paper_4story(), rec.acc * 1.5, rec.dt, [FM1, FM2, FM3, FM3], radius=2.0,
                   mu_s=[0.05, 0.1, 0.1, 0.025], substeps=8)
    assert np.all(res.peaks["energy_error"] < 2e-7), res.peaks["energy_error"]
    assert np.all(np.abs(res.peaks["base_disp_residual"]) > 1e-3)  # the spring holds energy


# --- the flat slider as R grows ----------------------------------------------------------------

def test_pendulum_converges_to_the_flat_slider_as_the_radius_grows(elcentro10):
    # k_p = W / R -> 0: the peaks approach the flat slider's, the differences falling about
    # tenfold per tenfold radius, as a first-order perturbation in k_p does (measured 2.9e-2,
    # 3.1e-3, 3.2e-4 at R = 1e2, 1e3, 1e4 m: ratios 9.2 and 9.9). FM1 and FM2 are exact.
    rec = elcentro10
    b = paper_sdof(0.5)
    flat = simulate(b, rec.acc, rec.dt, [FM1, FM2], mu_s=[0.05, 0.1])
    diffs = []
    for R in (1e2, 1e3, 1e4):
        res = simulate(b, rec.acc, rec.dt, [FM1, FM2], radius=R, mu_s=[0.05, 0.1])
        diffs.append(max(abs(res.peaks[q][i] / flat.peaks[q][i] - 1)
                         for q in PEAKS + ("base_disp_residual",) for i in range(2)))
    assert diffs[2] < 6e-4
    assert 7 < diffs[0] / diffs[1] < 13 and 7 < diffs[1] / diffs[2] < 13, diffs


# --- velocity-strengthening FM3 against quadrature -----------------------------------------------
#
# m (ub'' + a0) = -F with a0 above the breakaway mu_s g: the block slides from t = 0 in the
# direction -1 and, for a0 > mu_d g, never stops, so its speed w = |vb| obeys
#     dw/dt = a0 - g (mu_d - (mu_d - mu_s) exp(-(w / v_s)^delta))
# (Constantinou's law: friction rising from mu_s at rest to mu_d); t(W) = int_0^W dw / (dw/dt)
# and the distance slid x(W) = int_0^W w dw / (dw/dt). With mu_s g < a0 < mu_d g the block
# creeps towards the speed where mu(w) g = a0, which it never reaches.

SLOW, FAST, V_S, T, DT = 0.05, 0.10, 0.0423, 1.0, 0.01


def strengthening_slide(a0, delta):
    def rate(w):
        return a0 - G * (FAST - (FAST - SLOW) * math.exp(-(w / V_S) ** delta))

    def quad(f, W):
        return integrate.quad(f, 0.0, W, epsabs=1e-14, epsrel=1e-13, limit=400)[0]

    hi = 10.0 if a0 > FAST * G else V_S * (-math.log((FAST * G - a0) / ((FAST - SLOW) * G))) ** (1 / delta)
    W = optimize.brentq(lambda W: quad(lambda w: 1.0 / rate(w), W) - T, 1e-12, hi * (1 - 1e-12),
                        xtol=1e-16)
    return W, quad(lambda w: w / rate(w), W)


# Measured (engine): W and x within 1.8e-4 at delta = 0.5 (the law's slope is infinite at
# rest: as for the Stribeck decay, tests/test_physics_references.py), 5e-8 at delta = 1 and 2.
@pytest.mark.parametrize("a0", [1.2, 0.8])  # above mu_d g, and between mu_s g and mu_d g
@pytest.mark.parametrize("delta, rel", [(0.5, 6e-4), (1.0, 2e-7), (2.0, 2e-7)])
def test_velocity_strengthening_fm3_slides_as_its_law_integrates(a0, delta, rel):
    # delta = 0.5: the law rises infinitely steeply from rest, where a slip start located to
    # round-off can chatter (halt, stick, break away again at once): exactly one transition.
    W, x = strengthening_slide(a0, delta)
    res = simulate(rigid_block(1000.0), np.full(round(T / DT) + 1, a0), DT, FM3, mu_d=FAST,
                   mu_s=SLOW, v_s=V_S, delta=delta, history=[0])
    assert (res.peaks["transitions"][0], res.peaks["reversals"][0], res.peaks["anomalies"][0]) == (1, 0, 0)
    assert -res.histories[0]["base_vel"][-1] == pytest.approx(W, rel=rel)
    assert -res.peaks["base_disp_residual"][0] == pytest.approx(x, rel=rel)


@pytest.mark.parametrize("a0", [1.2, 0.8])
@pytest.mark.parametrize("delta, rel", [(0.5, 1e-9), (2.0, 1e-11)])
def test_reference_solver_slides_as_the_strengthening_law_integrates(a0, delta, rel):
    # Against the same quadrature. delta = 2: DOP853 at rtol 1e-10, measured at most 3.4e-12.
    # delta = 0.5: Radau, the slip starting from rest at the creep speed 1e-10 m/s that the
    # reference holds (reference._Friction.creeps), not at 0: measured at most 1.2e-10 on the
    # speed and 4.3e-10 on the distance (3.4e-12 while DOP853 ran it, which chattered on El
    # Centro below delta 0.3).
    W, x = strengthening_slide(a0, delta)
    empty = np.zeros((0, 0))
    res = reference_response(empty, empty, empty, 1000.0, np.full(round(T / DT) + 1, a0), DT,
                             "FM3", FAST, mu_s=SLOW, v_s=V_S, delta=delta, g=G)
    assert res.transitions == 1 and res.reversals == 0
    assert -res.state(T)[1] == pytest.approx(W, rel=rel)
    assert -res.base_disp_residual == pytest.approx(x, rel=rel)


# --- engine against the reference solver -------------------------------------------------------

MODELS = [(FM1, 0.05, 0.05, 1.0), (FM2, 0.05, 0.10, 1.0), (FM3, 0.05, 0.10, 1.0),
          (FM3, 0.08, 0.04, 1.0)]  # the last: velocity strengthening


@pytest.mark.parametrize("building", [rigid_block(1000.0), paper_sdof(0.5), paper_4story(),
                                      family_member(paper_4story(), storeys=8)],
                         ids=["N=0", "N=1", "N=4", "N=8"])
@pytest.mark.parametrize("radius", [math.inf, 2.0], ids=["flat", "pendulum"])
def test_engine_agrees_with_the_reference_solver_on_both_isolators(elcentro10, building, radius):
    # El Centro x 1.5, first 10 s, 4 segments per step. Measured at most 1.0e-5 over the
    # peaks (4 storeys, pendulum, FM3), 3.7e-6 on the flat slider; 3e-5 allowed (the issue
    # asks 1e-4). Transitions equal. Eight storeys: 1.05e-6 flat, 5.8e-7 on the pendulum.
    rec = elcentro10
    acc = rec.acc * 1.5
    c = np.array(MODELS)
    res = simulate(building, acc, rec.dt, c[:, 0], radius=radius, mu_d=c[:, 1], mu_s=c[:, 2],
                   delta=c[:, 3], substeps=4)
    for i, (model, mu_d, mu_s, delta) in enumerate(MODELS):
        ref = reference_response(building.M_f, building.K_f, building.C_f, building.base_mass,
                                 acc, rec.dt, NAMES[model], mu_d, mu_s=mu_s, v_s=0.0423,
                                 delta=delta, g=G, radius=radius)
        for name in PEAKS if building.n else PEAKS[:1]:
            assert res.peaks[name][i] == pytest.approx(getattr(ref, name), rel=3e-5), (MODELS[i], name)
        assert res.peaks["transitions"][i] == ref.transitions, MODELS[i]


# --- chattering at a slip start under a rising law with delta < 1 ------------------------------

@pytest.mark.parametrize("radius", [math.inf, 2.0], ids=["flat", "pendulum"])
def test_reference_solver_creeps_from_rest_under_a_rising_law_with_delta_0_3(elcentro, radius):
    # delta = 0.3: the law is so steep at rest that after a breakaway the base creeps below
    # round-off for milliseconds. Explicit steps dip the speed below zero there; read as halts
    # they stop the base, which breaks away again at once (more than 1000 events:
    # RuntimeError). The reference holds a creep slower than 1e-10 m/s and integrates the
    # slip with Radau (reference._Friction.creeps). It then agrees with the engine at its
    # default segments, which runs it without anomalies: measured 3.8e-6 flat, 1.3e-6 on the
    # pendulum (2.1e-7 and 3.9e-7 at 16 segments a step; against the DOP853 reference of
    # before, with a round-off touch instead of the hold, 9.5e-6 and 2.1e-5); 1e-5 allowed.
    # The engine counts two transitions more: a slip of 0.5 ms at t = 0.88 s, a creep that the
    # reference holds (the engine holds below 4.9e-11 m/s here: kernels/engine.py,
    # holding_limit).
    rec = load_record(str(elcentro), duration=3.0)
    empty = np.zeros((0, 0))
    ref = reference_response(empty, empty, empty, 1000.0, rec.acc, rec.dt, "FM3", 0.10,
                             mu_s=0.05, v_s=0.0423, delta=0.3, g=G, radius=radius)
    assert ref.transitions == 9
    res = simulate(rigid_block(1000.0), rec.acc, rec.dt, FM3, radius=radius, mu_d=0.10, mu_s=0.05,
                   delta=0.3)
    assert (res.peaks["transitions"][0], res.peaks["anomalies"][0]) == (11, 0)
    assert res.peaks["base_disp_max"][0] == pytest.approx(ref.base_disp_max, rel=1e-5)


def test_reference_solver_ends_a_creep_below_its_start_speed(elcentro, monkeypatch):
    # A slip from the hold starts at _CREEP_SPEED with friction at the holding force, so its
    # creep sits at that speed; ended there, a round-off dip below it halted the base, which
    # slid on at once from the same instant, forever (held below 1e-12 m/s at rtol 1e-12: more
    # than 1000 events in the interval at 0.62 s). It ends at half the start speed instead.
    # Measured against the default (1e-10 m/s, rtol 1e-10) on 1 s of El Centro: the same 5
    # transitions, the peak within 2.9e-10; 3e-9 allowed.
    rec = load_record(str(elcentro), duration=1.0)
    empty = np.zeros((0, 0))
    args = (empty, empty, empty, 1000.0, rec.acc, rec.dt, "FM3", 0.05)
    kw = dict(mu_s=0.03, v_s=0.1, delta=0.1, g=G)
    default = reference_response(*args, **kw)
    monkeypatch.setattr(reference, "_CREEP_SPEED", 1e-12)
    fine = reference_response(*args, rtol=1e-12, **kw)
    assert fine.transitions == default.transitions == 5
    assert fine.base_disp_max == pytest.approx(default.base_disp_max, rel=3e-9)


@pytest.mark.parametrize("radius", [math.inf, 2.0], ids=["flat", "pendulum"])
def test_engine_slides_fast_under_a_rising_law_with_delta_0_3_as_the_reference_solver(elcentro,
                                                                                       radius):
    # 10 s of El Centro, friction rising from 0.04 to 0.08 with delta = 0.3: the block slides
    # fast enough for the law to be nearly flat at mu_d, where a force says little about the
    # speed, so the collocation's first guess of its variable u comes from the speed there.
    # Measured against the reference solver: 3.5e-6 flat, 6.9e-7 on the pendulum (3.4e-5 and
    # 5.1e-5 against its DOP853 of before, which the Radau of its creeping law replaced);
    # 1e-5 allowed (guessing u from the force alone: 0.13 and 4.8e-3 off; the closed-form
    # modal factors on FM3's short steps instead of accurate_factors: 5.4 times the peak on
    # the pendulum).
    rec = load_record(str(elcentro), duration=10.0)
    empty = np.zeros((0, 0))
    ref = reference_response(empty, empty, empty, 1000.0, rec.acc, rec.dt, "FM3", 0.08,
                             mu_s=0.04, v_s=0.0423, delta=0.3, g=G, radius=radius)
    res = simulate(rigid_block(1000.0), rec.acc, rec.dt, FM3, radius=radius, mu_d=0.08, mu_s=0.04,
                   delta=0.3)
    assert (res.peaks["transitions"][0], res.peaks["anomalies"][0]) == (ref.transitions, 0)
    assert res.peaks["base_disp_max"][0] == pytest.approx(ref.base_disp_max, rel=1e-5)


@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3, 0.5])
def test_rising_law_on_a_rigid_block_follows_the_reference_solver_through_its_reversals(elcentro,
                                                                                        delta):
    # A rigid block (the lightest building) under all of El Centro, friction rising from 0.03
    # to 0.05 with v_s 0.1 m/s, at the default segments. After a reversal friction follows
    # |v|^delta, which the quadratic ramp follows only on segments over which the speed changes
    # little (RISING_SPEED_CHANGE). Measured against the reference solver: 6.5e-7, 6.4e-8,
    # 2.9e-8, 1.6e-6, 2.5e-7, 3.4e-7 and 2.0e-7 at delta 0.02, 0.05, 0.1, 0.2, 0.3, 0.4 and
    # 0.5; 5e-6 allowed. The suite runs the four that catch the bugs below between them:
    # the reference takes 30-60 s a delta, and all seven put the suite past its 15 min.
    # Without that rule, at 0.3 to 0.5: 3.0e-3, 6.3e-4 and 7.9e-5, without anomalies.
    # Without the engine's holding limit (holding_limit): 12 anomalies and 8.3e-3 off at
    # delta 0.1, one anomaly at 0.2. With the collocation's Newton in (|v| / v_s)^delta
    # instead of the log speed (rising_collocation): 5.5e-3 off at 0.02.
    rec = load_record(str(elcentro), duration=30.0)
    empty = np.zeros((0, 0))
    ref = reference_response(empty, empty, empty, 1000.0, rec.acc, rec.dt, "FM3", 0.05,
                             mu_s=0.03, v_s=0.1, delta=delta, g=G)
    res = simulate(rigid_block(1000.0), rec.acc, rec.dt, FM3, mu_d=0.05, mu_s=0.03, v_s=0.1,
                   delta=delta)
    assert res.peaks["anomalies"][0] == 0
    assert res.peaks["base_disp_max"][0] == pytest.approx(ref.base_disp_max, rel=5e-6)


@pytest.mark.parametrize("delta, radius, rel, rel_storey, residual", [
    (0.001, 2.0, 3e-8, 2e-7, 1e-8), (0.01, math.inf, 1e-6, 1e-8, 1e-7),
    (0.1, 2.0, 1e-7, 2e-7, 5e-9)], ids=["0.001-pendulum", "0.01-flat", "0.1-pendulum"])
def test_rising_law_at_small_delta_on_a_one_storey_building_follows_the_reference_solver(
        elcentro, delta, radius, rel, rel_storey, residual):
    # The paper's one-storey building of 0.5 s under all of El Centro, as above: at the
    # smallest delta run and study accept (runs.RISING_LAW_MIN_DELTA) on a pendulum of R = 2 m,
    # at 0.01 on the flat slider and at 0.1 on the pendulum. Both solvers hold a creep too slow
    # to move the base (the engine's holding_limit, the reference's _CREEP_SPEED), each in its
    # own way. Measured: base peak 8.7e-9, 2.5e-7 and 1.7e-8, the storey's peaks 6.8e-8,
    # 1.8e-9 and 4.5e-8, residual 4.3e-9, 2.5e-8 and 7.7e-10 m; allowed here a few times
    # above. (With slip segments on the grid of h_s / 2^m, engine.SLIP_LEVELS; before it,
    # 1.2e-9, 1.2e-6 and 2.0e-8, 7.2e-9, 9.7e-8 and 6.4e-8, 3.1e-9, 1.2e-7 and 7.6e-10 m.
    # The reference solver gives the same at rtol 1e-12.) Slip segments not halved on the speed the ramp gives (RISING_SPEED_CHANGE): the
    # flat slider's base peak 2.1e-4 off at 0.01. The slip leaving the hold at rest with
    # friction at F_s instead of at v_hold: 5.2e-5 off at 0.1 on the pendulum.
    rec = load_record(str(elcentro), duration=30.0)
    building = paper_sdof(0.5)
    ref = reference_response(building.M_f, building.K_f, building.C_f, building.base_mass,
                             rec.acc, rec.dt, "FM3", 0.05, mu_s=0.03, v_s=0.1, delta=delta, g=G,
                             radius=radius)
    res = simulate(building, rec.acc, rec.dt, FM3, radius=radius, mu_d=0.05, mu_s=0.03, v_s=0.1,
                   delta=delta)
    assert res.peaks["anomalies"][0] == 0
    assert res.peaks["base_disp_max"][0] == pytest.approx(ref.base_disp_max, rel=rel)
    for name in ("top_disp_max", "top_acc_max", "drift_max"):
        assert res.peaks[name][0] == pytest.approx(getattr(ref, name), rel=rel_storey), name
    assert res.peaks["base_disp_residual"][0] == pytest.approx(ref.base_disp_residual,
                                                               abs=residual)


RAMP = 0.5 * 0.01 * np.arange(301)  # ug'' = 0.5 t: breakaway at mu_s g / 0.5 = 0.98 s


@pytest.mark.parametrize("building, rel", [(rigid_block(1000.0), 1e-10), (paper_sdof(0.5), 1.5e-3)],
                         ids=["N=0", "N=1"])
@pytest.mark.parametrize("radius", [math.inf, 2.0], ids=["flat", "pendulum"])
def test_engine_creeps_from_a_slow_breakaway_under_a_rising_law(building, rel, radius):
    # delta = 0.5 after a slow breakaway: the base creeps where the steep law meets the
    # holding force. Newton's iterates cross v = 0 there; read as halts they stopped the base
    # again and again (32 events a segment: anomalies). One slip, as the reference solver
    # has it: measured 1.2e-11 (block), 4.4e-4 (one storey, pendulum) on the base's peak and
    # residual.
    res = simulate(building, RAMP, 0.01, FM3, radius=radius, mu_d=0.10, mu_s=0.05, delta=0.5)
    assert (res.peaks["transitions"][0], res.peaks["anomalies"][0]) == (1, 0)
    ref = reference_response(building.M_f, building.K_f, building.C_f, building.base_mass, RAMP,
                             0.01, "FM3", 0.10, mu_s=0.05, v_s=0.0423, delta=0.5, g=G,
                             radius=radius)
    assert ref.transitions == 1
    for q in ("base_disp_max", "base_disp_residual"):
        assert res.peaks[q][0] == pytest.approx(getattr(ref, q), rel=rel), q


# A rigid block after its slow breakaway under the ramp, delta < 0.5: its speed w obeys
#     dw/dt = 0.5 t - g mu(w) - (g / R) x,  dx/dt = w  (mu: Constantinou's law, as above),
# a stiff ODE whose slope in w is infinite at rest. Reference: scipy's Radau (implicit, with
# the Jacobian) from the quasi-static creep w0 = 1e-14 m/s (where mu(w0) g = 0.5 t): the base
# has slid under 1e-15 m by then, and the ODE forgets its start at once (two starts, 1e-14
# and 1e-13 m/s, agree to 2e-14).

def creeping_block(delta, radius, w0=1e-14, T=3.0):
    rise = G * (FAST - SLOW)
    s0 = 2.0 * rise * (1.0 - math.exp(-(w0 / V_S) ** delta))  # 0.5 s0 = g (mu(w0) - mu_s)
    kr = G / radius

    def f(t, y):
        z = max(y[0], 0.0) / V_S
        return [0.5 * t - G * FAST + rise * math.exp(-z ** delta) - kr * y[1], y[0]]

    def jac(t, y):
        z = max(y[0], 1e-300) / V_S
        return [[-rise * delta * z ** (delta - 1) / V_S * math.exp(-z ** delta), -kr], [1.0, 0.0]]

    t0 = SLOW * G / 0.5 + s0
    sol = integrate.solve_ivp(f, (t0, T), [w0, 0.0], method="Radau", jac=jac, rtol=1e-12,
                              atol=[1e-20, 1e-20])
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("delta", [0.1, 0.2, 0.3])
@pytest.mark.parametrize("radius", [math.inf, 2.0], ids=["flat", "pendulum"])
def test_engine_creeps_under_a_rising_law_below_delta_0_5_as_a_stiff_solver_integrates(delta, radius):
    # After the breakaway the base creeps far below round-off speed (1e-20 m/s and less at
    # first); the collocation in the law's variable u = (|v| / v_s)^delta follows it, and a
    # wrong-signed speed of round-off is not a halt: one slip, no anomalies. Measured against
    # the Radau solution above: at most 1.9e-10 on the final speed and distance; 1e-9 allowed.
    # (Before, Newton in the force overshot past v = 0 and the base stopped 32 times a segment.)
    w, x = creeping_block(delta, radius)
    w_other, x_other = creeping_block(delta, radius, w0=1e-13)
    assert x_other == pytest.approx(x, rel=1e-12)
    res = simulate(rigid_block(1000.0), RAMP, 0.01, FM3, radius=radius, mu_d=FAST, mu_s=SLOW,
                   v_s=V_S, delta=delta, history=[0])
    assert (res.peaks["transitions"][0], res.peaks["reversals"][0], res.peaks["anomalies"][0]) == (1, 0, 0)
    assert -res.histories[0]["base_vel"][-1] == pytest.approx(w, rel=1e-9)
    assert -res.peaks["base_disp_residual"][0] == pytest.approx(x, rel=1e-9)
