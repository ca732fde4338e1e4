"""The published Tables 1-4, transcribed as printed.

Source: "Influence of friction models on response evaluation of buildings with sliding
isolation devices" (the paper in ../shared/paper/), the 4-storey building of Yang et al. (1990) on a
sliding isolator under the first 30 s of El Centro 1940 S00E (PGA 0.348 g) scaled by the
intensity factor IF. The text is in ../shared/paper/000_8217404dd5a76313.txt.

Quantities: BD peak base displacement (m), FD peak top floor displacement relative to the
base (m), FA peak absolute top floor acceleration (m/s^2). Tables 2-4 give them divided by
FM1's (FM1's rows, all 1.000, are not repeated here); the fixed-base rows have no BD ("-").
"""
from __future__ import annotations

QUANTITIES = ("BD", "FD", "FA")
MU_RATIOS = (1.5, 2.0, 2.5)               # mu_s / mu_d, the column groups of Tables 2-4
V_S = {1.5: 0.08, 2.0: 0.0423, 2.5: 0.0423}  # m/s: FM3's Stribeck velocity for each ratio
TABLE_MU_D = {2: 0.02, 3: 0.05, 4: 0.10}  # the mu_d of Tables 2, 3, 4

# Table 1: FM1 peaks, (IF, mu_d) -> (BD m, FD m, FA m/s^2)
TABLE1 = {
    (0.5, 0.02): (0.0372, 0.0037, 1.1814),  # row IF 0.5, mu_d 0.02
    (0.5, 0.05): (0.0208, 0.0067, 2.1393),  # row IF 0.5, mu_d 0.05
    (0.5, 0.10): (0.0211, 0.0119, 3.3431),  # row IF 0.5, mu_d 0.10
    (1.0, 0.02): (0.1445, 0.0043, 1.3354),  # row IF 1.0, mu_d 0.02
    (1.0, 0.05): (0.0586, 0.0080, 2.7630),  # row IF 1.0, mu_d 0.05
    (1.0, 0.10): (0.0416, 0.0134, 4.2785),  # row IF 1.0, mu_d 0.10
    (2.0, 0.02): (0.5623, 0.0052, 1.5958),  # row IF 2.0, mu_d 0.02
    (2.0, 0.05): (0.1986, 0.0104, 3.4432),  # row IF 2.0, mu_d 0.05
    (2.0, 0.10): (0.1172, 0.0160, 5.5261),  # row IF 2.0, mu_d 0.10
}

# Tables 2-4: (table, IF, model) -> {mu_s/mu_d: (BD, FD, FA)}, each divided by FM1's.
# The fixed-base rows print "-" for BD (None) and repeat one (FD, FA) under every ratio.
def _row(*cells):
    """Nine cells as printed (BD FD FA under 1.5, 2.0, 2.5) -> {ratio: (BD, FD, FA)}."""
    return {ratio: tuple(cells[3 * i:3 * i + 3]) for i, ratio in enumerate(MU_RATIOS)}


def _fixed(fd, fa):
    return _row(*(None, fd, fa) * 3)


RATIOS = {
    # Table 2, mu_d = 0.02
    (2, 0.5, "FM2"): _row(1.068, 0.970, 1.050, 0.987, 1.196, 1.288, 1.023, 1.348, 1.376),
    (2, 0.5, "FM3"): _row(0.814, 1.250, 1.322, 0.880, 1.583, 1.485, 0.924, 1.833, 1.599),
    (2, 0.5, "fixed"): _fixed(6.577, 3.960),
    (2, 1.0, "FM2"): _row(1.050, 1.039, 1.030, 1.117, 1.283, 1.150, 1.079, 1.501, 1.391),
    (2, 1.0, "FM3"): _row(0.710, 1.318, 1.423, 0.906, 1.573, 1.684, 1.046, 1.711, 1.847),
    (2, 1.0, "fixed"): _fixed(11.30, 7.008),
    (2, 2.0, "FM2"): _row(1.011, 1.028, 1.016, 1.080, 1.168, 1.099, 1.102, 1.254, 1.259),
    (2, 2.0, "FM3"): _row(1.107, 1.348, 1.307, 1.114, 1.567, 1.484, 1.173, 1.667, 1.759),
    (2, 2.0, "fixed"): _fixed(18.46, 11.73),
    # Table 3, mu_d = 0.05
    (3, 0.5, "FM2"): _row(0.985, 1.059, 1.013, 1.640, 1.430, 1.216, 2.565, 1.694, 1.478),
    (3, 0.5, "FM3"): _row(1.525, 1.339, 1.264, 1.655, 1.594, 1.412, 1.704, 1.931, 1.705),
    (3, 0.5, "fixed"): _fixed(3.597, 2.187),
    (3, 1.0, "FM2"): _row(0.985, 1.054, 1.060, 1.017, 1.264, 1.216, 1.385, 1.606, 1.296),
    (3, 1.0, "FM3"): _row(1.288, 1.375, 1.198, 1.305, 1.624, 1.342, 1.052, 1.864, 1.400),
    (3, 1.0, "fixed"): _fixed(6.018, 3.387),
    (3, 2.0, "FM2"): _row(1.025, 1.043, 0.998, 0.979, 1.264, 1.318, 1.406, 1.383, 1.406),
    (3, 2.0, "FM3"): _row(1.402, 1.309, 1.296, 1.577, 1.415, 1.351, 1.786, 1.700, 1.383),
    (3, 2.0, "fixed"): _fixed(9.301, 5.436),
    # Table 4, mu_d = 0.10 (its FM2 rows at IF 1.0 and 2.0 repeat Table 3's at IF 0.5 and 1.0)
    (4, 0.5, "FM2"): _row(1.279, 1.127, 1.022, 0.698, 1.378, 1.079, 0.906, 1.705, 1.244),
    (4, 0.5, "FM3"): _row(1.112, 1.298, 1.045, 0.710, 1.484, 1.127, 0.633, 1.813, 1.294),
    (4, 0.5, "fixed"): _fixed(2.035, 1.399),
    (4, 1.0, "FM2"): _row(0.9853, 1.058, 1.013, 1.640, 1.429, 1.216, 2.565, 1.693, 1.478),
    (4, 1.0, "FM3"): _row(1.595, 1.303, 1.229, 2.190, 1.463, 1.364, 2.178, 1.965, 1.674),
    (4, 1.0, "fixed"): _fixed(3.594, 2.187),
    (4, 2.0, "FM2"): _row(0.9851, 1.054, 1.060, 1.017, 1.264, 1.216, 1.385, 1.606, 1.296),
    (4, 2.0, "FM3"): _row(1.199, 1.274, 1.173, 1.141, 1.531, 1.272, 1.957, 1.635, 1.232),
    (4, 2.0, "fixed"): _fixed(6.023, 3.387),
}

# What is known about cells that the reproduction does not match, keyed like the table rows:
# (table, IF, mu_d, model, mu_ratio or None, quantity).
KNOWN = {
    (1, 2.0, 0.02, "FM1", None, "FD"):
        "the independent scipy reference solver (analysis/reference.py) also gives 0.00504 m; "
        "the paper's fixed-base ratio here (18.46, with a fixed-base FD that agrees within "
        "0.5 %) implies it had 0.00522 m, so this is no rounding; not explained (issue 3)",
}
