"""Protocol v3's power analysis (issue 25, item 6), from pilot runs on seeds outside the protocol's.
Standard library only.

    python3 python/benchmarks/protocol_v3_power.py [--sims 4000] [--seed 3]

Each run's statistic is v3's: the mean deterministic success over the env-step marks 50k, 100k and
200k (marks.csv, 100 fixed resets per mark), so a run that learns sooner scores higher and a run
stuck at 0 % scores 0. For each planned comparison "A > B" the script resamples n runs per arm with
replacement from the pilot values (a pilot bootstrap), applies v3's test (one-sided Mann-Whitney,
normal approximation with tie and continuity corrections) at α = 0.05 and at the strictest Holm
step α/k, and prints the fraction of rejections: the power at that n. A pilot bootstrap of 8 runs
is optimistic when the pilot's effect is large by chance, and it cannot see outcomes the pilot did
not have, so the chosen n is a floor, stated with that caveat.
"""

import argparse
import csv
import math
import os
import random
from statistics import NormalDist

MARKS = (50000, 100000, 200000)
PILOT_SEEDS = range(100, 108)

# (label, arm A, arm B): the test is "A > B". An arm is (experiment, map, method slug). The pilots
# are pilot_v3_steps_{er_oracle,frozen_mn}.ron (v3's step-based learner) and, as pointers for the
# two controls that were not piloted under it, the normalised learner's controls.
STEP = "pilot_v3_steps_er_oracle"
MN = "pilot_v3_steps_frozen_mn"
COMPARISONS = [
    ("oracle > ER, T-MAP 1 v2", (STEP, "t_map_1_v2", "er_oracle"), (STEP, "t_map_1_v2", "er")),
    ("oracle > ER, T-MAP 2 v2", (STEP, "t_map_2_v2", "er_oracle"), (STEP, "t_map_2_v2", "er")),
    ("frozen MN > ER, T-MAP 1 v2", (MN, "t_map_1_v2", "er_mnr"), (STEP, "t_map_1_v2", "er")),
    ("frozen MN > ER, T-MAP 2 v2", (MN, "t_map_2_v2", "er_mnr"), (STEP, "t_map_2_v2", "er")),
    ("normalised learner: oracle > ER, T-MAP 1 v2",
     ("pilot_oracle_steps", "t_map_1_v2", "er_oracle"), ("pilot_oracle_steps", "t_map_1_v2", "er")),
    ("normalised learner: oracle > ER, T-MAP 2 v2",
     ("pilot_oracle_steps", "t_map_2_v2", "er_oracle"), ("pilot_oracle_steps", "t_map_2_v2", "er")),
    ("normalised learner: frozen MN > random MN, T-MAP 1 v2",
     ("pilot_controls_frozen_mn", "t_map_1_v2", "er_mnr"), ("pilot_controls_random_mn", "t_map_1_v2", "er_mnr")),
    ("normalised learner: fine-tuned MN > frozen MN, T-MAP 1 v2",
     ("pilot_controls_fine_tuned_mn", "t_map_1_v2", "er_mnr"), ("pilot_controls_frozen_mn", "t_map_1_v2", "er_mnr")),
]
N_GRID = (8, 10, 12, 16, 20, 24, 32)
HOLM_TESTS = 8  # v3's Holm family (docs/PROTOCOL.md): its strictest step is α / 8


def run_statistic(run_dir, marks=MARKS):
    """The mean success over `marks` (v3's: MARKS), from one run's marks.csv."""
    with open(os.path.join(run_dir, "marks.csv"), newline="") as f:
        by_mark = {int(r["mark"]): float(r["success_rate"]) for r in csv.DictReader(f)}
    missing = [m for m in marks if m not in by_mark]
    if missing:
        raise SystemExit(f"{run_dir}/marks.csv: field mark: no row for {missing}")
    return sum(by_mark[m] for m in marks) / len(marks)


def arm_values(results, arm, marks=MARKS):
    experiment, map_name, method = arm
    return [run_statistic(os.path.join(results, experiment, map_name, method, f"seed_{s}"), marks) for s in PILOT_SEEDS]


def mann_whitney_greater_p(a, b):
    """One-sided p for "a > b": U of a, normal approximation with tie and continuity corrections
    (rlstats::mann_whitney's large-sample branch)."""
    n1, n2 = len(a), len(b)
    pooled = sorted((v, i) for i, v in enumerate(a + b))
    ranks = [0.0] * (n1 + n2)
    ties = 0.0
    i = 0
    while i < len(pooled):
        j = i
        while j + 1 < len(pooled) and pooled[j + 1][0] == pooled[i][0]:
            j += 1
        for k in range(i, j + 1):
            ranks[pooled[k][1]] = (i + j) / 2 + 1
        t = j - i + 1
        ties += t**3 - t
        i = j + 1
    u = sum(ranks[:n1]) - n1 * (n1 + 1) / 2
    n = n1 + n2
    var = n1 * n2 / 12 * ((n + 1) - ties / (n * (n - 1)))
    if var <= 0:
        return 1.0  # every value tied: no evidence either way
    z = (u - n1 * n2 / 2 - 0.5) / math.sqrt(var)
    return 1 - NormalDist().cdf(z)


def power(a, b, n, alpha, sims, rng):
    hits = 0
    for _ in range(sims):
        xa = [rng.choice(a) for _ in range(n)]
        xb = [rng.choice(b) for _ in range(n)]
        hits += mann_whitney_greater_p(xa, xb) < alpha
    return hits / sims


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--sims", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--marks", type=int, nargs="+", default=list(MARKS),
                    help="the marks the statistic averages (v3's: 50000 100000 200000; others are exploratory)")
    args = ap.parse_args()
    marks = tuple(args.marks)
    rng = random.Random(args.seed)
    print(f"pilot seeds {PILOT_SEEDS.start}–{PILOT_SEEDS.stop - 1}; statistic: mean success at "
          f"{', '.join(f'{m // 1000}k' for m in marks)}; {args.sims} simulations per cell, seed {args.seed}\n")
    print("| comparison | pilot mean A / B | power at n = " + " / ".join(map(str, N_GRID))
          + f" (α 0.05) | the same at α/{HOLM_TESTS} |")
    print("|---|---|---|---|")
    for label, arm_a, arm_b in COMPARISONS:
        try:
            a, b = arm_values(args.results, arm_a, marks), arm_values(args.results, arm_b, marks)
        except FileNotFoundError as e:
            print(f"| {label} | not run ({e.filename}) | | |")
            continue
        at = lambda alpha: " / ".join(f"{power(a, b, n, alpha, args.sims, rng):.2f}" for n in N_GRID)  # noqa: E731
        print(f"| {label} | {sum(a) / len(a):.1%} / {sum(b) / len(b):.1%} | {at(0.05)} | {at(0.05 / HOLM_TESTS)} |")


if __name__ == "__main__":
    main()
