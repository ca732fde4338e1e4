"""`stickslip paper`: the reproduction of the paper's Tables 1-4 and Figures 4-8.

The whole study runs once per module, through the command itself, into a temporary folder;
the tests read what it wrote (the CSV tables, the PDF) and what it printed.
"""
import contextlib
import io
import math
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from analysis.paper import reproduce as paper
from analysis.buildings import load_building
from analysis.cli import main
from analysis.motions.records import Record

# Cells outside the tolerance, each with what is known about why (not skipped: asserted).
TABLE1_OFF = {
    (2.0, 0.02, "FD"): "the reference solver also gives 0.00504 m; the paper's own fixed-base "
                       "ratio implies 0.00522 m, so it is no rounding: not explained",
}
FIXED_OFF = {  # the ratio is divided by Table 1's FD at IF 2.0, mu_d 0.02 (above)
    (2, 2.0, "FD"): "FM1's FD, the denominator, is 3.2 % below the paper's 0.0052",
}


def cli(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


@pytest.fixture(scope="module")
def report(elcentro, tmp_path_factory):
    """The folder `stickslip paper` wrote, what it printed, and its tables read back."""
    out = tmp_path_factory.mktemp("paper")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
        assert cli(["paper", "--record", elcentro, "--out", out]) == 0
    tables = pd.concat(pd.read_csv(out / f"table{t}.csv") for t in (1, 2, 3, 4))
    return out, printed.getvalue(), tables, pd.read_csv(out / "disagreements.csv")


def test_it_writes_every_file_with_the_documented_columns(report):
    out, printed, tables, _ = report
    for name in ("table1", "table2", "table3", "table4", "disagreements", "spectra",
                 "histories"):
        assert (out / f"{name}.csv").stat().st_size > 0
    assert list(tables.columns) == list(paper.TABLE_COLUMNS)
    off = pd.read_csv(out / "disagreements.csv")
    assert list(off.columns) == [*paper.TABLE_COLUMNS, "low", "high", "other_reading", "why"]
    # Table 1: 27 cells; Tables 2-4: 3 IF x (FM1, FM2, FM3: 9 cells; fixed: 6) x 3 = 297
    assert (tables["table"] == 1).sum() == 27 and (tables["table"] > 1).sum() == 297
    spectra = pd.read_csv(out / "spectra.csv")
    assert spectra["T"].nunique() >= 60 and spectra["T"].min() == pytest.approx(0.03)
    assert spectra["T"].max() == pytest.approx(2.0)
    assert set(spectra["model"]) == {"FM1", "FM2", "FM3"}
    assert set(spectra["quantity"]) == {"BD", "FA"}
    histories = pd.read_csv(out / "histories.csv")
    assert histories.groupby(["IF", "model", "quantity"]).ngroups == 27
    assert "Table 1 within 1 %: 26/27" in printed
    assert not list(out.glob(".*.tmp"))


def assert_within_1_percent(cells: pd.DataFrame, off: dict, key_of) -> None:
    """Every cell within 1 % of the paper, but those named in `off` (with their reason),
    which must stay between 1 % and 4 % off."""
    for cell in cells.itertuples():
        key = key_of(cell)
        if key in off:
            assert 1.0 < abs(cell.diff_pct) < 4.0, off[key]
        else:
            assert abs(cell.diff_pct) <= 1.0, cell


def test_table1_is_within_1_percent_of_the_paper(report):
    t1 = report[2].query("table == 1")
    assert_within_1_percent(t1, TABLE1_OFF, lambda cell: (cell.IF, cell.mu_d, cell.quantity))


@pytest.mark.xfail(strict=True, reason="151 of 162 ratio cells (93.2 %) are within 3 %. Of "
                   "the 11 outside, 3 (Table 4 IF 2.0 FM3 2.5) are ill-conditioned: 0.5 % on "
                   "the scale or mu_d reaches the published value (disagreements.csv); 1 "
                   "(Table 3 IF 1.0 FM3 2.5 BD) is within 3 % with the base mass read as "
                   "350.2 / 0.75 kg (153/162 then). The other 7 (Table 2 IF 2.0 FD, FM2 2.5 BD "
                   "in Tables 3 and 4) are not explained by any of the ~30 variants tried "
                   "(issue 3)")
def test_95_percent_of_the_ratio_cells_are_within_3_percent_of_the_paper(report):
    ratios = report[2].query("table > 1 and model in ['FM2', 'FM3']")
    assert len(ratios) == 162
    assert (ratios["diff_pct"].abs() <= 3.0).mean() >= 0.95


def test_the_fixed_base_rows_are_within_1_percent_of_the_paper(report):
    fixed = report[2].query("model == 'fixed'")
    assert len(fixed) == 54
    assert_within_1_percent(fixed, FIXED_OFF, lambda cell: (cell.table, cell.IF, cell.quantity))


def test_the_pdf_has_every_page(report):
    out = report[0]
    pdf = (out / "paper.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.rstrip().endswith(b"%%EOF")
    off = report[3]
    # title, Tables 1-4, Figures 4-5, Figures 6-8, then the disagreements, 12 a page
    pages = 1 + 4 + 2 + 3 + math.ceil(len(off) / 12)
    assert len(re.findall(rb"/Type\s*/Page\b", pdf)) == pages
    if shutil.which("pdftoppm"):
        subprocess.run(["pdftoppm", "-r", "20", "-png", out / "paper.pdf", out / "page"],
                       check=True)
        assert len(list(out.glob("page-*.png"))) == pages


def test_the_disagreements_name_both_values_and_a_reason(report):
    tables, off = report[2], report[3]
    assert len(off) == (tables["diff_pct"].abs() > 3.0).sum()
    assert (off["diff_pct"].abs() > 3.0).all() and off["why"].str.len().min() > 20
    cell = off.query("table == 1").iloc[0]
    assert "reference solver" in cell["why"]
    # Each cell ran again with the record's scale and mu_d 0.5 % off: the range it spans
    # holds the nominal value, and a cell is called ill-conditioned exactly when the
    # published value lies within 3 % of that range.
    assert ((off["low"] <= off["computed"]) & (off["computed"] <= off["high"])).all()
    near = (off["published"] >= off["low"] / 1.03) & (off["published"] <= off["high"] * 1.03)
    friction = off["model"].isin(["FM2", "FM3"])
    assert (off.loc[friction, "why"].str.startswith("ill-conditioned") == near[friction]).all()
    # The others are put down to the base mass exactly when its other reading (350.2 kg as
    # 75 % of it) computes within 3 % of the published value.
    rest = friction & ~near
    mass = (off["other_reading"] - off["published"]).abs() <= 0.03 * off["published"]
    assert (off.loc[rest, "why"].str.startswith("the base mass") == mass[rest]).all()
    assert (off.loc[rest & ~mass, "why"].str.startswith("not explained")).all()


def test_the_other_reading_of_the_base_mass_changes_the_base_mass_only(report):
    """466.9 kg instead of 470 kg moves the peaks a little; it is printed as a second count."""
    assert "with the base mass read as 466.9 kg" in report[1]
    off = report[3]
    assert (off["other_reading"] != off["computed"]).all()
    assert ((off["other_reading"] / off["computed"] - 1).abs() < 0.1).all()
    other, stated = load_building(paper.OTHER_READING), load_building("paper-4story")
    assert other.base_mass == pytest.approx(350.2 / 0.75) and stated.base_mass == 470.0
    assert (other.masses, other.stiffnesses, other.damping_ratio) == (
        stated.masses, stated.stiffnesses, stated.damping_ratio)


def test_without_a_record_it_says_which_one_it_needs_and_exits_2(capsys):
    assert cli(["paper"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "elcentro_1940_s00e" in err and "STICKSLIP_RECORDS" in err


def test_another_record_is_named_as_not_the_papers():
    other = Record("RSN6_IMPVALL.I_I-ELC180", 0.01, np.ones(3), "g", "peer/x.AT2")
    assert not paper.record_info(other)["is_paper"]


def test_scaling_the_record_and_mu_d_together_scales_every_peak(elcentro):
    """FM1, FM2 and the fixed base have no velocity scale: (IF, mu_d) -> (2 IF, 2 mu_d) doubles
    every peak, so Table 4 at IF 1.0 equals Table 3 at IF 0.5. FM3's v_s breaks it."""
    cases = paper.mdof_cases(str(elcentro), intensities=(0.5, 1.0), mu_ds=(0.05, 0.10))
    results, _ = paper.run_cases(cases)
    key = ["model", "mu_ratio"]
    peaks = list(paper.PEAK_OF.values())
    low, high = (results.query(f"IF == {IF} and (mu_d == {mu_d} or model == 'fixed')")
                 .set_index(key).sort_index()[peaks] for IF, mu_d in ((0.5, 0.05), (1.0, 0.10)))
    scaling = ["fixed", "FM1", "FM2"]  # the fixed base's BD is 0 at both
    assert len(low.loc[scaling]) == 5  # fixed, FM1, FM2 at three ratios
    np.testing.assert_allclose(high.loc[scaling], 2.0 * low.loc[scaling], rtol=1e-6)
    assert (high.loc["FM3"] / low.loc["FM3"] - 2.0).abs().to_numpy().max() > 0.02
