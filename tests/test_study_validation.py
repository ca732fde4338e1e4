"""`stickslip study`: bad study files are refused before anything runs, with one line.

Every case here is refused at parse time (or, for a record, when the records are loaded,
before the plan is built), so no simulation runs: the whole file takes a second or two.
Each refusal goes through the command (exit code 2, one line on stderr, no --out folder
left behind) or through load_study's InputError where the command adds nothing.
"""
import math
import textwrap

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main
from analysis.errors import InputError
from analysis.runs import SimulationParams
from analysis.study import aggregate
from analysis.study import fragility as fr
from analysis.study.config import load_records, load_study, parse_study, plan

STUDY = """
[friction]
samples = 2
mu_d = 0.05
[intensity]
measure = "pga"
levels = [0.2, 0.4]
[building]
preset = "paper-4story"
[records]
files = ["{record}"]
duration = 4.0
"""  # the friction first: most of the cases below change it


def _write(tmp_path, text, record="", name="study.toml"):
    path = tmp_path / name
    path.write_text(text.replace("{record}", str(record)))  # TOML tables hold braces
    return path


def _changed(old, new):
    assert old in STUDY
    return STUDY.replace(old, new)


def refused(tmp_path, capsys, text, *fragments, record, extra=(), named=True):
    """Run `stickslip study` on the text: exit 2, one line naming the study file (unless
    named is False) and the fragments, and no output folder."""
    path = _write(tmp_path, text, record=record)
    out = tmp_path / "out"
    try:
        code = main(["study", str(path), "--out", str(out), *map(str, extra)])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("stickslip: error: "), err
    for fragment in ((str(path),) if named else ()) + fragments:
        assert fragment in lines[0], lines[0]
    assert not out.exists()
    return lines[0]


# --- the physical range of the friction parameters: run's rules, on every value a study draws

UNPHYSICAL = {
    # key = value in [friction] (FM1, FM2, FM3): what the line must say
    "mu_d negative": ("mu_d = -0.05", ["mu_d = -0.05 must be > 0"]),
    "mu_d zero": ("mu_d = 0", ["mu_d = 0.0 must be > 0"]),
    "mu_d fixed table": ('mu_d = { dist = "fixed", value = -0.05 }', ["mu_d = -0.05 must be > 0"]),
    "mu_d uniform across 0": ('mu_d = { dist = "uniform", low = -0.05, high = 0.05 }',
                              ["[friction.mu_d]", "down to -0.05", "mu_d must be > 0",
                               "truncate it with lower = 0"]),
    "mu_d normal": ('mu_d = { dist = "normal", mean = 0.05, std = 0.02 }',
                    ["[friction.mu_d]", "down to -inf", "truncate it with lower = 0"]),
    "mu_d normal truncated below 0": ('mu_d = { dist = "normal", mean = 0.05, std = 0.02, '
                                      'lower = -0.01 }', ["down to -0.01,", "lower = 0"]),
    "mu_ratio below 1": ("mu_d = 0.05\nmu_ratio = 0.8",
                         ["mu_ratio = 0.8 must be >= 1 (mu_s >= mu_d, for FM2, FM3)"]),
    "mu_ratio uniform below 1": ('mu_d = 0.05\nmu_ratio = { dist = "uniform", low = 0.5, high = 2.0 }',
                                 ["[friction.mu_ratio]", "down to 0.5", "lower = 1"]),
    "mu_ratio lognormal": ('mu_d = 0.05\nmu_ratio = { dist = "lognormal", median = 2, cov = 0.3 }',
                           ["[friction.mu_ratio]", "down to 0,", "truncate it with lower = 1"]),
    "v_s zero": ("mu_d = 0.05\nv_s = 0", ["v_s = 0.0 must be > 0 (for FM3)"]),
    "v_s negative": ("mu_d = 0.05\nv_s = -0.04", ["v_s = -0.04 must be > 0 (for FM3)"]),
    "delta zero": ("mu_d = 0.05\ndelta = 0", ["delta = 0.0 must be > 0 (for FM3)"]),
    "delta normal": ('mu_d = 0.05\ndelta = { dist = "normal", mean = 1, std = 1 }',
                     ["[friction.delta]", "truncate it with lower = 0"]),
    "nan from floating point": ('mu_d = { dist = "uniform", low = -1e308, high = 1e308 }',
                                ["cannot be computed in floating point"]),
    "lognormal cov 1e-200": ('mu_d = { dist = "lognormal", median = 0.05, cov = 1e-200 }',
                             ["cannot be computed in floating point"]),
}


@pytest.mark.parametrize("new, fragments", UNPHYSICAL.values(), ids=UNPHYSICAL)
def test_unphysical_friction_is_refused_with_the_truncation_that_fixes_it(
        tmp_path, capsys, elcentro, new, fragments):
    refused(tmp_path, capsys, _changed("mu_d = 0.05", new), *fragments, record=elcentro)


def test_no_numpy_warning_before_the_error(tmp_path, elcentro, recwarn):
    """low = -1e308, high = 1e308 overflowed into nan with two RuntimeWarnings first."""
    path = _write(tmp_path, _changed("mu_d = 0.05", 'mu_d = { dist = "uniform", low = -1e308, '
                                     'high = 1e308 }'), record=elcentro)
    with pytest.raises(InputError, match="floating point"):
        load_study(path)
    assert [str(w.message) for w in recwarn if issubclass(w.category, RuntimeWarning)] == []


ACCEPTED = {
    # physical, or not read by any model of the study: accepted on purpose. A continuous
    # distribution that ends at 0 draws 0 only at u = 0 exactly (1 in 2^53 per sample).
    "lognormal mu_d": 'mu_d = { dist = "lognormal", median = 0.05, cov = 0.3 }',
    "normal mu_d truncated at 0": 'mu_d = { dist = "normal", mean = 0.05, std = 0.02, lower = 0 }',
    "uniform mu_d from 0": 'mu_d = { dist = "uniform", low = 0.0, high = 0.1 }',
    "mu_ratio from exactly 1": 'mu_d = 0.05\nmu_ratio = { dist = "uniform", low = 1.0, high = 2.0 }',
    "v_s and delta unread without FM3": 'mu_d = 0.05\nv_s = -1\ndelta = 0\nmodels = ["FM1", "FM2"]',
}


@pytest.mark.parametrize("new", ACCEPTED.values(), ids=ACCEPTED)
def test_physical_or_unread_parameters_are_accepted(tmp_path, elcentro, new):
    load_study(_write(tmp_path, _changed("mu_d = 0.05", new), record=elcentro))


@pytest.mark.parametrize("key, value", [
    ("mu_d", 0.0), ("mu_d", 1e-9), ("mu_ratio", 1.0), ("mu_ratio", 1 - 1e-9),
    ("v_s", 0.0), ("v_s", 1e-9), ("delta", 0.0), ("delta", 1e-9)])
def test_run_and_study_draw_one_line(tmp_path, elcentro, key, value):
    """The same value is accepted by both or refused by both: one rule set (mu_s >= mu_d is
    FM2's rule; FM3 alone takes mu_s < mu_d, friction rising with speed)."""
    mu_d = value if key == "mu_d" else 0.05
    params = SimulationParams(record=str(elcentro), model="FM2" if key == "mu_ratio" else "FM3",
                              mu_d=mu_d,
                              mu_s=mu_d * (value if key == "mu_ratio" else 2.0),
                              **{k: value for k in ("v_s", "delta") if k == key})
    text = _changed("mu_d = 0.05", f"mu_d = 0.05\n{key} = {value!r}" if key != "mu_d"
                    else f"mu_d = {value!r}")
    path = _write(tmp_path, text, record=elcentro)
    outcomes = []
    for check in (params.validated, lambda: load_study(path)):
        try:
            check()
            outcomes.append("accepted")
        except InputError:
            outcomes.append("refused")
    assert outcomes[0] == outcomes[1], outcomes
    assert outcomes[0] == ("refused" if value in (0.0, 1 - 1e-9) else "accepted")


# --- limit states --------------------------------------------------------------------------

def test_residual_limit_state_compares_the_magnitude(tmp_path, elcentro):
    """A residual of -0.0116 m exceeds a 0.01 m capacity (it did not: the sign was compared).
    The lognormal capacity's probability is Phi(ln(|D| / C) / beta), in closed form here."""
    text = STUDY + textwrap.dedent("""
        [[limit_state]]
        name = "fixed"
        quantity = "base_disp_residual"
        capacity = 0.01
        [[limit_state]]
        name = "lognormal"
        quantity = "base_disp_residual"
        capacity = { median = 0.01, beta = 0.3 }
        """)
    study = load_study(_write(tmp_path, text, record=elcentro))
    demand = [-0.0116, 0.0116, -0.005, 0.0]
    results = pd.DataFrame({"model": "FM1", "record": range(4), "level": 0.2,
                            "base_disp_residual": demand})  # a record each: a count each
    ex, _ = aggregate.exceedance_counts(results, study)
    assert (ex["n"] == 1).all()
    np.testing.assert_array_equal(ex.loc[ex["limit_state"] == "fixed", "z"], [1, 1, 0, 0])
    phi = [0.5 * (1 + math.erf(math.log(abs(d) / 0.01) / 0.3 / math.sqrt(2))) if d else 0.0
           for d in demand]
    np.testing.assert_allclose(ex.loc[ex["limit_state"] == "lognormal", "z"], phi,
                               rtol=1e-12)  # ndtr against erf: agree to round-off


def test_limit_state_names_are_unique(tmp_path, capsys, elcentro):
    twice = "".join(f'[[limit_state]]\nname = "slid"\nquantity = "{q}"\ncapacity = 0.1\n'
                    for q in ("base_disp_max", "slip_time"))
    refused(tmp_path, capsys, STUDY + twice, "[[limit_state]] 2", "name = 'slid'",
            "[[limit_state]] 1", record=elcentro)


def test_storey_quantity_of_a_rigid_block_is_refused(tmp_path, capsys, elcentro):
    """A rigid block has no storeys: its drift is NaN and the fit had no stripes (its note
    said "fewer than two intensity levels")."""
    text = _changed('preset = "paper-4story"', 'preset = "rigid-block"') + \
        '[[limit_state]]\nname = "drift"\nquantity = "drift_max"\ncapacity = 0.01\n'
    refused(tmp_path, capsys, text, "quantity = 'drift_max' is not defined for rigid-block",
            "no storeys", record=elcentro)


def test_fragility_note_says_why_when_no_demand_is_known():
    table = pd.DataFrame({"model": "FM1", "record": [0, 0, 1, 1], "level": [0.2, 0.4] * 2,
                          "exceed": np.nan})
    fit = fr.fit_table(table, "level", "exceed", ["model"], n_boot=5)
    assert fit.loc[0, "note"] == "no simulation has a value (the demand is NaN throughout)"
    assert math.isnan(fit.loc[0, "theta"])


# --- models ----------------------------------------------------------------------------------

@pytest.mark.parametrize("models", ['["FM1"]', "[]"])
def test_a_study_compares_fm2_or_fm3_with_fm1(tmp_path, capsys, elcentro, models):
    """models = ["FM1"] or [] ran, then failed in the aggregates (No objects to concatenate);
    `study report` parses the stored text the same way, so it is refused there too."""
    text = _changed("samples = 2", f"samples = 2\nmodels = {models}")
    refused(tmp_path, capsys, text, f"models = {models.replace(chr(34), chr(39))}",
            "at least one of FM2, FM3", record=elcentro)
    with pytest.raises(InputError, match="at least one of FM2, FM3"):
        parse_study(text.replace("{record}", str(elcentro)), tmp_path / "stored.toml")


def test_study_report_refuses_a_study_of_fm1_alone(tmp_path, capsys, elcentro):
    """`study report` parses the study's stored text again: a run whose text says FM1 alone
    (edited here, as no such run can be made now) is refused with the same line."""
    import json
    text = _changed('preset = "paper-4story"', 'preset = "rigid-block"').replace(
        "duration = 4.0", "duration = 1.0")
    out = tmp_path / "out"
    assert main(["study", str(_write(tmp_path, text, record=elcentro)), "--out", str(out)]) == 0
    manifest = json.loads((out / "study.json").read_text())
    manifest["config"]["text"] = manifest["config"]["text"].replace(
        "samples = 2", 'samples = 2\nmodels = ["FM1"]')
    (out / "study.json").write_text(json.dumps(manifest))
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit:
        main(["study", "report", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert exit.value.code == 2 and len(lines) == 1, lines
    assert "models = ['FM1'] compares nothing" in lines[0]


# --- keys that were ignored ------------------------------------------------------------------

IGNORED = {
    "T with rigid-block": (('preset = "paper-4story"', 'preset = "rigid-block"\nT = 0.5'),
                           ["[building]", "T = 0.5 does not apply", "has no storeys"]),
    "normalized without suites": (("duration = 4.0", "duration = 4.0\nnormalized = true"),
                                  ["[records]", "normalized = true applies to suites"]),
}


@pytest.mark.parametrize("change, fragments", IGNORED.values(), ids=IGNORED)
def test_keys_that_would_be_ignored_are_refused(tmp_path, capsys, elcentro, change, fragments):
    (tmp_path / "frame.toml").write_text("masses = [1.0e4]\nstiffnesses = [1.0e6]\n"
                                         "base_mass = 1.0e4\n")
    refused(tmp_path, capsys, _changed(*change), *fragments, record=elcentro)


def test_rerun_runs_needs_rerun(tmp_path, capsys, elcentro):
    refused(tmp_path, capsys, STUDY, "--rerun-runs", "give --rerun FILE.rrd", record=elcentro,
            extra=["--rerun-runs", "1,2"], named=False)


# --- plausible intensities -------------------------------------------------------------------

IMPLAUSIBLE = {
    "pga 1e6 g": (("levels = [0.2, 0.4]", "levels = [0.2, 1e6]"),
                  ["levels[1] = 1000000.0 g is above 5 g"]),
    "pga in cm/s^2": (("levels = [0.2, 0.4]", "levels = [200.0]"), ["levels[0] = 200.0 g"]),
    "pgv 6 m/s": (('measure = "pga"', 'measure = "pgv"'),
                  ("levels = [0.2, 0.4]", "levels = [0.5, 6.0]"), ["levels[1] = 6.0 m/s is above 5 m/s"]),
    "sa 13 g": (('measure = "pga"', 'measure = "sa"\nperiod = 1.0'),
                ("levels = [0.2, 0.4]", "levels = [13.0]"), ["levels[0] = 13.0 g is above 12.5 g"]),
    "sa period 1e6 s": (('measure = "pga"', 'measure = "sa"\nperiod = 1e6'),
                        ["period = 1000000.0 s is outside 0.01-10 s"]),
    "sa period in ms": (('measure = "pga"', 'measure = "sa"\nperiod = 0.001'),
                        ["period = 0.001 s is outside 0.01-10 s"]),
}


@pytest.mark.parametrize("case", IMPLAUSIBLE.values(), ids=IMPLAUSIBLE)
def test_implausible_intensities_are_refused(tmp_path, capsys, elcentro, case):
    *changes, fragments = case
    text = STUDY
    for old, new in changes:
        assert old in text
        text = text.replace(old, new)
    refused(tmp_path, capsys, text, "[intensity]", *fragments, record=elcentro)


def test_a_scale_factor_is_limited_by_the_pga_it_gives(tmp_path, elcentro):
    """A factor has no range of its own; the scaled record's PGA has (checked in the plan,
    once the records are read, before anything runs)."""
    study = load_study(_write(tmp_path, _changed('measure = "pga"\nlevels = [0.2, 0.4]',
                                                 'measure = "scale"\nlevels = [1.0, 200.0]'),
                              record=elcentro))
    with pytest.raises(InputError) as err:
        plan(study, load_records(study))
    assert str(err.value).startswith(f"{study.source} [intensity]: scale = 200 brings record "
                                     "'elcentro_1940_s00e' to a PGA of ")
    assert "above 5 g" in str(err.value)


def test_a_pga_level_at_the_limit_makes_a_plan(tmp_path, elcentro):
    study = load_study(_write(tmp_path, _changed("levels = [0.2, 0.4]", "levels = [5.0]"),
                              record=elcentro))
    assert len(plan(study, load_records(study))) == 2 * 3


@pytest.mark.parametrize("intensity", ['measure = "pga"\nlevels = [5.0]',
                                       'measure = "pgv"\nlevels = [5.0]',
                                       'measure = "sa"\nperiod = 10.0\nlevels = [12.5]',
                                       'measure = "sa"\nperiod = 0.01\nlevels = [0.1]',
                                       'measure = "scale"\nlevels = [1000.0]'])
def test_the_limits_themselves_are_accepted(tmp_path, elcentro, intensity):
    """Inclusive limits; a scale factor is not an intensity and has none of its own."""
    text = _changed('measure = "pga"\nlevels = [0.2, 0.4]', intensity)
    load_study(_write(tmp_path, text, record=elcentro))


# --- size ------------------------------------------------------------------------------------

def test_a_plan_that_cannot_fit_is_refused_before_it_is_built(tmp_path, capsys, elcentro):
    """samples = 1e12 raised MemoryError while the plan was built: 1 record x 2 levels x
    1e12 samples x 3 models, about 350 B each (BYTES_PER_SIMULATION)."""
    refused(tmp_path, capsys, _changed("samples = 2", "samples = 1000000000000"),
            "[friction]", "6e+12 simulations need about 2.1 PB of memory", "give fewer samples",
            record=elcentro)


def test_generated_records_that_cannot_fit_are_refused_before_they_are_made(tmp_path, capsys):
    """count = 1e8 grew to 16 GB with no output: 1e8 records of 40 s at 0.01 s."""
    text = _changed('files = ["{record}"]\nduration = 4.0',
                    "[records.stochastic]\ncount = 100000000")
    refused(tmp_path, capsys, text, "[records.stochastic]",
            "count x samples = 100,000,000 x 4,001 need about 10.4 TB", record="unused")


# --- files -----------------------------------------------------------------------------------

def test_latin1_study_file_is_refused(tmp_path, capsys, elcentro):
    path = tmp_path / "study.toml"
    text = STUDY.replace("{record}", str(elcentro))
    path.write_bytes("# Zürich\n".encode("latin-1") + text.encode())
    with pytest.raises(InputError) as err:
        load_study(path)
    assert str(err.value) == (f"{path}: not UTF-8 text (byte 0xfc on line 1); save the file "
                              "as UTF-8")


def test_byte_order_mark_is_read_as_utf8(tmp_path, elcentro):
    """A UTF-8 byte order mark says what the file is: read, and the study is the same."""
    text = STUDY.replace("{record}", str(elcentro))
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(text)
    marked.write_bytes(b"\xef\xbb\xbf" + text.encode())
    a, b = load_study(plain), load_study(marked)
    assert a.fingerprint == b.fingerprint and a.friction == b.friction and a.text == b.text


def test_missing_record_names_the_study_file(tmp_path, elcentro):
    path = _write(tmp_path, _changed('files = ["{record}"]', 'files = ["no-such-record.at2"]'))
    with pytest.raises(InputError) as err:
        load_records(load_study(path))
    assert str(err.value).startswith(f"{path} [records]: no record 'no-such-record.at2'")
