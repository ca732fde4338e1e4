"""`stickslip bench --against DIR`: this build's engine and the engine of another checkout
(DIR, say a `git worktree` of an older commit) on the same cases, launch by launch in one
process. On a shared machine a rate drifts from one launch to the next (the same 2 000 cases
ran 5 338 to 9 706 sims/s in consecutive launches: README, Engine), so a change is measured
as the ratio of launches run side by side, not as two rates taken apart."""
from __future__ import annotations

import importlib
import importlib.util
import itertools
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path
from types import ModuleType
from typing import Callable

import numpy as np

import kernels.batch
import kernels.modal

from .buildings import G, Building
from .errors import InputError
from .runs import CHECKED_PEAKS, bench_cases, engine_batch, simulate

ROUNDS = 6  # launches of each engine by default, in the order ABBA AB...
_LOADED = itertools.count()  # checkouts loaded in this process: each its own package name


@dataclass(frozen=True)
class Engine:
    """An engine's `kernels.batch` and `kernels.modal`: this build's, or a checkout's."""
    where: str
    batch: ModuleType
    modal: ModuleType

    def launch(self, building: Building, acc: np.ndarray, dt: float,
               sims: kernels.batch.Batch) -> Callable[[], dict]:
        """A launch of the simulations, ready to be timed: each call runs them on this
        engine, from its own modal decomposition of the building, and gives the peaks."""
        systems = self.modal.phase_systems(building.M_f, building.K_f, building.C_f,
                                           building.base_mass, building.restoring_stiffness)
        records = self.batch.PackedRecords.pack([(acc, dt)])
        own = self.batch.Batch(**{f.name: getattr(sims, f.name) for f in fields(sims)})
        return lambda: self.batch.run_batch(systems, records, own, g=G).peaks


THIS = Engine("this build", kernels.batch, kernels.modal)


def load_engine(root) -> Engine:
    """The engine of the checkout at root: its kernels/ imported as a package of its own,
    beside this build's (Taichi is started once, by this build)."""
    root = Path(root)
    init = root / "kernels" / "__init__.py"
    if not init.is_file():
        raise InputError(f"{root} has no kernels/ package: give a checkout of stickslip, "
                         "e.g. from `git worktree add DIR COMMIT`", source="--against")
    name = f"stickslip_against_{next(_LOADED)}"
    spec = importlib.util.spec_from_file_location(name, init,
                                                  submodule_search_locations=[str(init.parent)])
    package = importlib.util.module_from_spec(spec)
    sys.modules[name] = package
    try:
        spec.loader.exec_module(package)
        batch, modal = (importlib.import_module(f"{name}.{m}") for m in ("batch", "modal"))
        for module, attr in ((batch, "run_batch"), (batch, "PackedRecords"), (batch, "Batch"),
                             (modal, "phase_systems")):
            getattr(module, attr)
    except (ImportError, AttributeError, SyntaxError) as exc:
        raise InputError(f"{root}/kernels is not an engine this bench can run ({exc})",
                         source="--against") from None
    return Engine(str(root), batch, modal)


def compare(model: str, other: Engine, *, n: int, rounds: int, record: str, seed: int) -> dict:
    """This build against `other` on the bench's n cases of one model: each engine's median
    rate over `rounds` launches, alternating, the median and quartiles of the rounds' ratios
    (this build over other), and how far apart their results are (the largest relative
    difference of the four peaks, and of the transitions' counts summed)."""
    cases = bench_cases(model, n, record, np.random.default_rng(seed))
    first = simulate(cases[:1])  # the building and record, loaded as the bench loads them
    building, rec = first.buildings[0], first.records[0]
    sims = engine_batch(cases, [0] * n)
    try:
        launches = [engine.launch(building, rec.acc, rec.dt, sims) for engine in (THIS, other)]
        peaks = [launch() for launch in launches]  # each compiles (or loads) its kernels
    except (TypeError, ValueError) as exc:
        raise InputError(f"{other.where}/kernels does not run this bench's batch ({exc})",
                         source="--against") from None
    missing = [k for k in (*CHECKED_PEAKS, "transitions") if k not in peaks[1]]
    if missing:
        raise InputError(f"{other.where}/kernels gives no {', '.join(missing)}",
                         source="--against")
    rates = [[], []]
    for r in range(rounds):
        for e in ((0, 1) if r % 2 == 0 else (1, 0)):
            start = time.perf_counter()
            launches[e]()
            rates[e].append(n / (time.perf_counter() - start))
    ratio = np.array(rates[0]) / np.array(rates[1])
    q1, q3 = np.percentile(ratio, [25, 75])
    return {"model": model, "n": n, "rounds": rounds, "sims_per_s": float(np.median(rates[0])),
            "against_sims_per_s": float(np.median(rates[1])), "ratio": float(np.median(ratio)),
            "ratio_q1": float(q1), "ratio_q3": float(q3), **apart(*peaks),
            "against": other.where, "record": rec.name, "seed": seed}


def apart(ours: dict, theirs: dict) -> dict:
    """How far two engines' results are: the largest relative difference of the four peaks,
    and the differences of the transitions' counts, summed."""
    peak = max(float(np.max(np.abs(ours[k] - theirs[k]) / np.maximum(np.abs(theirs[k]), 1e-300)))
               for k in CHECKED_PEAKS)
    return {"peak_rel_diff": peak,
            "transitions_diff": int(np.abs(ours["transitions"] - theirs["transitions"]).sum())}
