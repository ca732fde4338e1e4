"""What the ground does: record files found and read (records, with the layouts in formats),
the FEMA P695 suites (suites), generated stochastic motions (stochastic), and intensity
measures, PGA, PGV and Sa (intensity).

Imports only analysis.errors and numpy/scipy: nothing of runs, studies, the paper or the CLI.
"""
