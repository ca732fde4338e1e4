"""Setting the isolator everywhere: building presets and TOML, `stickslip run` flags and cases
columns, studies (a sampled radius), the Rerun picture; bad values refused with exit 2 and
one line naming the key and the value, before anything runs."""
import math
import re

import numpy as np
import pandas as pd
import pytest

from analysis.buildings import G, load_building, paper_4story
from analysis.errors import InputError
from analysis.rerun_log import LoggedRun, read_recording, write_recording
from analysis.runs import SimulationParams, run_single
from analysis.study.config import buildings_of, load_records, parse_study, plan
from test_cli import cli, record  # noqa: F401 (record: a fixture)


@pytest.mark.parametrize("spec, radius", [("paper-4story:R=2.0", 2.0),
                                          ("paper-4story:m_b=470,R=2.5", 2.5),
                                          ("paper-sdof:T=0.5,R=2.0", 2.0),
                                          ("rigid-block:m=1000,R=3", 3.0)])
def test_presets_take_a_radius(spec, radius):
    b = load_building(spec)
    assert (b.isolator, b.radius) == ("pendulum", radius)
    assert b.restoring_stiffness == pytest.approx(b.total_mass * G / radius, rel=1e-15)
    assert load_building(spec.split(",R=")[0].split(":R=")[0]).isolator == "flat"


def test_building_toml_keys(tmp_path):
    path = tmp_path / "b.toml"
    path.write_text('masses = [1000.0]\nstiffnesses = [4e5]\nbase_mass = 1000.0\n'
                    'isolator = "pendulum"\nradius = 2.0\n')
    assert (load_building(str(path)).isolator, load_building(str(path)).radius) == ("pendulum", 2.0)


@pytest.mark.parametrize("argv, message", [
    (["--building", "paper-4story:R=0"], "R = 0.0 must be a finite radius > 0"),
    (["--building", "paper-4story:R=inf"], "R = inf must be a finite radius > 0"),
    (["--radius", "-1"], "--radius: radius = -1.0 must be a finite number > 0"),
    (["--radius", "nan"], "--radius: radius = nan must be a finite number > 0"),
    (["--isolator", "curved"], "--isolator: isolator = 'curved' is not known"),
    (["--isolator", "pendulum"], "--isolator: isolator = 'pendulum' needs a radius"),
    (["--isolator", "flat", "--radius", "2"], "radius = 2.0 is given with isolator = 'flat'"),
    (["--model", "FM2", "--mu-s", "0.03"], "--mu-s: mu_s = 0.03 must be >= mu_d = 0.05 for FM2"),
    # a rising law below the smallest delta the engine is checked at (runs.RISING_LAW_MIN_DELTA)
    (["--model", "FM3", "--mu-s", "0.03", "--delta", "0.0005"],
     "--delta: delta = 0.0005 with mu_s < mu_d (friction rising with speed) must be >= 0.001"),
])
def test_bad_isolator_values_exit_2_naming_key_and_value(record, capsys, argv, message):
    assert cli(["run", "--record", record, "--building", "rigid-block", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_building_toml_refuses_a_bad_radius(tmp_path, record, capsys):
    path = tmp_path / "b.toml"
    path.write_text('masses = []\nstiffnesses = []\nbase_mass = 1000.0\nisolator = "flat"\n'
                    'radius = 2.0\n')
    assert cli(["run", "--record", record, "--building", path]) == 2
    assert "radius = 2.0 is given with isolator = 'flat'" in capsys.readouterr().err


def test_run_flags_cases_column_and_preset_are_one_pendulum(record, tmp_path, capsys):
    # the same pendulum three ways; FM3 with mu_s < mu_d (friction rising with speed)
    flags = SimulationParams(building="rigid-block", record=str(record), model="FM3",
                             mu_d=0.10, mu_s=0.05, radius=2.0)
    by_flags = run_single(flags).row
    by_preset = run_single(SimulationParams(building="rigid-block:m=1000,R=2", record=str(record),
                                            model="FM3", mu_d=0.10, mu_s=0.05)).row
    cases = tmp_path / "cases.csv"
    cases.write_text("building,record,model,mu_d,mu_s,isolator,radius\n"
                     f"rigid-block,{record},FM3,0.10,0.05,pendulum,2.0\n"
                     f"rigid-block,{record},FM3,0.10,0.05,,\n")
    out = tmp_path / "results.csv"
    assert cli(["run", "--cases", cases, "--out", out]) == 0
    results = pd.read_csv(out)
    assert list(results["isolator"]) == ["pendulum", "flat"]
    assert results["radius"][0] == 2.0 and math.isnan(results["radius"][1])
    for q in ("base_disp_max", "base_disp_residual", "transitions"):
        assert by_flags[q] == by_preset[q] == results[q][0]
    assert results["base_disp_max"][0] != results["base_disp_max"][1]  # the spring acts
    assert cli(["run", "--record", record, "--building", "rigid-block", "--radius", 2,
                "--model", "FM3", "--mu-d", 0.1, "--mu-s", 0.05]) == 0
    assert "friction pendulum R=2 m, FM3 mu_d=0.1 mu_s=0.05" in capsys.readouterr().out


STUDY = """
name = "p"
[building]
preset = "paper-sdof"
T = 0.5
{building}
[records]
stochastic = {{ count = 2, seed = 1 }}
duration = 4.0
[intensity]
measure = "pga"
levels = [0.2, 0.4]
[friction]
models = ["FM1", "FM3"]
samples = 8
mu_d = 0.05
mu_ratio = {ratio}
"""


def test_study_samples_the_radius_in_the_friction_hypercube(tmp_path):
    text = STUDY.format(building='isolator = "pendulum"\nradius = { dist = "uniform", low = 1.0, high = 3.0 }',
                        ratio='{ dist = "uniform", low = 0.5, high = 2.0 }')
    study = parse_study(text, tmp_path / "p.toml")
    assert study.family.describe_isolator() == "friction pendulum, radius (m) uniform(low=1, high=3)"
    records = load_records(study)
    table = plan(study, records)
    # the radius is a building parameter: each simulation's building is on its radius
    buildings = buildings_of(study, records)
    assert all(buildings[i].radius == R and buildings[i].isolator == "pendulum"
               for i, R in zip(table["building"], table["radius"]))
    draws = table.drop_duplicates(["record", "level", "sample"])
    # one radius per friction sample, the same under every model (paired ratios) ...
    assert (table.groupby(["record", "level", "sample"])["radius"].nunique() == 1).all()
    # ... drawn in the Latin hypercube: one in each of the 32 equal strata of U(1, 3), and
    # mu_s < mu_d admitted for FM3 alone
    strata = np.floor((draws["radius"].to_numpy() - 1.0) / 2.0 * len(draws)).astype(int)
    assert sorted(strata) == list(range(len(draws)))
    assert (draws["mu_ratio"] < 1).any()


def test_a_family_member_keeps_its_isolator(tmp_path):
    # paper-4story:R=2.0 with its masses swept: every member rides the same surface, its
    # restoring stiffness W / R following its own mass (mass_factor 2: the storeys' and the
    # base's mass doubled, so twice the base's k_p); a radius sweep moves R alone
    text = STUDY.replace('preset = "paper-sdof"\nT = 0.5', 'preset = "paper-4story:R=2.0"')
    study = parse_study(text.format(building="mass_factor = [1.0, 2.0]", ratio="2.0"),
                        tmp_path / "p.toml")
    one, two = (study.family.member(p) for p in study.family.points())
    assert (one.isolator, one.radius, two.isolator, two.radius) == ("pendulum", 2.0,
                                                                    "pendulum", 2.0)
    assert two.restoring_stiffness == pytest.approx(2 * one.restoring_stiffness, rel=1e-15)
    study = parse_study(text.format(building="radius = [1.0, 4.0]", ratio="2.0"),
                        tmp_path / "p.toml")
    assert [study.family.member(p).radius for p in study.family.points()] == [1.0, 4.0]
    flat = parse_study(text.format(building='isolator = "flat"', ratio="2.0"), tmp_path / "p.toml")
    assert flat.family.member({}).isolator == "flat"


@pytest.mark.parametrize("building, ratio, message", [
    ('isolator = "pendulum"', "2.0", "isolator = 'pendulum' needs radius"),
    ('radius = { dist = "normal", mean = 2.0, std = 0.5 }', "2.0", "truncate it"),
    ('isolator = "flat"\nradius = 2.0', "2.0", "is given with isolator = 'flat'"),
    ('isolator = "curved"\nradius = 2.0', "2.0", "curved"),
])
def test_study_refuses_bad_isolators(tmp_path, building, ratio, message):
    with pytest.raises(InputError, match=message):
        parse_study(STUDY.format(building=building, ratio=ratio), tmp_path / "p.toml")


def test_study_with_fm2_keeps_mu_s_above_mu_d(tmp_path):
    text = STUDY.format(building="", ratio='{ dist = "uniform", low = 0.5, high = 2.0 }')
    with pytest.raises(InputError, match="mu_s >= mu_d"):
        parse_study(text.replace('["FM1", "FM3"]', '["FM1", "FM2", "FM3"]'), tmp_path / "p.toml")


@pytest.mark.parametrize("ratio, delta, message", [
    ("0.5", "0.0005", "delta = 0.0005 with mu_s < mu_d (friction rising with speed) must be >= 0.001"),
    ('{ dist = "uniform", low = 0.5, high = 2.0 }', '{ dist = "uniform", low = 0.0005, high = 1.0 }',
     "[friction.delta]: delta (uniform(low=0.0005, high=1)) down to 0.0005 with mu_s < mu_d"),
])
def test_study_refuses_a_rising_law_below_the_smallest_followed_delta(tmp_path, ratio, delta,
                                                                       message):
    text = STUDY.format(building="", ratio=ratio) + f"delta = {delta}\n"
    with pytest.raises(InputError, match=re.escape(message)):
        parse_study(text, tmp_path / "p.toml")
    # either side of the rule runs: a decaying law at small delta, a rising one at 0.001
    parse_study(STUDY.format(building="", ratio="2.0") + f"delta = {delta}\n", tmp_path / "q.toml")
    parse_study(STUDY.format(building="", ratio=ratio) + "delta = 0.001\n", tmp_path / "r.toml")


def test_rerun_building_rides_the_pendulum_surface(tmp_path):
    # the base mat's height in the picture is R - sqrt(R^2 - u_b^2), magnified as u_b is
    b = paper_4story().on("pendulum", 2.0, "test")
    u = np.array([0.0, 0.1, -0.2])
    history = {"time": np.arange(3.0), "ground_acc": np.zeros(3), "base_disp": u,
               "base_vel": np.zeros(3), "friction": np.zeros(3), "phase": np.ones(3),
               **{f"floor_{k}_{i}": np.zeros(3) for k in ("disp", "acc") for i in range(1, 5)}}
    rrd = write_recording(tmp_path / "p.rrd", [LoggedRun("FM1", {"model": "FM1"}, b, history)])
    slabs = read_recording(rrd)["/runs/FM1/building/slabs"]
    centres = np.array([np.asarray(c.tolist()) for c in slabs[slabs["time"].notna()]["Boxes2D:centers"]])
    scale = centres[2, 0, 0] / u[2]  # the magnification (5: 0.2 m to one storey)
    lift = scale * (2.0 - np.sqrt(4.0 - u ** 2))
    np.testing.assert_allclose(centres[:, :, 1] - np.arange(5), np.repeat(lift[:, None], 5, 1),
                               atol=1e-6)  # the recording stores f32
    assert lift[2] > 0.04


def test_a_sampled_radius_is_a_sensitivity_parameter():
    # Spearman's rho of the peaks with the radius, as with the friction parameters: a
    # synthetic table where the base displacement grows with R and the drift falls with it
    from analysis.study.aggregate import sensitivity
    study = parse_study(STUDY.format(building='radius = { dist = "uniform", low = 1.0, high = 3.0 }',
                                     ratio="2.0"), __import__("pathlib").Path("p.toml"))
    R = np.linspace(1.0, 3.0, 20)
    table = pd.DataFrame({"model": "FM1", "level": 0.2, "radius": R, "mu_d": 0.05,
                          "mu_ratio": 2.0, "v_s": 0.0423, "delta": 1.0,
                          **{q: np.zeros(20) for q in study.quantities}})
    table["base_disp_max"], table["drift_max"] = R ** 2, 1.0 / R
    rho = sensitivity(table, study).set_index(["quantity", "parameter"])["rho"]
    assert rho["base_disp_max", "radius"] == pytest.approx(1.0)
    assert rho["drift_max", "radius"] == pytest.approx(-1.0)
