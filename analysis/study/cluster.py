"""A study's chunks on a Dask cluster: `stickslip study --workers N` (a LocalCluster on this
machine, loopback only) or `--scheduler ADDRESS` / `--scheduler-file FILE` (a running one).

The client keeps the plan and writes the chunk files; a worker gets the buildings' phase
systems and the packed records once (scattered), then per chunk the Batch arrays of its plan
rows and the building of each (numpy), and sends back the peaks (numpy). The chunk files are those of an in-process run,
so --resume may continue with another backend.

Every worker runs this stickslip: those there at the start are asked before any chunk runs;
one that joins later checks the client's version against its own with each chunk, and a
mismatch ends the run (its chunks on disk kept, for --resume) instead of mixing two engines.

Taichi on a worker: ti.init and every launch on one thread of its own (the first launch must
run on the thread that called ti.init), with as many CPU threads as the worker has; Dask starts
its worker processes by spawn, never by fork, so nothing forks after ti.init.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import distributed
import numpy as np

from kernels.batch import Batch

from ..errors import InputError
from .run import ClusterLost, batch_of, launch

CONNECT_SECONDS = 5  # to reach the scheduler, and again for its first worker


@dataclass(frozen=True)
class Cluster:
    """Where the chunks run: a LocalCluster of `workers` processes, or a running scheduler."""
    workers: int | None = None
    scheduler: str | None = None       # tcp://HOST:PORT
    scheduler_file: str | None = None  # written by `dask scheduler --scheduler-file`

    def chunks(self, engine) -> "Chunks":
        return Chunks(self, engine)


@functools.cache  # an installation does not change under a running process
def stickslip_version() -> str:
    """The package version and a digest of the engine's source: two workers with the same
    digest compute the same peaks from the same rows."""
    try:
        version = metadata.version("stickslip")
    except metadata.PackageNotFoundError:
        version = "not installed"
    import kernels
    digest = hashlib.sha256()
    for path in sorted(Path(kernels.__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return f"{version} (engine {digest.hexdigest()[:12]})"


# --- the client ------------------------------------------------------------------------------

class Chunks:
    """The chunks of a run on the cluster, as they arrive; the cluster is connected (or made)
    when entered, checked before any chunk runs, and shut down (or left) on exit."""

    def __init__(self, cluster: Cluster, engine):
        self.cluster, self.engine = cluster, engine  # run._Launches: its inputs, its seconds
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> "Chunks":
        try:
            self.client = self._stack.enter_context(_client(self.cluster))
            self.version = _check_workers(self.client, self.address)
            self.client.register_plugin(TaichiCache(), name="stickslip-taichi-cache")
            self._shared = self.client.scatter((self.engine.systems, self.engine.packed),
                                               broadcast=True)
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()

    @property
    def address(self) -> str:
        return self.client.scheduler.address

    def workers(self) -> int:
        return len(self.client.nthreads())

    def frames(self, parts: list, keep=None):
        """Each part of the plan with its peaks, in the order the chunks arrive (keep: for
        the in-process launches; a chunk on the cluster arrives whole or not at all)."""
        futures = {self.client.submit(chunk_peaks, self._shared, *batch_of(rows), self.version,
                                      pure=False): rows
                   for rows in parts}
        try:
            for future in distributed.as_completed(futures):
                try:
                    peaks, seconds = future.result()
                except (OSError, distributed.client.FutureCancelledError) as exc:
                    raise ClusterLost(f"lost the Dask scheduler at {self.address} "
                                      f"({type(exc).__name__})") from None
                except OtherVersion as exc:
                    raise ClusterLost(str(exc)) from None
                self.engine.seconds += seconds
                yield self.engine.frame(futures[future], peaks)
        finally:
            self.client.cancel(list(futures))


@contextlib.contextmanager
def _client(cluster: Cluster):
    # the client's own log of a lost scheduler is a traceback; the study says it in one line
    logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
    if cluster.workers is not None:
        with _local(cluster.workers) as local, distributed.Client(local) as client:
            yield client
        return
    address = cluster.scheduler or _address_in(cluster.scheduler_file)
    try:
        client = distributed.Client(address, timeout=CONNECT_SECONDS)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"no Dask scheduler answers at {address} within {CONNECT_SECONDS} s "
                         f"({type(exc).__name__}); start one with `dask scheduler`, or check "
                         "the address", source="--scheduler") from None
    with client:
        yield client


def _local(workers: int) -> distributed.LocalCluster:
    """N single-threaded worker processes, every port on 127.0.0.1, no dashboard (the
    scheduler's HTTP server, for its health and metrics, on a free loopback port)."""
    return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    host="127.0.0.1", dashboard_address=None,
                                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                    silence_logs=logging.ERROR)


def _address_in(path: str) -> str:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))["address"]
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror}", source="--scheduler-file") from None
    except (ValueError, KeyError, TypeError):
        raise InputError(f"{path} is not a scheduler file (JSON with the scheduler's "
                         "address, written by `dask scheduler --scheduler-file FILE`)",
                         source="--scheduler-file") from None


def _check_workers(client: distributed.Client, address: str) -> str:
    """At least one worker, and every worker runs this stickslip: refused before any chunk.
    Returns this stickslip's version."""
    try:
        client.wait_for_workers(1, timeout=CONNECT_SECONDS)
    except TimeoutError:
        raise InputError(f"the scheduler at {address} has no worker after {CONNECT_SECONDS} s; "
                         f"start some with `dask worker {address}`", source="--scheduler") from None
    ours = stickslip_version()
    theirs = client.run(stickslip_version, on_error="return")
    for worker, version in sorted(theirs.items()):
        if isinstance(version, BaseException):
            raise InputError(f"worker {worker} cannot run stickslip ({version}); install "
                             f"stickslip {ours} on every worker",
                             source="--scheduler")
        if version != ours:
            raise InputError(f"worker {worker} runs stickslip {version}, this client "
                             f"{ours}; install the same version on every worker",
                             source="--scheduler")
    return ours


# --- on a worker -----------------------------------------------------------------------------

_taichi: ThreadPoolExecutor | None = None  # this worker process's Taichi thread
_taichi_lock = threading.Lock()


class OtherVersion(RuntimeError):
    """This worker runs another stickslip than the client that sent the chunk."""


def chunk_peaks(shared: tuple, batch: Batch, building: np.ndarray,
                version: str) -> tuple[dict, float]:
    """A chunk's peaks and the seconds of its launch, on the worker's Taichi thread; refused
    by a worker that runs another stickslip than the client's `version` (one that joined
    after the client checked the workers)."""
    if stickslip_version() != version:
        raise OtherVersion(f"worker {distributed.get_worker().address} joined running "
                           f"stickslip {stickslip_version()}, this client {version}; install "
                           "the same version on every worker")
    global _taichi
    with _taichi_lock:
        if _taichi is None:
            threads = distributed.get_worker().state.nthreads
            _taichi = ThreadPoolExecutor(1, thread_name_prefix="taichi")
            _taichi.submit(_init_taichi, threads).result()
    return _taichi.submit(_launch, shared, batch, building).result()


class TaichiCache(distributed.WorkerPlugin):
    """Taichi writes the kernels it compiled to its offline cache when it ends; a worker ends
    Taichi (on its thread) as it closes, so that the next worker loads them instead of
    compiling for a minute."""

    def teardown(self, worker) -> None:
        if _taichi is not None:
            from taichi.lang import impl
            _taichi.submit(impl.reset).result()


def _init_taichi(threads: int) -> None:
    from kernels.engine import ensure_taichi
    with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints "Starting on arch=..."
        ensure_taichi(threads=threads)


def _launch(shared: tuple, batch: Batch, building: np.ndarray) -> tuple[dict, float]:
    systems, packed = shared
    start = time.perf_counter()
    peaks = launch(systems, packed, batch, building).peaks
    return peaks, time.perf_counter() - start
