"""`stickslip study CONFIG.toml --out DIR` and `stickslip study report DIR`."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from .. import rerun_log
from ..errors import InputError
from ..files import check_folder, check_not_inputs, remove_stale
from . import report as study_report
from .config import Study, buildings_of, load_records, load_study
from .run import (DEFAULT_CHUNK, OUR_FILES, ClusterLost, Interrupted, Progress, StudyRun,
                  chosen_runs, histories, load_results, run_study)


def add_parser(commands, count) -> None:
    p = commands.add_parser(
        "study", help="Monte Carlo study from a TOML file (or `study report DIR`)",
        description="Run every simulation of a study file (a building, records, intensity "
        "levels, friction models and parameter distributions, limit states) in chunks on the "
        "engine, then write results.parquet, the aggregate CSVs and report.pdf to --out. "
        "`stickslip study report DIR` rebuilds the aggregates and the report from a finished "
        "run without simulating.")
    p.add_argument("target", metavar="CONFIG.toml|report",
                   help="the study file; or the word report, followed by a run's folder")
    p.add_argument("folder", nargs="?", metavar="DIR", help="with report: the run's --out")
    p.add_argument("--out", metavar="DIR", help="output folder (required with a study file; "
                   "with report, where the report goes: DIR itself by default)")
    p.add_argument("--chunk-size", type=count(1), default=DEFAULT_CHUNK, metavar="N",
                   help="simulations per engine launch and per file on disk "
                        "(default %(default)s)")
    p.add_argument("--resume", action="store_true",
                   help="continue a stopped run in --out, skipping the chunks on disk")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count(1), metavar="N",
                       help="run the chunks on a Dask cluster of N single-threaded worker "
                            "processes on this machine (127.0.0.1 only), started and shut down "
                            "by the command (default: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on a running Dask cluster (`dask scheduler`, "
                            "`dask worker`): its scheduler's address, e.g. tcp://10.0.0.5:8786; "
                            "every worker needs this stickslip version installed")
    where.add_argument("--scheduler-file", metavar="FILE",
                       help="the same, the address read from the file that `dask scheduler "
                            "--scheduler-file FILE` writes")
    p.add_argument("--rerun", metavar="FILE.rrd",
                   help="also write a Rerun recording: the study (intensity-response scatter, "
                        "fragility curves) and the full histories of a few runs")
    p.add_argument("--rerun-runs", metavar="SIM,SIM,...", type=_sims,
                   help="the runs (results.parquet's sim) whose histories the recording holds "
                        "(default: for each model at the highest level, the run with the "
                        "largest base displacement and the median one)")
    p.set_defaults(command=_study)


def _sims(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of "
                                         "simulation numbers") from None


def _study(args) -> None:
    if args.rerun_runs is not None and args.rerun is None:
        raise InputError("--rerun-runs names the runs of a recording; give --rerun FILE.rrd",
                         source="--rerun-runs")
    if args.target == "report":
        if _cluster(args) is not None:
            raise InputError("a report simulates nothing: --workers, --scheduler and "
                             "--scheduler-file go with a study file", source="study report")
        if args.folder is None:
            raise InputError("report needs the folder of a finished run: stickslip study "
                             "report DIR", source="study")
        _report(Path(args.folder), Path(args.out or args.folder), args)
        return
    if args.folder is not None:
        raise InputError(f"{args.folder!r}: a study takes one file; its output folder is "
                         "--out DIR", source="study")
    if args.out is None:
        raise InputError("say where the study goes: --out DIR", source="--out")
    study = load_study(args.target)
    _check_recording(args.rerun, [args.target, *_run_files(Path(args.out))], Path(args.out))
    bar = ProgressBar()
    try:
        run = run_study(study, args.out, chunk_size=args.chunk_size, resume=args.resume,
                        progress=bar, cluster=_cluster(args))
    except Interrupted as stop:
        bar.close()
        print(f"interrupted: {stop.on_disk} of {stop.total} simulations are on disk in "
              f"{args.out}; continue with --resume" if stop.on_disk else
              f"interrupted before the first launch ended: nothing is on disk, {args.out} is "
              "as it was", file=sys.stderr)
        raise SystemExit(130) from None
    except ClusterLost as lost:
        bar.close()
        print(f"stickslip: error: {lost}; {lost.on_disk} of {lost.total} simulations are on "
              f"disk in {args.out}; continue with --resume", file=sys.stderr)
        raise SystemExit(1) from None
    bar.close()
    print(_rates(run))
    _report(Path(args.out), Path(args.out), args)


def _cluster(args):
    """The Dask cluster the flags name, or None: in this process (Dask is not imported)."""
    if args.workers is None and args.scheduler is None and args.scheduler_file is None:
        return None
    from .cluster import Cluster
    return Cluster(args.workers, args.scheduler, args.scheduler_file)


def _report(run: Path, out: Path, args) -> None:
    """Aggregate the results of the run in `run` and write the report into `out`."""
    study, manifest, results = load_results(run)
    _check_recording(args.rerun, [*_run_files(run), *_run_files(out)], out)
    if out.resolve() != run.resolve():
        _check_report_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale(out, [p.name for p in _run_files(out)])
    agg = study_report.aggregates(study, results)
    paths = study_report.write(study, manifest, results, agg, out)
    for line in study_report.headline(study, agg):
        print(line)
    if args.rerun:
        paths.append(_recording(study, results, agg, args.rerun, args.rerun_runs))
    print(f"{len(paths)} files -> {out}")


def _run_files(folder: Path) -> list[Path]:
    """What a run and its report write in their folder."""
    return [folder / name for name in (*OUR_FILES, "report.pdf",
                                       *(f"{n}.csv" for n in study_report.FILES))]


def _check_recording(rrd: str | None, inputs: list, out: Path) -> None:
    """--rerun: in a folder that exists (or is the --out to be made), and no input."""
    if rrd is None:
        return
    if Path(rrd).parent.resolve() != out.resolve():
        check_folder(rrd, source="--rerun")
    check_not_inputs({"--rerun": rrd}, inputs)


def _check_report_folder(out: Path) -> None:
    """report --out OTHER: a new folder, or one that holds only a report (what it rewrites)."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file; --out is a folder", source="--out")
    mine = {p.name for p in _run_files(out)} - set(OUR_FILES)
    theirs = sorted(p.name for p in out.iterdir() if p.name not in mine) if out.exists() else []
    if theirs:
        raise InputError(f"{out} holds {theirs[0]!r}, which a report does not write; it is "
                         "not overwritten: give a new folder or one holding only a report",
                         source="--out")


def _recording(study: Study, results, agg, path: str, sims: list[int] | None) -> Path:
    bad = [s for s in sims or [] if not 0 <= s < len(results)]
    if bad:
        raise InputError(f"sim {bad[0]} is not in this study (0-{len(results) - 1})",
                         source="--rerun-runs")
    chosen = ({f"sim-{s}": s for s in sims} if sims else chosen_runs(study, results))
    rows = results.rows(list(chosen.values()))  # those runs alone are read whole
    runs_history = histories(study, rows)
    buildings = buildings_of(study, load_records(study))
    runs = []
    for (id, sim), (_, row) in zip(chosen.items(), rows.iterrows()):
        building = buildings[row["building"]]
        runs.append(rerun_log.logged_run(id, _as_run(row, building), building,
                                         runs_history[sim]))
    scatter = results[["model", "level", *study.quantities]].rename(columns={"level": "im"})
    view = rerun_log.StudyView(scatter, study_report.curves(study, agg))
    return rerun_log.write_recording(path, runs, study=view)


def _as_run(row: pd.Series, building) -> pd.Series:
    """A results row as a run's properties: the record and the building by their names, as
    `stickslip run` logs them (a property keeps one type across recordings), and their
    numbers in the study."""
    run = row.drop("record_name").astype(object)
    run["record"], run["record_index"] = row["record_name"], row["record"]
    run["building"], run["building_index"] = building.name, row["building"]
    return run


def _rates(run: StudyRun) -> str:
    if not run.computed:
        return f"all {run.simulations} simulations were on disk"
    whole = run.computed / run.seconds
    engine = run.computed / run.engine_seconds
    resumed = f" ({run.resumed} were on disk)" if run.resumed else ""
    kernels = run.kernel_seconds or 0.0
    ready = (f"; the engine's kernels took {kernels:.1f} s to compile or load first"
             if run.kernel_seconds is not None else "")
    rest = 1 - (run.engine_seconds + kernels) / run.seconds
    return (f"{run.computed} simulations in {run.seconds:.1f} s{resumed}: {whole:,.0f} sims/s "
            f"for the whole study, {engine:,.0f} sims/s in the engine launches alone "
            f"(orchestration {100 * rest:.0f} %{ready})")


class ProgressBar:
    """Simulations done, rate and time left, on stderr (see progress_line)."""

    def __init__(self, width: int = 30):
        self.width, self.done, self.total, self._shown = width, 0, 0, False

    def __call__(self, p: Progress) -> None:
        self.done, self.total, self._shown = p.done, p.total, True
        if p.preparing:
            # a line of its own: the bar that follows is shorter
            progress_line("preparing the engine's kernels (compiled on a machine's first run of "
                          "a storey count, then loaded from Taichi's cache)", last=True)
            return
        filled = self.width * p.done // p.total
        rate = p.computed / p.seconds if p.seconds > 0 else 0.0
        left = (p.total - p.done) / rate if rate else float("nan")
        progress_line(f"simulations [{'#' * filled}{'.' * (self.width - filled)}] "
                      f"{p.done}/{p.total}  {rate:,.0f}/s{_on(p.workers)}  {_clock(left)} left")

    def close(self) -> None:
        if self._shown and sys.stderr.isatty():
            print(file=sys.stderr)


def _on(workers: int | None) -> str:
    return "" if workers is None else f" on {workers} worker{'s' * (workers != 1)}"


def progress_line(text: str, last: bool = False) -> None:
    """One update of a progress display on stderr. A terminal redraws it in place (\\r, the
    line ended when `last`); a file or a pipe gets one whole line per update, so that a log
    reads as a list of states instead of one line of carriage returns."""
    if sys.stderr.isatty():
        print(f"\r{text} ", end="\n" if last else "", file=sys.stderr, flush=True)
    else:
        print(text, file=sys.stderr, flush=True)


def _clock(seconds: float) -> str:
    if seconds != seconds:  # nan
        return "--:--"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"

