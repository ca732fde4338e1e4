"""Running a study's plan on the engine in chunks, each written atomically, resumable.

DIR/study.json     what ran: the study, the plan's size and fingerprint, the time taken
DIR/chunks/        rows-<start>-<stop>.parquet: the results of plan rows start..stop-1
DIR/results.parquet  every plan row with its peaks, once all chunks are on disk: copied from
                   the chunk files one at a time, so that the client holds a chunk, not the study

A chunk is named by the rows it holds, not by its number, so a run resumed with another
--chunk-size still finds what is done. Each simulation is independent of its neighbours in
a launch, so the results do not depend on the chunking, nor on what ran the chunks: this
process (the default) or a Dask cluster (analysis/study/cluster.py, imported only then), whose
chunks this process writes as they arrive.
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import socket
import time
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from kernels.batch import Batch, BatchResult, PackedRecords, PackedSystems, run_batch
from kernels.friction import MODELS

from ..buildings import G, engine_systems
from ..errors import InputError
from ..files import remove_stale, write_atomically
from ..motions.records import G_STANDARD
from .config import (DRIFT_RATIO, PEAKS, Study, buildings_of, describe, load_records,
                     parse_study, plan)

DEFAULT_CHUNK = 20_000  # simulations per file on disk
FIRST_LAUNCH = 1000     # simulations in a chunk's first launch, enough to keep the cores busy
LAUNCH_SECONDS = 2.0    # later launches last about this long, so that Ctrl-C stops soon
DIAGNOSTICS = ("transitions", "reversals", "energy_error", "anomalies")
_CHUNK_NAME = re.compile(r"rows-(\d+)-(\d+)\.parquet")
LOCK = ".lock"  # held by the run in progress: pid, host and start time
OUR_FILES = ("study.json", "results.parquet")
# of the run that computed
TIMES = ("seconds", "engine_seconds", "kernel_seconds", "computed", "resumed")
# what the kernels' warm-up launch runs (_Launches.warm_up): two samples of no ground motion
STILL = PackedRecords.pack([(np.zeros(2), 0.01)])


@dataclass(frozen=True)
class Progress:
    done: int            # simulations on disk
    total: int
    seconds: float       # since this run started, less the kernels' warm-up (a rate's time)
    computed: int        # simulations computed by this run (not found on disk)
    workers: int | None = None  # the cluster's workers now; None: in this process
    preparing: bool = False     # the engine's kernels are being compiled or loaded (warm_up)


@dataclass(frozen=True)
class StudyRun:
    simulations: int       # in results.parquet
    seconds: float         # the whole run: loading, planning, launches, writing
    engine_seconds: float  # the kernel launches alone
    computed: int          # simulations run now (the rest were on disk)
    resumed: int
    kernel_seconds: float | None = None  # compiling or loading the kernels (None: a cluster)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a study: what is on disk now (the launches that finished are kept)."""

    def __init__(self, on_disk: int, total: int):
        super().__init__(on_disk, total)
        self.on_disk, self.total = on_disk, total


class ClusterLost(RuntimeError):
    """The cluster cannot go on (the scheduler lost, a worker of another stickslip joined):
    what is on disk now."""

    def __init__(self, why: str, on_disk: int = 0, total: int = 0):
        super().__init__(why)
        self.on_disk, self.total = on_disk, total


def run_study(study: Study, out, *, chunk_size: int = DEFAULT_CHUNK, resume: bool = False,
              progress: Callable[[Progress], None] | None = None, cluster=None) -> StudyRun:
    """Run every simulation of the study not yet on disk, then write results.parquet.

    cluster: an analysis.study.cluster.Cluster to run the chunks on; None: in this process.
    Everything is read and checked (the cluster and its workers too) before the folder is
    claimed; a start that fails before its first chunk is on disk leaves the folder as it
    found it.
    """
    start = time.perf_counter()
    out = Path(out)
    records = load_records(study)
    table = plan(study, records)
    manifest = _manifest(study, table)
    engine = _Launches(study, records)  # before the claim: a bad building claims nothing
    with _backend(engine, cluster) as backend, _claimed(out, manifest, resume):
        chunks = out / "chunks"
        done = _chunks_on_disk(chunks, table, _columns(study, table))
        on_disk, computed = sum(hi - lo for lo, hi in done), 0
        parts = [table.iloc[lo:hi] for lo, hi in _todo(len(table), done, chunk_size)]
        try:
            if parts and cluster is None:
                if progress:
                    progress(Progress(on_disk, len(table), time.perf_counter() - start, 0,
                                      preparing=True))
                engine.warm_up(parts)
            for frame in backend.frames(parts, keep=lambda f: _write_chunk(chunks, f)):
                done.append(_write_chunk(chunks, frame))
                computed += len(frame)
                if progress:
                    progress(Progress(on_disk + computed, len(table),
                                      time.perf_counter() - start - (engine.kernel_seconds or 0.0),
                                      computed, backend.workers()))
        except KeyboardInterrupt:
            raise Interrupted(_count_on_disk(chunks), len(table)) from None
        except ClusterLost as lost:
            raise ClusterLost(str(lost), _count_on_disk(chunks), len(table)) from None
        write_atomically(out / "results.parquet",
                         lambda tmp: _assemble(tmp, chunks, done, len(table)))
        seconds = time.perf_counter() - start
        if computed:  # a run that found everything on disk keeps the times of the one that ran
            manifest.update(seconds=round(seconds, 3), engine_seconds=round(engine.seconds, 3),
                            kernel_seconds=_rounded(engine.kernel_seconds), computed=computed,
                            resumed=on_disk)
        _write_json(out / "study.json", manifest)
    return StudyRun(len(table), seconds, engine.seconds, computed, on_disk, engine.kernel_seconds)


def _rounded(seconds: float | None) -> float | None:
    return None if seconds is None else round(seconds, 3)


@contextmanager
def _backend(engine: "_Launches", cluster):
    """What runs the chunks: the engine in this process, or a Dask cluster."""
    if cluster is None:
        yield engine
        return
    with cluster.chunks(engine) as chunks:  # a study.cluster.Cluster: Dask only then
        yield chunks


class _Launches:
    """A run's engine launches: what they share, their time, and the size of the next one."""

    def __init__(self, study: Study, records: list):
        self.study, self.systems, self.packed = study, *_engine_inputs(study, records)
        self.pga = np.array([r.pga for r in records])
        self.size, self.seconds = FIRST_LAUNCH, 0.0
        self.kernel_seconds: float | None = None  # warm_up's, apart from the launches' seconds

    def warm_up(self, parts: list[pd.DataFrame]) -> None:
        """Compile, or load from Taichi's offline cache, every kernel the parts' rows run,
        before their first launch: one simulation of each kind (_first_of_each_kind) on two
        samples of no ground motion. A kernel's first launch in a process loads it (2-4 s),
        or on a machine's first run of its storey count compiles it (longer: README, Engine,
        Compilation); the launches' seconds, and the rate they give, are the engine's alone."""
        started = time.perf_counter()
        # each building's storey count and isolator, once: they pick its kernel
        kernel = (np.array([s.n for s in self.systems]),
                  np.array([s.isolator for s in self.systems]))
        firsts = pd.concat([part.iloc[_first_of_each_kind(part, *kernel)] for part in parts])
        first = firsts.iloc[_first_of_each_kind(firsts, *kernel)]
        batch, on = batch_of(first)
        launch(self.systems, STILL, replace(batch, record=np.zeros(len(first), np.int32),
                                            scale=np.ones(len(first))), on)
        self.kernel_seconds = time.perf_counter() - started

    def frames(self, parts: list[pd.DataFrame], keep: Callable[[pd.DataFrame], object]):
        """Each part of the plan with its peaks, in turn."""
        for rows in parts:
            yield self.rows(rows, keep)

    def workers(self) -> None:  # no cluster
        return None

    def frame(self, rows: pd.DataFrame, peaks: dict) -> pd.DataFrame:
        """Rows with the peaks a cluster's worker computed for them."""
        return _frame(rows, peaks, self.pga, self.study)

    def rows(self, rows: pd.DataFrame, keep: Callable[[pd.DataFrame], object]) -> pd.DataFrame:
        """The plan rows with their peaks, in launches of about LAUNCH_SECONDS each, so that
        Ctrl-C is seen between them; on Ctrl-C, keep(the rows that finished) first."""
        frames, at = [], 0
        try:
            while at < len(rows):
                part = rows.iloc[at:at + self.size]
                launched = time.perf_counter()
                frames.append(self.frame(part, launch(self.systems, self.packed, *batch_of(part)).peaks))
                took = time.perf_counter() - launched
                self.seconds += took
                at += len(part)
                # about LAUNCH_SECONDS at the rate just measured, at most twice the last one
                rate = len(part) / max(took, 1e-3)
                self.size = max(FIRST_LAUNCH, min(2 * len(part), int(rate * LAUNCH_SECONDS)))
        except KeyboardInterrupt:
            if frames:
                keep(pd.concat(frames, ignore_index=True))
            raise
        return pd.concat(frames, ignore_index=True)


def _first_of_each_kind(rows: pd.DataFrame, storeys: np.ndarray,
                        isolator: np.ndarray) -> np.ndarray:
    """The positions of the first row of each storey count, isolator, model and friction
    family (FM3 rising where mu_s < mu_d: kernels.batch.friction_family): the kernels the
    rows run. storeys, isolator: of each building of the study."""
    building = rows["building"].to_numpy()
    kinds = pd.DataFrame({"n": storeys[building], "isolator": isolator[building],
                          "model": rows["model"].to_numpy(),
                          "rising": (rows["mu_s"] < rows["mu_d"]).to_numpy()})
    return np.flatnonzero(~kinds.duplicated().to_numpy())


def _write_chunk(chunks: Path, frame: pd.DataFrame) -> tuple[int, int]:
    """The chunk file of the frame's plan rows (consecutive sims): their range lo, hi."""
    lo, hi = int(frame["sim"].iloc[0]), int(frame["sim"].iloc[-1]) + 1
    write_atomically(_chunk(chunks, lo, hi), lambda tmp: frame.to_parquet(tmp, index=False))
    return lo, hi


def _chunk(chunks: Path, lo: int, hi: int) -> Path:
    return chunks / f"rows-{lo:08d}-{hi:08d}.parquet"


def _count_on_disk(chunks: Path) -> int:
    """Simulations in the chunk files, by their names."""
    names = (_CHUNK_NAME.fullmatch(p.name) for p in chunks.iterdir())
    return sum(int(hi) - int(lo) for lo, hi in (n.groups() for n in names if n))


def _engine_inputs(study: Study, records: list) -> tuple:
    """The phase systems of every building of the study (the plan's column building numbers
    them) and the packed records: what every launch shares (every record has two samples at
    least: the reader and load_records' duration check see to it)."""
    return ([engine_systems(b) for b in buildings_of(study, records)],
            PackedRecords.pack([(r.acc, r.dt) for r in records]))


def batch_of(rows: pd.DataFrame) -> tuple[Batch, np.ndarray]:
    """The engine's inputs of the plan rows, and the building each runs."""
    col = lambda c: rows[c].to_numpy()  # noqa: E731
    return (Batch(model=np.array([MODELS[m] for m in col("model")], dtype=np.int32),
                  mu_d=col("mu_d"), mu_s=col("mu_s"), v_s=col("v_s"), delta=col("delta"),
                  record=col("record").astype(np.int32), scale=col("scale")),
            col("building"))


def launch(systems: list, packed: PackedRecords, batch: Batch, building: np.ndarray,
           history: Sequence[int] = ()) -> BatchResult:
    """The engine on a batch whose simulations each run building[i] (an index into systems):
    one launch per storey count and isolator among them (a kernel each), its buildings
    packed on the engine's building axis, the peaks put back in the batch's order. The one
    place a study calls the engine."""
    peaks, histories, logged = {}, {}, set(history)
    used = np.unique(building)
    kernels = np.array([(systems[b].n, systems[b].isolator) for b in used])
    for kernel in np.unique(kernels, axis=0):
        group = used[(kernels == kernel).all(axis=1)]
        at = np.flatnonzero(np.isin(building, group))
        part = Batch(**{name: getattr(batch, name)[at] for name in Batch.__dataclass_fields__
                        if name != "building"}, building=np.searchsorted(group, building[at]))
        wanted = [j for j, i in enumerate(at) if i in logged]
        done = run_batch(PackedSystems.pack([systems[b] for b in group]), packed, part, g=G,
                         history=wanted)
        for name, values in done.peaks.items():
            peaks.setdefault(name, np.empty(len(batch), values.dtype))[at] = values
        histories.update({int(at[j]): h for j, h in done.histories.items()})
    return BatchResult(peaks, histories)


def _columns(study: Study, table: pd.DataFrame) -> list[str]:
    """The columns of a results row of the plan table, in _frame's order."""
    return [*table.columns, "pga_g", *PEAKS, *DIAGNOSTICS,
            *([DRIFT_RATIO] if study.family.has_storey_height else [])]


def _frame(rows: pd.DataFrame, peaks: dict, pga: np.ndarray, study: Study) -> pd.DataFrame:
    """The plan rows with their peaks, and the PGA and drift ratio these imply (_columns)."""
    frame = rows.reset_index(drop=True).copy()
    frame["pga_g"] = rows["scale"].to_numpy() * pga[rows["record"].to_numpy()] / G_STANDARD
    for name in PEAKS + DIAGNOSTICS:
        frame[name] = peaks[name]
    if study.family.has_storey_height:
        frame[DRIFT_RATIO] = frame["drift_max"] / frame["storey_height"]
    return frame


def _todo(n: int, done: list[tuple[int, int]], chunk_size: int) -> list[tuple[int, int]]:
    """Row ranges not on disk, cut into chunks of at most chunk_size rows."""
    missing = np.ones(n, dtype=bool)
    for lo, hi in done:
        missing[lo:hi] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], missing.astype(np.int8), [0]])))
    ranges = []
    for lo, hi in zip(edges[::2], edges[1::2]):
        ranges += [(int(a), int(min(a + chunk_size, hi))) for a in range(lo, hi, chunk_size)]
    return ranges


def _chunks_on_disk(chunks: Path, table: pd.DataFrame, columns: list[str]) -> list[tuple[int, int]]:
    """The row ranges of the readable chunks whose rows match the plan, with the columns of
    this version's results; an unreadable one, or one whose rows an earlier chunk holds, is
    removed, so that its rows are computed again. A file not named like a chunk is not ours:
    left alone. Only a chunk's sim and model are read."""
    found, covered = [], np.zeros(len(table), dtype=bool)
    for path in sorted(chunks.iterdir()):
        name = _CHUNK_NAME.fullmatch(path.name)
        if name is None or not path.is_file():
            continue
        lo, hi = map(int, name.groups())
        try:
            frame = pd.read_parquet(path, columns=["sim", "model"])
            ok = (hi <= len(table) and not covered[lo:hi].any()
                  and pq.read_schema(path).names == columns
                  and (frame["sim"].to_numpy() == np.arange(lo, hi)).all()
                  and (frame["model"].to_numpy() == table["model"].to_numpy()[lo:hi]).all())
        except Exception:  # noqa: BLE001 - a torn or foreign file: recompute its rows
            ok = False
        if ok:
            found.append((lo, hi))
            covered[lo:hi] = True
        else:
            path.unlink()
    return found


def _assemble(path: Path, chunks: Path, done: list[tuple[int, int]], n: int) -> None:
    """results.parquet from the chunk files in the order of their rows, one row group (or a
    few) per chunk: one chunk in memory at a time."""
    done = sorted(done)
    assert [lo for lo, _ in done] == [0, *(hi for _, hi in done[:-1])] and done[-1][1] == n
    writer = None
    try:
        for lo, hi in done:
            rows = pq.read_table(_chunk(chunks, lo, hi))
            if writer is None:
                writer = pq.ParquetWriter(path, rows.schema)
            writer.write_table(rows)
    finally:
        if writer is not None:
            writer.close()


# --- the output folder -----------------------------------------------------------------------

def _manifest(study: Study, table: pd.DataFrame) -> dict:
    plan_hash = int(pd.util.hash_pandas_object(table, index=False).sum() % (1 << 62))
    return {"study": describe(study), "fingerprint": study.fingerprint,
            "config": {"path": str(Path(study.source).resolve()), "text": study.text},
            "simulations": len(table), "plan_hash": plan_hash}


@contextmanager
def _claimed(out: Path, manifest: dict, resume: bool):
    """The folder, locked and claimed for this study, for the run's duration. A claim made
    here is undone if the run ends before its first chunk is on disk."""
    created = _check_out(out)
    out.mkdir(exist_ok=True)
    lock = _lock(out)
    fresh = False
    try:
        fresh = _claim(out, manifest, resume)
        (out / "chunks").mkdir(exist_ok=True)
        remove_stale(out, OUR_FILES)
        remove_stale(out / "chunks", ["rows-*"])
        yield
    except BaseException:
        if fresh and not any((out / "chunks").glob("rows-*.parquet")):
            _unclaim(out, created)
        raise
    finally:
        lock.close()


def _check_out(out: Path) -> bool:
    """Refuse a folder that is not ours to write into; True when it is still to be made."""
    if not out.parent.is_dir():
        raise InputError(f"the folder {str(out.parent)!r} does not exist", source="--out")
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file; --out is a folder", source="--out")
    if not out.exists():
        return True
    if not (out / "study.json").exists() and any(p.name != LOCK for p in out.iterdir()):
        raise InputError(f"{out} holds files and no study run; it is not overwritten: give "
                         "an empty or new folder", source="--out")
    return False


def _lock(out: Path):
    """An exclusive lock on the folder for this process (released when it ends, however it
    ends); refused, naming the holder, if another run has it."""
    handle = open(out / LOCK, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise InputError(f"{out} is in use by another stickslip run ({holder}); wait for it to "
                         "end", source="--out") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"pid {os.getpid()} on {socket.gethostname()}, since "
                 f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}\n")
    handle.flush()
    return handle


def _claim(out: Path, manifest: dict, resume: bool) -> bool:
    """Refuse to mix two studies, or to overwrite a run unless it is resumed; True when the
    folder held no run. Only the plan is compared: an edit that changes no simulation (a
    limit state, the name) is taken, and study.json holds the study as edited."""
    path = out / "study.json"
    if not path.is_file():
        _write_json(path, manifest)
        return True
    earlier = _read_manifest(path)
    if not resume:
        raise InputError(f"{out} already holds a study run; continue it with --resume, "
                         "or give another --out", source="--out")
    if earlier.get("plan_hash") != manifest["plan_hash"]:
        raise InputError(f"{out} holds a run of another study (its simulations differ from "
                         "this file's); --resume needs the same study", source="--out")
    manifest.update({k: earlier[k] for k in TIMES if k in earlier})
    _write_json(path, manifest)
    return False


def _unclaim(out: Path, created: bool) -> None:
    """Take back what _claimed made: the folder is as it was before the run."""
    (out / "study.json").unlink(missing_ok=True)
    remove_stale(out / "chunks", ["rows-*"])
    with contextlib.suppress(OSError):  # not empty: not only ours, kept
        (out / "chunks").rmdir()
    (out / LOCK).unlink(missing_ok=True)
    if created:
        with contextlib.suppress(OSError):
            out.rmdir()


def _read_manifest(path: Path) -> dict:
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        manifest = exc
    if not isinstance(manifest, dict) or "config" not in manifest:
        raise InputError(f"{path} cannot be read (not a study record: torn or edited by "
                         "hand), so what ran here is unknown; move the folder away and run "
                         "the study again", source=str(path.parent))
    return manifest


def _write_json(path: Path, data: dict) -> None:
    write_atomically(path, lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n"))


class Results:
    """A finished run's results.parquet, read a few columns at a time: results[["model", q]]
    as of a DataFrame, so that an aggregate holds the columns it uses, not the study."""

    def __init__(self, path: Path, rebuild: str):
        self.path, self._rebuild = path, rebuild
        footer = self._read(lambda: pq.read_metadata(path))  # a torn file: found now
        self._rows, self.columns = footer.num_rows, footer.schema.to_arrow_schema().names

    def __len__(self) -> int:
        return self._rows

    def __getitem__(self, columns: list[str]) -> pd.DataFrame:
        return self._read(lambda: pd.read_parquet(self.path, columns=list(columns)))

    def rows(self, sims: list[int]) -> pd.DataFrame:
        """Every column of the simulations sims, in that order (the row groups that hold
        them are read)."""
        found = self._read(lambda: pd.read_parquet(self.path, filters=[("sim", "in", sims)]))
        return found.set_index("sim", drop=False).loc[sims].reset_index(drop=True)

    def _read(self, read):
        try:
            return read()
        except (OSError, ValueError) as exc:  # pyarrow's errors are both
            raise InputError(f"results.parquet cannot be read ({str(exc).splitlines()[0]}); "
                             f"rebuild it from the chunks: {self._rebuild}",
                             source=str(self.path.parent)) from None


def load_results(out) -> tuple[Study, dict, Results]:
    """A finished run's study (parsed again from the text it ran, its files relative to the
    study file's folder as it ran), manifest and results, for `stickslip study report DIR`."""
    out = Path(out)
    for name in ("study.json", "results.parquet"):
        if not (out / name).is_file():
            raise InputError(f"no {name} here: not a finished study run (run `stickslip study "
                             "CONFIG.toml --out DIR` first)", source=str(out))
    manifest = _read_manifest(out / "study.json")
    config = manifest["config"]
    study = parse_study(config["text"], Path(config["path"]))
    results = Results(out / "results.parquet",
                      f"stickslip study {config['path']} --out {out} --resume")
    return study, manifest, results


# --- histories of chosen runs ----------------------------------------------------------------

def chosen_runs(study: Study, results) -> dict[str, int]:
    """For each model at the highest level: the run with the largest base displacement and
    the median one (id -> sim). results: a DataFrame or Results."""
    results = results[["sim", "model", "level", "base_disp_max"]]
    top = results[results["level"] == max(study.intensity.levels)]
    chosen = {}
    for model, rows in top.groupby("model", sort=False):
        bd = rows["base_disp_max"]
        chosen[f"{model}-max"] = int(rows.loc[bd.idxmax(), "sim"])
        chosen[f"{model}-median"] = int(rows.loc[(bd - bd.median()).abs().idxmin(), "sim"])
    return chosen


def histories(study: Study, rows: pd.DataFrame) -> dict[int, dict]:
    """The time histories of a few simulations (rows of the results), run again (the engine
    is deterministic: the same row gives the same peaks)."""
    systems, packed = _engine_inputs(study, load_records(study))
    done = launch(systems, packed, *batch_of(rows), history=range(len(rows)))
    return {int(sim): done.histories[j] for j, sim in enumerate(rows["sim"])}
