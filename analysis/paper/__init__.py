"""The paper's study again: reproduce (the runs, tables, figures and report) and published
(Tables 1-4 as the paper prints them, transcribed).

May import analysis.motions, the shared rooms (errors, files, pdf, runs) and kernels; never
analysis.study or analysis.cli.
"""
