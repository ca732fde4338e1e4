"""A finished study run with synthetic results, as large as asked, for `stickslip study report`
at scale (not part of `make test`): the demo study (examples/demo.toml) with `--samples`
friction samples per record and level, its results.parquet written a record at a time.

    python tests/scale/synthetic_study.py DIR                # 9 470 samples: 10 000 320 rows
    python tests/scale/synthetic_study.py DIR --samples 100
    stickslip study report DIR

The rows have every column of a real run and plausible values (not the engine's): per record,
level and friction sample, FM1's peaks lognormal about a median that grows with the level, some
bases stuck (zero) at the light levels, FM2 and FM3 a little above FM1 in the same pair. The
plan's order is a real run's (record, level, sample, model). study.json holds the study and no
plan fingerprint, so that `stickslip study --resume` refuses the folder.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from analysis.study import family  # noqa: E402
from analysis.study.config import describe, load_records, parse_study, plan  # noqa: E402

DEMO = ROOT / "examples" / "demo.toml"
RECORDS = 44                      # the FEMA P695 far-field set's components
MODELS = ("FM1", "FM2", "FM3")
ABOVE_FM1 = {"FM1": 1.0, "FM2": 1.08, "FM3": 1.25}  # median ratios, about the demo's


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", type=Path, help="a new or empty folder")
    p.add_argument("--samples", type=int, default=9470,
                   help="friction samples per record and level (default %(default)s: "
                        "44 x 8 x 9470 x 3 = 10 000 320 rows)")
    args = p.parse_args(argv)
    if args.folder.exists() and any(args.folder.iterdir()):
        p.error(f"{args.folder} is not empty")
    args.folder.mkdir(parents=True, exist_ok=True)
    text = re.sub(r"(?m)^samples = \d+", f"samples = {args.samples}", DEMO.read_text())
    study = parse_study(text, DEMO)
    rows = write_results(args.folder / "results.parquet", study)
    manifest = {"study": describe(study), "fingerprint": study.fingerprint,
                "config": {"path": str(DEMO), "text": text}, "simulations": rows,
                "synthetic": "tests/scale/synthetic_study.py: not the engine's results"}
    (args.folder / "study.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"{rows:,} synthetic rows -> {args.folder / 'results.parquet'}")
    return 0


def write_results(path: Path, study) -> int:
    levels = np.asarray(study.intensity.levels)
    samples, seed = study.friction.samples, study.friction.seed
    building = _building(study)
    writer, at = None, 0
    for record in range(RECORDS):
        frame = _record_rows(record, levels, samples, np.random.default_rng([seed, record]),
                             building)
        frame.insert(0, "sim", np.arange(at, at + len(frame)))
        at += len(frame)
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if writer is None:
            writer = pq.ParquetWriter(path, table.schema)
        writer.write_table(table)
    writer.close()
    return at


def _building(study) -> pd.DataFrame:
    """The building's columns of a plan row (the demo's one building), as the plan has them:
    from the plan of the study with one friction sample."""
    one = replace(study, friction=replace(study.friction, samples=1))
    return plan(one, load_records(one))[list(family.COLUMNS)].iloc[:1]


def _record_rows(record: int, levels: np.ndarray, samples: int, rng,
                 building: pd.DataFrame) -> pd.DataFrame:
    """The rows of one record: every level, sample and model, in a run's order."""
    n_l, n_m = len(levels), len(MODELS)
    l, s, m = (a.ravel() for a in np.indices((n_l, samples, n_m)))
    pair = l * samples + s                      # the models of one sample share its draws
    level = levels[l]
    mu_d = np.clip(0.05 * rng.lognormal(0.0, 0.25, n_l * samples), 0.02, 0.12)[pair]
    mu_ratio = rng.uniform(1.5, 2.5, n_l * samples)[pair]
    model = np.asarray(MODELS)[m]
    pga = 0.3 + 0.1 * (record % 5)              # g, the record's own
    # FM1's base displacement in the pair, and each model's above it
    base = 0.1 * (level / 0.4) ** 1.5 * (0.05 / mu_d) * rng.lognormal(0.0, 0.6, n_l * samples)[pair]
    base *= np.vectorize(ABOVE_FM1.get)(model) * rng.lognormal(0.0, 0.2, len(m))
    base[rng.random(len(m)) < np.exp(-level / 0.05)] = 0.0  # stuck bases, at light shaking
    drift = 0.002 + 0.004 * level * rng.lognormal(0.0, 0.4, len(m))
    return pd.DataFrame({
        "record": record, "record_name": f"synthetic-{record:02d}", "level": level,
        "scale": level / pga, "sample": s, "model": model, "mu_d": mu_d, "mu_ratio": mu_ratio,
        "mu_s": np.where(model == "FM1", mu_d, mu_d * mu_ratio),
        "v_s": rng.uniform(0.0423, 0.08, n_l * samples)[pair], "delta": 1.0,
        **{c: np.repeat(building[c].to_numpy(), len(m)) for c in building}, "pga_g": level,
        "base_disp_max": base, "top_disp_max": 1.6 * drift,
        "top_acc_max": (1.5 + 4.0 * level) * rng.lognormal(0.0, 0.3, len(m)),
        "drift_max": drift, "base_disp_residual": base * rng.uniform(-0.5, 0.5, len(m)),
        "slip_time": np.where(base > 0, rng.uniform(1.0, 20.0, len(m)), 0.0),
        "transitions": rng.integers(0, 200, len(m)), "reversals": rng.integers(0, 50, len(m)),
        "energy_error": rng.uniform(0.0, 1e-9, len(m)), "anomalies": 0,
        "drift_ratio_max": drift / 3.0})


if __name__ == "__main__":
    raise SystemExit(main())
