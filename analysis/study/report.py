"""A study's aggregates (CSV) and report (PDF), from its results alone."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from kernels.batch import DEFAULT_SEGMENT, FM3_SLIP_SEGMENT

from .. import pdf
from ..files import write_atomically, write_csv
from ..pdf import COLOURS
from . import aggregate
from . import fragility as fr
from . import risk as rk
from .config import BASELINE, DRIFT_RATIO, MEASURES, Study

FILES = ("summary", "ratios", "fragility", "sensitivity", "risk")  # risk: with a [hazard]
LABELS = {"base_disp_max": "peak base displacement (m)",
          "top_disp_max": "peak top floor displacement rel. base (m)",
          "top_acc_max": "peak top floor absolute acceleration (m/s$^2$)",
          "drift_max": "peak storey drift (m)", DRIFT_RATIO: "peak storey drift ratio",
          "base_disp_residual": "residual base displacement (m)", "slip_time": "slip time (s)"}
N_BOOT = 200


@dataclass(frozen=True)
class Aggregates:
    summary: pd.DataFrame
    ratios: pd.DataFrame
    fragility: pd.DataFrame
    sensitivity: pd.DataFrame
    stripes: pd.DataFrame      # empirical exceedance fractions per model, limit state, level
    pairs: pd.DataFrame        # the paired ratios of the peaks plotted, a row per pair and model
    risk: pd.DataFrame         # per limit state, model (and sweep point): empty without hazard


def aggregates(study: Study, results) -> Aggregates:
    """results: a DataFrame, or run.Results (each aggregate reads the columns it uses)."""
    q, keys = study.quantities, study.sweep
    cells, stripes = (aggregate.exceedance_counts(results, study) if study.limit_states
                      else (None, pd.DataFrame()))
    group = ["limit_state", "model", *keys]
    fits = (fr.fit_replicates(cells, "level", group, n_boot=N_BOOT, seed=study.friction.seed)
            if cells is not None else [])
    fragility = fr.fits_table(fits)
    risk = (rk.table(study.hazard, fits, stripes, keys, BASELINE)
            if study.hazard and fits else pd.DataFrame())
    if len(fragility):
        fragility.insert(2 + len(keys), "measure", _im_label(study))
    return Aggregates(aggregate.summary(results, q, keys), aggregate.ratios(results, q, keys),
                      fragility, aggregate.sensitivity(results, study), stripes,
                      aggregate.paired_ratios(results, _shown(study), keys), risk)


def write(study: Study, manifest: dict, results, agg: Aggregates,
          out) -> list[Path]:
    out = Path(out)
    paths = []
    for name in FILES:
        if name == "risk" and not study.hazard:
            (out / "risk.csv").unlink(missing_ok=True)  # of an earlier report with a hazard
            continue
        paths.append(out / f"{name}.csv")
        write_csv(getattr(agg, name), paths[-1])
    paths.append(out / "report.pdf")
    write_atomically(paths[-1], lambda tmp: pdf.write_pages(tmp, _pages(study, manifest,
                                                                         results, agg)))
    return paths


def headline(study: Study, agg: Aggregates) -> list[str]:
    """What the terminal shows at the end: the paired ratios at the highest level, the
    fragility medians and, with a hazard curve, the mean annual frequencies; a line per
    sweep point."""
    top = max(study.intensity.levels)
    points = list(_points(study, agg))
    lines = [f"median paired ratio to {BASELINE} at the highest level ({_level(study, top)}):"]
    for point, sub in points:
        r = sub.ratios[sub.ratios["level"] == top]
        cells = [f"{model}/{BASELINE}: " + ", ".join(
            f"{q} {row['median']:.3f}" for q, row in rows.set_index("quantity").iterrows()
            if q in ("base_disp_max", "top_acc_max", "drift_max"))
            for model, rows in r.groupby("model")]
        lines += [f"  {point}{c}" for c in cells] if not point else [f"  {point}: "
                                                                     + "; ".join(cells)]
    for ls in study.limit_states if len(agg.fragility) else []:
        lines += _per_point(f"fragility median, {ls.name}", [
            (point, [f"{row['model']} {_fmt(row['theta'])} (beta {_fmt(row['beta'])})"
                     for _, row in sub.fragility[sub.fragility["limit_state"] == ls.name]
                     .iterrows()]) for point, sub in points])
    for ls in study.limit_states if len(agg.risk) else []:
        lines += _per_point(f"mean annual frequency of exceedance, {ls.name} (per year; P50: "
                            f"in {rk.YEARS} years; xN: {BASELINE}'s times N; *: extrapolated)", [
            (point, [_risk_cell(row) for _, row in sub.risk[sub.risk["limit_state"] == ls.name]
                     .iterrows()]) for point, sub in points])
    return lines


def _per_point(title: str, cells: list[tuple[str, list[str]]]) -> list[str]:
    """'title: cells' for a study of one building, else the title, then a line per point."""
    if len(cells) == 1 and not cells[0][0]:
        return [f"{title}: " + ", ".join(cells[0][1])]
    return [f"{title}:"] + [f"  {point}: " + ", ".join(c) for point, c in cells]


def _risk_cell(row) -> str:
    if not np.isfinite(row["maf"]):
        return f"{row['model']} n/a"
    what = (f"P50 {_pct(row['p50'])}" if row["model"] == BASELINE
            else f"x{row['maf_ratio']:.3g}" if np.isfinite(row["maf_ratio"]) else "x n/a")
    return f"{row['model']} {row['maf']:.2e} ({what}){'*' if row['extrapolated'] else ''}"


def _points(study: Study, agg: Aggregates):
    """(label, the aggregates of that point) for each sweep point: ('', agg) without a sweep."""
    for point in study.family.points():
        label = " ".join(f"{k}={v:g}" for k, v in point.items())
        yield label, Aggregates(*(_at(getattr(agg, f), point)
                                  for f in Aggregates.__dataclass_fields__))


def _at(frame: pd.DataFrame, point: dict) -> pd.DataFrame:
    """The rows of a sweep point (all rows of a frame without its columns)."""
    for key, value in point.items():
        if key in frame.columns:
            frame = frame[frame[key] == value]
    return frame


def curves(study: Study, agg: Aggregates, points: int = 100) -> pd.DataFrame:
    """The fitted fragility curves sampled over the levels: model, limit_state, im,
    probability."""
    levels = np.asarray(study.intensity.levels)
    grid = np.linspace(levels.min() * 0.5, levels.max() * 1.2, points)
    frames = [pd.DataFrame({"model": f["model"], "limit_state": f["limit_state"] + "".join(
                                f" {k}={f[k]:g}" for k in study.sweep), "im": grid,
                            "probability": fr.curve(f["theta"], f["beta"], grid)})
              for _, f in agg.fragility.iterrows() if np.isfinite(f["theta"])]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["model", "limit_state", "im", "probability"])


def _fmt(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.3g}"


def _kernels(manifest: dict) -> str:
    """The kernels' compile or load before the launches (study.json's kernel_seconds; a
    cluster's workers, or a run before it was kept, have none)."""
    kernels = manifest.get("kernel_seconds")
    return "" if kernels is None else f", their kernels {kernels:.1f} s before them"


def _im_label(study: Study) -> str:
    i = study.intensity
    if i.measure == "scale":
        return "scale factor"
    name = f"Sa(T={i.period:g} s)" if i.measure == "sa" else i.measure.upper()
    return f"{name} ({MEASURES[i.measure]})"


def _level(study: Study, level: float) -> str:
    i = study.intensity
    return f"scale {level:g}" if i.measure == "scale" else f"{i.measure} {level:g} " \
        f"{MEASURES[i.measure]}"


# --- pages -----------------------------------------------------------------------------------

def _pages(study: Study, manifest: dict, results, agg: Aggregates):
    yield _title_page(study, manifest, results)
    scattered = results[["model", "level", *_shown(study)[:2], *study.sweep]]
    if study.sweep:
        yield from _sweep_pages(study, agg)
    if len(agg.risk):
        yield from _risk_pages(study, agg)
    for (where, sub), point in zip(_points(study, agg), study.family.points()):
        where = f" [{where}]" if where else ""
        for start in range(0, len(study.limit_states), 4):
            yield _fragility_page(study, sub, study.limit_states[start:start + 4], where)
        yield _ratio_page(study, sub, where)
        yield _scatter_page(study, _at(scattered, point), where)
        yield _sensitivity_page(study, sub, where)
        yield from _table_pages(study, sub, where)


def _title_page(study: Study, manifest: dict, results):
    rs, f, i = study.records, study.friction, study.intensity
    sims = results[["record", "anomalies", *(["building"] if "building" in results.columns
                                              else [])]]
    records = sims["record"].unique()
    normalised = " (FEMA-normalised)" if rs.normalized else ""
    sources = [*(f"suite {s}{normalised}" for s in rs.suites), *(f"files {p}" for p in rs.files)]
    if rs.stochastic:
        sources.append(f"{rs.stochastic.count} stochastic (Rezaeian & Der Kiureghian), seed "
                       f"{rs.stochastic.seed}: {rs.stochastic.model}")
    lines = [f"study         {study.name}  ({study.source})",
             f"building      {study.family}",
             f"              {sims.get('building', pd.Series([0])).nunique():,} distinct "
             "buildings"  # (a run before building families has no column: one)
             + (f", {len(study.family.points())} sweep points (each a study of its own)"
                if study.sweep else ""),
             f"isolator      {study.family.describe_isolator()}",
             f"records       {len(records)}: " + "; ".join(sources),
             f"              {'whole records' if rs.duration is None else f'first {rs.duration:g} s'}",
             f"intensity     {_im_label(study)} at {', '.join(f'{x:g}' for x in i.levels)}",
             f"models        {', '.join(f.models)} (ratios against {BASELINE}, paired: same "
             "record, level and friction sample)",
             f"friction      {f.samples} samples per record and level, {f.sampling}, seed {f.seed}"]
    lines += [f"  {k:<10}  {v}" for k, v in f.distributions.items()]
    lines += ["limit states"] + [
        f"  {ls.name}: {ls.quantity} > {ls.median:g}"
        + (f" (lognormal capacity, beta {ls.beta:g})" if ls.beta else "")
        for ls in study.limit_states]
    if study.hazard:
        h = study.hazard
        lines.append(f"hazard        {len(h.im)} points, {_im_label(study)} {h.im[0]:g} to "
                     f"{h.im[-1]:g} ({h.source}), log-log interpolated, the ends extended")
    seconds = manifest.get("seconds")
    lines += ["", f"simulations   {len(results):,}"
              + (f" in {seconds:.1f} s (engine launches {manifest['engine_seconds']:.1f} s"
                 + _kernels(manifest) + ")" if seconds else ""),
              f"engine        event-accurate stick/slip, f64, segments of at most "
              f"{DEFAULT_SEGMENT:g} s (FM3 slip {FM3_SLIP_SEGMENT:g} s), peaks at every "
              "segment end, every event and every extremum between them"]
    anomalies = int(sims["anomalies"].gt(0).sum())
    if anomalies:
        lines.append(f"warning       {anomalies} simulations hit the engine's events-per-"
                     "segment limit; their peaks are suspect")
    return pdf.text_page(f"stickslip study: {study.name}", lines)


def _fragility_page(study: Study, agg: Aggregates, states, where: str):
    cols = min(len(states), 2)
    rows = (len(states) + 1) // 2
    fig, axes = pdf.figure("Fragility: lognormal MLE (Baker 2015). Points: fraction exceeding "
                           f"per stripe (90 % Wilson). Band: 90 % BCa bootstrap over records{where}",
                           rows, cols)
    levels = np.asarray(study.intensity.levels)
    grid = np.linspace(levels.min() * 0.5, levels.max() * 1.2, 200)
    for ax, ls in zip(axes.flat, states):
        for _, fit in agg.fragility[agg.fragility["limit_state"] == ls.name].iterrows():
            c = COLOURS[fit["model"]]
            s = agg.stripes[(agg.stripes["limit_state"] == ls.name)
                            & (agg.stripes["model"] == fit["model"])]
            ax.errorbar(s["level"], s["fraction"],
                        yerr=np.clip([s["fraction"] - s["fraction_lo"],
                                      s["fraction_hi"] - s["fraction"]], 0, None),
                        fmt="o", color=c, ms=4, capsize=2, lw=0.8)
            if np.isfinite(fit["theta"]):
                ax.plot(grid, fr.curve(fit["theta"], fit["beta"], grid), color=c,
                        label=f"{fit['model']}: median {fit['theta']:.3g}, beta "
                              f"{fit['beta']:.2f}")
                if np.isfinite(fit["theta_p05"]):
                    ax.fill_between(grid, fr.curve(fit["theta_p95"], fit["beta"], grid),
                                    fr.curve(fit["theta_p05"], fit["beta"], grid), color=c,
                                    alpha=0.15, lw=0)
            else:
                ax.plot([], [], color=c, label=f"{fit['model']}: no fit ({fit['note']})")
        ax.set(title=f"{ls.name}: {ls.quantity} > {ls.median:g}", xlabel=_im_label(study),
               ylabel="P(exceed)", ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    for ax in list(axes.flat)[len(states):]:
        ax.axis("off")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _shown(study: Study) -> list[str]:
    """The peaks the plots show."""
    drift = DRIFT_RATIO if DRIFT_RATIO in study.quantities else "drift_max"
    return ["base_disp_max", "top_acc_max", drift]


def _ratio_page(study: Study, agg: Aggregates, where: str):
    shown = _shown(study)
    models = [m for m in study.friction.models if m != BASELINE]
    fig, axes = pdf.figure(f"Paired ratios to {BASELINE} (same record, level and friction "
                           f"sample): distribution per level{where}", 1, len(shown))
    levels = list(study.intensity.levels)
    width = 0.8 / max(len(models), 1)
    for ax, q in zip(axes.flat, shown):
        for k, model in enumerate(models):
            rows = agg.pairs[agg.pairs["model"] == model]
            data = [_finite(rows.loc[rows["level"] == x, q]) for x in levels]
            pos = np.arange(len(levels)) + (k - (len(models) - 1) / 2) * width
            box = ax.boxplot(data, positions=pos, widths=width * 0.9, whis=(5, 95),
                             showfliers=False, patch_artist=True)
            for patch in box["boxes"]:
                patch.set(facecolor=COLOURS[model], alpha=0.5)
            ax.plot([], [], color=COLOURS[model], lw=6, alpha=0.5, label=f"{model}/{BASELINE}")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(range(len(levels)), [f"{x:g}" for x in levels], fontsize=8)
        ax.set(title=LABELS[q], xlabel=_im_label(study), ylabel="ratio (box 25-75 %, "
               "whiskers 5-95 %)")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _finite(values: pd.Series) -> np.ndarray:
    x = values.to_numpy(dtype=float)
    return x[np.isfinite(x)]


def _scatter_page(study: Study, results: pd.DataFrame, where: str):
    shown = _shown(study)[:2]
    models = list(study.friction.models)
    fig, axes = pdf.figure("Intensity-response: every simulation (points) and the median per "
                           f"level (line){where}", len(shown), len(models), sharey="row",
                           sharex=True)
    rng = np.random.default_rng(0)  # jitter within a stripe, for legibility only
    levels = np.asarray(study.intensity.levels)
    spread = 0.15 * np.min(np.diff(levels)) if len(levels) > 1 else 0.05 * levels[0]
    for row, q in enumerate(shown):
        for col, model in enumerate(models):
            ax = axes[row, col]
            rows = results[results["model"] == model]
            ax.scatter(rows["level"] + rng.uniform(-spread, spread, len(rows)), rows[q], s=1,
                       alpha=0.2, color=COLOURS[model], rasterized=True)
            median = rows.groupby("level")[q].median()
            ax.plot(median.index, median.to_numpy(), color="k", lw=1.2, marker="o", ms=3)
            ax.set(title=f"{model}: {LABELS[q]}" if row == 0 else LABELS[q])
            ax.grid(alpha=0.3)
            if row == len(shown) - 1:
                ax.set_xlabel(_im_label(study))
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _sensitivity_page(study: Study, agg: Aggregates, where: str):
    shown = _shown(study)
    top = max(study.intensity.levels)
    s = agg.sensitivity[agg.sensitivity["level"] == top]
    params = list(dict.fromkeys(s["parameter"]))
    models = list(study.friction.models)
    fig, axes = pdf.figure(f"Sensitivity at the highest level ({_level(study, top)}): "
                           f"Spearman rank correlation of each peak with each sampled parameter{where}",
                           1, len(shown), sharey=True)
    width = 0.8 / len(models)
    for ax, q in zip(axes.flat, shown):
        for k, model in enumerate(models):
            rows = s[(s["model"] == model) & (s["quantity"] == q)].set_index("parameter")
            ax.bar(np.arange(len(params)) + (k - (len(models) - 1) / 2) * width,
                   rows.reindex(params)["rho"].to_numpy(), width, color=COLOURS[model],
                   label=model)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(range(len(params)), params)
        ax.set(title=LABELS[q], ylim=(-1, 1), ylabel="rho")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    if not params:
        axes[0, 0].text(0.5, 0.5, "no sampled parameter (all fixed)", ha="center",
                        transform=axes[0, 0].transAxes)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _sweep_pages(study: Study, agg: Aggregates):
    """For each swept parameter: the median paired ratio at the highest level (a plot per
    peak, a line per model) and the fragility medians (a plot per limit state, a line per
    model, the 90 % interval as a bar) against it; a line per value of the other sweeps."""
    top = max(study.intensity.levels)
    ratios = agg.ratios[agg.ratios["level"] == top]
    shown = _shown(study)
    for key in study.sweep:
        others = [k for k in study.sweep if k != key]
        panels = [("ratio", q) for q in shown] + [("fragility", ls) for ls in study.limit_states]
        cols = 3
        fig, axes = pdf.figure(f"Against {key}: median paired ratio to {BASELINE} at "
                               f"{_level(study, top)} and fragility medians (90 % BCa)",
                               (len(panels) + cols - 1) // cols, cols)
        for ax, (kind, what) in zip(axes.flat, panels):
            if kind == "ratio":
                rows = ratios[ratios["quantity"] == what]
                _lines(ax, rows, key, others, "median", None)
                ax.axhline(1.0, color="k", lw=0.8)
                ax.set(title=f"{LABELS[what]}: ratio", ylabel=f"median ratio to {BASELINE}")
            else:
                rows = agg.fragility[agg.fragility["limit_state"] == what.name]
                _lines(ax, rows, key, others, "theta", ("theta_p05", "theta_p95"))
                ax.set(title=f"{what.name}: fragility median", ylabel=_im_label(study))
            ax.set_xlabel(key)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        for ax in list(axes.flat)[len(panels):]:
            ax.axis("off")
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        yield fig


def _lines(ax, rows: pd.DataFrame, key: str, others: list[str], value: str, band) -> None:
    """A line per model (and per value of the other sweeps: a line style each) of rows[value]
    against key, with rows[band] as error bars."""
    styles = ["-", "--", ":", "-."]
    combos = list(dict.fromkeys(rows[others].itertuples(index=False, name=None)))
    for (model, *other), line in (rows.groupby(["model", *others], sort=True) if len(rows)
                                  else []):
        line = line.sort_values(key)
        label = model + "".join(f", {k}={v:g}" for k, v in zip(others, other))
        yerr = (np.clip([line[value] - line[band[0]], line[band[1]] - line[value]], 0, None)
                if band else None)
        ax.errorbar(line[key], line[value], yerr=yerr, color=COLOURS[model],
                    ls=styles[combos.index(tuple(other)) % len(styles)], marker="o", ms=3,
                    capsize=2, lw=1, label=label)


def _risk_pages(study: Study, agg: Aggregates):
    """risk.csv as a table: the MAF from the fitted fragility (90 % BCa), from the stripes,
    P in 50 years and the ratio to FM1's MAF, with the extrapolation flag."""
    keys = study.sweep
    lines = [f"{'limit state':<20}{'model':<6}" + "".join(f"{k[:7]:>8}" for k in keys)
             + f"{'MAF /yr':>10}{'90 % CI':>21}{'stripes':>10}{'P50':>9}{'x FM1':>7}"
               f"{'90 % CI':>15}{'outside':>9}"]
    for _, r in agg.risk.iterrows():
        outside = r["share_above_stripes"] + r["share_below_stripes"]
        lines.append(
            f"{r['limit_state'][:19]:<20}{r['model']:<6}" + "".join(f"{r[k]:>8g}" for k in keys)
            + f"{_fmt(r['maf']):>10}{'[' + _fmt(r['maf_p05']) + ', ' + _fmt(r['maf_p95']) + ']':>21}"
            f"{_fmt(r['maf_stripes']):>10}{_pct(r['p50']):>9}{_fmt(r['maf_ratio']):>7}"
            f"{'[' + _fmt(r['maf_ratio_p05']) + ', ' + _fmt(r['maf_ratio_p95']) + ']':>15}"
            f"{_pct(outside):>9}{' *' if r['extrapolated'] else ''}")
    lines += ["", f"MAF: the fitted lognormal fragility integrated over the hazard curve; "
              "stripes: the same from the", "stripes' fractions (a check); P50: in 50 years; "
              f"x FM1: the ratio to {BASELINE}'s MAF, paired over the fragility's", "record "
              "resamples; outside: the share of the MAF from above the highest stripe and "
              "below", f"the lowest, where the fitted curve rests on no stripe; * (extrapolated): "
              f"more than {rk.EXTRAPOLATED:.0%}."]
    per_page = 40
    for start in range(0, len(lines), per_page):
        yield pdf.text_page(f"Risk: mean annual frequency of exceedance ({_im_label(study)}, "
                            f"hazard {study.hazard.source})", lines[start:start + per_page])


def _pct(x: float) -> str:
    """'21%', '0.0082%', '100%': two digits."""
    return "n/a" if not np.isfinite(x) else f"{100 * x:.2g}%" if x < 0.995 else "100%"


def _table_pages(study: Study, agg: Aggregates, where: str):
    shown = _shown(study)
    models = list(study.friction.models)
    lines = []
    for q in shown:
        s = agg.summary[agg.summary["quantity"] == q]
        lines += [f"{LABELS[q].replace('$^2$', '^2')}: median (dispersion) per model", "  "
                  + f"{'level':>8}" + "".join(f"{m:>20}" for m in models)]
        for level, rows in s.groupby("level"):
            cells = rows.set_index("model").reindex(models)
            lines.append("  " + f"{level:>8g}" + "".join(
                f"{r['median']:>12.4g} ({r['dispersion']:.2f})" for _, r in cells.iterrows()))
        lines.append("")
    yield pdf.text_page(f"Summary: peak responses{where}", lines)
    lines = []
    ratio_models = [m for m in models if m != BASELINE]
    for q in shown:
        r = agg.ratios[agg.ratios["quantity"] == q]
        lines += [f"{LABELS[q].replace('$^2$', '^2')}: paired ratio median [16-84 %], share > 1",
                  "  " + f"{'level':>8}" + "".join(f"{m + '/' + BASELINE:>30}"
                                                   for m in ratio_models)]
        for level, rows in r.groupby("level"):
            cells = rows.set_index("model").reindex(ratio_models)
            lines.append("  " + f"{level:>8g}" + "".join(
                f"{r['median']:>9.3f} [{r['p16']:.2f}-{r['p84']:.2f}] {r['above_1']:>5.0%}"
                for _, r in cells.iterrows()))
        lines.append("")
    yield pdf.text_page(f"Paired ratios to {BASELINE}{where}", lines)
    if len(agg.fragility):
        lines = [f"{'limit state':<28}{'model':<7}{'median':>10}{'90 % CI':>20}{'beta':>7}"
                 f"{'90 % CI':>16}{'sims':>8}"]
        for _, f in agg.fragility.iterrows():
            lines.append(f"{f['limit_state'][:27]:<28}{f['model']:<7}{_fmt(f['theta']):>10}"
                         f"{'[' + _fmt(f['theta_p05']) + ', ' + _fmt(f['theta_p95']) + ']':>20}"
                         f"{_fmt(f['beta']):>7}"
                         f"{'[' + _fmt(f['beta_p05']) + ', ' + _fmt(f['beta_p95']) + ']':>16}"
                         f"{f['n']:>8}" + (f"  {f['note']}" if f["note"] else ""))
        yield pdf.text_page(f"Fragility parameters ({_im_label(study)}){where}", lines)
