"""Mutation testing (`make mutate`, not part of `make test`): does the suite fail when the
physics is wrong?

Two parts, both run in a temporary copy of the project (the work tree is never touched):

1. cosmic-ray over the physics-bearing functions of analysis/ (TARGETS: the functions and
   constants of each file, and the tests that cover that file). Validators and messages are
   left out: their tests check refusals, not numbers. Operators that make no sense on this
   code (bit and shift operators, floor division, modulo, identity and membership swaps,
   exception and decorator removal, variable insertion) are filtered out.
2. A short hand list of kernel mutants (KERNEL_MUTANTS), each a one-line change applied to
   the copy and run against the rigid-block and one-storey tests: every kernel change costs
   a Taichi compile (about 13 s for one storey), so the list is short and each mutant is a
   plausible bug. Their compiled kernels go to a temporary Taichi cache, not ~/.cache/taichi.

    python tests/mutation/run.py                 # everything (hours on 2 cores)
    python tests/mutation/run.py --only sampling,kernels
    python tests/mutation/run.py --only fragility --sample 60   # 60 mutants drawn at random
    python tests/mutation/run.py --list          # the targets and mutants, nothing run

The report (every survivor with its file, line and operator) is printed and written to
reports/mutation/report.txt. A survivor is either killed by a new test or listed in the
README (Tests and benchmark) with the reason it is equivalent.
"""
from __future__ import annotations

import argparse
import ast
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYTEST = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider"]


@dataclass(frozen=True)
class Target:
    name: str
    module: str                 # path below the project root
    names: tuple[str, ...]      # functions, classes, methods (Class.method) or constants
    tests: tuple[str, ...]      # pytest arguments: the tests that cover the module


TARGETS = (
    Target("records", "analysis/motions/records.py",
           ("_TO_SI", "Record.duration", "Record.time", "Record.pga", "Record.scaled",
            "Record.trimmed", "read_record", "_resolve_dt", "_resolve_units"),
           ("tests/test_records.py", "tests/test_record_layouts.py",
            "tests/test_physics_references.py")),
    Target("columns", "analysis/motions/formats/columns.py",
           ("_after_npts_dt", "_time_step", "_dt_in", "units_in"),
           ("tests/test_records.py", "tests/test_record_layouts.py",
            "tests/test_physics_references.py")),
    Target("fixed", "analysis/motions/formats/fixed.py",
           ("read_cesmd", "read_cosmos", "read_smc", "read_knet", "read_geonet"),
           ("tests/test_records.py", "tests/test_record_layouts.py")),
    Target("intensity", "analysis/motions/intensity.py",
           ("pga", "pgv", "sa", "arias", "arias_time", "measure", "scale_factor", "_velocity",
            "_cumulative_arias", "_oscillator_displacement", "_filtered"),
           ("tests/test_intensity.py", "tests/test_stochastic.py", "tests/test_study_values.py")),
    Target("sampling", "analysis/study/sampling.py",
           ("Distribution._scipy", "Distribution._mass", "Distribution.ppf",
            "Distribution.support", "Distribution.median", "sample"),
           ("tests/test_sampling.py", "tests/test_physics_references.py")),
    Target("fragility", "analysis/study/fragility.py",
           ("curve", "exceedance", "_no_mle", "_fit", "_start", "_negative_log_likelihood",
            "_wilson", "cell_counts", "stripe_counts", "fit_table", "fits_table", "fit_replicates",
            "_fit_with_bootstrap", "_jackknife_groups",
            "_fits", "bca_interval", "EXTRAPOLATION"),
           ("tests/test_fragility.py", "tests/test_study_values.py",
            "tests/test_physics_references.py")),
    Target("aggregate", "analysis/study/aggregate.py",
           ("distribution", "_table", "summary", "paired_ratios", "ratios", "_Pairs.of",
            "_Pairs.peaks", "_Pairs.ratios", "_ratio_stats", "exceedance_counts", "sensitivity"),
           ("tests/test_study_values.py",)),
    Target("stochastic", "analysis/motions/stochastic.py",
           ("RezaeianDK.alpha", "RezaeianDK.envelope", "RezaeianDK.filter_frequency",
            "RezaeianDK._memory", "generate", "_unit_variance_noise", "_impulse_response",
            "_high_pass", "_spread"),
           ("tests/test_stochastic.py", "tests/test_physics_references.py")),
)

EXCLUDED_OPERATORS = (
    r".*(BitOr|BitAnd|BitXor|LShift|RShift|FloorDiv|Mod|MatMult).*",
    r".*_(Is|IsNot|In|NotIn)(_|$).*",
    r"core/(ExceptionReplacer|RemoveDecorator|VariableInserter|VariableReplacer)",
)

KERNEL_TESTS = ("tests/test_physics_references.py::"
                "test_fm3_rigid_block_slides_as_the_stribeck_law_integrates",
                "tests/test_engine.py::"
                "test_rigid_block_breaks_away_when_a_ramp_reaches_mu_g_and_slides_as_a_cubic",
                "tests/test_engine.py::"
                "test_rigid_block_under_a_sinusoid_sticks_and_slips_at_the_closed_form_times",
                "tests/test_engine.py::"
                "test_fixed_base_sdof_under_a_step_peaks_at_twice_the_static_response",
                "tests/test_engine.py::"
                "test_an_events_taylor_step_equals_the_closed_form_propagation",
                "tests/test_pendulum.py::"
                "test_engine_creeps_from_a_slow_breakaway_under_a_rising_law[flat-N=0]",
                "tests/test_engine.py::"
                "test_a_holding_force_that_dips_inside_a_segment_breaks_away_at_its_first_crossing",
                "tests/test_engine.py::"
                "test_above_the_calm_speed_no_slip_segment_is_stiff_and_just_above_it_nearly_is",
                "tests/test_engine.py::"
                "test_fm3_energy_balance_takes_each_slip_segments_own_friction_rate",
                "tests/test_engine.py::"
                "test_fm3_friction_at_each_slip_segments_end_is_the_stribeck_law_of_the_speed_there",
                "tests/test_engine.py::test_fm3_halts_where_the_reference_solver_halts",
                "tests/test_engine.py::"
                "test_a_graze_inside_a_segment_is_an_event_where_the_reference_solver_has_one",
                "tests/test_engine.py::"
                "test_under_a_rising_law_a_graze_in_stick_is_a_breakaway_where_the_reference_solver_has_one",
                "tests/test_engine.py::"
                "test_a_creep_after_a_slow_breakaway_under_a_rising_law_runs_without_anomalies",
                "tests/test_engine.py::"
                "test_the_peak_margin_covers_the_interpolants_error_at_every_segment_length",
                "tests/test_engine.py::test_short_slip_segments_keep_no_rows_that_cannot_raise_a_peak")

# (file, the line as it is, the line as mutated, the bug it stands for)
KERNEL_MUTANTS = (
    ("kernels/friction.py", "    if delta != 1.0:", "    if delta == -1.0:",
     "FM3's Stribeck exponent ignored (|v/v_s|^delta taken as |v/v_s|)"),
    ("kernels/friction.py", "        F_s = mu_d * F_N", "        F_s = mu_s * F_N",
     "FM1 breaks away at mu_s instead of mu_d"),
    ("kernels/friction.py", "    return d * (F_d + decay), ", "    return d * (F_d - decay), ",
     "Stribeck decay added with the wrong sign"),
    ("kernels/friction.py", "    decay = (F_s - F_d) * ti.exp(-zd)", "    decay = (F_s - F_d) * ti.exp(-2.0 * zd)",
     "Stribeck decay twice as fast"),
    ("kernels/friction.py", "    F = d * F_d\n", "    F = d * F_s\n",
     "FM2 slides at mu_s instead of mu_d"),
    ("kernels/stribeck.py", "NEWTON_ITERATIONS = 12", "NEWTON_ITERATIONS = 1",
     "the collocation's Newton solve stopped after one step"),
    ("kernels/stribeck.py", "2.0 * (F0 - 2.0 * F_mid + F_end) * (inv_tau * inv_tau)",
     "2.0 * (F0 - 2.0 * F_mid - F_end) * (inv_tau * inv_tau)", "the quadratic friction ramp's curvature wrong"),
    ("kernels/stribeck.py", "            R_mid = F_mid - law_mid\n",
     "            R_mid = F_mid - law_mid\n            if d * v_mid <= 0.0 or d * v_end <= 0.0:\n"
     "                break\n", "FM3's halt decided on the collocation's first iterate whose speed turned"),
    ("kernels/engine.py", "GRAZE_VARIATION = 0.05", "GRAZE_VARIATION = 0.0",
     "a graze's band without the signal's variation over the segment"),
    ("kernels/engine.py", "    if ((search or dsig0 * dsig1 < 0.0)",
     "    if ((dsig0 * dsig1 < 0.0)",
     "a graze looked for only where the signal's rates at a segment's ends differ in sign (no dip and rise)"),
    ("kernels/engine.py", "GRAZE_STEPS = 8", "GRAZE_STEPS = 1",
     "a graze decided by the true state at the interpolant's extremum, without the search"),
    ("kernels/stribeck.py", "    return known, 0.5 * d * k * dv * dv / vs",
     "    return known, -0.5 * d * k * dv * dv / vs",
     "the collocation's last correction, the residual its step leaves, with the wrong sign"),
    ("kernels/stribeck.py", "LOG_FORM_RATIO = 0.5", "LOG_FORM_RATIO = 0.0",
     "the rising law's Newton step in the log speed however far the affine speed is below the law's"),
    ("kernels/engine.py", "    return ti.static(family != RISING) or phase == STICK",
     "    return ti.static(family != RISING)",
     "a rising law's stick grazes decided by the interpolant's extremum alone"),
    ("kernels/phases.py", "        g = d * q - F_s", "        g = d * q - 0.5 * F_s",
     "breakaway at half the breakaway force"),
    ("kernels/phases.py", "        x1[n + i] = x[n + i] + eps * acc[i] + h2 * jk[i]",
     "        x1[n + i] = x[n + i] + eps * acc[i]", "an event's Taylor step without the floors' jerk"),
    ("kernels/phases.py", "        jk[i] = acc_c[i, 2 * n] * du", "        jk[i] = 0.0 * du",
     "the floors' jerk without the rate of their input"),
    ("kernels/engine.py", "                        if raise_peaks(n, peak, q0, dq0, q1, dq1, h):",
     "                        if raise_peaks(n, peak, q0, dq0, q1, dq1, h) and h < 0.0:",
     "the plain segments' loop ignoring a peak inside its segments"),
    ("kernels/engine.py", "                            tick = -1\n", "                            tick = tick\n",
     "an FM3 slip that starts after an event inside a segment taken as on the slip grid"),
    ("kernels/engine.py", "            if cannot_raise(cand[i, e, 1], out[i, col], cand[i, e, 3]):",
     "            if not cannot_raise(cand[i, e, 1], out[i, col], cand[i, e, 3]):",
     "the peak search skipping the rows that may raise a peak"),
    ("kernels/engine.py", "    return ti.min(ti.max(PEAK_MARGIN * r2 * r2, PEAK_MARGIN_FLOOR), 0.5)",
     "    return ti.min(ti.max(PEAK_MARGIN * r2 * r2 * ti.sqrt(r2), PEAK_MARGIN_FLOOR), 0.5)",
     "a kept segment's peak margin shrinking as its length's fifth power, below the interpolant's error"),
    ("kernels/engine.py", "    return ti.min(ti.max(PEAK_MARGIN * r2 * r2, PEAK_MARGIN_FLOOR), 0.5)",
     "    return PEAK_MARGIN",
     "the peak margin of a 0.02 s segment at every length (short segments fill the rows)"),
    ("kernels/engine.py", "sig0, dsig0 = sig1, dsig1 + m_b * (sa_sig - sa)", "sig0, dsig0 = sig1, dsig1",
     "a plain segment's start taking the last one's holding-force rate without the ground's new slope"),
    ("kernels/engine.py", "            F0, dF0 = stribeck_force(d, v_start, F_d, F_s, vs, dl)",
     "            F0, dF0 = stribeck_force(d, v_end, F_d, F_s, vs, dl)",
     "an FM3 slip segment's halvings taking the law's slope at the end speed for the start's"),
    ("kernels/engine.py", "                                dP0[2] = s1 * vb + F * ab0",
     "                                dP0[2] = dP0[2]",
     "an FM3 slip segment's energy quadrature taking the last segment's friction-power rate"),
)


def copy_project(into: Path) -> Path:
    """The project's sources and tests, without the venv, reports and caches."""
    shutil.copytree(ROOT, into, ignore=shutil.ignore_patterns(
        ".venv", ".git", "reports", "__pycache__", "*.egg-info", "build", "mutants"))
    return into


def line_ranges(path: Path, names: tuple[str, ...]) -> list[str]:
    """'first-last' line ranges of the named functions, methods and constants of a module."""
    found = {}
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            found[node.name] = node
            if isinstance(node, ast.ClassDef):
                for item in node.body:
                    if isinstance(item, ast.FunctionDef):
                        found[f"{node.name}.{item.name}"] = item
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for target in getattr(node, "targets", [getattr(node, "target", None)]):
                if isinstance(target, ast.Name):
                    found[target.id] = node
    missing = [n for n in names if n not in found]
    if missing:
        raise SystemExit(f"{path}: no {', '.join(missing)} (update TARGETS in {__file__})")
    return [f"{found[n].lineno}-{found[n].end_lineno}" for n in names]


def config(target: Target, copy: Path, timeout: float) -> str:
    module = target.module
    lines = ", ".join(f'"{r}"' for r in line_ranges(copy / module, target.names))
    excluded = ", ".join(json.dumps(e) for e in EXCLUDED_OPERATORS)
    command = " ".join(PYTEST + list(target.tests))
    return (f'[cosmic-ray]\nmodule-path = "{module}"\ntimeout = {timeout}\n'
            f"excluded-modules = []\ntest-command = {json.dumps(command)}\n\n"
            f'[cosmic-ray.distributor]\nname = "local"\n\n'
            f"[cosmic-ray.filters.operators-filter]\nexclude-operators = [{excluded}]\n\n"
            f'[cosmic-ray.filters.line-filter]\nlines = {{ "{module}" = [{lines}] }}\n')


def tool(name: str) -> str:
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise SystemExit(f"{name} is not installed: pip install -e '.[mutate]' (make mutate does)")
    return str(path)


def keep_sample(session: Path, n: int, seed: int = 0) -> None:
    """Skip all but n of the pending mutants, drawn at random (a quicker, unbiased estimate
    of the kill rate), the way cosmic-ray's own filters skip them."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult
    with use_db(str(session), WorkDB.Mode.open) as db:
        pending = sorted(item.job_id for item in db.pending_work_items)
        keep = set(random.Random(seed).sample(pending, min(n, len(pending))))
        db.set_multiple_results([j for j in pending if j not in keep], WorkResult(
            output="not in the sample", worker_outcome=WorkerOutcome.SKIPPED))


def run_target(target: Target, copy: Path, env: dict, timeout: float,
               sample: int | None) -> dict:
    """Run cosmic-ray on one target; returns counts and the survivors."""
    cfg, session = copy / f"mutate-{target.name}.toml", copy / f"mutate-{target.name}.sqlite"
    cfg.write_text(config(target, copy, timeout))
    for command in ([tool("cosmic-ray"), "init", str(cfg), str(session)],
                    [tool("cr-filter-operators"), str(session), str(cfg)],
                    [tool("cr-filter-lines"), "--config", str(cfg), str(session)]):
        subprocess.run(command, cwd=copy, env=env, check=True, stdout=subprocess.DEVNULL)
    if sample is not None:
        keep_sample(session, sample)
    subprocess.run([tool("cosmic-ray"), "exec", str(cfg), str(session)], cwd=copy, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    dump = subprocess.run([tool("cosmic-ray"), "dump", str(session)], cwd=copy, env=env,
                          check=True, capture_output=True, text=True).stdout
    counts, survivors = {"tried": 0, "killed": 0, "survived": 0, "incompetent": 0}, []
    for line in dump.splitlines():
        item, result = json.loads(line)
        if result is None or result.get("worker_outcome") == "skipped":
            continue
        counts["tried"] += 1
        outcome = result["test_outcome"] if result["worker_outcome"] == "normal" else "incompetent"
        if result["worker_outcome"] == "timeout":
            outcome = "killed"  # a mutant that hangs the tests is caught by their timeout
        counts[outcome if outcome in counts else "incompetent"] += 1
        if outcome == "survived":
            m = item["mutations"][0]
            changed = [d[1:].strip() for d in (result.get("diff") or "").splitlines()
                       if d[:1] in "-+" and d[:3] not in ("---", "+++")]
            survivors.append(f"{m['module_path']}:{m['start_pos'][0]} {m['operator_name']}: "
                             + " -> ".join(changed))
    return {**counts, "survivors": survivors}


def run_kernel_mutants(copy: Path, env: dict) -> dict:
    env = {**env, "TI_OFFLINE_CACHE_FILE_PATH": str(copy / ".taichi-cache")}
    counts, survivors = {"tried": 0, "killed": 0, "survived": 0}, []
    for path, old, new, bug in KERNEL_MUTANTS:
        file = copy / path
        original = file.read_text()
        if original.count(old) != 1:
            raise SystemExit(f"{path}: {old!r} is not there once (update KERNEL_MUTANTS)")
        file.write_text(original.replace(old, new))
        try:
            done = subprocess.run(PYTEST + list(KERNEL_TESTS), cwd=copy, env=env,
                                  capture_output=True, text=True)
        finally:
            file.write_text(original)
        counts["tried"] += 1
        killed = done.returncode == 1  # tests failed; 0: all passed; others: broken run
        if done.returncode not in (0, 1):
            raise SystemExit(f"kernel mutant {bug!r}: pytest exited {done.returncode}:\n"
                             f"{done.stdout[-2000:]}{done.stderr[-2000:]}")
        counts["killed" if killed else "survived"] += 1
        print(f"  kernel mutant {'killed' if killed else 'SURVIVED'}: {bug} ({path})", flush=True)
        if not killed:
            survivors.append(f"{path}: {bug}")
    return {**counts, "survivors": survivors}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", help="comma-separated targets: "
                        + ", ".join([t.name for t in TARGETS] + ["kernels"]))
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds a mutant's tests may take (default 300)")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="run N mutants of each target drawn at random (default: all)")
    parser.add_argument("--list", action="store_true", help="list targets and mutants only")
    args = parser.parse_args(argv)
    known = [t.name for t in TARGETS] + ["kernels"]
    chosen = args.only.split(",") if args.only else known
    unknown = [c for c in chosen if c not in known]
    if unknown:
        parser.error(f"--only: unknown {', '.join(unknown)} (known: {', '.join(known)})")
    if args.list:
        for t in TARGETS:
            print(f"{t.name}: {t.module}: {', '.join(t.names)}\n  tests: {' '.join(t.tests)}")
        for path, _, _, bug in KERNEL_MUTANTS:
            print(f"kernels: {path}: {bug}")
        return 0
    report = []
    with tempfile.TemporaryDirectory(prefix="stickslip-mutate-") as tmp:
        copy = copy_project(Path(tmp) / "project")
        env = {**os.environ, "PYTHONPATH": str(copy)}
        for name in chosen:
            start = time.perf_counter()
            print(f"{name}: running", flush=True)
            if name == "kernels":
                result = run_kernel_mutants(copy, env)
            else:
                result = run_target(next(t for t in TARGETS if t.name == name), copy, env,
                                    args.timeout, args.sample)
            line = (f"{name}: {result['tried']} mutants, {result['killed']} killed, "
                    f"{result['survived']} survived"
                    + (f", {result['incompetent']} incompetent" if result.get("incompetent") else "")
                    + f" ({time.perf_counter() - start:.0f} s)")
            print(line, flush=True)
            report += [line] + [f"  survivor {s}" for s in result["survivors"]]
    out = ROOT / "reports" / "mutation" / "report.txt"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(report) + "\n")
    print("\n".join(line for line in report if line.startswith("  survivor")))
    print(f"report -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
