"""Studies over families of buildings: the rules that make each building, the sampled and
swept parameters in the plan, and a sweep against separate studies of its points."""
import math
import os
import re
import textwrap
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import linalg, stats

from analysis.buildings import (G, engine_systems, family_member, fundamental_period,
                                load_building, paper_4story, paper_sdof)
from analysis.cli import main
from analysis.errors import InputError
from analysis.study.config import buildings_of, load_records, parse_study, plan
from analysis.study.sampling import sample

STUDY = """
name = "family"
[building]
preset = "paper-sdof"
T = 0.5
storey_height = 3.0
[records.stochastic]
count = 6
seed = 4
d5_95 = 3.0
t_mid = 3.0
duration = 10.0
[friction]
samples = 4
seed = 7
mu_d = { dist = "uniform", low = 0.03, high = 0.08 }
mu_ratio = { dist = "uniform", low = 1.5, high = 2.5 }
[intensity]
measure = "pga"
levels = [0.2, 0.4, 0.8]
[hazard]
im = [0.05, 0.1, 0.2, 0.4, 0.8, 1.6]
rate = [0.05, 0.02, 0.007, 0.002, 0.0005, 0.0001]
[[limit_state]]
name = "base 5 cm"
quantity = "base_disp_max"
capacity = 0.04
"""


def study_of(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return parse_study(path.read_text(), path)


def first_period(masses, stiffnesses) -> float:
    """T_1 from the generalised eigenproblem K phi = w^2 M phi, by scipy's eigvals of
    M^-1 K (not eigh, which buildings.modes uses)."""
    k = np.asarray(stiffnesses)
    n = len(k)
    K = np.diag(k + np.append(k[1:], 0.0)) - np.diag(k[1:], 1) - np.diag(k[1:], -1)
    w2 = np.sort(linalg.eigvals(np.linalg.solve(np.diag(masses), K)).real)
    return 2 * math.pi / math.sqrt(w2[0])


# --- the rules ------------------------------------------------------------------------------

@pytest.mark.parametrize("storeys, T", [(4, 0.8), (8, 0.8), (1, 0.2), (2, 1.5)])
def test_the_period_rule_gives_the_requested_period(storeys, T):
    b = family_member(paper_4story(), storeys=storeys, T=T)
    # measured within 3e-15 of T; 1e-12 allowed
    assert first_period(b.masses, b.stiffnesses) == pytest.approx(T, rel=1e-12)
    # the storey rule: the paper's storey repeated, the base at its ratio to the storeys
    assert b.masses == (350.2,) * storeys and len(set(b.stiffnesses)) == 1
    assert b.base_mass / sum(b.masses) == pytest.approx(470.0 / (4 * 350.2), rel=1e-15)


def test_stiffness_factor_acts_after_the_period():
    b = family_member(paper_4story(), T=0.6, stiffness_factor=1.21)
    assert first_period(b.masses, b.stiffnesses) == pytest.approx(0.6 / 1.1, rel=1e-12)


def test_mass_factor_and_base_mass_ratio():
    b = family_member(paper_4story(), mass_factor=2.0, base_mass_ratio=0.5)
    assert b.masses == (700.4,) * 4 and b.base_mass == pytest.approx(0.5 * 4 * 700.4)
    assert b.stiffnesses == paper_4story().stiffnesses  # T is not asked: it changes
    assert fundamental_period(b) == pytest.approx(fundamental_period(paper_4story())
                                                  * math.sqrt(2.0), rel=1e-12)


def test_defaults_return_the_base_building_itself():
    assert family_member(paper_4story(), storeys=4, damping_ratio=0.05) == paper_4story()
    assert family_member(paper_sdof(0.5), T=0.5) == paper_sdof(0.5)


def test_unlike_storeys_have_no_storey_rule():
    from analysis.buildings import Building
    b = Building("frame", (2e4, 1e4), (3e7, 2e7), 2.5e4)
    with pytest.raises(InputError, match=re.escape("storeys = 3: frame has no rule")):
        family_member(b, storeys=3)


# --- the plan -------------------------------------------------------------------------------

def test_all_fixed_building_parameters_change_nothing(tmp_path):
    """Building parameters given at their defaults give today's plan: the friction draws of
    today's sampler, one building, the preset itself."""
    plain = study_of(tmp_path, STUDY)
    spelled = study_of(tmp_path, STUDY.replace("T = 0.5", "T = 0.5\nstoreys = 1\n"
                                               "damping_ratio = 0.05\nstiffness_factor = 1.0\n"
                                               "mass_factor = 1.0\nbase_mass_ratio = 1.0"),
                       "spelled.toml")
    records = load_records(plain)
    a, b = plan(plain, records), plan(spelled, records)
    pd.testing.assert_frame_equal(a, b)
    f = plain.friction
    today = sample(f.distributions, len(records) * 3 * f.samples, f.sampling, f.seed)
    first = a[a["model"] == "FM1"]
    assert (first["mu_d"].to_numpy() == today["mu_d"].to_numpy()).all()
    assert (a["building"] == 0).all()
    assert buildings_of(spelled, records) == [paper_sdof(0.5)]


def test_sampled_stiffness_reaches_its_marginal(tmp_path):
    """A lognormal stiffness_factor (cov 0.1, as regional studies take storey stiffness):
    the plan's draws fill every stratum of the Latin hypercube once, each building's
    stiffness is the factor times the nominal one, and its period follows."""
    text = STUDY.replace("T = 0.5", "T = 0.5\nstiffness_factor = "
                         "{ dist = \"lognormal\", median = 1.0, cov = 0.1 }")
    text = text.replace("samples = 4", "samples = 40")
    study = study_of(tmp_path, text)
    records = load_records(study)
    table = plan(study, records)
    draws = table[table["model"] == "FM1"]
    factor = draws["stiffness_factor"].to_numpy()
    n = len(factor)
    marginal = stats.lognorm(s=math.sqrt(math.log1p(0.1 ** 2)), scale=1.0)  # median 1, cov 0.1
    u = marginal.cdf(factor)
    assert sorted(np.floor(u * n).astype(int)) == list(range(n))  # one draw per stratum
    assert factor.std() / factor.mean() == pytest.approx(0.1, rel=0.05)
    buildings = buildings_of(study, records)
    k = np.array([buildings[i].stiffnesses[0] for i in draws["building"]])
    assert k / paper_sdof(0.5).stiffnesses[0] == pytest.approx(factor, rel=1e-14)
    assert draws["period"].to_numpy() == pytest.approx(0.5 / np.sqrt(factor), rel=1e-12)
    # the models of one draw share its building: paired ratios compare like with like
    assert table.groupby(["record", "level", "sample"])["building"].nunique().eq(1).all()
    # the friction draws are those of the study without the building distribution
    plain = plan(study_of(tmp_path, STUDY.replace("samples = 4", "samples = 40"), "p.toml"),
                 records)
    assert (plain["mu_d"].to_numpy() == table["mu_d"].to_numpy()).all()


def test_a_sweep_crosses_the_plan(tmp_path):
    study = study_of(tmp_path, STUDY.replace("T = 0.5", "T = [0.3, 0.6]\nstoreys = [1, 2]"))
    records = load_records(study)
    table = plan(study, records)
    assert study.sweep == ["storeys", "T"]
    assert len(table) == 4 * len(records) * 3 * 4 * 3
    assert table.groupby(["storeys", "T"])["building"].nunique().eq(1).all()
    assert table["building"].nunique() == 4
    for (storeys, T), rows in table.groupby(["storeys", "T"]):
        b = buildings_of(study, records)[rows["building"].iloc[0]]
        assert b.n == storeys and first_period(b.masses, b.stiffnesses) == pytest.approx(T)


def test_a_sweeps_points_equal_separate_studies(tmp_path, capsys):
    """Each point of a sweep, run in one study, gives the results and every aggregate of the
    study of that point alone, bit for bit (the friction draws are shared by the points)."""
    swept = tmp_path / "swept.toml"
    swept.write_text(STUDY.replace("T = 0.5", "T = [0.3, 0.6]"))
    assert main(["study", str(swept), "--out", str(tmp_path / "swept")]) == 0
    for T in (0.3, 0.6):
        alone = tmp_path / f"alone-{T}.toml"
        alone.write_text(STUDY.replace("T = 0.5", f"T = {T}"))
        assert main(["study", str(alone), "--out", str(tmp_path / f"alone-{T}")]) == 0
        for name in ("results.parquet", "summary.csv", "ratios.csv", "fragility.csv",
                     "sensitivity.csv", "risk.csv"):
            read = pd.read_parquet if name.endswith("parquet") else (  # the text, compared
                lambda path: pd.read_csv(path, dtype=str, keep_default_na=False))
            point, one = read(tmp_path / "swept" / name), read(tmp_path / f"alone-{T}" / name)
            point = point[point["T"].astype(float) == T]
            numbers = [c for c in ("sim", "building") if c in one.columns]  # of the run
            if name != "results.parquet":  # the sweep's tables have a column T
                point = point.drop(columns=["T"])
            pd.testing.assert_frame_equal(point.drop(columns=numbers).reset_index(drop=True),
                                          one.drop(columns=numbers), check_exact=True)
    capsys.readouterr()


# --- what is refused --------------------------------------------------------------------------

REFUSED = {
    "T negative": ("T = 0.5", "T = -0.5", "[building]: T = -0.5 must be > 0"),
    "T twice in a sweep": ("T = 0.5", "T = [0.5, 0.5]", "T = [0.5, 0.5] lists a value twice"),
    "storeys not whole": ("T = 0.5", "T = 0.5\nstoreys = [1, 2.5]",
                          "storeys[1] = 2.5 must be a whole number"),
    "storeys zero": ("T = 0.5", "T = 0.5\nstoreys = 0", "storeys = 0 must be >= 1"),
    "storeys sampled": ("T = 0.5", 'T = 0.5\nstoreys = { dist = "uniform", low = 1, high = 4 }',
                        "storeys = {'dist': 'uniform', 'low': 1, 'high': 4} cannot be a "
                        "distribution"),
    "damping 1": ("T = 0.5", "T = 0.5\ndamping_ratio = 1.0",
                  "damping_ratio = 1.0 must be below 1"),
    "damping reaching 1": ("T = 0.5", 'T = 0.5\ndamping_ratio = { dist = "uniform", low = 0.02, '
                           'high = 1.2 }', "takes values up to 1.2, and damping_ratio must be "
                           "below 1"),
    "stiffness zero": ("T = 0.5", "T = 0.5\nstiffness_factor = 0",
                       "stiffness_factor = 0 must be > 0"),
    "stiffness normal": ("T = 0.5", 'T = 0.5\nstiffness_factor = { dist = "normal", mean = 1, '
                         'std = 0.1 }', "[building.stiffness_factor]: normal(mean=1, std=0.1) "
                         "takes values down to -inf, and stiffness_factor must be > 0; "
                         "truncate it with lower = 0"),
    "mass negative": ("T = 0.5", "T = 0.5\nmass_factor = [1, -1]",
                      "mass_factor[1] = -1 must be > 0"),
    "base ratio zero": ("T = 0.5", "T = 0.5\nbase_mass_ratio = 0",
                        "base_mass_ratio = 0 must be > 0"),
    "height a string": ("storey_height = 3.0", 'storey_height = "3 m"',
                        "storey_height = '3 m' must be a number"),
    "unknown key": ("T = 0.5", "T = 0.5\nheight = 3", "unknown key 'height'"),
    "storeys of rigid-block": ('preset = "paper-sdof"\nT = 0.5', 'preset = "rigid-block"\n'
                               'storeys = 2', "storeys = 2 does not apply: rigid-block:m=1000 "
                               "has no storeys"),
    "hazard rising": ("rate = [0.05, 0.02,", "rate = [0.05, 0.06,",
                      "[hazard]: rate[1] = 0.06 must be below rate[0] = 0.05"),
    "hazard with scale": ('measure = "pga"', 'measure = "scale"',
                          "a hazard curve needs an intensity measure"),
    "hazard both": ("[hazard]", '[hazard]\nfile = "curve.csv"',
                    "im = [0.05, 0.1, 0.2, 0.4, 0.8, 1.6] goes with points"),
}


@pytest.mark.parametrize("old, new, fragment", REFUSED.values(), ids=REFUSED)
def test_bad_building_and_hazard_keys_are_refused(tmp_path, old, new, fragment):
    assert old in STUDY
    with pytest.raises(InputError, match=re.escape(fragment)):
        study_of(tmp_path, STUDY.replace(old, new))


def test_building_distributions_count_their_buildings_in_memory(tmp_path, monkeypatch):
    # 21 600 buildings (one per record, level and sample) need 10 kB each on top of the
    # 64 800 simulations' 350 B: 239 MB, refused on a machine of 205 MB; the simulations
    # alone (22.7 MB) would pass
    text = STUDY.replace("T = 0.5", 'T = 0.5\nstiffness_factor = { dist = "lognormal", '
                         'median = 1.0, cov = 0.1 }').replace("samples = 4", "samples = 1200")
    pages = {"SC_PHYS_PAGES": 50_000, "SC_PAGE_SIZE": 4096}
    monkeypatch.setattr(os, "sysconf", pages.__getitem__)
    with pytest.raises(InputError, match=re.escape(
            "[friction]: 64,800 simulations of 21,600 buildings need about 239 MB of memory "
            "and this machine has 205 MB")):
        study_of(tmp_path, text)


def test_a_hazard_file(tmp_path):
    (tmp_path / "curve.csv").write_text("im,rate\n0.1,0.02\n0.4,0.002\n1.6,0.0001\n")
    text = re.sub(r"im = \[.*\]\nrate = \[.*\]", 'file = "curve.csv"', STUDY)
    study = study_of(tmp_path, text)
    assert study.hazard.im == (0.1, 0.4, 1.6) and study.hazard.rate == (0.02, 0.002, 0.0001)
    (tmp_path / "curve.csv").write_text("pga,rate\n0.1,0.02\n0.4,0.002\n")
    with pytest.raises(InputError, match=re.escape("columns ['pga', 'rate']: a hazard file "
                                                   "has the columns im and rate")):
        study_of(tmp_path, text)
    (tmp_path / "curve.csv").write_text("im,rate\n0.1,0.02\n0.4,x\n")
    with pytest.raises(InputError, match=re.escape("curve.csv: row 2, column rate: 'x' is not "
                                                   "a number")):
        study_of(tmp_path, text)


def test_a_batch_of_mixed_buildings_equals_each_building_alone():
    """study.run.launch runs a batch whose simulations each name their building as one
    launch per storey count and isolator, the buildings on the engine's building axis. Every
    output of every simulation must be bit for bit what a launch of its building alone gives
    (the kernel reads a simulation's building by its index: nothing is shared between them).
    Buildings of 4 and 1 storeys, on flat sliders and pendulums, and a rigid block, shuffled."""
    from kernels.batch import Batch, PackedRecords, run_batch
    from kernels.friction import MODELS
    from analysis.study.run import launch
    base = paper_4story()
    buildings = [base, family_member(base, mass_factor=1.2, damping_ratio=0.03),
                 family_member(base, stiffness_factor=0.8, radius=2.0), base.on("pendulum", 3.0, "t"),
                 paper_sdof(0.5), family_member(paper_sdof(0.4), radius=1.5),
                 load_building("rigid-block")]
    systems = [engine_systems(b) for b in buildings]
    t = np.arange(0.0, 6.0, 0.01)
    packed = PackedRecords.pack([(3.0 * np.sin(2 * np.pi * t) * np.exp(-0.3 * t), 0.01),
                                 (2.0 * np.sin(5.0 * t) * (t < 4), 0.01)])
    rng = np.random.default_rng(3)
    n = 70
    building = rng.permutation(np.arange(n) % len(buildings))
    mu_d = rng.uniform(0.03, 0.08, n)
    batch = Batch(model=np.array([MODELS[m] for m in rng.choice(["FM1", "FM2", "FM3"], n)],
                                 dtype=np.int32), mu_d=mu_d, mu_s=mu_d * rng.uniform(0.5, 2.0, n),
                  v_s=np.full(n, 0.0423), delta=np.full(n, 1.0),
                  record=rng.integers(0, 2, n).astype(np.int32), scale=rng.uniform(0.5, 1.5, n))
    batch = replace(batch, mu_s=np.where(batch.model == MODELS["FM2"], 1.5 * mu_d, batch.mu_s))
    mixed = launch(systems, packed, batch, building).peaks
    for b in range(len(buildings)):
        at = np.flatnonzero(building == b)
        alone = run_batch(systems[b], packed, Batch(**{
            k: getattr(batch, k)[at] for k in ("model", "mu_d", "mu_s", "v_s", "delta",
                                               "record", "scale")}), g=G).peaks
        for name, values in alone.items():
            np.testing.assert_array_equal(mixed[name][at], values, err_msg=f"{name}, building {b}")
