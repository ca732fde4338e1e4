"""A study from its TOML file to its report: config (the Study, validated once), sampling and
toml_table (what config reads with), run (the plan in chunks, resumable), aggregate and
fragility (paired ratios, exceedance, fits), report (CSV and PDF) and cli (the commands).

May import analysis.motions, the shared rooms above it (errors, files, pdf, buildings, runs,
rerun_log) and kernels; never analysis.paper or analysis.cli.
"""
