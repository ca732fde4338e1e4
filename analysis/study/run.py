"""Running a study's plan on the engine in chunks, each written atomically, resumable.

DIR/study.json     what ran: the study, the plan's size and fingerprint, the time taken
DIR/chunks/        rows-<start>-<stop>.parquet: the results of plan rows start..stop-1
DIR/results.parquet  every plan row with its peaks, once all chunks are on disk

A chunk is named by the rows it holds, not by its number, so a run resumed with another
--chunk-size still finds what is done. Each simulation is independent of its neighbours in
a launch, so the results do not depend on the chunking.
"""
from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from kernels.batch import Batch, PackedRecords, run_batch
from kernels.friction import MODELS
from kernels.modal import phase_systems

from ..buildings import G
from ..errors import InputError
from ..files import write_atomically
from ..motions.records import G_STANDARD
from .config import (DRIFT_RATIO, PEAKS, Study, building_of, describe, load_records, parse_study,
                    plan)

DEFAULT_CHUNK = 20_000  # simulations per launch: large enough to keep both cores busy
DIAGNOSTICS = ("transitions", "reversals", "energy_error", "anomalies")
_CHUNK_NAME = re.compile(r"rows-(\d+)-(\d+)\.parquet$")


@dataclass(frozen=True)
class Progress:
    done: int            # simulations on disk
    total: int
    seconds: float       # since this run started
    computed: int        # simulations computed by this run (not found on disk)


@dataclass(frozen=True)
class StudyRun:
    results: pd.DataFrame
    seconds: float         # the whole run: loading, planning, launches, writing
    engine_seconds: float  # the kernel launches alone
    computed: int          # simulations run now (the rest were on disk)
    resumed: int


def run_study(study: Study, out, *, chunk_size: int = DEFAULT_CHUNK, resume: bool = False,
              progress: Callable[[Progress], None] | None = None) -> StudyRun:
    """Run every simulation of the study not yet on disk; return all results."""
    start = time.perf_counter()
    out = Path(out)
    records = load_records(study)
    table = plan(study, records)
    manifest = _manifest(study, table)
    chunks = out / "chunks"
    _claim(out, manifest, resume)
    chunks.mkdir(parents=True, exist_ok=True)
    done = _chunks_on_disk(chunks, table)
    on_disk = sum(len(frame) for frame in done)
    systems, packed = _engine_inputs(study, records)
    pga = np.array([r.pga for r in records])
    engine_seconds, computed = 0.0, 0
    for lo, hi in _todo(len(table), done, chunk_size):
        rows = table.iloc[lo:hi]
        launched = time.perf_counter()
        frame = _simulate(systems, packed, pga, rows, study)
        engine_seconds += time.perf_counter() - launched
        write_atomically(chunks / f"rows-{lo:08d}-{hi:08d}.parquet",
                         lambda tmp: frame.to_parquet(tmp, index=False))
        done.append(frame)
        computed += len(frame)
        if progress:
            progress(Progress(on_disk + computed, len(table), time.perf_counter() - start,
                              computed))
    results = _assemble(done, len(table))
    write_atomically(out / "results.parquet", lambda tmp: results.to_parquet(tmp, index=False))
    seconds = time.perf_counter() - start
    manifest.update(seconds=round(seconds, 3), engine_seconds=round(engine_seconds, 3),
                    computed=computed, resumed=on_disk)
    _write_json(out / "study.json", manifest)
    return StudyRun(results, seconds, engine_seconds, computed, on_disk)


def _engine_inputs(study: Study, records: list) -> tuple:
    """The building's phase systems and the packed records: what every launch shares."""
    b = building_of(study)
    return (phase_systems(b.M_f, b.K_f, b.C_f, b.base_mass),
            PackedRecords.pack([(r.acc, r.dt) for r in records]))


def _batch(rows: pd.DataFrame) -> Batch:
    col = lambda c: rows[c].to_numpy()  # noqa: E731
    return Batch(model=np.array([MODELS[m] for m in col("model")], dtype=np.int32),
                 mu_d=col("mu_d"), mu_s=col("mu_s"), v_s=col("v_s"), delta=col("delta"),
                 record=col("record").astype(np.int32), scale=col("scale"))


def _simulate(systems, packed: PackedRecords, pga: np.ndarray, rows: pd.DataFrame,
              study: Study) -> pd.DataFrame:
    """One launch: the plan rows with their peaks."""
    peaks = run_batch(systems, packed, _batch(rows), g=G).peaks
    frame = rows.reset_index(drop=True).copy()
    frame["pga_g"] = rows["scale"].to_numpy() * pga[rows["record"].to_numpy()] / G_STANDARD
    for name in PEAKS + DIAGNOSTICS:
        frame[name] = peaks[name]
    if study.storey_height:
        frame[DRIFT_RATIO] = frame["drift_max"] / study.storey_height
    return frame


def _todo(n: int, done: list[pd.DataFrame], chunk_size: int) -> list[tuple[int, int]]:
    """Row ranges not on disk, cut into chunks of at most chunk_size rows."""
    missing = np.ones(n, dtype=bool)
    for frame in done:
        missing[frame["sim"].to_numpy()] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], missing.astype(np.int8), [0]])))
    ranges = []
    for lo, hi in zip(edges[::2], edges[1::2]):
        ranges += [(int(a), int(min(a + chunk_size, hi))) for a in range(lo, hi, chunk_size)]
    return ranges


def _chunks_on_disk(chunks: Path, table: pd.DataFrame) -> list[pd.DataFrame]:
    """The readable chunks whose rows match the plan; an unreadable one is removed, so that
    its rows are computed again."""
    found = []
    for path in sorted(chunks.glob("rows-*.parquet")):
        lo, hi = map(int, _CHUNK_NAME.search(path.name).groups())
        try:
            frame = pd.read_parquet(path)
            ok = (list(frame["sim"]) == list(range(lo, hi)) and hi <= len(table)
                  and (frame["model"].to_numpy() == table["model"].to_numpy()[lo:hi]).all())
        except Exception:  # noqa: BLE001 - a torn or foreign file: recompute its rows
            ok = False
        if ok:
            found.append(frame)
        else:
            path.unlink()
    return found


def _assemble(frames: list[pd.DataFrame], n: int) -> pd.DataFrame:
    results = pd.concat(frames, ignore_index=True).drop_duplicates("sim").sort_values("sim")
    assert len(results) == n and (results["sim"].to_numpy() == np.arange(n)).all()
    return results.reset_index(drop=True)


# --- the output folder -----------------------------------------------------------------------

def _manifest(study: Study, table: pd.DataFrame) -> dict:
    plan_hash = int(pd.util.hash_pandas_object(table, index=False).sum() % (1 << 62))
    return {"study": describe(study), "fingerprint": study.fingerprint,
            "config": {"path": study.source, "text": study.text},
            "simulations": len(table), "plan_hash": plan_hash}


def _claim(out: Path, manifest: dict, resume: bool) -> None:
    """Refuse to mix two studies, or to overwrite a run unless it is resumed."""
    path = out / "study.json"
    if not out.parent.is_dir():
        raise InputError(f"the folder {str(out.parent)!r} does not exist", source="--out")
    if path.is_file():
        try:
            earlier = json.loads(path.read_text())
        except ValueError:
            earlier = {}
        if not resume:
            raise InputError(f"{out} already holds a study run; continue it with --resume, "
                             "or give another --out", source="--out")
        if earlier.get("plan_hash") != manifest["plan_hash"]:
            raise InputError(f"{out} holds a run of another study (or of this file before it "
                             "changed); --resume needs the same study", source="--out")
    out.mkdir(exist_ok=True)
    _write_json(path, manifest)


def _write_json(path: Path, data: dict) -> None:
    write_atomically(path, lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n"))


def load_results(out) -> tuple[Study, dict, pd.DataFrame]:
    """A finished run's study (parsed again from the text it ran), manifest and results, for
    `stickslip study report DIR`."""
    out = Path(out)
    for name in ("study.json", "results.parquet"):
        if not (out / name).is_file():
            raise InputError(f"no {name} here: not a finished study run (run `stickslip study "
                             "CONFIG.toml --out DIR` first)", source=str(out))
    manifest = json.loads((out / "study.json").read_text())
    config = manifest["config"]
    study = parse_study(config["text"], Path(config["path"]))
    return study, manifest, pd.read_parquet(out / "results.parquet")


# --- histories of chosen runs ----------------------------------------------------------------

def chosen_runs(study: Study, results: pd.DataFrame) -> dict[str, int]:
    """For each model at the highest level: the run with the largest base displacement and
    the median one (id -> sim)."""
    top = results[results["level"] == max(study.intensity.levels)]
    chosen = {}
    for model, rows in top.groupby("model", sort=False):
        bd = rows["base_disp_max"]
        chosen[f"{model}-max"] = int(rows.loc[bd.idxmax(), "sim"])
        chosen[f"{model}-median"] = int(rows.loc[(bd - bd.median()).abs().idxmin(), "sim"])
    return chosen


def histories(study: Study, results: pd.DataFrame, sims: list[int]) -> dict[int, dict]:
    """The time histories of a few simulations, run again (the engine is deterministic: the
    same row gives the same peaks)."""
    bad = [s for s in sims if not 0 <= s < len(results)]
    if bad:
        raise InputError(f"sim {bad[0]} is not in this study (0-{len(results) - 1})",
                         source="--rerun-runs")
    systems, packed = _engine_inputs(study, load_records(study))
    done = run_batch(systems, packed, _batch(results.iloc[sims]), g=G,
                     history=range(len(sims)))
    return {sim: done.histories[j] for j, sim in enumerate(sims)}
