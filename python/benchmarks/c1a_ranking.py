"""C1a's one-sided Mann–Whitney p under both rankings of a run that solves exactly at the budget
(issue 25, item 7), recomputed from a committed `tables/runs.csv` with the standard library only.

    python3 python/benchmarks/c1a_ranking.py docs/results/protocol/v2_gazebo/static_maps/tables/runs.csv

- old: a solved run counts at its time to solve and a censored run at the budget (1500), so a
  run that solves at 1500 ties with the censored ones;
- new (`mapless::report::stats::ranked_times`): a censored run ranks behind every solved one.

The test is rlstats' for samples with ties: the normal approximation with the tie correction of
the variance and a continuity correction. The new ranking's p is what the examples print, which
checks this script.
"""

import csv
import math
import sys

BUDGET = 1500.0


def times(path, map_name, method):
    """(solved, time to solve) of every run of `method` on `map_name`."""
    out = []
    with open(path) as f:
        for row in csv.DictReader(f):
            if row["map"] == map_name and row["method"] == method:
                solved = float(row["max_success_rate"]) >= 1.0
                out.append((solved, float(row["training_iterations"]) if solved else BUDGET))
    return out


def midranks(values):
    order = sorted(range(len(values)), key=values.__getitem__)
    ranks, ties, i = [0.0] * len(values), [], 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2 + 1
        ties.append(j - i + 1)
        i = j + 1
    return ranks, ties


def p_less(x, y):
    """One-sided p that x tends to be smaller than y."""
    n1, n2 = len(x), len(y)
    ranks, ties = midranks(x + y)
    u = sum(ranks[:n1]) - n1 * (n1 + 1) / 2
    n = n1 + n2
    var = n1 * n2 / 12 * ((n + 1) - sum(t**3 - t for t in ties) / (n * (n - 1)))
    z = (u - n1 * n2 / 2 + 0.5) / math.sqrt(var)
    return 0.5 * math.erfc(-z / math.sqrt(2))


def main():
    for path in sys.argv[1:]:
        a, b = times(path, "t_map_1_v2", "ER+MNR"), times(path, "t_map_1_v2", "ER")
        at_budget = sum(1 for s, t in a + b if s and t == BUDGET)
        old = p_less([t for _, t in a], [t for _, t in b])
        new = p_less([t if s else math.inf for s, t in a], [t if s else math.inf for s, t in b])
        print(f"{path}: C1a p = {old:.4f} (old ranking), {new:.4f} (new ranking); {at_budget} run(s) solve at the budget")


if __name__ == "__main__":
    main()
