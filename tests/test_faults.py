"""Faults and misuse (issue 12b): nothing the tool did not write is overwritten, a failed
start leaves nothing behind, Ctrl-C and torn files end in one line, never a traceback.

Studies here are tiny (a rigid block, the first 2 s of El Centro, 2 levels x 2 samples x
3 models = 12 simulations) and mostly driven through run_study, the CLI only where its exit
code and line are the point.
"""
import errno
import fcntl
import json
import os
import socket
import textwrap
from pathlib import Path

import pytest

from analysis import runs
from analysis.cli import main
from analysis.files import write_atomically
from analysis.study import run as study_run
from analysis.study.config import load_study
from analysis.study.run import run_study

TINY = """
[building]
{building}
[records]
files = ["{record}"]
duration = 2.0
[intensity]
measure = "scale"
levels = [0.5, 1.0]
[friction]
samples = 2
mu_d = 0.05
[[limit_state]]
name = "base 1 cm"
quantity = "base_disp_max"
capacity = 0.01
"""
SIMS = 12


def cli(argv):
    """main's exit code: 0 when it returns, else SystemExit's."""
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def refused(argv, capsys, *fragments, code=2) -> str:
    """The command ends with `code` and one line on stderr holding every fragment."""
    assert cli(argv) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    return err


def interrupted_study(argv, capsys) -> str:
    """A study stopped by Ctrl-C (exit code 130) after its kernels' warm-up began: stderr is
    the progress line that said so, then one line of what is on disk, which is returned."""
    assert cli(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("preparing the engine's kernels"), err
    assert "Traceback" not in err[1]
    return err[1]


@pytest.fixture
def tiny(tmp_path, elcentro):
    path = tmp_path / "tiny.toml"
    path.write_text(textwrap.dedent(TINY.format(building='preset = "rigid-block"',
                                                record=elcentro)))
    return path


def contents(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


# --- data lost -------------------------------------------------------------------------------

def test_study_out_on_a_folder_that_holds_no_study_is_refused_untouched(tmp_path, tiny, capsys):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "summary.csv").write_text("my own numbers\n")
    before = contents(folder)
    refused(["study", tiny, "--out", folder], capsys, "holds files and no study run")
    assert contents(folder) == before


@pytest.mark.parametrize("collide", ["--out", "--history", "--rerun"])
def test_an_output_that_is_an_input_is_refused(tmp_path, elcentro, capsys, collide):
    cases = tmp_path / "cases.csv"
    cases.write_text(f"record,duration\n{elcentro},1.0\n")
    before = cases.read_bytes()
    if collide == "--history":  # a single run writing its history over its record
        argv = ["run", "--record", cases, "--history", cases]
    else:
        argv = ["run", "--cases", cases, "--out", tmp_path / "r.csv", collide, cases]
    refused(argv, capsys, collide, "is an input")
    assert cases.read_bytes() == before


def test_files_follow_the_umask(tmp_path):
    """The written file is 0666 less the umask, like open()'s (mkstemp would make 0600)."""
    for umask, mode in ((0o022, 0o644), (0o027, 0o640)):
        old = os.umask(umask)
        try:
            write_atomically(tmp_path / f"f{umask:o}", lambda tmp: tmp.write_text("x"))
        finally:
            os.umask(old)
        assert (tmp_path / f"f{umask:o}").stat().st_mode & 0o777 == mode


def test_write_error_names_the_target_not_the_temporary_file(tmp_path):
    def full(tmp):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    with pytest.raises(OSError) as err:
        write_atomically(tmp_path / "results.csv", full)
    assert err.value.filename == str(tmp_path / "results.csv")
    assert list(tmp_path.iterdir()) == []  # the temporary file is gone


def test_a_failed_start_leaves_no_claimed_folder(tmp_path, tiny, capsys, monkeypatch):
    """Bad input found while preparing, an error or Ctrl-C in the first launch: the folder
    is as it was (absent, or empty), so the same command can simply run again."""
    tiny.write_text(tiny.read_text().replace("duration = 2.0", "duration = 0.001"))
    refused(["study", tiny, "--out", tmp_path / "out"], capsys, "shorter than the time step")
    assert not (tmp_path / "out").exists()
    tiny.write_text(tiny.read_text().replace("duration = 0.001", "duration = 2.0"))

    def broken(*args):
        raise RuntimeError("the engine failed")
    monkeypatch.setattr(study_run, "launch", broken)
    (tmp_path / "empty").mkdir()
    for folder in (tmp_path / "out", tmp_path / "empty"):
        with pytest.raises(RuntimeError):
            run_study(load_study(tiny), folder)
    assert not (tmp_path / "out").exists() and list((tmp_path / "empty").iterdir()) == []

    def interrupted(*args):
        raise KeyboardInterrupt
    monkeypatch.setattr(study_run, "launch", interrupted)
    # Ctrl-C while the kernels are prepared, before the first launch
    assert "nothing is on disk" in interrupted_study(["study", tiny, "--out", tmp_path / "out"],
                                                     capsys)
    assert not (tmp_path / "out").exists()


# --- hangs and tracebacks --------------------------------------------------------------------

def test_resume_leaves_a_stray_file_in_chunks_alone(tmp_path, tiny):
    out = tmp_path / "out"
    run_study(load_study(tiny), out, chunk_size=6)
    first = out / "chunks" / "rows-00000000-00000006.parquet"
    (out / "chunks" / "rows-backup.parquet").write_bytes(first.read_bytes())
    first.unlink()
    (out / "chunks" / f".{first.name}.x1y2.tmp").write_bytes(b"torn")  # a killed write
    resumed = run_study(load_study(tiny), out, chunk_size=6, resume=True)
    assert (resumed.computed, resumed.resumed) == (6, 6)
    assert sorted(p.name for p in (out / "chunks").iterdir()) == [
        "rows-00000000-00000006.parquet", "rows-00000006-00000012.parquet",
        "rows-backup.parquet"]  # the stale .tmp is removed, the stranger kept


def test_report_of_torn_results_or_study_record_is_one_line(tmp_path, tiny, capsys):
    out = tmp_path / "out"
    run_study(load_study(tiny), out)
    results = out / "results.parquet"
    results.write_bytes(results.read_bytes()[:200])
    refused(["study", "report", out], capsys, "results.parquet cannot be read", "--resume")
    (out / "study.json").write_text('{"plan_hash": 1, "con')
    for argv in (["study", "report", out], ["study", tiny, "--out", out, "--resume"]):
        err = refused(argv, capsys, "study.json cannot be read")
        assert "another study" not in err


def test_view_refuses_a_size_that_is_no_size(tmp_path, capsys):
    rrd = tmp_path / "a.rrd"
    rrd.write_bytes(b"RRF2" + bytes(60))  # begins like a recording: the size is what is wrong
    refused(["view", rrd, "--size", "huge", "--screenshot", tmp_path / "a.png"], capsys,
            "--size", "'huge' is not WIDTHxHEIGHT")


def test_ctrl_c_in_run_cases_and_paper_is_one_line_and_writes_nothing(
        tmp_path, elcentro, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(runs, "run_batch", interrupted)
    cases = tmp_path / "cases.csv"
    cases.write_text(f"record,duration\n{elcentro},1.0\n")
    refused(["run", "--cases", cases, "--out", tmp_path / "r.csv"], capsys, "interrupted",
            code=130)
    paper = tmp_path / "paper"
    refused(["paper", "--record", elcentro, "--out", paper], capsys, "interrupted", code=130)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["cases.csv", "paper"]


def test_report_works_from_another_folder(tmp_path, elcentro, capsys, monkeypatch):
    """The study file names its building file relative to itself; the report is asked for
    from elsewhere, with the run's folder given relatively. A building file moved since is
    named where it was looked for."""
    (tmp_path / "frame.toml").write_text("masses = [25000.0]\nstiffnesses = [1.0e7]\n"
                                         "base_mass = 25000.0\n")
    (tmp_path / "s.toml").write_text(textwrap.dedent(TINY.format(building='file = "frame.toml"',
                                                                 record=elcentro)))
    monkeypatch.chdir(tmp_path)
    run_study(load_study("s.toml"), "out")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    assert cli(["study", "report", "../out"]) == 0
    assert (tmp_path / "out" / "report.pdf").is_file()
    capsys.readouterr()
    (tmp_path / "frame.toml").rename(tmp_path / "moved.toml")  # the report says where it was
    refused(["study", "report", "../out"], capsys, f"'{tmp_path / 'frame.toml'}' does not exist")


# --- interrupts and messages -----------------------------------------------------------------

def test_ctrl_c_in_a_study_keeps_the_launches_that_finished(tmp_path, tiny, capsys,
                                                            monkeypatch):
    """Launches of 2, 4, then 6: Ctrl-C in the third keeps the first two (6 simulations,
    written as a chunk of rows 0-5) and says so; --resume computes the other 6."""
    monkeypatch.setattr(study_run, "FIRST_LAUNCH", 2)
    simulate, calls = study_run.launch, []

    def third_interrupted(*args):
        if args[1] is study_run.STILL:  # the kernels' warm-up
            return simulate(*args)
        calls.append(len(args[2]))
        if len(calls) == 3:
            raise KeyboardInterrupt
        return simulate(*args)
    monkeypatch.setattr(study_run, "launch", third_interrupted)
    out = tmp_path / "out"
    said = interrupted_study(["study", tiny, "--out", out], capsys)
    assert f"interrupted: 6 of {SIMS} simulations are on disk" in said and "--resume" in said
    assert calls == [2, 4, 6]
    assert [p.name for p in (out / "chunks").iterdir()] == ["rows-00000000-00000006.parquet"]
    monkeypatch.setattr(study_run, "launch", simulate)
    resumed = run_study(load_study(tiny), out, resume=True)
    assert (resumed.computed, resumed.resumed) == (6, 6)


def test_out_on_a_file_says_so(tmp_path, tiny, capsys):
    path = tmp_path / "taken"
    path.write_text("x")
    refused(["study", tiny, "--out", path], capsys, "is a file; --out is a folder")
    refused(["paper", "--record", tiny, "--out", path], capsys, "is a file; --out is a folder")
    assert path.read_text() == "x"


def test_view_of_a_file_that_is_no_recording_is_refused_at_once(tmp_path, capsys):
    path = tmp_path / "results.csv"
    path.write_text("a,b\n1,2\n")
    refused(["view", path], capsys, "not a Rerun recording")


def test_a_finished_study_run_again_keeps_its_time(tmp_path, tiny, capsys):
    out = tmp_path / "out"
    run_study(load_study(tiny), out)
    first = json.loads((out / "study.json").read_text())
    again = run_study(load_study(tiny), out, resume=True)
    assert again.computed == 0
    kept = json.loads((out / "study.json").read_text())
    assert [kept[k] for k in study_run.TIMES] == [first[k] for k in study_run.TIMES]


def test_a_folder_in_use_is_refused_naming_the_holder(tmp_path, tiny, capsys):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "w") as held:  # another run's lock, as _lock writes it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write(f"pid 4242 on {socket.gethostname()}, since 2026-12-15 01:00:00 UTC\n")
        held.flush()
        refused(["study", tiny, "--out", out, "--resume"], capsys, "in use by another stickslip "
                f"run (pid 4242 on {socket.gethostname()}, since 2026-12-15 01:00:00 UTC)")
    assert run_study(load_study(tiny), out, resume=True).computed == SIMS  # released: runs


def test_report_out_onto_foreign_files_is_refused_untouched(tmp_path, tiny, capsys):
    out = tmp_path / "out"
    run_study(load_study(tiny), out)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    refused(["study", "report", out, "--out", other], capsys, "'notes.txt'")
    assert contents(other) == {Path("notes.txt"): b"mine"}

