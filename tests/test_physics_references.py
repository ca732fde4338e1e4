"""Answers checked against references from outside the code under test: closed forms and
quadratures of the physics, random-process theory, a plain likelihood maximisation.

Each test names its reference and the error measured against it; the tolerances sit a few
times above that error, so that a wrong law, frequency or fit fails them.
"""
import math

import numpy as np
import pytest
from scipy import integrate, optimize, stats

from analysis.buildings import G, rigid_block
from analysis.errors import InputError
from analysis.motions import intensity
from analysis.motions.records import read_record
from analysis.motions.stochastic import RezaeianDK, generate
from analysis.reference import reference_response
from analysis.study.fragility import fit_lognormal
from analysis.study.sampling import Distribution, sample
from kernels.batch import Batch, PackedRecords, run_batch
from kernels.friction import FM3
from kernels.modal import phase_systems

# --- FM3 on a rigid block under a constant ground acceleration ----------------------------------
#
# m (u_b'' + a0) = -F with a0 > mu_s g: the block slides from t = 0 in the direction -1 and
# never stops, so its speed w = |v_b| obeys the Stribeck law of eq. 3 alone,
#     dw/dt = A(w) = a0 - g (mu_d + (mu_s - mu_d) exp(-(w / v_s)^delta)),
# whence t(W) = int_0^W dw / A(w) and the distance slid x(W) = int_0^W w dw / A(w)
# (an impulse balance and a work balance, by quadrature). At the end T, t(W) = T.
# a0 just above mu_s g keeps the block in the Stribeck range (w / v_s from 0 to 15), where
# delta = 0.5, 1 and 2 differ by 1-3 % in W and x.

MU_D, MU_S, V_S, A0, DT, T = 0.05, 0.10, 0.0423, 1.2, 0.01, 1.0


def block_slide(delta: float) -> tuple[float, float]:
    """(W, x): the block's speed and distance slid at T, by quadrature."""
    def rate(w):
        return A0 - G * (MU_D + (MU_S - MU_D) * math.exp(-(w / V_S) ** delta))

    def quad(f, W):
        return integrate.quad(f, 0.0, W, epsabs=1e-14, epsrel=1e-13, limit=200)[0]

    W = optimize.brentq(lambda W: quad(lambda w: 1.0 / rate(w), W) - T, 1e-9, 10.0, xtol=1e-15)
    return W, quad(lambda w: w / rate(w), W)


# Measured: the engine's W and x within 1.4e-4 and 2.7e-4 at delta = 0.5 (the law's slope is
# infinite at w = 0 there), within 3e-8 and 5e-8 at delta = 1 and 2.
@pytest.mark.parametrize("delta, rel", [(0.5, 1e-3), (1.0, 2e-7), (2.0, 2e-7)])
def test_fm3_rigid_block_slides_as_the_stribeck_law_integrates(delta, rel):
    W, x = block_slide(delta)
    b = rigid_block(1000.0)
    batch = Batch(np.array([FM3]), np.array([MU_D]), np.array([MU_S]), np.array([V_S]),
                  np.array([delta]), np.zeros(1, int), np.ones(1))
    res = run_batch(phase_systems(b.M_f, b.K_f, b.C_f, b.base_mass),
                    PackedRecords.pack([(np.full(round(T / DT) + 1, A0), DT)]), batch, history=[0])
    assert res.peaks["transitions"][0] == 1
    assert -res.histories[0]["base_vel"][-1] == pytest.approx(W, rel=rel)
    assert -res.peaks["base_disp_residual"][0] == pytest.approx(x, rel=rel)
    assert res.peaks["base_disp_max"][0] == pytest.approx(x, rel=rel)


@pytest.mark.parametrize("delta", [0.5, 2.0])
def test_fm3_reference_solver_slides_as_the_stribeck_law_integrates(delta):
    # The reference solver (DOP853 at rtol 1e-10) against the same quadrature: measured 8e-12
    # (delta = 0.5) and 6e-15 (delta = 2); 5e-11 allowed.
    W, x = block_slide(delta)
    empty = np.zeros((0, 0))
    res = reference_response(empty, empty, empty, 1000.0, np.full(round(T / DT) + 1, A0), DT,
                             "FM3", MU_D, mu_s=MU_S, v_s=V_S, delta=delta)
    assert -res.state(T)[1] == pytest.approx(W, rel=5e-11)
    assert -res.base_disp_residual == pytest.approx(x, rel=5e-11)


# --- the stochastic motions' frequency content ------------------------------------------------------
#
# Inside the window of the filter's memory the filter frequency barely moves, so around a time t
# the unit-variance noise is the stationary displacement response of an oscillator (w_f, zeta_f)
# to white noise: its spectrum is S(w) ~ 1 / ((w_f^2 - w^2)^2 + (2 zeta_f w_f w)^2). The
# envelope only scales it; the high-pass filter multiplies S by |H|^2 = w^4 / (w^2 + w_c^2)^2.
# For a stationary Gaussian process Rice's formula gives the rate of zero up-crossings,
#     nu = sqrt(l2 / l0) / (2 pi),  l_k = int w^k S |H|^2 dw,
# and Wiener-Khinchin the correlation at lag tau, rho(tau) = int S |H|^2 cos(w tau) dw / l0.

SEEDS = 200  # records: the up-crossing rate over a 3 s window is then within ~1 % (measured)


def spectrum(model: RezaeianDK, f: float):
    """(w, S |H|^2) on a grid fine enough for the integrals (a few 1e-5)."""
    w = np.linspace(1e-6, 400.0 * f, 400001)
    wf, wc = 2 * math.pi * f, 2 * math.pi * model.f_c
    S = 1.0 / ((wf * wf - w * w) ** 2 + (2 * model.zeta_f * wf * w) ** 2)
    return w, S * w ** 4 / (w * w + wc * wc) ** 2


def rice_rate(model: RezaeianDK, f: float) -> float:
    w, S = spectrum(model, f)
    return math.sqrt(np.trapezoid(w * w * S, w) / np.trapezoid(S, w)) / (2 * math.pi)


def correlation(model: RezaeianDK, f: float, tau: float) -> float:
    w, S = spectrum(model, f)
    return np.trapezoid(S * np.cos(w * tau), w) / np.trapezoid(S, w)


def records(model: RezaeianDK) -> np.ndarray:
    return np.array([r.acc for r in generate(model, SEEDS, seed=3)])


def upcrossings_per_s(acc: np.ndarray, dt: float, t0: float, t1: float) -> float:
    a = acc[:, round(t0 / dt):round(t1 / dt) + 1]
    return np.count_nonzero((a[:, :-1] < 0) & (a[:, 1:] >= 0)) / (len(acc) * (t1 - t0))


def sample_correlation(acc: np.ndarray, lag: int, i0: int, i1: int) -> float:
    a, b = acc[:, i0:i1], acc[:, i0 + lag:i1 + lag]
    return np.sum(a * b) / math.sqrt(np.sum(a * a) * np.sum(b * b))


@pytest.mark.parametrize("f_mid, f_c", [(5.0, 0.2), (3.0, 0.0)])
def test_stochastic_upcrossing_rate_at_t_mid_is_rices_rate_of_f_mid(f_mid, f_c):
    # Measured over three sets of 200 records: within 1.3 % of Rice's rate; 4 % allowed.
    model = RezaeianDK(f_mid=f_mid, f_c=f_c, duration=25.0, d5_95=10.0, t_mid=10.0)
    rate = upcrossings_per_s(records(model), model.dt, model.t_mid - 1.5, model.t_mid + 1.5)
    assert rate == pytest.approx(rice_rate(model, f_mid), rel=0.04)


def test_stochastic_filter_frequency_drifts_at_f_slope():
    # The up-crossing rate in 1 s windows from 3 s to 18 s, against Rice's rate of the filter
    # frequency f_mid + f_slope (t - t_mid) there: the fitted slope within 8 % of Rice's
    # (measured 1.1-2.5 % over three seed sets), the rate at t_mid within 4 % (measured 0.6 %).
    model = RezaeianDK(f_mid=5.0, f_slope=-0.2, duration=25.0, d5_95=10.0, t_mid=10.0)
    acc = records(model)
    t = np.arange(3.0, 18.5, 1.0)
    measured = [upcrossings_per_s(acc, model.dt, s - 0.5, s + 0.5) for s in t]
    expected = [rice_rate(model, model.f_mid + model.f_slope * (s - model.t_mid)) for s in t]
    slope, at_mid = np.polyfit(t - model.t_mid, measured, 1)
    rice_slope, rice_mid = np.polyfit(t - model.t_mid, expected, 1)
    assert slope == pytest.approx(rice_slope, rel=0.08)
    assert at_mid == pytest.approx(rice_mid, rel=0.04)


@pytest.mark.parametrize("zeta_f", [0.1, 0.3, 0.6])
def test_stochastic_filter_damping_sets_the_correlation_half_a_period_apart(zeta_f):
    # rho at half a damped period is -0.75, -0.41 and -0.16 for zeta_f = 0.1, 0.3, 0.6 (with
    # the 0.2 Hz high-pass): measured within 0.014 over three seed sets; 0.04 allowed.
    model = RezaeianDK(zeta_f=zeta_f, duration=25.0, d5_95=10.0, t_mid=10.0)
    lag = round(0.5 / (model.f_mid * math.sqrt(1 - zeta_f ** 2)) / model.dt)
    i0, i1 = round((model.t_mid - 1.5) / model.dt), round((model.t_mid + 1.5) / model.dt)
    measured = sample_correlation(records(model), lag, i0, i1)
    assert measured == pytest.approx(correlation(model, model.f_mid, lag * model.dt), abs=0.04)


@pytest.mark.parametrize("f, gain", [(0.2, 0.5), (1.0, 25.0 / 26.0), (0.05, 1.0 / 17.0)])
def test_stochastic_high_pass_has_the_critically_damped_gain(f, gain):
    # u'' of u'' + 2 w_c u' + w_c^2 u = x: the transfer s^2 / (s + w_c)^2 has the gain
    # (f / f_c)^2 / (1 + (f / f_c)^2), one half at the corner. A sine through the filter,
    # its amplitude fitted (sine and cosine by least squares) over the last 40 s, the start-up
    # transient gone: measured 1.3e-5 below (the first-order hold); 1e-4 allowed.
    from analysis.motions.stochastic import _high_pass
    model = RezaeianDK(f_c=0.2)
    t = np.arange(0.0, 200.0, model.dt)
    out = _high_pass(np.sin(2 * math.pi * f * t), model)
    late = t > 160.0
    basis = np.column_stack([np.sin(2 * math.pi * f * t[late]), np.cos(2 * math.pi * f * t[late])])
    amplitude = np.hypot(*np.linalg.lstsq(basis, out[late], rcond=None)[0])
    assert amplitude == pytest.approx(gain, rel=1e-4)


# --- the fragility fit is the binomial likelihood's maximum ----------------------------------------

def binomial_mle(im, n, z) -> tuple[float, float]:
    """Maximise sum_j ln Binomial(z_j; n_j, Phi(ln(x_j / theta) / beta)) by Nelder-Mead, from
    the middle of the levels: written for this test, without the code's start or gradient."""
    def negative(params):
        p = stats.norm.cdf((np.log(im) - params[0]) / math.exp(params[1]))
        return -stats.binom.logpmf(z, n, p).sum()
    best = optimize.minimize(negative, [np.log(im).mean(), math.log(0.5)], method="Nelder-Mead",
                             options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 10000})
    assert best.success
    return math.exp(best.x[0]), math.exp(best.x[1])


@pytest.mark.parametrize("seed", range(5))
def test_fragility_fit_is_the_plain_binomial_maximum(seed):
    # Few simulations per stripe (10-20, as a small study has), so that the least-squares
    # probit line the fit starts from lies 1-9 % (theta) and 8-35 % (beta) away from the
    # maximum. Measured agreement with Nelder-Mead: 9e-6 in theta, 3e-5 in beta; 1e-4 allowed.
    rng = np.random.default_rng(seed)
    im = np.array([0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0])
    n = rng.integers(10, 21, im.size)
    z = rng.binomial(n, stats.norm.cdf(np.log(im / 0.4) / 0.5))
    theta, beta = fit_lognormal(im, n, z)
    expected = binomial_mle(im, n, z)
    assert (theta, beta) == pytest.approx(expected, rel=1e-4)


def test_fragility_likelihood_gradient_is_the_likelihoods_slope():
    # The gradient the optimiser is handed, against central differences of the likelihood it
    # comes with (step 1e-5: measured agreement 1.5e-11, the differences' rounding; 1e-9 allowed).
    from analysis.study.fragility import _negative_log_likelihood
    ln_x, n = np.log([0.1, 0.3, 0.6, 1.0]), np.full(4, 20.0)
    z = np.array([1.0, 6.0, 12.0, 17.0])
    h = 1e-5
    for point in (np.log([0.5, 0.6]), np.log([0.2, 1.5])):
        _, gradient = _negative_log_likelihood(point, ln_x, n, z)
        numeric = [(_negative_log_likelihood(point + step, ln_x, n, z)[0]
                    - _negative_log_likelihood(point - step, ln_x, n, z)[0]) / (2 * h)
                   for step in np.eye(2) * h]
        np.testing.assert_allclose(gradient, numeric, rtol=0, atol=1e-9)


@pytest.mark.parametrize("ratio, fitted", [(9.5, True), (10.5, False)])
def test_a_median_up_to_10x_the_highest_level_is_reported(ratio, fitted):
    # The documented limit (README, fragility.csv): a median more than 10x the highest level
    # is too far an extrapolation to report. Expected counts of a curve at 9.5x and 10.5x
    # (beta = 1.5: enough exceedances at the levels that the fit recovers it to 1e-15).
    im = np.linspace(0.1, 1.0, 10)
    n = np.full(10, 1000.0)
    theta, beta = fit_lognormal(im, n, n * stats.norm.cdf(np.log(im / ratio) / 1.5))
    assert math.isfinite(theta) == fitted
    if fitted:
        assert (theta, beta) == pytest.approx((9.5, 1.5), rel=1e-6)


def test_no_fit_gives_no_interval_even_where_resamples_could_be_fitted():
    # Exceedances that fall with intensity on the whole: no maximum (beta -> inf), so no
    # curve and no interval, though some resamples of the 12 records happen to rise.
    import pandas as pd
    from analysis.study.fragility import fit_table
    rng = np.random.default_rng(1)
    table = pd.DataFrame([dict(record=r, level=level, exceed=float(rng.random() < p), model="FM1")
                          for r in range(12) for level, p in ((0.2, 0.5), (0.4, 0.45), (0.8, 0.4))
                          for _ in range(4)])
    fit = fit_table(table, "level", "exceed", ["model"]).iloc[0]
    assert "do not grow" in fit["note"] and fit["boot_fits"] > 0
    assert np.isnan(fit[["theta", "beta", "theta_p05", "theta_p95", "beta_p05", "beta_p95"]]
                    .to_numpy(float)).all()


def test_bca_interval_follows_efron_and_tibshiranis_formulas():
    # Efron & Tibshirani (1993), eqs. 14.10, 14.14 and 14.15, written out here: the interval
    # is the bootstrap's percentiles at Phi(z0 + (z0 + z_a) / (1 - a (z0 + z_a))), with the
    # bias correction z0 = Phi^-1(share of replicates below the estimate) and the acceleration
    # a = sum (mean - theta_i)^3 / (6 (sum (mean - theta_i)^2)^1.5) of a skewed jackknife.
    from analysis.study.fragility import bca_interval
    boot = np.random.default_rng(4).gamma(2.0, 1.0, 4000)
    estimate, jackknife = 1.7, np.array([0.2, 0.25, 0.3, 0.3, 0.35, 1.5])
    d = jackknife.mean() - jackknife
    a = (d ** 3).sum() / (6 * ((d ** 2).sum()) ** 1.5)
    z0 = stats.norm.ppf(np.mean(boot < estimate))
    z = stats.norm.ppf([0.05, 0.95])
    expected = np.percentile(boot, 100 * stats.norm.cdf(z0 + (z0 + z) / (1 - a * (z0 + z))))
    np.testing.assert_allclose(bca_interval(boot, estimate, jackknife), expected, rtol=1e-12)
    # replicates equal to the estimate count half below (mid-rank, as for the estimate itself)
    tied = np.repeat([1.0, 2.0, 3.0], [300, 500, 200])
    z0 = stats.norm.ppf((300 + 0.5 * 500) / 1000)
    expected = np.percentile(tied, 100 * stats.norm.cdf(z0 + (z0 + z) / (1 - a * (z0 + z))))
    np.testing.assert_allclose(bca_interval(tied, 2.0, jackknife), expected, rtol=1e-12)
    # every replicate above the estimate: half a replicate is counted below, so z0 stays finite
    z0 = stats.norm.ppf(0.5 / boot.size)
    expected = np.percentile(boot, 100 * stats.norm.cdf(z0 + (z0 + z) / (1 - a * (z0 + z))))
    np.testing.assert_allclose(bca_interval(boot, -1.0, jackknife), expected, rtol=1e-12)


def test_record_bootstrap_is_refits_on_resampled_records_and_a_leave_one_out_jackknife():
    # The intervals of one curve assembled by hand from public pieces: the fit to each
    # resample's summed counts (records drawn with the given multiplicities) and to the data
    # less one record at a time (12 records: no grouping), then the BCa interval of those.
    from analysis.study.fragility import _fit_with_bootstrap, bca_interval
    rng = np.random.default_rng(6)
    levels = np.array([0.1, 0.2, 0.4, 0.8])
    n_rj = np.full((12, 4), 5.0)
    z_rj = rng.binomial(5, stats.norm.cdf(np.log(levels / 0.3) / 0.6), (12, 4)).astype(float)
    drawn = rng.multinomial(12, np.full(12, 1 / 12), size=100)
    out = _fit_with_bootstrap(levels, n_rj, z_rj, drawn)
    theta, beta = fit_lognormal(levels, n_rj.sum(0), z_rj.sum(0))
    boot = np.array([fit_lognormal(levels, k @ n_rj, k @ z_rj) for k in drawn])
    boot = boot[np.isfinite(boot[:, 0])]
    jack = np.array([fit_lognormal(levels, np.delete(n_rj, r, 0).sum(0), np.delete(z_rj, r, 0).sum(0))
                     for r in range(12)])
    for k, name in enumerate(("theta", "beta")):
        expected = bca_interval(boot[:, k], (theta, beta)[k], jack[:, k])
        # refits start at the fit (the code) or at the probit line (here): measured 8.6e-6
        # between them (the optimiser's tolerance); 3e-5 allowed
        np.testing.assert_allclose([out[f"{name}_p05"], out[f"{name}_p95"]], expected, rtol=3e-5)
    assert out["boot_fits"] == len(boot)


# --- the Latin hypercube: one sample per stratum, anywhere in it ----------------------------------

def test_latin_hypercube_jitters_each_sample_uniformly_inside_its_stratum():
    # u = (stratum + U) / n with U uniform on [0, 1): the position n u - stratum of each sample
    # inside its stratum is uniform. Kolmogorov-Smirnov over 400 samples per column: a
    # correct sampler fails at p < 1e-4 once in 10 000 seeds; one that puts every sample at
    # the middle (or the edge) of its stratum gives p ~ 0.
    n = 400
    dists = {"a": Distribution("uniform", (0.0, 1.0)), "b": Distribution("normal", (0.0, 1.0)),
             "c": Distribution("lognormal", (0.05, 0.3), lower=0.02)}
    cdfs = {"a": stats.uniform.cdf, "b": stats.norm.cdf,
            "c": lambda x: ((stats.lognorm.cdf(x, math.sqrt(math.log1p(0.09)), scale=0.05)
                             - stats.lognorm.cdf(0.02, math.sqrt(math.log1p(0.09)), scale=0.05))
                            / stats.lognorm.sf(0.02, math.sqrt(math.log1p(0.09)), scale=0.05))}
    frame = sample(dists, n, "latin-hypercube", seed=5)
    for name, cdf in cdfs.items():
        u = n * cdf(frame[name].to_numpy())
        inside = u - np.floor(u)
        assert np.array_equal(np.sort(np.floor(u).astype(int)), np.arange(n)), name
        assert stats.kstest(inside, "uniform").pvalue > 1e-4, name


# --- units: the conversions against the defined constants -----------------------------------------

@pytest.mark.parametrize("units, factor", [("g", 9.80665), ("cm/s^2", 0.01), ("m/s^2", 1.0)])
def test_record_units_convert_by_the_defined_constants(tmp_path, units, factor):
    # 1 g = 9.80665 m/s^2 exactly (standard gravity, 3rd CGPM 1901), 1 cm/s^2 = 0.01 m/s^2:
    # literals here, so that a wrong constant in the code (which other tests import) fails.
    path = tmp_path / "record.txt"
    path.write_text(f"# dt = 0.02, units = {units}\n1.0 -0.5\n0.25\n")
    record = read_record(path)
    assert record.acc.tolist() == pytest.approx([factor, -0.5 * factor, 0.25 * factor], rel=1e-15)
    assert record.dt == 0.02 and record.duration == pytest.approx(0.04, rel=1e-15)
    assert record.pga == pytest.approx(factor, rel=1e-15)
    assert intensity.measure("pga", record) == pytest.approx(factor / 9.80665, rel=1e-15)


def test_monte_carlo_samples_are_not_stratified():
    # Independent uniforms leave a stratum of 1/n empty with probability (1 - 1/n)^n ~ 1/e:
    # about 147 of 400 (standard deviation ~7); a stratified sampler leaves none.
    frame = sample({"a": Distribution("uniform", (0.0, 1.0))}, 400, "monte-carlo", seed=5)
    empty = 400 - np.unique(np.floor(frame["a"].to_numpy() * 400)).size
    assert 100 < empty < 200


@pytest.mark.parametrize("method", ["monte-carlo", "latin-hypercube"])
def test_a_single_sample_is_drawn(method):
    # n = 1 is one stratum, the whole [0, 1): one value inside the distribution's support
    frame = sample({"a": Distribution("uniform", (0.02, 0.08))}, 1, method, seed=5)
    assert len(frame) == 1 and 0.02 <= frame["a"].iloc[0] <= 0.08


def test_a_time_column_gives_its_spacing(tmp_path):
    path = tmp_path / "record.txt"
    path.write_text("Time[s] Accel[g]\n0.00 1\n0.005 2\n0.010 -1\n")
    assert read_record(path).dt == pytest.approx(0.005, rel=1e-12)


BAD_TIME_COLUMNS = [  # a column that does not rise, or not evenly: refused by line and times
    ("0.00 1\n0.01 2\n-0.01 3\n", "line 4: time -0.01 is not after the first time 0.0"),
    ("0.00 1\n", "line 2: one row of time and acceleration gives no"),
    ("0.00 1\n0.00 2\n", "line 3: time 0.0 is not after the first time 0.0"),
    ("0.00 1\n0.01 2\n0.025 3\n0.03 4\n", "line 4: time 0.025 after 0.01 breaks the uniform"),
    # 1e-5 s off a 0.01 s step is 1e-3 of it, above the 1e-6 relative the reader allows (a
    # tolerance taken as 1e-6 / dt, 1e-4 s here, would let it through)
    ("0.00 1\n0.01 2\n0.02001 3\n0.03 4\n", "line 4: time 0.02001 after 0.01 breaks the"),
]


@pytest.mark.parametrize("rows, message", BAD_TIME_COLUMNS)
def test_a_bad_time_column_is_refused_naming_its_line_and_times(tmp_path, rows, message):
    path = tmp_path / "record.txt"
    path.write_text("Time[s] Accel[g]\n" + rows)
    with pytest.raises(InputError, match=message):
        read_record(path)
