"""Record layouts from other projects and agencies, written here as small files in their
layouts, and the ways a reader must never read one wrongly (issue 11).

Each test writes the values it expects, so dt, sample count and PGA are checked against
numpy on those values, not against the reader; a refusal is checked by its message. The
layouts follow: DeepSoil/pystrata and eqsig ('NPTS DT' first line), ESM ASCII (the European
strong-motion database's KEY: value header), GeoNet V1A/V2A (16 text lines, 10 header lines;
field positions as gmprocess's geonet reader takes them, usgs/groundmotion-processing
src/gmprocess/io/geonet/core.py; the text lines as its test file
tests/data/geonet/us1000778i/20161113_110313_THZ_20.V1A), CDMG Volume 2 (the old accel line
the issue quotes), CESMD Volume 2 and USGS SMC (as the shared records of those formats).
"""
from pathlib import Path

import numpy as np
import pytest

from analysis.errors import InputError
from analysis.motions.records import G_STANDARD, load_record, read_record
from analysis.runs import SimulationParams, run_single

RNG = np.random.default_rng(11)
TO_SI = {"g": G_STANDARD, "cm/s^2": 0.01, "m/s^2": 1.0}


def write(tmp_path, name, text, encoding="utf-8"):
    path = tmp_path / name
    path.write_text(text, encoding=encoding)
    return path


def assert_record(record, dt, acc, units):
    """dt, count and PGA of a read record against the values the test wrote."""
    acc = np.asarray(acc, dtype=float)
    assert record.dt == pytest.approx(dt, rel=1e-12)
    assert record.n == acc.size
    assert record.units == units
    assert record.pga == pytest.approx(np.max(np.abs(acc)) * TO_SI[units], rel=1e-12)
    assert np.allclose(record.acc, acc * TO_SI[units], rtol=1e-12, atol=0)


def refused(path, *fragments, **kwargs):
    with pytest.raises(InputError) as err:
        read_record(path, **kwargs)
    message = str(err.value)
    assert "\n" not in message and str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def motion(n, dt=0.01):
    """A smooth ground motion (g), its velocity (m/s) and displacement (m): three columns
    of a table, each smooth in time and of its own size."""
    t = np.arange(n) * dt
    acc = 0.3 * np.sin(2 * np.pi * 2.0 * t) * np.exp(-0.2 * t)
    vel = np.cumsum(acc) * G_STANDARD * dt
    return t, acc, vel, np.cumsum(vel) * dt


# --- tables of several columns are read by their labels, never flattened ----------------------

def test_labelled_table_with_byte_order_mark_reads_the_acceleration_column(tmp_path):
    t, acc, vel, disp = motion(200)
    rows = "".join(f"{a:.2f},{b:.6f},{c:.6f},{d:.6f}\n" for a, b, c, d in zip(t, acc, vel, disp))
    path = write(tmp_path, "tavd.csv", "Time [s],Acceleration [g],Velocity [m/s],"
                 "Displacement [m]\n" + rows, encoding="utf-8-sig")
    record = read_record(path)
    assert_record(record, 0.01, np.round(acc, 6), "g")
    assert record.channel == "column 2 of 4 'Acceleration [g]'"


def test_unlabelled_table_with_a_time_column_is_refused_then_read_by_channel(tmp_path):
    t, acc, vel, disp = motion(100)
    u, n, e = acc, 0.5 * acc[::-1], -acc
    path = write(tmp_path, "cwb.txt", "#StationCode: TCU\n#DataSequence: Time U(+); N(+); E(+)\n"
                 + "".join(f"{a:8.3f}{b:10.5f}{c:10.5f}{d:10.5f}\n"
                           for a, b, c, d in zip(t, u, n, e)))
    refused(path, "line 3", "a table of 4 columns", "--channel N", dt=0.01, units="g")
    record = read_record(path, units="g", channel=3)
    assert_record(record, 0.01, np.round(n, 5), "g")
    assert record.channel == "column 3 of 4"
    refused(path, "column 1 'time' is not an acceleration", units="g", channel=1)


def test_labels_that_name_no_acceleration_column_are_refused(tmp_path):
    path = write(tmp_path, "une.txt", "time U N E\n" + "".join(
        f"{0.01 * i:.2f} {i % 3} {i % 5} {i % 7}\n" for i in range(10)))
    refused(path, "line 1", "columns 1 'time', 2 'U', 3 'N', 4 'E'", "--channel N",
            units="g")
    record = read_record(path, units="g", channel=4)
    assert_record(record, 0.01, [i % 7 for i in range(10)], "g")


def test_unlabelled_acc_vel_disp_table_is_refused(tmp_path):
    _, acc, vel, disp = motion(400)
    path = write(tmp_path, "avd.txt", "".join(f"{a:.6f} {b:.6f} {c:.6f}\n"
                                              for a, b, c in zip(acc, vel, disp)))
    refused(path, "line 1", "read as a table of 3 quantities", dt=0.01, units="g")


def test_one_series_several_a_line_is_still_read_in_time_order(tmp_path):
    """White noise cut 6 a line (the hardest series to tell from a table) reads as one series."""
    acc = np.round(RNG.normal(0, 0.1, 600), 5)
    lines = "".join(" ".join(f"{x:9.5f}" for x in acc[i:i + 6]) + "\n" for i in range(0, 600, 6))
    path = write(tmp_path, "six.dat", "# dt = 0.02\n# units = g\n" + lines)
    assert_record(read_record(path), 0.02, acc, "g")
    refused(path, "one-series file holds one channel", channel=2)


# --- a leading 'NPTS DT' line ------------------------------------------------------------------

def test_npts_dt_line_then_values_one_a_line(tmp_path):
    """DeepSoil/pystrata: '11800 0.005' then the values."""
    acc = np.round(RNG.normal(0, 0.2, 40), 4)
    path = write(tmp_path, "deepsoil.txt", f"{acc.size} 0.005\n" + "".join(f"{x}\n" for x in acc))
    assert_record(read_record(path, units="g"), 0.005, acc, "g")


def test_name_line_then_npts_dt_then_values_several_a_line(tmp_path):
    """eqsig: a name line, '4684 0.0100', then the values."""
    acc = np.round(RNG.normal(0, 0.2, 23), 4)
    lines = "".join(" ".join(str(x) for x in acc[i:i + 5]) + "\n" for i in range(0, 23, 5))
    path = write(tmp_path, "eqsig.txt", f"test_motion\n{acc.size} 0.0100\n" + lines)
    assert_record(read_record(path, units="g"), 0.01, acc, "g")


def test_npts_dt_line_then_time_and_value_rows(tmp_path):
    acc = np.round(RNG.normal(0, 0.2, 30), 4)
    rows = "".join(f"{0.005 * i:.3f} {x}\n" for i, x in enumerate(acc))
    path = write(tmp_path, "pairs.txt", f"{acc.size} 0.005\n" + rows)
    assert_record(read_record(path, units="g"), 0.005, acc, "g")
    path = write(tmp_path, "pairs_wrong_dt.txt", f"{acc.size} 0.01\n" + rows)
    refused(path, "the time column steps 0.005 s but the header states 0.01 s", units="g")


def test_npts_dt_line_whose_count_does_not_match_is_refused(tmp_path):
    path = write(tmp_path, "count.txt", "12 0.005\n0.1\n0.2\n0.3\n")
    refused(path, "line 1", "'NPTS DT' line (12 points at 0.005 s), but 3 values in 3 rows",
            units="g")


# --- header lines, units and sanity ------------------------------------------------------------

def test_text_header_lines_that_start_with_a_number(tmp_path):
    acc = [0.0063, 0.00364, -0.00099, 0.00428]
    path = write(tmp_path, "peknold.txt", "Data for El Centro 1940\n4 points at equal spacing "
                 "of 0.02 sec\nThe units are (g)\n" + "\n".join(map(str, acc)) + "\n")
    assert_record(read_record(path), 0.02, acc, "g")


def test_peer_like_file_whose_third_line_states_units(tmp_path):
    acc = [0.001, -0.25, 0.125, 0.0625]
    path = write(tmp_path, "like.AT2", "Some record\nSome station\nThe units are (g)\n"
                 "NPTS=   4, DT=   .0050 SEC,\n" + " ".join(map(str, acc)) + "\n")
    assert_record(read_record(path), 0.005, acc, "g")
    assert_record(read_record(path, units="g"), 0.005, acc, "g")


def test_header_time_step_in_milliseconds(tmp_path):
    acc = [1.5, -2.5, 0.5]
    path = write(tmp_path, "ms.dat", "# time step = 10 ms\n# units = cm/s^2\n1.5\n-2.5\n0.5\n")
    assert_record(read_record(path), 0.01, acc, "cm/s^2")


def test_units_that_conflict_with_the_file_are_refused(shared_elcentro):
    refused(shared_elcentro, "units = 'g' conflicts with the units 'cm/s^2' the file states",
            units="g")


@pytest.fixture
def shared_elcentro(elcentro):
    return elcentro


def test_pga_above_10_g_is_refused_unless_units_are_stated_and_accepted(tmp_path):
    acc = [0.5, -12.5, 3.0]
    path = write(tmp_path, "table.txt", "# dt = 0.001\n0.5\n-12.5\n3.0\n")
    refused(path, "PGA 12.5 g read as values in time order in g", "--accept-high-pga",
            units="g")
    assert_record(read_record(path, units="g", accept_high_pga=True), 0.001, acc, "g")
    stated = write(tmp_path, "stated.txt", "# dt = 0.001, units = g\n0.5\n-12.5\n3.0\n")
    refused(stated, "PGA 12.5 g", accept_high_pga=True)  # the units must be stated by the user


def test_one_sample_is_no_record_and_is_not_blamed_on_duration(tmp_path):
    path = write(tmp_path, "one.txt", "# dt = 0.01, units = g\n0.1\n")
    refused(path, "one acceleration value found in the file; a record needs at least two")
    with pytest.raises(InputError) as err:
        run_single(SimulationParams(record=str(path)))
    assert "duration" not in str(err.value) and "at least two" in str(err.value)


# --- fixed layouts -----------------------------------------------------------------------------

def volume2(channels, dt=0.005):
    """A CESMD Volume 2 file: per channel its first line, the accel block (8f10.5), veloc."""
    text = ""
    for k, acc in enumerate(channels, 1):
        text += (f"Corrected accelerogram   12345-X1234-99001.01      Chan  {k}: {90 * k} Deg"
                 "     from\nStation No. 12345\n")
        text += (f"{len(acc):6d} points of accel data equally spaced at {dt:.3f} sec, in "
                 "cm/sec2. (8f10.5)\n")
        text += "".join("".join(f"{x:10.5f}" for x in acc[i:i + 8]) + "\n"
                        for i in range(0, len(acc), 8))
        text += (f"{len(acc):6d} points of veloc data equally spaced at {dt:.3f} sec, in "
                 "cm/sec.  (8f10.6)\n" + "".join(f"{0.0:10.6f}\n" for _ in acc))
    return text


def test_volume2_fields_that_fill_their_width_are_sliced_by_it(tmp_path):
    """Two positive f10.5 values of 1000 cm/s^2 or more run together: '1234.567891000.00000'."""
    first = [1234.56789, 1000.0, -999.12345, 0.001, 12.5, 2000.25, 1500.5, 1000.0, -3.25]
    second = [1.0, -2.0, 3.0]
    path = write(tmp_path, "two.v2", volume2([first, second]))
    record = read_record(path, accept_high_pga=False)
    assert_record(record, 0.005, first, "cm/s^2")
    assert record.channel == "channel 1 of 2 (Chan 1: 90 Deg)"
    second_read = load_record(f"{path}#2")
    assert_record(second_read, 0.005, second, "cm/s^2")
    assert second_read.channel == "channel 2 of 2 (Chan 2: 180 Deg)"
    refused(path, "channel 3 asked for, but this Volume 2 file holds 2 channel(s)", channel=3)


def test_shared_volume2_channels_match_their_header_peaks(shared_records):
    """PROVENANCE.md: channel peaks -388.166 / -261.805 / -108.852 cm/s^2 (the file's header)."""
    path = shared_records / "other/ce89486SampleInput.v2"
    for channel, peak in ((1, 388.166), (2, 261.805), (3, 108.852)):
        record = read_record(path, channel=channel)
        assert record.pga == pytest.approx(peak / 100, abs=5e-4 / 100)
        assert record.n == 10100 and record.dt == 0.01


@pytest.fixture
def shared_records(elcentro):
    return elcentro.parent


def test_old_cdmg_volume2_accel_line(tmp_path):
    acc = [0.123, -45.5, 33.25, 1.0, -0.5, 7.75, 2.0, -3.0, 4.5, 8.0]
    values = "".join(" ".join(f"{x:9.3f}" for x in acc[i:i + 8]) + "\n" for i in range(0, 10, 8))
    path = write(tmp_path, "old.v2", "CORRECTED ACCELEROGRAM DATA   EL CENTRO\nCOMP S00E\n"
                 f"   {len(acc)} POINTS OF ACCEL DATA EQUALLY SPACED AT .020 SEC. "
                 "(UNITS: CM/SEC/SEC)\n" + values +
                 f"   {len(acc)} POINTS OF VELOC DATA EQUALLY SPACED AT .020 SEC.\n")
    assert_record(read_record(path), 0.02, acc, "cm/s^2")


def test_esm_ascii(tmp_path):
    acc = np.round(RNG.normal(0, 50, 12), 6)
    header = ("EVENT_NAME: CENTRAL_ITALY\nEVENT_ID: EMSC-20160824_0000006\nNETWORK: IT\n"
              "STATION_CODE: AMT\nSTREAM: HNE\nDATA_TYPE: ACCELERATION\nPROCESSING: manual\n"
              f"NDATA: {acc.size}\nSAMPLING_INTERVAL_S: 0.005000\nUNITS: cm/s^2\n"
              f"PGA_CM/S^2: {np.max(np.abs(acc)):.6f}\nUSER5:\n")
    path = write(tmp_path, "IT.AMT..HNE.ACC.ASC", header + "".join(f"{x:.6f}\n" for x in acc))
    assert_record(read_record(path), 0.005, acc, "cm/s^2")
    velocity = write(tmp_path, "IT.AMT..HNE.VEL.ASC",
                     header.replace("ACCELERATION", "VELOCITY") + "".join(f"{x}\n" for x in acc))
    refused(velocity, "line 6", "DATA_TYPE: VELOCITY: not an acceleration record")


def geonet(channels, corrected=True, dt=0.005):
    """GeoNet V1A/V2A: per channel 16 text lines, 10 lines of 10 header numbers, then the
    mm/s^2 blocks in fields of 8, 10 a line (V2A: acceleration, velocity, displacement)."""
    text = ""
    for acc, component in channels:
        n = len(acc)
        text += (f"{'Corrected' if corrected else 'Uncorrected'} accelerogram "
                 "20161113_110256_THZ_20 GNS Science\n"
                 + "".join(f"text line {i}\n" for i in range(2, 13))
                 + f"Component {component}\n" + "".join(f"text line {i}\n" for i in (14, 15, 16)))
        rows = np.zeros((10, 10))
        rows[3, :6] = [n, 0, 0, n, n if corrected else 0, n if corrected else 0]
        rows[6, 4:6] = dt
        text += "".join(" ".join(f"{x:g}" for x in row) + "\n" for row in rows)
        blocks = [acc, np.zeros(n), np.zeros(n)] if corrected else [acc]
        for block in blocks:
            text += "".join("".join(f"{x:8.1f}" for x in block[i:i + 10]) + "\n"
                            for i in range(0, n, 10))
    return text


@pytest.mark.parametrize("corrected", [True, False], ids=["V2A", "V1A"])
def test_geonet(tmp_path, corrected):
    first = [-0.4, 399.7, -12345.6, 250.0, 1.5, -2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5]
    second = [10.0, -20.0, 30.5]
    path = write(tmp_path, "THZ.V2A", geonet([(first, "S90E"), (second, "UP")], corrected))
    record = read_record(path)
    assert_record(record, 0.005, np.array(first) / 10, "cm/s^2")  # mm/s^2 -> cm/s^2
    assert record.channel == "channel 1 of 2 (Component S90E)"
    record = read_record(path, channel=2)
    assert_record(record, 0.005, np.array(second) / 10, "cm/s^2")
    assert record.channel == "channel 2 of 2 (Component UP)"


def test_geonet_short_of_its_count_is_refused_naming_the_count_line(tmp_path):
    """The point count is header row 4 (file line 16 + 4 = 20); a file cut short names it."""
    text = geonet([(np.arange(12.0), "S90E")], corrected=False)
    path = write(tmp_path, "THZ.V1A", text[:text.rindex("\n", 0, -1) + 1])  # the last line cut
    refused(path, "line 20: the header says 12 points but the file holds 10 values")


def smc(acc, rate=200.0):
    """USGS SMC: 11 text lines, 48 integers (8I10), 50 reals (5E15.7), one comment line, then
    the values (8E10.4)."""
    integers = np.full(48, -32768)
    integers[15], integers[16] = 1, len(acc)   # #16 comment lines, #17 points
    reals = np.full(50, 1.7e38)
    reals[1] = rate                            # #2 samples per second
    return ("2 CORRECTED ACCELEROGRAM\n" + "".join(f"text {i}\n" for i in range(2, 12))
            + "".join("".join(f"{x:10d}" for x in integers[i:i + 8]) + "\n"
                      for i in range(0, 48, 8))
            + "".join("".join(f"{x:15.7E}" for x in reals[i:i + 5]) + "\n" for i in range(0, 50, 5))
            + "| a comment\n"
            + "".join("".join(_e10_4(x) for x in acc[i:i + 8]) + "\n"
                      for i in range(0, len(acc), 8)))


def _e10_4(x: float) -> str:
    """Fortran E10.4 as SMC writes it: a one-digit exponent, '-2.2212E-1', ' 1.2345E+3'."""
    exponent = int(np.floor(np.log10(abs(x)))) if x else 0
    return f"{x / 10.0 ** exponent:.4f}E{exponent:+d}".rjust(10)


def test_smc_values_sliced_by_their_field_width(tmp_path):
    """Negative E10.4 fields run together ('-4.0000E+3-1.5000E+0') and are sliced by width."""
    acc = [1234.5, 1000.0, 2.5, 0.25, 3000.0, -4000.0, -1.5, 1.0, 2.0]
    assert_record(read_record(write(tmp_path, "big.smc", smc(acc))), 0.005, acc, "cm/s^2")


def test_uncorrected_smc_at_uneven_steps_says_what_it_is(tmp_path):
    path = write(tmp_path, "raw.smc", smc([1.0, 2.0], rate=1.7e38))
    message = refused(path, "states no sampling rate", "uneven steps", "cannot be run")
    assert "--dt" not in message


# --- choosing a channel in a run, and the study's [records] keys -------------------------------

def test_run_channel_from_flag_or_record_spec(tmp_path):
    path = write(tmp_path, "two.v2", volume2([[1.0, -2.0], [3.0, -4.0, 5.0]]))
    by_flag = SimulationParams(record=str(path), channel=2).validated()
    by_spec = SimulationParams(record=f"{path}#2").validated()
    assert (by_flag.record, by_flag.channel) == (by_spec.record, by_spec.channel) == (str(path), 2)
    with pytest.raises(InputError, match="names channel 2 but channel 1 is asked for too"):
        SimulationParams(record=f"{path}#2", channel=1).validated()
    with pytest.raises(InputError, match="channel = 1.5 must be a whole number"):
        SimulationParams(record=str(path), channel=1.5).validated()


STUDY = """
[building]
preset = "paper-4story"
[records]
{records}
[intensity]
measure = "scale"
levels = [1.0]
[friction]
samples = 1
mu_d = 0.05
"""


def study_records(tmp_path, records):
    from analysis.study.config import load_records, load_study
    path = write(tmp_path, "study.toml", STUDY.format(records=records))
    return load_records(load_study(path))


def test_study_records_take_dt_and_units_for_files_that_state_none(tmp_path):
    bare, other = [0.1, -0.2, 0.3], [5.0, -7.5]
    write(tmp_path, "bare.txt", "\n".join(map(str, bare)) + "\n")
    write(tmp_path, "other.txt", "\n".join(map(str, other)) + "\n")
    first, second = study_records(tmp_path, 'dt = 0.01\nunits = "g"\nfiles = ["bare.txt", '
                                  '{ file = "other.txt", dt = 0.02, units = "cm/s^2" }]')
    assert_record(first, 0.01, bare, "g")
    assert_record(second, 0.02, other, "cm/s^2")
    with pytest.raises(InputError, match=r"no time step found .*dt in \[records\]"):
        study_records(tmp_path, 'units = "g"\nfiles = ["bare.txt"]')
    # refused as the study's key, before any file is read
    with pytest.raises(InputError, match=r"study.toml \[records\]: units = 'furlongs' is not"):
        study_records(tmp_path, 'dt = 0.01\nunits = "furlongs"\nfiles = ["bare.txt"]')


def test_study_duration_shorter_than_a_time_step_is_refused(tmp_path):
    write(tmp_path, "coarse.txt", "# dt = 0.5, units = g\n0.1\n0.2\n0.3\n")
    with pytest.raises(InputError, match=r"duration = 0.25 s is shorter than the time step 0.5 s "
                       "of record 'coarse'"):
        study_records(tmp_path, 'files = ["coarse.txt"]\nduration = 0.25')
    assert study_records(tmp_path, 'files = ["coarse.txt"]\nduration = 0.5')[0].n == 2


def test_study_records_take_a_channel_per_file(tmp_path):
    write(tmp_path, "two.v2", volume2([[1.0, -2.0], [3.0, -4.0, 5.0]]))
    first, second = study_records(tmp_path,
                                  'files = [{ file = "two.v2", channel = 1 }, "two.v2#2"]')
    assert_record(second, 0.005, [3.0, -4.0, 5.0], "cm/s^2")
    assert (first.name, second.name) == ("two#1", "two#2")


# --- excerpts of other projects' test files (tests/data/records/README.md names them) ----------

DATA = Path(__file__).parent / "data" / "records"


def test_pystrata_npts_dt_line_then_time_value_rows():
    path = DATA / "pystrata_ChiChi_head.txt"
    rows = np.loadtxt(path, skiprows=1)          # numpy's reading of the same rows
    record = read_record(path, units="g")
    assert_record(record, 0.005, rows[:, 1], "g")
    assert rows[0, 0] == 0.005 and record.n == 30


def test_eqsig_name_line_then_npts_dt_then_values():
    path = DATA / "eqsig_short_motion_head.txt"
    assert_record(read_record(path, units="g"), 0.01, np.loadtxt(path, skiprows=2), "g")


def test_eqsig_avd_table_with_byte_order_mark():
    path = DATA / "eqsig_test_motion_avd_head.csv"
    table = np.loadtxt(path, delimiter=",", skiprows=1, encoding="utf-8-sig")
    record = read_record(path)
    assert_record(record, 0.01, table[:, 1], "g")
    assert record.channel == "column 2 of 4 'Acceleration [g]'"


def test_gmprocess_geonet_v1a():
    path = DATA / "gmprocess_THZ_head.V1A"
    values = np.loadtxt(path, skiprows=26).ravel()  # mm/s^2, 10 a line
    record = read_record(path)
    assert_record(record, 0.005, values / 10, "cm/s^2")
    assert record.channel == "(Component S90E)"


def test_cosmos_file_of_two_channels(tmp_path, shared_records):
    """The shared V2c twice, the second copy's values negated (each 1E15.6 field keeps its
    width): channel 2 is the negated first."""
    text = (shared_records / "other/us1000hyfh_akbmrp_AKBMR--n.1000hyfh.BNZ.--.acc.V2c"
            ).read_text()
    lines = text.splitlines()
    count = next(i for i, line in enumerate(lines) if "acceleration pts" in line)
    flip = {"   ": "  -", "  -": "   "}
    negated = lines[:count + 1] + [flip.get(line[:3], line[:3]) + line[3:]
                                   for line in lines[count + 1:]]
    path = write(tmp_path, "two.V2c", text + "\n".join(negated) + "\n")
    first, second = read_record(path), read_record(path, channel=2)
    assert first.channel == "channel 1 of 2" and second.channel == "channel 2 of 2"
    assert first.n == second.n == 42000 and first.dt == second.dt == 0.005
    assert np.array_equal(second.acc, -first.acc) and np.any(first.acc > 0)
    assert first.pga == pytest.approx(6.8515 / 100, abs=5e-5 / 100)  # PROVENANCE.md's peak
    refused(path, "channel 3 asked for, but this COSMOS file holds 2 channel(s)", channel=3)
    velocity = write(tmp_path, "vel.V2c", text.replace("acceleration pts", "velocity pts", 1))
    refused(velocity, "'42000 velocity pts", "not an acceleration record")
    # three channels: the middle one ends where the third starts
    path = write(tmp_path, "three.V2c", text + "\n".join(negated) + "\n" + text)
    middle = read_record(path, channel=2)
    assert middle.channel == "channel 2 of 3" and np.array_equal(middle.acc, -first.acc)
