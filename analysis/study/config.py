"""Studies: a TOML file -> a validated Study -> the plan (one row per simulation).

The plan is the paired design of the study: every (record, intensity level, friction sample)
runs under every model, so FM2/FM1 and FM3/FM1 compare like with like. All friction samples
are drawn here, up front, from the seed: whatever runs the plan (in chunks, resumed) gets the
same rows.
"""
from __future__ import annotations

import hashlib
import io
import json
import math
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..buildings import Building
from ..errors import InputError, read_text
from ..motions import intensity as im
from ..motions.formats import UNIT_SPELLINGS, UNITS_HELP
from ..motions.records import G_STANDARD, Record, find_record, read_record, split_channel
from ..motions.stochastic import RezaeianDK, generate
from ..motions.suites import fema_p695
from ..runs import (FRICTION_BOUNDS, MODEL_PARAMETERS, PGA_LIMIT, RATIO_BOUNDS,
                    RISING_LAW_MIN_DELTA, blame, rising_law_refusal,
                    require_plausible)
from . import family
from .family import Family
from .risk import Hazard
from .sampling import Distribution, sample
from .toml_table import Table, load_toml, non_negative, one_of, positive

MODELS = ("FM1", "FM2", "FM3")
BASELINE = "FM1"
MEASURES = im.MEASURE_UNITS  # measure -> the unit of its levels
SAMPLINGS = ("monte-carlo", "latin-hypercube")
# friction parameter -> the paper's value, used when the study leaves it out
PARAMETERS = {"mu_d": None, "mu_ratio": 2.0, "v_s": 0.0423, "delta": 1.0}
SUITES = {"fema-p695-far-field": "far-field", "fema-p695-near-field": "near-field",
          "fema-p695-near-field-pulse": "near-field-pulse",
          "fema-p695-near-field-no-pulse": "near-field-no-pulse"}
RECORD_SUFFIXES = {".at2", ".dat", ".txt", ".csv", ".v2", ".v2c", ".smc", ".acc", ".ew", ".ns",
                   ".ud", ".ew2", ".ns2", ".ud2"}
PEAKS = ("base_disp_max", "top_disp_max", "top_acc_max", "drift_max", "base_disp_residual",
         "slip_time")
DRIFT_RATIO = "drift_ratio_max"  # drift_max / storey_height, when the building gives one
STOREY_PEAKS = ("top_disp_max", "top_acc_max", "drift_max", DRIFT_RATIO)  # NaN without storeys
# Plausible intensity levels (in MEASURES' units) and Sa periods: well beyond any recorded
# motion (PGA about 4 g, PGV about 3 m/s; Sa about 2.5 PGA on the 5 %-damped plateau), so
# that they catch a slip of units (cm/s^2 for g, ms for s), not a rare motion. Sa periods:
# those of the NGA-West2 ground-motion models. 'scale' levels are factors, limited by the
# PGA they give, as every scaled record is (in plan).
LEVEL_LIMITS = {"pga": PGA_LIMIT, "pgv": 5.0, "sa": 2.5 * PGA_LIMIT}
SA_PERIODS = (0.01, 10.0)
# Memory at its peak: building the plan, 320 B per simulation (peak RSS, 10 million of them);
# the demo's peak RSS grows by 330 B per simulation from 52 800 to 211 200 (the chunks are
# on disk, the report reads a few columns at a time: 218 B per row at 10 million). 26 B per
# sample of a generated record (4 001 samples, tracemalloc).
BYTES_PER_SIMULATION = 350
# a building's phase systems and the Building, held by the client for the whole run:
# measured 9.7 kB each for 20 000 of the 4-storey pendulum (RSS), so 10 kB
BYTES_PER_BUILDING = 10_000
BYTES_PER_GENERATED_SAMPLE = 26


@dataclass(frozen=True)
class StochasticRecords:
    count: int
    seed: int
    model: RezaeianDK


@dataclass(frozen=True)
class RecordFile:
    """A files entry: a file or folder, and what to read it with where the files state none."""
    path: str                              # relative to the study file, or a record name
    dt: float | None = None                # s
    units: str | None = None
    channel: int | None = None             # of a multi-channel file or a table, from 1

    def __str__(self) -> str:
        return self.path + (f"#{self.channel}" if self.channel else "")


@dataclass(frozen=True)
class RecordSet:
    suites: tuple[str, ...] = ()
    normalized: bool = False               # suites as FEMA P695 normalises them (PGV)
    files: tuple[RecordFile, ...] = ()     # files or folders
    stochastic: StochasticRecords | None = None
    duration: float | None = None          # s from each record's start; None: whole records


@dataclass(frozen=True)
class Intensity:
    measure: str                           # a key of MEASURES
    levels: tuple[float, ...]
    period: float | None = None            # s, for sa


@dataclass(frozen=True)
class Friction:
    models: tuple[str, ...]                # FM1 first: the baseline of every ratio
    distributions: dict[str, Distribution]  # mu_d, mu_ratio (= mu_s/mu_d), v_s, delta
    sampling: str
    samples: int                           # per record and level
    seed: int


@dataclass(frozen=True)
class LimitState:
    name: str
    quantity: str                          # a results column
    median: float                          # capacity, in the quantity's units
    beta: float = 0.0                      # lognormal dispersion of the capacity; 0: fixed


@dataclass(frozen=True)
class Study:
    name: str
    source: str                            # the study file
    family: Family                         # the building and the family around it
    records: RecordSet
    intensity: Intensity
    friction: Friction
    limit_states: tuple[LimitState, ...]
    hazard: Hazard | None = None           # the intensity's mean annual rate of exceedance
    text: str = field(default="", compare=False, repr=False)  # the file as it was read

    @property
    def fingerprint(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]

    @property
    def quantities(self) -> tuple[str, ...]:
        return PEAKS + ((DRIFT_RATIO,) if self.family.has_storey_height else ())

    @property
    def sweep(self) -> list[str]:
        """The swept building parameters: the keys, next to model and level, of every
        aggregate (each sweep point is a study of its own)."""
        return self.family.swept


# --- reading the file ------------------------------------------------------------------------

TOP_KEYS = ("name", "building", "records", "intensity", "friction", "limit_state", "hazard")


def load_study(path) -> Study:
    """Read and validate a study file; every problem is an InputError naming key and value."""
    path = Path(path)
    if not path.is_file():
        raise InputError("study file does not exist", source=str(path))
    return parse_study(read_text(path), path)


def parse_study(text: str, path: Path) -> Study:
    """A study from its TOML text; path names it in errors and anchors its relative files."""
    top = Table(load_toml(text, path), str(path), TOP_KEYS)
    name = top.get("name", str, path.stem)
    here = path.parent
    building = family.parse(top.table("building", family.KEYS), here)
    records = _records(top.table("records", ("suites", "normalized", "files", "dt", "units",
                                             "stochastic", "duration")))
    intensity = _intensity(top.table("intensity", ("measure", "levels", "period")))
    friction = _friction(top.table("friction", ("models", "sampling", "samples", "seed",
                                                *PARAMETERS)))
    states = top.get("limit_state", list, [])
    hazard = (_hazard(top.table("hazard", ("im", "rate", "file")), here, intensity)
              if "hazard" in top.data else None)
    top.done()
    study = Study(name, str(path), building, records, intensity, friction, (), hazard, text)
    limit_states = []
    for i, s in enumerate(states, 1):
        ls = _limit_state(Table(s, f"{path}: [[limit_state]] {i}", ("name", "quantity",
                                                                     "capacity")), study)
        taken = [j for j, other in enumerate(limit_states, 1) if other.name == ls.name]
        if taken:
            raise InputError(f"name = {ls.name!r} is already the name of [[limit_state]] "
                             f"{taken[0]}", source=f"{path}: [[limit_state]] {i}")
        limit_states.append(ls)
    _require_plan_fits(study, len(records.suites) + len(records.files)  # a record at least
                       + (records.stochastic.count if records.stochastic else 0),
                       f"{path} [friction]")
    return replace(study, limit_states=tuple(limit_states))


def _simulations(study: Study, records: int) -> int:
    """The plan's size: every record at every level, each friction sample under each model."""
    f = study.friction
    return (len(study.family.points()) * records * len(study.intensity.levels) * f.samples
            * len(f.models))


def _require_memory(need: float, what: str, source: str, fewer: str) -> None:
    """Refuse, before building anything, what cannot fit in this machine's memory."""
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # no sysconf (Windows): nothing to compare
        return
    if need > have:
        raise InputError(f"{what} need about {_bytes(need)} of memory and this machine has "
                         f"{_bytes(have)}; give fewer {fewer}", source=source)


def _require_plan_fits(study: Study, records: int, source: str) -> None:
    n = _simulations(study, records)
    draws = records * len(study.intensity.levels) * study.friction.samples
    buildings = family.building_count(study.family, draws)
    _require_memory(n * BYTES_PER_SIMULATION + buildings * BYTES_PER_BUILDING,
                    f"{_number(n)} simulations"
                    + (f" of {_number(buildings)} buildings" if buildings > 1 else ""), source,
                    "samples, levels or records")


def _require_generation_fits(count: int, params: dict, source: str) -> None:
    """Generated records must fit in memory: checked before their time grid is made."""
    duration, dt = (params.get(k, RezaeianDK.__dataclass_fields__[k].default)
                    for k in ("duration", "dt"))
    if duration > 0 and dt > 0:  # else RezaeianDK says what is wrong
        steps = duration / dt + 1
        _require_memory(count * steps * BYTES_PER_GENERATED_SAMPLE,
                        f"count x samples = {_number(count)} x {_number(int(steps))}", source,
                        "records (count) or samples (duration / dt)")


def _number(n: float) -> str:
    """'52,800', or '6e+12' past a billion."""
    return f"{n:,}" if n < 1e9 else f"{n:.3g}"


def _bytes(n: float) -> str:
    """'3.2 TB'."""
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _records(t: Table) -> RecordSet:
    suites = tuple(t.get("suites", list, []))
    for i, s in enumerate(suites):
        if s not in SUITES:
            raise InputError(f"suites[{i}] = {s!r} is not a built-in suite; known: "
                             f"{', '.join(SUITES)}", source=t.source)
    normalized = t.get("normalized", bool, False)
    dt = t.get("dt", float, None, positive)
    units = t.get("units", str, None, _known_units)
    files = tuple(_record_file(f, RecordFile("", dt, units), f"{t.source} files[{i}]")
                  for i, f in enumerate(t.get("files", list, [])))
    stochastic = None
    if "stochastic" in t.data:
        st = t.table("stochastic", ("count", "seed", *RezaeianDK.__dataclass_fields__))
        count = st.get("count", int, check=positive)
        seed = st.get("seed", int, 0, non_negative)
        params = {k: st.get(k, float) for k in RezaeianDK.__dataclass_fields__ if k in st.data}
        st.done()
        _require_generation_fits(count, params, st.source)
        try:
            model = RezaeianDK(**params)
        except InputError as exc:
            raise InputError(str(exc).split(": ", 1)[-1], source=st.source) from None
        stochastic = StochasticRecords(count, seed, model)
    duration = t.get("duration", float, None, positive)
    t.done()
    if normalized and not suites:
        raise InputError("normalized = true applies to suites, and none is given",
                         source=t.source)
    if not (suites or files or stochastic):
        raise InputError("no records: give suites, files or a [records.stochastic] table",
                         source=t.source)
    return RecordSet(suites, normalized, files, stochastic, duration)


def _record_file(entry, defaults: RecordFile, source: str) -> RecordFile:
    """A files entry: a path ('FILE#N' for channel N), or a table { file = ..., dt = ...,
    units = ..., channel = ... } whose keys replace the [records] dt and units for that file."""
    if isinstance(entry, str):  # 'FILE#N': channel N
        path, channel = split_channel(entry)
        return replace(defaults, path=path, channel=channel)
    if not isinstance(entry, dict):
        raise InputError(f"{entry!r} must be a path (a string) or a table "
                         "{ file = ..., dt = ..., units = ..., channel = ... }", source=source)
    t = Table(entry, source, ("file", "dt", "units", "channel"))
    f = RecordFile(t.get("file", str), t.get("dt", float, defaults.dt, positive),
                   t.get("units", str, defaults.units, _known_units),
                   t.get("channel", int, None, positive))
    t.done()
    return f


def _known_units(units: str) -> str | None:
    return None if units.strip().lower() in UNIT_SPELLINGS else f"is not known; {UNITS_HELP}"


def _intensity(t: Table) -> Intensity:
    measure = t.get("measure", str, check=one_of(*MEASURES))
    levels = t.numbers("levels", positive)
    period = t.get("period", float, None, positive)
    t.done()
    if measure == "sa" and period is None:
        raise InputError("measure = 'sa' needs period, the oscillator period in s",
                         source=t.source)
    if measure != "sa" and period is not None:
        raise InputError(f"period = {period!r} is only for measure = 'sa'", source=t.source)
    if period is not None and not SA_PERIODS[0] <= period <= SA_PERIODS[1]:
        raise t.error("period", f"s is outside {SA_PERIODS[0]:g}-{SA_PERIODS[1]:g} s, the "
                      "periods of the ground-motion models (NGA-West2); is it in the wrong unit?")
    limit = LEVEL_LIMITS.get(measure, math.inf)
    for i, level in enumerate(levels):
        if level > limit:
            raise InputError(f"levels[{i}] = {level!r} {MEASURES[measure]} is above "
                             f"{limit:g} {MEASURES[measure]}, beyond any recorded motion's "
                             f"{measure}; is it in the wrong unit?", source=t.source)
    if len(set(levels)) != len(levels):
        raise t.error("levels", "lists a level twice")
    return Intensity(measure, tuple(sorted(levels)), period)


def _friction(t: Table) -> Friction:
    models = t.get("models", list, list(MODELS))
    for i, m in enumerate(models):
        if m not in MODELS:
            raise InputError(f"models[{i}] = {m!r} is not a friction model; use "
                             f"{', '.join(MODELS)}", source=t.source)
    models = (BASELINE,) + tuple(m for m in dict.fromkeys(models) if m != BASELINE)
    if len(models) == 1:
        raise t.error("models", f"compares nothing: a study needs at least one of FM2, FM3, "
                      f"whose ratios to {BASELINE} (added if left out) are its answer")
    sampling = t.get("sampling", str, "latin-hypercube", one_of(*SAMPLINGS))
    samples = t.get("samples", int, check=positive)
    seed = t.get("seed", int, 0, non_negative)
    distributions = {}
    for key, default in PARAMETERS.items():
        raw = t.get(key, object, default)
        if raw is None:
            raise InputError(f"missing key {key!r}", source=t.source)
        distributions[key] = Distribution.from_table(raw, t.child(key))
    t.done()
    for key in dict.fromkeys(k for m in models for k in MODEL_PARAMETERS[m]):
        _require_physical(key, distributions[key], models, t)
    _require_followable(distributions, models, t)
    return Friction(models, distributions, sampling, samples, seed)


def _require_physical(key: str, dist: Distribution, models: tuple[str, ...], t: Table) -> None:
    """Every value the distribution can draw within the parameter's physical range (the
    rule set of `stickslip run`), else the truncation that puts it there. A continuous
    distribution may end at a bound that excludes its value (a lognormal mu_d, or lower = 0):
    it draws the end of its support with probability 0 (u = 0 exactly, 1 in 2^53)."""
    bound = FRICTION_BOUNDS[key]
    if key == "mu_ratio" and "FM2" not in models:  # FM3 alone may rise with speed (mu_s < mu_d)
        bound = RATIO_BOUNDS["FM3"]
    low, _ = dist.support()
    if bound.admits(low) or (dist.kind != "fixed" and low == bound.least):
        return
    readers = ", ".join(m for m in models if key in MODEL_PARAMETERS[m])
    why = (f" (mu_s >= mu_d, for {readers})" if key == "mu_ratio" and "FM2" in models
           else f" (for {readers})")
    if dist.kind == "fixed":
        raise InputError(f"{key} = {low!r} must be {bound}{why}", source=t.source)
    raise InputError(f"{dist} takes values down to {low:g}, and {key} must be {bound}{why}; "
                     f"truncate it with lower = {bound.least:g}", source=t.child(key))


def _require_followable(distributions: dict, models: tuple[str, ...], t: Table) -> None:
    """FM3 may draw friction rising with speed (mu_ratio < 1) and a delta below the smallest
    the engine follows (runs.RISING_LAW_MIN_DELTA) together: refused, as `run` refuses the case."""
    if "FM3" not in models:
        return
    ratio_low, _ = distributions["mu_ratio"].support()
    delta = distributions["delta"]
    delta_low, _ = delta.support()
    if ratio_low < 1.0 and delta_low < RISING_LAW_MIN_DELTA:
        what, where = ((f"delta = {delta_low!r}", t.source) if delta.kind == "fixed"
                       else (f"delta ({delta}) down to {delta_low:g}", t.child("delta")))
        raise InputError(f"{rising_law_refusal(what)} (mu_ratio draws down to {ratio_low:g})",
                         source=where)


def _limit_state(t: Table, study: Study) -> LimitState:
    """capacity: a number, or {median, beta} for a lognormal capacity."""
    name = t.get("name", str)
    quantity = t.get("quantity", str, check=one_of(*study.quantities))
    if quantity in STOREY_PEAKS and not study.family.has_storeys:
        raise t.error("quantity", f"is not defined for {study.family.spec}, which has no "
                      "storeys")
    if isinstance(t.data.get("capacity"), dict):
        c = t.table("capacity", ("median", "beta"))
        median, beta = c.get("median", float, check=positive), c.get("beta", float, 0.0,
                                                                      non_negative)
        c.done()
    else:
        median, beta = t.get("capacity", float, check=positive), 0.0
    t.done()
    return LimitState(name, quantity, median, beta)


# --- the plan --------------------------------------------------------------------------------

PLAN_COLUMNS = ("sim", "record", "record_name", "level", "scale", "sample", "model",
                "mu_d", "mu_ratio", "mu_s", "v_s", "delta")


def load_records(study: Study) -> list[Record]:
    """The study's records, trimmed, in a fixed order: suites, files, stochastic."""
    rs = study.records
    records = [r for s in rs.suites for r in fema_p695(SUITES[s], normalized=rs.normalized)]
    here = Path(study.source).parent
    # A record that cannot be found is named with the study file that asks for it.
    with blame(f"{study.source} [records]", "record"):
        for f in rs.files:
            records += [read_record(p, dt=f.dt, units=f.units, channel=f.channel)
                        for p in _record_files(here, f.path)]
    if rs.stochastic:
        records += generate(rs.stochastic.model, rs.stochastic.count, rs.stochastic.seed)
    names = [r.name for r in records]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise InputError(f"record {twice!r} is listed twice", source=f"{study.source}: [records]")
    if rs.duration is not None:
        records = [r.trimmed(rs.duration) for r in records]
        short = next((r for r in records if r.n < 2), None)
        if short is not None:
            raise InputError(f"duration = {rs.duration!r} s is shorter than the time step "
                             f"{short.dt!r} s of record {short.name!r}",
                             source=f"{study.source}: [records]")
    return records


def _record_files(here: Path, spec: str) -> list[Path]:
    path = here / spec
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in RECORD_SUFFIXES)
        if not files:
            raise InputError(f"files: folder {spec!r} holds no record files", source=str(path))
        return files
    return [path if path.is_file() else find_record(spec)]


def plan(study: Study, records: list[Record]) -> pd.DataFrame:
    """One row per simulation, ordered sweep point, record, level, sample, model (the models
    of one sample side by side), with the building each runs (family.COLUMNS). Every sweep
    point draws the same samples: it is the study of that point alone, rows offset."""
    f = study.friction
    levels = study.intensity.levels
    n_r, n_l, n_s, n_m = len(records), len(levels), f.samples, len(f.models)
    n_p = len(study.family.points())
    _require_plan_fits(study, n_r, f"{study.source} [records]")
    draws = _draws(study, n_r * n_l * n_s)
    _, buildings = family.buildings(study.family, draws)
    scale = np.array([[im.scale_factor(study.intensity.measure, r, level, study.intensity.period)
                       for level in levels] for r in records])
    _require_plausible_scaling(study, records, scale)
    p, r, l, s, m = (a.ravel() for a in np.indices((n_p, n_r, n_l, n_s, n_m)))
    draw = (r * n_l + l) * n_s + s
    table = pd.DataFrame({
        "sim": np.arange(len(r)), "record": r, "record_name": np.array([x.name for x in records])[r],
        "level": np.asarray(levels)[l], "scale": scale[r, l], "sample": s,
        "model": np.asarray(f.models)[m]})
    for key in PARAMETERS:
        table[key] = draws[key].to_numpy()[draw]
    table["mu_s"] = np.where(table["model"] == BASELINE, table["mu_d"],
                             table["mu_d"] * table["mu_ratio"])
    at = p * len(draws) + draw
    for key in family.COLUMNS:
        table[key] = buildings[key].to_numpy()[at]
    return table[list(PLAN_COLUMNS) + list(family.COLUMNS)]


def _draws(study: Study, n: int) -> pd.DataFrame:
    """The friction samples and, in the same hypercube, the building distributions' draws:
    one row per record, level and friction sample."""
    f = study.friction
    return sample(f.distributions, n, f.sampling, f.seed, then=study.family.sampled)


def buildings_of(study: Study, records: list[Record]) -> list[Building]:
    """The study's buildings, as the plan's column building numbers them."""
    n = len(records) * len(study.intensity.levels) * study.friction.samples
    return family.buildings(study.family, _draws(study, n))[0]


def _require_plausible_scaling(study: Study, records: list[Record], scale: np.ndarray) -> None:
    """No record scaled past PGA_LIMIT, whatever the measure (scale[record, level])."""
    pga_g = scale * np.array([r.pga for r in records])[:, None] / G_STANDARD
    i, j = np.unravel_index(np.argmax(pga_g), pga_g.shape)
    measure = study.intensity.measure
    unit = "" if measure == "scale" else f" {MEASURES[measure]}"
    require_plausible(pga_g[i, j], f"{measure} = {study.intensity.levels[j]:g}{unit}",
                      records[i], f"{study.source} [intensity]")


def describe(study: Study) -> dict:
    """The study as plain data, for the report and the run's manifest."""
    d = asdict(study)
    del d["text"]  # the manifest keeps it apart, as the config to parse again
    d["friction"]["distributions"] = {k: str(v) for k, v in study.friction.distributions.items()}
    d["family"]["values"] = {k: v if isinstance(v, (float, tuple)) else str(v)
                             for k, v in study.family.values.items()}
    return json.loads(json.dumps(d, default=str))


def _hazard(t: Table, here: Path, intensity: Intensity) -> Hazard:
    """[hazard]: im = [...] and rate = [...], or file = a CSV of columns im and rate."""
    file = t.get("file", str, None)
    if file is not None:
        for key in ("im", "rate"):
            if key in t.data:
                raise t.error(key, "goes with points; give im and rate, or file, not both")
        t.done()
        source = str(here / file)
        im_, rate = _hazard_file(here / file)
    else:
        im_, rate = t.numbers("im"), t.numbers("rate")
        t.done()
        source = "points"
    if intensity.measure == "scale":
        raise InputError("a hazard curve needs an intensity measure (pga, pgv or sa), not "
                         "measure = 'scale'", source=t.source)
    try:
        return Hazard(tuple(im_), tuple(rate), source)
    except InputError as exc:
        raise InputError(str(exc), source=source if file else t.source) from None


def _hazard_file(path: Path) -> tuple[list, list]:
    if not path.is_file():
        raise InputError("hazard file does not exist", source=str(path))
    try:
        curve = pd.read_csv(io.StringIO(read_text(path)))
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(f"not a CSV table ({str(exc).splitlines()[0]})", source=str(path)) \
            from None
    if sorted(curve.columns) != ["im", "rate"]:
        raise InputError(f"columns {list(curve.columns)!r}: a hazard file has the columns im "
                         "and rate (the intensity, its mean annual rate of exceedance)",
                         source=str(path))
    for column in ("im", "rate"):
        values = pd.to_numeric(curve[column], errors="coerce")
        if values.isna().any():
            row = int(np.flatnonzero(values.isna())[0]) + 1
            raise InputError(f"row {row}, column {column}: {curve[column].iloc[row - 1]!r} is "
                             "not a number", source=str(path))
    return curve["im"].astype(float).tolist(), curve["rate"].astype(float).tolist()
