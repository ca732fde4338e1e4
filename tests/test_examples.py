"""Every study file in examples/ parses and runs, in a short form: the same file with fewer
records, samples and levels and shorter motions, through `stickslip study` to its report."""
import sys
from pathlib import Path

import pandas as pd
import pytest

from analysis.cli import main
from analysis.study.config import load_records, load_study

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

SECONDS = 4.0  # of each record
EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.toml"))


def shortened(text: str) -> str:
    """The example with 2 friction samples, its first and last level (and sweep values), the
    first 4 s of each record and at most 2 stochastic records; every other key as the example
    has it."""
    lines, table = [], ""
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if line.startswith("["):
            table = line.strip("[] ")
        elif table == "records" and key == "duration":
            continue
        elif key == "samples":
            line = "samples = 2"
        elif key == "count":
            line = "count = 2"
        elif key == "levels" or (table == "building" and "= [" in line):
            values = tomllib.loads(line)[key]
            line = f"{key} = [{values[0]}, {values[-1]}]"
        lines.append(line)
        if line.strip() == "[records]":
            lines.append(f"duration = {SECONDS}")
    return "\n".join(lines) + "\n"


def test_there_are_examples():
    assert {p.name for p in EXAMPLES} >= {"demo.toml", "stochastic.toml", "family.toml"}


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_parses_and_runs_in_a_short_form(example, tmp_path, capsys):
    full = load_study(example)  # the file as shipped: every key valid
    path = tmp_path / example.name
    path.write_text(shortened(example.read_text()))
    short = load_study(path)
    records = load_records(short)
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out)]) == 0
    assert "files ->" in capsys.readouterr().out
    results = pd.read_parquet(out / "results.parquet")
    models, points = len(full.friction.models), len(short.family.points())
    assert short.records.duration == SECONDS and all(r.duration <= SECONDS for r in records)
    assert len(results) == points * len(records) * 2 * 2 * models
    fragility = pd.read_csv(out / "fragility.csv")
    assert len(fragility) == points * len(full.limit_states) * models
    assert (out / "risk.csv").is_file() == (full.hazard is not None)
    assert (out / "report.pdf").stat().st_size > 0
