"""`stickslip paper`: the paper's Tables 1-4 and Figures 4-8, computed next to the published.

The 4-storey building (Tables 1-4, Figures 6-8) runs in one engine launch; the SDOF spectra
(Figures 4-5) in one launch per fixed-base period (all share the one 1-storey kernel).
Published numbers are in published.py.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from kernels.batch import DEFAULT_SEGMENT, FM3_SLIP_SEGMENT

from .. import pdf
from ..files import write_atomically, write_csv
from ..motions.records import G_STANDARD
from ..pdf import COLOURS
from ..runs import LaunchReport, SimulationParams, simulate
from .published import KNOWN, MU_RATIOS, QUANTITIES, RATIOS, TABLE1, TABLE_MU_D, V_S

PAPER_RECORD = "elcentro_1940_s00e"
PAPER_PGA_G = 0.348
DURATION = 30.0                 # s: the first 30 s of the record, as in the paper
IFS = (0.5, 1.0, 2.0)           # intensity factors
MU_DS = (0.02, 0.05, 0.10)
DELTA = 1.0
HISTORY = dict(mu_d=0.05, mu_ratio=2.0)         # Figures 6-8 (v_s = V_S[2.0] = 0.0423 m/s)
SPECTRA = dict(mu_d=0.05, mu_ratios=(1.5, 2.5))  # Figures 4 and 5
PERIODS = np.geomspace(0.03, 2.0, 64)           # s, fixed-base periods of the SDOF spectra
MODELS = ("FM1", "FM2", "FM3")
PEAK_OF = {"BD": "base_disp_max", "FD": "top_disp_max", "FA": "top_acc_max"}
MARK_PCT, LIST_PCT = 2.0, 3.0   # differences marked in the tables; listed on the last page
# What was tried against the whole of Tables 1-4 to explain the cells that are off (issue 3):
# each fixed a few cells and broke more, or none.
VARIANTS_TRIED = ("Newmark's method at steps of 0.02-0.001 s, peaks at the record's samples "
                  "only, other El Centro digitisations, Rayleigh or slip-phase damping, "
                  "re-stick and breakaway rules, breakaway found at step ends only, a "
                  "zero-order hold of the record, an explicit Stribeck force, other delta and "
                  "v_s, the whole record, the normal force of the base alone")
TABLE_COLUMNS = ("table", "IF", "mu_d", "model", "mu_ratio", "quantity", "computed",
                 "published", "diff_pct")
# The conditioning check: every MDOF case again with the record's scale or mu_d (and mu_s with
# it) 0.5 % off, far inside what a digitised record or a friction test pins down. A cell
# that moves by more than its disagreement under these is ill-conditioned, not mis-modelled.
PERTURBED = ({"scale_by": 0.995}, {"scale_by": 1.005}, {"mu_by": 0.995}, {"mu_by": 1.005})
# The paper gives the base mass twice: 470 kg, and the storeys' 350.2 kg as "75 % of the base
# mass", which makes it 350.2 / 0.75 = 466.9 kg. The MDOF cases run under this reading too.
OTHER_BASE_MASS = 350.2 / 0.75
OTHER_READING = f"paper-4story:m_b={OTHER_BASE_MASS!r}"


@dataclass(frozen=True)
class Reproduction:
    tables: pd.DataFrame      # TABLE_COLUMNS, Tables 1-4 together
    spread: pd.DataFrame      # per table cell: low, high of computed under PERTURBED
    other_reading: pd.DataFrame  # TABLE_COLUMNS again, computed with OTHER_BASE_MASS
    spectra: pd.DataFrame     # figure, T, IF, mu_ratio, model, quantity, value
    histories: pd.DataFrame   # IF, model, time, quantity, value
    record: dict              # name, source, pga_g, dt, duration, units, is_paper
    seconds: float


# --- the cases -------------------------------------------------------------------------------

def _case(building: str, record: str, IF: float, mu_d: float, model: str,
          mu_ratio: float = math.nan, **tags) -> dict:
    return dict(building=building, record=record, IF=IF, mu_d=mu_d, model=model,
                mu_ratio=mu_ratio, **tags)


def mdof_cases(record: str, intensities=IFS, mu_ds=MU_DS, building="paper-4story") -> list[dict]:
    """Tables 1-4: per IF, the fixed base, and per mu_d FM1 and FM2/FM3 at every ratio."""
    cases = []
    for IF in intensities:
        cases.append(_case(building, record, IF, mu_ds[0], "fixed"))
        for mu_d in mu_ds:
            cases.append(_case(building, record, IF, mu_d, "FM1"))
            cases += [_case(building, record, IF, mu_d, model, ratio)
                      for ratio in MU_RATIOS for model in ("FM2", "FM3")]
    return cases


def sdof_cases(record: str, periods=PERIODS) -> list[dict]:
    """Figures 4-5: per period and IF, FM1 once and FM2/FM3 at both ratios."""
    mu_d = SPECTRA["mu_d"]
    cases = []
    for T in periods:
        building = f"paper-sdof:T={float(T)!r}"
        for IF in IFS:
            cases.append(_case(building, record, IF, mu_d, "FM1", T=float(T)))
            cases += [_case(building, record, IF, mu_d, model, ratio, T=float(T))
                      for ratio in SPECTRA["mu_ratios"] for model in ("FM2", "FM3")]
    return cases


def params(case: dict) -> SimulationParams:
    """The engine's inputs of a case: scale = IF, mu_s = mu_ratio mu_d, v_s by the ratio
    (scale and both mu with a perturbation's factors, where the case has one)."""
    ratio = case["mu_ratio"]
    mu_d = case["mu_d"] * case.get("mu_by", 1.0)
    friction = {} if math.isnan(ratio) else dict(mu_s=ratio * mu_d, v_s=V_S[ratio])
    return SimulationParams(building=case["building"], record=case["record"],
                            scale=case["IF"] * case.get("scale_by", 1.0), duration=DURATION,
                            model=case["model"], mu_d=mu_d, delta=DELTA, **friction).validated()


def run_cases(cases: list[dict], history: tuple[int, ...] = (),
              progress: Callable[[LaunchReport], None] | None = None):
    """The cases with their peaks (one row each), and the Simulated they came from."""
    done = simulate([params(c) for c in cases], history=history, progress=progress)
    peaks = done.table[[*PEAK_OF.values(), "pga_g"]]
    return pd.concat([pd.DataFrame(cases), peaks], axis=1), done


# --- the study -------------------------------------------------------------------------------

def reproduce(record: str = PAPER_RECORD, periods=PERIODS,
              progress: Callable[[LaunchReport], None] | None = None) -> Reproduction:
    """Run the whole study and tidy it into the tables, spectra and histories."""
    start = time.perf_counter()
    perturbed = [{**c, **p} for p in PERTURBED for c in mdof_cases(record)]
    cases = mdof_cases(record) + sdof_cases(record, periods)
    history = tuple(i for i, c in enumerate(cases) if _is_history(c))
    results, done = run_cases(cases + perturbed + mdof_cases(record, building=OTHER_READING),
                              history, progress)
    nominal = results.iloc[:len(cases)]
    mdof = nominal[nominal["building"] == "paper-4story"]
    table = tables(mdof)
    off = results.iloc[len(cases):]
    *perturbed_runs, other_run = [off.iloc[k * len(mdof):(k + 1) * len(mdof)]
                                  for k in range(len(PERTURBED) + 1)]
    return Reproduction(tables=table, spread=spread(table, perturbed_runs),
                        other_reading=tables(other_run),
                        spectra=spectra(nominal[nominal["T"].notna()]),
                        histories=histories(cases, done.histories),
                        record=record_info(done.records[0]),
                        seconds=time.perf_counter() - start)


def history_cases(record: str) -> list[dict]:
    """Figures 6-8: per IF, FM1, FM2 and FM3 at the history's mu_d and mu_s/mu_d."""
    return [c for c in mdof_cases(record) if _is_history(c)]


def _is_history(case: dict) -> bool:
    return (case["building"] == "paper-4story" and case["mu_d"] == HISTORY["mu_d"]
            and case["model"] in MODELS
            and (case["model"] == "FM1" or case["mu_ratio"] == HISTORY["mu_ratio"]))


def record_info(record) -> dict:
    pga_g = record.pga / G_STANDARD
    return dict(name=record.name, source=record.source, pga_g=pga_g, dt=record.dt,
                duration=record.duration, units=record.units,
                is_paper=record.name.lower() == PAPER_RECORD)


# --- tables ----------------------------------------------------------------------------------

def tables(mdof: pd.DataFrame) -> pd.DataFrame:
    """Tables 1-4, one row per published cell (TABLE_COLUMNS), in the paper's order."""
    order = {"FM1": 0, "FM2": 1, "FM3": 2, "fixed": 3}
    frame = pd.DataFrame(_table1_rows(mdof) + _ratio_rows(mdof), columns=TABLE_COLUMNS)
    return (frame.assign(_m=frame["model"].map(order))
            .sort_values(["table", "IF", "mu_d", "_m", "mu_ratio"], kind="stable")
            .drop(columns="_m").reset_index(drop=True))


def spread(table: pd.DataFrame, perturbed: list[pd.DataFrame]) -> pd.DataFrame:
    """Per cell of table: the lowest and highest computed value over the nominal run and
    the perturbed ones (the tables recomputed from each)."""
    values = np.column_stack([table["computed"]] + [tables(p)["computed"] for p in perturbed])
    return pd.DataFrame({"low": values.min(axis=1), "high": values.max(axis=1)},
                        index=table.index)


def _table1_rows(mdof: pd.DataFrame) -> list[tuple]:
    return [_cell(1, IF, mu_d, "FM1", math.nan, q, _peak(mdof, IF, mu_d, "FM1", math.nan, q), p)
            for (IF, mu_d), published in TABLE1.items() for q, p in zip(QUANTITIES, published)]


def _ratio_rows(mdof: pd.DataFrame) -> list[tuple]:
    """Tables 2-4: every peak divided by FM1's at the same IF and mu_d (FM1's rows are 1)."""
    fm1 = {(t, IF, "FM1"): {r: (1.0,) * 3 for r in MU_RATIOS} for t in TABLE_MU_D for IF in IFS}
    rows = []
    for (table, IF, model), by_ratio in {**fm1, **RATIOS}.items():
        mu_d = TABLE_MU_D[table]
        for ratio, published in by_ratio.items():
            run_ratio = ratio if model in ("FM2", "FM3") else math.nan
            rows += [_cell(table, IF, mu_d, model, ratio, q,
                           _peak(mdof, IF, mu_d, model, run_ratio, q)
                           / _peak(mdof, IF, mu_d, "FM1", math.nan, q), p)
                     for q, p in zip(QUANTITIES, published) if p is not None]
    return rows


TITLES = {1: "Table 1. Peak responses, FM1 (BD, FD in m; FA in m/s^2)",
          **{t: f"Table {t}. Peak responses / FM1's, mu_d = {mu_d:g}"
             for t, mu_d in TABLE_MU_D.items()}}


@dataclass(frozen=True)
class Grid:
    """A table laid out as the paper prints it: label cells, then (computed, published) text."""
    header: list[str]
    cells: list[list]          # per row: the label strings, then (computed, published) pairs
    marks: list[list[bool]]    # per row, per value cell: more than MARK_PCT % from the paper


def grid(tables: pd.DataFrame, table: int) -> Grid:
    """Table 1 by (IF, mu_d); Tables 2-4 by (IF, model) under every mu_s/mu_d."""
    t = tables[tables["table"] == table]
    if table == 1:
        keys = [((IF, mu_d), (q,)) for IF in IFS for mu_d in MU_DS for q in QUANTITIES]
        index, header = ["IF", "mu_d", "quantity"], ["IF", "mu_d", *QUANTITIES]
    else:
        keys = [((IF, m), (r, q)) for IF in IFS for m in ("FM1", "FM2", "FM3", "fixed")
                for r in MU_RATIOS for q in QUANTITIES]
        index = ["IF", "model", "mu_ratio", "quantity"]
        header = ["IF", "model", *[f"{r:g}: {q}" for r in MU_RATIOS for q in QUANTITIES]]
    cells = t.set_index(index)
    rows, marks = {}, {}
    for row, col in keys:
        hit = row + col in cells.index
        c = cells.loc[row + col] if hit else None
        if row not in rows:
            rows[row], marks[row] = [f"{row[0]:g}", f"{row[1]:g}" if table == 1 else row[1]], []
        value = (f"{c.computed:.4g}" if table == 1 else f"{c.computed:.3f}") if hit else "-"
        rows[row].append((value, _printed(c.published, table) if hit else ""))
        marks[row].append(hit and abs(c.diff_pct) > MARK_PCT)
    return Grid(header, list(rows.values()), list(marks.values()))


def _printed(published: float, table: int) -> str:
    """A published number as the paper prints it: 0.0372, 1.000, 0.9853, 11.30."""
    text = f"{published:.4f}"
    return text[:-1] if table != 1 and text.endswith("0") else text


def _cell(table, IF, mu_d, model, mu_ratio, quantity, computed, published) -> tuple:
    return (table, IF, mu_d, model, mu_ratio, quantity, computed, published,
            100.0 * (computed - published) / published)


def _peak(mdof: pd.DataFrame, IF, mu_d, model, mu_ratio, quantity) -> float:
    """One peak of the 4-storey runs; the fixed base does not depend on mu_d."""
    hit = (mdof["IF"] == IF) & (mdof["model"] == model)
    if model != "fixed":
        hit &= mdof["mu_d"] == mu_d
    hit &= mdof["mu_ratio"].isna() if math.isnan(mu_ratio) else mdof["mu_ratio"] == mu_ratio
    (value,) = mdof.loc[hit, PEAK_OF[quantity]]
    return float(value)


def disagreements(result: Reproduction, pct: float = LIST_PCT) -> pd.DataFrame:
    """The cells more than pct % from the paper, with the conditioning check's range, the
    value under the other reading of the base mass, and what is known about why."""
    table = result.tables
    off = (table[table["diff_pct"].abs() > pct].join(result.spread)
           .join(result.other_reading["computed"].rename("other_reading")))
    other_diff = result.other_reading["diff_pct"]
    off["why"] = [_why(row, table, other_diff[row.Index]) for row in off.itertuples()]
    return off


def _why(cell, table: pd.DataFrame, other_diff_pct: float) -> str:
    ratio = None if math.isnan(cell.mu_ratio) else cell.mu_ratio
    known = KNOWN.get((cell.table, cell.IF, cell.mu_d, cell.model, ratio, cell.quantity))
    if known:
        return known
    if cell.model == "fixed":
        why = "the fixed base has no friction: its ratio differs only through FM1's peak"
    elif cell.low / (1 + LIST_PCT / 100) <= cell.published <= cell.high * (1 + LIST_PCT / 100):
        why = (f"ill-conditioned: 0.5 % on the record's scale or on mu_d moves it over "
               f"{cell.low:.4g}-{cell.high:.4g}, within {LIST_PCT:g} % of the published value")
    elif abs(other_diff_pct) <= LIST_PCT:
        why = (f"the base mass: read as {OTHER_BASE_MASS:.1f} kg (the storeys' 350.2 kg as 75 % "
               f"of it) instead of the stated 470 kg, it computes {cell.other_reading:.4g}, "
               f"within {LIST_PCT:g} %")
    else:
        why = (f"not explained: 0.5 % on the record's scale or on mu_d moves it over "
               f"{cell.low:.4g}-{cell.high:.4g} only, a base mass of {OTHER_BASE_MASS:.1f} kg "
               f"gives {cell.other_reading:.4g}, and none of the variants tried (paper.pdf lists "
               "them) reaches it")
    fm1 = _table1_diff(cell, table)
    if cell.table != 1 and abs(fm1) > 1.0:
        why += f"; FM1's {cell.quantity} here, the denominator, is {fm1:+.1f} % from Table 1"
    twin = _scaling_twin(cell, table)
    if twin is not None:
        why += (f"; by the scaling invariance this cell equals Table {twin.table} IF "
                f"{twin.IF:g} (published {twin.published:.4g}, computed {twin.computed:.4g})")
    return why


def _table1_diff(cell, table: pd.DataFrame) -> float:
    """How far FM1's peak at the cell's IF and mu_d is from Table 1, in %."""
    hit = table[(table["table"] == 1) & (table["IF"] == cell.IF) & (table["mu_d"] == cell.mu_d)
                & (table["quantity"] == cell.quantity)]
    return float(hit["diff_pct"].iloc[0])


def _scaling_twin(cell, table: pd.DataFrame):
    """For FM2 ratios: the cell at half the IF and half the mu_d, whose peaks are the same / 2."""
    if cell.model not in ("FM2", "fixed") or cell.table == 1:
        return None
    twin = table[(table["table"] != 1) & np.isclose(table["IF"], cell.IF / 2)
                 & np.isclose(table["mu_d"], cell.mu_d / 2) & (table["model"] == cell.model)
                 & (table["mu_ratio"] == cell.mu_ratio) & (table["quantity"] == cell.quantity)]
    return next(twin.itertuples(), None)


# --- spectra and histories -------------------------------------------------------------------

def spectra(sdof: pd.DataFrame) -> pd.DataFrame:
    """Figures 4 (mu_s/mu_d 1.5) and 5 (2.5): peak BD and FA per period; FM1 under both."""
    parts = []
    for figure, ratio in zip((4, 5), SPECTRA["mu_ratios"]):
        rows = sdof[(sdof["model"] == "FM1") | (sdof["mu_ratio"] == ratio)]
        parts.append(rows.assign(figure=figure, mu_ratio=ratio))
    wide = pd.concat(parts).rename(columns={PEAK_OF["BD"]: "BD", PEAK_OF["FA"]: "FA"})
    return (wide.melt(id_vars=["figure", "T", "IF", "mu_ratio", "model"], value_vars=["BD", "FA"],
                      var_name="quantity")
            .sort_values(["figure", "quantity", "IF", "model", "T"]).reset_index(drop=True))


def histories(cases: list[dict], runs: dict[int, dict]) -> pd.DataFrame:
    """Figures 6-8: base displacement, top floor displacement (rel. base), top absolute acc."""
    parts = []
    for i, h in runs.items():
        top = max(int(c.rsplit("_", 1)[1]) for c in h if c.startswith("floor_disp_"))
        for quantity, column in (("BD", "base_disp"), ("FD", f"floor_disp_{top}"),
                                 ("FA", f"floor_acc_{top}")):
            parts.append(pd.DataFrame(dict(IF=cases[i]["IF"], model=cases[i]["model"],
                                           time=h["time"], quantity=quantity, value=h[column])))
    return pd.concat(parts, ignore_index=True)


# --- writing ---------------------------------------------------------------------------------

def write(result: Reproduction, out, picture: Path | None = None) -> list[Path]:
    """table1.csv ... table4.csv, disagreements.csv, spectra.csv, histories.csv and paper.pdf
    in out; the PDF ends its Figures 6-8 with the picture (a Rerun screenshot of their runs)
    if given."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for table, rows in result.tables.groupby("table"):
        paths.append(out / f"table{table}.csv")
        write_csv(rows, paths[-1])
    paths.append(out / "disagreements.csv")
    write_csv(disagreements(result), paths[-1])
    for name in ("spectra", "histories"):
        paths.append(out / f"{name}.csv")
        write_csv(getattr(result, name), paths[-1])
    paths.append(out / "paper.pdf")
    write_atomically(paths[-1], lambda tmp: write_pdf(result, tmp, picture))
    return paths


# --- the PDF ---------------------------------------------------------------------------------

LABELS = {"BD": "base displacement (m)", "FD": "top floor displacement rel. base (m)",
          "FA": "top floor absolute acceleration (m/s$^2$)"}
SHADE = "#f4b6b6"


def write_pdf(result: Reproduction, path, picture: Path | None = None) -> None:
    pdf.write_pages(path, _pages(result, picture))


def _pages(result: Reproduction, picture: Path | None = None):
    yield _title_page(result)
    for table in (1, *TABLE_MU_D):
        yield _table_page(result.tables, table)
    for figure, ratio in zip((4, 5), SPECTRA["mu_ratios"]):
        yield _spectra_page(result.spectra[result.spectra["figure"] == figure], figure, ratio)
    for figure, quantity in zip((6, 7, 8), QUANTITIES):
        yield _history_page(result.histories[result.histories["quantity"] == quantity], figure,
                            quantity)
    if picture is not None:
        yield _picture_page(picture)
    off = disagreements(result)
    for start in range(0, max(len(off), 1), 12):
        yield _disagreement_page(off.iloc[start:start + 12], len(off))


def _title_page(result: Reproduction):
    r = result.record
    differs = ([] if r["is_paper"] else
               ["", f"NOTE: this record is not the paper's {PAPER_RECORD} (PGA {PAPER_PGA_G} g);",
                "      the computed numbers are not expected to match the published ones."])
    lines = [
        "'Influence of friction models on response evaluation of buildings with sliding",
        "isolation devices': Tables 1-4 and Figures 4-8, reproduced by stickslip.", "",
        f"record        {r['name']} ({r['source']})",
        f"              PGA {r['pga_g']:.3f} g at IF 1, dt {r['dt']:g} s, units {r['units']} "
        f"assumed, first {r['duration']:g} s", *differs, "",
        f"intensity     IF = {', '.join(f'{x:g}' for x in IFS)} (scale on the record)",
        "MDOF          paper-4story: base 470 kg, 4 x 350.2 kg, 4 x 573.6 kN/m, 5 % in every mode",
        f"              (and again with a base of {OTHER_BASE_MASS:.1f} kg, the text's other reading:"
        " 350.2 kg = 75 % of it)",
        f"              mu_d = {', '.join(f'{x:g}' for x in MU_DS)}; FM1; FM2 and FM3 at "
        "mu_s/mu_d = 1.5, 2.0, 2.5",
        f"              with v_s = {', '.join(f'{V_S[x]:g}' for x in MU_RATIOS)} m/s, "
        f"delta = {DELTA:g}; and the fixed base",
        f"SDOF          paper-sdof: 25 000 kg base and storey, 5 %, {len(_periods(result))} "
        f"periods {_periods(result).min():g}-{_periods(result).max():g} s (log spaced)",
        f"              mu_d = {SPECTRA['mu_d']:g}, mu_s/mu_d = 1.5 (v_s 0.08) and 2.5 "
        "(v_s 0.0423 m/s)", "",
        f"integrator    event-accurate stick/slip: transitions located as events; "
        f"segments of at most {DEFAULT_SEGMENT:g} s (FM3 slip {FM3_SLIP_SEGMENT:g} s);",
        "              f64; peaks at segment ends, events and the extrema between them",
        f"run time      {result.seconds:.1f} s", "",
        f"Tables: each cell computed (published); shaded where they differ by more than "
        f"{MARK_PCT:g} %.",
        f"The last page lists every cell more than {LIST_PCT:g} % from the paper."]
    return pdf.text_page("stickslip paper", lines)


def _periods(result: Reproduction) -> np.ndarray:
    return np.unique(result.spectra["T"])


def _draw_table(ax, grid: Grid):
    ax.axis("off")
    labels = len(grid.header) - len(grid.marks[0])
    colours = [["white"] * labels + [SHADE if x else "white" for x in marks]
               for marks in grid.marks]
    text = [row[:labels] + [f"{c} ({p})" if p else c for c, p in row[labels:]]
            for row in grid.cells]
    table = ax.table(cellText=text, colLabels=grid.header, cellColours=colours, loc="center",
                     cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(7.5)
    table.scale(1.0, 1.6)


def _table_page(tables: pd.DataFrame, table: int):
    fig, axes = pdf.figure(TITLES[table] + ": computed (published)")
    _draw_table(axes[0, 0], grid(tables, table))
    if table != 1:
        axes[0, 0].set_title("columns: mu_s/mu_d: quantity (FM3's v_s: 0.08, 0.0423, 0.0423 "
                             "m/s)", fontsize=9)
    return fig


def _spectra_page(s: pd.DataFrame, figure: int, ratio: float):
    fig, axes = pdf.figure(f"Figure {figure}. SDOF peaks, El Centro, xi = 5 %, mu_d = "
                        f"{SPECTRA['mu_d']:g}, mu_s/mu_d = {ratio:g}", 2, 3, sharex=True)
    for col, IF in enumerate(IFS):
        for row, quantity in enumerate(("BD", "FA")):
            ax = axes[row, col]
            for model in MODELS:
                line = s[(s["IF"] == IF) & (s["quantity"] == quantity) & (s["model"] == model)]
                ax.plot(line["T"], line["value"], color=COLOURS[model], label=model)
            ax.set_title(f"({'abc'[col]}) IF = {IF:g}", fontsize=9)
            ax.set_ylabel("peak " + LABELS[quantity], fontsize=8)
            ax.grid(alpha=0.3)
            ax.set_xlabel("fixed-base period T (s)" if row else "", fontsize=8)
    axes[0, 0].legend(fontsize=8)
    return fig


def _history_page(h: pd.DataFrame, figure: int, quantity: str):
    fig, axes = pdf.figure(f"Figure {figure}. MDOF {LABELS[quantity]}, El Centro, xi = 5 %, "
                        f"mu_d = {HISTORY['mu_d']:g}, mu_s/mu_d = {HISTORY['mu_ratio']:g}, "
                        f"v_s = {V_S[HISTORY['mu_ratio']]:g} m/s", 3, 1, sharex=True)
    for row, IF in enumerate(IFS):
        ax = axes[row, 0]
        for model in MODELS:
            line = h[(h["IF"] == IF) & (h["model"] == model)]
            ax.plot(line["time"], line["value"], color=COLOURS[model], lw=0.7, label=model)
        ax.set_title(f"({'abc'[row]}) IF = {IF:g}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[2, 0].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=8, loc="upper right")
    return fig


def _picture_page(picture: Path):
    import matplotlib.image
    fig, axes = pdf.figure("Figures 6-8 runs in the Rerun viewer (stickslip paper --rerun "
                           "--screenshot): IF 0.5, FM1, FM2 and FM3 side by side")
    axes[0, 0].imshow(matplotlib.image.imread(picture))
    axes[0, 0].axis("off")
    return fig


def _disagreement_page(off: pd.DataFrame, total: int):
    import textwrap
    lines = [f"{total} cells differ from the paper by more than {LIST_PCT:g} %. The variants "
             "tried on the whole table:", *textwrap.wrap(VARIANTS_TRIED + ".", 120), ""]
    for c in off.itertuples():
        ratio = "" if math.isnan(c.mu_ratio) else f" mu_s/mu_d {c.mu_ratio:g}"
        lines.append(f"Table {c.table}, IF {c.IF:g}, mu_d {c.mu_d:g}, {c.model}{ratio}, "
                     f"{c.quantity}: computed {c.computed:.4g}, published {c.published:.4g} "
                     f"({c.diff_pct:+.1f} %)")
        lines += textwrap.wrap(c.why, 120, initial_indent="    ", subsequent_indent="    ")
    return pdf.text_page("Where the reproduction disagrees with the paper", lines)
