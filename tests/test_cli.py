"""The stickslip command, driven in-process (a second process would pay Taichi's start-up).

Simulations use two storey counts only (paper-4story, and paper-sdof / rigid-block, which
share the one-degree-of-freedom kernel), so the session compiles two kernels at most.
Every bad-input case must exit with code 2 and one line on stderr naming the field or file
and the value, before anything is simulated.
"""
import json
import math
import shutil
from pathlib import Path

import pandas as pd
import pytest

from analysis import runs
from analysis.cli import main
from analysis.runs import CASE_COLUMNS, PEAK_COLUMNS, SimulationParams, run_single


def cli(argv):
    """main's exit code: 0 when it returns, else SystemExit's."""
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


@pytest.fixture
def record(tmp_path):
    """A short synthetic record in g (for runs that are refused before they simulate)."""
    path = tmp_path / "pulse.csv"
    path.write_text("time,acc (g)\n" + "".join(f"{0.01 * i:.2f},{0.1 * (i % 7 - 3)}\n"
                                              for i in range(101)))
    return path


# --- single runs -----------------------------------------------------------------------------

def test_single_run_prints_what_ran_and_the_peaks_with_units(elcentro, capsys):
    argv = ["run", "--record", elcentro, "--duration", 5, "--model", "FM2",
            "--mu-d", 0.05, "--mu-s", 0.10]
    assert cli(argv) == 0
    out = capsys.readouterr().out
    what_ran = out.splitlines()[0]
    # PGA to 6 digits, of the first 5 s and of the whole record: the header's peak
    # 341.70508 cm/s^2 / 980.665 = 0.3484422 g (it falls at 2.1 s).
    for fragment in ("paper-4story", "elcentro_1940_s00e", "dt 0.02 s", "cm/s^2",
                     "PGA 0.348442 g at scale 1, whole record PGA 0.348442 g", "5 s",
                     "FM2 mu_d=0.05 mu_s=0.1"):
        assert fragment in what_ran, what_ran
    for label, unit in (("peak base displacement", " m"),
                        ("peak top floor displacement (rel. base)", " m"),
                        ("peak top floor absolute acceleration", " m/s^2"),
                        ("peak storey drift", " m"), ("residual base displacement", " m"),
                        ("slip time", " s"), ("stick/slip transitions", ""),
                        ("energy balance error", "")):
        line = next(line for line in out.splitlines() if label in line)
        assert line.endswith(unit), line


@pytest.mark.parametrize("flags, text", [
    (["--model", "fixed"], "fixed base (no sliding)"),
    (["--model", "fm1", "--mu-s", "0.2"], "FM1 mu_d=0.05\n"),  # FM1 ignores mu_s
    (["--model", "FM3", "--mu-s", "0.1", "--v-s", "0.05", "--delta", "0.8"],
     "FM3 mu_d=0.05 mu_s=0.1 v_s=0.05 m/s delta=0.8"),
])
def test_single_run_names_the_model_and_the_parameters_it_uses(elcentro, capsys, flags, text):
    argv = ["run", "--building", "paper-sdof:T=0.5", "--record", elcentro, "--duration", 2]
    assert cli(argv + flags) == 0
    out = capsys.readouterr().out
    assert "paper-sdof:T=0.5 (1 storey)" in out and text in out, out


def test_single_run_writes_its_time_history(elcentro, tmp_path, capsys):
    history = tmp_path / "history.csv"
    argv = ["run", "--building", "rigid-block", "--record", elcentro, "--duration", 2,
            "--history", history]
    assert cli(argv) == 0
    assert "n/a (no storeys)" in capsys.readouterr().out  # a block has no top floor
    table = pd.read_csv(history)
    assert {"time", "ground_acc", "base_disp", "base_vel", "friction", "phase"} <= set(table)
    assert table["time"].iloc[-1] == pytest.approx(2.0)


# --- cases files -----------------------------------------------------------------------------

CASES = """building,model,mu_d,mu_s,scale,duration
paper-4story,FM1,0.05,,1.0,5
paper-sdof:T=0.5,FM2,0.05,0.10,1.5,3
paper-4story,FM3,0.04,0.08,0.8,3
paper-sdof:T=0.5,fixed,,,1.0,5
paper-4story,FM2,0.06,0.12,2.0,5
"""


def test_cases_file_one_launch_per_building_rows_in_order_equal_to_single_runs(
        elcentro, tmp_path, capsys, monkeypatch):
    cases, out = tmp_path / "cases.csv", tmp_path / "results.csv"
    cases.write_text(CASES)
    launches = []
    run_batch = runs.run_batch
    monkeypatch.setattr(runs, "run_batch", lambda *a, **k: launches.append(a) or run_batch(*a, **k))

    assert cli(["run", "--cases", cases, "--out", out, "--record", elcentro]) == 0
    stdout, stderr = capsys.readouterr()
    assert "5 simulations, 2 buildings, 2 launches" in stdout
    assert "launch 1/2" in stderr and "launch 2/2" in stderr
    assert len(launches) == 2
    assert [len(records.length) for _, records, _ in launches] == [2, 2]  # 5 s and 3 s, packed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases.csv", "results.csv"]  # no temp

    exact = lambda text: float(text) if text else math.nan  # noqa: E731  (float(str) is exact)
    results = pd.read_csv(out, converters={c: exact for c in PEAK_COLUMNS})
    assert list(results.columns) == [*CASE_COLUMNS, "pga_g", *PEAK_COLUMNS]
    given = pd.read_csv(cases)
    assert list(results["building"]) == list(given["building"])
    assert list(results["model"]) == list(given["model"])
    for (_, row), (_, case) in zip(results.iterrows(), given.iterrows()):
        mu_s = None if math.isnan(case["mu_s"]) else case["mu_s"]
        mu_d = 0.05 if math.isnan(case["mu_d"]) else case["mu_d"]
        single = run_single(SimulationParams(
            building=case["building"], record=str(elcentro), scale=case["scale"],
            duration=case["duration"], model=case["model"], mu_d=mu_d, mu_s=mu_s))
        for name in PEAK_COLUMNS:
            a, b = row[name], single.row[name]
            assert a == b or (math.isnan(a) and math.isnan(b)), (name, a, b)


def test_cases_file_with_a_bad_row_writes_nothing(record, tmp_path, capsys):
    cases, out = tmp_path / "cases.csv", tmp_path / "results.csv"
    cases.write_text("building,mu_d\nrigid-block,0.05\nrigid-block,-1\n")
    assert_refused(["run", "--cases", cases, "--out", out, "--record", record], capsys,
                   str(cases), "row 2", "column mu_d", "-1.0")
    assert not out.exists()


# --- bench -----------------------------------------------------------------------------------

def test_bench_json_reports_each_model_and_its_error_against_the_reference(elcentro, capsys):
    assert cli(["bench", "--record", elcentro, "--n", 4, "--check", 1, "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [line["model"] for line in lines] == ["FM1", "FM2", "FM3"]
    keys = {"model", "n", "sims_per_s", "compile_s", "run_s", "max_rel_err", "check_n",
            "check_s", "building", "record", "duration", "seed"}  # the README's list
    for line in lines:
        assert set(line) == keys, line
        assert (line["n"], line["check_n"], line["duration"], line["seed"]) == (4, 1, 30.0, 0)
        assert line["building"] == "paper-4story"
        assert line["sims_per_s"] == pytest.approx(4 / line["run_s"], rel=1e-9)
        # the engine's accuracy at its default 2 substeps: at most 8.5e-5 (README, Accuracy
        # and bench); 3e-4 allowed. An error of 0 would mean the check compared nothing.
        assert 0 < line["max_rel_err"] < 3e-4, line


def test_bench_buildings_prints_both_rates_side_by_side(elcentro, capsys):
    assert cli(["bench", "--record", elcentro, "--n", 3, "--buildings"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "one shared building against a building of its own in every simulation" in out[0]
    assert out[1].split() == ["model", "n", "shared", "sims/s", "own", "sims/s", "ratio",
                              "systems_s"]
    for line, model in zip(out[2:], ("FM1", "FM2", "FM3"), strict=True):
        name, n, shared, own, ratio, _ = line.split()
        assert (name, n) == (model, "3") and float(ratio) == pytest.approx(
            float(own) / float(shared), rel=0.02, abs=0.01)  # of the rates as printed


ROOT = Path(__file__).resolve().parent.parent
AGAINST_KEYS = {"model", "n", "rounds", "sims_per_s", "against_sims_per_s", "ratio", "ratio_q1",
                "ratio_q3", "peak_rel_diff", "transitions_diff", "against", "record", "seed"}


def bench_against(elcentro, capsys, other) -> list[dict]:
    assert cli(["bench", "--record", elcentro, "--n", 12, "--rounds", 2, "--against", other,
                "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [line["model"] for line in lines] == ["FM1", "FM2", "FM3"]
    for line in lines:
        assert set(line) == AGAINST_KEYS and (line["n"], line["rounds"]) == (12, 2), line
        assert line["against"] == str(other) and line["sims_per_s"] > 0, line
        assert line["ratio_q1"] <= line["ratio"] <= line["ratio_q3"], line
    return lines


def test_bench_against_this_checkout_runs_the_same_cases_to_the_same_bits(elcentro, capsys):
    # the checkout's own kernels/, loaded a second time as another package: the same code on
    # the same cases, so the two engines' peaks and transitions agree exactly
    for line in bench_against(elcentro, capsys, ROOT):
        assert (line["peak_rel_diff"], line["transitions_diff"]) == (0.0, 0), line


def test_bench_against_a_changed_engine_shows_its_results_apart(elcentro, capsys, tmp_path):
    # a copy of kernels/ whose launcher raises every mu_d by 1 % (its kernels are this
    # build's, so Taichi loads them from its cache): the bench must run the copy, not this
    # build twice, and say how far apart they are (peaks 3.5e-2 to 0.27 apart on 20 cases)
    shutil.copytree(ROOT / "kernels", tmp_path / "kernels",
                    ignore=shutil.ignore_patterns("__pycache__"))
    launcher = tmp_path / "kernels" / "batch.py"
    text = launcher.read_text()
    changed = text.replace("    sims = batch.arrays()\n",
                           "    sims = batch.arrays()\n    sims[2][:] *= 1.01  # mu_d\n")
    assert changed != text
    launcher.write_text(changed)
    for line in bench_against(elcentro, capsys, tmp_path):
        assert line["peak_rel_diff"] > 1e-3 and line["transitions_diff"] > 0, line


def test_bench_against_refuses_a_checkout_whose_kernels_are_not_an_engine(elcentro, capsys,
                                                                          tmp_path):
    (tmp_path / "kernels").mkdir()
    init = tmp_path / "kernels" / "__init__.py"
    for text, fragment in (("def broken(:\n", "invalid syntax"), ("", "batch")):
        init.write_text(text)
        assert_refused(["bench", "--record", elcentro, "--n", 2, "--against", tmp_path], capsys,
                       "--against", f"{tmp_path}/kernels is not an engine", fragment)


@pytest.mark.parametrize("flags, fragments", [
    (["--against", "{tmp}"], ["--against", "no kernels/ package", "git worktree add"]),
    (["--against", "{root}", "--check", 2], ["--against", "without --check"]),
    (["--against", "{root}", "--buildings"], ["--against", "without --buildings"]),
    (["--rounds", 3], ["--rounds", "only with --against"]),
])
def test_bench_against_refuses_what_it_cannot_compare(elcentro, capsys, tmp_path, flags,
                                                      fragments):
    flags = [str(f).format(tmp=tmp_path, root=ROOT) for f in flags]
    assert_refused(["bench", "--record", elcentro, "--n", 2, *flags], capsys, *fragments)


# --- bad input: exit code 2, one line naming the field or file and the value -------------------

def assert_refused(argv, capsys, *fragments):
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stickslip: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


BAD_RECORDS = {
    "non-numeric": ("# dt = 0.01, units = g\n1.0 2.0\n3.0 abc\n", ["line 3", "'abc'"]),
    "nan": ("# dt = 0.01, units = g\n1.0\nnan\n", ["line 3", "'nan'"]),
    "no time step": ("# units = g\n1.0 2.0 3.0\n", ["no time step", "--dt"]),
    "non-uniform time": ("Time[s] Accel[g]\n0.00 1\n0.01 2\n0.025 3\n0.03 4\n",
                         ["line 4", "0.025"]),
    "no data": ("# dt = 0.01\n# units = g\n", ["no acceleration values"]),
}


@pytest.mark.parametrize("text, fragments", BAD_RECORDS.values(), ids=BAD_RECORDS)
def test_bad_record_file(tmp_path, capsys, text, fragments):
    path = tmp_path / "bad.dat"
    path.write_text(text)
    assert_refused(["run", "--building", "rigid-block", "--record", path], capsys,
                   str(path), *fragments)


BAD_FLAGS = {
    "mu_d zero": (["--mu-d", "0"], ["--mu-d", "mu_d = 0.0"]),
    "mu_d negative": (["--mu-d", "-0.05"], ["--mu-d", "mu_d = -0.05"]),
    "mu_d nan": (["--mu-d", "nan"], ["--mu-d", "mu_d = nan"]),
    "mu_s below mu_d": (["--model", "FM2", "--mu-s", "0.04"], ["--mu-s", "mu_s = 0.04", "0.05"]),
    "mu_s missing": (["--model", "FM3"], ["--mu-s", "FM3"]),
    "v_s zero": (["--model", "FM3", "--mu-s", "0.1", "--v-s", "0"], ["--v-s", "v_s = 0.0"]),
    "delta negative": (["--model", "FM3", "--mu-s", "0.1", "--delta", "-1"],
                       ["--delta", "delta = -1.0"]),
    "scale zero": (["--scale", "0"], ["--scale", "scale = 0.0"]),
    "scale past a plausible PGA": (["--scale", "20"],  # the record's 0.3 g to 6 g
                                   ["--scale", "scale = 20.0 brings record 'pulse' to a PGA "
                                    "of 6 g, above 5 g"]),
    "duration negative": (["--duration", "-5"], ["--duration", "duration = -5.0"]),
    "unknown model": (["--model", "FM4"], ["--model", "'FM4'"]),
    "unknown preset": (["--building", "paper-5story"], ["--building", "'paper-5story'"]),
    "preset bad parameter": (["--building", "paper-sdof:T=-1"], ["T = -1.0"]),
    "period past floating point": (["--building", "paper-sdof:T=1e-200"],  # OverflowError
                                   ["T = 1e-200 s makes the storey stiffness inf N/m"]),
    "period to a zero stiffness": (["--building", "paper-sdof:T=1e200"],  # named stiffnesses[0]
                                   ["T = 1e+200 s makes the storey stiffness 0 N/m"]),
    "paper-sdof without T": (["--building", "paper-sdof"],  # was "unknown building"
                             ["--building", "'paper-sdof' needs T", "paper-sdof:T=<period s>"]),
    "preset parameter of another": (["--building", "paper-4story:T=0.5"],
                                    ["paper-4story takes m_b and R only, not 'T'"]),
}


@pytest.mark.parametrize("flags, fragments", BAD_FLAGS.values(), ids=BAD_FLAGS)
def test_bad_flag(record, capsys, flags, fragments):
    assert_refused(["run", "--record", record, *flags], capsys, *fragments)


@pytest.mark.parametrize("key, values, fragment", [
    ("masses", "[350.2, -1.0]", "masses[1] = -1.0"),
    ("masses", "[0.0, 350.2]", "masses[0] = 0.0"),
    ("stiffnesses", "[573.6e3, 0.0]", "stiffnesses[1] = 0.0"),
    ("stiffnesses", "[-573.6e3, 573.6e3]", "stiffnesses[0] = -573600.0"),
])
def test_building_toml_with_non_positive_values(record, tmp_path, capsys, key, values, fragment):
    building = {"masses": "[350.2, 350.2]", "stiffnesses": "[573.6e3, 573.6e3]", key: values}
    path = tmp_path / "frame.toml"
    path.write_text("base_mass = 470.0\n" + "".join(f"{k} = {v}\n" for k, v in building.items()))
    assert_refused(["run", "--building", path, "--record", record], capsys, str(path), fragment)


def test_a_record_scaled_to_the_plausible_limit_runs(record, capsys):
    """5 g exactly (the pulse's 0.3 g times 5 / 0.3) is allowed, round-off and all."""
    assert cli(["run", "--building", "rigid-block", "--record", record, "--scale",
                repr(5.0 / 0.3)]) == 0
    assert "PGA 5 g at scale" in capsys.readouterr().out


def test_a_shake_table_signal_past_the_limit_runs_only_when_accepted(record, capsys):
    """6 g (the pulse's 0.3 g times 20) is refused as beyond any recorded motion, unless the
    user states the units and passes --accept-high-pga (a shake-table signal)."""
    argv = ["run", "--building", "rigid-block", "--record", record, "--scale", 20]
    assert_refused(argv, capsys, "--scale", "PGA of 6 g, above 5 g")
    assert cli(argv + ["--units", "g", "--accept-high-pga"]) == 0
    assert "PGA 6 g at scale 20" in capsys.readouterr().out


def test_a_building_the_engine_cannot_integrate_is_refused_in_one_line(record, capsys):
    """A base mass of 1e-300 kg makes the slip phase overdamped (a real eigenvalue): exit 2,
    naming the building, not a ValueError traceback from kernels/modal.py."""
    assert_refused(["run", "--building", "paper-4story:m_b=1e-300", "--record", record],
                   capsys, "paper-4story:m_b=1e-300", "slip phase has an overdamped mode")


def test_latin1_building_file_is_refused(record, tmp_path, capsys):
    path = tmp_path / "frame.toml"
    path.write_bytes('name = "Zürich"\nbase_mass = 470.0\nmasses = [350.2]\n'
                     'stiffnesses = [573.6e3]\n'.encode("latin-1"))
    assert_refused(["run", "--building", path, "--record", record], capsys, str(path),
                   "not UTF-8 text (byte 0xfc on line 1)")


def test_missing_record_says_how_to_give_one(capsys):
    assert_refused(["run"], capsys, "--record", "STICKSLIP_RECORDS", "records/")


def test_record_name_not_found(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("STICKSLIP_RECORDS", str(tmp_path))
    assert_refused(["run", "--record", "no_such_quake"], capsys, "'no_such_quake'", str(tmp_path))


BAD_CASES = {
    "unknown column": ("building,mu\nrigid-block,0.05\n", ["unknown column 'mu'"]),
    "non-numeric cell": ("building,scale\nrigid-block,abc\n", ["row 1, column scale", "'abc'"]),
    "mu_s below mu_d": ("model,mu_d,mu_s\nFM1,0.05,\nFM2,0.05,0.01\n",
                        ["row 2, column mu_s", "mu_s = 0.01"]),
    "unknown model": ("model\nFM1\nCoulomb\n", ["row 2, column model", "'Coulomb'"]),
    "unknown building": ("building\nrigid-block\ntower\n", ["row 2, column building", "'tower'"]),
    "no rows": ("building,model\n", ["no rows"]),
    "empty file": ("", ["empty"]),
    # one column given twice, once the names are read as flags are: one silently won
    "duplicate after normalisation": ("mu-d,mu_d\n0.05,0.06\n",
                                      ["duplicate column 'mu_d' (as 'mu-d' and 'mu_d')"]),
    "duplicate column": ("scale,scale\n1,2\n", ["duplicate column 'scale'"]),  # not 'scale.1'
    "row too long": ("building,model\nrigid-block,FM1\nrigid-block,FM1,0.05\n",  # was blamed
                     ["row 2 has 3 fields but the header names 2 columns"]),  # on the model
}


@pytest.mark.parametrize("text, fragments", BAD_CASES.values(), ids=BAD_CASES)
def test_bad_cases_file(record, tmp_path, capsys, text, fragments):
    cases = tmp_path / "cases.csv"
    cases.write_text(text)
    assert_refused(["run", "--cases", cases, "--out", tmp_path / "out.csv", "--record", record],
                   capsys, str(cases), *fragments)


def test_latin1_cases_file_is_refused(record, tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_bytes("building,record\nrigid-block,Zürich\n".encode("latin-1"))
    assert_refused(["run", "--cases", cases, "--out", tmp_path / "out.csv"], capsys,
                   str(cases), "not UTF-8 text (byte 0xfc on line 2)")


def test_cases_file_with_a_byte_order_mark_reads_its_first_column(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_bytes(b"\xef\xbb\xbfbuilding,scale\nrigid-block,2\n")
    table = runs.read_cases(cases)
    assert list(table.columns) == ["building", "scale"] and table.loc[0, "scale"] == "2"


def test_bad_flag_default_taken_by_a_row_names_the_flag(record, tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("building\nrigid-block\n")
    assert_refused(["run", "--cases", cases, "--out", tmp_path / "out.csv", "--record", record,
                    "--mu-d", "-1"], capsys, "row 1", "--mu-d", "mu_d = -1.0")


def test_missing_cases_file(tmp_path, capsys):
    missing = tmp_path / "missing.csv"
    assert_refused(["run", "--cases", missing, "--out", tmp_path / "out.csv"], capsys, str(missing))


def test_cases_need_out(tmp_path, capsys):
    assert_refused(["run", "--cases", tmp_path / "cases.csv"], capsys, "--out")


def test_usage_error_exits_2_without_traceback(capsys):
    assert cli(["run", "--mu-d", "abc"]) == 2
    err = capsys.readouterr().err
    assert "--mu-d" in err and "'abc'" in err and "Traceback" not in err


def test_out_folder_missing_is_refused_before_running(record, tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("building\nrigid-block\n")
    out = tmp_path / "no" / "results.csv"
    assert_refused(["run", "--cases", cases, "--out", out, "--record", record], capsys,
                   str(out), "does not exist")
