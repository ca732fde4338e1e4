"""Everything around the engine, in wings by what they serve.

motions/ (what the ground does) and study/ (a study from its file to its report) and paper/
(the paper's study again) sit on the shared rooms at this level: errors, files, pdf, buildings,
reference, runs, rerun_log. cli is the top and may import anything. Imports run downward only:
study/ and paper/ may use motions/, the shared rooms and kernels; motions/ uses neither studies
nor the paper; no wing imports cli.
"""
