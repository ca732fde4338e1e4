"""Runs: a cases table (one row per simulation) -> one engine launch per building -> results.

A case names a building, a ground-motion record (with its scale factor and duration) and a
friction model with its parameters (the paper's mu_d, mu_s, v_s, delta). Every case is
validated before anything is loaded or simulated; every building and every record file is
loaded once; all the cases of one building run in one engine launch, whatever their records
(kernels.batch.run_batch: one kernel launch per friction family).
"""
from __future__ import annotations

import csv
import dataclasses
import io
import math
import numbers
import time
import warnings
from contextlib import contextmanager
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from kernels.batch import Batch, PackedRecords, PackedSystems, run_batch
from kernels.engine import CANDIDATES, MAX_EVENTS_PER_SEGMENT
from kernels.friction import MODELS

from .buildings import ISOLATORS, G, Building, engine_systems, family_member, load_building
from .errors import InputError, read_text
from .motions.records import G_STANDARD, Record, find_record, read_record, split_channel
from .reference import reference_response

PEAK_COLUMNS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max",
                "base_disp_residual", "slip_time", "transitions", "reversals", "energy_error")
_MODEL_NAMES = {name.lower(): name for name in MODELS}  # 'fm2' -> 'FM2', 'FIXED' -> 'fixed'


@dataclass(frozen=True)
class Bound:
    """Where a parameter is physical: above `least`, or from it where it may equal it."""
    least: float
    inclusive: bool = False

    def admits(self, x: float) -> bool:
        return x >= self.least if self.inclusive else x > self.least

    def __str__(self) -> str:
        return f"{'>=' if self.inclusive else '>'} {self.least:g}"


# The one rule set of the friction parameters, for `run` (each case) and `study` (the
# support of each distribution, which samples mu_s as mu_ratio = mu_s / mu_d): sliding
# friction and the Stribeck velocity and exponent positive; under FM2 breakaway friction
# never below sliding friction; under FM3 a ratio below 1 is friction rising with speed
# (Constantinou's law), above 1 the paper's Stribeck decay.
FRICTION_BOUNDS = {"mu_d": Bound(0.0), "mu_ratio": Bound(1.0, inclusive=True),
                   "v_s": Bound(0.0), "delta": Bound(0.0)}
RATIO_BOUNDS = {"FM2": FRICTION_BOUNDS["mu_ratio"], "FM3": Bound(0.0)}
# Friction rising with speed (FM3, mu_s < mu_d) with delta below this is refused: the smallest
# delta the engine is checked at. On all of El Centro a rigid block and one-storey buildings of
# 0.5 and 2 s, flat and on a pendulum, are within 3.5e-6 of the reference solver from delta
# 0.001 to 0.2, the four-storey building within 1.8e-6 at the deltas run (README, Engine); the ramp
# creep within 1.9e-10 of Radau. (Refused below 0.02 until the slip segments were also halved
# on the speed the ramp gives: at 0.01 the one-storey building of 0.5 s was 2.1e-4 off.)
RISING_LAW_MIN_DELTA = 0.001
# The friction parameters each model reads; the others are carried along but not checked.
MODEL_PARAMETERS = {"fixed": (), "FM1": ("mu_d",), "FM2": ("mu_d", "mu_ratio"),
                    "FM3": ("mu_d", "mu_ratio", "v_s", "delta")}
_TEXT_FIELDS = ("building", "record", "model", "units", "isolator")
# The largest plausible PGA of a scaled record, g: well beyond any recorded motion (about
# 4 g), so that it catches a factor or a level in the wrong unit, not a rare motion.
PGA_LIMIT = 5.0

Where = Callable[[str], str]  # field name -> what an error names: '--mu-d', 'cases.csv: row 3, ...'


def flag(field: str) -> str:
    """The command-line flag of a field: mu_d -> --mu-d."""
    return "--" + field.replace("_", "-")


@dataclass(frozen=True)
class SimulationParams:
    """One simulation, as the CLI flags and the cases columns name it (SI units)."""
    building: str = "paper-4story"
    record: str | None = None
    scale: float = 1.0
    duration: float | None = None   # s from the record's start; None: the whole record
    model: str = "FM1"
    mu_d: float = 0.05
    mu_s: float | None = None       # FM1: always mu_d; FM2/FM3: must be given
    v_s: float = 0.0423             # m/s, FM3 only
    delta: float = 1.0              # FM3 only
    dt: float | None = None         # s, for record files that state none
    units: str | None = None        # for record files that state none
    channel: int | None = None      # channel (or table column) of the record file, from 1
    isolator: str | None = None     # "flat" or "pendulum"; None: the building's
    radius: float | None = None     # m, a pendulum's; alone it makes the isolator a pendulum

    def validated(self, where: Where = flag) -> SimulationParams:
        """A copy with the model's canonical name and mu_s resolved; InputError on a bad field."""
        model = _MODEL_NAMES.get(str(self.model).strip().lower())
        if model is None:
            raise InputError(f"model = {self.model!r} is not known; use FM1, FM2, FM3 or fixed",
                             source=where("model"))
        if self.record is None:
            raise InputError("no record given; name one (--record, or a cases file's record "
                             "column) by a file path, or by the name of a record in a folder "
                             "of STICKSLIP_RECORDS or in records/", source=where("record"))
        params = replace(self, model=model, mu_s=self.mu_d if model == "FM1" else self.mu_s,
                         **_record_and_channel(self.record, self.channel, where))
        if model in ("FM2", "FM3") and params.mu_s is None:
            raise InputError(f"mu_s is needed for {model} (the paper takes mu_s = 2 mu_d)",
                             source=where("mu_s"))
        optional = [f for f in ("duration", "dt") if getattr(params, f) is not None]
        for field in ("scale", *optional):
            _require(field, getattr(params, field), Bound(0.0), where)
        for field in MODEL_PARAMETERS[model]:
            if field == "mu_ratio":  # given as mu_s
                _require("mu_s", params.mu_s, Bound(0.0), where)
                if not RATIO_BOUNDS[model].admits(params.mu_s / params.mu_d):
                    raise InputError(f"mu_s = {params.mu_s!r} must be >= mu_d = "
                                     f"{params.mu_d!r} for {model}", source=where("mu_s"))
            else:
                _require(field, getattr(params, field), FRICTION_BOUNDS[field], where)
        if model == "FM3" and params.mu_s < params.mu_d and params.delta < RISING_LAW_MIN_DELTA:
            raise InputError(rising_law_refusal(f"delta = {params.delta!r}"),
                             source=where("delta"))
        return params._isolator_checked(where)

    def _isolator_checked(self, where: Where) -> SimulationParams:
        """The isolator named canonically and checked against the radius (the building's
        own isolator is checked when it is loaded)."""
        isolator = None if self.isolator is None else self.isolator.strip().lower()
        if isolator is not None and isolator not in ISOLATORS:
            raise InputError(f"isolator = {self.isolator!r} is not known; use "
                             f"{' or '.join(ISOLATORS)}", source=where("isolator"))
        if self.radius is not None:
            _require("radius", self.radius, Bound(0.0), where)
            if isolator == "flat":
                raise InputError(f"radius = {self.radius!r} is given with isolator = 'flat'; "
                                 "a radius is the pendulum's", source=where("radius"))
        return replace(self, isolator=isolator)


def rising_law_refusal(delta: str) -> str:
    """delta: what is refused, e.g. 'delta = 0.3'."""
    return (f"{delta} with mu_s < mu_d (friction rising with speed) must be >= "
            f"{RISING_LAW_MIN_DELTA:g}, the smallest the engine is checked at against the "
            "reference solver; use a larger delta, or mu_s >= mu_d")


def _record_and_channel(record: str, channel, where: Where) -> dict:
    """The record spec without a '#N' suffix, and the channel it or the channel field names."""
    if channel is not None and not (isinstance(channel, numbers.Real)
                                    and not isinstance(channel, bool)
                                    and float(channel).is_integer() and channel >= 1):
        raise InputError(f"channel = {channel!r} must be a whole number >= 1",
                         source=where("channel"))
    with blame(where("record"), "record"):
        record, channel = split_channel(record, None if channel is None else int(channel))
    return {"record": record, "channel": channel}


CASE_COLUMNS = tuple(f.name for f in fields(SimulationParams))
_DEFAULTS = SimulationParams()


def _require(field: str, value, bound: Bound, where: Where) -> None:
    ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
          and math.isfinite(value) and bound.admits(value))
    if not ok:
        raise InputError(f"{field} = {value!r} must be a finite number {bound}",
                         source=where(field))


# --- cases tables ----------------------------------------------------------------------------

def read_cases(path) -> pd.DataFrame:
    """A cases CSV as text cells ('' where empty); run_cases converts and checks them.

    Column names are read as flags are (in any case, surrounding spaces dropped, '-' as '_'),
    so 'mu-d' and 'mu_d' are one column, given twice: refused, as is a row with more fields
    than the header has names. Blank lines are skipped.
    """
    try:
        rows = [row for row in csv.reader(io.StringIO(read_text(path)), skipinitialspace=True)
                if row and (len(row) > 1 or row[0].strip())]
    except csv.Error as exc:
        raise InputError(f"not a readable CSV: {exc}", source=str(path)) from None
    if not rows:
        raise InputError("the cases file is empty; its first line names the columns "
                         f"({', '.join(CASE_COLUMNS)})", source=str(path))
    header = [name.strip().lower().replace("-", "_") for name in rows[0]]
    for j, name in enumerate(header):
        if name in header[:j]:
            spellings = sorted({rows[0][header.index(name)].strip(), rows[0][j].strip()})
            also = f" (as {' and '.join(map(repr, spellings))})" if len(spellings) > 1 else ""
            raise InputError(f"duplicate column {name!r}{also}", source=str(path))
    for i, row in enumerate(rows[1:], 1):
        if len(row) > len(header):
            raise InputError(f"row {i} has {len(row)} fields but the header names "
                             f"{len(header)} columns", source=str(path))
    return pd.DataFrame([row + [""] * (len(header) - len(row)) for row in rows[1:]],
                        columns=header, dtype=str)


def parse_cases(cases: pd.DataFrame, *, source: str, defaults: SimulationParams = _DEFAULTS
                ) -> tuple[list[SimulationParams], list[Where]]:
    """Every row as validated SimulationParams, and what errors should name for each row.

    Missing columns and empty cells take the defaults. Rows are numbered from 1 after the
    header line; a bad default is named by its flag and the row that took it.
    """
    unknown = [c for c in cases.columns if c not in CASE_COLUMNS]
    if unknown:
        raise InputError(f"unknown column {unknown[0]!r} (known: {', '.join(CASE_COLUMNS)})",
                         source=source)
    if cases.empty:
        raise InputError("no cases: the table has no rows", source=source)
    parsed = [_parse_row(row, defaults, source, i)
              for i, row in enumerate(cases.to_dict("records"), 1)]
    return [p for p, _ in parsed], [where for _, where in parsed]


def _parse_row(row: dict, defaults: SimulationParams, source: str, i: int):
    given = {field: value for field, value in row.items() if not _is_missing(value)}

    def where(field: str) -> str:
        if field in given:
            return f"{source}: row {i}, column {field}"
        return f"{source}: row {i}, {field} from {flag(field)}"

    values = {field: str(value).strip() if field in _TEXT_FIELDS else _number(value, field, where)
              for field, value in given.items()}
    return replace(defaults, **values).validated(where), where


def _is_missing(value) -> bool:
    return (value is None or (isinstance(value, str) and not value.strip())
            or (isinstance(value, float) and math.isnan(value)))


def _number(value, field: str, where: Where) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{field} = {value!r} is not a number", source=where(field)) from None


# --- loading and launching -------------------------------------------------------------------

@dataclass
class _Launch:
    """Every simulation of one building: one engine launch."""
    building: Building
    rows: list[int] = dataclasses.field(default_factory=list)       # positions in the cases
    records: list[Record] = dataclasses.field(default_factory=list) # distinct, trimmed, unscaled
    record_of_row: list[int] = dataclasses.field(default_factory=list)  # index into records
    _index: dict = dataclasses.field(default_factory=dict)          # (file, samples) -> index

    def add(self, row: int, key: tuple, record: Record) -> None:
        index = self._index.setdefault((key, record.n), len(self.records))
        if index == len(self.records):
            self.records.append(record)
        self.rows.append(row)
        self.record_of_row.append(index)


@dataclass(frozen=True)
class LaunchReport:
    """What progress callbacks receive after each launch."""
    index: int                    # 1-based
    total: int
    building: str
    simulations: int
    records: int
    seconds: float                # the engine launch alone


@dataclass(frozen=True)
class Simulated:
    """The results of a list of cases, with what they ran on."""
    table: pd.DataFrame           # one row per case: resolved parameters, pga_g, then the peaks
    buildings: list[Building]     # per case
    records: list[Record]         # per case: the record as run, trimmed (the scale is applied
                                  # by the engine, so the rows share unscaled records)
    histories: dict[int, dict[str, np.ndarray]]  # case index -> time history columns


def simulate(cases: list[SimulationParams], *, wheres: list[Where] | None = None,
             history: tuple[int, ...] = (),
             progress: Callable[[LaunchReport], None] | None = None,
             accept_high_pga: bool = False) -> Simulated:
    """Run validated cases, one launch per distinct building; rows stay in input order.

    wheres[i] names case i's fields in loading errors (a missing record, an unknown building).
    accept_high_pga: run records above PLAUSIBLE_PGA_G whose units the case states.
    """
    launches = _plan(cases, wheres or [flag] * len(cases), accept_high_pga)
    buildings, records = [None] * len(cases), [None] * len(cases)
    peaks, histories = [], {}
    for index, launch in enumerate(launches, 1):
        start = time.perf_counter()
        result = _launch(launch, cases, history)
        seconds = time.perf_counter() - start
        _warn_anomalies(result.peaks["anomalies"], launch)
        peaks.append(pd.DataFrame({name: result.peaks[name] for name in PEAK_COLUMNS},
                                  index=launch.rows))
        histories.update({launch.rows[j]: h for j, h in result.histories.items()})
        for row, r in zip(launch.rows, launch.record_of_row):
            buildings[row], records[row] = launch.building, launch.records[r]
        if progress:
            progress(LaunchReport(index, len(launches), launch.building.name, len(launch.rows),
                                  len(launch.records), seconds))
    table = pd.concat([pd.DataFrame([_case(p, r, b) for p, r, b in zip(cases, records, buildings)]),
                       pd.concat(peaks).sort_index()], axis=1)
    return Simulated(table, buildings, records, histories)


def _warn_anomalies(anomalies: np.ndarray, launch: _Launch) -> None:
    """The engine gives up on a segment after MAX_EVENTS_PER_SEGMENT events (chattering),
    and on a peak inside a segment when CANDIDATES such segments are pending at once: say
    so, the peaks of those runs are suspect."""
    bad = np.nonzero(anomalies)[0]
    if len(bad):
        warnings.warn(f"{launch.building.name}: {len(bad)} simulation(s) hit one of the engine's "
                      f"limits ({MAX_EVENTS_PER_SEGMENT} phase events in one segment, or "
                      f"{CANDIDATES} segments with a peak inside to search at once; rows "
                      f"{', '.join(str(launch.rows[i] + 1) for i in bad[:10])}); their results "
                      "are suspect", RuntimeWarning, stacklevel=3)


def run_cases(cases: pd.DataFrame, *, source: str, defaults: SimulationParams = _DEFAULTS,
              progress: Callable[[LaunchReport], None] | None = None,
              accept_high_pga: bool = False) -> pd.DataFrame:
    """A cases table -> its results table: the resolved case columns, pga_g, then PEAK_COLUMNS."""
    params, wheres = parse_cases(cases, source=source, defaults=defaults)
    return simulate(params, wheres=wheres, progress=progress,
                    accept_high_pga=accept_high_pga).table


@dataclass(frozen=True)
class SingleRun:
    params: SimulationParams      # validated: model canonical, mu_s resolved
    building: Building
    record: Record                # trimmed, unscaled (params.scale applies)
    row: pd.Series                # the results row: resolved case, pga_g, PEAK_COLUMNS
    history: dict[str, np.ndarray]


def run_single(params: SimulationParams, accept_high_pga: bool = False) -> SingleRun:
    """One simulation, with its time history."""
    params = params.validated()
    done = simulate([params], history=(0,), accept_high_pga=accept_high_pga)
    return SingleRun(params, done.buildings[0], done.records[0], done.table.iloc[0],
                     done.histories[0])


def _plan(cases: list[SimulationParams], wheres: list[Where],
          accept_high_pga: bool) -> list[_Launch]:
    """Load each building and record file once and group the cases by building."""
    launches: dict[tuple, _Launch] = {}
    files: dict[tuple, Record] = {}
    for row, (p, where) in enumerate(zip(cases, wheres)):
        building = (p.building, p.isolator, p.radius)
        if building not in launches:
            with blame(where("building"), "--building"):
                b = load_building(p.building)
            launches[building] = _Launch(b.on(p.isolator, p.radius, where("isolator")))
        key = (p.record, p.dt, p.units, p.channel)
        if key not in files:
            with blame(where("record"), "record"):
                files[key] = read_record(find_record(p.record), dt=p.dt, units=p.units,
                                         channel=p.channel, accept_high_pga=accept_high_pga)
        record = _trimmed(files[key], p.duration, where)
        if not accept_high_pga:  # a shake-table signal, accepted with its units given
            require_plausible(p.scale * record.pga / G_STANDARD, f"scale = {p.scale!r}", record,
                              where("scale"))
        launches[building].add(row, key, record)
    return list(launches.values())


def require_plausible(pga_g: float, what: str, record: Record, source: str) -> None:
    """The scaled record's PGA within PGA_LIMIT (a relative 1e-12 above it is round-off: a
    record scaled to exactly the limit lands within a few 1e-16 of it)."""
    if pga_g > PGA_LIMIT * (1 + 1e-12):
        raise InputError(f"{what} brings record {record.name!r} to a PGA of {pga_g:.3g} g, "
                         f"above {PGA_LIMIT:g} g, beyond any recorded motion; is it in the "
                         "wrong unit?", source=source)


def _trimmed(record: Record, duration: float | None, where: Where) -> Record:
    record = record if duration is None else record.trimmed(duration)
    if record.n < 2:
        raise InputError(f"duration = {duration!r} s is shorter than the record's time step "
                         f"{record.dt!r} s", source=where("duration"))
    return record


@contextmanager
def blame(source: str, generic: str):
    """Re-attribute a loading error that names only a generic flag to the case's field."""
    try:
        yield
    except InputError as exc:
        if exc.source != generic or generic == source:
            raise
        raise InputError(str(exc).removeprefix(f"{generic}: "), source=source) from None


def _launch(launch: _Launch, cases: list[SimulationParams], history: tuple[int, ...]):
    b = launch.building
    systems = engine_systems(b)
    packed = PackedRecords.pack([(r.acc, r.dt) for r in launch.records])
    batch = engine_batch([cases[row] for row in launch.rows], launch.record_of_row)
    wanted = [j for j, row in enumerate(launch.rows) if row in history]
    return run_batch(systems, packed, batch, g=G, history=wanted)


def engine_batch(chosen: list[SimulationParams], record_of_row: list[int]) -> Batch:
    """The engine's batch of the cases (record_of_row: each one's record in the launch)."""
    column = lambda f: np.array([getattr(p, f) for p in chosen], dtype=float)  # noqa: E731
    return Batch(model=np.array([MODELS[p.model] for p in chosen], dtype=np.int32),
                 mu_d=column("mu_d"), mu_s=column("mu_s"), v_s=column("v_s"),
                 delta=column("delta"), record=np.array(record_of_row, dtype=np.int32),
                 scale=column("scale"))


def _case(params: SimulationParams, record: Record, building: Building) -> dict:
    """The case as it ran (the record's dt, units and duration, the building's isolator and
    radius resolved; no radius on a flat slider) and its scaled PGA."""
    case = asdict(params)
    case.update(dt=record.dt, units=record.units, duration=record.duration,
                isolator=building.isolator,
                radius=building.radius if building.isolator == "pendulum" else None)
    return {**case, "pga_g": params.scale * record.pga / G_STANDARD}


# --- benchmark -------------------------------------------------------------------------------

BENCH_RECORD = "elcentro_1940_s00e"
BENCH_BUILDING = "paper-4story"
BENCH_DURATION = 30.0   # s: the first 30 s, as in the paper
CHECKED_PEAKS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max")


def bench_cases(model: str, n: int, record: str,
                rng: np.random.Generator) -> list[SimulationParams]:
    """n cases of the paper's building: mu_d ~ U(0.02, 0.10), mu_s/mu_d ~ U(1.5, 2.5),
    scale ~ U(0.5, 2.0), v_s and delta at the paper's values."""
    mu_d = rng.uniform(0.02, 0.10, n)
    mu_s = mu_d * rng.uniform(1.5, 2.5, n)
    scale = rng.uniform(0.5, 2.0, n)
    return [SimulationParams(building=BENCH_BUILDING, record=record, scale=float(s),
                             duration=BENCH_DURATION, model=model, mu_d=float(d), mu_s=float(m))
            .validated() for d, m, s in zip(mu_d, mu_s, scale)]


def benchmark(model: str, *, n: int, check: int, record: str = BENCH_RECORD,
              seed: int = 0) -> dict:
    """Engine throughput for one model, and its largest relative error on the four peaks
    against the reference solver for `check` cases sampled from the batch."""
    rng = np.random.default_rng(seed)
    cases = bench_cases(model, n, record, rng)
    launched: list[LaunchReport] = []
    simulate(cases[:1], progress=launched.append)  # the first launch compiles (or loads) the kernel
    done = simulate(cases, progress=launched.append)
    compile_s, run_s = launched[0].seconds, launched[1].seconds
    start = time.perf_counter()
    sample = rng.choice(n, size=min(check, n), replace=False)
    errors = [_reference_error(cases[i], done.buildings[i], done.records[i], done.table.iloc[i])
              for i in sample]
    return {"model": model, "n": n, "sims_per_s": n / run_s, "compile_s": compile_s,
            "run_s": run_s, "max_rel_err": max(errors, default=math.nan),
            "check_n": len(errors), "check_s": time.perf_counter() - start,
            "building": BENCH_BUILDING, "record": done.records[0].name,
            "duration": BENCH_DURATION, "seed": seed}


# the random buildings of benchmark_buildings: factors on the paper's building
BENCH_FAMILY = {"stiffness_factor": (0.7, 1.3), "mass_factor": (0.8, 1.2),
                "damping_ratio": (0.02, 0.08)}


def benchmark_buildings(model: str, *, n: int, record: str = BENCH_RECORD,
                        seed: int = 0) -> dict:
    """Engine throughput with a building of its own in every simulation (the paper's
    building, each of BENCH_FAMILY drawn uniformly: one kernel, the buildings on its
    building axis) against the same cases on one shared building, each a launch of its own
    after the kernel is compiled (or loaded); systems_s: making and packing the n buildings'
    phase systems."""
    rng = np.random.default_rng(seed)
    cases = bench_cases(model, n, record, rng)
    first = simulate(cases[:1])  # compiles (or loads) the kernel
    base, packed = first.buildings[0], PackedRecords.pack([(first.records[0].acc,
                                                            first.records[0].dt)])
    batch = engine_batch(cases, [0] * n)
    start = time.perf_counter()
    members = [family_member(base, **{k: float(rng.uniform(*r)) for k, r in BENCH_FAMILY.items()})
               for _ in range(n)]
    systems = PackedSystems.pack([engine_systems(b) for b in members])
    systems_s = time.perf_counter() - start
    seconds = {}
    for name, on, each in (("shared", engine_systems(base), batch),
                           ("own", systems, replace(batch, building=np.arange(n)))):
        start = time.perf_counter()
        run_batch(on, packed, each, g=G)
        seconds[name] = time.perf_counter() - start
    return {"model": model, "n": n, "shared_sims_per_s": n / seconds["shared"],
            "own_sims_per_s": n / seconds["own"], "systems_s": systems_s,
            "building": BENCH_BUILDING, "record": first.records[0].name,
            "duration": BENCH_DURATION, "seed": seed}


def _reference_error(p: SimulationParams, b: Building, record: Record, row: pd.Series) -> float:
    ref = reference_response(b.M_f, b.K_f, b.C_f, b.base_mass, record.acc * p.scale, record.dt,
                             p.model, p.mu_d, mu_s=p.mu_s, v_s=p.v_s, delta=p.delta, g=G,
                             radius=b.radius)
    return max(abs(row[q] - getattr(ref, q)) / abs(getattr(ref, q)) for q in CHECKED_PEAKS)
