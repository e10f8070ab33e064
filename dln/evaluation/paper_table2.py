"""Table II of Pokle et al. (ICRA 2019), as printed: the figures our evaluation is compared
with (scripts/evaluate writes comparison.md). Running time in minutes, distance in metres,
linear velocity in m/s, RG in %, F as tipped episodes, C/PC/PS as event counts over the suite."""

EPISODES = {"E4": 100, "E5": 100, "E6": 50, "E7": 50}

# (suite, method): running_time_min, distance_m, linear_vel_mps, rg_pct, failures, c, pc, ps
TABLE2 = {
    ("E4", "navstack"): (60.1, 802.7, 0.22, 91, 0, 64, 1, 82),
    ("E4", "gc"): (55.4, 901.9, 0.27, 89, 2, 167, 12, 108),
    ("E4", "tc"): (49.8, 993.0, 0.33, 85, 7, 129, 7, 112),
    ("E4", "proposed"): (54.2, 923.3, 0.28, 95, 0, 102, 1, 76),
    ("E5", "navstack"): (56.8, 892.2, 0.26, 98, 0, 0, 1, 28),
    ("E5", "gc"): (46.4, 930.2, 0.33, 98, 0, 52, 1, 27),
    ("E5", "tc"): (45.3, 961.5, 0.35, 97, 1, 61, 0, 43),
    ("E5", "proposed"): (59.6, 941.7, 0.26, 93, 0, 27, 1, 34),
    ("E6", "navstack"): (38.7, 424.8, 0.18, 82, 0, 67, 0, 80),
    ("E6", "gc"): (34.0, 333.0, 0.16, 74, 1, 178, 1, 65),
    ("E6", "tc"): (39.4, 472.2, 0.20, 66, 1, 152, 4, 65),
    ("E6", "proposed"): (34.4, 484.4, 0.23, 98, 0, 112, 1, 62),
    ("E7", "navstack"): (25.2, 276.26, 0.18, 66, 0, 12, 0, 17),
    ("E7", "gc"): (45.9, 540.01, 0.19, 62, 0, 21, 2, 28),
    ("E7", "tc"): (46.2, 416.81, 0.15, 64, 1, 18, 1, 28),
    ("E7", "proposed"): (39.4, 503.95, 0.21, 84, 0, 16, 0, 35),
}
FIELDS = ("running_time_min", "distance_m", "linear_vel_mps", "rg_pct", "failures", "c", "pc", "ps")


def paper_row(suite, method):
    """dict of FIELDS for (suite, method), or None where the paper has no such row."""
    values = TABLE2.get((suite, method))
    return dict(zip(FIELDS, values)) if values else None
