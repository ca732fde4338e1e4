"""Python launcher of the engine: struct-of-arrays in, peak arrays (and a few histories) out."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .engine import (CANDIDATES, HISTORY, OUTPUTS, candidate_width, ensure_taichi, refine_kernel,
                     simulate_kernel)
from .friction import COULOMB, DECAYING, FM3, RISING
from .modal import PhaseSystems

# Longest segment: one per step of a 0.02 s record (the motion in closed form, peaks inside a
# segment searched on it), peaks within 1e-4 of the reference solver (README, Engine). FM3's
# collocated friction needs shorter slip segments: 2 per step of a 0.02 s record.
DEFAULT_SEGMENT = 0.02  # s
FM3_SLIP_SEGMENT = 0.01  # s


def substeps_for(dt: np.ndarray, segment: float = DEFAULT_SEGMENT) -> np.ndarray:
    """Segments per record step so that none is longer than `segment`."""
    return np.maximum(1, np.ceil(np.asarray(dt) / segment - 1e-9)).astype(np.int32)


@dataclass(frozen=True)
class PackedRecords:
    """Ground accelerations (m/s^2) of several records, packed once per batch."""
    acc: np.ndarray      # all samples, concatenated
    offset: np.ndarray   # int32 start of each record in acc
    length: np.ndarray   # int32 samples per record
    dt: np.ndarray       # time step per record (s)

    @classmethod
    def pack(cls, records: Sequence[tuple[np.ndarray, float]]) -> "PackedRecords":
        accs = [np.ascontiguousarray(a, dtype=np.float64) for a, _ in records]
        lengths = np.array([len(a) for a in accs], dtype=np.int32)
        if np.any(lengths < 2):
            raise ValueError("every record needs at least two samples")
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int32)
        return cls(np.concatenate(accs), offsets, lengths,
                   np.array([dt for _, dt in records], dtype=np.float64))


def rate_table(lam: np.ndarray) -> np.ndarray:
    """The eigenvalues (..., 2) as the kernels read them, (..., 5): re, im, 1 / lam (re, im)
    and |lam|, by the products the kernels took them with (their results do not move), once
    per launch instead of at each of a simulation's phase changes (some 130 under
    FM1) and in each of FM3's accurate_factors."""
    re, im = lam[..., 0], lam[..., 1]
    den = re * re + im * im
    return np.stack([re, im, re / den, -im / den, np.sqrt(den)], axis=-1)


@dataclass(frozen=True)
class PackedSystems:
    """The phase systems of several buildings of one storey count and one isolator, stacked
    on a leading building axis (each simulation names its building: Batch.building)."""
    n: int
    isolator: int
    arrays: tuple  # m_b, m_t, k_p, A, b, lam, V, W, beta, beta_g, cv, floor, K, C

    @classmethod
    def pack(cls, systems: "PhaseSystems | Sequence[PhaseSystems]") -> "PackedSystems":
        systems = [systems] if isinstance(systems, PhaseSystems) else list(systems)
        kinds = {(s.n_dof, s.n_modes) for s in systems}
        if len(kinds) != 1:
            raise ValueError("one launch runs buildings of one storey count and one isolator, "
                             f"not {sorted(kinds)} (storey slots, modes)")
        nm = systems[0].n_modes
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
        stack = lambda f: f64(np.stack([f(s) for s in systems]))  # noqa: E731
        zeros = np.zeros((2, nm, 2))
        arrays = (f64([s.m_b for s in systems]), f64([s.m_t for s in systems]),
                  f64([s.k_p for s in systems]),
                  *(stack(lambda s, name=name: getattr(s, name)) for name in ("A", "b")),
                  stack(lambda s: rate_table(s.lam)),
                  *(stack(lambda s, name=name: getattr(s, name)) for name in ("V", "W", "beta")),
                  stack(lambda s: zeros if s.beta_g is None else s.beta_g),
                  *(stack(lambda s, name=name: getattr(s, name)) for name in ("cv", "floor", "K", "C")))
        return cls(systems[0].n, systems[0].isolator, arrays)

    @property
    def n_dof(self) -> int:
        return max(self.n, 1)

    def __len__(self) -> int:
        return len(self.arrays[0])


@dataclass(frozen=True)
class Batch:
    """One entry per simulation. model: kernels.friction codes (FIXED, FM1, FM2, FM3)."""
    model: np.ndarray
    mu_d: np.ndarray
    mu_s: np.ndarray
    v_s: np.ndarray
    delta: np.ndarray
    record: np.ndarray   # index into PackedRecords
    scale: np.ndarray    # factor on the record's accelerations
    building: np.ndarray | None = None  # index into PackedSystems; None: all the first

    def __len__(self) -> int:
        return len(self.model)

    def arrays(self):
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
        i32 = lambda a: np.ascontiguousarray(a, dtype=np.int32)  # noqa: E731
        building = np.zeros(len(self)) if self.building is None else self.building
        return (i32(building), i32(self.model), f64(self.mu_d), f64(self.mu_s), f64(self.v_s),
                f64(self.delta), i32(self.record), f64(self.scale))


@dataclass
class BatchResult:
    peaks: dict[str, np.ndarray]   # one array per name in OUTPUTS
    histories: dict[int, dict[str, np.ndarray]]  # simulation index -> columns

    @property
    def n(self) -> int:
        return len(next(iter(self.peaks.values())))


# Taichi's CPU threads take a parallel loop in blocks of this many iterations, each thread a
# fixed share of the blocks (taichi 1.7.4; measured: a loop of up to 512 equal iterations runs
# on one of two threads, one of 1 000 on both)
TAICHI_CPU_BLOCK = 512


def launch_workers(n_sim: int) -> int:
    """The simulation kernel's workers (its parallel loop), each taking the next simulation
    from a shared counter until none is left: enough for every CPU thread to get a block of
    them, and on a GPU one per simulation. With the loop over the simulations themselves,
    a core that the shared machine slowed kept its fixed share while the other sat idle (3-7 %
    of a launch), and a launch of up to 512 simulations ran on one core."""
    from taichi.lang import impl
    return max(n_sim, 2 * TAICHI_CPU_BLOCK * impl.current_cfg().cpu_max_num_threads)


def history_columns(n_storeys: int) -> list[str]:
    floors = range(1, max(n_storeys, 1) + 1)
    return (list(HISTORY) + [f"floor_disp_{i}" for i in floors]
            + [f"floor_acc_{i}" for i in floors])


def friction_family(systems: PackedSystems, sims: tuple, g: float) -> np.ndarray:
    """Each simulation's friction family (kernels/friction.py): FM3 rises where F_s < F_d,
    with the kernel's own products (F = mu m_t g), so that both sides agree to the bit."""
    building, model, mu_d, mu_s = sims[:4]
    F_N = systems.arrays[1][building] * g
    fm3 = model == FM3
    return np.where(fm3, np.where(mu_s * F_N < mu_d * F_N, RISING, DECAYING), COULOMB)


def _launch(systems: PackedSystems, records: PackedRecords, per_record: np.ndarray,
            fm3_split: np.ndarray, family: int, g: float, sims: tuple, slots: np.ndarray,
            hist: np.ndarray, hist_len: np.ndarray) -> np.ndarray:
    """One kernel launch (and its peak search) over simulations of one friction family:
    their rows of the outputs."""
    nd, nm = systems.n_dof, systems.n_dof + systems.isolator
    out = np.zeros((len(slots), len(OUTPUTS)))
    # segments whose peak inside is searched after the run (engine.refine_kernel); np.empty:
    # the kernel writes every row it reads back
    cand = np.empty((len(slots), CANDIDATES, candidate_width(nd, nm)))
    cand_len = np.zeros(len(slots), dtype=np.int32)
    simulate_kernel(nd, nm, systems.isolator, family, float(g), *systems.arrays,
                    records.acc, records.offset, records.length, records.dt, per_record, fm3_split,
                    *sims, slots, out, hist, hist_len, cand, cand_len, np.zeros(1, dtype=np.int32),
                    launch_workers(len(slots)))
    m_b, m_t, k_p, A, b, lam, V, W, beta, beta_g, cv, floor, K, C = systems.arrays
    building, model = sims[:2]
    refine_kernel(nd, nm, systems.isolator, m_t, k_p, A, b, lam, V, beta, beta_g, cv, floor,
                  building, model, cand, cand_len, out)
    return out


def run_batch(systems: "PhaseSystems | Sequence[PhaseSystems] | PackedSystems",
              records: PackedRecords, batch: Batch, *, g: float = 9.81,
              substeps: int | None = None, history: Sequence[int] = ()) -> BatchResult:
    """Run every simulation of the batch: one kernel launch per friction family (the Coulomb
    models, FM3's decaying law, FM3's rising law: kernels/friction.py).

    systems: one building, or several of one storey count and isolator (Batch.building
    indexes them). substeps: segments per record step for every record; None: substeps_for(dt).
    """
    ensure_taichi()
    if not isinstance(systems, PackedSystems):
        systems = PackedSystems.pack(systems)
    n_sim = len(batch)
    nd = systems.n_dof
    if batch.building is not None and len(batch) and not (
            0 <= batch.building.min() and batch.building.max() < len(systems)):
        raise ValueError(f"building indices must lie in [0, {len(systems)})")
    slots = np.full(n_sim, -1, dtype=np.int32)
    for slot, sim in enumerate(history):
        slots[sim] = slot
    per_record = (substeps_for(records.dt) if substeps is None
                  else np.full(len(records.dt), substeps, dtype=np.int32))
    fm3_split = substeps_for(records.dt / per_record, FM3_SLIP_SEGMENT)
    # rows: every segment end (an FM3 slip segment's too, not its halvings), one more per event; 2x the
    # segments is ample in practice, and a history that fills its rows is refused below
    logged = batch.record[list(history)]
    segments = (records.length[logged] - 1) * per_record[logged] * fm3_split[logged]
    cap = 2 * int(segments.max()) + 1 if len(history) else 1
    hist = np.zeros((max(len(history), 1), cap, 6 + 2 * nd))
    hist_len = np.zeros(max(len(history), 1), dtype=np.int32)
    out = np.zeros((n_sim, len(OUTPUTS)))
    sims = batch.arrays()
    # each friction family in a launch of its own (engine.py: the Coulomb models run faster
    # without FM3's code, and FM3's decaying law compiles faster without the rising law's)
    family = friction_family(systems, sims, g)
    for fam in (COULOMB, DECAYING, RISING):
        part = np.flatnonzero(family == fam)
        if len(part):
            out[part] = _launch(systems, records, per_record, fm3_split, fam, g,
                                tuple(a[part] for a in sims), slots[part], hist, hist_len)
    full = [sim for slot, sim in enumerate(history) if hist_len[slot] == cap]
    if full:
        raise RuntimeError(f"the history of simulation {full[0]} needs more than its {cap} rows")
    peaks = {name: out[:, c].copy() for c, name in enumerate(OUTPUTS)}
    for name in ("transitions", "reversals", "anomalies"):
        peaks[name] = peaks[name].astype(np.int64)
    if systems.n == 0:
        for name in ("top_disp_max", "top_acc_max", "drift_max"):
            peaks[name][:] = np.nan
    cols = history_columns(systems.n)
    histories = {sim: {c: hist[slot, :hist_len[slot], j].copy() for j, c in enumerate(cols)}
                 for slot, sim in enumerate(history)}
    if systems.n == 0:
        for h in histories.values():
            for c in [c for c in h if c.startswith("floor_")]:
                del h[c]
    return BatchResult(peaks, histories)
