"""Ground-motion record readers: the real shared records, and every bad-input error.

The real record files live outside the project; STICKSLIP_RECORDS points at them
(CI sets it to shared/records). Error cases use small files written into tmp_path.
"""
import math
import os
from pathlib import Path

import numpy as np
import pytest

from analysis.motions import records
from analysis.errors import InputError
from analysis.motions.records import G_STANDARD, Record, find_record, load_record, read_record


@pytest.fixture
def shared():
    folders = [p for p in os.environ.get("STICKSLIP_RECORDS", "").split(os.pathsep) if p]
    if not folders:
        pytest.skip("STICKSLIP_RECORDS is not set; set it to the shared/records folder "
                    "to test the real record files")
    return Path(folders[0])


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# Expected values are copied from shared/records/PROVENANCE.md (its "dt", "npts", "units",
# "PGA (g)" and "duration" columns), not from running this reader.
# (file, format note, dt s, npts, units, PGA g, duration s)
SHARED = [
    ("elcentro_1940_s00e.dat", "# header, 6 a line", 0.02, 2688, "cm/s^2", 0.3484, 53.74),
    ("elcentro_ns_peknold.dat", "# header, 8F10.5", 0.02, 1560, "g", 0.3188, 31.18),
    ("peer/RSN6_IMPVALL.I_I-ELC180.AT2", "AT2 (A)", 0.01, 5372, "g", 0.2808, 53.71),
    ("peer/RSN6_IMPVALL.I_I-ELC270.AT2", "AT2 (A)", 0.01, 5346, "g", 0.2107, 53.45),
    ("peer/IELC180.AT2", "AT2 (C)", 0.01, 4000, "g", 0.3129, 39.99),
    ("peer/Rinaldi228.AT2", "AT2 (A), filter poles", 0.01, 1991, "g", 0.8741, 19.90),
    ("peer/Rinaldi318.AT2", "AT2 (A), filter poles", 0.01, 1991, "g", 0.4723, 19.90),
    ("peer/ARL360.at2", "AT2 (C), CR CR LF", 0.02, 2000, "g", 0.3081, 39.98),
    ("peer/RSN77_SFERN_PUL164.AT2", "AT2 (A)", 0.01, 4172, "g", 1.2190, 41.71),
    ("peer/RSN181_IMPVALL.H_H-E06140.AT2", "AT2 (A)", 0.005, 7817, "g", 0.4473, 39.08),
    ("peer/RSN181_IMPVALL.H_H-E06230.AT2", "AT2 (A)", 0.005, 7818, "g", 0.4490, 39.09),
    ("peer/RSN879_LANDERS_LCN260.AT2", "AT2 (A)", 0.005, 9625, "g", 0.7252, 48.12),
    ("peer/RSN879_LANDERS_LCN345.AT2", "AT2 (A)", 0.005, 9625, "g", 0.7888, 48.12),
    ("peer/RSN753_LOMAP_CLS000.AT2", "AT2 (A)", 0.005, 7995, "g", 0.6447, 39.97),
    ("peer/RSN753_LOMAP_CLS090.AT2", "AT2 (A)", 0.005, 7999, "g", 0.4828, 39.99),
    ("peer/RSN808_LOMAP_TRI000.AT2", "AT2 (A)", 0.005, 7999, "g", 0.1003, 39.99),
    ("peer/NIS090.AT2", "AT2 (B)", 0.01, 4096, "g", 0.5027, 40.95),
    ("peer/RSN1512_CHICHI_TCU078-E.AT2", "AT2 (A)", 0.005, 18000, "g", 0.4473, 90.00),
    ("peer/RSN1160_KOCAELI_FAT000.AT2", "AT2 (A)", 0.005, 30598, "g", 0.1881, 152.99),
    ("peer/RSN140_TABAS_FER-T1.AT2", "AT2 (A)", 0.02, 2000, "g", 0.1049, 39.98),
    ("peer/RSN1633_MANJIL_ABBAR--L.AT2", "AT2 (A), CRLF", 0.02, 2676, "g", 0.5146, 53.50),
    ("other/Northridge.dat", "time/acc, tab", 0.01, 3989, "g", 0.5683, 39.88),
    ("other/elcentro_chopra.csv", "CSV time,acc (g)", 0.02, 1560, "g", 0.3188, 31.18),
    ("other/ce89486SampleInput.v2", "CESMD V2, channel 1 of 3", 0.01, 10100, "cm/s^2", 0.3958,
     100.99),
    ("other/us1000hyfh_akbmrp_AKBMR--n.1000hyfh.BNZ.--.acc.V2c", "COSMOS V2c", 0.005, 42000,
     "cm/s^2", 0.0070, 209.995),
    ("other/2516b_a.smc", "USGS SMC", 0.005, 41200, "cm/s^2", 0.0399, 206.00),
    ("other/ABSH010011140057.EW2", "KiK-net ASCII", 0.005, 23800, "cm/s^2", 0.0003, 119.0),
]


@pytest.mark.parametrize("name, fmt, dt, npts, units, pga_g, duration", SHARED,
                         ids=[row[0] for row in SHARED])
def test_shared_record_reads_as_provenance_states(shared, name, fmt, dt, npts, units, pga_g,
                                                  duration):
    record = read_record(shared / name)
    assert record.dt == pytest.approx(dt, rel=1e-9)
    assert record.n == npts
    assert record.units == units
    # PROVENANCE gives PGA in g to 4 decimals and duration to 2 (or fewer).
    assert record.pga / G_STANDARD == pytest.approx(pga_g, abs=5e-5)
    assert record.duration == pytest.approx(duration, abs=5.1e-3)
    assert record.acc.dtype == np.float64 and record.acc.ndim == 1
    assert record.name == Path(name).stem and record.source == str(shared / name)


# PROVENANCE's peaks in cm/s^2 (each matching the file's own header), to the digits given.
PEAKS_CM = [
    ("elcentro_1940_s00e.dat", 341.705, 5e-4),
    ("other/ce89486SampleInput.v2", 388.166, 5e-4),
    ("other/us1000hyfh_akbmrp_AKBMR--n.1000hyfh.BNZ.--.acc.V2c", 6.8515, 5e-5),
    ("other/2516b_a.smc", 39.10, 5e-3),
    ("other/ABSH010011140057.EW2", 0.289, 5e-4),
]


@pytest.mark.parametrize("name, peak_cm, tolerance", PEAKS_CM, ids=[row[0] for row in PEAKS_CM])
def test_peak_in_si_matches_header_peak(shared, name, peak_cm, tolerance):
    assert read_record(shared / name).pga == pytest.approx(peak_cm / 100, abs=tolerance / 100)


def test_elcentro_first_value_converted_from_cm(shared):
    assert read_record(shared / "elcentro_1940_s00e.dat").acc[0] == pytest.approx(0.12540)


@pytest.mark.parametrize("suffix, kind", [("VT2", "VELOCITY"), ("DT2", "DISPLACEMENT")])
def test_peer_velocity_and_displacement_are_refused(shared, suffix, kind):
    path = shared / f"peer/RSN1633_MANJIL_ABBAR--L.{suffix}"
    with pytest.raises(InputError, match="not an acceleration record") as err:
        read_record(path)
    assert str(path) in str(err.value) and kind in str(err.value)


def test_acc_is_read_only(shared):
    record = read_record(shared / "elcentro_1940_s00e.dat")
    with pytest.raises(ValueError):
        record.acc[0] = 1.0


def test_trimmed_keeps_samples_up_to_duration(shared):
    record = read_record(shared / "elcentro_1940_s00e.dat")
    assert record.trimmed(30).n == 1501       # t = 0, 0.02, ..., 30.00
    assert record.trimmed(30).duration == pytest.approx(30.0)
    assert record.trimmed(1000).n == record.n
    assert np.array_equal(record.trimmed(30).acc, record.acc[:1501])


def test_scaled_multiplies_acceleration_only():
    record = Record("r", 0.01, np.array([1.0, -2.0]), "m/s^2", "mem")
    doubled = record.scaled(2.0)
    assert np.array_equal(doubled.acc, [2.0, -4.0]) and doubled.pga == 4.0
    assert (doubled.dt, doubled.units, doubled.name) == (0.01, "m/s^2", "r")
    assert np.array_equal(record.acc, [1.0, -2.0])


@pytest.mark.parametrize("factor", [0, -1.0, math.nan, math.inf])
def test_scaled_refuses_bad_factor(factor):
    record = Record("r", 0.01, np.array([1.0]), "g", "mem")
    with pytest.raises(InputError, match=f"scale factor = {factor!r}"):
        record.scaled(factor)


@pytest.mark.parametrize("duration", [0, -5.0, math.nan])
def test_trimmed_refuses_bad_duration(duration):
    record = Record("r", 0.01, np.array([1.0, 2.0]), "g", "mem")
    with pytest.raises(InputError, match=f"duration = {duration!r}"):
        record.trimmed(duration)


def test_record_time_and_duration():
    record = Record("r", 0.5, np.zeros(5), "g", "mem")
    assert np.allclose(record.time, [0, 0.5, 1.0, 1.5, 2.0]) and record.duration == 2.0


# --- find_record / load_record -------------------------------------------------------

def test_find_record_by_bare_name_through_env(shared, monkeypatch):
    monkeypatch.setenv("STICKSLIP_RECORDS", str(shared))
    expected = shared / "peer" / "NIS090.AT2"
    assert find_record("NIS090") == expected          # without extension, in a subfolder
    assert find_record("nis090.at2") == expected      # case-insensitive, with extension
    assert find_record("peer/NIS090") == expected     # with its subfolder
    assert find_record("elcentro_1940_s00e") == shared / "elcentro_1940_s00e.dat"


def test_find_record_takes_an_existing_path(tmp_path):
    path = write(tmp_path, "any name.txt", "1\n")
    assert find_record(str(path)) == path


def test_find_record_searches_every_env_folder_then_project_records(tmp_path, monkeypatch):
    first, second, project = tmp_path / "a", tmp_path / "b", tmp_path / "project"
    for folder in (first, second, project):
        folder.mkdir()
    write(second, "quake.dat", "1\n")
    write(project, "quake.dat", "1\n")
    write(project, "local.dat", "1\n")
    monkeypatch.setattr(records, "PROJECT_RECORDS", project)
    monkeypatch.setenv("STICKSLIP_RECORDS", os.pathsep.join([str(first), str(second)]))
    assert find_record("quake") == second / "quake.dat"   # STICKSLIP_RECORDS comes first
    assert find_record("local") == project / "local.dat"


def test_find_record_ambiguous_name_lists_matches(tmp_path, monkeypatch):
    write(tmp_path, "quake.AT2", "")
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", "QUAKE.dat", "")
    monkeypatch.setenv("STICKSLIP_RECORDS", str(tmp_path))
    with pytest.raises(InputError, match="ambiguous") as err:
        find_record("quake")
    assert "quake.AT2" in str(err.value) and "QUAKE.dat" in str(err.value)


def test_find_record_not_found_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv("STICKSLIP_RECORDS", str(tmp_path))
    with pytest.raises(InputError) as err:
        find_record("no_such_quake")
    message = str(err.value)
    assert "'no_such_quake'" in message and str(tmp_path) in message
    assert str(records.PROJECT_RECORDS) in message and "STICKSLIP_RECORDS" in message


def test_load_record_scales_and_trims(shared, monkeypatch):
    monkeypatch.setenv("STICKSLIP_RECORDS", str(shared))
    full = load_record("elcentro_1940_s00e")
    record = load_record("elcentro_1940_s00e", scale=0.5, duration=30)
    assert record.n == 1501
    assert np.allclose(record.acc, 0.5 * full.acc[:1501])


# --- other accepted inputs -----------------------------------------------------------

def test_bare_values_need_and_take_dt_and_units(tmp_path):
    path = write(tmp_path, "bare.txt", "1.0 2.0 3.0\n4.0 5.0\n")
    record = read_record(path, dt=0.01, units="gal")
    assert np.allclose(record.acc, [0.01, 0.02, 0.03, 0.04, 0.05])
    assert (record.dt, record.units, record.n) == (0.01, "cm/s^2", 5)


def test_two_columns_without_time_label_use_increasing_first_column(tmp_path):
    path = write(tmp_path, "columns.txt", "0.00 0.1\n0.01 -0.2\n0.02 0.3\n")
    record = read_record(path, units="m/s^2")
    assert record.dt == pytest.approx(0.01) and np.allclose(record.acc, [0.1, -0.2, 0.3])


def test_csv_without_units_in_header_takes_units_argument(tmp_path):
    path = write(tmp_path, "quake.csv", "time,acc\n0,1\n0.02,2\n0.04,3\n")
    record = read_record(path, units="cm/s2")
    assert record.units == "cm/s^2" and record.dt == pytest.approx(0.02)
    assert np.allclose(record.acc, [0.01, 0.02, 0.03])


@pytest.mark.parametrize("spelling, canonical", [
    ("g", "g"), ("G", "g"), ("cm/s^2", "cm/s^2"), ("cm/s2", "cm/s^2"), ("cm/sec2", "cm/s^2"),
    ("gal", "cm/s^2"), ("m/s^2", "m/s^2"), ("m/s2", "m/s^2")])
def test_unit_spellings(tmp_path, spelling, canonical):
    path = write(tmp_path, "two.txt", "2.0\n-1.0\n")
    record = read_record(path, dt=0.01, units=spelling)
    factor = {"g": G_STANDARD, "cm/s^2": 0.01, "m/s^2": 1.0}[canonical]
    assert record.units == canonical and record.acc[0] == pytest.approx(2.0 * factor)


def test_explicit_units_equal_to_header_are_accepted(tmp_path):
    path = write(tmp_path, "h.dat", "# dt = 0.01\n# units = g\n1.0\n-0.5\n")
    assert read_record(path, units="G").acc[0] == G_STANDARD


def test_explicit_dt_equal_to_header_is_accepted(tmp_path):
    path = write(tmp_path, "h.dat", "# dt = 0.01 s, units = g\n1.0\n2.0\n")
    assert read_record(path, dt=0.01).dt == 0.01


# --- errors: each names the file and the offending value -----------------------------

def assert_input_error(path, *fragments, **kwargs):
    with pytest.raises(InputError) as err:
        read_record(path, **kwargs)
    message = str(err.value)
    assert "\n" not in message
    for fragment in (str(path),) + fragments:
        assert fragment in message, message


def test_non_numeric_value(tmp_path):
    path = write(tmp_path, "bad.dat", "# dt = 0.01, units = g\n1.0 2.0\n3.0 abc\n")
    assert_input_error(path, "line 3", "'abc' is not a number")


@pytest.mark.parametrize("token", ["nan", "inf", "-Infinity"])
def test_non_finite_value(tmp_path, token):
    path = write(tmp_path, "nan.dat", f"# dt = 0.01, units = g\n1.0\n{token}\n")
    assert_input_error(path, "line 3", repr(token), "not a finite number")


def test_no_time_step_says_pass_dt(tmp_path):
    path = write(tmp_path, "nodt.dat", "# units = g\n1.0 2.0 3.0\n")
    assert_input_error(path, "no time step", "--dt")


def test_non_uniform_time_column_names_the_line(tmp_path):
    path = write(tmp_path, "uneven.dat", "Time[s] Accel[g]\n0.00 1\n0.01 2\n0.025 3\n0.03 4\n")
    assert_input_error(path, "line 4", "0.025")


def test_labelled_time_column_that_goes_back_names_the_line(tmp_path):
    path = write(tmp_path, "back.csv", "time,acc (g)\n0,1\n0.02,2\n0.01,3\n0.06,4\n")
    assert_input_error(path, "line 4", "0.01")


def test_no_data(tmp_path):
    path = write(tmp_path, "empty.dat", "# dt = 0.01\n# units = g\n")
    assert_input_error(path, "no acceleration values")


@pytest.mark.parametrize("dt", [0, -0.01, math.nan])
def test_bad_dt_argument(tmp_path, dt):
    path = write(tmp_path, "v.txt", "1.0\n2.0\n")
    assert_input_error(path, f"dt = {dt!r}", dt=dt, units="g")


def test_header_dt_not_positive(tmp_path):
    path = write(tmp_path, "h.dat", "# dt = -0.01\n# units = g\n1.0\n2.0\n")
    assert_input_error(path, "-0.01", "> 0")


def test_peer_dt_not_positive(tmp_path):
    path = write(tmp_path, "zero.AT2", "PEER NGA STRONG MOTION DATABASE RECORD\nX\n"
                 "ACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   2, DT=   .0000 SEC,\n1 2\n")
    assert_input_error(path, "0.0", "> 0")


def test_dt_conflicting_with_header(tmp_path):
    path = write(tmp_path, "h.dat", "# dt = 0.02\n# units = g\n1.0\n2.0\n")
    assert_input_error(path, "dt = 0.01", "0.02", "conflicts", dt=0.01)


def test_unknown_units_argument(tmp_path):
    path = write(tmp_path, "v.txt", "1.0\n2.0\n")
    assert_input_error(path, "'furlongs/s^2'", dt=0.01, units="furlongs/s^2")


def test_no_units_says_pass_units(tmp_path):
    path = write(tmp_path, "two.dat", "Time[s] Accel\n0.0 1\n0.01 2\n")
    assert_input_error(path, "no units", "--units")


def test_peer_point_count_mismatch(tmp_path):
    path = write(tmp_path, "short.AT2", "PEER NGA STRONG MOTION DATABASE RECORD\nX\n"
                 "ACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   3, DT=   .0100 SEC,\n1 2\n")
    assert_input_error(path, "line 4", "3 points", "2 values")


def test_fixed_layout_file_cut_short(tmp_path):
    path = write(tmp_path, "cut.smc", "2 CORRECTED ACCELEROGRAM\n*\n")
    assert_input_error(path, "ends inside its USGS SMC header")


def test_labelled_time_series_with_extra_column(tmp_path):
    path = write(tmp_path, "three.csv", "time,ax (g)\n0,1\n0.01,2,3\n")
    assert_input_error(path, "line 3", "3 values")


def test_missing_file(tmp_path):
    assert_input_error(tmp_path / "nowhere.AT2", "cannot read")
