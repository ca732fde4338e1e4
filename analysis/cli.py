"""The stickslip command: `run` (one simulation, or a cases file), `bench`, `paper`, `study`,
`view` (a Rerun recording) and `crosscheck` (against OpenSees).

Bad input (InputError, a missing or unwritable file) ends with one line on stderr,
`stickslip: error: ...`, and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import numbers
import os
import subprocess
import sys
import time
from pathlib import Path

# stdout carries results (one JSON object a line for bench --json): no Taichi banner there.
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import pandas as pd  # noqa: E402

from kernels.batch import DEFAULT_SEGMENT, FM3_SLIP_SEGMENT  # noqa: E402
from kernels.engine import ensure_taichi  # noqa: E402

from . import against  # noqa: E402
from . import crosscheck as xcheck  # noqa: E402
from . import rerun_log  # noqa: E402
from .buildings import G, Building  # noqa: E402
from .errors import InputError  # noqa: E402
from .files import check_folder, check_not_inputs, write_csv  # noqa: E402
from .motions.records import G_STANDARD, PLAUSIBLE_PGA_G, Record, find_record  # noqa: E402
from .paper import reproduce as paper  # noqa: E402
from .study import cli as cli_study  # noqa: E402
from .runs import (  # noqa: E402
    BENCH_BUILDING, BENCH_DURATION, BENCH_FAMILY, BENCH_RECORD, CASE_COLUMNS, PGA_LIMIT,
    LaunchReport, SimulationParams, benchmark, benchmark_buildings, blame, parse_cases,
    read_cases, run_single, simulate)

# (column, label, unit) of the single-run table
PEAK_LINES = (
    ("base_disp_max", "peak base displacement", "m"),
    ("top_disp_max", "peak top floor displacement (rel. base)", "m"),
    ("top_acc_max", "peak top floor absolute acceleration", "m/s^2"),
    ("drift_max", "peak storey drift", "m"),
    ("base_disp_residual", "residual base displacement", "m"),
    ("slip_time", "slip time", "s"),
    ("transitions", "stick/slip transitions", ""),
    ("reversals", "slip reversals without sticking", ""),
    ("energy_error", "energy balance error (relative)", ""),
)
BENCH_MODELS = ("FM1", "FM2", "FM3")
BENCH_CHECK = 5  # simulations per model checked against the reference solver, by default


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command is not _view:  # the viewer simulates nothing
        with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints "Starting on arch=..."
            ensure_taichi()
    try:
        args.command(args)
    except InputError as exc:
        _fail(str(exc))
    except OSError as exc:  # a cases file not found, an --out folder that does not exist
        _fail(f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc))
    except KeyboardInterrupt:  # every file is written whole or not at all
        if sys.stderr.isatty():
            print(file=sys.stderr)  # off the progress bar's line
        print("stickslip: interrupted; no file was left half-written", file=sys.stderr)
        raise SystemExit(130) from None
    return 0


def _fail(message: str):
    print(f"stickslip: error: {' '.join(message.split())}", file=sys.stderr)  # always one line
    raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stickslip", description="Event-accurate stick-slip simulation of buildings on "
        "sliding isolators under the friction models FM1, FM2 and FM3.")
    commands = parser.add_subparsers(required=True, metavar="COMMAND")
    run = commands.add_parser(
        "run", help="one simulation, or every row of a cases file",
        description="One simulation from the flags, or (with --cases) one per row of a CSV "
        "file whose columns are named like the flags; missing columns and empty cells take "
        "the flags' values.")
    _add_case_flags(run)
    run.add_argument("--accept-high-pga", action="store_true",
                     help=f"run a record whose PGA is above {PLAUSIBLE_PGA_G:g} g, or scaled past "
                     f"{PGA_LIMIT:g} g (a shake-table signal; refused otherwise as a wrong unit "
                     "or layout); needs --units")
    run.add_argument("--cases", metavar="FILE.csv", help="run every row of this CSV file")
    run.add_argument("--out", metavar="RESULTS.csv", help="where --cases writes its results")
    run.add_argument("--history", metavar="FILE.csv",
                     help="write the time history of a single run to this CSV file")
    run.add_argument("--rerun", metavar="FILE.rrd",
                     help="write a Rerun recording of the run (with --cases: of the cases "
                          "--rerun-cases names, all by default); open it with stickslip view")
    run.add_argument("--rerun-cases", type=_rows, metavar="1,3,5",
                     help="the cases rows (from 1 after the header) that --rerun records")
    run.set_defaults(command=_run)
    bench = commands.add_parser(
        "bench", help="engine throughput and accuracy on the paper's 4-storey building",
        description=f"{BENCH_BUILDING} under the first {BENCH_DURATION:g} s of a record, "
        "FM1, FM2 and FM3 with randomised mu_d, mu_s/mu_d and scale; each model's peaks are "
        "checked against the reference solver on --check sampled simulations.")
    bench.add_argument("--record", default=BENCH_RECORD, metavar="SPEC",
                       help="record path or name (default %(default)s, found through "
                            "STICKSLIP_RECORDS)")
    bench.add_argument("--n", type=_count(1), default=10_000,
                       help="simulations per model (default %(default)s)")
    bench.add_argument("--check", type=_count(0),
                       help=f"simulations per model checked against the reference solver "
                            f"(default {BENCH_CHECK})")
    bench.add_argument("--seed", type=int, default=0, help="random seed (default %(default)s)")
    bench.add_argument("--buildings", action="store_true",
                       help="the rate with a random building in every simulation (storey "
                            "stiffnesses, masses and damping drawn around the paper's) "
                            "against one shared building, side by side")
    bench.add_argument("--against", metavar="DIR",
                       help="this build's rate side by side with the engine of the checkout "
                            "DIR (e.g. a git worktree of an older commit), launch by launch "
                            "on the same cases; no reference check")
    bench.add_argument("--rounds", type=_count(1),
                       help=f"with --against: launches of each engine, alternating "
                            f"(default {against.ROUNDS})")
    bench.add_argument("--json", action="store_true", help="one JSON object per model")
    bench.set_defaults(command=_bench)
    paper_cmd = commands.add_parser(
        "paper", help="reproduce the paper's Tables 1-4 and Figures 4-8",
        description="Rerun the paper's study (the 4-storey building for Tables 1-4 and "
        "Figures 6-8, the SDOF spectra of Figures 4-5) and write CSV tables and a PDF report "
        "with every computed number next to the published one.")
    paper_cmd.add_argument("--record", metavar="SPEC",
                           help=f"the paper's El Centro 1940 S00E: {paper.PAPER_RECORD} "
                                "(found through STICKSLIP_RECORDS) or a file path (required)")
    paper_cmd.add_argument("--out", default="reports/paper/", metavar="FOLDER",
                           help="where the report goes (default %(default)s)")
    paper_cmd.add_argument("--rerun", metavar="FILE.rrd",
                           help="also write a Rerun recording of the Figure 6-8 runs, the "
                                "three models side by side, one tab per intensity")
    paper_cmd.add_argument("--screenshot", action="store_true",
                           help="with --rerun: render the recording (no display needed) to "
                                "paper-rerun.png in --out and add it to paper.pdf")
    paper_cmd.set_defaults(command=_paper)
    view = commands.add_parser(
        "view", help="open a Rerun recording in the viewer, or render it to a PNG",
        description="Open an .rrd written with --rerun in the Rerun viewer that ships with "
        "rerun-sdk (bound to 127.0.0.1, analytics off), or with --screenshot render it "
        "without a display (software Vulkan) and save a picture.")
    view.add_argument("rrd", metavar="FILE.rrd")
    view.add_argument("--screenshot", metavar="OUT.png",
                      help="render headless at --size and save the picture instead")
    view.add_argument("--size", default="1280x800",
                      help="window size WIDTHxHEIGHT in pixels, each 16-8192 "
                           "(default %(default)s)")
    view.set_defaults(command=_view)
    cli_study.add_parser(commands, _count)
    cross = commands.add_parser(
        "crosscheck", help="one case on the engine and on OpenSees, peaks side by side",
        description="The case (flags as for run; FM1, or FM3 at delta 1) run by the engine "
        "and by OpenSees (flatSliderBearing or singleFPBearing, Coulomb or VelDependent "
        f"friction) at each of --settings; needs the opensees extra: {xcheck.INSTALL}.")
    _add_case_flags(cross)
    cross.add_argument("--settings", default="usual,fine",
                       metavar="NAME,...", help="OpenSees settings, each usual (stick "
                       "displacement 0.5 mm, 4 steps per record step), fine (1e-7 m, 100 "
                       "steps) or STICK_DISP:STEPS (default %(default)s)")
    cross.set_defaults(command=_crosscheck)
    return parser


def _add_case_flags(parser: argparse.ArgumentParser) -> None:
    d = SimulationParams()
    add = parser.add_argument
    add("--building", default=d.building, help="preset (paper-4story[:m_b=470], "
        "paper-sdof:T=0.5, rigid-block[:m=1000], each with ,R=<radius m> for a friction "
        "pendulum) or building TOML file (default %(default)s)")
    add("--isolator", help="flat or pendulum (default: the building's; a pendulum needs "
        "a radius)")
    add("--radius", type=float, help="friction pendulum radius (m); alone it makes the "
        "isolator a pendulum")
    add("--record", help="record file path, or a record name looked up in STICKSLIP_RECORDS "
        "then records/ (required)")
    add("--dt", type=float, help="time step (s) of a record file that states none (one that "
        "differs from the file's is refused)")
    add("--units", help="units of a record file that states none: g, cm/s^2 or m/s^2 (units "
        "that differ from the file's are refused)")
    add("--channel", type=_count(1), metavar="N", help="channel of a multi-channel record file, "
        "or column of a table, from 1 (also --record FILE#N; default: the first channel, or "
        "the table's acceleration column)")
    add("--scale", type=float, default=d.scale, help="factor on the record (default %(default)s)")
    add("--duration", type=float, help="seconds of the record to run (default: all of it)")
    add("--model", default=d.model, help="FM1, FM2, FM3 or fixed (default %(default)s)")
    add("--mu-d", type=float, default=d.mu_d, help="dynamic friction coefficient "
        "(default %(default)s)")
    add("--mu-s", type=float, help="static (breakaway) coefficient, required for FM2 and FM3; "
        "FM1 uses mu_d; FM3 with mu_s < mu_d: friction rising with speed (Constantinou)")
    add("--v-s", type=float, default=d.v_s, help="Stribeck velocity (m/s), FM3 "
        "(default %(default)s)")
    add("--delta", type=float, default=d.delta, help="Stribeck exponent, FM3 "
        "(default %(default)s)")


def _count(least: int):
    def parse(text: str) -> int:
        value = int(text)
        if value < least:
            raise argparse.ArgumentTypeError(f"{value} is less than {least}")
        return value
    parse.__name__ = "integer"  # argparse names the type in its message
    return parse


# --- run -------------------------------------------------------------------------------------

def _run(args) -> None:
    params = SimulationParams(**{field: getattr(args, field) for field in CASE_COLUMNS})
    accept = args.accept_high_pga
    if args.rerun is not None:
        check_folder(args.rerun)
    check_not_inputs({"--out": args.out, "--history": args.history, "--rerun": args.rerun},
                     [p for p in (args.cases, args.building, args.record)
                      if p is not None and Path(p).is_file()])  # not a preset or record name
    if args.cases is None:
        if args.out is not None:
            raise InputError("--out is for --cases; a single run prints its peaks",
                             source="--out")
        if args.rerun_cases is not None:
            raise InputError("--rerun-cases is for --cases", source="--rerun-cases")
        _run_single(params, args.history, args.rerun, accept)
    elif args.out is None:
        raise InputError(f"--cases {args.cases} needs --out RESULTS.csv", source="--out")
    elif args.history is not None:
        raise InputError("--history is for a single run, not --cases", source="--history")
    else:
        _run_cases(args.cases, args.out, params, args.rerun, args.rerun_cases, accept)


def _run_single(params: SimulationParams, history_path: str | None,
                rerun_path: str | None = None, accept_high_pga: bool = False) -> None:
    if history_path is not None:
        check_folder(history_path)
    run = run_single(params, accept_high_pga)
    print(_what_ran(run.params, run.record, run.building, run.row["pga_g"]))
    for column, label, unit in PEAK_LINES:
        print(f"  {label:<42} {_value(run.row[column], unit)}".rstrip())
    if history_path is not None:
        write_csv(pd.DataFrame(run.history), history_path)
        print(f"time history ({len(run.history['time'])} rows) -> {history_path}")
    if rerun_path is not None:
        rerun_log.write_recording(rerun_path, [rerun_log.logged_run(
            run.params.model, run.row, run.building, run.history)])
        print(f"Rerun recording -> {rerun_path} (open it with: stickslip view {rerun_path})")


def _what_ran(p: SimulationParams, r: Record, b: Building, pga_g: float) -> str:
    """The case as it ran: building, record (and channel), its step, units and PGA, model."""
    record = " ".join(filter(None, (r.name, r.channel)))
    whole = ("" if r.whole_pga is None else
             f", whole record PGA {p.scale * r.record_pga / G_STANDARD:.6g} g")
    return (f"{b.name} ({_count_of(b.n, 'storey')}) on {record} (dt {r.dt:g} s, units {r.units} "
            f"assumed, PGA {pga_g:.6g} g at scale {p.scale:g}{whole}), "
            f"{r.duration:g} s, {b.describe_isolator()}, {_model_text(p)}")


def _model_text(p: SimulationParams) -> str:
    """The model and the parameters it uses."""
    if p.model == "fixed":
        return "fixed base (no sliding)"
    text = f"{p.model} mu_d={p.mu_d:g}"
    if p.model != "FM1":
        text += f" mu_s={p.mu_s:g}"
    if p.model == "FM3":
        text += f" v_s={p.v_s:g} m/s delta={p.delta:g}"
    return text


def _value(x, unit: str) -> str:
    if isinstance(x, numbers.Integral):
        return str(int(x))
    return "n/a (no storeys)" if math.isnan(x) else f"{x:.4g} {unit}"


def _run_cases(cases_path: str, out: str, defaults: SimulationParams,
               rerun_path: str | None = None, rerun_rows: list[int] | None = None,
               accept_high_pga: bool = False) -> None:
    check_folder(out)
    start = time.perf_counter()
    launches: list[LaunchReport] = []

    def report(launch: LaunchReport) -> None:
        launches.append(launch)
        print(f"launch {launch.index}/{launch.total}: {launch.building}, "
              f"{_count_of(launch.simulations, 'simulation')} on "
              f"{_count_of(launch.records, 'record')}, {launch.seconds:.2f} s",
              file=sys.stderr, flush=True)

    params, wheres = parse_cases(read_cases(cases_path), source=cases_path, defaults=defaults)
    recorded = _recorded_rows(rerun_path, rerun_rows, len(params))
    done = simulate(params, wheres=wheres, history=recorded, progress=report,
                    accept_high_pga=accept_high_pga)
    table = done.table
    write_csv(table, out)
    if rerun_path is not None:
        rerun_log.write_recording(rerun_path, [rerun_log.logged_run(
            f"row{i + 1}-{params[i].model}", table.iloc[i], done.buildings[i], done.histories[i])
            for i in recorded])
        print(f"Rerun recording of {_count_of(len(recorded), 'run')} -> {rerun_path}")
    print(f"{_count_of(len(table), 'simulation')}, "
          f"{_count_of(table['building'].nunique(), 'building')}, "
          f"{_count_of(len(launches), 'launch', 'es')}, {time.perf_counter() - start:.1f} s "
          f"-> {out}")


def _rows(text: str) -> list[int]:
    """--rerun-cases 1,3,5: row numbers from 1."""
    rows = [int(part) for part in text.split(",")]
    if min(rows) < 1:
        raise argparse.ArgumentTypeError(f"{text}: rows are numbered from 1")
    return rows
_rows.__name__ = "row list"  # argparse names the type in its message


def _recorded_rows(rerun_path: str | None, rows: list[int] | None, n: int) -> tuple[int, ...]:
    """The 0-based cases whose histories --rerun records (all by default)."""
    if rerun_path is None:
        if rows is not None:
            raise InputError("--rerun-cases needs --rerun FILE.rrd", source="--rerun-cases")
        return ()
    if rows is not None and max(rows) > n:
        raise InputError(f"row {max(rows)} is past the last case ({n})", source="--rerun-cases")
    return tuple(r - 1 for r in rows) if rows is not None else tuple(range(n))


def _count_of(n: int, noun: str, plural: str = "s") -> str:
    return f"{n} {noun}{'' if n == 1 else plural}"


# --- bench -----------------------------------------------------------------------------------

def _bench(args) -> None:
    _bench_options(args)
    with blame("--record", "record"):  # a record not found is refused before the header
        record = find_record(args.record)
    if args.against:
        return _bench_against(args, record, against.load_engine(args.against))
    if args.buildings:
        return _bench_buildings(args, record)
    args.check = BENCH_CHECK if args.check is None else args.check
    if not args.json:
        print(f"{_bench_cases(args, record)}, segments of {DEFAULT_SEGMENT:g} s (FM3 slip "
              f"{FM3_SLIP_SEGMENT:g} s: the engine's default), "
              f"seed {args.seed}")
        print(f"{'model':<6}{'n':>8}{'sims/s':>10}{'compile_s':>11}{'run_s':>8}"
              f"{'max_rel_err':>13}  reference check")
    for model in BENCH_MODELS:
        result = benchmark(model, n=args.n, check=args.check, record=str(record),
                           seed=args.seed)
        print(json.dumps(_json_safe(result)) if args.json else _bench_line(result), flush=True)


def _bench_cases(args, record) -> str:
    """The start of each bench header: the building, the record and the simulations."""
    return (f"{BENCH_BUILDING}, first {BENCH_DURATION:g} s of {record.stem}, {args.n} "
            f"simulations per model")


def _bench_options(args) -> None:
    """--against compares two engines' rates: not with --buildings, nor with a reference
    check; --rounds is its own."""
    if args.against is None:
        if args.rounds is not None:
            raise InputError("only with --against DIR", source="--rounds")
        return
    for given, flag in ((args.buildings, "--buildings"), (args.check is not None, "--check")):
        if given:
            raise InputError(f"compares the two engines' rates only, without {flag}; run "
                             f"bench {flag} on its own", source="--against")


def _bench_against(args, record, other) -> None:
    rounds = against.ROUNDS if args.rounds is None else args.rounds
    if not args.json:
        print(f"{_bench_cases(args, record)}, seed {args.seed}: this build against "
              f"{other.where}, {rounds} launches each, alternating")
        print(f"{'model':<6}{'n':>8}{'sims/s':>10}{'against':>10}{'ratio':>7}"
              f"{'quartiles':>15}{'peak_rel_diff':>15}{'transitions_diff':>18}")
    for model in BENCH_MODELS:
        r = against.compare(model, other, n=args.n, rounds=rounds, record=str(record),
                            seed=args.seed)
        quartiles = f"[{r['ratio_q1']:.3f}, {r['ratio_q3']:.3f}]"
        print(json.dumps(r) if args.json else
              f"{r['model']:<6}{r['n']:>8}{r['sims_per_s']:>10.0f}{r['against_sims_per_s']:>10.0f}"
              f"{r['ratio']:>7.3f}{quartiles:>15}{r['peak_rel_diff']:>15.2e}"
              f"{r['transitions_diff']:>18}", flush=True)


def _bench_buildings(args, record) -> None:
    if not args.json:
        family = ", ".join(f"{k} U({lo:g}, {hi:g})" for k, (lo, hi) in BENCH_FAMILY.items())
        print(f"{_bench_cases(args, record)}, seed {args.seed}: one shared building against a "
              f"building of its own in every simulation ({family})")
        print(f"{'model':<6}{'n':>8}{'shared sims/s':>15}{'own sims/s':>12}{'ratio':>7}"
              f"{'systems_s':>11}")
    for model in BENCH_MODELS:
        r = benchmark_buildings(model, n=args.n, record=str(record), seed=args.seed)
        print(json.dumps(r) if args.json else
              f"{r['model']:<6}{r['n']:>8}{r['shared_sims_per_s']:>15.0f}"
              f"{r['own_sims_per_s']:>12.0f}{r['own_sims_per_s'] / r['shared_sims_per_s']:>7.2f}"
              f"{r['systems_s']:>11.2f}", flush=True)


def _bench_line(r: dict) -> str:
    check = f"{r['check_n']} in {r['check_s']:.1f} s" if r["check_n"] else "none"
    return (f"{r['model']:<6}{r['n']:>8}{r['sims_per_s']:>10.0f}{r['compile_s']:>11.2f}"
            f"{r['run_s']:>8.2f}{r['max_rel_err']:>13.2e}  {check}")


def _json_safe(result: dict) -> dict:
    """NaN (no check asked for) as null: JSON has no NaN."""
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in result.items()}


# --- paper -----------------------------------------------------------------------------------

def _paper(args) -> None:
    if args.record is None:
        raise InputError(f"the paper's record is El Centro 1940 S00E ({paper.PAPER_RECORD}, "
                         f"PGA {paper.PAPER_PGA_G} g, 0.02 s, first {paper.DURATION:g} s); give "
                         f"it as --record {paper.PAPER_RECORD} with STICKSLIP_RECORDS set to the "
                         "folder that holds it, or as --record PATH", source="--record")
    with blame("--record", "record"):
        record = str(find_record(args.record))
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"{args.out} is a file; --out is a folder", source="--out")
    Path(args.out).mkdir(parents=True, exist_ok=True)  # before the run, not after
    if args.rerun is not None:
        check_folder(args.rerun)
        check_not_inputs({"--rerun": args.rerun}, [record])
    if args.screenshot and args.rerun is None:
        raise InputError("--screenshot pictures the --rerun recording; give --rerun FILE.rrd",
                         source="--screenshot")
    result = paper.reproduce(record, progress=_progress_bar)
    picture = _paper_recording(record, args.rerun, Path(args.out) / "paper-rerun.png"
                               if args.screenshot else None)
    paths = paper.write(result, args.out, picture=picture) + ([picture] if picture else [])
    if not result.record["is_paper"]:
        print(f"note: {result.record['name']} is not the paper's record {paper.PAPER_RECORD}; "
              "the numbers are not expected to match")
    for table in (1, *paper.TABLE_MU_D):
        print(_grid_text(paper.TITLES[table], paper.grid(result.tables, table)))
    print(_agreement(result.tables))
    print(f"with the base mass read as {paper.OTHER_BASE_MASS:.1f} kg (350.2 kg as 75 % of it): "
          f"{_agreement(result.other_reading)}")
    print(f"{_count_of(len(paths), 'file')} -> {args.out} ({result.seconds:.1f} s)")


def _paper_recording(record: str, rrd: str | None, png: Path | None) -> Path | None:
    """The Figure 6-8 runs as a Rerun recording, and its picture if png is given."""
    if rrd is None:
        return None
    cases = paper.history_cases(record)
    done = simulate([paper.params(c) for c in cases], history=tuple(range(len(cases))))
    rerun_log.write_recording(rrd, [rerun_log.logged_run(
        f"IF{c['IF']:g}-{c['model']}", done.table.iloc[i], done.buildings[i], done.histories[i])
        for i, c in enumerate(cases)])
    print(f"Rerun recording of the Figure 6-8 runs -> {rrd}")
    return None if png is None else _screenshot(rrd, png)


def _screenshot(rrd, png, size: str = "1280x800") -> Path:
    if not rerun_log.LAVAPIPE_ICD.is_file():
        raise InputError("rendering without a display needs software Vulkan "
                         f"({rerun_log.LAVAPIPE_ICD} is missing): apt-get install -y "
                         "mesa-vulkan-drivers libvulkan1", source="--screenshot")
    check_folder(png)
    rerun_log.screenshot(rrd, png, size=size)
    print(f"{rrd} -> {png}")
    return Path(png)


# --- crosscheck ------------------------------------------------------------------------------

def _crosscheck(args) -> None:
    params = SimulationParams(**{field: getattr(args, field) for field in CASE_COLUMNS})
    check = xcheck.crosscheck(params, args.settings)
    print(_what_ran(check.params, check.record, check.building, check.row["pga_g"]))
    _opensees_model_text(check)
    print(f"  {'':<44}{'stickslip':>12}" + "".join(f"{'OpenSees ' + r.settings.name:>24}"
                                                    for r in check.opensees))
    for column, label, unit in CROSSCHECK_LINES:
        engine = check.row[column]
        cells = [_versus(r, column, engine) for r in check.opensees]
        print(f"  {f'{label} ({unit})':<44}{_number_or_na(engine):>12}"
              + "".join(f"{c:>24}" for c in cells))
    print(f"  {'time (s)':<44}{check.engine_seconds:>12.3g}"
          + "".join(f"{r.seconds:>24.3g}" for r in check.opensees))


def _opensees_model_text(check: xcheck.Crosscheck) -> None:
    """What OpenSees ran: bearing, friction, weight, integrator, damping, each setting."""
    b = check.building
    bearing = ("flatSliderBearing" if b.isolator == "flat" else
               f"singleFPBearing R={b.radius:g} m")
    damping = (f", the engine's {100 * b.damping_ratio:g} % fixed-base modal damping as "
               "dashpots") if b.n else ""
    print(f"OpenSees {xcheck.opensees_version()}: {bearing}, frictionModel "
          f"{xcheck.friction_text(check.friction)}, W = {b.total_mass * G:.6g} N, Newmark "
          f"average acceleration{damping}")
    for run in check.opensees:
        print(f"  {run.settings.name}: kInit {run.kinit:.4g} N/m (stick displacement "
              f"{run.settings.stick_disp:g} m), dt {run.dt:g} s ({run.steps} steps)")


CROSSCHECK_LINES = PEAK_LINES[:5]  # the peaks and the residual base displacement


def _number_or_na(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.4g}"


def _versus(run, column: str, engine: float) -> str:
    """OpenSees' value and how far from the engine's, or where it stopped."""
    if run.failed_at is not None:
        return f"no convergence at {run.failed_at:.4g} s"
    value = run.peaks[column]
    if math.isnan(value) or column == "base_disp_residual" or engine == 0:
        return _number_or_na(value)  # the residual is signed and may be near 0: no %
    return f"{value:.4g} ({100 * (value - engine) / abs(engine):+.2f} %)"


# --- view ------------------------------------------------------------------------------------

def _view(args) -> None:
    if not Path(args.rrd).is_file():
        raise InputError("no such recording file", source=args.rrd)
    with open(args.rrd, "rb") as f:
        if f.read(len(RRD_MAGIC)) != RRD_MAGIC:
            raise InputError(f"not a Rerun recording (an .rrd file starts with "
                             f"{RRD_MAGIC.decode()}); write one with --rerun", source=args.rrd)
    _check_size(args.size)
    if args.screenshot is not None:
        _screenshot(args.rrd, args.screenshot, args.size)
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError(
            "no display here (DISPLAY and WAYLAND_DISPLAY are not set); copy the file to a "
            "machine with one and open it there with `stickslip view FILE.rrd`, or `rerun "
            f"FILE.rrd` after `pip install rerun-sdk=={rerun_log.rr.__version__}`; or render "
            "it here with `stickslip view FILE.rrd --screenshot OUT.png`", source=args.rrd)
    viewer = subprocess.Popen(rerun_log.viewer_command(args.rrd),
                              env=rerun_log.viewer_environment())
    print(f"Rerun viewer (process {viewer.pid}) on {args.rrd}; close its window to end")
    viewer.wait()


RRD_MAGIC = b"RRF"  # an .rrd begins so (RRF2 from rerun-sdk 0.41)


def _check_size(text: str) -> None:
    """--size WIDTHxHEIGHT, each side 16-8192 pixels (the viewer renders the whole window)."""
    sides = text.lower().split("x")
    if not (len(sides) == 2 and all(s.isdigit() and 16 <= int(s) <= 8192 for s in sides)):
        raise InputError(f"{text!r} is not WIDTHxHEIGHT in pixels, each 16-8192, like "
                         "1280x800", source="--size")


def _progress_bar(launch: LaunchReport, width: int = 40) -> None:
    done = width * launch.index // launch.total
    cli_study.progress_line(f"launches [{'#' * done}{'.' * (width - done)}] "
                            f"{launch.index}/{launch.total}", last=launch.index == launch.total)


def _grid_text(title: str, grid: paper.Grid) -> str:
    """A table for the terminal: each cell computed/published, '*' past paper.MARK_PCT %."""
    labels = len(grid.header) - len(grid.marks[0])
    lines = [title + ": computed/published, * more than "
             f"{paper.MARK_PCT:g} % apart"]
    width = [6] * labels + [max(len(f"{c}/{p}*") for row in grid.cells
                                for c, p in row[labels:])] * len(grid.marks[0])
    lines.append(" ".join(h.rjust(w) for h, w in zip(grid.header, width)))
    for row, marks in zip(grid.cells, grid.marks):
        text = list(row[:labels]) + [(f"{c}/{p}" if p else c) + ("*" if m else " ")
                                     for (c, p), m in zip(row[labels:], marks)]
        lines.append(" ".join(t.rjust(w) for t, w in zip(text, width)).rstrip())
    return "\n".join(lines) + "\n"


def _agreement(tables: pd.DataFrame) -> str:
    ratio = tables[(tables["table"] > 1) & tables["model"].isin(["FM2", "FM3"])]
    fixed = tables[tables["model"] == "fixed"]
    t1 = tables[tables["table"] == 1]
    within = lambda t, pct: f"{int((t['diff_pct'].abs() <= pct).sum())}/{len(t)}"  # noqa: E731
    return (f"Table 1 within 1 %: {within(t1, 1)}; FM2/FM1 and FM3/FM1 ratios within 3 %: "
            f"{within(ratio, 3)}; fixed-base ratios within 1 %: {within(fixed, 1)}")


if __name__ == "__main__":
    sys.exit(main())
