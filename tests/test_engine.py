"""The engine against physics: closed forms, energy balance, the independent reference solver
(analysis/reference.py) and the paper's Table 1. Each test says where its reference comes from.
"""
import math

import numpy as np
import pytest
import taichi as ti

from analysis.buildings import Building, G, paper_4story, paper_sdof, rigid_block
from analysis.motions.records import load_record
from analysis.reference import reference_response
import kernels.batch
from kernels.batch import Batch, PackedRecords, run_batch
from kernels.engine import peak_margin, simulate_kernel
from kernels.friction import FIXED, FM1, FM2, FM3
from kernels.modal import phase_systems

PEAKS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max")


def simulate(building, acc, dt, model, mu_d=0.05, mu_s=None, v_s=0.0423, delta=1.0, scale=1.0,
             **kw):
    """One or more simulations of one building on one record (parameters broadcast)."""
    p = np.broadcast_arrays(np.atleast_1d(model), mu_d, mu_s if mu_s is not None else mu_d,
                            v_s, delta, scale)
    batch = Batch(p[0].astype(int), p[1], p[2], p[3], p[4], np.zeros(len(p[0]), int), p[5])
    systems = phase_systems(building.M_f, building.K_f, building.C_f, building.base_mass)
    return run_batch(systems, PackedRecords.pack([(acc, dt)]), batch, **kw)


def transition_times(history):
    """Times of the rows where the phase changes (each event writes a row at its time)."""
    phase = history["phase"]
    return history["time"][1:][np.diff(phase) != 0]


def event_times(history):
    """Transitions, and reversals: slip rows where the base speed is set to exactly zero."""
    phase, v = history["phase"][1:], history["base_vel"][1:]
    changed = np.diff(history["phase"]) != 0
    return history["time"][1:][changed | ((phase == 1) & (v == 0.0))]


# --- a rigid block in closed form --------------------------------------------------------------

def block_events(acc, dt, mu_d, mu_s, g=G):
    """Exact stick/slip times of a rigid block on a piecewise-linear ground acceleration:
    stick while |ug''| <= mu_s g; in slip ub'' = -ug'' - d mu_d g, so over a record interval
    the base speed is a quadratic in time whose root is found in closed form."""
    events, phase, d, v = [], "stick", 0.0, 0.0
    for k in range(len(acc) - 1):
        t, a, s = k * dt, acc[k], (acc[k + 1] - acc[k]) / dt
        end = t + dt
        while t < end - 1e-15:
            if phase == "stick":
                # |a + s tau| reaches mu_s g within the interval?
                hits = [(sg * mu_s * g - a) / s for sg in (1, -1) if s != 0.0]
                hits = [h for h in hits if 0.0 < h <= end - t]
                if not hits:
                    break
                tau = min(hits)
                t, a = t + tau, a + s * tau
                phase, d, v = "slip", -math.copysign(1.0, a), 0.0
                events.append(("slip", t))
            else:
                # v(tau) = v - (a tau + s tau^2 / 2) - d mu_d g tau; next zero after 0
                c2, c1, c0 = -0.5 * s, -(a + d * mu_d * g), v
                roots = np.roots([c2, c1, c0]) if c2 != 0.0 else np.array([-c0 / c1])
                roots = sorted(r.real for r in roots if abs(r.imag) < 1e-12 and 1e-13 < r.real <= end - t)
                if not roots:
                    tau = end - t
                    v = c0 + c1 * tau + c2 * tau * tau
                    t, a = end, a + s * tau
                    break
                tau = roots[0]
                t, a, v = t + tau, a + s * tau, 0.0
                if abs(a) <= mu_s * g:
                    phase = "stick"
                    events.append(("stick", t))
                else:
                    d = -math.copysign(1.0, a)
                    events.append(("reverse", t))
    return events


@pytest.mark.parametrize("mu_s", [None, 0.3])
def test_rigid_block_breaks_away_when_a_ramp_reaches_mu_g_and_slides_as_a_cubic(mu_s):
    # ug'' = j t: the block holds until j t1 = mu g, then ub'' = -j t + mu g, so
    # ub(t) = -(j / 6) (t - t1)^3 (closed form) and it never stops while ug'' grows.
    # FM1 breaks away at mu_d whatever mu_s it is handed (eq. 1).
    j, mu, dt = 2.0, 0.1, 0.01
    acc = j * dt * np.arange(301)
    res = simulate(rigid_block(1000.0), acc, dt, FM1, mu_d=mu, mu_s=mu_s, history=[0])
    t1 = mu * G / j
    h = res.histories[0]
    assert transition_times(h) == pytest.approx([t1], abs=1e-10)
    T = dt * 300
    assert res.peaks["base_disp_residual"][0] == pytest.approx(-(j / 6) * (T - t1) ** 3, rel=1e-9)
    assert res.peaks["slip_time"][0] == pytest.approx(T - t1, abs=1e-10)
    assert np.isnan(res.peaks["top_acc_max"][0])


@pytest.mark.parametrize("model, mu_s, A", [(FM1, 0.1, 2.0), (FM1, 0.1, 1.2), (FM2, 0.15, 1.6)])
def test_rigid_block_under_a_sinusoid_sticks_and_slips_at_the_closed_form_times(model, mu_s, A):
    # A = 2 m/s^2 > 2 mu g: the block reverses at every halt; smaller A: it sticks each time.
    w, dt = 2.0 * math.pi, 0.01
    acc = A * np.sin(w * dt * np.arange(501))
    exact = block_events(acc, dt, 0.1, mu_s if model == FM2 else 0.1)
    res = simulate(rigid_block(1000.0), acc, dt, model, mu_d=0.1, mu_s=mu_s, history=[0])
    kinds = [k for k, _ in exact]
    assert len(exact) >= 9
    assert res.peaks["transitions"][0] == kinds.count("slip") + kinds.count("stick")
    assert res.peaks["reversals"][0] == kinds.count("reverse")
    np.testing.assert_allclose(event_times(res.histories[0]), [t for _, t in exact],
                               rtol=0, atol=1e-10)


# --- fixed base in closed form -----------------------------------------------------------------

def test_fixed_base_sdof_under_a_step_peaks_at_twice_the_static_response():
    # undamped SDOF, ug'' = a0 from t = 0: u(t) = -(a0 / w^2)(1 - cos w t), so the peak
    # displacement is 2 a0 / w^2 and the peak absolute acceleration w^2 |u| = 2 a0. The peak
    # falls between samples (t = pi / w): it comes from the Hermite interpolant, O(h^4).
    b = Building("sdof", (1000.0,), (4.0e5,), 1000.0, damping_ratio=0.0)
    w = math.sqrt(4.0e5 / 1000.0)
    a0 = 1.5
    res = simulate(b, np.full(201, a0), 0.01, FIXED)
    assert res.peaks["top_disp_max"][0] == pytest.approx(2 * a0 / w ** 2, rel=1e-7)
    assert res.peaks["top_acc_max"][0] == pytest.approx(2 * a0, rel=1e-7)
    assert res.peaks["base_disp_max"][0] == 0.0


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_a_peak_between_record_samples_is_found_on_the_exact_response_to_1e_9(zeta):
    # SDOF under a step ug'' = a0: u(t) = -(a0 / w^2) [1 - e^(-zeta w t) (cos wd t + zeta /
    # sqrt(1 - zeta^2) sin wd t)], whose first peak is at t = pi / wd: (a0 / w^2) (1 +
    # e^(-zeta pi / sqrt(1 - zeta^2))), undamped 2 a0 / w^2 with the absolute acceleration
    # w^2 |u| = 2 a0 there. wd is set so that the peak falls in the middle of the 0.02 s
    # segment [0.30, 0.32] s: the segment's end values are 2.6e-3 below it (measured with the
    # search switched off); the search on the closed-form response leaves 7e-16 (measured).
    wd = math.pi / 0.31
    w = wd / math.sqrt(1.0 - zeta ** 2)
    m, a0 = 1000.0, 1.5
    b = Building("sdof", (m,), (m * w * w,), 1000.0, damping_ratio=zeta)
    res = simulate(b, np.full(21, a0), 0.02, FIXED)
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2))
    assert res.peaks["top_disp_max"][0] == pytest.approx(a0 / w ** 2 * (1.0 + overshoot), rel=1e-9)
    if zeta == 0.0:
        assert res.peaks["top_acc_max"][0] == pytest.approx(2.0 * a0, rel=1e-9)


# --- the paper's building under El Centro --------------------------------------------------------

@pytest.fixture(scope="module")
def elcentro30(elcentro):
    return load_record(str(elcentro), duration=30.0)


def test_energy_balance_closes_to_1e_6_of_the_input(elcentro30):
    # input = kinetic + strain + viscous + friction (relative motion). The motion is exact;
    # what is left is the quadrature of the energy integrals (fourth order in the segment
    # length), so the check runs on 8 segments per record step.
    rec = elcentro30
    res = simulate(paper_4story(), rec.acc, rec.dt, [FM1, FM2, FM3, FIXED], mu_d=0.05,
                   mu_s=[0.05, 0.1, 0.1, 0.1], substeps=8)
    assert np.all(res.peaks["energy_input"] > 0)
    assert np.all(res.peaks["energy_error"] < 1e-6), res.peaks["energy_error"]


def test_fm3_energy_balance_takes_each_slip_segments_own_friction_rate(elcentro30):
    # The corrected trapezoid rule needs the friction power's rate at a slip segment's start
    # under that segment's own ramp (s1 ub' + F ub''), not the last segment's at its end (the
    # two ramps' slopes differ). Over 100 FM3 cases as the bench draws them, at 2 segments a
    # record step (FM3's slip segments of 0.01 s), the median error measured 1.3e-6; with
    # the last segment's rate 1.6e-5 (at 8 segments 1.1e-7 against 3.6e-7, both below the
    # check above; at 1 segment 4.4e-5 against 2.6e-5, where the errors cancel). 4e-6 allowed.
    rec = elcentro30
    rng = np.random.default_rng(3)
    mu_d = rng.uniform(0.02, 0.10, 100)
    res = simulate(paper_4story(), rec.acc, rec.dt, FM3, mu_d=mu_d,
                   mu_s=mu_d * rng.uniform(1.5, 2.5, 100), scale=rng.uniform(0.5, 2.0, 100),
                   substeps=2)
    assert np.median(res.peaks["energy_error"]) < 4e-6


CASES = [  # (model, mu_d, mu_s, v_s, delta, intensity factor)
    (FM1, 0.05, 0.05, 0.08, 1.0, 1.0), (FM2, 0.05, 0.10, 0.0423, 1.0, 1.0),
    (FM3, 0.05, 0.10, 0.0423, 1.0, 1.0), (FM2, 0.02, 0.05, 0.0423, 1.0, 2.0),
    (FM3, 0.10, 0.15, 0.08, 1.0, 0.5), (FIXED, 0.05, 0.05, 0.08, 1.0, 1.0),
    # FM3 off the paper's delta = 1: computing |v / v_s|^delta as |v / v_s| moves the peaks of
    # these two by 1.5-9 %
    (FM3, 0.05, 0.10, 0.0423, 0.5, 1.0), (FM3, 0.05, 0.10, 0.0423, 2.0, 1.0),
]


def test_peaks_agree_with_the_reference_solver_to_3e_4(elcentro30):
    # Measured: at most 8.2e-5 (FM3, delta = 2, base displacement) over these runs and the
    # four peaks at the default segment (FM1/FM2: 3e-10); 3e-4 allowed.
    rec = elcentro30
    b = paper_4story()
    c = np.array(CASES)
    res = simulate(b, rec.acc, rec.dt, c[:, 0], mu_d=c[:, 1], mu_s=c[:, 2], v_s=c[:, 3],
                   delta=c[:, 4], scale=c[:, 5])
    names = {FIXED: "fixed", FM1: "FM1", FM2: "FM2", FM3: "FM3"}
    for i, (model, mu_d, mu_s, v_s, delta, IF) in enumerate(CASES):
        ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, rec.acc * IF, rec.dt,
                                 names[model], mu_d, mu_s, v_s, delta)
        for name in PEAKS:
            if model == FIXED and name == "base_disp_max":
                continue
            assert res.peaks[name][i] == pytest.approx(getattr(ref, name), rel=3e-4), (CASES[i], name)
        assert res.peaks["transitions"][i] == ref.transitions, CASES[i]


def test_a_holding_force_that_dips_inside_a_segment_breaks_away_at_its_first_crossing(elcentro30):
    # Two of `stickslip bench`'s cases (seed 0) whose holding force reaches F_s, falls back and
    # reaches it again inside one segment. The event search, from a guess found by Newton
    # from the segment's end, took the later crossing and missed a slip: FM1 169 transitions
    # against the reference solver's 171, FM3 148 against 150 and its peaks 2.0e-3 off. The
    # guess is now the interpolant's first root. Measured: every FM1 event within 1.2e-10 s
    # of the reference's (5e-10 allowed), FM3's peaks within 1.2e-5 (5e-5 allowed).
    rec, b = elcentro30, paper_4story()
    for model, name, mu_d, mu_s, scale in (
            (FM1, "FM1", 0.06660018013881529, 0.06660018013881529, 1.8960318810450763),
            (FM3, "FM3", 0.031647787205414515, 0.056716441165737624, 1.4171606032562645)):
        res = simulate(b, rec.acc, rec.dt, model, mu_d=mu_d, mu_s=mu_s, scale=scale, history=[0])
        ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, rec.acc * scale, rec.dt, name,
                                 mu_d, mu_s, 0.0423, 1.0)
        assert res.peaks["transitions"][0] == ref.transitions, name
        if model == FM1:
            np.testing.assert_allclose(event_times(res.histories[0]), [t for t, _ in ref.events],
                                       rtol=0, atol=5e-10)
        else:
            for peak in PEAKS:
                assert res.peaks[peak][0] == pytest.approx(getattr(ref, peak), rel=5e-5), peak


def test_every_fm3_slip_start_is_refined_whatever_the_sign_of_its_round_off(elcentro30):
    # At a slip start the base speed is 0 exactly and its acceleration is round-off. The
    # stiffness rule read the Stribeck law's slope there as 0 whenever that round-off was
    # negative, and left the first slip segment whole: in this `stickslip bench` case (seed 0,
    # simulation 5929) a halt came 3.5e-5 s early and the base displacement peak was 1.5e-3
    # off the reference solver. Refined at every slip start: 2.0e-5 (measured); 1e-4 allowed.
    rec = elcentro30
    b = paper_4story()
    mu_d, mu_s, IF = 0.09121991433119803, 0.21846645904090356, 1.9690704542349355
    res = simulate(b, rec.acc, rec.dt, FM3, mu_d=mu_d, mu_s=mu_s, scale=IF)
    ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, rec.acc * IF, rec.dt, "FM3", mu_d,
                             mu_s, 0.0423, 1.0)
    for name in PEAKS:
        assert res.peaks[name][0] == pytest.approx(getattr(ref, name), rel=1e-4), name


# Table 1 of the paper: FM1 peaks (base displacement m, top floor displacement rel. base m,
# top floor absolute acceleration m/s^2), El Centro S00E, first 30 s.
TABLE_1 = {
    (0.5, 0.02): (0.0372, 0.0037, 1.1814), (0.5, 0.05): (0.0208, 0.0067, 2.1393),
    (0.5, 0.10): (0.0211, 0.0119, 3.3431), (1.0, 0.02): (0.1445, 0.0043, 1.3354),
    (1.0, 0.05): (0.0586, 0.0080, 2.7630), (1.0, 0.10): (0.0416, 0.0134, 4.2785),
    (2.0, 0.02): (0.5623, 0.0052, 1.5958), (2.0, 0.05): (0.1986, 0.0104, 3.4432),
    (2.0, 0.10): (0.1172, 0.0160, 5.5261),
}
# Published values that the reproduction misses by more than 1 %, and why.
TABLE_1_EXCEPTIONS = {
    # The independent reference solver gives 0.00504 m too (tests/test_reference.py's run and
    # this engine agree to 1e-4): the paper's 0.0052 is 3 % higher. This is the run with most
    # reversals (~18), the most sensitive to how the original integrator located them.
    (2.0, 0.02, 1): 0.035,
}


def test_table_1_of_the_paper_within_1_percent(elcentro30):
    rec = elcentro30
    keys = list(TABLE_1)
    res = simulate(paper_4story(), rec.acc, rec.dt, FM1, mu_d=[k[1] for k in keys],
                   scale=[k[0] for k in keys])
    for i, key in enumerate(keys):
        for j, name in enumerate(PEAKS[:3]):
            tol = TABLE_1_EXCEPTIONS.get((*key, j), 0.01)
            assert res.peaks[name][i] == pytest.approx(TABLE_1[key][j], rel=tol), (key, name)


# --- batching and compilation ---------------------------------------------------------------------

# a batch of every friction family: Coulomb (FM1, FM2, FIXED), FM3 decaying (mu_s > mu_d) and
# FM3 rising (mu_s < mu_d), each run by a kernel of its own (kernels/engine.py)
MIXED = [(FM1, 0.1), (FM2, 0.1), (FM3, 0.1), (FIXED, 0.1), (FM3, 0.04)]


def test_taichis_offline_cache_has_room_for_every_kernel_a_machine_compiles():
    # Taichi's default cap, 100 MB, holds about 60 of the engine's kernels (0.2-2 MB each):
    # past it a process's exit deletes a quarter of the cache, the least recently used, and
    # those kernels compile again in the next run (engine.OFFLINE_CACHE_BYTES; README, Engine:
    # Compilation)
    from taichi.lang import impl
    assert impl.current_cfg().offline_cache_max_size_of_files >= 2 ** 30


def test_one_batch_mixes_models_and_equals_separate_launches(elcentro30):
    rec = elcentro30
    models, mu_s = zip(*MIXED)
    together = simulate(paper_4story(), rec.acc, rec.dt, list(models), mu_s=np.array(mu_s))
    for i, (m, s) in enumerate(MIXED):
        alone = simulate(paper_4story(), rec.acc, rec.dt, m, mu_s=s)
        for name in PEAKS:
            assert together.peaks[name][i] == alone.peaks[name][0]


def test_a_history_in_a_batch_is_its_simulations_own(elcentro30):
    # a batch runs as one launch per friction family, the kernel's workers taking its
    # simulations in any order: the history slots go with their simulations, as the outputs do
    rec = elcentro30
    models, mu_s = zip(*MIXED)
    together = simulate(paper_4story(), rec.acc, rec.dt, list(models), mu_s=np.array(mu_s),
                        history=[4, 2, 0])
    for i in (4, 2, 0):
        alone = simulate(paper_4story(), rec.acc, rec.dt, models[i], mu_s=mu_s[i], history=[0])
        for column, values in alone.histories[0].items():
            assert np.array_equal(together.histories[i][column], values), (models[i], column)


def test_logging_a_history_leaves_the_simulations_peaks_bit_for_bit(elcentro30):
    # plain segments run in a loop of their own (kernels/engine.py), which rounds differently
    # from the general loop at 1e-15: a simulation whose history is logged must take the same
    # loops as one whose is not (before the plain loop logged rows, those ran in the general
    # loop only: peaks 3e-15 apart)
    rec = elcentro30
    models, mu_s = zip(*MIXED)
    plain = simulate(paper_4story(), rec.acc, rec.dt, list(models), mu_s=np.array(mu_s))
    logged = simulate(paper_4story(), rec.acc, rec.dt, list(models), mu_s=np.array(mu_s),
                      history=list(range(len(MIXED))))
    for name in PEAKS + ("energy_error", "slip_time"):
        assert np.array_equal(plain.peaks[name], logged.peaks[name]), name


def test_a_full_list_of_segments_to_search_is_an_anomaly_never_a_lower_peak(elcentro30, monkeypatch):
    # simulate_kernel keeps the segments whose peak inside may raise a peak, CANDIDATES rows
    # a simulation, for refine_kernel to search; when the rows are full it drops those that
    # can no longer raise theirs, and a segment it still cannot keep counts as an anomaly.
    # Measured on these runs: with 8 rows FM2 runs out (2 anomalies) and the other three give
    # the peaks of 32 rows bit for bit; with 4 rows all four run out, their peaks up to 2.8e-3
    # low; without the drops 8 rows would hold a sixth of the segments a run keeps (~50).
    rec = elcentro30
    models = [FM1, FM2, FM3, FIXED]
    full = simulate(paper_4story(), rec.acc, rec.dt, models, mu_s=0.1)
    monkeypatch.setattr(kernels.batch, "CANDIDATES", 8)
    short = simulate(paper_4story(), rec.acc, rec.dt, models, mu_s=0.1)
    assert np.all(full.peaks["anomalies"] == 0)
    assert np.any(short.peaks["anomalies"] > 0)
    for i in np.nonzero(short.peaks["anomalies"] == 0)[0]:
        for name in PEAKS:
            assert short.peaks[name][i] == full.peaks[name][i], (models[i], name)


@ti.kernel
def margins_kernel(tau: ti.types.ndarray(), margin: ti.types.ndarray()):
    """The engine's peak_margin of each segment length."""
    for i in range(tau.shape[0]):
        margin[i] = peak_margin(tau[i])


def kept_rows(monkeypatch, *args, **kw):
    """The rows simulate_kernel kept for refine_kernel in a run of `simulate`, each with the
    true extremum of its segment: refine_kernel run on the row alone, against a peak of 0."""
    seen = {}
    refine = kernels.batch.refine_kernel

    def spy(*a):
        seen["args"] = [x.copy() if isinstance(x, np.ndarray) else x for x in a]
        return refine(*a)

    monkeypatch.setattr(kernels.batch, "refine_kernel", spy)
    simulate(*args, **kw)
    a = seen["args"]  # refine_kernel's: ..., building 13, model 14, cand 15, cand_len 16, out 17
    cand, count, out = a[15], a[16], a[17]
    rows = np.concatenate([cand[i, :count[i]] for i in range(len(count))])
    sim = np.repeat(np.arange(len(count)), count)
    alone = np.zeros((len(rows),) + cand.shape[1:])
    alone[:, 0] = rows
    true = np.zeros((len(rows), out.shape[1]))
    refine(*a[:13], a[13][sim].copy(), a[14][sim].copy(), alone,
           np.ones(len(rows), dtype=np.int32), true)
    return rows, true[np.arange(len(rows)), np.minimum(rows[:, 0].astype(int), 3)]


def test_the_peak_margin_covers_the_interpolants_error_at_every_segment_length(elcentro30,
                                                                               monkeypatch):
    # A kept segment's interpolant extremum against its true one (kernels/engine.py,
    # PEAK_MARGIN): the error goes as the segment's length to the fourth power. Measured on
    # these 40 FM1 runs at 1, 2 and 4 segments a step (700-790 whole segments each): at most
    # 1.5e-3, 1.0e-4 and 6.2e-6 of the peak at 0.02, 0.01 and 0.005 s, 0.30 to 0.32 of the
    # margin; half of it allowed. With the margin as the length's fifth power this fails
    rec = elcentro30
    rng = np.random.default_rng(1)
    mu_d, scale = rng.uniform(0.02, 0.10, 40), rng.uniform(0.5, 2.0, 40)
    for substeps in (1, 2, 4):
        rows, true = kept_rows(monkeypatch, paper_4story(), rec.acc, rec.dt, FM1, mu_d=mu_d,
                               scale=scale, substeps=substeps)
        tau = rows[:, 3]
        margin = np.zeros(len(tau))
        margins_kernel(tau.copy(), margin)
        error = np.abs(np.abs(rows[:, 1]) - true) / true
        full = np.isclose(tau, rec.dt / substeps)
        assert full.sum() > 600  # the whole segments: most rows
        assert np.all(error < 0.5 * margin), (substeps, np.max(error / margin))


def test_short_slip_segments_keep_no_rows_that_cannot_raise_a_peak(elcentro, monkeypatch):
    # The 977th of 1 000 cases drawn as in the rising-law graze test above (seed 0), at delta
    # 0.05, over El Centro's first 2 s: its slip segments (0.01 s and halved) kept a row
    # wherever the interpolant's extremum came within 0.5 % of the running peak, though it is
    # within 1e-4 there (the margin of 0.02 s at every length): 27 segments found the rows
    # full, 27 anomalies (the run's results "suspect"), in 4 of those 1 000 runs at 0.05.
    # With the margin by length none, and the peaks of 256 rows bit for bit
    rec = load_record(str(elcentro), duration=2.0)
    case = dict(mu_d=0.09546883429107521, mu_s=0.03990044646607455, scale=0.7260287977178168,
                delta=0.05)
    res = simulate(paper_4story(), rec.acc, rec.dt, FM3, **case)
    monkeypatch.setattr(kernels.batch, "CANDIDATES", 256)
    roomy = simulate(paper_4story(), rec.acc, rec.dt, FM3, **case)
    assert res.peaks["anomalies"][0] == roomy.peaks["anomalies"][0] == 0
    for name in PEAKS:
        assert res.peaks[name][0] == roomy.peaks[name][0], name


def test_buildings_are_data_one_kernel_per_storey_count():
    acc = np.sin(np.arange(201) * 0.05)
    before = len(simulate_kernel._primal.compiled_kernels)
    for k in range(24):  # 24 different four-storey buildings
        b = Building(f"b{k}", (300.0 + 10 * k,) * 4, (5e5 + 1e4 * k,) * 4, 400.0 + k)
        simulate(b, acc, 0.01, FM2, mu_s=0.1)
    simulate(paper_sdof(0.5), acc, 0.01, FM1)
    simulate(rigid_block(), acc, 0.01, FM1)  # N = 0 shares the one-storey kernel
    # at most one new kernel per storey count (4 and 1), whatever the buildings
    assert len(simulate_kernel._primal.compiled_kernels) - before <= 2


def test_the_front_end_parses_again_after_cpythons_recursion_depth_miscount(monkeypatch):
    # CPython 3.11 raised "AST constructor recursion depth mismatch" once in `make test`, in a
    # cluster worker's Taichi thread parsing the kernel (python/cpython#106905): Taichi's
    # parse must go through kernels/frontend.py, which parses again on that error only
    import ast
    from taichi.lang import kernel_impl
    from kernels import frontend

    frontend.install()
    real, calls = ast.parse, []

    def miscounting(source, *args, **kwargs):
        calls.append(source)
        if len(calls) == 1:
            raise SystemError("AST constructor recursion depth mismatch (before=48, after=69)")
        return real(source, *args, **kwargs)

    monkeypatch.setattr(ast, "parse", miscounting)
    tree = kernel_impl.ast.parse("x = 1")
    assert isinstance(tree, ast.Module) and calls == ["x = 1", "x = 1"]

    def failing(source, *args, **kwargs):
        raise SystemError("another error")

    monkeypatch.setattr(ast, "parse", failing)
    with pytest.raises(SystemError, match="another error"):
        kernel_impl.ast.parse("x = 1")


def test_the_memoised_front_end_gives_taichi_s_own_source_excerpts(taichi, monkeypatch):
    # kernels.frontend memoises the source excerpt Taichi formats for each node it transforms
    # (for a compile error's message): building a kernel that inlines the same functions from
    # several places and lines, every excerpt handed out equals the one Taichi formats for
    # that node. A key without the node's columns fails (nodes on one line share the rest)
    import taichi as ti
    from taichi.lang.ast import ast_transformer_utils
    from kernels import frontend
    from kernels.propagate import hermite_extremum, modal_factors

    checked = []

    def both(ctx, node):
        text = frontend.pos_info(ctx, node)
        checked.append(text == frontend._taichi_pos_info(ctx, node))
        return text

    monkeypatch.setattr(ast_transformer_utils.ASTTransformerContext, "get_pos_info", both)

    @ti.kernel
    def excerpts(q: ti.types.ndarray(), out: ti.types.ndarray()):
        for _ in range(1):
            lc = ti.Matrix.zero(ti.f64, 2, 4)
            lc[0, 0], lc[0, 1], lc[1, 0], lc[1, 1] = q[0], q[1], q[2], q[3]
            f1, f2 = modal_factors(2, lc, q[0]), modal_factors(2, lc, q[1])
            a, b = hermite_extremum(q[0], q[1], q[2], q[3], 0.1), hermite_extremum(q[3], q[2], q[1], q[0], 0.2)
            out[0] = f1[0, 0] + f2[1, 1] + a[0] + b[1]

    excerpts(np.array([-0.1, 2.0, 0.3, -0.5]), np.zeros(1))
    assert len(checked) > 1000 and all(checked)


def test_unrolled_loops_are_unrolled_up_to_unrolled_storeys_and_run_at_run_time_beyond(taichi):
    # kernels/frontend.py: `for j in unrolled(n, ...)` is ti.static(range(...)) for n up to
    # UNROLLED_STOREYS (j a compile-time int: it can index a Python tuple) and a run-time
    # range(...) beyond, over the same range either way. Unrolled always, or never, this fails
    import taichi as ti
    from kernels.frontend import UNROLLED_STOREYS, unrolled

    @ti.kernel
    def probe(n: ti.template(), out: ti.types.ndarray()):
        for _ in range(1):
            for j in unrolled(n, 1, 4):
                if ti.static(isinstance(j, int)):
                    out[j] = 10.0 + (1.0, 2.0, 3.0, 4.0)[j]
                else:
                    out[j] = 20.0 + j

    for n, expected in ((UNROLLED_STOREYS, [0, 12, 13, 14, 0]), (UNROLLED_STOREYS + 1, [0, 21, 22, 23, 0])):
        out = np.zeros(5)
        probe(n, out)
        np.testing.assert_array_equal(out, expected)
    with pytest.raises(TypeError, match="loop of Taichi code"):
        unrolled(4, 8)


def test_a_building_taller_than_unrolled_storeys_agrees_with_the_reference_solver(elcentro30):
    # Nine storeys: its kernels run their loops over the storeys at run time (kernels/frontend.py,
    # UNROLLED_STOREYS), which no other test's building does. FM1 and FM2 under 10 s of El
    # Centro against the independent reference solver (rtol 1e-10): the same transitions (35
    # and 20), peaks measured within 6.3e-11; 5e-10 allowed
    from analysis.buildings import family_member
    from kernels.frontend import UNROLLED_STOREYS

    b = family_member(paper_4story(), storeys=9)
    assert b.n > UNROLLED_STOREYS
    rec = elcentro30
    acc = rec.acc[:round(10.0 / rec.dt) + 1]
    res = simulate(b, acc, rec.dt, np.array([FM1, FM2]), mu_d=0.05, mu_s=np.array([0.05, 0.1]), scale=1.5)
    for i, (name, mu_s) in enumerate((("FM1", 0.05), ("FM2", 0.1))):
        ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, acc * 1.5, rec.dt, name, 0.05, mu_s)
        assert res.peaks["transitions"][i] == ref.transitions, name
        for peak in PEAKS:
            assert res.peaks[peak][i] == pytest.approx(getattr(ref, peak), rel=5e-10), (name, peak)


# --- FM3's stiffness test ----------------------------------------------------------------------

def test_above_the_calm_speed_no_slip_segment_is_stiff_and_just_above_it_nearly_is(taichi):
    # stiffness skips the Stribeck law above calm_speed, from the bound (F_s - F_d) e^(-v/v_s)
    # h_s / v_s on |dF/dv| tau (delta = 1): over speeds from 1e-4 to 1 m/s, accelerations
    # and segments of h_s to h_s / 8, the halving decision must be the one without the skip;
    # and the bound must be tight: at v_calm, over h_s at a constant speed, the stiffness is
    # 1 / 1.01 of the limit (the bound's margin: 0.990 in closed form), 0.98 allowed. The
    # start speed's slope that a segment's halvings carry over (k0, taken at h_s) must give
    # the stiffness taken afresh, bit for bit.
    import taichi as ti
    from kernels.engine import STIFFNESS_TAU, calm_speed, stiffness

    m_b, m_t, h_s, vs = 1.0, 5.0, 0.01, 0.0423
    F_d, F_s = 0.05 * m_t * G, 0.10 * m_t * G
    rng = np.random.default_rng(3)
    v = np.concatenate([np.geomspace(1e-4, 1.0, 4000), -np.geomspace(1e-4, 1.0, 4000)])
    ab = rng.uniform(-5.0, 5.0, len(v))
    tau = h_s / 2.0 ** rng.integers(0, 4, len(v))
    out = np.zeros((3, len(v)))
    edge = np.zeros(2)

    @ti.kernel
    def both(v: ti.types.ndarray(), ab: ti.types.ndarray(), tau: ti.types.ndarray(),
             out: ti.types.ndarray(), edge: ti.types.ndarray()):
        v_calm = calm_speed(F_d, F_s, vs, 1.0, m_b, h_s)
        for i in range(v.shape[0]):
            d = 1.0 if v[i] > 0.0 else -1.0
            out[0, i], _ = stiffness(d, v[i], ab[i], tau[i], F_d, F_s, vs, 1.0, ti.math.inf, -1.0)
            out[1, i], _ = stiffness(d, v[i], ab[i], tau[i], F_d, F_s, vs, 1.0, v_calm, -1.0)
            _, k0 = stiffness(d, v[i], ab[i], h_s, F_d, F_s, vs, 1.0, ti.math.inf, -1.0)
            out[2, i], _ = stiffness(d, v[i], ab[i], tau[i], F_d, F_s, vs, 1.0, v_calm, k0)
        edge[0] = v_calm
        edge[1], _ = stiffness(1.0, v_calm, 0.0, h_s, F_d, F_s, vs, 1.0, ti.math.inf, -1.0)

    both(v, ab, tau, out, edge)
    limit = STIFFNESS_TAU * m_b
    assert np.array_equal(out[0] > limit, out[1] > limit)
    assert np.array_equal(out[2], out[1])
    assert (out[1] > limit).sum() > 100 and (out[0] <= limit).sum() > 100  # both kinds seen
    assert (np.abs(v) > edge[0]).sum() > 1000  # and many skipped
    assert 0.98 * limit < edge[1] <= limit

# --- the kernels' own cos and sin ---------------------------------------------------------------

def test_inlined_cos_and_sin_are_within_an_ulp_of_numpys(taichi):
    # cos_sin reduces b by pi / 2 in two parts and sums Taylor polynomials: measured against
    # numpy (libm, correctly rounded or nearly) 2.2e-16 at most (one ulp at 1), over random
    # arguments to 2e5, the quarter turns and tiny ones; 4.5e-16 allowed. With pi / 2 in one
    # part (what fast math's reassociation made of the two before n went through an integer)
    # b = 17 was 2.5e-15 off and b = 1e5 1e-11; without the quarter turns' signs, 2; reduced
    # up to 1e9 instead of 1e5, as far off as PIO2_LO's own rounding times n.
    import taichi as ti
    from kernels.elementary import cos_sin

    rng = np.random.default_rng(1)
    b = np.concatenate([rng.uniform(-20.0, 20.0, 100_000), rng.uniform(-2e5, 2e5, 2000),
                        rng.uniform(-1e-3, 1e-3, 1000), np.arange(-40, 41) * np.pi / 4,
                        rng.uniform(1e5, 1e12, 2000), [0.0, 1e-300, -1e-300]])  # libm's above 1e5
    c, s = np.zeros_like(b), np.zeros_like(b)

    @ti.kernel
    def both(b: ti.types.ndarray(), c: ti.types.ndarray(), s: ti.types.ndarray()):
        for i in range(b.shape[0]):
            c[i], s[i] = cos_sin(b[i])

    both(b, c, s)
    assert np.abs(c - np.cos(b)).max() < 4.5e-16
    assert np.abs(s - np.sin(b)).max() < 4.5e-16
    tiny = np.abs(b) < 1e-3
    assert np.array_equal(s[tiny], np.sin(b[tiny]))  # sin b = b to the last bit there


# --- the event search's shifted modal factors ----------------------------------------------------

def test_factors_shifted_by_the_series_equal_the_factors_computed_afresh(taichi):
    # factors_near takes e^{lam t} from e^{lam t0} by 5 terms of the series of e^{lam (t - t0)}:
    # at |lam (t - t0)| = SHIFT_MAX its truncation is (1e-3)^5 / 120 ~ 1e-17, so it matches
    # modal_factors to round-off: measured 1.1e-16 of the largest factor; 1e-14 allowed (with
    # 4 terms the series is 4e-14 off, with 3 terms 1.6e-10, with 2 terms 4.7e-7: measured).
    import taichi as ti
    from kernels.propagate import SHIFT_MAX, factors_near, modal_factors

    lam = np.array([[-0.3, 20.0], [-2.0, 95.0], [-0.01, 3.0]])  # (re, im) of three modes
    lam_c = np.zeros((3, 4))
    lam_c[:, :2] = lam
    inv = 1.0 / (lam[:, 0] + 1j * lam[:, 1])
    lam_c[:, 2], lam_c[:, 3] = inv.real, inv.imag
    t0 = 0.0137
    t = t0 + 0.999 * SHIFT_MAX / np.abs(lam[:, 0] + 1j * lam[:, 1]).max()
    out = np.zeros((2, 3, 8))

    @ti.kernel
    def both(lam_in: ti.types.ndarray(), t0: ti.f64, t: ti.f64, out: ti.types.ndarray()):
        for _ in range(1):
            lc = ti.Matrix.zero(ti.f64, 3, 4)
            for k in ti.static(range(3)):
                for c in ti.static(range(4)):
                    lc[k, c] = lam_in[k, c]
            fresh = modal_factors(3, lc, t)
            near = factors_near(3, lc, modal_factors(3, lc, t0), t0, t)
            for k in ti.static(range(3)):
                for c in ti.static(range(8)):
                    out[0, k, c] = fresh[k, c]
                    out[1, k, c] = near[k, c]

    both(lam_c, t0, t, out)
    assert np.abs(out[1] - out[0]).max() <= 1e-14 * np.abs(out[0]).max()


@pytest.mark.parametrize("isolator, phase", [("flat", "stick"), ("flat", "slip"), ("pendulum", "slip")])
def test_an_events_taylor_step_equals_the_closed_form_propagation(taichi, isolator, phase):
    # locate_event's last step (under constant friction, and at FM3's breakaways) takes the
    # state eps past its last Newton iterate by its Taylor series to eps^2 (taylor_state,
    # |lam| eps < TAYLOR_MAX). The closed form (advance, with accurate_factors: full
    # precision on tiny steps, tested above) is the reference. At |lam| eps = TAYLOR_MAX the
    # series' first term left out is (1e-5)^3 / 6 ~ 2e-16 of the state: measured 2.8e-16 of
    # its largest entry at most; 1e-15 allowed. Each mutant measured: without an eps^2 term
    # the floors are 1.5e-12 to 6e-11 off, the modal state 1.2e-11, the base speed 6e-12;
    # without the input's rate in the jerk 2e-13 to 1.5e-12, in y'' 2.6e-13 to 7.7e-13;
    # without a pendulum's ground in y' 2e-7.
    import taichi as ti
    from analysis.buildings import engine_systems
    from kernels.batch import PackedSystems
    from kernels.modal import SLIP, STICK
    from kernels.phases import TAYLOR_MAX, advance, phase_signal_curvature, rates, taylor_state
    from kernels.propagate import accurate_factors, load_phase, modal

    building = paper_4story() if isolator == "flat" else paper_4story().on("pendulum", 2.0, "test")
    packed = PackedSystems.pack(engine_systems(building))
    n, pend = packed.n_dof, packed.isolator
    nm = n + pend
    p = STICK if phase == "stick" else SLIP
    lam = packed.arrays[5][0, p]
    rng = np.random.default_rng(7)
    x0 = np.concatenate([rng.uniform(-0.02, 0.02, n), rng.uniform(-0.2, 0.2, n)])
    ub, vb = (0.03, 0.25) if p == SLIP else (0.03, 0.0)
    F, a0, sa = -0.05 * packed.arrays[1][0] * G, 1.7, 35.0
    eps = TAYLOR_MAX / np.hypot(lam[:, 0], lam[:, 1]).max()
    out = np.zeros((2, 2 * n + 2 + 2 * nm))

    @ti.kernel
    def both(n: ti.template(), nm: ti.template(), pend: ti.template(), m_t_of: ti.types.ndarray(),
             k_p_of: ti.types.ndarray(), A: ti.types.ndarray(), b: ti.types.ndarray(),
             lam: ti.types.ndarray(), V: ti.types.ndarray(), W: ti.types.ndarray(),
             beta: ti.types.ndarray(), beta_g: ti.types.ndarray(), cv: ti.types.ndarray(),
             floor: ti.types.ndarray(), x_in: ti.types.ndarray(), p: ti.i32, ub0: ti.f64, vb0: ti.f64,
             F: ti.f64, a0: ti.f64, sa: ti.f64, eps: ti.f64, out: ti.types.ndarray()):
        for _ in range(1):
            m_t, k_p = m_t_of[0], k_p_of[0]
            lam_c, V_c, beta_c, betag_c, cv_c, acc_c = load_phase(n, nm, pend, lam, V, beta, beta_g, cv,
                                                                  A, b, 0, p)
            x0 = ti.Vector.zero(ti.f64, 2 * n)
            for j in ti.static(range(2 * n)):
                x0[j] = x_in[j]
            # a step of 0: y and the physical state as the engine keeps them, one from the other
            y0 = modal(n, nm, pend, W, 0, p, x0, ub0, vb0)
            y, x, ub, vb = advance(n, nm, pend, V_c, beta_c, betag_c, floor, 0, m_t, p,
                                   accurate_factors(nm, lam_c, 0.0), y0, x0, ub0, vb0, F, 0.0, 0.0,
                                   a0, sa, 0.0)
            acc, ab = rates(n, pend, acc_c, floor, 0, m_t, k_p, p, x, ub, a0, F)
            dab, jk = phase_signal_curvature(n, pend, acc_c, floor, 0, m_t, k_p, p, x, acc, vb, sa, 0.0)
            series = taylor_state(n, nm, pend, lam_c, beta_c, betag_c, p, y, x, acc, jk, ub, vb, ab, dab,
                                  F, a0, sa, eps)
            exact = advance(n, nm, pend, V_c, beta_c, betag_c, floor, 0, m_t, p,
                            accurate_factors(nm, lam_c, eps), y, x, ub, vb, F, 0.0, 0.0, a0, sa, eps)
            for w, s in ti.static(enumerate([series, exact])):
                for j in ti.static(range(2 * n)):
                    out[w, j] = s[1][j]
                out[w, 2 * n], out[w, 2 * n + 1] = s[2], s[3]
                for k in ti.static(range(nm)):
                    out[w, 2 * n + 2 + 2 * k], out[w, 2 * n + 3 + 2 * k] = s[0][k, 0], s[0][k, 1]

    m_b, m_t, k_p, A, b, lam_a, V, W, beta, beta_g, cv, floor, K, C = packed.arrays
    both(n, nm, pend, m_t, k_p, A, b, lam_a, V, W, beta, beta_g, cv, floor, x0, p, ub, vb, F, a0, sa,
         eps, out)
    series, exact = out
    x_err = np.abs(series[:2 * n] - exact[:2 * n]).max() / np.abs(exact[:2 * n]).max()
    y_err = np.abs(series[2 * n + 2:] - exact[2 * n + 2:]).max() / np.abs(exact[2 * n + 2:]).max()
    base_err = np.abs(series[2 * n:2 * n + 2] - exact[2 * n:2 * n + 2]).max() / 0.25
    assert max(x_err, y_err, base_err) <= 1e-15


def test_accurate_factors_keep_full_precision_on_tiny_steps(taichi):
    # E1, E2, E3 are the integrals of e^{lam (tau - t)} times 1, t, t^2 / 2 over the step (their
    # definition, kernels/propagate.py); quadrature of that definition is the reference. The
    # closed forms cancel as |lam tau| -> 0: modal_factors' factors measured up to 7e9 times
    # off (E3 at |lam tau| = 1e-7). accurate_factors sums E3's series below |lam tau| = 0.1:
    # measured 1.3e-14 of each factor at most (the quadrature's own tolerance is 2e-14), from
    # |lam tau| = 1e-9 to 0.3; 1e-13 allowed. doubled_factors, the factors over tau from
    # accurate_factors' over tau / 2 (FM3's fresh slip factors), the same bound: measured
    # 3.4e-14 (without its (h^2 / 2) E1 term in E3, 0.38 of E3 off).
    import taichi as ti
    from scipy import integrate
    from kernels.batch import rate_table
    from kernels.propagate import accurate_factors, doubled_factors, modal_factors

    lam = np.array([[-0.3, 20.0], [-2.0, 95.0], [-0.01, 3.0]])
    lam_c = rate_table(lam)  # re, im, 1 / lam, |lam|: as the kernels read them
    taus = np.array([1e-7, 1e-5, 1e-3, 3e-3]) / 95.0 * np.array([1.0, 1.0, 1.0, 100.0])
    out = np.zeros((3, len(taus), 3, 8))

    @ti.kernel
    def both(lam_in: ti.types.ndarray(), taus: ti.types.ndarray(), out: ti.types.ndarray()):
        for j in range(taus.shape[0]):
            lc = ti.Matrix.zero(ti.f64, 3, 5)
            for k in ti.static(range(3)):
                for c in ti.static(range(5)):
                    lc[k, c] = lam_in[k, c]
            plain, accurate = modal_factors(3, lc, taus[j]), accurate_factors(3, lc, taus[j])
            doubled = doubled_factors(3, accurate_factors(3, lc, 0.5 * taus[j]), 0.5 * taus[j])
            for k in ti.static(range(3)):
                for c in ti.static(range(8)):
                    out[0, j, k, c], out[1, j, k, c] = plain[k, c], accurate[k, c]
                    out[2, j, k, c] = doubled[k, c]

    both(lam_c, taus, out)
    worst_plain, worst, worst_doubled = 0.0, 0.0, 0.0
    for j, tau in enumerate(taus):
        for k, (lr, li) in enumerate(lam):
            z = complex(lr, li)
            ref = [np.exp(z * tau)]
            for w in (lambda t: 1.0, lambda t: t, lambda t: t * t / 2):
                parts = [integrate.quad(lambda t: f(np.exp(z * (tau - t)) * w(t)), 0.0, tau,
                                        epsabs=0.0, epsrel=2e-14, limit=200)[0]
                         for f in (np.real, np.imag)]
                ref.append(complex(*parts))
            for m, r in enumerate(ref):
                errs = [abs(complex(*got) - r) / abs(r) for got in out[:, j, k, 2 * m:2 * m + 2]]
                worst_plain, worst = max(worst_plain, errs[0]), max(worst, errs[1])
                worst_doubled = max(worst_doubled, errs[2])
    assert worst <= 1e-13
    assert worst_doubled <= 1e-13
    assert worst_plain > 1e-6  # the cancellation accurate_factors is there for


@pytest.mark.parametrize("mu_d, ratio, v_s, scale", [(0.05, 2.0, 0.0423, 1.0),
                                                     (0.02, 2.5, 0.08, 2.0), (0.1, 1.5, 0.0423, 0.5)])
def test_fm3_friction_at_each_slip_segments_end_is_the_stribeck_law_of_the_speed_there(
        elcentro30, mu_d, ratio, v_s, scale):
    # The collocation puts the ramp's end on the law (eq. 3) at the end speed, and it is
    # solved to a few 1e-13 F_N: in every logged slip row (segment ends of h_s or h, and events;
    # not within 1e-6 m/s of a halt) measured at most 3.0e-13 F_N in these three runs (its
    # Newton solve stops once the residual of its last step, by the law's curvature, is below
    # 1e-9 F_N, and takes that out: kernels/stribeck.py, SETTLED_TOL; before, solved to
    # round-off, 1e-16 F_N); without that last correction 1.0e-9 F_N; with the solve stopped
    # after one step, up to 7.8e-6 F_N (peaks then 2.5e-5 apart, below what the reference
    # tests can tell). 1e-12 F_N allowed.
    rec = elcentro30
    b = paper_4story()
    res = simulate(b, rec.acc, rec.dt, FM3, mu_d=mu_d, mu_s=ratio * mu_d, v_s=v_s, scale=scale,
                   history=[0])
    h = res.histories[0]
    F_N = phase_systems(b.M_f, b.K_f, b.C_f, b.base_mass).m_t * G  # run_batch's default g
    F_d, F_s = mu_d * F_N, ratio * mu_d * F_N
    v = h["base_vel"]
    sliding = (h["phase"] == 1) & (np.abs(v) > 1e-6)
    law = np.sign(v) * (F_d + (F_s - F_d) * np.exp(-np.abs(v) / v_s))
    assert sliding.sum() > 50
    assert np.max(np.abs(h["friction"] - law)[sliding]) < 1e-12 * F_N


def events_against_reference(elcentro, duration, model, mu_d, mu_s, scale, delta=1.0):
    """Event times of one run of the paper's building over El Centro's first `duration` s:
    the engine's and the reference solver's."""
    rec = load_record(str(elcentro), duration=duration)
    b = paper_4story()
    res = simulate(b, rec.acc, rec.dt, model, mu_d=mu_d, mu_s=mu_s, scale=scale, delta=delta,
                   history=[0])
    ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, rec.acc * scale, rec.dt,
                             {FM1: "FM1", FM2: "FM2", FM3: "FM3"}[model], mu_d, mu_s=mu_s,
                             v_s=0.0423, delta=delta)
    return event_times(res.histories[0]), np.array([t for t, _ in ref.events])


# Four of `stickslip bench`'s cases (the 6 326th and 6 687th of bench_cases("FM2", 10000)
# and the 197th and 3 922nd of bench_cases("FM1", 10000), seed 0), each with a graze inside
# one of El Centro's 0.02 s segments: a holding force that passes F_s for 0.2 ms, a slip
# whose speed turns for a moment, a slip that halts and breaks away again within the
# segment, a holding force 4e-4 N above F_s for 76 us (at 7.0952 s: a slip of 0.11 ms,
# which the reference solver's samples of its own solution, 2e-4 s apart, missed until it
# searched their local maxima, analysis/reference.py's _graze)
@pytest.mark.parametrize("model, mu_d, mu_s, scale, duration", [
    (FM2, 0.06090414690141574, 0.12209545592171239, 0.8718142490276035, 5.0),
    (FM2, 0.05155780068996978, 0.10828615000171332, 1.9862608409240097, 9.0),
    (FM1, 0.020512710613144813, 0.020512710613144813, 1.5642363625963485, 16.0),
    (FM1, 0.022216800113185046, 0.022216800113185046, 1.7637292710647077, 7.2)])
def test_a_graze_inside_a_segment_is_an_event_where_the_reference_solver_has_one(
        elcentro, model, mu_d, mu_s, scale, duration):
    # Every event against the reference solver's. Measured: within 7.3e-10, 1.6e-10,
    # 1.5e-10 and 1.3e-9 s; 3e-9 s allowed. When the
    # interpolant's extremum decided (its time's true state checked, only where the rates at
    # the ends differ in sign, within 1e-3 of the signal), each graze was missed: the FM2
    # base peaked 2.1 and 1.04 times the reference's
    engine, reference = events_against_reference(elcentro, duration, model, mu_d, mu_s, scale)
    assert len(engine) == len(reference) > 10
    assert np.max(np.abs(engine - reference)) < 3e-9


def test_under_a_rising_law_a_graze_in_stick_is_a_breakaway_where_the_reference_solver_has_one(
        elcentro):
    # Constantinou's law (FM3, mu_s < mu_d, delta 1) on the paper's building, the 4 993rd of
    # 5 000 cases drawn as mu_d ~ U(0.03, 0.10), mu_s / mu_d ~ U(0.4, 0.8), scale ~ U(0.5, 2)
    # (seed 0): at 5.9885 s the holding force passes F_s inside a segment, the ends' rates of
    # one sign, and the base slides for 5 ms. Every event against the reference solver's:
    # measured within 6.4e-5 s (the rising law's halts are slow: its slope at rest damps the
    # base's last approach to zero speed, time constant m_b v_s / (F_d - F_s) = 0.05 s);
    # 2e-4 s allowed. When the rising law's stick kept the interpolant's rule (its extremum
    # checked only where the rates differ in sign) that slip was missed: 26 events to 28
    engine, reference = events_against_reference(
        elcentro, 6.1, FM3, 0.05300484855584156, 0.032703421738114864, 0.943320809369583)
    assert len(engine) == len(reference) > 20
    assert np.max(np.abs(engine - reference)) < 2e-4


def test_a_creep_after_a_slow_breakaway_under_a_rising_law_runs_without_anomalies(elcentro):
    # The 40th of 1 000 cases drawn as in the rising-law graze test above (seed 0), at delta
    # 0.3: at 2.0384 s the base leaves the hold, the holding force just above F_hold, and
    # creeps at 3e-11 m/s. Measured: the base peak over El Centro's first 3 s 1.3e-7 off the
    # reference solver's; 5e-7 allowed. When the collocation's Newton took its step in the
    # log speed however far the affine speed had fallen below the law's (kernels/stribeck.py,
    # speed_row, LOG_FORM_RATIO), it stalled next to the affine speed's zero and stopped as
    # converged (its steps below 1e-9): the ramp halted the creep, the halt sent it on, 32
    # times, and the engine gave up on the segment: one anomaly, the peak 2.4e-2 off
    rec = load_record(str(elcentro), duration=3.0)
    b = paper_4story()
    mu_d, mu_s, scale = 0.05504566376963492, 0.03173098546599562, 0.9621146818939423
    res = simulate(b, rec.acc, rec.dt, FM3, mu_d=mu_d, mu_s=mu_s, scale=scale, delta=0.3)
    ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, rec.acc * scale, rec.dt, "FM3",
                             mu_d, mu_s=mu_s, v_s=0.0423, delta=0.3)
    assert res.peaks["anomalies"][0] == 0
    assert abs(res.peaks["base_disp_max"][0] / ref.base_disp_max - 1.0) < 5e-7


# Two of `stickslip bench`'s FM3 cases (the 874th and 1 095th of bench_cases("FM3", 2000)
# with seed 0), each with a slip that slows nearly to a halt just past a segment's end
@pytest.mark.parametrize("mu_d, mu_s, scale", [
    (0.02195907681583865, 0.04258665540161344, 0.5454527321974982),
    (0.02140783811818439, 0.04138757105879174, 1.2422525351203686)])
def test_fm3_halts_where_the_reference_solver_halts(elcentro, mu_d, mu_s, scale):
    # Every breakaway, halt and reversal against the reference solver's events over El
    # Centro's first 5 s: measured within 2.7e-6 s and 8.3e-6 s (a slow halt's time is
    # sensitive), the others within 1.3e-6 s; 2.5e-5 s allowed. When the halt was decided
    # on the collocation's first Newton iterate whose speed had turned (the guess's slope
    # overshot F_s), the slip was halted at the segment's end, 2.1e-4 s and 5.1e-4 s early.
    engine, reference = events_against_reference(elcentro, 5.0, FM3, mu_d, mu_s, scale)
    assert len(engine) == len(reference) > 10
    assert np.max(np.abs(engine - reference)) < 2.5e-5


def test_fm3_without_stiction_is_coulomb_friction(elcentro30):
    # F_s = F_d: the Stribeck decay has no amplitude, so FM3 is FM1 (eq. 3), though it runs
    # in FM3's decaying-law kernel with its collocated ramps. (The rising law's kernel takes
    # F_s < F_d only: its collocation divides by F_d - F_s.) Measured: 1.8e-11 at most
    rec = elcentro30
    both = simulate(paper_4story(), rec.acc, rec.dt, [FM1, FM3], mu_d=0.05, mu_s=0.05)
    for name in PEAKS:
        assert both.peaks[name][1] == pytest.approx(both.peaks[name][0], rel=1e-10), name
