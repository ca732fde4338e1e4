"""`stickslip study` on a Dask cluster, on 127.0.0.1 only: a LocalCluster (--workers N) and a
scheduler with workers started here as subprocesses (`dask scheduler`, `dask worker`), as a
user starts them. The reference is the same study run in this process: every simulation is a
pure function of its plan row, so the results must be equal bit for bit, however the chunks
were spread, resumed or lost with a worker.

Every test ends within the ALARM seconds (the cluster's processes are stopped however it ends).
"""
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from analysis.cli import main
from analysis.study.cluster import Cluster
from analysis.study.config import load_study
from analysis.study.run import Progress, run_study

ROOT = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")
ALARM = 300  # s: a hung cluster fails the test instead of the suite (the first run on a
# machine compiles the kernel for single-threaded workers: about two minutes on 2 cores)

# 4 storeys (a compiled kernel), 3 s of El Centro, 36 simulations: chunks of 5 give 8 tasks
STUDY = """
name = "cluster"
[building]
preset = "paper-4story"
storey_height = 3.0
[records]
files = ["{record}"]
duration = 3.0
[intensity]
measure = "pga"
levels = [0.2, 0.8]
[friction]
samples = 6
seed = 5
mu_d = {{dist = "lognormal", median = 0.05, cov = 0.3, lower = 0.02}}
mu_ratio = {{dist = "uniform", low = 1.5, high = 2.5}}
v_s = {{dist = "normal", mean = 0.05, std = 0.01, lower = 0.02}}
"""
SIMS = 36


@pytest.fixture(autouse=True)
def alarm():
    def hung(*_):
        raise TimeoutError(f"the test ran past {ALARM} s")
    signal.signal(signal.SIGALRM, hung)
    signal.alarm(ALARM)
    yield
    signal.alarm(0)


@pytest.fixture(scope="module")
def study_file(tmp_path_factory, elcentro) -> Path:
    path = tmp_path_factory.mktemp("cluster") / "study.toml"
    path.write_text(textwrap.dedent(STUDY.format(record=elcentro)))
    return path


@pytest.fixture(scope="module")
def reference(study_file, tmp_path_factory) -> pd.DataFrame:
    """The study run in this process."""
    out = tmp_path_factory.mktemp("ref") / "out"
    run_study(load_study(study_file), out, chunk_size=7)
    return _results(out)


def _env(package_root: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(package_root)}


def _stop(processes: list) -> None:
    for p in processes:
        if p.poll() is None:
            p.terminate()  # a worker closes cleanly: Taichi writes its kernel cache
    for p in processes:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


# A Python without stickslip: this venv's editable install of it taken off the import path
NO_STICKSLIP = ("import sys; sys.meta_path = [f for f in sys.meta_path if 'editable' not in "
                "getattr(f, '__module__', '') + getattr(type(f), '__module__', '')]; ")


def _worker(address: str, package_root: Path | None = ROOT,
            taichi_cache: Path | None = None) -> subprocess.Popen:
    """One single-threaded worker without a nanny (its pid is the process that computes);
    package_root None: a worker without stickslip; taichi_cache: its own Taichi cache."""
    flags = [address, "--nthreads", "1", "--host", "127.0.0.1", "--no-nanny", "--no-dashboard"]
    command = [DASK, "worker", *flags] if package_root else [
        sys.executable, "-c", NO_STICKSLIP + f"sys.argv = ['dask-worker', *{flags!r}]; "
        "from distributed.cli.dask_worker import main; main()"]
    env = _env(package_root) if package_root else {
        k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if taichi_cache:
        env["TI_OFFLINE_CACHE_FILE_PATH"] = str(taichi_cache)
    return subprocess.Popen(command, env=env, cwd="/", stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


@contextlib.contextmanager
def _cluster(folder: Path, workers: list[Path]):
    """A scheduler on 127.0.0.1 and one worker per package root; its scheduler file."""
    file = folder / "scheduler.json"
    processes = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", file], env=_env(ROOT),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        while not file.exists():
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        processes += [_worker(address, root) for root in workers]
        _wait_for_workers(address, len(workers))
        yield file, address, processes
    finally:
        _stop(processes[::-1])


def _wait_for_workers(address: str, n: int) -> None:
    import distributed
    with distributed.Client(address, timeout=20) as client:
        client.wait_for_workers(n, timeout=60)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    with _cluster(tmp_path_factory.mktemp("scheduler"), [ROOT, ROOT]) as running:
        yield running


def _results(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "results.parquet")


def test_local_cluster_gives_the_in_process_results(tmp_path, study_file, reference, capsys):
    """--workers 2, chunks of 5 (the reference ran chunks of 7): the same results.parquet,
    and the progress bar says how many workers ran."""
    out = tmp_path / "out"
    assert main(["study", str(study_file), "--out", str(out), "--workers", "2",
                 "--chunk-size", "5"]) == 0
    assert _results(out).equals(reference)
    last = [line for line in capsys.readouterr().err.splitlines() if "simulations [" in line][-1]
    assert f"{SIMS}/{SIMS}" in last and " on 2 workers " in last, last


def test_running_scheduler_gives_the_in_process_results(tmp_path, study_file, reference,
                                                        scheduler):
    file, address, _ = scheduler
    for flag, value in (("--scheduler", address), ("--scheduler-file", str(file))):
        out = tmp_path / flag.strip("-")
        assert main(["study", str(study_file), "--out", str(out), flag, value,
                     "--chunk-size", "4"]) == 0
        assert _results(out).equals(reference), flag


def _stop_after(sims: int):
    def progress(p: Progress):
        if p.computed >= sims:
            raise KeyboardInterrupt
    return progress


def test_resume_continues_on_another_backend(tmp_path, study_file, reference, scheduler):
    """Stopped in this process, resumed on the cluster; stopped on the cluster, resumed in
    this process: the same chunk files, and the same results as one run."""
    study, (_, address, _) = load_study(study_file), scheduler
    on_cluster = Cluster(scheduler=address)
    for first, then in ((None, on_cluster), (on_cluster, None)):
        out = tmp_path / ("cluster-first" if first else "in-process-first")
        with pytest.raises(KeyboardInterrupt):
            run_study(study, out, chunk_size=6, progress=_stop_after(12), cluster=first)
        kept = len(list((out / "chunks").glob("rows-*.parquet")))
        assert 2 <= kept < SIMS // 6, kept
        resumed = run_study(study, out, chunk_size=6, resume=True, cluster=then)
        assert resumed.resumed == 6 * kept and resumed.computed == SIMS - 6 * kept
        assert _results(out).equals(reference)


def test_an_unreachable_scheduler_is_refused_within_10_s(tmp_path, study_file):
    with socket.socket() as s:  # a free port: nothing listens there once it is closed
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    # the same command refused at once (a missing study file) first: what starting it costs
    # on this machine now (2.7 s alone; the whole refusal took 11.2 s once beside the suite)
    started = time.perf_counter()
    start = subprocess.run([sys.executable, "-m", "analysis.cli", "study", str(tmp_path / "no.toml"),
                            "--out", str(tmp_path / "out")], env=_env(ROOT), capture_output=True,
                           text=True, timeout=30)
    startup = time.perf_counter() - started
    assert start.returncode == 2, start.stderr
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "analysis.cli", "study", str(study_file),
                           "--out", str(tmp_path / "out"), "--scheduler", address],
                          env=_env(ROOT), capture_output=True, text=True, timeout=30)
    took = time.perf_counter() - started - startup
    assert done.returncode == 2 and took < 7, (done.returncode, took, startup)
    assert len(done.stderr.strip().splitlines()) == 1 and address in done.stderr, done.stderr
    assert not (tmp_path / "out").exists()


def test_a_worker_killed_mid_study_costs_only_its_chunk(tmp_path, study_file, reference,
                                                       scheduler):
    """kill -9 of a worker holding a chunk when the first chunk arrives: its chunk runs again
    on the others and the results are those of one run. The victim starts with an empty
    Taichi cache, so it is still compiling its first chunk when the others' first arrives (a
    warm victim could have run out of chunks by then: CI once saw it hold none)."""
    import distributed
    _, address, _ = scheduler
    victim = _worker(address, taichi_cache=tmp_path / "empty-taichi-cache")
    try:
        _wait_for_workers(address, 3)
        with distributed.Client(address) as client:
            pid_of = client.run(os.getpid)
            worker = next(w for w, pid in pid_of.items() if pid == victim.pid)
            held = []

            def kill_on_first_chunk(p: Progress):
                if not held:
                    held.append(len(client.processing(worker)[worker]))
                    os.kill(victim.pid, signal.SIGKILL)
            run = run_study(load_study(study_file), tmp_path / "out", chunk_size=2,
                            progress=kill_on_first_chunk, cluster=Cluster(scheduler=address))
        assert held[0] >= 1, "the killed worker held no chunk: nothing was tested"
        assert run.computed == SIMS and _results(tmp_path / "out").equals(reference)
        assert victim.wait(timeout=10) == -signal.SIGKILL
    finally:
        _stop([victim])


def _another_version(tmp_path) -> Path:
    """A copy of the package whose engine source differs by one comment."""
    other = tmp_path / "other"
    for package in ("kernels", "analysis"):
        shutil.copytree(ROOT / package, other / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    engine = other / "kernels" / "engine.py"
    engine.write_text(engine.read_text() + "# another release\n")
    return other


@pytest.mark.parametrize("worker, fragments", [
    ("another version", ("runs stickslip 0.1.0 (engine ", "this client 0.1.0 (engine ")),
    ("no stickslip", ("cannot run stickslip (ModuleNotFoundError", "No module named 'analysis'",
                      "install stickslip 0.1.0 (engine ")),
])
def test_a_worker_without_this_stickslip_is_refused_before_any_chunk(tmp_path, study_file,
                                                                     capsys, worker, fragments):
    """Refused at the start, naming the worker and the version it needs (and its own); the
    folder is not claimed."""
    root = _another_version(tmp_path) if worker == "another version" else None
    with _cluster(tmp_path, [root]) as (_, address, _):
        with pytest.raises(SystemExit) as refused:
            main(["study", str(study_file), "--out", str(tmp_path / "out"), "--scheduler",
                  address])
    assert refused.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(f in err for f in fragments), err
    assert not (tmp_path / "out").exists()


def _ended(study_file: Path, out: Path, address: str, capsys) -> str:
    """The study on the scheduler in chunks of 2, ended mid-run: exit 1 and one line, which
    counts the chunks on disk (fewer than half of them)."""
    with pytest.raises(SystemExit) as ended:
        main(["study", str(study_file), "--out", str(out), "--scheduler", address,
              "--chunk-size", "2"])
    assert ended.value.code == 1
    err = [line for line in capsys.readouterr().err.splitlines() if "simulations [" not in line]
    on_disk = len(list((out / "chunks").glob("rows-*.parquet")))
    assert len(err) == 1 and f"{2 * on_disk} of {SIMS} simulations are on disk" in err[0], err
    assert on_disk < SIMS // 2
    return err[0]


def test_a_worker_of_another_version_joining_late_ends_the_run(tmp_path, study_file, reference,
                                                               capsys, monkeypatch):
    """When the first chunk is on disk a worker of another stickslip joins and the checked
    worker retires (its data moved to the other): the chunks left go to the late worker, it
    refuses the first, and the run ends with exit 1 and one line naming both versions;
    --resume (here in this process) finishes the same study."""
    import distributed
    from analysis.study import cli as study_cli
    out, show, late = tmp_path / "out", study_cli.ProgressBar.__call__, []
    with _cluster(tmp_path, [ROOT]) as (_, address, processes):
        def join_late(bar, p):
            show(bar, p)
            if not late:  # the checked worker paused while the late one starts: chunks left
                processes[1].send_signal(signal.SIGSTOP)
                late.append(_worker(address, _another_version(tmp_path)))
                processes.append(late[0])
                _wait_for_workers(address, 2)
                processes[1].send_signal(signal.SIGCONT)
                with distributed.Client(address, timeout=20) as client:
                    checked = [w for w, pid in client.run(os.getpid, on_error="return").items()
                               if pid == processes[1].pid]
                    client.retire_workers(checked)
        monkeypatch.setattr(study_cli.ProgressBar, "__call__", join_late)
        err = _ended(study_file, out, address, capsys)
    assert "joined running stickslip 0.1.0 (engine " in err and "this client 0.1.0 (engine " in err
    monkeypatch.undo()
    assert main(["study", str(study_file), "--out", str(out), "--resume"]) == 0
    assert _results(out).equals(reference)


def test_a_lost_scheduler_ends_the_run_keeping_its_chunks(tmp_path, study_file, reference,
                                                          capsys, monkeypatch):
    """kill -9 of the scheduler when the first chunk is on disk: exit 1 with one line, the
    chunks on disk kept, and --resume (here in this process) finishes the same study."""
    from analysis.study import cli as study_cli
    out, show = tmp_path / "out", study_cli.ProgressBar.__call__
    with _cluster(tmp_path, [ROOT]) as (_, address, processes):
        def kill_scheduler(bar, p):
            show(bar, p)
            if processes[0].poll() is None:
                processes[0].kill()
        monkeypatch.setattr(study_cli.ProgressBar, "__call__", kill_scheduler)
        err = _ended(study_file, out, address, capsys)
    assert f"lost the Dask scheduler at {address}" in err
    monkeypatch.undo()
    assert main(["study", str(study_file), "--out", str(out), "--resume"]) == 0
    assert _results(out).equals(reference)


@pytest.mark.parametrize("text, fragment", [
    (None, "No such file or directory"),
    ("tcp://127.0.0.1:8786", "is not a scheduler file (JSON with the scheduler's address"),
    ('{"id": "Scheduler-1"}', "is not a scheduler file (JSON with the scheduler's address"),
])
def test_a_scheduler_file_without_an_address_is_refused(tmp_path, study_file, capsys, text,
                                                        fragment):
    file = tmp_path / "scheduler.json"
    if text is not None:
        file.write_text(text)
    with pytest.raises(SystemExit) as refused:
        main(["study", str(study_file), "--out", str(tmp_path / "out"), "--scheduler-file",
              str(file)])
    err = capsys.readouterr().err.strip()
    assert refused.value.code == 2 and len(err.splitlines()) == 1, err
    assert f"--scheduler-file: {file}" in err and fragment in err, err
    assert not (tmp_path / "out").exists()


def test_a_report_takes_no_cluster(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(["study", "report", str(tmp_path), "--workers", "2"])
    err = capsys.readouterr().err.strip()
    assert refused.value.code == 2 and "a report simulates nothing" in err, err
